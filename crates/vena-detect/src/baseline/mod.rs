//! Published baselines of change detection, applied to vessel entry, for the benchmark on
//! labelled traces (`vena evaluate --traces`). They are not in the [`DetectorKind`](crate::DetectorKind)
//! registry: the controller runs only vena's own detectors; these are yardsticks.
//!
//! - [`DerivativeDetector`] (`derivative`): a threshold on the force's time derivative, the
//!   simplest kind of data-driven puncture detector, a family compared on ex vivo insertions in
//!   "Enhancing needle puncture detection using high-pass filtering and diffuse
//!   reflectance", Front. Robot. AI 12 (2025), doi 10.3389/frobt.2025.1429327.
//! - [`CusumDetector`] (`cusum`): two-sided CUSUM of the force increments (Page 1954,
//!   "Continuous inspection schemes", Biometrika 41:100-115), alarming on the downward side.
//! - [`BocpdDetector`] (`bocpd`): Bayesian online change-point detection of the force increments
//!   (Adams & MacKay 2007, arXiv:0710.3742), firing when a new segment starts on a drop.
//!
//! Every baseline knows nothing of depth (as published, none has a depth gate), arms at the
//! first sample whose force reaches `contact_force_n`, latches after firing like vena's
//! detectors, and reports its event against the largest force since contact.
//!
//! # Defaults
//!
//! The defaults were chosen on simulated *training* traces (rabbit-ear at 20 Hz and at 1 kHz,
//! seed [`TRAINING_SEED`], disjoint from every benchmark seed the project uses), by the grid
//! search `cargo run --release -p vena-lab --example tune_baselines`: each baseline's grid
//! point with the best F1 at 50 ms tolerance, summed over both rates. They were never tuned on a
//! benchmark set. The grids and the chosen values are in `docs/detection.md`.

pub mod bocpd;
pub mod cusum;
pub mod derivative;

use std::fmt;
use std::str::FromStr;

pub use bocpd::{Bocpd, BocpdConfig, BocpdDetector};
pub use cusum::{Cusum, CusumConfig, CusumDetector};
pub use derivative::{DerivativeConfig, DerivativeDetector};

use crate::registry::ConfigError;
use crate::{EntryDetector, EntryEvent};

/// Seed of the simulated training traces the baselines' defaults were chosen on. A benchmark
/// set must use another seed (`vena evaluate --write-traces` refuses this one).
pub const TRAINING_SEED: u64 = 0x7EA1_0001;

/// The published baselines.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Baseline {
    /// [`DerivativeDetector`].
    Derivative,
    /// [`CusumDetector`].
    Cusum,
    /// [`BocpdDetector`].
    Bocpd,
}

impl Baseline {
    /// Every baseline.
    pub const ALL: [Self; 3] = [Self::Derivative, Self::Cusum, Self::Bocpd];

    /// The name.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Derivative => DerivativeDetector::NAME,
            Self::Cusum => CusumDetector::NAME,
            Self::Bocpd => BocpdDetector::NAME,
        }
    }

    /// A fresh detector with the default parameters.
    ///
    /// # Errors
    /// Never with the defaults; [`ConfigError`] is kept for the signature's sake.
    pub fn build(self) -> Result<Box<dyn EntryDetector>, ConfigError> {
        Ok(match self {
            Self::Derivative => Box::new(DerivativeDetector::new(DerivativeConfig::default())?),
            Self::Cusum => Box::new(CusumDetector::new(CusumConfig::default())?),
            Self::Bocpd => Box::new(BocpdDetector::new(BocpdConfig::default())?),
        })
    }
}

impl FromStr for Baseline {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| format!("unknown baseline `{s}`"))
    }
}

impl fmt::Display for Baseline {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The contact gate and the peak since contact, shared by the baselines.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Contact {
    contact_force_n: f64,
    in_contact: bool,
    peak_force_n: f64,
    peak_t_s: f64,
}

impl Contact {
    pub(crate) const fn new(contact_force_n: f64) -> Self {
        Self {
            contact_force_n,
            in_contact: false,
            peak_force_n: f64::NEG_INFINITY,
            peak_t_s: f64::NAN,
        }
    }

    /// Whether the detector was in contact *before* this sample; then records the sample.
    pub(crate) fn was_in_contact(&mut self, force_n: f64) -> bool {
        let before = self.in_contact;
        self.in_contact |= force_n >= self.contact_force_n;
        before
    }

    /// Records the sample in the peak (call after a sample that did not fire).
    pub(crate) fn track_peak(&mut self, t_s: f64, force_n: f64) {
        if self.in_contact && force_n >= self.peak_force_n {
            self.peak_force_n = force_n;
            self.peak_t_s = t_s;
        }
    }

    /// The event on this sample, measured against the peak since contact.
    pub(crate) fn event(&self, t_s: f64, force_n: f64) -> EntryEvent {
        EntryEvent::new(t_s, force_n, self.peak_force_n, self.peak_t_s)
    }
}

pub(crate) fn check_positive(field: &'static str, value: f64) -> Result<(), ConfigError> {
    crate::registry::check_range(
        field,
        value,
        value > 0.0 && value.is_finite(),
        "finite and > 0",
    )
}
