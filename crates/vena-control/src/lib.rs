//! The insertion controller of vena (DESIGN "Control and safety"): the robot's limits and
//! planning ([`robot`]), the feed axis's dynamics ([`axis`]), the insertion state machine
//! ([`controller`], a pure step: no device access) under a separate safety supervisor
//! ([`safety`], the only maker of the commands the axis is sent) and its stage watch
//! ([`stage_watch`]: the positioning stages still from tare to withdraw), the positioning before
//! the tare and the park after the trial ([`positioning`]), the one cycle that reads and
//! writes the devices ([`cycle`]), the outcomes of a trial ([`outcome`]), the settings every
//! rig shares ([`settings`]), the model-based predictor fed forward into the insertion
//! ([`feed_forward`]), and the one trial runner ([`runner`]) that drives any
//! [`vena_hal::Devices`] on any [`vena_hal::Clock`] and publishes each cycle to observers
//! ([`telemetry`]), and the robot's URDF as a kinematic tree ([`urdf`]). Nothing here knows the
//! simulator.

pub mod axis;
pub mod camera;
pub mod confirm;
pub mod controller;
pub mod cycle;
pub mod feed_forward;
pub mod outcome;
pub mod positioning;
pub mod rig_config;
pub mod robot;
pub mod runner;
pub mod safety;
pub mod settings;
pub mod stage_axis;
pub mod stage_watch;
pub mod telemetry;
pub mod urdf;

pub use axis::AxisModel;
pub use confirm::{ConfirmMode, ConfirmSettings, LoggedConfirmation, Rejection, Verdict};
pub use controller::{
    AxisMark, Controller, ControllerConfig, ControllerLog, CycleInputs, Intent, LoggedSample, Peak,
    Phase, Transition,
};
pub use cycle::{ControlLoop, LastCycle};
pub use feed_forward::{FeedForward, FeedForwardConfig, RedirectTrigger, Redirection};
pub use outcome::{Outcome, SuccessBy, abort_outcome, stop_outcome};
pub use positioning::{Positioned, PositioningConfig, Staged};
pub use rig_config::{RigConfig, RigConfigError};
pub use robot::{Plan, PlanError, RobotLimits, Target};
pub use runner::{Pace, RunError, RunResult, RunnerConfig, WarmUp, run_trial};
pub use safety::{
    MAX_PIVOT, OperatorInputs, SafeCommand, SafePivot, SafetyLimits, StopReason, Supervisor,
};
pub use settings::{Margins, TrialSettings};
pub use stage_watch::{StageAxis, StageStop, StageWatch};
pub use telemetry::{
    CycleFrame, FrameSample, Message, Observers, StageReport, StageStep, StopSignal, TrialEvent,
};
pub use vena_hal::{
    AxisCommand, AxisFault, AxisState, Clock, Devices, FeedAxis, ForceSensor, HwError, ManualClock,
    MonotonicClock, Positioner, SensorReading, SensorStatus, StageAxisModel, StageJoints,
    StageMotion, StageStatus, Wrench,
};

/// An error and its causes on one line, `a: b: c`.
pub(crate) fn error_chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(": ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    text
}
