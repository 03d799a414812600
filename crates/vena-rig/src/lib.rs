//! The simulated rig of vena, in process: the insertion plant of vena-sim behind a simulated
//! force sensor and feed axis implementing [`vena_hal::Devices`] ([`rig`]), the five positioning
//! stages ([`stages`], a [`vena_hal::Positioner`]), one closed-loop
//! [`trial`] on it through the runner of vena-control, and the rig of a profile's nominal
//! subject ([`profile`]). The same rig on the real wire protocols (the devices behind
//! `vena rig-sim`) is `vena-rig-sim`'s: this crate links no network or DDS code.

pub mod profile;
pub mod rig;
pub mod stages;
pub mod trial;

pub use profile::{ProfileRigError, profile_rig};
pub use rig::{RestTruth, RigFaults, SimRig};
pub use stages::{OnTrialClock, SimStages, SimStagesConfig, StageFaults};
pub use trial::{
    ClosedLoopConfig, SimTrial, TrialResult, classify, plan_for, run_trial, run_trial_observed,
    target_for, wall_plan,
};

/// The path of the simulated devices' ground-truth page (not a Net F/T page: what the tip is
/// in now), served by `vena rig-sim`'s web server and read by a trial on the devices.
pub const TRUTH_PATH: &str = "/vena/truth";
