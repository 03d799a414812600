//! The bodies of the API's replies that are not records: typed, so each has one shape and its
//! field names are written once (the records' bodies are `vena_store`'s own types).

use serde::Serialize;
use vena_sim::table2::{PaperRow, VenaRow};

/// Any refused request: `{"error": why}`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ErrorReply<'a> {
    /// Why, in words.
    pub error: &'a str,
}

/// `GET /api/status`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StatusReply {
    /// The running trial's id, if one runs.
    pub running: Option<i64>,
    /// The pages (and other clients) watching the running trial's live stream.
    pub watching: Option<usize>,
    /// The last trial's id this console started, if any.
    pub last: Option<i64>,
}

/// The devices a console drives: their URLs as given.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DevicesReply<'a> {
    /// The force sensor's URL.
    pub sensor: &'a str,
    /// The feed's URL.
    pub feed: &'a str,
}

/// `GET /api/options`: what `POST /api/runs` takes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OptionsReply<'a> {
    /// The profiles' names.
    pub profiles: Vec<&'a str>,
    /// The profile a run takes when it names none.
    pub default_profile: &'a str,
    /// The detectors' names.
    pub detectors: Vec<&'static str>,
    /// The detector a run takes when it names none.
    pub default_detector: &'static str,
    /// The devices, when the console drives devices (none: the simulated rig).
    pub devices: Option<DevicesReply<'a>>,
}

/// `POST /api/runs`: the trial started.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StartedReply {
    /// Its id.
    pub id: i64,
}

/// `POST /api/runs/{id}/stop`: the stop was raised.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StopReply {
    /// The trial's id.
    pub id: i64,
    /// Always `requested`: the supervisor acts on it at its next cycle.
    pub stop: &'static str,
}

/// One row of Table 2: the paper's and vena's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Table2Row {
    /// The paper's row.
    pub paper: PaperRow,
    /// vena's, under the same conditions.
    pub vena: VenaRow,
}

/// `GET /api/report/table2`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Table2Reply {
    /// The profile simulated.
    pub profile: String,
    /// The rows, in the paper's order.
    pub rows: Vec<Table2Row>,
}
