//! One open-loop insertion at a commanded feed profile: the plant stepped at the sensor's rate,
//! giving a trace of sensor samples and the ground truth.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use vena_model::path::{Medium, Surface};

use crate::plant::{Plant, PlantEvent, Stage};
use crate::scenario::Scenario;
use vena_hal::Wrench;

use crate::sensor::{Sensor, SensorModel};

/// A feed profile: the needle's feed distance past the skin over time, piecewise at constant
/// speed.
#[derive(Clone, Debug, PartialEq)]
pub struct FeedProfile {
    /// Feed distance at t = 0, in m (negative: the tip starts above the skin).
    pub start: f64,
    /// Pieces of (speed in m/s, duration in s), in order.
    pub pieces: Vec<(f64, f64)>,
}

impl FeedProfile {
    /// From `start` (m) to `end` (m) at constant `speed` (m/s).
    pub fn constant(start: f64, end: f64, speed: f64) -> Self {
        Self {
            start,
            pieces: vec![(speed, ((end - start) / speed).max(0.0))],
        }
    }

    /// Total duration, in s.
    pub fn duration(&self) -> f64 {
        self.pieces.iter().map(|p| p.1).sum()
    }

    /// Feed distance (m) and speed (m/s) at time `t` (s); after the end, at rest.
    pub fn at(&self, t: f64) -> (f64, f64) {
        let mut d = self.start;
        let mut t0 = 0.0;
        for &(v, dur) in &self.pieces {
            // A sample time rounded a hair past a piece's end still belongs to it.
            if t <= t0 + dur + 1e-9 {
                return (d + v * (t - t0), v);
            }
            d += v * dur;
            t0 += dur;
        }
        (d, 0.0)
    }
}

/// One sample of a trace.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceSample {
    /// Time, in s.
    pub t: f64,
    /// Feed distance past the skin, in m.
    pub feed: f64,
    /// Vertical depth of the tip below the skin, in m (negative above it).
    pub depth: f64,
    /// The sensor's reading.
    pub wrench: Wrench,
    /// Noise-free axial force from the plant, in N.
    pub true_axial: f64,
    /// What the tip was doing.
    pub stage: Stage,
    /// What the tip was in.
    pub medium: Option<Medium>,
}

/// One rupture, as ground truth.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RuptureTruth {
    /// Which surface: what the ground truth decides by (a layer's name never counts).
    #[serde(skip)]
    pub surface: Surface,
    /// The surface's name for traces and reports (`skin`, a layer's name, `vessel`,
    /// `back_wall`, `vessel_exit`); serialised as `surface`.
    #[serde(rename = "surface")]
    pub surface_name: String,
    /// Time, in s.
    pub t_s: f64,
    /// Vertical depth of the tip, in mm.
    pub depth_mm: f64,
    /// Feed distance, in mm.
    pub feed_mm: f64,
    /// Axial force at rupture (noise-free), in N.
    pub force_n: f64,
    /// The surface's deflection at rupture, in mm.
    pub deflection_mm: f64,
}

/// The tip's entry into the lumen, as the plant saw it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LumenEntry {
    /// When, in s.
    pub t: f64,
    /// Feed distance past the skin, in m.
    pub feed: f64,
    /// Noise-free axial force then, in N.
    pub force: f64,
}

/// The moment the vessel slid away from the needle before its wall ruptured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RolledAway {
    /// When, in s.
    pub t: f64,
    /// Feed distance past the skin, in m.
    pub feed: f64,
}

/// Ground truth of an insertion.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct GroundTruth {
    /// Every rupture in order.
    pub ruptures: Vec<RuptureTruth>,
    /// The tip's entry into the lumen.
    pub lumen_entry: Option<LumenEntry>,
    /// When the vessel rolled away from the needle.
    pub rolled_away: Option<RolledAway>,
    /// Lateral displacement of the vessel at the end, in m.
    pub vessel_shift: f64,
    /// Whether the tip ended in the lumen.
    pub ended_in_lumen: bool,
    /// Whether the path meets the vessel at all (where it was at the start).
    pub path_hits_vessel: bool,
    /// Whether the path crosses the lumen, the vessel where it is at the end (a path that only
    /// grazes the tube's wall does not).
    pub path_hits_lumen: bool,
}

impl GroundTruth {
    /// The rupture of the vessel's upper wall (its outer surface), if it happened.
    pub fn vessel_rupture(&self) -> Option<&RuptureTruth> {
        self.ruptures
            .iter()
            .find(|r| r.surface == Surface::VesselOuter)
    }

    /// The puncture of the far wall (its inner surface, from the lumen), if it happened.
    pub fn back_wall_rupture(&self) -> Option<&RuptureTruth> {
        self.ruptures
            .iter()
            .find(|r| r.surface == Surface::BackWall)
    }

    /// Whether the far wall was punctured.
    pub fn back_wall_punctured(&self) -> bool {
        self.back_wall_rupture().is_some()
    }
}

/// An insertion's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct InsertionConfig {
    /// The feed profile.
    pub feed: FeedProfile,
    /// The sensor.
    pub sensor: SensorModel,
    /// Seed of the sensor's noise.
    pub seed: u64,
}

/// A simulated insertion: the trace and the truth.
#[derive(Clone, Debug, PartialEq)]
pub struct Insertion {
    /// Samples at the sensor's rate.
    pub trace: Vec<TraceSample>,
    /// What really happened.
    pub truth: GroundTruth,
}

/// Runs `config.feed` on `scenario`, sampling at the sensor's rate.
pub fn simulate(scenario: &Scenario, config: &InsertionConfig) -> Insertion {
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut sensor = Sensor::new(config.sensor, scenario.needle.mass, &mut rng);
    let pitch = scenario.pose.pitch;
    sensor.tare(0.0, pitch, 16, &mut rng);
    let mut plant = Plant::new(scenario);
    let dt = 1.0 / config.sensor.rate_hz;
    let duration = config.feed.duration();
    let n = (duration / dt).floor() as usize + 1;
    let mut trace = Vec::with_capacity(n);
    let sin_pitch = pitch.sin();
    for k in 0..n {
        let t = k as f64 * dt;
        let (d, v) = config.feed.at(t);
        let out = plant.advance(t, d, v);
        let wrench = sensor.read(t, out.axial, out.lateral, pitch, &mut rng);
        trace.push(TraceSample {
            t,
            feed: d,
            depth: d * sin_pitch,
            wrench,
            true_axial: out.axial,
            stage: out.stage,
            medium: out.medium,
        });
    }
    let last_medium = trace.last().and_then(|s| s.medium);
    let truth = ground_truth(scenario, &plant, last_medium);
    Insertion { trace, truth }
}

/// Collects the plant's events into ground truth.
pub fn ground_truth<S: std::ops::Deref<Target = Scenario>>(
    scenario: &Scenario,
    plant: &Plant<S>,
    last: Option<Medium>,
) -> GroundTruth {
    let sin_pitch = scenario.pose.pitch.sin();
    let mut truth = GroundTruth {
        vessel_shift: plant.vessel_shift(),
        ended_in_lumen: last == Some(Medium::Lumen),
        path_hits_vessel: vena_model::Path::new(
            &scenario.stack,
            &scenario.vessel,
            &scenario.pose,
            0.0,
            scenario.needle.length,
        )
        .segments
        .iter()
        .any(|s| s.medium == Medium::VesselWall),
        path_hits_lumen: plant
            .path()
            .segments
            .iter()
            .any(|s| s.medium == Medium::Lumen),
        ..GroundTruth::default()
    };
    for e in &plant.events {
        match *e {
            PlantEvent::Rupture {
                surface,
                t,
                d,
                force,
                deflection,
            } => truth.ruptures.push(RuptureTruth {
                surface,
                surface_name: surface.name(&scenario.stack),
                t_s: t,
                depth_mm: d * sin_pitch * 1e3,
                feed_mm: d * 1e3,
                force_n: force,
                deflection_mm: deflection * 1e3,
            }),
            PlantEvent::LumenEntry { t, d, force } => {
                truth
                    .lumen_entry
                    .get_or_insert(LumenEntry { t, feed: d, force });
            }
            PlantEvent::RolledAway { t, d, .. } => {
                truth.rolled_away.get_or_insert(RolledAway { t, feed: d });
            }
        }
    }
    truth
}
