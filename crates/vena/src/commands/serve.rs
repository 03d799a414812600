//! `vena serve`: the operator's console (the server is vena-serve's).

use std::io::Read as _;

use crate::cli::ServeArgs;
use crate::error::bad;
use crate::paths;

/// The environment variable that carries the token when no flag does.
pub const TOKEN_ENV: &str = "VENA_TOKEN";

/// The largest token file read, in bytes.
const MAX_TOKEN_FILE_BYTES: u64 = 4096;

/// The token of `--token`, `--token-file` (its first line) or `VENA_TOKEN`, in that order.
fn token(args: &ServeArgs) -> anyhow::Result<Option<String>> {
    if let Some(t) = &args.token {
        return Ok(Some(t.clone()));
    }
    if let Some(path) = &args.token_file {
        let name = paths::display(path);
        let meta = std::fs::metadata(path)
            .map_err(|e| bad(format!("--token-file {name}: cannot read it: {e}")))?;
        if !meta.is_file() {
            return Err(bad(format!("--token-file {name}: not a regular file")));
        }
        let mut text = String::new();
        std::fs::File::open(path)
            .and_then(|f| f.take(MAX_TOKEN_FILE_BYTES + 1).read_to_string(&mut text))
            .map_err(|e| bad(format!("--token-file {name}: cannot read it: {e}")))?;
        if text.len() as u64 > MAX_TOKEN_FILE_BYTES {
            return Err(bad(format!(
                "--token-file {name}: larger than {MAX_TOKEN_FILE_BYTES} bytes: a token file holds the token on its first line"
            )));
        }
        let first = text.lines().next().unwrap_or("").trim();
        if first.is_empty() {
            return Err(bad(format!("--token-file {name}: its first line is empty")));
        }
        return Ok(Some(first.to_owned()));
    }
    match std::env::var(TOKEN_ENV) {
        Ok(t) if !t.is_empty() => Ok(Some(t)),
        Ok(_) | Err(std::env::VarError::NotPresent) => Ok(None),
        Err(std::env::VarError::NotUnicode(_)) => {
            Err(bad(format!("{TOKEN_ENV} is not valid UTF-8")))
        }
    }
}

/// Runs `vena serve` until SIGINT or SIGTERM.
pub fn run(args: &ServeArgs) -> anyhow::Result<()> {
    let addr = super::rig_sim::socket_addr("--addr", &args.addr)?;
    let config = vena_serve::ServeConfig {
        addr,
        db: args.db.clone(),
        profile: args.profile.clone(),
        token: token(args)?,
        devices: match (&args.devices.sensor, &args.devices.feed) {
            (Some(sensor), Some(feed)) => Some(vena_serve::DeviceFlags {
                sensor: sensor.clone(),
                feed: feed.clone(),
                netft_http: args.devices.netft_http.clone(),
                stages: args
                    .devices
                    .stages
                    .clone()
                    .map(|path| (path, args.devices.stages_config())),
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
