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

/// Whether one error of a chain is the user's input.
fn is_bad_input(c: &(dyn Error + 'static)) -> bool {
    if let Some(e) = c.downcast_ref::<vena_store::StoreError>() {
        return e.is_bad_input();
    }
    if let Some(e) = c.downcast_ref::<vena_sim::ProfileError>() {
        return e.is_bad_input();
    }
    if let Some(e) = c.downcast_ref::<vena_sim::table2::Table2Error>() {
        return e.is_bad_input();
    }
    if let Some(e) = c.downcast_ref::<vena_sim::calibrate::ParamError>() {
        return e.is_bad_input();
    }
    if let Some(e) = c.downcast_ref::<vena_rig::device::ProfileRigError>() {
        return e.is_bad_input();
    }
    if let Some(e) = c.downcast_ref::<vena_control::RunError>() {
        return e.is_bad_input();
    }
    if let Some(e) = c.downcast_ref::<vena_vision::VisionError>() {
        return e.is_bad_input();
    }
    c.is::<BadInput>()
        || c.is::<vena_store::ParseNameError>()
        || c.is::<vena_model::ModelError>()
        || c.is::<vena_detect::TraceError>()
        || c.is::<vena_detect::ConfigError>()
        || c.is::<vena_control::PlanError>()
}

/// Shorthand to fail with bad input.
pub fn bad(msg: impl Into<String>) -> anyhow::Error {
    BadInput(msg.into()).into()
}
