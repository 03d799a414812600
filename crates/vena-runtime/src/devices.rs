//! The controller's margins on the real devices: what a network, a serial line and a host's
//! scheduler add to the supervisor's limits.

use vena_control::{AxisModel, Margins};
use vena_hw::driver::LasAxisConfig;

/// The stop goes over the serial line and is executed a frame later (3 ms), and the position
/// the driver reports may be one status reply old (its reply timeout); the axis's own dynamics
/// are the LASF16's ([`AxisModel::default`]).
pub fn las_margins(feed: &LasAxisConfig) -> Margins {
    Margins::over_link(
        &AxisModel::default(),
        0.003 + feed.reply_timeout.as_secs_f64(),
    )
}
