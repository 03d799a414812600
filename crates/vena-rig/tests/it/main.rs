//! Integration tests of vena-rig: the controller on the simulated rig, in process.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a panic is a failure

mod confirm;
mod control;
mod redirect;
mod stages;
