//! What every front-end of vena (the CLI, the console, the ROS 2 node) runs a trial with,
//! around the runner of vena-control: the [`recorder`], an observer on its own thread that
//! writes the trial into the store while it runs, and the margins of the real [`devices`].

pub mod devices;
pub mod recorder;

pub use recorder::{Recorder, RecorderError, trial_outcome, write_log};
