//! Integration tests of vena-runtime: the recorder on its own thread, a trial on the devices,
//! the trial session (one trial, and many on a record queue).

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a panic is a failure

mod devices;
mod recorder;
mod session;
