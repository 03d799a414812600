//! The run options of `POST /api/runs`: the one run request of every front-end, in `vena run`'s
//! names (snake_case, units in the names), checked against the console's rig and resolved into
//! a trial on the simulated rig or the devices.

use vena_api::InputError;
use vena_api::run::{Naming, RunRequest};
use vena_control::{PlanError, RigConfig, TrialSettings};
use vena_model::ModelError;
use vena_rig::ClosedLoopConfig;
use vena_runtime::{HwRun, ImagePlanError, SimRun, Wiring, image_plan};
use vena_sim::{Profile, ProfileError, Setup};

/// What `POST /api/runs` takes: the one run request of every front-end
/// (`vena_api::run::RunRequest`, `vena run`'s flags by their JSON names), checked against the
/// console's rig. Every field may be left out.
pub type RunOptions = RunRequest;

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
    /// A value out of its range, or not a detector (the request's check).
    #[error(transparent)]
    Input(#[from] InputError),
    /// A profile that cannot be set up with them.
    #[error(transparent)]
    Model(#[from] ModelError),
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
    /// `target_image` on devices without stages: the pose planned would not be executed.
    #[error(
        "target_image plans a pose for the stages, and this console drives none: start it \
         with --stages DEVICE"
    )]
    NoStages,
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

/// The options' profile, its setup with them, and the trial's settings, checked against `rig`.
fn resolve<'p>(
    options: &RunOptions,
    profiles: &'p Profiles,
    rig: &RigConfig,
) -> Result<(&'p Profile, Setup, TrialSettings, Option<f64>), OptionsError> {
    let profile = profiles.get(options.profile.as_deref())?;
    let checked = options.check(rig, Naming::Keys)?;
    let setup = profile.setup(&checked.overrides)?;
    Ok((profile, setup, checked.settings, checked.response))
}

/// The trial on the simulated `rig` that `options` ask for, planned and checked.
///
/// # Errors
/// [`OptionsError`]: the client's input.
pub fn prepare(
    options: &RunOptions,
    profiles: &Profiles,
    rig: &RigConfig,
) -> Result<SimRun, OptionsError> {
    let (profile, setup, settings, response) = resolve(options, profiles, rig)?;
    let config = ClosedLoopConfig {
        settings,
        response,
        realtime: options.realtime.unwrap_or(true),
        rig: rig.clone(),
        // The stages simulated, as `vena run`'s (their move takes none of the trial's time).
        stages: Some(vena_rig::SimStagesConfig::default()),
        ..ClosedLoopConfig::default()
    };
    let mut run = SimRun::prepare(profile, &setup, options.seed, config)?;
    if let Some(image) = &options.target_image {
        let mm = image_plan::mm_per_px("mm_per_px", options.mm_per_px)?;
        run.aim_at_image(image, mm)?;
    } else if options.mm_per_px.is_some() {
        return Err(OptionsError::ScaleWithoutImage);
    }
    run.check()?;
    Ok(run)
}

/// The trial on the devices of `wiring` on `rig` that `options` ask for (the profile's nominal
/// subject, in real time), planned and checked.
///
/// # Errors
/// [`OptionsError`]: the client's input.
pub fn prepare_devices(
    options: &RunOptions,
    profiles: &Profiles,
    rig: &RigConfig,
    wiring: &Wiring,
) -> Result<HwRun, OptionsError> {
    if options.seed != 0 {
        return Err(OptionsError::SimulatedOnly("seed"));
    }
    if options.realtime == Some(false) {
        return Err(OptionsError::SimulatedOnly("realtime: false"));
    }
    if options.target_image.is_some() && wiring.stages.is_none() {
        return Err(OptionsError::NoStages);
    }
    if options.response_s.is_some() {
        return Err(OptionsError::SimulatedOnly("response_s"));
    }
    // The console's devices have no confirmation channel (`vena run --impedance` has one).
    if options.confirm.is_some() {
        return Err(OptionsError::SimulatedOnly("confirm"));
    }
    let (profile, setup, settings, _) = resolve(options, profiles, rig)?;
    let margins = vena_runtime::devices::las_margins(rig, &wiring.feed_config);
    let mut run = HwRun::prepare(&profile.name, &setup, settings, rig, &margins)?;
    if let Some(image) = &options.target_image {
        let mm = image_plan::mm_per_px("mm_per_px", options.mm_per_px)?;
        run.aim_at_image(image, mm)?;
    } else if options.mm_per_px.is_some() {
        return Err(OptionsError::ScaleWithoutImage);
    }
    run.check(setup.approach)?;
    Ok(run)
}
