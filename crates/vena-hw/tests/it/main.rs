//! Integration tests of vena-hw: hand-worked bytes, every error, and properties.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod grbl;
mod http;
mod las;
mod las_line;
mod lcr;
mod netft;
mod pace;
mod properties;
mod spike;
