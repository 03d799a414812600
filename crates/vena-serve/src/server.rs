//! `vena serve`: binds, says where, serves until SIGINT or SIGTERM, then gives a running trial
//! the operator stop, waits until it is recorded, and exits.

use std::io::Write as _;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use tokio::net::TcpListener;

use crate::console::Console;
use crate::options::Profiles;
use crate::security::{Security, SecurityError};

/// How long open connections get to close after the last trial is recorded, in s.
pub const DRAIN_S: u64 = 3;

/// The server's settings (`vena serve`'s flags).
#[derive(Clone, Debug)]
pub struct ServeConfig {
    /// Where to listen (default: 127.0.0.1:8080).
    pub addr: SocketAddr,
    /// The trial store (default: `vena.db`).
    pub db: PathBuf,
    /// The default profile: a built-in name or a file (default: `rabbit-ear`).
    pub profile: String,
    /// The token every request must carry (needed off loopback).
    pub token: Option<String>,
    /// The devices trials run on; none: the simulated rig, in real time.
    pub devices: Option<DeviceFlags>,
    /// The rig: its limits, its feed axis and its link's margins (`--rig FILE`; default: the
    /// paper's robot).
    pub rig: vena_control::RigConfig,
}

/// The devices of `--sensor`, `--feed` and `--netft-http`, as `vena run` takes them.
#[derive(Clone, Debug)]
pub struct DeviceFlags {
    /// The sensor's URL (`netft://HOST:PORT...`).
    pub sensor: String,
    /// The actuator's URL (`las:///dev/...`).
    pub feed: String,
    /// The sensor's web server, to read its calibration from.
    pub netft_http: Option<String>,
    /// The positioning stages' Grbl controller (`--stages`: its serial device, and how the
    /// driver talks to it), if the trials drive them.
    pub stages: Option<(String, vena_hw::driver::GrblStagesConfig)>,
}

/// Why the server could not run.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The address and token (bad input).
    #[error(transparent)]
    Security(#[from] SecurityError),
    /// The `--profile` (bad input when the file is).
    #[error(transparent)]
    Profile(#[from] vena_sim::ProfileError),
    /// The `--db` (bad input when the file is).
    #[error(transparent)]
    Store(#[from] vena_store::StoreError),
    /// The devices' URLs or the sensor's calibration.
    #[error(transparent)]
    Devices(#[from] vena_runtime::WiringError),
    /// The address could not be bound (in use: bad input), or the runtime not started.
    #[error("{what}: {source}")]
    Io {
        /// What failed.
        what: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

impl ServeError {
    /// Whether the user's input is at fault.
    pub fn is_bad_input(&self) -> bool {
        match self {
            ServeError::Security(_) => true,
            ServeError::Profile(e) => e.is_bad_input(),
            ServeError::Store(e) => e.is_bad_input(),
            ServeError::Devices(e) => e.is_bad_input(),
            ServeError::Io { source, .. } => matches!(
                source.kind(),
                std::io::ErrorKind::AddrInUse | std::io::ErrorKind::AddrNotAvailable
            ),
        }
    }
}

/// The console of `config`, checked: address and token, profile, store.
pub fn console(config: &ServeConfig) -> Result<(Arc<Console>, Security), ServeError> {
    let security = Security::new(config.addr, config.token.clone())?;
    let profiles = Profiles::load(&config.profile)?;
    let devices = match &config.devices {
        Some(d) => {
            let w = vena_runtime::Wiring::parse(&d.sensor, &d.feed, d.netft_http.as_deref())?;
            Some(match &d.stages {
                Some((path, stages)) => w.with_stages(path, *stages),
                None => w,
            })
        }
        None => None,
    };
    let console = Arc::new(Console::new(
        config.db.clone(),
        profiles,
        config.rig.clone(),
        devices,
    )?);
    Ok((console, security))
}

/// Runs `vena serve` until SIGINT or SIGTERM.
pub fn run(config: &ServeConfig) -> Result<(), ServeError> {
    let (console, security) = console(config)?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|source| ServeError::Io {
            what: "starting the server's runtime".into(),
            source,
        })?;
    runtime.block_on(async {
        let listener = TcpListener::bind(config.addr)
            .await
            .map_err(|source| ServeError::Io {
                what: format!("--addr {}", config.addr),
                source,
            })?;
        let addr = listener.local_addr().map_err(|source| ServeError::Io {
            what: "the bound address".into(),
            source,
        })?;
        let mut out = std::io::stdout().lock();
        // Printed once: the address to open, with the token (the page then keeps it in a
        // cookie and takes it out of the address bar).
        let _ = match security.token() {
            Some(t) => writeln!(out, "serve: http://{addr}/?token={t}"),
            None => writeln!(out, "serve: http://{addr}"),
        };
        let _ = out.flush();
        drop(out);
        serve(listener, console, security, terminated())
            .await
            .map_err(|source| ServeError::Io {
                what: "serving".into(),
                source,
            })
    })
}

/// Serves on `listener` until `shutdown` completes; then the running trial, if any, gets the
/// operator stop, and once it is recorded open connections get [`DRAIN_S`] to close.
pub async fn serve(
    listener: TcpListener,
    console: Arc<Console>,
    security: Security,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let app = crate::api::router(Arc::clone(&console), security);
    let (stopped_tx, stopped_rx) = tokio::sync::oneshot::channel::<()>();
    let stopping = async move {
        shutdown.await;
        let c = Arc::clone(&console);
        let _ = tokio::task::spawn_blocking(move || c.stop_and_wait()).await;
        let _ = stopped_tx.send(());
    };
    let server = axum::serve(listener, app).with_graceful_shutdown(stopping);
    tokio::select! {
        r = server => r,
        () = async {
            let _ = stopped_rx.await;
            tokio::time::sleep(Duration::from_secs(DRAIN_S)).await;
        } => Ok(()),
    }
}

/// SIGINT or SIGTERM.
async fn terminated() {
    use tokio::signal::unix::{SignalKind, signal};
    match (
        signal(SignalKind::interrupt()),
        signal(SignalKind::terminate()),
    ) {
        (Ok(mut int), Ok(mut term)) => {
            tokio::select! {
                _ = int.recv() => {}
                _ = term.recv() => {}
            }
        }
        _ => {
            let _ = tokio::signal::ctrl_c().await;
        }
    }
}
