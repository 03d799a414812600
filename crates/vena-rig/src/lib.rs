//! The simulated rig of vena: the insertion plant of vena-sim behind simulated devices. In
//! process ([`rig`]: a force sensor and a feed axis implementing [`vena_hal::Devices`]), one
//! closed-loop [`trial`] on it through the runner of vena-control, and on the real wire
//! protocols ([`device`]: the devices behind `vena rig-sim`).

pub mod device;
pub mod rig;
pub mod trial;

pub use rig::{RestTruth, RigFaults, SimRig};
pub use trial::{
    ClosedLoopConfig, SimTrial, TrialResult, classify, plan_for, run_trial, run_trial_observed,
    target_for,
};
