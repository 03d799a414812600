//! vena-serve's tests: a server on 127.0.0.1 (a port of its own), talked to over HTTP.
#![allow(clippy::unwrap_used)] // tests: a panic is a failure

mod api;
mod devices;
mod harness;
mod image;
mod security;
mod slow_clients;
