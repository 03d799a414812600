//! `vena` for Python: the simulator, the detectors, the evaluation of detectors, a closed-loop
//! trial on the simulated rig (`run`, through the CLI's trial session) and the trial store, through the functions the `vena` CLI calls (`vena_api`), so the same inputs give the
//! same numbers. Bad input raises `ValueError` with the CLI's message (it names the CLI's flag,
//! the keyword of the same name here); the work runs with the GIL released.

mod convert;
mod run;
mod store;

use numpy::{AllowTypeChange, PyArray1, PyArrayLike1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use convert::{api_error, to_py};

/// One open-loop insertion, as `vena simulate --json`: a dict with its keys (the pose, the
/// seed, the summary: `peak_force_n`, `drop_pct`, `entry_time_s`, `outcome`, `ruptures`, ...;
/// no files are written, so no `trace_csv` and `force_svg`) and `trace`, a dict of numpy arrays
/// named and in the units of `trace.csv` at full precision (`t_s`, `depth_mm`, `feed_mm`,
/// `fx_n` ... `fz_n`, `tx_nmm` ... `tz_nmm`, `true_fz_n`) and the lists `stage` and `layer`.
#[pyfunction]
#[pyo3(signature = (profile = vena_sim_default_profile(), pitch_deg = None, yaw_deg = None, roll_deg = None, speed_mm_s = None, rate_hz = None, seed = 1))]
#[allow(clippy::too_many_arguments)] // the CLI's flags, as keywords
fn simulate<'py>(
    py: Python<'py>,
    profile: String,
    pitch_deg: Option<f64>,
    yaw_deg: Option<f64>,
    roll_deg: Option<f64>,
    speed_mm_s: Option<f64>,
    rate_hz: Option<f64>,
    seed: i128,
) -> PyResult<Bound<'py, PyDict>> {
    let seed = convert::whole("seed", seed)?;
    let pose = vena_api::simulate::Pose {
        profile,
        pitch_deg,
        yaw_deg,
        roll_deg,
        speed_mm_s,
        rate_hz,
    };
    let (report, columns) = py
        .detach(|| {
            let simulation = vena_api::simulate::simulate(&pose, seed)?;
            let report = serde_json::to_value(simulation.report())
                .map_err(|e| vena_api::InputError(e.to_string()))?;
            Ok::<_, vena_api::ApiError>((report, simulation.columns()))
        })
        .map_err(|e| api_error(&e, e.is_bad_input()))?;
    let out = to_py(py, &report)?.cast_into::<PyDict>()?;
    let trace = PyDict::new(py);
    let [fx, fy, fz] = columns.force_n;
    let [tx, ty, tz] = columns.torque_nmm;
    for (name, values) in [
        ("t_s", columns.t_s),
        ("depth_mm", columns.depth_mm),
        ("feed_mm", columns.feed_mm),
        ("fx_n", fx),
        ("fy_n", fy),
        ("fz_n", fz),
        ("tx_nmm", tx),
        ("ty_nmm", ty),
        ("tz_nmm", tz),
        ("true_fz_n", columns.true_fz_n),
        ("impedance_ohm", columns.impedance_ohm),
    ] {
        trace.set_item(name, PyArray1::from_vec(py, values))?;
    }
    trace.set_item("stage", columns.stage)?;
    trace.set_item("layer", columns.layer)?;
    out.set_item("trace", trace)?;
    Ok(out)
}

/// The CLI's default profile.
fn vena_sim_default_profile() -> String {
    vena_api::simulate::DEFAULT_PROFILE.to_string()
}

/// The entries a detector finds in a trace, as `vena detect --json`'s `events`, each with
/// `kind` `"detection"`: `t_s`, `force_n`, `peak_force_n`, `peak_t_s`, `drop_pct`. `t_s` in s,
/// `fz_n` in N and `depth_mm` (vertical depth, optional) are arrays or sequences of the same
/// length, checked as `vena detect` checks a CSV trace (row i is the file's line i + 2).
#[pyfunction]
#[pyo3(signature = (t_s, fz_n, detector = "default", depth_mm = None, vein_depth_mm = None))]
fn detect<'py>(
    py: Python<'py>,
    t_s: PyArrayLike1<'py, f64, AllowTypeChange>,
    fz_n: PyArrayLike1<'py, f64, AllowTypeChange>,
    detector: &str,
    depth_mm: Option<PyArrayLike1<'py, f64, AllowTypeChange>>,
    vein_depth_mm: Option<f64>,
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let t_s = t_s.as_array().to_vec();
    let fz_n = fz_n.as_array().to_vec();
    let depth_mm = depth_mm.map(|d| d.as_array().to_vec());
    let detector = detector.to_string();
    let events = py
        .detach(|| {
            // The detector is checked first, as `vena detect` checks it before the trace.
            let (_, mut d) = vena_api::detect::detector(&detector, vein_depth_mm)?;
            let samples = vena_api::detect::trace_from_columns(&t_s, &fz_n, depth_mm.as_deref())?;
            Ok::<_, vena_api::ApiError>(vena_detect::run_detector(d.as_mut(), &samples))
        })
        .map_err(|e| api_error(&e, e.is_bad_input()))?;
    events
        .iter()
        .map(|e| {
            // The record's event (no axis: a trace has none).
            let event = vena_store::Event::Detection {
                t_s: e.t_s,
                axis_mm: None,
                force_n: e.force_n,
                peak_force_n: e.peak_force_n,
                peak_t_s: e.peak_t_s,
                drop_pct: e.drop_pct,
            };
            let value = serde_json::to_value(&event)
                .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
            to_py(py, &value)
        })
        .collect()
}

/// Detectors on an open-loop simulated cohort against the ground truth, as `vena evaluate
/// --json` (a dict of the same keys). Runs in parallel, with the GIL released.
#[pyfunction]
#[pyo3(signature = (profile = "rabbit-ear".to_string(), trials = 1000, seed = 1, detectors = vec!["default".to_string()], rate_hz = None, pitch_deg = None, speed_mm_s = None, depth_bias_mm = 0.0))]
#[allow(clippy::too_many_arguments)] // the CLI's flags, as keywords
fn evaluate<'py>(
    py: Python<'py>,
    profile: String,
    trials: i128,
    seed: i128,
    detectors: Vec<String>,
    rate_hz: Option<f64>,
    pitch_deg: Option<f64>,
    speed_mm_s: Option<f64>,
    depth_bias_mm: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let (trials, seed) = (
        convert::whole("trials", trials)?,
        convert::whole("seed", seed)?,
    );
    let request = vena_api::evaluate::EvaluateRequest {
        profile,
        trials,
        seed,
        detectors,
        rate_hz,
        pitch_deg,
        speed_mm_s,
        depth_bias_mm,
    };
    let value = py
        .detach(|| {
            let evaluation = vena_api::evaluate::evaluate(&request, &|| {})?;
            serde_json::to_value(evaluation).map_err(|e| vena_api::InputError(e.to_string()).into())
        })
        .map_err(|e: vena_api::ApiError| api_error(&e, e.is_bad_input()))?;
    to_py(py, &value)
}

/// The built-in profiles: a list of dicts with `name` and `description`, as `vena profiles`.
#[pyfunction]
fn profiles(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    let value = serde_json::to_value(vena_api::profiles::profiles())
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    to_py(py, &value)
}

/// The module `vena`.
#[pymodule]
#[pyo3(name = "vena")]
fn vena_py(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(detect, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(profiles, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_class::<store::Store>()?;
    Ok(())
}
