//! A trial on the simulated rig as every front-end starts it (`vena run`, `vena serve`): the
//! subject of a seed (the profile's nominal one for seed 0, else one drawn from its
//! variability), planned as the controller believes it, and the configuration its record keeps.

use std::path::Path;
use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use vena_control::{PlanError, Target};
use vena_rig::{ClosedLoopConfig, SimTrial, plan_for, target_for};
use vena_sim::{Profile, Setup};
use vena_store::{ImageSite, TrialConfig, TrialKind, TrialMeta};

use crate::image_plan::{ImagePlanError, plan_from_image};

/// One prepared trial on the simulated rig.
#[derive(Clone, Debug)]
pub struct SimRun {
    /// The profile's name.
    pub profile: String,
    /// The subject, planned.
    pub trial: SimTrial,
    /// The rig's and controller's settings.
    pub config: ClosedLoopConfig,
    /// What the plan aimed at: the workspace's centre, the planned depth and radius, the
    /// profile's pitch and yaw to the vein. A vein image's site replaces its site and the
    /// vein's direction (`vena run --target-image`).
    pub target: Target,
    /// The record of the vein image the plan was set from, if one was
    /// (`vena run --target-image`: the image's path and SHA-256, the scale, the site).
    pub image_site: Option<ImageSite>,
    /// The cohort's attempt this trial is, if it is one (`vena cohort`).
    pub cohort: Option<CohortAttempt>,
}

/// Which attempt of a cohort a trial is: the cohort's seed and the subject's index give the
/// subject (and its pose) again.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CohortAttempt {
    /// The cohort's seed.
    pub seed: u64,
    /// The subject's index in the cohort.
    pub subject: u64,
    /// The attempt, from 1.
    pub attempt: u64,
    /// Attempts allowed after a failed first one.
    pub retries: u64,
}

impl SimRun {
    /// The subject of `seed` from `profile` resolved as `setup` (seed 0: the nominal subject
    /// on its true vein; otherwise one drawn from the profile's variability, planned on the
    /// depth an image would give), planned. The plan's speed and rate are not checked here:
    /// see [`SimRun::check`].
    pub fn prepare(
        profile: &Profile,
        setup: &Setup,
        seed: u64,
        config: ClosedLoopConfig,
    ) -> Result<SimRun, PlanError> {
        let nominal_radius = setup.scenario.vessel.outer_radius;
        let (scenario, planned_depth) = if seed == 0 {
            (setup.scenario.clone(), setup.scenario.vessel.centre_depth)
        } else {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let s = profile.variability.sample(&setup.scenario, &mut rng);
            (s.scenario, s.planned_depth)
        };
        let limits = config.rig.limits();
        let plan = plan_for(
            &limits,
            &scenario,
            planned_depth,
            nominal_radius,
            setup.approach,
        )?;
        let target = target_for(&limits, &scenario, planned_depth, nominal_radius);
        Ok(SimRun {
            profile: profile.name.clone(),
            trial: SimTrial {
                scenario: Arc::new(scenario),
                sensor: setup.sensor,
                speed: setup.speed,
                approach: setup.approach,
                plan,
                seed,
                wall: vena_rig::wall_plan(setup, planned_depth),
            },
            config,
            target,
            image_site: None,
            cohort: None,
        })
    }

    /// A trial already planned (a cohort's attempt on its subject): `trial` aimed at `target`
    /// with `config`.
    pub fn of_trial(
        profile: &str,
        trial: SimTrial,
        config: ClosedLoopConfig,
        target: Target,
        cohort: Option<CohortAttempt>,
    ) -> SimRun {
        SimRun {
            profile: profile.to_owned(),
            trial,
            config,
            target,
            image_site: None,
            cohort,
        }
    }

    /// Plans the insertion from a vein image at `mm_per_px` instead
    /// ([`crate::image_plan::plan_from_image`] on [`SimRun::target`]), and keeps the image's
    /// site for the record. The profile's plan, made first, has checked the depth and pitch.
    ///
    /// # Errors
    /// Those of [`crate::image_plan::plan_from_image`]; the trial is left as it was.
    pub fn aim_at_image(&mut self, image: &Path, mm_per_px: f64) -> Result<(), ImagePlanError> {
        let p = plan_from_image(
            image,
            mm_per_px,
            &self.config.rig.limits(),
            &self.target,
            self.trial.approach,
        )?;
        self.trial.plan = p.plan;
        self.image_site = Some(p.record);
        Ok(())
    }

    /// Refuses a feed too slow to reach the entry within the trial's time
    /// ([`vena_control::Plan::check_speed`], [`PlanError::TooSlow`]), a sensor rate too low
    /// to stop on it ([`vena_control::Plan::check_rate`], [`PlanError::RateTooLow`]) and a
    /// `--response-s` so slow that the supervisor would stop the needle before the vein
    /// ([`vena_control::Plan::check_response`], [`PlanError::ResponseTooSlow`]).
    pub fn check(&self) -> Result<(), PlanError> {
        let (t, s) = (&self.trial, &self.config.settings);
        t.plan
            .check_speed(t.approach, t.speed, s.entry_window, s.timeout)?;
        t.plan
            .check_rate(t.speed, t.sensor.rate_hz, s.entry_window)?;
        match self.config.response {
            Some(r) => t.plan.check_response(
                &self.config.rig.axis(),
                r,
                t.speed,
                s.depth_margin,
                t.sensor.rate_hz,
            ),
            None => Ok(()),
        }
    }

    /// The configuration a record keeps, in domain units (`vena run`'s names); the one place
    /// a simulated trial's is filled (`vena run`, `vena serve`, a cohort's attempt: its seed
    /// is the cohort's, with the subject and the attempt).
    pub fn config(&self) -> TrialConfig {
        let (t, c) = (&self.trial, &self.config);
        let pose = &t.scenario.pose;
        let cohort = self.cohort.as_ref();
        TrialConfig {
            profile: Some(self.profile.clone()),
            seed: Some(cohort.map_or(t.seed, |a| a.seed)),
            subject: cohort.map(|a| a.subject),
            attempt: cohort.map(|a| a.attempt),
            retries: cohort.map(|a| a.retries),
            detector: Some(c.settings.detector.name().to_owned()),
            rate_hz: Some(t.sensor.rate_hz),
            pitch_deg: Some(echo(pose.pitch.to_degrees())),
            yaw_deg: Some(echo(pose.yaw.to_degrees())),
            roll_deg: Some(echo(pose.roll.to_degrees())),
            speed_mm_s: Some(t.speed * 1e3),
            response_s: c.response,
            advance_mm: Some([
                c.settings.entry_advance.0 * 1e3,
                c.settings.entry_advance.1 * 1e3,
            ]),
            realtime: Some(c.realtime),
            rig: Some(c.rig.clone()),
            target_image: self.image_site.clone(),
            ..TrialConfig::default()
        }
    }

    /// The record of this trial, of kind `run` labelled `label` (a cohort's attempt: of kind
    /// `cohort`, labelled with its cohort's seed, its subject and attempt).
    pub fn meta(&self, label: Option<String>) -> TrialMeta {
        let (kind, label) = match &self.cohort {
            Some(a) => (
                TrialKind::Cohort,
                label.or_else(|| {
                    Some(format!(
                        "cohort seed {} subject {} attempt {}",
                        a.seed, a.subject, a.attempt
                    ))
                }),
            ),
            None => (TrialKind::Run, label),
        };
        TrialMeta {
            kind,
            label,
            profile: Some(self.profile.clone()),
            config: self.config(),
        }
    }
}

pub use vena_store::echo;
