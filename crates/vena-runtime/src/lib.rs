//! What every front-end of vena (the CLI, the console, the ROS 2 node, cohorts, Python) runs a
//! trial with, around the runner of vena-control: the [`session`] (a device source, a
//! recording, observers in; one trial report out), the [`recorder`], an observer on its own thread that
//! writes the trial into the store while it runs, a trial on the simulated rig prepared from a
//! profile and a seed ([`sim`]), planned from a vein image if one is given
//! ([`image_plan`]), a trial on the real devices named by URL ([`hw`]), the counters of its
//! wire and loop ([`link`]), the trial's summary as every front-end records it ([`summary`]),
//! and the margins of the real [`devices`].

#[cfg(feature = "devices")]
pub mod devices;
pub mod hw;
pub mod image_plan;
pub mod link;
pub mod recorder;
pub mod session;
pub mod sim;
pub mod summary;

pub use hw::HwRun;
#[cfg(feature = "devices")]
pub use hw::{Wiring, WiringError};
pub use image_plan::{ImagePlan, ImagePlanError, plan_from_image};
pub use link::{LinkMetrics, WireCounts, link_metrics};
pub use recorder::{RecordQueue, Recorder, RecorderError, trial_outcome};
pub use session::{
    OpenDevices, OpenError, OpenSession, OpenStages, Ran, Recording, Session, SessionError, Source,
    TrialDevices, TrialReport,
};
pub use sim::{CohortAttempt, SimRun};
