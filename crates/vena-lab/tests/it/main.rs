//! Integration tests of vena-lab: detector evaluation and cohorts on simulated subjects, the
//! in vivo fit.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a panic is a failure

mod benchmark;
mod confirmation;
mod evaluation;
mod feed_forward;
mod gated_cohort;
mod in_vivo;
mod readme;
mod trace_fit;
