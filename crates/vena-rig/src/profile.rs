//! The rig of a profile's nominal subject, as the simulated devices (`vena rig-sim`) run it.

use crate::rig::{RigFaults, SimRig};

/// Why [`profile_rig`] could not make a rig: its cause, kept as the source.
#[derive(Debug, thiserror::Error)]
pub enum ProfileRigError {
    /// The profile could not be loaded.
    #[error(transparent)]
    Profile(#[from] vena_sim::ProfileError),
    /// The profile, with the given rate, does not hold.
    #[error("profile '{profile}'")]
    Setup {
        /// The profile given.
        profile: String,
        /// What is wrong.
        #[source]
        source: vena_model::ModelError,
    },
}

impl ProfileRigError {
    /// Whether the user's input is at fault: always (a profile and a rate are input).
    pub fn is_bad_input(&self) -> bool {
        match self {
            Self::Profile(e) => e.is_bad_input(),
            Self::Setup { .. } => true,
        }
    }
}

/// The rig of a profile's nominal subject (its sensor at `rate_hz` if given) with the feed
/// `axis` (a rig's: [`vena_control::RigConfig::axis`]), as `rig-sim` runs it, with the
/// profile's setup.
///
/// # Errors
/// [`ProfileRigError`]: the profile cannot be loaded, or does not hold with `rate_hz`.
pub fn profile_rig(
    profile: &str,
    rate_hz: Option<f64>,
    seed: u64,
    axis: vena_control::AxisModel,
) -> Result<(SimRig, vena_sim::Setup), ProfileRigError> {
    let p = vena_sim::Profile::load(profile)?;
    let overrides = vena_sim::InsertionOverrides {
        rate_hz,
        ..vena_sim::InsertionOverrides::default()
    };
    let setup = p
        .setup(&overrides)
        .map_err(|source| ProfileRigError::Setup {
            profile: profile.to_owned(),
            source,
        })?;
    let rig = SimRig::new(
        std::sync::Arc::new(setup.scenario.clone()),
        setup.sensor,
        axis,
        setup.approach,
        RigFaults::default(),
        seed,
    );
    Ok((rig, setup))
}
