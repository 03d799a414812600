//! Integration tests of vena-rig-sim: the simulated devices against the client drivers.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a panic is a failure

mod device;
mod grbl;
mod impedance;
mod ros2_stages;
