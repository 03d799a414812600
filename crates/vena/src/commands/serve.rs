//! `vena serve`: the operator's console (the server is vena-serve's).

use crate::cli::ServeArgs;
use crate::error::bad;

/// Runs `vena serve` until SIGINT or SIGTERM.
pub fn run(args: &ServeArgs) -> anyhow::Result<()> {
    let addr = super::rig_sim::socket_addr("--addr", &args.addr)?;
    let config = vena_serve::ServeConfig {
        addr,
        db: args.db.clone(),
        profile: args.profile.clone(),
        token: args.token.clone(),
        devices: match (&args.devices.sensor, &args.devices.feed) {
            (Some(sensor), Some(feed)) => Some(vena_serve::DeviceFlags {
                sensor: sensor.clone(),
                feed: feed.clone(),
                netft_http: args.devices.netft_http.clone(),
            }),
            _ => None,
        },
        rig: super::closed_loop::load_rig(args.rig.as_deref())?,
    };
    vena_serve::run(&config).map_err(|e| {
        if e.is_bad_input() {
            bad(e.to_string())
        } else {
            anyhow::Error::new(e)
        }
    })
}
