//! Fitting vena's models to data: the optimisers ([`mod@nelder_mead`], [`cmaes`]), the calibration
//! of a profile's free parameters to the paper's Table 2 ([`calibrate`]) and its held-out rows
//! ([`holdout`]). The simulator it fits is vena-sim's; the fits to recorded traces and to the in
//! vivo campaign (vena-lab) use the same optimisers.

pub mod calibrate;
pub mod cmaes;
pub mod holdout;
pub mod nelder_mead;

pub use nelder_mead::nelder_mead;
