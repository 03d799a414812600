//! Bio-impedance at the needle tip: a second, independent channel of vessel entry.
//!
//! The needle's bare tip is the measuring electrode and a large skin electrode the return, as
//! with a standard needle in Sensors 2022, 22, 665; a concentric-electrode needle (Cheng et al.,
//! "A New Venous Entry Detection Method Based on Electrical Bio-impedance Sensing", 2018) tells
//! blood from tissue the same way, at [`FREQUENCY_HZ`] = 100 kHz.
//!
//! # Model
//!
//! At sample time `t`, with `sigma` the conductivity of the medium at the tip ([`Conductivities`]):
//!
//! `|Z| = (K / sigma + R_e(t)) (1 + n e)`, `e ~ N(0, 1)`,
//!
//! - `K = 1 / (4 a)`: the spreading resistance of a disc electrode of radius `a` in a uniform
//!   medium is `1 / (4 sigma a)` (Newman 1966, J. Electrochem. Soc. 113:501), here `a` = the
//!   needle's outer radius (the bevel's bare metal; [`ImpedanceModel::cell_constant_per_m`]
//!   overrides it). A real probe's `K` is measured in saline of known conductivity.
//! - `R_e(t) = electrode_ohm + drift_ohm_per_s t + drift_walk_ohm_per_sqrt_s W(t)`: the
//!   electrode-tissue interface and the skin electrode in series, drifting linearly and as a
//!   random walk `W` (polarisation and contact drift), never below 0.
//! - `n = noise_fraction`: the instrument's relative noise.
//! - Tip above the skin (no medium): the open circuit, read as `open_circuit_ohm` (full scale).
//!
//! The reading switches when the tip's medium does: the simulator's tip is a point, while the
//! real field spreads over a few tip radii (about 1 mm), which would blur the step over the
//! last few tenths of a millimetre; the step is kept sharp on purpose.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use vena_model::path::Medium;

use crate::insertion::TraceSample;
use crate::scenario::Scenario;

/// The measuring frequency the conductivities are taken at, in Hz.
pub const FREQUENCY_HZ: f64 = 100e3;

/// Salt of an insertion's impedance stream (`seed ^ SEED_SALT`): apart from its force's.
pub const SEED_SALT: u64 = 0x1A9E_DA2C_E000_0001;

/// Conductivities at 100 kHz, in S/m.
///
/// Sources: the parametric model of Gabriel, Lau & Gabriel (1996, Phys. Med. Biol. 41:2271)
/// evaluated at 100 kHz, as tabulated in "Electrical exposure analysis of galvanic-coupled
/// intra-body communication based on the empirical arm models", Biomed. Eng. Online (2018),
/// doi 10.1186/s12938-018-0473-9, Table 3 (wet skin, fat, muscle transverse); blood from Schwan
/// (1956), rabbit blood at 100 kHz, in Gabriel's compilation (1996, report
/// AL/OE-TR-1996-0037, appendix B). The IT'IS database
/// (itis.swiss, "low frequency conductivity") gives values of the same magnitude.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Conductivities {
    /// Skin (wet skin: the stratum corneum is breached once the tip is in it), in S/m
    /// (default: 0.0658).
    pub skin_s_m: f64,
    /// Fat and subcutis, in S/m (default: 0.0244).
    pub fat_s_m: f64,
    /// Muscle, transverse, in S/m (default: 0.362).
    pub muscle_s_m: f64,
    /// The vessel's wall, in S/m (default: 0.362, muscle's: a vein's wall is smooth muscle and
    /// collagen \[assumed\]).
    pub vessel_wall_s_m: f64,
    /// Blood, in S/m (default: 0.68).
    pub blood_s_m: f64,
    /// Any other layer (cartilage, a phantom's gel), in S/m (default: 0.0244, fat's: it reads
    /// as tissue \[assumed\]).
    pub other_s_m: f64,
}

impl Default for Conductivities {
    fn default() -> Self {
        Self {
            skin_s_m: 0.0658,
            fat_s_m: 0.0244,
            muscle_s_m: 0.362,
            vessel_wall_s_m: 0.362,
            blood_s_m: 0.68,
            other_s_m: 0.0244,
        }
    }
}

impl Conductivities {
    /// The conductivity of a layer by its profile name (`skin`; `fat`, `subcutis`; `muscle`;
    /// anything else is `other_s_m`), in S/m.
    #[must_use]
    pub fn of_layer(&self, name: &str) -> f64 {
        match name {
            "skin" => self.skin_s_m,
            "fat" | "subcutis" => self.fat_s_m,
            "muscle" => self.muscle_s_m,
            _ => self.other_s_m,
        }
    }

    /// The conductivity at the tip in `medium` of `scenario`, in S/m (none above the skin).
    #[must_use]
    pub fn at_tip(&self, scenario: &Scenario, medium: Option<Medium>) -> Option<f64> {
        medium.map(|m| match m {
            Medium::Layer(i) => self.of_layer(&scenario.stack.layers[i].name),
            Medium::VesselWall => self.vessel_wall_s_m,
            Medium::Lumen => self.blood_s_m,
        })
    }
}

/// The impedance channel's parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ImpedanceModel {
    /// The tissues' conductivities.
    pub conductivities: Conductivities,
    /// Cell constant `K`, in 1/m (default: none, `1 / (4 a)` from the needle's outer radius).
    pub cell_constant_per_m: Option<f64>,
    /// Series resistance of the electrodes at t = 0, in ohm (default: 150 \[assumed\]).
    pub electrode_ohm: f64,
    /// Linear drift of the series resistance, in ohm/s (default: 20 \[assumed\]).
    pub drift_ohm_per_s: f64,
    /// Random-walk drift of the series resistance, in ohm/sqrt(s) (default: 20 \[assumed\]).
    pub drift_walk_ohm_per_sqrt_s: f64,
    /// Relative noise of a reading (default: 0.02 \[assumed\]).
    pub noise_fraction: f64,
    /// The reading with the tip in air, in ohm (default: 1e6, the full scale).
    pub open_circuit_ohm: f64,
}

impl Default for ImpedanceModel {
    fn default() -> Self {
        Self {
            conductivities: Conductivities::default(),
            cell_constant_per_m: None,
            electrode_ohm: 150.0,
            drift_ohm_per_s: 20.0,
            drift_walk_ohm_per_sqrt_s: 20.0,
            noise_fraction: 0.02,
            open_circuit_ohm: 1e6,
        }
    }
}

impl ImpedanceModel {
    /// The cell constant for `scenario`'s needle, in 1/m.
    #[must_use]
    pub fn cell_constant(&self, scenario: &Scenario) -> f64 {
        self.cell_constant_per_m
            .unwrap_or(1.0 / (4.0 * scenario.needle.outer_radius))
    }

    /// The noise-free reading in a medium of conductivity `sigma_s_m` at the electrodes'
    /// series resistance `series_ohm`, in ohm.
    #[must_use]
    pub fn reading(&self, cell_constant_per_m: f64, sigma_s_m: f64, series_ohm: f64) -> f64 {
        cell_constant_per_m / sigma_s_m + series_ohm
    }

    /// The impedance at the tip for every sample of `trace` (an insertion of `scenario`), in
    /// ohm, its noise and drift from `seed` (its own stream: the force trace is not changed).
    #[must_use]
    pub fn trace(&self, scenario: &Scenario, trace: &[TraceSample], seed: u64) -> Vec<f64> {
        let mut stream = ImpedanceStream::new(*self, scenario, seed);
        trace
            .iter()
            .map(|s| stream.sample(scenario, s.t, s.medium))
            .collect()
    }
}

/// The impedance at the tip sample by sample, as a device measures it while the needle moves
/// (`vena rig-sim`'s impedance meter): the same model and random stream as
/// [`ImpedanceModel::trace`].
#[derive(Clone, Debug)]
pub struct ImpedanceStream {
    model: ImpedanceModel,
    cell_constant_per_m: f64,
    rng: ChaCha8Rng,
    walk_ohm: f64,
    last_t: Option<f64>,
}

impl ImpedanceStream {
    /// A stream for `scenario`'s needle, its noise and drift from `seed`.
    #[must_use]
    pub fn new(model: ImpedanceModel, scenario: &Scenario, seed: u64) -> Self {
        Self {
            cell_constant_per_m: model.cell_constant(scenario),
            model,
            rng: ChaCha8Rng::seed_from_u64(seed),
            walk_ohm: 0.0,
            last_t: None,
        }
    }

    /// The reading at time `t` (s, from the stream's start; not before the last one) with the
    /// tip in `medium` of `scenario` (`None`: above the skin), in ohm.
    pub fn sample(&mut self, scenario: &Scenario, t: f64, medium: Option<Medium>) -> f64 {
        let m = &self.model;
        let dt = (t - *self.last_t.get_or_insert(t)).max(0.0);
        self.last_t = Some(t);
        let e: f64 = StandardNormal.sample(&mut self.rng);
        self.walk_ohm += m.drift_walk_ohm_per_sqrt_s * dt.sqrt() * e;
        let series = (m.electrode_ohm + m.drift_ohm_per_s * t + self.walk_ohm).max(0.0);
        let noise: f64 = StandardNormal.sample(&mut self.rng);
        match m.conductivities.at_tip(scenario, medium) {
            None => m.open_circuit_ohm,
            Some(sigma) => (m.reading(self.cell_constant_per_m, sigma, series)
                * (1.0 + m.noise_fraction * noise))
                .clamp(0.0, m.open_circuit_ohm),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blood_reads_lowest_and_each_tissue_as_its_conductivity() {
        let c = Conductivities::default();
        let m = ImpedanceModel::default();
        // 24G: a = 0.275 mm, K = 909 /m.
        let k = 1.0 / (4.0 * 0.275e-3);
        let blood = m.reading(k, c.blood_s_m, 0.0);
        assert!((blood - 1336.9).abs() < 0.1, "{blood}");
        let wall = m.reading(k, c.vessel_wall_s_m, 0.0);
        let fat = m.reading(k, c.fat_s_m, 0.0);
        let skin = m.reading(k, c.skin_s_m, 0.0);
        assert!(blood < wall && wall < skin && skin < fat);
        // Blood against the wall, its nearest tissue: a factor 1.9.
        assert!((wall / blood - 0.68 / 0.362).abs() < 1e-12);
        assert_eq!(c.of_layer("subcutis"), c.fat_s_m);
        assert_eq!(c.of_layer("cartilage"), c.other_s_m);
    }
}
