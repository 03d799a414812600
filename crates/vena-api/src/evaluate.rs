//! Detectors on an open-loop simulated cohort, against the ground truth (`vena evaluate`,
//! `vena.evaluate`).

use vena_detect::DetectorKind;
use vena_lab::evaluation::{
    Evaluation, EvaluationConfig, MAX_TRIALS, PREDICTIVE, evaluate_with_progress,
};
use vena_sim::{InsertionOverrides, Profile};

use crate::input::{ApiError, InputError, check, check_rate};

/// What to evaluate: the values of `vena evaluate`'s flags.
#[derive(Clone, Debug, PartialEq)]
pub struct EvaluateRequest {
    /// A built-in profile's name or a TOML file (default: `rabbit-ear`).
    pub profile: String,
    /// Number of simulated subjects (default: 1000; 1..=`MAX_TRIALS`).
    pub trials: u64,
    /// Seed of the cohort (default: 1).
    pub seed: u64,
    /// The detectors' names, side by side (default: `default`); `predictive` adds the
    /// predictive detector, reported last.
    pub detectors: Vec<String>,
    /// Sensor sample rate, in Hz [default: the profile's].
    pub rate_hz: Option<f64>,
    /// Pitch, in deg [default: the profile's].
    pub pitch_deg: Option<f64>,
    /// Feed speed, in mm/s [default: the profile's].
    pub speed_mm_s: Option<f64>,
    /// Error of the vein depth the detectors are told, in mm (default: 0; -10..10).
    pub depth_bias_mm: f64,
}

impl Default for EvaluateRequest {
    fn default() -> Self {
        Self {
            profile: "rabbit-ear".into(),
            trials: 1000,
            seed: 1,
            detectors: vec!["default".into()],
            rate_hz: None,
            pitch_deg: None,
            speed_mm_s: None,
            depth_bias_mm: 0.0,
        }
    }
}

impl EvaluateRequest {
    /// The evaluation's configuration, each value checked.
    pub fn config(&self) -> Result<EvaluationConfig, InputError> {
        let trials = usize::try_from(self.trials)
            .ok()
            .filter(|n| (1..=MAX_TRIALS).contains(n))
            .ok_or_else(|| {
                InputError(format!(
                    "--trials {} is out of range: must be 1..={MAX_TRIALS}",
                    self.trials
                ))
            })?;
        // `predictive` is the predictive detector (`vena_predict`), reported after the others.
        let predictive = self.detectors.iter().any(|name| name == PREDICTIVE);
        let detectors = self
            .detectors
            .iter()
            .filter(|name| *name != PREDICTIVE)
            .map(|name| {
                DetectorKind::from_name(name)
                    .map_err(|e| InputError(format!("--detector: {e}, {PREDICTIVE}")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        if !(self.depth_bias_mm.is_finite() && self.depth_bias_mm.abs() <= 10.0) {
            return Err(InputError(format!(
                "--depth-bias-mm {} is out of range: must be -10..10 mm",
                self.depth_bias_mm
            )));
        }
        Ok(EvaluationConfig {
            trials,
            seed: self.seed,
            detectors,
            depth_bias: self.depth_bias_mm * 1e-3,
            predictive,
            ..EvaluationConfig::default()
        })
    }

    /// The pose's overrides, each checked.
    pub fn overrides(&self) -> Result<InsertionOverrides, InputError> {
        check_rate(self.rate_hz)?;
        check("pitch", self.pitch_deg, &vena_sim::limits::PITCH_DEG)?;
        check("speed", self.speed_mm_s, &vena_sim::limits::SPEED_MM_S)?;
        Ok(InsertionOverrides {
            pitch_deg: self.pitch_deg,
            speed_mm_s: self.speed_mm_s,
            rate_hz: self.rate_hz,
            ..InsertionOverrides::default()
        })
    }
}

/// Runs the evaluation (in parallel), calling `on_trial` after each subject.
pub fn evaluate(
    request: &EvaluateRequest,
    on_trial: &(dyn Fn() + Sync),
) -> Result<Evaluation, ApiError> {
    let config = request.config()?;
    let overrides = request.overrides()?;
    let profile = Profile::load(&request.profile)?;
    evaluate_with_progress(&profile, &overrides, &config, on_trial).map_err(|e| match e {
        // The set-up's checks are the flags' (pitch, speed, rate): the user's input.
        vena_lab::EvaluationError::Setup(source) => ApiError::Setup {
            profile: request.profile.clone(),
            source,
        },
        other => InputError(other.to_string()).into(),
    })
}
