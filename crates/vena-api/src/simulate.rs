//! One open-loop insertion (`vena simulate`, `vena.simulate`): the pose checked, the profile's
//! set-up, the insertion, its summary and the report `--json` prints.

use serde::Serialize;
use vena_sim::limits::{PITCH_DEG, ROLL_DEG, SPEED_MM_S, YAW_DEG};
use vena_sim::{Insertion, InsertionOverrides, InsertionSummary, Profile, Scenario, Setup};

use crate::input::{ApiError, InputError, check, check_rate};

use crate::numbers::echo;
/// The profile a front-end simulates when given none.
pub use vena_sim::profile::DEFAULT_PROFILE;

/// A profile and the pose values given (`None`: the profile's).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pose {
    /// A built-in profile's name or a TOML file.
    pub profile: String,
    /// Pitch, in deg (1..89).
    pub pitch_deg: Option<f64>,
    /// Yaw, in deg (-89..89).
    pub yaw_deg: Option<f64>,
    /// Roll of the bevel, in deg (-360..360).
    pub roll_deg: Option<f64>,
    /// Feed speed, in mm/s (0.1..30).
    pub speed_mm_s: Option<f64>,
    /// Sensor sample rate, in Hz (1..7000).
    pub rate_hz: Option<f64>,
}

impl Pose {
    /// The overrides, each checked against its range (the error names the CLI's flag).
    pub fn overrides(&self) -> Result<InsertionOverrides, InputError> {
        check("pitch", self.pitch_deg, &PITCH_DEG)?;
        check("yaw", self.yaw_deg, &YAW_DEG)?;
        check("roll", self.roll_deg, &ROLL_DEG)?;
        check("speed", self.speed_mm_s, &SPEED_MM_S)?;
        check_rate(self.rate_hz)?;
        Ok(InsertionOverrides {
            pitch_deg: self.pitch_deg,
            yaw_deg: self.yaw_deg,
            roll_deg: self.roll_deg,
            speed_mm_s: self.speed_mm_s,
            rate_hz: self.rate_hz,
        })
    }
}

/// Loads a profile and resolves it with `overrides`.
pub fn load_setup(
    profile: &str,
    overrides: &InsertionOverrides,
) -> Result<(Profile, Setup), ApiError> {
    let p = Profile::load(profile)?;
    let setup = p.setup(overrides).map_err(|source| ApiError::Setup {
        profile: profile.to_string(),
        source,
    })?;
    Ok((p, setup))
}

/// A simulated open-loop insertion.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// The profile.
    pub profile: Profile,
    /// Its set-up with the pose given.
    pub setup: Setup,
    /// The seed of the sensor noise.
    pub seed: u64,
    /// The insertion: trace and ground truth.
    pub insertion: Insertion,
    /// Its summary.
    pub summary: InsertionSummary,
}

/// Runs one open-loop insertion of `pose` with sensor-noise seed `seed`: from the approach
/// above the skin to the profile's distance past the vessel's centre.
pub fn simulate(pose: &Pose, seed: u64) -> Result<Simulation, ApiError> {
    let (profile, setup) = load_setup(&pose.profile, &pose.overrides()?)?;
    let sc = &setup.scenario;
    let config = setup.open_loop(sc, setup.past_centre, seed);
    let insertion = vena_sim::simulate(sc, &config);
    let summary = InsertionSummary::of(sc, &insertion);
    Ok(Simulation {
        profile,
        setup,
        seed,
        insertion,
        summary,
    })
}

/// The report of `vena simulate --json`, without the paths of the files it writes.
#[derive(Clone, Debug, Serialize)]
pub struct SimulationReport<'a> {
    /// The profile's name.
    pub profile: &'a str,
    /// Pitch, in deg.
    pub pitch_deg: f64,
    /// Yaw, in deg.
    pub yaw_deg: f64,
    /// Roll, in deg.
    pub roll_deg: f64,
    /// Feed speed, in mm/s.
    pub speed_mm_s: f64,
    /// Sample rate, in Hz.
    pub rate_hz: f64,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// The summary.
    #[serde(flatten)]
    pub summary: &'a InsertionSummary,
}

impl Simulation {
    /// Its report.
    pub fn report(&self) -> SimulationReport<'_> {
        let pose = self.setup.scenario.pose;
        SimulationReport {
            profile: &self.profile.name,
            pitch_deg: echo(pose.pitch.to_degrees()),
            yaw_deg: echo(pose.yaw.to_degrees()),
            roll_deg: echo(pose.roll.to_degrees()),
            speed_mm_s: echo(self.setup.speed * 1e3),
            rate_hz: self.setup.sensor.rate_hz,
            seed: self.seed,
            summary: &self.summary,
        }
    }

    /// The trace as columns, in the units of `trace.csv` and at full precision.
    pub fn columns(&self) -> TraceColumns {
        let mut c = TraceColumns::of(&self.setup.scenario, &self.insertion.trace);
        c.impedance_ohm = self.impedance_ohm();
        c
    }

    /// The bio-impedance at the tip at 100 kHz for every sample, in ohm
    /// (`vena_sim::impedance`, the default model, seeded from the simulation's seed).
    pub fn impedance_ohm(&self) -> Vec<f64> {
        vena_sim::impedance::ImpedanceModel::default().trace(
            &self.setup.scenario,
            &self.insertion.trace,
            self.seed ^ vena_sim::impedance::SEED_SALT,
        )
    }
}

/// A trace as columns, named and in the units of `trace.csv` (the CSV rounds; these do not).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TraceColumns {
    /// Time, in s.
    pub t_s: Vec<f64>,
    /// Vertical depth of the tip below the skin (negative above it), in mm.
    pub depth_mm: Vec<f64>,
    /// Feed distance past the skin, in mm.
    pub feed_mm: Vec<f64>,
    /// The sensor's force, x, y and z (axial), in N.
    pub force_n: [Vec<f64>; 3],
    /// The sensor's torque, x, y and z, in N mm.
    pub torque_nmm: [Vec<f64>; 3],
    /// Noise-free axial force, in N.
    pub true_fz_n: Vec<f64>,
    /// What the tip was doing (`stage` of the CSV).
    pub stage: Vec<&'static str>,
    /// What the tip was in (`layer` of the CSV; `air` above the skin).
    pub layer: Vec<String>,
    /// Bio-impedance at the tip at 100 kHz, in ohm (empty from [`TraceColumns::of`], which has
    /// no seed; [`Simulation::columns`] fills it).
    pub impedance_ohm: Vec<f64>,
}

impl TraceColumns {
    /// The columns of `trace`, simulated on `scenario`.
    pub fn of(scenario: &Scenario, trace: &[vena_sim::TraceSample]) -> Self {
        let mut c = Self::default();
        for s in trace {
            c.t_s.push(s.t);
            c.depth_mm.push(s.depth * 1e3);
            c.feed_mm.push(s.feed * 1e3);
            for axis in 0..3 {
                c.force_n[axis].push(s.wrench.force[axis]);
                c.torque_nmm[axis].push(s.wrench.torque[axis] * 1e3);
            }
            c.true_fz_n.push(s.true_axial);
            c.stage.push(s.stage.as_str());
            c.layer.push(
                s.medium
                    .map_or("air", |m| scenario.medium_name(m))
                    .to_string(),
            );
        }
        c
    }
}
