//! One request for a closed-loop trial, as every front-end takes it (`vena run`, `vena cohort`
//! and `vena ros2` from their flags, the console's `POST /api/runs` from its JSON body), checked
//! once, here, against the rig's configuration: the robot's pitch range and the feed's top speed
//! are the rig's ([`pitch_deg`], [`speed_mm_s`]), every other range is written once below. An
//! error names the value as the front-end's user wrote it ([`Naming`]: `--pitch` or
//! `pitch_deg`).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use vena_control::{ConfirmMode, ConfirmSettings, RigConfig, TrialSettings};
use vena_detect::DetectorKind;
use vena_sim::InsertionOverrides;
use vena_sim::limits::{Limit, RATE_HZ};

use crate::input::InputError;
use crate::numbers::exact;

/// The profile of a closed-loop run when none is given: the paper's in vivo subject, as
/// `vena run`, `vena cohort` and the console default to.
pub const RUN_PROFILE: &str = "rabbit-ear";

/// A closed-loop trial as a front-end asks for it; every field may be left out (the profile's,
/// or the default, then holds).
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RunRequest {
    /// A profile's name or file (default: the front-end's).
    pub profile: Option<String>,
    /// Pitch, in deg, within the rig's pitch range from 1 deg ([`pitch_deg`]) (default: the
    /// profile's).
    pub pitch_deg: Option<f64>,
    /// Feed speed, in mm/s, 0.1 to the rig's feed top speed ([`speed_mm_s`]) (default: the
    /// profile's).
    pub speed_mm_s: Option<f64>,
    /// Sensor rate, in Hz, 1..7000 (default: the profile's).
    pub rate_hz: Option<f64>,
    /// The detector's name: paper, sudden-drop or default (default: default).
    pub detector: Option<String>,
    /// Seed: 0 the profile's nominal subject, otherwise one drawn from its variability
    /// (default: 0).
    #[serde(default)]
    pub seed: u64,
    /// Pace the simulated rig by the wall clock (default: the front-end's).
    pub realtime: Option<bool>,
    /// A near-infrared vein image to plan the site and yaw from (the simulated rig only)
    /// (default: none, the profile's site).
    pub target_image: Option<PathBuf>,
    /// The image's scale, in mm per px, 0.05..2 (default: 0.4).
    pub mm_per_px: Option<f64>,
    /// Axial force limit of the supervisor, in N, 0.1..20 (default: 1.5).
    pub max_force_n: Option<f64>,
    /// Feed after the detection before stopping, in mm, 0..5 (default: on to the planned vein
    /// centre, 0.3 to 3 mm past the detection).
    pub advance_mm: Option<f64>,
    /// Time from the detection to rest by a slower simulated axis, in s, 0..2 (default: as
    /// fast as the axis allows).
    pub response_s: Option<f64>,
    /// The confirmation channel, the simulated rig's impedance meter at the tip: `verdict`
    /// (its verdict is recorded beside the force's) or `gate` (an entry's stop stands only on
    /// blood at rest) (default: none).
    pub confirm: Option<String>,
}

/// How a front-end's user names a request's values in an error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Naming {
    /// As the CLI's flags: `--pitch`, `--speed`, `--rate`.
    Flags,
    /// As the JSON keys of the console's API: `pitch_deg`, `speed_mm_s`, `rate_hz`.
    Keys,
}

impl Naming {
    /// The name of a request's field `key` (`pitch_deg`) to this user.
    pub fn name(self, key: &str) -> String {
        match self {
            Self::Keys => key.to_owned(),
            Self::Flags => format!(
                "--{}",
                match key {
                    "pitch_deg" => "pitch",
                    "speed_mm_s" => "speed",
                    "rate_hz" => "rate",
                    other => other,
                }
                .replace('_', "-")
            ),
        }
    }
}

/// The robot's pitch, in deg: the rig's range (`stages.pitch.range_deg`), from 1 deg at least
/// (below, the needle would enter metres from a vein a few mm deep).
pub fn pitch_deg(rig: &RigConfig) -> Limit {
    let [lo, hi] = rig.stages.pitch.range_deg;
    Limit {
        lo: lo.max(vena_sim::limits::PITCH_DEG.lo),
        hi: hi.min(vena_sim::limits::PITCH_DEG.hi),
        unit: "deg (the robot's range)",
    }
}

/// The feed speed, in mm/s: 0.1 to the rig's feed top speed (`feed.max_speed_mm_s`).
pub fn speed_mm_s(rig: &RigConfig) -> Limit {
    Limit {
        lo: vena_sim::limits::SPEED_MM_S.lo,
        hi: rig.feed.max_speed_mm_s,
        unit: "mm/s (the feed axis's top speed)",
    }
}

/// The supervisor's axial force limit, in N.
pub const MAX_FORCE_N: Limit = Limit {
    lo: 0.1,
    hi: 20.0,
    unit: "N",
};

/// The feed after the detection, in mm.
pub const ADVANCE_MM: Limit = Limit {
    lo: 0.0,
    hi: 5.0,
    unit: "mm",
};

/// The response of a slower simulated axis, in s.
pub const RESPONSE_S: Limit = Limit {
    lo: 0.0,
    hi: 2.0,
    unit: "s",
};

/// A request checked: what the profile's setup and the controller take.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckedRun {
    /// The profile's overrides: pitch, speed, rate.
    pub overrides: InsertionOverrides,
    /// The controller's settings: the detector, the entry advance, the force limit.
    pub settings: TrialSettings,
    /// The slower axis's response, in s, if asked.
    pub response: Option<f64>,
}

impl RunRequest {
    /// Checks every value against its range (the robot's and the feed's from `rig`) and the
    /// detector's name; the error names the value as `naming` has it.
    ///
    /// # Errors
    /// [`InputError`]: `--pitch 45 is out of range: must be 1..30 deg (the robot's range)`.
    pub fn check(&self, rig: &RigConfig, naming: Naming) -> Result<CheckedRun, InputError> {
        let check = |key: &str, value: Option<f64>, limit: &Limit| match value {
            Some(v) if !limit.contains(v) => Err(InputError(format!(
                "{} {} is out of range: must be {limit}",
                naming.name(key),
                exact(v)
            ))),
            _ => Ok(()),
        };
        check("pitch_deg", self.pitch_deg, &pitch_deg(rig))?;
        check("speed_mm_s", self.speed_mm_s, &speed_mm_s(rig))?;
        check("rate_hz", self.rate_hz, &RATE_HZ)?;
        check("max_force_n", self.max_force_n, &MAX_FORCE_N)?;
        check("advance_mm", self.advance_mm, &ADVANCE_MM)?;
        check("response_s", self.response_s, &RESPONSE_S)?;
        let detector = match &self.detector {
            Some(name) => DetectorKind::from_name(name)
                .map_err(|e| InputError(format!("{}: {e}", naming.name("detector"))))?,
            None => DetectorKind::DEFAULT,
        };
        let confirmation = match self.confirm.as_deref() {
            None => None,
            Some("verdict") => Some(ConfirmMode::Record),
            Some("gate") => Some(ConfirmMode::Gate),
            Some(other) => {
                return Err(InputError(format!(
                    "{} {other:?}: must be verdict or gate",
                    naming.name("confirm")
                )));
            }
        }
        .map(|mode| ConfirmSettings {
            mode,
            ..ConfirmSettings::default()
        });
        let defaults = TrialSettings::default();
        Ok(CheckedRun {
            overrides: InsertionOverrides {
                pitch_deg: self.pitch_deg,
                speed_mm_s: self.speed_mm_s,
                rate_hz: self.rate_hz,
                ..InsertionOverrides::default()
            },
            settings: TrialSettings {
                detector,
                entry_advance: self
                    .advance_mm
                    .map_or(defaults.entry_advance, |a| (a * 1e-3, a * 1e-3)),
                max_force: self.max_force_n.unwrap_or(defaults.max_force),
                confirmation,
                ..defaults
            },
            response: self.response_s,
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests: a panic is a failure
mod tests {
    use super::*;

    #[test]
    fn the_ranges_are_the_rigs() {
        let paper = RigConfig::paper_robot();
        assert_eq!((pitch_deg(&paper).lo, pitch_deg(&paper).hi), (1.0, 30.0));
        assert_eq!(speed_mm_s(&paper).hi, 30.0);
        let mut steep = paper.clone();
        steep.stages.pitch.range_deg = [5.0, 60.0];
        steep.feed.max_speed_mm_s = 12.0;
        let r = RunRequest {
            pitch_deg: Some(45.0),
            ..RunRequest::default()
        };
        let e = r.check(&paper, Naming::Flags).unwrap_err().to_string();
        assert_eq!(
            e,
            "--pitch 45 is out of range: must be 1..30 deg (the robot's range)"
        );
        assert!(r.check(&steep, Naming::Keys).is_ok());
        let fast = RunRequest {
            speed_mm_s: Some(20.0),
            ..RunRequest::default()
        };
        assert!(fast.check(&paper, Naming::Keys).is_ok());
        let e = fast.check(&steep, Naming::Keys).unwrap_err().to_string();
        assert!(
            e.starts_with("speed_mm_s 20 is out of range: must be 0.1..12"),
            "{e}"
        );
    }

    #[test]
    fn every_value_is_checked_and_named_as_its_user_wrote_it() {
        let rig = RigConfig::paper_robot();
        for (r, flag, key) in [
            (
                RunRequest {
                    rate_hz: Some(0.5),
                    ..RunRequest::default()
                },
                "--rate 0.5",
                "rate_hz 0.5",
            ),
            (
                RunRequest {
                    max_force_n: Some(f64::NAN),
                    ..RunRequest::default()
                },
                "--max-force-n NaN",
                "max_force_n NaN",
            ),
            (
                RunRequest {
                    advance_mm: Some(6.0),
                    ..RunRequest::default()
                },
                "--advance-mm 6",
                "advance_mm 6",
            ),
            (
                RunRequest {
                    response_s: Some(-1.0),
                    ..RunRequest::default()
                },
                "--response-s -1",
                "response_s -1",
            ),
            (
                RunRequest {
                    detector: Some("psychic".into()),
                    ..RunRequest::default()
                },
                "--detector: ",
                "detector: ",
            ),
        ] {
            let e = r.check(&rig, Naming::Flags).unwrap_err().to_string();
            assert!(e.starts_with(flag), "{e}");
            let e = r.check(&rig, Naming::Keys).unwrap_err().to_string();
            assert!(e.starts_with(key), "{e}");
        }
        let ok = RunRequest {
            advance_mm: Some(0.0),
            max_force_n: Some(2.0),
            detector: Some("paper".into()),
            ..RunRequest::default()
        }
        .check(&rig, Naming::Flags)
        .unwrap();
        assert_eq!(ok.settings.entry_advance, (0.0, 0.0));
        assert_eq!(ok.settings.max_force, 2.0);
        assert_eq!(ok.settings.detector.name(), "paper");
    }
}
