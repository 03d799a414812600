//! The controller's margins on the real devices: what a network, a serial line and a host's
//! scheduler add to the supervisor's limits, from the rig's configuration.

use vena_control::{Margins, RigConfig};
use vena_hw::driver::LasAxisConfig;

/// The stop goes over the serial line and is executed a frame later (the rig's
/// `link.las_latency_ms`), and the position the driver reports may be one status reply old
/// (its reply timeout); the axis's own dynamics are the rig's feed's.
pub fn las_margins(rig: &RigConfig, feed: &LasAxisConfig) -> Margins {
    rig.las_margins(feed.reply_timeout.as_secs_f64())
}
