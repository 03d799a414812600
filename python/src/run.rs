//! `vena.run`: one closed-loop trial on the simulated rig, through the same run request
//! (`vena_api::run::RunRequest`, checked against the rig as the CLI and the console check it)
//! and the same trial session (`vena_runtime::Session`) as `vena run`; its report as a dict in
//! the record's shape (`Store.show`'s keys).

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde::Serialize;
use vena_api::run::{Naming, RunRequest};
use vena_control::{RigConfig, StopSignal};
use vena_rig::ClosedLoopConfig;
use vena_runtime::{Recording, Session, SessionError, SimRun, Source, TrialReport};
use vena_store::{Event, TrialConfig, TrialKind, TrialMetrics, TrialOutcome};

use crate::convert::{api_error, serialised};

/// What a run hands back: the record's keys (`Store.show`), with `id` none when not recorded.
#[derive(Serialize)]
struct RunRecord {
    id: Option<i64>,
    kind: TrialKind,
    label: Option<String>,
    profile: String,
    outcome: TrialOutcome,
    config: TrialConfig,
    metrics: TrialMetrics,
    events: Vec<Event>,
}

/// Why a run could not be made: the caller's input (ValueError), or the rig (RuntimeError).
#[derive(Debug)]
struct RunFailure {
    message: String,
    bad_input: bool,
}

impl std::fmt::Display for RunFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for RunFailure {}

fn bad(message: impl ToString) -> RunFailure {
    RunFailure {
        message: message.to_string(),
        bad_input: true,
    }
}

/// Checks `request`, prepares its trial on the simulated `rig` and runs it through the
/// session, recorded into `db` under `label` if given.
fn run_request(
    request: &RunRequest,
    rig: RigConfig,
    db: Option<PathBuf>,
    label: Option<String>,
) -> Result<RunRecord, RunFailure> {
    let checked = request.check(&rig, Naming::Keys).map_err(bad)?;
    let name = request
        .profile
        .as_deref()
        .unwrap_or(vena_api::run::RUN_PROFILE);
    let (profile, setup) =
        vena_api::simulate::load_setup(name, &checked.overrides).map_err(|e| RunFailure {
            bad_input: e.is_bad_input(),
            message: e.to_string(),
        })?;
    let config = ClosedLoopConfig {
        settings: checked.settings,
        response: checked.response,
        realtime: request.realtime.unwrap_or(false),
        rig,
        // The stages simulated, as `vena run`'s (their move takes none of the trial's time).
        stages: Some(vena_rig::SimStagesConfig::default()),
        ..ClosedLoopConfig::default()
    };
    let mut sim = SimRun::prepare(&profile, &setup, request.seed, config)
        .map_err(|e| bad(format!("the robot cannot make this insertion: {e}")))?;
    if let Some(image) = &request.target_image {
        let mm =
            vena_runtime::image_plan::mm_per_px("mm_per_px", request.mm_per_px).map_err(bad)?;
        sim.aim_at_image(image, mm).map_err(bad)?;
    } else if request.mm_per_px.is_some() {
        return Err(bad("mm_per_px is the scale of target_image: give both"));
    }
    sim.check().map_err(bad)?;
    let recording = match db {
        None => Recording::None,
        Some(path) => Recording::Store {
            store: vena_store::Store::open(&path).map_err(|e| RunFailure {
                bad_input: e.is_bad_input(),
                message: e.to_string(),
            })?,
            label: label.clone(),
        },
    };
    let meta = sim.meta(label);
    let report = Session::new(Source::Sim(Box::new(sim)), recording, StopSignal::new())
        .run()
        .map_err(|e| RunFailure {
            bad_input: matches!(&e, SessionError::Run { error, .. } if error.is_bad_input()),
            message: e.to_string(),
        })?;
    record_of(report, meta)
}

fn record_of(report: TrialReport, meta: vena_store::TrialMeta) -> Result<RunRecord, RunFailure> {
    if let Some(e) = report.record_error {
        return Err(RunFailure {
            message: format!("recording the trial failed: {e}"),
            bad_input: false,
        });
    }
    Ok(RunRecord {
        id: report.trial_id,
        kind: meta.kind,
        label: meta.label,
        profile: meta.profile.unwrap_or_default(),
        outcome: vena_runtime::trial_outcome(report.outcome),
        config: meta.config,
        metrics: report.metrics,
        events: report.events,
    })
}

/// One closed-loop trial on the simulated rig, as `vena run` makes it: the keywords are the
/// run request's (the console's `POST /api/runs` body), checked against the rig (`rig`: a rig
/// file, default the paper's robot); a bad value raises `ValueError` naming the keyword and its
/// range. Returns the trial as the store keeps it: `id` (none unless `db`), `kind`, `label`,
/// `profile`, `outcome`, `config`, `metrics` (`peak_force_n`, `detection_t_s`, ...) and
/// `events` (dicts with `kind` and `t_s`). With `db`, the trial is recorded there.
#[pyfunction]
#[pyo3(signature = (profile = None, pitch_deg = None, speed_mm_s = None, rate_hz = None, detector = None, seed = 0, max_force_n = None, advance_mm = None, response_s = None, target_image = None, mm_per_px = None, rig = None, db = None, label = None))]
#[allow(clippy::too_many_arguments)] // the run request's fields, as keywords
pub fn run<'py>(
    py: Python<'py>,
    profile: Option<String>,
    pitch_deg: Option<f64>,
    speed_mm_s: Option<f64>,
    rate_hz: Option<f64>,
    detector: Option<String>,
    seed: i128,
    max_force_n: Option<f64>,
    advance_mm: Option<f64>,
    response_s: Option<f64>,
    target_image: Option<PathBuf>,
    mm_per_px: Option<f64>,
    rig: Option<PathBuf>,
    db: Option<PathBuf>,
    label: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let seed = crate::convert::whole("seed", seed)?;
    let request = RunRequest {
        profile,
        pitch_deg,
        speed_mm_s,
        rate_hz,
        detector,
        seed,
        realtime: Some(false),
        target_image,
        mm_per_px,
        max_force_n,
        advance_mm,
        response_s,
        confirm: None,
    };
    let record = py
        .detach(|| {
            let rig = match &rig {
                Some(path) => RigConfig::load(path).map_err(|e| bad(format!("rig: {e}")))?,
                None => RigConfig::paper_robot(),
            };
            run_request(&request, rig, db, label)
        })
        .map_err(|e| api_error(&e, e.bad_input))?;
    serialised(py, &record)?
        .cast_into::<PyDict>()
        .map_err(Into::into)
}
