//! Integration tests of vena-control: the runner and its telemetry on a scripted rig.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a panic is a failure

mod positioning;
mod rate;
mod runner;
mod stage_watch;
mod urdf;
