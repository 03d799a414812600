//! `vena.Store`: a trial database, read as `vena trials` reads it.

use std::path::PathBuf;
use std::sync::Mutex;

use numpy::PyArray1;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{api_error, serialised};

/// A sample's optional field.
type Field = fn(&vena_store::RecordedSample) -> Option<f64>;

/// A trial database (`vena.db`), opened read-only and never created, as `vena trials` opens
/// it: a missing file or one that is not vena's raises `ValueError` with the CLI's message.
#[pyclass(module = "vena")]
#[derive(Debug)]
pub struct Store {
    /// The store (an SQLite connection: used by one thread at a time).
    inner: Mutex<vena_store::Store>,
    path: PathBuf,
}

impl Store {
    fn with<T: Send>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&vena_store::Store) -> Result<T, vena_store::StoreError> + Send,
    ) -> PyResult<T> {
        py.detach(|| {
            let store = self
                .inner
                .lock()
                .map_err(|_| PyRuntimeError::new_err("the store's lock was poisoned"))?;
            f(&store).map_err(|e| api_error(&e, e.is_bad_input()))
        })
    }
}

#[pymethods]
impl Store {
    /// Opens the database at `path`.
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let store = py
            .detach(|| vena_api::store::open_for_reading(&path))
            .map_err(|e| api_error(&e, e.is_bad_input()))?;
        Ok(Self {
            inner: Mutex::new(store),
            path,
        })
    }

    /// The trials, newest first, that match every filter given (exact values; an unknown
    /// kind or outcome raises `ValueError`): a list of dicts as `vena trials list --json`'s
    /// `trials`.
    #[pyo3(signature = (kind = None, outcome = None, profile = None, label = None))]
    fn trials<'py>(
        &self,
        py: Python<'py>,
        kind: Option<&str>,
        outcome: Option<&str>,
        profile: Option<String>,
        label: Option<String>,
    ) -> PyResult<Bound<'py, PyAny>> {
        use vena_store::{Named, TrialKind, TrialOutcome};
        let name_error = |e: vena_store::ParseNameError| api_error(&e, true);
        let filter = vena_store::TrialFilter {
            kind: kind
                .map(TrialKind::from_name)
                .transpose()
                .map_err(name_error)?,
            outcome: outcome
                .map(TrialOutcome::from_name)
                .transpose()
                .map_err(name_error)?,
            profile,
            label,
        };
        let rows = self.with(py, |s| s.list(&filter))?;
        serialised(py, &rows)
    }

    /// One trial, whole but for its samples, as `vena trials show ID --json`.
    fn show<'py>(&self, py: Python<'py>, id: i64) -> PyResult<Bound<'py, PyAny>> {
        let summary = self.with(py, |s| s.show(id))?;
        serialised(py, &summary)
    }

    /// A trial's samples, in order, as numpy arrays: `t_s` (s), `fz_n` (N), and, NaN where
    /// the store has none, `depth_mm`, `fx_n`, `fy_n` (N), `tx_nmm`, `ty_nmm`, `tz_nmm`
    /// (N mm), `axis_mm` and `command_mm_s`; and `phase`, a list (None where it has none):
    /// the values of `vena trials export ID --json`.
    fn samples<'py>(&self, py: Python<'py>, id: i64) -> PyResult<Bound<'py, PyDict>> {
        let samples = self.with(py, |s| s.samples(id))?;
        let out = PyDict::new(py);
        let column = |f: fn(&vena_store::RecordedSample) -> f64| -> Vec<f64> {
            samples.iter().map(f).collect()
        };
        out.set_item("t_s", PyArray1::from_vec(py, column(|s| s.t_s)))?;
        out.set_item("fz_n", PyArray1::from_vec(py, column(|s| s.fz_n)))?;
        let optional: [(&str, Field); 8] = [
            ("depth_mm", |s| s.depth_mm),
            ("fx_n", |s| s.fx_n),
            ("fy_n", |s| s.fy_n),
            ("tx_nmm", |s| s.tx_nmm),
            ("ty_nmm", |s| s.ty_nmm),
            ("tz_nmm", |s| s.tz_nmm),
            ("axis_mm", |s| s.axis_mm),
            ("command_mm_s", |s| s.command_mm_s),
        ];
        for (name, field) in optional {
            let values = samples
                .iter()
                .map(|s| field(s).unwrap_or(f64::NAN))
                .collect();
            out.set_item(name, PyArray1::from_vec(py, values))?;
        }
        let phases: Vec<Option<&str>> = samples.iter().map(|s| s.phase.as_deref()).collect();
        out.set_item("phase", phases)?;
        Ok(out)
    }

    fn __repr__(&self) -> String {
        format!("vena.Store({:?})", self.path.display().to_string())
    }
}
