//! vena-mcap's integration tests: files read back with the `mcap` crate.

mod frames;
mod read_back;
