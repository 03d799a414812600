//! Rust values to Python objects, and errors to Python exceptions.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// A JSON value (a report serialised as the CLI's `--json` prints it) as Python objects: null
/// is None, numbers are int or float as in the JSON (a float as every output gives it: the one
/// number rule, `vena_store::numbers`), objects are dicts (keys in order).
pub fn to_py<'py>(py: Python<'py>, value: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match value {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => u.into_pyobject(py)?.into_any(),
            (None, Some(i)) => i.into_pyobject(py)?.into_any(),
            _ => vena_store::echo(n.as_f64().unwrap_or(f64::NAN))
                .into_pyobject(py)?
                .into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(to_py(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(fields) => {
            let dict = PyDict::new(py);
            for (key, item) in fields {
                dict.set_item(key, to_py(py, item)?)?;
            }
            dict.into_any()
        }
    })
}

/// An error as Python sees it: `ValueError` when the input is at fault (with the message the
/// CLI prints after `error: `), `RuntimeError` otherwise.
pub fn api_error(e: &(dyn std::error::Error + 'static), bad_input: bool) -> PyErr {
    let message = vena_api::message(e);
    if bad_input {
        PyValueError::new_err(message)
    } else {
        PyRuntimeError::new_err(message)
    }
}

/// Any serialisable value as Python objects, through its JSON form.
pub fn serialised<'py>(
    py: Python<'py>,
    value: &impl serde::Serialize,
) -> PyResult<Bound<'py, PyAny>> {
    let value = serde_json::to_value(value).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    to_py(py, &value)
}

/// A whole-number keyword taken as a Python int (`i128`: a negative one is not PyO3's
/// `OverflowError`) and checked to be a `u64`: out of range is `ValueError`, naming the CLI's
/// flag as every bad input does.
pub fn whole(name: &str, value: i128) -> PyResult<u64> {
    u64::try_from(value).map_err(|_| {
        PyValueError::new_err(format!(
            "--{name} {value} is out of range: must be 0..{} (a whole number)",
            u64::MAX
        ))
    })
}
