//! The trial record's types, one definition for everyone who writes or reads one: the store
//! (vena-store), the console's live stream (vena-serve), the ROS 2 node's `/vena/events`
//! (vena-ros2), the MCAP export (vena-mcap), the CLI and the Python dicts. No SQLite, no I/O:
//! a crate the ROS 2 node can link without the database.
//!
//! - [`TrialConfig`]: how a trial was set up;
//! - [`Event`]: something that happened once in it;
//! - [`TrialMetrics`]: how it went, its summary (with [`LinkMetrics`] on the devices);
//! - the closed sets of names it holds: [`TrialKind`], [`TrialOutcome`], [`EventKind`].

mod names;
mod record;
mod stages;

pub use names::{EventKind, Named, ParseNameError, TrialKind, TrialOutcome};
pub use record::{Event, ImageSite, LinkMetrics, OutcomeFrom, TrialConfig, TrialMetrics, VeinSite};
pub use stages::{PositioningRecord, StagePoseRecord};
/// Why the feed stopped, as a stop or an abort event says it (vena-control's own type).
pub use vena_control::{RedirectTrigger, RigConfig, StopReason, SuccessBy, Verdict};
