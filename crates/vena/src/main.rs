//! `vena`: the command-line front end. `main` parses, calls `run`, and maps errors to exit codes
//! (0 ok, 1 runtime failure, 2 bad input or usage).

use std::process::ExitCode;

use clap::Parser;

#[macro_use]
mod output;
mod cli;
mod commands;
mod error;
mod range;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if output::is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(error::exit_code(&e))
        }
    }
}
