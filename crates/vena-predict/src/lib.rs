//! The model-based predictor of the venipuncture state (issue 23, item 1; the paper's future
//! work: "a predictive model built on the quantified biomechanical model").
//!
//! From the plan (the pose, the vein's depth and width, the profile's tissues: a [`Plan`]) and
//! the force so far, a [`Predictor`] predicts, on every sample:
//!
//! - the depth window of the vessel wall: where the tip meets it and where it ruptures;
//! - the force at which it ruptures;
//! - whether the vessel is being pushed aside rather than deflected.
//!
//! It fits the quantified model's few subject parameters to the force as it comes: the force
//! level the tip carries into the wall (friction and the cutting force around it), and the
//! wall's elastic ramp, F_E = C sin(theta) h^2 / sin(theta)^2 of paper Eq. 8 in the tip's
//! vertical depth (the wall's contact depth and its stiffness). A ramp much softer than the
//! model's for the planned geometry is a wall sliding aside (the tethered vessel moves, its
//! deflection grows slower: `vena_sim::plant`), as is a window passed without a rupture.
//!
//! [`PredictiveDetector`] is vena's default sudden-drop rule gated by the predicted window
//! (`vena detect --predictive`, `vena evaluate --detector predictive`); vena-control feeds the
//! predictor forward into the insertion (`--predictive`). The plan from a simulated scenario
//! ([`Plan::from_scenario`], [`Plan::for_planned_vein`]) is behind the default `scenario`
//! feature, which the controller does without.
//! Both are pure, O(1) per sample, and allocate nothing per sample (`cargo bench -p
//! vena-predict`).

mod detector;
mod fit;
mod plan;
mod predictor;

pub use detector::PredictiveDetector;
pub use fit::LineFit;
pub use plan::{Plan, PlanError};
pub use predictor::{Prediction, Predictor, PredictorConfig, Sample};
