//! Identifies a profile's free parameters from a lab's own force traces (`vena fit`).
//!
//! A trace is force against insertion depth (the vertical depth of the tip, as `trace.csv` and
//! the store record it: feed = depth / sin(pitch)), or force against time with the feed speed
//! (feed = V (t - t0)). Only the part where the feed advances is used: a closed-loop trial stops
//! and withdraws after its detection.
//!
//! The model of a trace is the plant of the base profile at its insertion (pitch, roll, speed),
//! fed to each sample's feed; the skin's contact in the trace is not known exactly (a recorded
//! depth counts from the *detected* contact, after the force has begun to rise), so each trace
//! has its own contact offset, fitted with the parameters and reported. The fit minimises the
//! sum of squared force residuals over every sample with CMA-ES ([`vena_fit::cmaes`], fixed
//! seed: deterministic).
//!
//! Uncertainty: a residual block bootstrap ([`BOOTSTRAP_REPLICATES`] refits from the optimum
//! of the model's forces plus the residuals resampled in blocks, fixed seeds); each estimate's
//! uncertainty is the standard deviation of its refits. The curvature at the optimum cannot
//! serve alone: a rupture load moves only where the force drops, between two samples, so the
//! residuals do not change under a small step of it; every value on that plateau fits as well,
//! and its width w adds w / sqrt(12) (uniform) to the bootstrap's spread. The curvature (Gauss-Newton J^T J by
//! central differences of 1%) still finds the directions the data cannot see at all (only
//! mu x k of the friction enters the force, say): a parameter along one has no uncertainty, and
//! its pair is reported as indistinguishable, as is a pair whose refits correlate beyond
//! [`INDISTINGUISHABLE`].

use serde::Serialize;
use vena_detect::ForceSample;
use vena_fit::calibrate::{ParamError, fit_params, get_param, set_param};
use vena_fit::cmaes::{CmaesConfig, minimise, symmetric_eigen};
use vena_sim::table2::Columns;
use vena_sim::{InsertionOverrides, Plant, Profile};

/// How the uncertainties are computed, as reports say it.
pub const UNCERTAINTY: &str = "residual block bootstrap: 24 refits (blocks of 10 samples, fixed seeds), sd of the estimates, \
     combined with the uniform sd of the plateau a parameter moving only an event between two samples has; \
     a parameter along a direction of singular curvature (Gauss-Newton J^T J) has none";

/// Most samples of one trace that the fit compares: a longer trace's advancing part is
/// decimated to every k-th sample (k the smallest stride that keeps at most this many). The
/// model is the plant at each sample's feed, so it is evaluated only there: the fit's cost is
/// then bounded whatever the trace's length, and reading and preparing the trace is linear in
/// it. What decimation loses: an event (a rupture's drop) is located to within k samples of
/// the trace, as a trace sampled k times slower would locate it; the peak and the drop checks
/// use every sample.
pub const MAX_FIT_SAMPLES: usize = 2000;

/// The stages a fit reports progress by: the main fit's CMA-ES runs (its restarts) and the
/// bootstrap's refits.
pub const STAGES: u64 = 3 + BOOTSTRAP_REPLICATES as u64;

/// How long the feed may stay still before the advancing part is over, in s (a hold after
/// the detection; a fast trace's depth repeats for a few samples only).
pub const HOLD_S: f64 = 0.02;

/// Half the window the feed speed is measured over at each sample, in s.
pub const SPEED_WINDOW_S: f64 = 0.002;

/// Fewest samples of a usable trace (in its advancing part, from contact on).
pub const MIN_SAMPLES: usize = 20;

/// |correlation| above which two estimates are reported as indistinguishable.
pub const INDISTINGUISHABLE: f64 = 0.95;

/// The parameters fitted when `--free` is not given: the vessel wall's rupture load and
/// stiffness, and the friction on the shaft (mu_k) in the layers above.
pub const DEFAULT_FREE: [&str; 3] = [
    "vessel.wall.rupture_force_n",
    "vessel.wall.modulus_factor",
    "friction.kinetic_coefficient",
];

/// One recorded trace.
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    /// A name for reports (the file, `trial 3`).
    pub name: String,
    /// The samples, in time order.
    pub samples: Vec<ForceSample>,
}

/// Why a trace cannot be used.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Unusable {
    /// Neither a depth on every sample nor the feed speed.
    #[error(
        "it has no depth column (or a sample without depth) and no feed speed was given (--speed-mm-s)"
    )]
    NoFeed,
    /// Too few samples where the feed advances.
    #[error("too short: {samples} samples where the feed advances (at least {MIN_SAMPLES})")]
    TooShort {
        /// Samples found.
        samples: usize,
    },
    /// The force never rises above its unloaded level.
    #[error(
        "no contact found: the force never rises {threshold_n:.3} N above its first samples' level"
    )]
    NoContact {
        /// The rise looked for, in N.
        threshold_n: f64,
    },
    /// The force does not drop after its peak.
    #[error(
        "no rupture: the force does not drop after its peak of {peak_n:.3} N (by at least {min_drop_pct}%)"
    )]
    NoRupture {
        /// The peak, in N.
        peak_n: f64,
        /// The drop looked for, in percent of the peak.
        min_drop_pct: f64,
    },
}

/// Why a fit could not run.
#[derive(Debug, thiserror::Error)]
pub enum TraceFitError {
    /// A trace is unusable.
    #[error("{trace}: {reason}")]
    Unusable {
        /// The trace's name.
        trace: String,
        /// Why.
        reason: Unusable,
    },
    /// A free parameter is not one of the profile's.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The profile cannot take the insertion.
    #[error("the profile cannot take this insertion")]
    Model(#[source] vena_model::ModelError),
    /// No trace, or no free parameter.
    #[error("{0}")]
    Nothing(&'static str),
}

impl TraceFitError {
    /// Whether the user's input is at fault: always (the traces, the keys, the profile).
    pub fn is_bad_input(&self) -> bool {
        true
    }
}

/// An estimate.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Estimate {
    /// The TOML key.
    pub key: String,
    /// The base profile's value (the fit's start).
    pub start: f64,
    /// The estimate.
    pub value: f64,
    /// Its standard error (curvature at the optimum); `None` when the data cannot identify it.
    pub sd: Option<f64>,
}

/// The residual of one trace.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TraceResidual {
    /// The trace's name.
    pub name: String,
    /// Samples compared (after decimation: see `stride`).
    pub samples: usize,
    /// Every how many samples of the trace's advancing part one was compared (1: all; more
    /// for a trace longer than [`MAX_FIT_SAMPLES`]).
    pub stride: usize,
    /// RMS residual, in N.
    pub rmse_n: f64,
    /// The trace's peak force, in N.
    pub peak_n: f64,
    /// RMSE relative to the peak.
    pub relative: f64,
    /// The fitted skin contact, in mm of feed from the trace's zero.
    pub contact_mm: f64,
}

/// Two parameters the data cannot tell apart.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Confounded {
    /// One key.
    pub a: String,
    /// The other.
    pub b: String,
    /// The correlation of their estimates (NaN when J^T J is singular along them).
    pub correlation: f64,
}

/// The result of a fit.
#[derive(Clone, Debug, Serialize)]
pub struct TraceFit {
    /// The base profile with the estimates.
    #[serde(skip)]
    pub profile: Profile,
    /// The estimates, in the order of the free keys.
    pub estimates: Vec<Estimate>,
    /// Per trace.
    pub traces: Vec<TraceResidual>,
    /// Over every sample: RMSE in N.
    pub rmse_n: f64,
    /// Over every sample: RMSE relative to the largest peak.
    pub relative: f64,
    /// Pairs the data cannot tell apart.
    pub confounded: Vec<Confounded>,
    /// Objective evaluations.
    pub evaluations: usize,
    /// How the uncertainties were computed.
    pub uncertainty: &'static str,
}

/// What a fit is told besides the traces.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FitOptions {
    /// The keys to fit (default [`DEFAULT_FREE`]).
    pub free: Vec<String>,
    /// Feed speed, mm/s: the traces are force against time (default: against depth, the speed
    /// from the depth's slope in time).
    pub speed_mm_s: Option<f64>,
    /// The insertion (pitch, roll ...) the traces were recorded at; unset: the profile's.
    pub overrides: InsertionOverrides,
}

/// A trace turned into feed and force, its usable part.
#[derive(Clone, Debug)]
struct Prepared {
    name: String,
    /// Time, s.
    t: Vec<f64>,
    /// Feed from the trace's zero, m.
    feed: Vec<f64>,
    /// Force, N.
    force: Vec<f64>,
    /// Feed speed at each sample, m/s.
    speed: Vec<f64>,
    /// The median speed, m/s: the insertion's.
    nominal_speed: f64,
    /// Feed at the first sample past the contact threshold, m.
    contact_guess: f64,
    peak: f64,
    /// Every how many samples one was kept ([`MAX_FIT_SAMPLES`]).
    stride: usize,
}

/// The usable part of `trace` at pitch `pitch` (rad).
fn prepare(trace: &Trace, pitch: f64, speed_mm_s: Option<f64>) -> Result<Prepared, Unusable> {
    let s = &trace.samples;
    let t0 = s.first().map_or(0.0, |x| x.t_s);
    let feed: Vec<f64> = match speed_mm_s {
        Some(v) => s.iter().map(|x| v * 1e-3 * (x.t_s - t0)).collect(),
        None => s
            .iter()
            .map(|x| x.depth_m.map(|d| d / pitch.sin()))
            .collect::<Option<_>>()
            .ok_or(Unusable::NoFeed)?,
    };
    // The advancing part: from the first sample that moves on to the last rise before the
    // feed goes back or holds still for HOLD_S (an axis accelerates first, and stops after a
    // detection). Equal feeds in a row are still advancing: a fast trace's depth, written to
    // 0.1 um, repeats between samples.
    let start = (1..feed.len())
        .find(|&i| feed[i] > feed[i - 1])
        .map_or(feed.len(), |i| i - 1);
    let mut end = (start + 1).min(feed.len());
    let mut last_rise = start;
    while end < feed.len() && feed[end] >= feed[end - 1] {
        if feed[end] > feed[end - 1] {
            last_rise = end;
        } else if s[end].t_s - s[last_rise].t_s > HOLD_S {
            break;
        }
        end += 1;
    }
    let end = (last_rise + 1).max((start + 1).min(feed.len()));
    if end - start < MIN_SAMPLES {
        return Err(Unusable::TooShort {
            samples: end - start,
        });
    }
    let t: Vec<f64> = s[start..end].iter().map(|x| x.t_s).collect();
    let force: Vec<f64> = s[start..end].iter().map(|x| x.force_n).collect();
    let feed = feed[start..end].to_vec();
    let end = feed.len();
    // The speed at each sample: the feed's central difference (forward, backward at the ends)
    // over SPEED_WINDOW_S either side (one sample at least), widened until the feed differs
    // across it: a fast trace's repeated depths would make a one-sample difference jump
    // between 0 and twice the speed.
    let dt = (t[end - 1] - t[0]) / (end - 1).max(1) as f64;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)] // a few samples
    let w0 = if dt > 0.0 {
        ((SPEED_WINDOW_S / dt).round() as usize).max(1)
    } else {
        1
    };
    let speed: Vec<f64> = (0..end)
        .map(|i| {
            let mut w = w0;
            loop {
                let (a, b) = (i.saturating_sub(w), (i + w).min(end - 1));
                let wider = a > 0 || b < end - 1;
                if feed[b] > feed[a] || !wider {
                    return (feed[b] - feed[a]) / (t[b] - t[a]);
                }
                w += 1;
            }
        })
        .collect();
    // Contact: a rise of 10 sd of the first samples (at least 20 mN) above their level.
    let head = &force[..8.min(force.len())];
    let level = head.iter().sum::<f64>() / head.len() as f64;
    let sd = (head.iter().map(|f| (f - level).powi(2)).sum::<f64>() / head.len() as f64).sqrt();
    let threshold_n = (10.0 * sd).max(0.02);
    let Some(contact) = force.iter().position(|f| f - level > threshold_n) else {
        return Err(Unusable::NoContact { threshold_n });
    };
    if end - contact < MIN_SAMPLES {
        return Err(Unusable::TooShort {
            samples: end - contact,
        });
    }
    let (i_peak, peak) =
        force.iter().enumerate().fold(
            (0, f64::NEG_INFINITY),
            |b, (i, &f)| if f > b.1 { (i, f) } else { b },
        );
    let min_drop_pct = 10.0;
    let after = force[i_peak..]
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    if peak - after < (min_drop_pct / 100.0 * (peak - level)).max(threshold_n) {
        return Err(Unusable::NoRupture {
            peak_n: peak,
            min_drop_pct,
        });
    }
    let mut sorted = speed.clone();
    sorted.sort_by(f64::total_cmp);
    let stride = end.div_ceil(MAX_FIT_SAMPLES).max(1);
    let every = |v: Vec<f64>| -> Vec<f64> { v.into_iter().step_by(stride).collect() };
    Ok(Prepared {
        name: trace.name.clone(),
        contact_guess: feed[contact],
        nominal_speed: sorted[sorted.len() / 2],
        t: every(t),
        feed: every(feed),
        force: every(force),
        speed: every(speed),
        peak,
        stride,
    })
}

/// The bounds of a free key: the calibration's when it fits that key, else 0 to 4 times the
/// base value (or 0..1 for a zero value).
fn bounds(key: &str, start: f64) -> (f64, f64) {
    fit_params(Columns::Simulation)
        .iter()
        .find(|p| p.key == key)
        .map_or((0.0, if start > 0.0 { 4.0 * start } else { 1.0 }), |p| {
            (p.lo, p.hi)
        })
}

/// The model's force at each sample of `trace` on `profile`, the skin at feed `contact`.
fn model_force(
    profile: &Profile,
    overrides: &InsertionOverrides,
    trace: &Prepared,
    contact: f64,
) -> Option<Vec<f64>> {
    let mut o = *overrides;
    o.speed_mm_s = Some(trace.nominal_speed * 1e3);
    let setup = profile.setup(&o).ok()?;
    let mut plant = Plant::new(&setup.scenario);
    Some(
        (0..trace.feed.len())
            .map(|i| {
                plant
                    .advance(trace.t[i], trace.feed[i] - contact, trace.speed[i])
                    .axial
            })
            .collect(),
    )
}

/// A free parameter: its key, the base value and its bounds.
#[derive(Clone, Debug)]
struct Free {
    key: String,
    start: f64,
    lo: f64,
    hi: f64,
}

/// The fit's unknowns: the free parameters, then one contact per trace (m), all in the unit
/// cube.
struct Unknowns {
    params: Vec<Free>,
    /// (lo, hi) of each trace's contact, m.
    contacts: Vec<(f64, f64)>,
}

impl Unknowns {
    fn decode(&self, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let unit = |u: f64| {
            let u = u.rem_euclid(2.0);
            if u > 1.0 { 2.0 - u } else { u }
        };
        let n = self.params.len();
        let values = self
            .params
            .iter()
            .zip(x)
            .map(|(p, &u)| p.lo + (p.hi - p.lo) * unit(u))
            .collect();
        let contacts = self
            .contacts
            .iter()
            .zip(&x[n..])
            .map(|(&(lo, hi), &u)| lo + (hi - lo) * unit(u))
            .collect();
        (values, contacts)
    }
}

/// What the residuals depend on besides the unknowns.
#[derive(Clone, Copy)]
struct Problem<'a> {
    base: &'a Profile,
    options: &'a FitOptions,
    traces: &'a [Prepared],
    keys: &'a [Free],
}

/// The residuals (measured - model) of every trace, concatenated; `None` when the profile
/// cannot take a value.
fn residuals(problem: &Problem<'_>, values: &[f64], contacts: &[f64]) -> Option<Vec<f64>> {
    let Problem {
        base,
        options,
        traces,
        keys,
    } = *problem;
    let mut profile = base.clone();
    for (p, &v) in keys.iter().zip(values) {
        set_param(&mut profile, &p.key, v).ok()?;
    }
    let mut out = Vec::new();
    for (t, &c) in traces.iter().zip(contacts) {
        let model = model_force(&profile, &options.overrides, t, c)?;
        out.extend(t.force.iter().zip(&model).map(|(m, f)| m - f));
    }
    Some(out)
}

/// Fits `options.free` of `base` to `traces`.
pub fn fit_traces(
    base: &Profile,
    traces: &[Trace],
    options: &FitOptions,
) -> Result<TraceFit, TraceFitError> {
    fit_traces_with_progress(base, traces, options, &|| {})
}

/// [`fit_traces`], calling `progress` after each of its [`STAGES`].
pub fn fit_traces_with_progress(
    base: &Profile,
    traces: &[Trace],
    options: &FitOptions,
    progress: &(dyn Fn() + Sync),
) -> Result<TraceFit, TraceFitError> {
    if traces.is_empty() {
        return Err(TraceFitError::Nothing("no trace to fit"));
    }
    let free: Vec<String> = if options.free.is_empty() {
        DEFAULT_FREE.iter().map(|k| (*k).to_string()).collect()
    } else {
        options.free.clone()
    };
    let mut params = Vec::with_capacity(free.len());
    for key in free {
        let start = get_param(base, &key)?;
        let (lo, hi) = bounds(&key, start);
        params.push(Free { key, start, lo, hi });
    }
    let setup = base
        .setup(&options.overrides)
        .map_err(TraceFitError::Model)?;
    let pitch = setup.scenario.pose.pitch;
    let prepared: Vec<Prepared> = traces
        .iter()
        .map(|t| {
            prepare(t, pitch, options.speed_mm_s).map_err(|reason| TraceFitError::Unusable {
                trace: t.name.clone(),
                reason,
            })
        })
        .collect::<Result<_, _>>()?;
    let unknowns = Unknowns {
        contacts: prepared
            .iter()
            .map(|t| (t.contact_guess - 3e-3, t.contact_guess + 0.5e-3))
            .collect(),
        params,
    };
    let mut x0: Vec<f64> = unknowns
        .params
        .iter()
        .map(|p| ((p.start - p.lo) / (p.hi - p.lo)).clamp(0.0, 1.0))
        .collect();
    x0.extend(std::iter::repeat_n(0.5, prepared.len()));
    let problem = Problem {
        base,
        options,
        traces: &prepared,
        keys: &unknowns.params,
    };
    let cost = |x: &[f64]| -> f64 {
        let (values, contacts) = unknowns.decode(x);
        residuals(&problem, &values, &contacts)
            .map_or(f64::INFINITY, |r| r.iter().map(|e| e * e).sum())
    };
    let config = CmaesConfig {
        sigma0: 0.2,
        max_evaluations: 2500 + 500 * x0.len(),
        restarts: 2,
        seed: 7,
        tol_x: 1e-6,
    };
    let m = minimise(&cost, &x0, &config, &progress);
    let (values, contacts) = unknowns.decode(&m.x);
    let keys = &unknowns.params;
    let Some(r) = residuals(&problem, &values, &contacts) else {
        return Err(TraceFitError::Nothing(
            "the profile cannot take any value the fit tried",
        ));
    };
    let (flagged, event_only, mut confounded) = singular_directions(&problem, &values, &contacts);
    let replicates = bootstrap(&problem, &unknowns, &m.x, &r, progress);
    let (mut sd, correlated) = spread(keys, &replicates);
    // An event between two samples: any value on the plateau fits as well (uniform over it).
    for (j, s) in sd.iter_mut().enumerate() {
        if event_only[j] {
            let w = plateau(&problem, &values, &contacts, j);
            *s = (*s * *s + w * w / 12.0).sqrt();
        }
    }
    for c in correlated {
        if !confounded.iter().any(|d| d.a == c.a && d.b == c.b) {
            confounded.push(c);
        }
    }
    let sds: Vec<Option<f64>> = sd
        .iter()
        .zip(&flagged)
        .map(|(&s, &f)| (!f && s.is_finite()).then_some(s))
        .collect();
    let mut profile = base.clone();
    for (p, &v) in keys.iter().zip(&values) {
        set_param(&mut profile, &p.key, v)?;
    }
    let mut offset = 0;
    let per_trace: Vec<TraceResidual> = prepared
        .iter()
        .zip(&contacts)
        .map(|(t, &c)| {
            let e = &r[offset..offset + t.force.len()];
            offset += t.force.len();
            let rmse = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
            TraceResidual {
                name: t.name.clone(),
                samples: e.len(),
                stride: t.stride,
                rmse_n: rmse,
                peak_n: t.peak,
                relative: rmse / t.peak,
                contact_mm: c * 1e3,
            }
        })
        .collect();
    let rmse_n = (r.iter().map(|x| x * x).sum::<f64>() / r.len() as f64).sqrt();
    let peak = prepared.iter().map(|t| t.peak).fold(0.0, f64::max);
    Ok(TraceFit {
        profile,
        estimates: keys
            .iter()
            .zip(&values)
            .zip(&sds)
            .map(|((p, &v), &sd)| Estimate {
                key: p.key.clone(),
                start: p.start,
                value: v,
                sd,
            })
            .collect(),
        traces: per_trace,
        rmse_n,
        relative: rmse_n / peak,
        confounded,
        evaluations: m.evaluations,
        uncertainty: UNCERTAINTY,
    })
}

/// Which free parameters lie along a direction the residuals do not change in (J^T J
/// singular there, from the Gauss-Newton curvature at the optimum), and the pairs of them.
/// A parameter whose Jacobian column is zero moves only events between samples (a rupture
/// load): it is left to the bootstrap.
fn singular_directions(
    problem: &Problem<'_>,
    values: &[f64],
    contacts: &[f64],
) -> (Vec<bool>, Vec<bool>, Vec<Confounded>) {
    let keys = problem.keys;
    let n = keys.len();
    let mut columns: Vec<Vec<f64>> = Vec::with_capacity(n);
    for (j, p) in keys.iter().enumerate() {
        let h = (0.01 * values[j].abs()).max(1e-4 * (p.hi - p.lo));
        let at = |sign: f64| {
            let mut v = values.to_vec();
            v[j] += sign * h;
            residuals(problem, &v, contacts).unwrap_or_default()
        };
        let (plus, minus) = (at(1.0), at(-1.0));
        columns.push(if plus.len() == minus.len() {
            plus.iter()
                .zip(&minus)
                .map(|(p, m)| (p - m) / (2.0 * h))
                .collect()
        } else {
            Vec::new()
        });
    }
    let live: Vec<usize> = (0..n)
        .filter(|&j| columns[j].iter().any(|x| *x != 0.0))
        .collect();
    let k = live.len();
    let mut corr = vec![0.0; k * k];
    for (a, &ja) in live.iter().enumerate() {
        for (b, &jb) in live.iter().enumerate() {
            let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>();
            let (ca, cb) = (&columns[ja], &columns[jb]);
            corr[a * k + b] = dot(ca, cb) / (dot(ca, ca) * dot(cb, cb)).sqrt();
        }
    }
    let (lambda, vecs) = symmetric_eigen(&corr, k);
    let mut flagged = vec![false; n];
    let mut confounded = Vec::new();
    for (m, &l) in lambda.iter().enumerate() {
        // The scaled J^T J has unit diagonal: an eigenvalue this small is a direction the data
        // cannot see.
        if l > 1e-8 {
            continue;
        }
        let members: Vec<usize> = (0..k).filter(|&a| vecs[a * k + m].abs() > 0.1).collect();
        for (i, &a) in members.iter().enumerate() {
            flagged[live[a]] = true;
            for &b in &members[i + 1..] {
                confounded.push(Confounded {
                    a: keys[live[a]].key.clone(),
                    b: keys[live[b]].key.clone(),
                    correlation: f64::NAN,
                });
            }
        }
    }
    let event_only: Vec<bool> = (0..n).map(|j| !live.contains(&j)).collect();
    (flagged, event_only, confounded)
}

/// The width of the plateau around `values[j]` on which the residuals do not change at all (a
/// parameter that moves only an event between two samples, such as a rupture load): found by
/// doubling a step out to each side until a residual changes, then bisecting; at most 50% of
/// the value or of the range each way.
fn plateau(problem: &Problem<'_>, values: &[f64], contacts: &[f64], j: usize) -> f64 {
    let keys = problem.keys;
    let here = residuals(problem, values, contacts).unwrap_or_default();
    let same = |v: f64| {
        let mut x = values.to_vec();
        x[j] = v;
        residuals(problem, &x, contacts).is_some_and(|r| r == here)
    };
    let p = &keys[j];
    let reach = (0.5 * values[j].abs()).max(0.01 * (p.hi - p.lo));
    let edge = |sign: f64| {
        let (mut inside, mut h) = (0.0, 0.005 * reach);
        while h <= reach && same(values[j] + sign * h) {
            inside = h;
            h *= 2.0;
        }
        let mut outside = h.min(reach);
        for _ in 0..12 {
            let mid = 0.5 * (inside + outside);
            if same(values[j] + sign * mid) {
                inside = mid;
            } else {
                outside = mid;
            }
        }
        inside
    };
    edge(1.0) + edge(-1.0)
}

/// Replicates of the residual bootstrap.
pub const BOOTSTRAP_REPLICATES: usize = 24;

/// Samples per block of the residual bootstrap (the residuals of a quantised, drifting sensor
/// are correlated over a few samples).
const BOOTSTRAP_BLOCK: usize = 10;

/// Residual block bootstrap around the optimum `x`: the model's forces plus the residuals
/// resampled in blocks (fixed seeds), refitted from `x`. The estimates of every replicate.
fn bootstrap(
    problem: &Problem<'_>,
    unknowns: &Unknowns,
    x: &[f64],
    r: &[f64],
    progress: &(dyn Fn() + Sync),
) -> Vec<Vec<f64>> {
    let traces = problem.traces;
    use rand::{RngExt, SeedableRng};
    use rayon::prelude::*;
    (0..BOOTSTRAP_REPLICATES as u64)
        .into_par_iter()
        .map(|rep| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1000 + rep);
            let mut offset = 0;
            let resampled: Vec<Prepared> = traces
                .iter()
                .map(|t| {
                    let len = t.force.len();
                    let e = &r[offset..offset + len];
                    offset += len;
                    let mut force = t.force.clone();
                    let blocks = len.div_ceil(BOOTSTRAP_BLOCK);
                    for b in 0..blocks {
                        let from = rng.random_range(0..len.saturating_sub(BOOTSTRAP_BLOCK).max(1));
                        for i in 0..BOOTSTRAP_BLOCK {
                            let at = b * BOOTSTRAP_BLOCK + i;
                            if at < len {
                                // measured = model + residual: the model is measured - residual.
                                force[at] = t.force[at] - e[at] + e[(from + i).min(len - 1)];
                            }
                        }
                    }
                    Prepared { force, ..t.clone() }
                })
                .collect();
            let cost = |y: &[f64]| -> f64 {
                let (v, c) = unknowns.decode(y);
                let problem = Problem {
                    traces: &resampled,
                    ..*problem
                };
                residuals(&problem, &v, &c).map_or(f64::INFINITY, |r| r.iter().map(|e| e * e).sum())
            };
            let config = CmaesConfig {
                sigma0: 0.02,
                max_evaluations: 600 + 150 * x.len(),
                restarts: 0,
                seed: 2000 + rep,
                tol_x: 1e-6,
            };
            let m = minimise(&cost, x, &config, &|| {});
            progress();
            unknowns.decode(&m.x).0
        })
        .collect()
}

/// Standard deviations of the bootstrap estimates and pairs correlated beyond
/// [`INDISTINGUISHABLE`].
fn spread(keys: &[Free], replicates: &[Vec<f64>]) -> (Vec<f64>, Vec<Confounded>) {
    let n = keys.len();
    let b = replicates.len().max(2) as f64;
    let mean: Vec<f64> = (0..n)
        .map(|j| replicates.iter().map(|r| r[j]).sum::<f64>() / b)
        .collect();
    let cov = |i: usize, j: usize| {
        replicates
            .iter()
            .map(|r| (r[i] - mean[i]) * (r[j] - mean[j]))
            .sum::<f64>()
            / (b - 1.0)
    };
    let sd: Vec<f64> = (0..n).map(|j| cov(j, j).sqrt()).collect();
    let mut confounded = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let rho = cov(i, j) / (sd[i] * sd[j]);
            if rho.abs() > INDISTINGUISHABLE {
                confounded.push(Confounded {
                    a: keys[i].key.clone(),
                    b: keys[j].key.clone(),
                    correlation: rho,
                });
            }
        }
    }
    (sd, confounded)
}
