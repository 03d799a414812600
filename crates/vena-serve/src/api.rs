//! The routes: the page, its assets, and the JSON API for scripts (README "Console").

use std::convert::Infallible;
use std::sync::Arc;

use axum::Json;
use axum::Router;
use axum::extract::rejection::JsonRejection;
use axum::extract::{DefaultBodyLimit, Path, Query, State};
use axum::http::{StatusCode, header};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use futures_util::stream::{self, StreamExt};
use serde::Deserialize;
use tokio::sync::broadcast::error::RecvError;
use vena_store::{RecordedSample, Store, StoreError, TrialFilter, TrialMetrics};

use crate::console::{Console, StartError};
use crate::live::{Hub, LiveEnd, LiveEvent, Subscription};
use crate::options::RunOptions;
use crate::replies::{
    DevicesReply, ErrorReply, OptionsReply, StartedReply, StatusReply, StopReply,
};
use crate::security::{Security, guard};

/// How long the overlay's image may take to read and draw.
pub const IMAGE_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(10);

/// The largest request body, in bytes.
pub const MAX_BODY_BYTES: usize = 16 * 1024;

/// The console's router.
pub fn router(console: Arc<Console>, security: Security) -> Router {
    // The routes whose answer costs memory in proportion to a trial or an image, a few at once.
    let heavy = Router::new()
        .route("/api/trials/{id}/samples", get(samples))
        .route("/api/trials/{id}/export.csv", get(export_csv))
        .route("/api/trials/{id}/export.json", get(export_json))
        .route("/api/trials/{id}/overlay.png", get(overlay))
        .route("/api/trials/{id}/figure.svg", get(figure))
        .route("/api/report/table2", get(table2))
        .route("/api/runs", post(start))
        .layer(axum::middleware::from_fn_with_state(
            crate::heavy::Heavy::default(),
            crate::heavy::limit,
        ));
    Router::new()
        .route("/", get(crate::assets::index))
        .route("/assets/{name}", get(crate::assets::asset))
        .route("/api/status", get(status))
        .route("/api/options", get(options))
        .route("/api/trials", get(list))
        .route("/api/trials/{id}", get(show))
        .merge(heavy)
        .route("/api/runs/{id}/stop", post(stop))
        .route("/api/runs/{id}/events", get(events))
        .layer(DefaultBodyLimit::max(MAX_BODY_BYTES))
        .layer(axum::middleware::from_fn(json_errors))
        .layer(axum::middleware::from_fn_with_state(security, guard))
        .with_state(console)
}

/// An error answer: a status and `{"error": "..."}`.
#[derive(Debug)]
pub struct ApiError(StatusCode, String);

impl ApiError {
    /// The answer `status` with `message` as its `error`.
    pub fn new(status: StatusCode, message: String) -> Self {
        Self(status, message)
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        (self.0, Json(ErrorReply { error: &self.1 })).into_response()
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> Self {
        let status = match e {
            StoreError::NoTrial(_) => StatusCode::NOT_FOUND,
            _ => StatusCode::INTERNAL_SERVER_ERROR,
        };
        ApiError(status, e.to_string())
    }
}

type ApiResult = Result<Response, ApiError>;

/// A trial's id in the path, refused in the API's words (`/api/trials/abc`: 400, JSON).
#[derive(Debug)]
struct Id(i64);

impl<S: Send + Sync> axum::extract::FromRequestParts<S> for Id {
    type Rejection = ApiError;

    async fn from_request_parts(
        parts: &mut axum::http::request::Parts,
        state: &S,
    ) -> Result<Self, ApiError> {
        let Path(raw) = Path::<String>::from_request_parts(parts, state)
            .await
            .map_err(|e| ApiError(StatusCode::BAD_REQUEST, in_our_words(&e.body_text())))?;
        raw.parse::<i64>().map(Id).map_err(|_| {
            let shown: String = raw.chars().take(40).collect();
            ApiError(
                StatusCode::BAD_REQUEST,
                format!("'{shown}' is not a trial id: an id is a whole number (`GET /api/trials` lists them)"),
            )
        })
    }
}

/// A rejection's text (axum's, serde's) in the API's words: the names of the server's Rust
/// types ("expected struct RunOptions with 9 elements") are not the client's business.
pub fn in_our_words(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(at) = rest.find("struct ") {
        out.push_str(&rest[..at]);
        let after = &rest[at + "struct ".len()..];
        let name_end = after
            .find(|c: char| !(c.is_alphanumeric() || c == '_'))
            .unwrap_or(after.len());
        if name_end == 0 {
            out.push_str("struct ");
            rest = after;
            continue;
        }
        let mut tail = &after[name_end..];
        // serde's " with 9 elements" (or "1 element") after the type's name.
        if let Some(t) = tail.strip_prefix(" with ") {
            let digits = t.find(|c: char| !c.is_ascii_digit()).unwrap_or(t.len());
            let t2 = &t[digits..];
            if digits > 0
                && let Some(t3) = t2
                    .strip_prefix(" elements")
                    .or_else(|| t2.strip_prefix(" element"))
            {
                tail = t3;
            }
        }
        out.push_str("a JSON object");
        rest = tail;
    }
    out.push_str(rest);
    // serde's names of number types ("expected f64") in JSON's words.
    for (rust, json) in [
        ("expected f64", "expected a number"),
        ("expected f32", "expected a number"),
        ("expected i64", "expected a whole number"),
        ("expected u64", "expected a whole number (0 or more)"),
        ("expected i32", "expected a whole number"),
        ("expected u32", "expected a whole number (0 or more)"),
        ("expected usize", "expected a whole number (0 or more)"),
    ] {
        out = out.replace(rust, json);
    }
    out
}

/// Every error answer of the API as `{"error": "..."}`: those the routes make already are;
/// axum's own (an unknown route, a method not allowed, a body too large) are made so here,
/// their text in the API's words.
async fn json_errors(request: axum::extract::Request, next: axum::middleware::Next) -> Response {
    let api = request.uri().path().starts_with("/api/");
    let response = next.run(request).await;
    let status = response.status();
    let is_json = response
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("application/json"));
    if !api || is_json || !(status.is_client_error() || status.is_server_error()) {
        return response;
    }
    let (parts, body) = response.into_parts();
    let text = axum::body::to_bytes(body, 64 * 1024)
        .await
        .map(|b| String::from_utf8_lossy(&b).trim().to_owned())
        .unwrap_or_default();
    let text = if text.is_empty() {
        status.canonical_reason().unwrap_or("error").to_lowercase()
    } else {
        in_our_words(&text)
    };
    let mut answer = ApiError(status, text).into_response();
    // Keep what the answer said besides its body (`Allow` on a 405, `Retry-After`).
    for (name, value) in &parts.headers {
        if name != header::CONTENT_TYPE && name != header::CONTENT_LENGTH {
            answer.headers_mut().append(name, value.clone());
        }
    }
    answer
}

/// Runs `f` on the store, read-only, off the async threads.
async fn with_store<T: Send + 'static>(
    console: &Console,
    f: impl FnOnce(&Store) -> Result<T, StoreError> + Send + 'static,
) -> Result<T, ApiError> {
    let db = console.db().to_owned();
    tokio::task::spawn_blocking(move || f(&Store::open_read_only(&db)?))
        .await
        .map_err(|e| ApiError(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?
        .map_err(ApiError::from)
}

async fn status(State(console): State<Arc<Console>>) -> Json<StatusReply> {
    let last = console.last();
    let running = last.as_ref().filter(|t| t.running());
    Json(StatusReply {
        running: running.map(|t| t.id),
        watching: running.map(|t| t.hub.clients()),
        last: last.map(|t| t.id),
    })
}

async fn options(State(console): State<Arc<Console>>) -> Response {
    let p = console.profiles();
    Json(OptionsReply {
        profiles: p.names(),
        default_profile: p.default_name(),
        detectors: vena_detect::DetectorKind::valid_names(),
        default_detector: vena_detect::DetectorKind::DEFAULT.name(),
        devices: console.devices().map(|w| DevicesReply {
            sensor: &w.sensor_url,
            feed: &w.feed_url,
        }),
    })
    .into_response()
}

/// The filters of `GET /api/trials`, as `vena trials list` has them.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ListQuery {
    kind: Option<String>,
    outcome: Option<String>,
    profile: Option<String>,
    label: Option<String>,
    /// The most rows of one page: 1..[`MAX_PAGE`] (default: [`DEFAULT_PAGE`]).
    limit: Option<usize>,
    /// Only trials with an id below it (the `next` of the page before).
    before: Option<i64>,
    /// The token may come in the query (the page's address).
    #[serde(rename = "token")]
    _token: Option<String>,
}

/// The rows of one page of `GET /api/trials` when `limit` is not given.
pub const DEFAULT_PAGE: usize = 100;

/// The most rows of one page of `GET /api/trials`.
pub const MAX_PAGE: usize = 1000;

async fn list(
    State(console): State<Arc<Console>>,
    query: Result<Query<ListQuery>, axum::extract::rejection::QueryRejection>,
) -> ApiResult {
    let Query(q) =
        query.map_err(|e| ApiError(StatusCode::BAD_REQUEST, in_our_words(&e.body_text())))?;
    let bad = |e: vena_store::ParseNameError| ApiError(StatusCode::BAD_REQUEST, e.to_string());
    let filter = TrialFilter {
        kind: q.kind.as_deref().map(str::parse).transpose().map_err(bad)?,
        outcome: q
            .outcome
            .as_deref()
            .map(str::parse)
            .transpose()
            .map_err(bad)?,
        profile: q.profile.filter(|p| !p.is_empty()),
        label: q.label.filter(|l| !l.is_empty()),
    };
    let limit = q.limit.unwrap_or(DEFAULT_PAGE);
    if !(1..=MAX_PAGE).contains(&limit) {
        return Err(ApiError(
            StatusCode::BAD_REQUEST,
            format!("limit {limit}: a page holds 1..{MAX_PAGE} trials (default {DEFAULT_PAGE})"),
        ));
    }
    // One row more than the page: whether a next page exists.
    let mut rows = with_store(&console, move |s| {
        s.list_page(&filter, q.before, Some(limit + 1))
    })
    .await?;
    let next = (rows.len() > limit).then(|| {
        rows.truncate(limit);
        rows.last().map(|r| r.id)
    });
    let page = TrialPage {
        trials: rows,
        next: next.flatten(),
    };
    Ok(Json(page).into_response())
}

async fn show(State(console): State<Arc<Console>>, Id(id): Id) -> ApiResult {
    let t = with_store(&console, move |s| s.show(id)).await?;
    let mut body = vena_store::echoed(&t)
        .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?;
    vena_store::echo_json(&mut body);
    Ok(Json(body).into_response())
}

/// The query of `GET /api/trials/{id}/samples`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SamplesQuery {
    /// One sample per this many s of trial time (the page's display period), in s; all when
    /// not given.
    period_s: Option<f64>,
    #[serde(rename = "token")]
    _token: Option<String>,
}

/// A column of `GET /api/trials/{id}/samples`: its name and its value in a sample.
type Column = (&'static str, fn(&RecordedSample) -> serde_json::Value);

/// The columns of `GET /api/trials/{id}/samples`.
const COLUMNS: [Column; 7] = [
    ("t_s", |s| s.t_s.into()),
    ("fz_n", |s| s.fz_n.into()),
    ("depth_mm", |s| s.depth_mm.into()),
    ("fx_n", |s| s.fx_n.into()),
    ("fy_n", |s| s.fy_n.into()),
    ("axis_mm", |s| s.axis_mm.into()),
    ("phase", |s| s.phase.as_deref().into()),
];

/// A trial's samples in columns, for its figure and for the page to fill in what it missed:
/// time (s), axial force (N), depth (mm), the forces across (N), the feed axis (mm), the
/// phase; `?period_s=` keeps one sample per period. Streamed: one pass over the record per
/// column, nothing of the trial held.
async fn samples(
    State(console): State<Arc<Console>>,
    Id(id): Id,
    query: Result<Query<SamplesQuery>, axum::extract::rejection::QueryRejection>,
) -> ApiResult {
    let Query(q) =
        query.map_err(|e| ApiError(StatusCode::BAD_REQUEST, in_our_words(&e.body_text())))?;
    let period_s = q.period_s.unwrap_or(0.0);
    if !(0.0..=60.0).contains(&period_s) {
        return Err(ApiError(
            StatusCode::BAD_REQUEST,
            format!(
                "period_s {}: 0..60 s (0: every sample)",
                vena_store::significant(period_s, 6)
            ),
        ));
    }
    with_store(&console, move |s| s.show(id).map(drop)).await?;
    let body = crate::stream::streamed(console.db().to_owned(), move |store, out| {
        write!(out, "{{\"id\":{id}")?;
        // A running trial grows between the passes: every column has the first pass's rows.
        let mut rows: Option<usize> = None;
        for (name, value) in COLUMNS {
            write!(out, ",\"{name}\":[")?;
            let (mut kept, mut next_t) = (0usize, f64::NEG_INFINITY);
            store.each_sample(id, |s| {
                if s.t_s < next_t || rows.is_some_and(|n| kept >= n) {
                    return Ok(());
                }
                next_t = s.t_s + period_s;
                if kept > 0 {
                    out.write_all(b",")?;
                }
                kept += 1;
                let mut v = value(&s);
                vena_store::echo_json(&mut v);
                serde_json::to_writer(&mut *out, &v).map_err(std::io::Error::other)?;
                Ok::<(), vena_store::ExportError>(())
            })?;
            rows.get_or_insert(kept);
            out.write_all(b"]")?;
        }
        out.write_all(b"}")?;
        Ok(())
    });
    Ok(([(header::CONTENT_TYPE, "application/json")], body).into_response())
}

fn attachment(id: i64, ext: &str, mime: &'static str, body: axum::body::Body) -> Response {
    (
        [
            (header::CONTENT_TYPE, mime.to_owned()),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"trial-{id}.{ext}\""),
            ),
        ],
        body,
    )
        .into_response()
}

/// `vena trials export ID`'s CSV, streamed as it is read.
async fn export_csv(State(console): State<Arc<Console>>, Id(id): Id) -> ApiResult {
    with_store(&console, move |s| s.show(id).map(drop)).await?;
    let body = crate::stream::streamed(console.db().to_owned(), move |store, mut out| {
        vena_store::write_samples_csv(store, id, &mut out)
    });
    Ok(attachment(id, "csv", "text/csv; charset=utf-8", body))
}

/// The whole trial and its samples, as JSON: `{"id", "trial", "samples"}`, streamed as it is
/// read.
async fn export_json(State(console): State<Arc<Console>>, Id(id): Id) -> ApiResult {
    let t = with_store(&console, move |s| s.show(id)).await?;
    let body = crate::stream::streamed(console.db().to_owned(), move |store, mut out| {
        let export = vena_store::TrialExport {
            id,
            trial: Some(vena_store::Echo(&t)),
            samples: vena_store::StoredSamples::new(store, id),
        };
        vena_store::write_trial_json(&export, false, &mut out)
    });
    Ok(attachment(id, "json", "application/json", body))
}

/// The overlay of the vein image a trial was planned from (`vena target --overlay-out`'s
/// picture), made again from the file if it is still the one recorded (its SHA-256).
async fn overlay(State(console): State<Arc<Console>>, Id(id): Id) -> ApiResult {
    use vena_runtime::ImagePlanError;
    let t = with_store(&console, move |s| s.show(id)).await?;
    let Some(ti) = t.config.target_image else {
        return Err(ApiError(
            StatusCode::NOT_FOUND,
            format!("trial {id} was not planned from a vein image"),
        ));
    };
    let (image, mm, sha) = (std::path::PathBuf::from(ti.image), ti.mm_per_px, ti.sha256);
    // The image is read as a regular file only, bounded (vena_vision's loader); the timeout
    // bounds the rest (a file system that does not answer), never a thread per request held.
    let job = tokio::task::spawn_blocking(move || {
        vena_runtime::image_plan::overlay_png(&image, mm, &sha)
    });
    let png = tokio::time::timeout(IMAGE_TIMEOUT, job)
        .await
        .map_err(|_| {
            ApiError(
                StatusCode::SERVICE_UNAVAILABLE,
                format!(
                    "the vein image of trial {id} was not read within {} s",
                    IMAGE_TIMEOUT.as_secs()
                ),
            )
        })?
        .map_err(|e| ApiError(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?
        .map_err(|e| {
            let status = match e {
                ImagePlanError::Changed { .. } => StatusCode::CONFLICT,
                _ => StatusCode::NOT_FOUND,
            };
            ApiError(status, e.to_string())
        })?;
    Ok(([(header::CONTENT_TYPE, "image/png")], png).into_response())
}

/// A trial's figure as `vena report` draws it (`vena_report::trial_figure`): the recorded force
/// with the peak, the detection and the stop marked, or an imported trace with the default
/// detector's event. Drawn off the async threads.
async fn figure(State(console): State<Arc<Console>>, Path(id): Path<i64>) -> ApiResult {
    let db = console.db().to_owned();
    let svg = tokio::task::spawn_blocking(move || {
        let store = Store::open_read_only(&db).map_err(ApiError::from)?;
        vena_report::trial_figure(&store, id)
            .map(|f| f.svg)
            .map_err(|e| match e {
                vena_report::ReportError::Store(e) => ApiError::from(e),
                e => {
                    // The error and its causes on one line.
                    let mut text = e.to_string();
                    let mut cause = std::error::Error::source(&e);
                    while let Some(c) = cause {
                        text.push_str(&format!(": {c}"));
                        cause = c.source();
                    }
                    ApiError(StatusCode::INTERNAL_SERVER_ERROR, text)
                }
            })
    })
    .await
    .map_err(|e| ApiError(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))??;
    Ok(([(header::CONTENT_TYPE, "image/svg+xml")], svg).into_response())
}

/// The profile of `GET /api/report/table2`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Table2Query {
    profile: Option<String>,
    #[serde(rename = "token")]
    _token: Option<String>,
}

/// Table 2, paper and vena side by side, as `vena report` and `vena sweep --table2` have it:
/// `paper-ansys` (the default) against the simulation columns, `pork-phantom` against the in
/// vitro ones. Computed once per profile (it is deterministic), off the async threads.
async fn table2(
    State(console): State<Arc<Console>>,
    query: Result<Query<Table2Query>, axum::extract::rejection::QueryRejection>,
) -> ApiResult {
    use vena_sim::table2::Columns;
    let Query(q) =
        query.map_err(|e| ApiError(StatusCode::BAD_REQUEST, in_our_words(&e.body_text())))?;
    let name = q.profile.unwrap_or_else(|| "paper-ansys".into());
    let columns = match name.as_str() {
        "paper-ansys" => Columns::Simulation,
        "pork-phantom" => Columns::InVitro,
        other => {
            return Err(ApiError(
                StatusCode::BAD_REQUEST,
                format!(
                    "profile '{other}' has no Table 2 columns of its own: the simulation \
                     columns are paper-ansys's, the in vitro ones pork-phantom's"
                ),
            ));
        }
    };
    let c = Arc::clone(&console);
    let rows = tokio::task::spawn_blocking(move || c.table2(&name, columns))
        .await
        .map_err(|e| ApiError(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?
        .map_err(|e| ApiError(StatusCode::INTERNAL_SERVER_ERROR, e))?;
    let rows = vena_store::echoed(rows.as_ref())
        .map_err(|e| ApiError(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?;
    Ok(Json(rows).into_response())
}

async fn start(
    State(console): State<Arc<Console>>,
    body: Result<Json<RunOptions>, JsonRejection>,
) -> ApiResult {
    let Json(options) = body.map_err(|e| ApiError(e.status(), in_our_words(&e.body_text())))?;
    let c = Arc::clone(&console);
    let started = tokio::task::spawn_blocking(move || c.start(&options).map(|t| t.id))
        .await
        .map_err(|e| ApiError(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?;
    match started {
        Ok(id) => Ok((StatusCode::CREATED, Json(StartedReply { id })).into_response()),
        Err(e) => {
            let status = match e {
                StartError::Busy(_) => StatusCode::CONFLICT,
                StartError::Options(_) => StatusCode::BAD_REQUEST,
                StartError::Devices(ref d) if d.is_bad_input() => StatusCode::BAD_REQUEST,
                StartError::Devices(_) => StatusCode::SERVICE_UNAVAILABLE,
                StartError::Recorder(_) | StartError::Thread(_) => {
                    StatusCode::INTERNAL_SERVER_ERROR
                }
            };
            Err(ApiError(status, e.to_string()))
        }
    }
}

/// The operator stop: raised on the trial's signal, which the runner hands to the supervisor.
async fn stop(State(console): State<Arc<Console>>, Id(id): Id) -> ApiResult {
    match console.live(id) {
        Some(t) if t.running() => {
            t.stop.request();
            Ok(Json(StopReply {
                id,
                stop: "requested",
            })
            .into_response())
        }
        Some(_) => Err(ApiError(
            StatusCode::CONFLICT,
            format!("trial {id} is not running"),
        )),
        None => Err(ApiError(
            StatusCode::NOT_FOUND,
            format!("trial {id} is not a trial this console is running"),
        )),
    }
}

fn sse_event(e: &LiveEvent) -> Result<Event, Infallible> {
    Ok(Event::default().event(e.kind).data(&e.data))
}

/// The Server-Sent Events of `sub`: the replay, then the live events until the `end` (a client
/// that lags behind the broadcast skips what it missed).
pub fn live_sse(sub: Subscription) -> Response {
    let replay = stream::iter(sub.replay).map(|e| sse_event(&e));
    let live = stream::unfold(sub.live, |rx| async move {
        let mut rx = rx?;
        loop {
            match rx.recv().await {
                Ok(e) => {
                    let next = (e.kind != "end").then_some(rx);
                    return Some((e, next));
                }
                Err(RecvError::Lagged(_)) => {}
                Err(RecvError::Closed) => return None,
            }
        }
    })
    .map(|e| sse_event(&e));
    Sse::new(replay.chain(live))
        .keep_alive(KeepAlive::default())
        .into_response()
}

/// The live events of a trial: those so far, then the live ones until its `end`. A finished
/// trial gets its `end` alone: the one this console ran last from its hub, any other from its
/// record (its samples and events are the record's: `GET /api/trials/{id}`, `/samples`).
async fn events(State(console): State<Arc<Console>>, Id(id): Id) -> ApiResult {
    if let Some(t) = console.live(id) {
        let mut sub = t.hub.subscribe();
        if sub.live.is_none() {
            sub.replay.retain(|e| e.kind == "end");
        }
        return Ok(live_sse(sub));
    }
    let t = with_store(&console, move |s| s.show(id)).await?;
    let metrics = TrialMetrics {
        outcome: t.row.outcome,
        ..t.metrics.unwrap_or_else(TrialMetrics::empty)
    };
    let hub = Hub::default();
    hub.send(LiveEvent::end(&LiveEnd {
        id,
        metrics,
        recorded: true,
        record_error: None,
        wall_s: None,
        trial_s: None,
    }));
    Ok(live_sse(hub.subscribe()))
}

/// One page of `GET /api/trials`: newest first, and the `before` of the next page (none on
/// the last).
#[derive(serde::Serialize)]
struct TrialPage {
    trials: Vec<vena_store::TrialRow>,
    next: Option<i64>,
}
