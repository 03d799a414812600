//! Integration tests of the simulator: Table 2, calibration, the plant, profiles, the sensor.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a panic is a failure

mod calibration;
mod ground_truth;
mod holdout;
mod impedance;
mod plant;
mod profiles;
mod sensor;
mod table2;
