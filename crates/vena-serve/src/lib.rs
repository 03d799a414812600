//! The operator's console of vena (`vena serve`): an HTTP server (axum on tokio) with a page
//! compiled into the binary, the live force of the running trial over Server-Sent Events, start
//! and stop, and the trials of the store.
//!
//! The server only observes and requests. A trial runs on its own OS thread through
//! [`vena_control::run_trial`] (on the simulated rig, in real time by default); the console
//! watches it through a lossy telemetry observer ([`vena_control::Observers::subscribe`]),
//! decimates the samples for the display (the recorder keeps every one) and fans them out to
//! the browsers through a broadcast channel that drops for a slow client ([`live`]). Stop is
//! the runner's [`vena_control::StopSignal`]: the supervisor's operator stop at the next cycle.
//!
//! Security ([`security`]): loopback by default; a non-loopback address needs a token, checked
//! in constant time on every request; POSTs check their `Origin`; bodies are bounded.

pub mod api;
pub mod assets;
pub mod console;
pub mod heavy;
pub mod live;
pub mod options;
pub mod replies;
pub mod security;
pub mod server;
pub mod stream;

pub use console::{Console, StartError};
pub use options::{OptionsError, Profiles, RunOptions};
pub use security::{Security, SecurityError};
pub use server::{DeviceFlags, ServeConfig, ServeError, run};
