//! Integration tests of the simulator: Table 2, the plant, profiles, the sensor.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a panic is a failure

mod ground_truth;
mod impedance;
mod plant;
mod profiles;
mod sensor;
mod table2;
