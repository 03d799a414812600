//! A named detector on a trace (`vena detect`, `vena.detect`).

use vena_detect::{DetectorConfig, DetectorKind, EntryDetector, EntryEvent, ForceSample};

use crate::input::{ApiError, InputError, check};

/// The detector named `name` (`paper`, `sudden-drop`, `default`), gated at the vein's depth
/// `vein_depth_mm` (vertical, from contact) when given.
pub fn detector(
    name: &str,
    vein_depth_mm: Option<f64>,
) -> Result<(DetectorKind, Box<dyn EntryDetector>), InputError> {
    let kind = DetectorKind::from_name(name).map_err(|e| InputError(format!("--detector: {e}")))?;
    if let Some(x) = vein_depth_mm
        && !(x.is_finite() && x.abs() <= 1000.0)
    {
        return Err(InputError(format!(
            "--vein-depth-mm {x} is out of range: must be finite, -1000..1000 mm"
        )));
    }
    let detector = kind
        .build(&DetectorConfig {
            planned_depth_m: vein_depth_mm.map(|x| x * 1e-3),
        })
        .map_err(|e| InputError(e.to_string()))?;
    Ok((kind, detector))
}

/// The predictive detector (`vena detect --predictive`): the default rule fed only the
/// samples inside the window of the vessel wall that the model-based predictor fits, planned on
/// the nominal subject of `profile` (a built-in name or a TOML file) at `pitch_deg` and
/// `speed_mm_s` (the profile's when not given), its vein's upper wall at `vein_depth_mm`
/// (vertical, from contact; the nominal one's when not given) and its centre a nominal radius
/// below.
///
/// # Errors
/// [`ApiError`]: a flag out of range, a profile that does not load or hold, a plan whose path
/// misses the planned vein.
pub fn predictive_detector(
    profile: &str,
    pitch_deg: Option<f64>,
    speed_mm_s: Option<f64>,
    vein_depth_mm: Option<f64>,
) -> Result<vena_predict::PredictiveDetector, ApiError> {
    check("pitch", pitch_deg, &vena_sim::limits::PITCH_DEG)?;
    check("speed", speed_mm_s, &vena_sim::limits::SPEED_MM_S)?;
    check("vein-depth-mm", vein_depth_mm, &VEIN_DEPTH_MM)?;
    let overrides = vena_sim::InsertionOverrides {
        pitch_deg,
        speed_mm_s,
        ..vena_sim::InsertionOverrides::default()
    };
    let setup = vena_sim::Profile::load(profile)?
        .setup(&overrides)
        .map_err(|source| ApiError::Setup {
            profile: profile.to_owned(),
            source,
        })?;
    let vessel = &setup.scenario.vessel;
    let wall_m = vein_depth_mm.map_or(vessel.centre_depth - vessel.outer_radius, |x| x * 1e-3);
    let plan = vena_predict::Plan::for_planned_vein(
        &setup.scenario,
        wall_m + vessel.outer_radius,
        setup.speed,
    )
    .map_err(|e| InputError(format!("--predictive on profile '{profile}': {e}")))?;
    vena_predict::PredictiveDetector::new(
        plan,
        vena_predict::PredictorConfig::default(),
        vena_detect::SuddenDropConfig::default(),
    )
    .map_err(|e| InputError(e.to_string()).into())
}

/// The planned depth of a vein's upper wall a predictive plan accepts, in mm.
const VEIN_DEPTH_MM: vena_sim::limits::Limit = vena_sim::limits::Limit {
    lo: 0.0,
    hi: 45.0,
    unit: "mm",
};

/// The entries detector `name` finds in `samples`.
pub fn detect(
    name: &str,
    vein_depth_mm: Option<f64>,
    samples: &[ForceSample],
) -> Result<(DetectorKind, Vec<EntryEvent>), InputError> {
    let (kind, mut d) = detector(name, vein_depth_mm)?;
    Ok((kind, vena_detect::run_detector(d.as_mut(), samples)))
}

/// A trace given as columns (time in s, axial force in N, depth in mm), read as `vena detect`
/// reads a CSV file, with the same checks and messages: the columns are written as CSV with
/// every number in full (the shortest text that reads back as the same number) and read back,
/// so row `i` is the file's line `i + 2`. Columns of different lengths are refused.
pub fn trace_from_columns(
    t_s: &[f64],
    fz_n: &[f64],
    depth_mm: Option<&[f64]>,
) -> Result<Vec<ForceSample>, ApiError> {
    use std::fmt::Write as _;
    let lengths = |what: &str, n: usize| {
        InputError(format!(
            "{what} has {n} values and t_s {}: the columns must be as long",
            t_s.len()
        ))
    };
    if fz_n.len() != t_s.len() {
        return Err(lengths("fz_n", fz_n.len()).into());
    }
    if let Some(d) = depth_mm
        && d.len() != t_s.len()
    {
        return Err(lengths("depth_mm", d.len()).into());
    }
    let mut csv = String::with_capacity(t_s.len() * 48 + 32);
    csv.push_str(if depth_mm.is_some() {
        "t_s,fz_n,depth_mm\n"
    } else {
        "t_s,fz_n\n"
    });
    for (i, (t, f)) in t_s.iter().zip(fz_n).enumerate() {
        // Writing to a String cannot fail.
        let _ = match depth_mm {
            Some(d) => writeln!(csv, "{t},{f},{}", d[i]),
            None => writeln!(csv, "{t},{f}"),
        };
    }
    Ok(vena_detect::read_trace(csv.as_bytes())?)
}
