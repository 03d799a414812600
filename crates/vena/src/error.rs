//! Which failures are the user's input (exit 2) and which are runtime (exit 1), decided here
//! once: each library error says whether it is bad input (`is_bad_input`), or is bad input by
//! its nature (a model or a trace that does not hold).

use std::error::Error;

/// A bad-input error raised by the CLI itself (a flag's value, a file's content).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// Exit code for an error: 2 when any cause is bad input, else 1.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    if e.chain().any(is_bad_input) { 2 } else { 1 }
}

/// Whether one error of a chain is the user's input: the CLI's own [`BadInput`], or a
/// library error that says so (`vena_api::is_bad_input`, shared with the Python bindings).
fn is_bad_input(c: &(dyn Error + 'static)) -> bool {
    c.is::<BadInput>()
        || vena_api::is_bad_input(c)
        || c.downcast_ref::<vena_report::ReportError>()
            .is_some_and(vena_report::ReportError::is_bad_input)
}

/// Shorthand to fail with bad input.
pub fn bad(msg: impl Into<String>) -> anyhow::Error {
    BadInput(msg.into()).into()
}
