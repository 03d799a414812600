//! The run options of `POST /api/runs`, in `vena run`'s names (snake_case, units in the names),
//! checked and resolved into a trial on the simulated rig.

use std::path::PathBuf;

use serde::Deserialize;
use vena_control::{PlanError, TrialSettings};
use vena_detect::{DetectorKind, UnknownDetectorError};
use vena_model::ModelError;
use vena_rig::ClosedLoopConfig;
use vena_runtime::{HwRun, ImagePlanError, SimRun, Wiring, image_plan};
use vena_sim::limits::{PITCH_DEG, RATE_HZ, SPEED_MM_S};
use vena_sim::{InsertionOverrides, Profile, ProfileError, Setup};

/// What `POST /api/runs` takes. Every field may be left out.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunOptions {
    /// A profile's name: a built-in one or the server's `--profile` (default: the latter).
    pub profile: Option<String>,
    /// Pitch, in deg, 1..30 (the robot's range) (default: the profile's).
    pub pitch_deg: Option<f64>,
    /// Feed speed, in mm/s, 0.1..30 (default: the profile's).
    pub speed_mm_s: Option<f64>,
    /// The detector's name (default: `sudden-drop`).
    pub detector: Option<String>,
    /// Sensor rate, in Hz, 1..7000 (default: the profile's).
    pub rate_hz: Option<f64>,
    /// Seed: 0 the profile's nominal subject, otherwise one drawn from its variability
    /// (default: 0).
    #[serde(default)]
    pub seed: u64,
    /// Pace the simulated rig by the wall clock (default: true).
    pub realtime: Option<bool>,
    /// A near-infrared vein image, a PNG's path on the server's machine, to plan the site and
    /// yaw from, as `vena run --target-image` (the simulated rig only) (default: none, the
    /// profile's site).
    pub target_image: Option<PathBuf>,
    /// The image's scale, in mm per px, 0.05..2 (default: 0.4, `vena run`'s).
    pub mm_per_px: Option<f64>,
}

/// Why run options were refused (the client's input: 400).
#[derive(Debug, thiserror::Error)]
pub enum OptionsError {
    /// Not a profile this server offers.
    #[error("profile '{name}' is not offered here (offered: {offered})")]
    UnknownProfile {
        /// The name asked for.
        name: String,
        /// The names offered.
        offered: String,
    },
    /// A value out of its range, or a profile that cannot be set up with them.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// Not a detector.
    #[error("detector: {0}")]
    Detector(#[from] UnknownDetectorError),
    /// The robot cannot make the insertion, or cannot stop on it.
    #[error("the robot cannot make this insertion: {0}")]
    Plan(#[from] PlanError),
    /// The vein image cannot be planned from (`vena run --target-image`'s message).
    #[error(transparent)]
    Image(#[from] ImagePlanError),
    /// `mm_per_px` without `target_image`.
    #[error("mm_per_px is the scale of target_image: give target_image too")]
    ScaleWithoutImage,
    /// An option of the simulated rig asked of the devices.
    #[error("{0} is for the simulated rig: this console runs its trials on the devices")]
    SimulatedOnly(&'static str),
}

/// The profiles a console offers: the built-in ones and the server's own.
#[derive(Clone, Debug)]
pub struct Profiles {
    list: Vec<Profile>,
    default: String,
}

impl Profiles {
    /// The built-in profiles and `default` (a built-in name or a file), which new trials use
    /// unless they name another.
    pub fn load(default: &str) -> Result<Profiles, ProfileError> {
        let mut list = Vec::new();
        for (name, text) in vena_sim::profile::BUILTIN {
            list.push(Profile::parse(text, name)?);
        }
        let own = Profile::load(default)?;
        let name = own.name.clone();
        list.retain(|p| p.name != name);
        list.insert(0, own);
        Ok(Profiles {
            list,
            default: name,
        })
    }

    /// The names offered, the default first.
    pub fn names(&self) -> Vec<&str> {
        self.list.iter().map(|p| p.name.as_str()).collect()
    }

    /// The default profile's name.
    pub fn default_name(&self) -> &str {
        &self.default
    }

    fn get(&self, name: Option<&str>) -> Result<&Profile, OptionsError> {
        let name = name.unwrap_or(&self.default);
        self.list
            .iter()
            .find(|p| p.name == name)
            .ok_or_else(|| OptionsError::UnknownProfile {
                name: name.to_owned(),
                offered: self.names().join(", "),
            })
    }
}

impl RunOptions {
    /// The profile, its setup with these options, and the trial's settings, checked.
    fn resolve<'p>(
        &self,
        profiles: &'p Profiles,
    ) -> Result<(&'p Profile, Setup, TrialSettings), OptionsError> {
        let profile = profiles.get(self.profile.as_deref())?;
        check(&PITCH_DEG, "pitch_deg", self.pitch_deg)?;
        check(&SPEED_MM_S, "speed_mm_s", self.speed_mm_s)?;
        check(&RATE_HZ, "rate_hz", self.rate_hz)?;
        let detector = match &self.detector {
            Some(name) => DetectorKind::from_name(name)?,
            None => DetectorKind::DEFAULT,
        };
        let setup = profile.setup(&InsertionOverrides {
            pitch_deg: self.pitch_deg,
            speed_mm_s: self.speed_mm_s,
            rate_hz: self.rate_hz,
            ..InsertionOverrides::default()
        })?;
        let settings = TrialSettings {
            detector,
            ..TrialSettings::default()
        };
        Ok((profile, setup, settings))
    }

    /// The trial on the simulated rig these options ask for, planned and checked.
    pub fn prepare(&self, profiles: &Profiles) -> Result<SimRun, OptionsError> {
        let (profile, setup, settings) = self.resolve(profiles)?;
        let config = ClosedLoopConfig {
            settings,
            realtime: self.realtime.unwrap_or(true),
            ..ClosedLoopConfig::default()
        };
        let mut run = SimRun::prepare(profile, &setup, self.seed, config)?;
        if let Some(image) = &self.target_image {
            let mm = image_plan::mm_per_px("mm_per_px", self.mm_per_px)?;
            run.aim_at_image(image, mm)?;
        } else if self.mm_per_px.is_some() {
            return Err(OptionsError::ScaleWithoutImage);
        }
        run.check()?;
        Ok(run)
    }

    /// The trial on the devices of `wiring` these options ask for (the profile's nominal
    /// subject, in real time), planned and checked.
    pub fn prepare_devices(
        &self,
        profiles: &Profiles,
        wiring: &Wiring,
    ) -> Result<HwRun, OptionsError> {
        if self.seed != 0 {
            return Err(OptionsError::SimulatedOnly("seed"));
        }
        if self.realtime == Some(false) {
            return Err(OptionsError::SimulatedOnly("realtime: false"));
        }
        if self.target_image.is_some() || self.mm_per_px.is_some() {
            return Err(OptionsError::SimulatedOnly("target_image"));
        }
        let (profile, setup, settings) = self.resolve(profiles)?;
        let margins = vena_runtime::devices::las_margins(&wiring.feed_config);
        let run = HwRun::prepare(&profile.name, &setup, settings, &margins)?;
        run.check(setup.approach)?;
        Ok(run)
    }
}

fn check(
    limit: &vena_sim::limits::Limit,
    name: &str,
    value: Option<f64>,
) -> Result<(), ModelError> {
    value.map_or(Ok(()), |v| limit.check(name, v))
}
