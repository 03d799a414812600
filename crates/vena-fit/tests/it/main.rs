//! Integration tests of the fits: the calibration to Table 2 and its held-out rows.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a panic is a failure

mod calibration;
mod holdout;
mod readme;
