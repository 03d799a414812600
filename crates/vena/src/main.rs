//! `vena`: the command-line front end. `main` parses, calls `run`, and maps errors to exit codes
//! (0 ok, 1 runtime failure, 2 bad input or usage).

use std::process::ExitCode;

use clap::Parser;

#[macro_use]
mod output;
mod cli;
mod commands;
mod error;
mod paths;
mod progress;
mod range;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if output::is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            // A file name or a value given may hold control characters: shown escaped.
            let message = format!("{e:#}");
            let lines: Vec<_> = message.lines().map(output::shown).collect();
            eprintln!("error: {}", lines.join("\n"));
            ExitCode::from(error::exit_code(&e))
        }
    }
}
