//! Integration tests of the `vena` binary: one test binary, a module per command.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests: a panic is a failure

mod camera;
mod crates;
mod detect;
mod devices;
mod evaluate;
mod files;
mod fit;
mod mcap;
mod numbers;
mod readme;
mod run;
mod serve;
mod simulate;
mod support;
mod sweep;
mod target;
mod trials;
