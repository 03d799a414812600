//! Inputs checked at the edge, and which failures are the user's input: decided here once for
//! every front-end (the CLI's exit code 2, Python's `ValueError`).

use std::error::Error;

use vena_sim::limits::Limit;

use crate::numbers::exact;

/// A bad input, said in the words of the CLI's flag (`--pitch 99 is out of range: must be
/// ...`): the Python keyword of the same name takes the same value and gets the same message.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

/// What a front-end's request can fail with.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// A value out of its range, an unknown name.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The profile does not load.
    #[error(transparent)]
    Profile(#[from] vena_sim::ProfileError),
    /// The profile does not hold with the values given.
    #[error("profile '{profile}' with the given flags")]
    Setup {
        /// The profile given.
        profile: String,
        /// Why.
        source: vena_model::ModelError,
    },
    /// A trace that does not hold.
    #[error(transparent)]
    Trace(#[from] vena_detect::TraceError),
    /// The store failed, or refused the file or the id.
    #[error(transparent)]
    Store(#[from] vena_store::StoreError),
}

impl ApiError {
    /// Whether the user's input is at fault (see [`is_bad_input`]).
    pub fn is_bad_input(&self) -> bool {
        match self {
            Self::Input(_) | Self::Setup { .. } | Self::Trace(_) => true,
            Self::Profile(e) => e.is_bad_input(),
            Self::Store(e) => e.is_bad_input(),
        }
    }
}

/// Checks a value, if given, against its range; the error names the flag (`--{flag}`).
pub fn check(flag: &str, value: Option<f64>, limit: &Limit) -> Result<(), InputError> {
    match value {
        Some(v) if !limit.contains(v) => Err(InputError(format!(
            "--{flag} {} is out of range: must be {limit}",
            exact(v)
        ))),
        _ => Ok(()),
    }
}

/// Checks a sample rate, if given: 1..7000 Hz (the Net F/T's fastest).
pub fn check_rate(rate: Option<f64>) -> Result<(), InputError> {
    check("rate", rate, &vena_sim::limits::RATE_HZ)
}

/// Whether one error of a chain is the user's input: each library error says so
/// (`is_bad_input`), or is bad input by its nature (a model or a trace that does not hold).
pub fn is_bad_input(c: &(dyn Error + 'static)) -> bool {
    if let Some(e) = c.downcast_ref::<ApiError>() {
        return e.is_bad_input();
    }
    if let Some(e) = c.downcast_ref::<vena_store::StoreError>() {
        return e.is_bad_input();
    }
    if let Some(e) = c.downcast_ref::<vena_sim::ProfileError>() {
        return e.is_bad_input();
    }
    if let Some(e) = c.downcast_ref::<vena_sim::table2::Table2Error>() {
        return e.is_bad_input();
    }
    if let Some(e) = c.downcast_ref::<vena_fit::calibrate::ParamError>() {
        return e.is_bad_input();
    }
    if let Some(e) = c.downcast_ref::<vena_lab::trace_fit::TraceFitError>() {
        return e.is_bad_input();
    }
    if let Some(e) = c.downcast_ref::<vena_fit::holdout::HoldoutError>() {
        return e.is_bad_input();
    }
    if let Some(e) = c.downcast_ref::<vena_fit::holdout::LeaveOutError>() {
        return e.is_bad_input();
    }
    if let Some(e) = c.downcast_ref::<vena_rig::ProfileRigError>() {
        return e.is_bad_input();
    }
    if let Some(e) = c.downcast_ref::<vena_control::RunError>() {
        return e.is_bad_input();
    }
    if let Some(e) = c.downcast_ref::<vena_vision::VisionError>() {
        return e.is_bad_input();
    }
    c.is::<InputError>()
        || c.is::<vena_store::ParseNameError>()
        || c.is::<vena_model::ModelError>()
        || c.is::<vena_detect::TraceError>()
        || c.is::<vena_detect::ConfigError>()
        || c.is::<vena_control::PlanError>()
}

/// An error and its causes on one line, `a: b: c`, as the CLI prints them (anyhow's `{:#}`).
pub fn message(e: &(dyn Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(": ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    text
}
