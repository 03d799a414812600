//! vena's default entry rule gated by the predicted window: `vena detect --predictive`.

use vena_detect::{
    ConfigError, EntryDetector, EntryEvent, ForceSample, SuddenDropConfig, SuddenDropDetector,
};

use crate::plan::Plan;
use crate::predictor::{Prediction, Predictor, PredictorConfig, Sample};

/// The sudden-drop rule (its thresholds as the default's) fed only the samples inside the
/// predictor's window of the vessel wall: a drop far from the predicted wall never stops.
/// Samples without a depth cannot be placed and are not fed.
#[derive(Clone, Debug)]
pub struct PredictiveDetector {
    predictor: Predictor,
    inner: SuddenDropDetector,
}

impl PredictiveDetector {
    /// For `plan`, with the sudden-drop thresholds of `rule` (its depth gate is replaced by the
    /// window).
    ///
    /// # Errors
    /// The rule's [`ConfigError`].
    pub fn new(
        plan: Plan,
        config: PredictorConfig,
        rule: SuddenDropConfig,
    ) -> Result<Self, ConfigError> {
        let rule = SuddenDropConfig {
            planned_depth_m: None,
            ..rule
        };
        Ok(Self {
            predictor: Predictor::new(plan, config),
            inner: SuddenDropDetector::new(rule)?,
        })
    }

    /// The predictor's last prediction.
    pub fn prediction(&self) -> Prediction {
        self.predictor.prediction()
    }
}

impl EntryDetector for PredictiveDetector {
    fn name(&self) -> &'static str {
        "predictive"
    }

    fn update(&mut self, s: &ForceSample) -> Option<EntryEvent> {
        let depth = s.depth_m.filter(|d| d.is_finite())?;
        let p = self.predictor.update(&Sample {
            t_s: s.t_s,
            depth_m: depth,
            force_n: s.force_n,
            lateral_n: None,
        });
        if p.in_window(depth) {
            self.inner.update(s)
        } else {
            None
        }
    }

    fn reset(&mut self) {
        self.predictor.reset();
        self.inner.reset();
    }
}
