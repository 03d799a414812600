//! Profiles: a set-up (tissue stack, vessel, needle, insertion, sensor) and its subject
//! variability, as TOML in domain units. The built-in ones live in `profiles/*.toml` and are
//! compiled in; a path loads a user's own.

use std::io::Read;
use std::path::Path as FsPath;

use serde::Deserialize;
use vena_model::{
    BevelRollEffect, Cutting, Friction, Layer, Material, ModelError, Needle, NeedlePose, Rupture,
    StretchRange, TissueMechanics, TissueStack, Vessel,
};

use crate::insertion::{FeedProfile, InsertionConfig};
use crate::limits;
use crate::scenario::Scenario;
use crate::sensor::SensorModel;
use crate::variability::Variability;

/// The built-in profiles: (name, TOML text).
pub const BUILTIN: [(&str, &str); 3] = [
    (
        "paper-ansys",
        include_str!("../../../profiles/paper-ansys.toml"),
    ),
    (
        "pork-phantom",
        include_str!("../../../profiles/pork-phantom.toml"),
    ),
    (
        "rabbit-ear",
        include_str!("../../../profiles/rabbit-ear.toml"),
    ),
];

/// The profile used when none is named.
pub const DEFAULT_PROFILE: &str = "paper-ansys";

/// What can go wrong loading a profile. The cause is the error's source, not repeated in its
/// message: print the chain (`{:#}` of an `anyhow::Error`) to see both.
#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    /// Neither a built-in name nor a readable file.
    #[error(
        "unknown profile '{name}': not a built-in profile ({}) and not a readable file",
        builtin_names()
    )]
    Unknown {
        /// What the user gave.
        name: String,
        /// Why it could not be read as a file.
        #[source]
        source: std::io::Error,
    },
    /// TOML syntax or type error.
    #[error("{source_name}: not a valid profile")]
    Parse {
        /// File (or built-in name).
        source_name: String,
        /// The parser's error, with line, column and field.
        #[source]
        source: toml::de::Error,
    },
    /// A physically invalid value.
    #[error("{source_name}: invalid profile")]
    Invalid {
        /// File (or built-in name).
        source_name: String,
        /// What is wrong.
        #[source]
        error: ModelError,
    },
    /// A file larger than any profile ([`MAX_PROFILE_BYTES`]), or endless (`/dev/zero`).
    #[error("{name}: larger than {max} bytes, not a profile")]
    TooLarge {
        /// What the user gave.
        name: String,
        /// The limit, in bytes.
        max: u64,
    },
}

/// Largest profile file read, in bytes (the built-in ones are about 6 kB).
pub const MAX_PROFILE_BYTES: u64 = 1 << 20;

impl ProfileError {
    /// Whether the user's input is at fault: always, a profile is input (a name, a file, its
    /// values).
    pub fn is_bad_input(&self) -> bool {
        match self {
            Self::Unknown { .. }
            | Self::Parse { .. }
            | Self::Invalid { .. }
            | Self::TooLarge { .. } => true,
        }
    }
}

/// Names of the built-in profiles, comma-separated.
pub fn builtin_names() -> String {
    BUILTIN.map(|(n, _)| n).join(", ")
}

/// A material as written in a profile (MPa, 1/MPa).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "model", rename_all = "kebab-case", deny_unknown_fields)]
pub enum MaterialSpec {
    /// Yeoh.
    Yeoh {
        /// C10, MPa.
        c10_mpa: f64,
        /// C20, MPa.
        c20_mpa: f64,
        /// D1, 1/MPa.
        d1_per_mpa: f64,
        /// D2, 1/MPa.
        #[serde(default)]
        d2_per_mpa: f64,
    },
    /// Mooney-Rivlin.
    MooneyRivlin {
        /// C10, MPa.
        c10_mpa: f64,
        /// C01, MPa.
        c01_mpa: f64,
        /// D1, 1/MPa.
        d1_per_mpa: f64,
    },
    /// Linear elastic.
    Linear {
        /// Young's modulus, MPa.
        youngs_modulus_mpa: f64,
        /// Poisson ratio.
        poisson_ratio: f64,
    },
}

impl MaterialSpec {
    fn to_material(&self) -> Material {
        const MPA: f64 = 1e6;
        match *self {
            Self::Yeoh {
                c10_mpa,
                c20_mpa,
                d1_per_mpa,
                d2_per_mpa,
            } => Material::Yeoh {
                c10: c10_mpa * MPA,
                c20: c20_mpa * MPA,
                d1: d1_per_mpa / MPA,
                d2: d2_per_mpa / MPA,
            },
            Self::MooneyRivlin {
                c10_mpa,
                c01_mpa,
                d1_per_mpa,
            } => Material::MooneyRivlin {
                c10: c10_mpa * MPA,
                c01: c01_mpa * MPA,
                d1: d1_per_mpa / MPA,
            },
            Self::Linear {
                youngs_modulus_mpa,
                poisson_ratio,
            } => Material::Linear {
                youngs_modulus: youngs_modulus_mpa * MPA,
                poisson_ratio,
            },
        }
    }
}

/// A tissue's force-law parameters as written in a profile.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TissueSpec {
    /// Constitutive law.
    pub material: MaterialSpec,
    /// Critical load of the rupture envelope, N.
    pub rupture_force_n: f64,
    /// Tangential weight of the envelope, 0..1 (default 1).
    #[serde(default = "one")]
    pub shear_weight: f64,
    /// Effective-modulus factor of the surface (default 1).
    #[serde(default = "one")]
    pub modulus_factor: f64,
    /// Fall of the rupture load with speed, F_r (V / 10 mm/s)^-n (default 0).
    #[serde(default)]
    pub rupture_rate_exponent: f64,
    /// J0, J/m^2.
    pub toughness_j_m2: f64,
    /// J1, rise of toughness per speed, J/m^2 per mm/s (default 0).
    #[serde(default)]
    pub toughness_per_speed_j_m2_per_mm_s: f64,
    /// Winkler modulus, kPa/mm (= 1e6 Pa/m).
    pub winkler_kpa_per_mm: f64,
    /// Grip of the membrane's puncture hole, N of normal load (default 0).
    #[serde(default)]
    pub puncture_grip_n: f64,
}

fn one() -> f64 {
    1.0
}

impl TissueSpec {
    fn to_mechanics(&self, range: StretchRange) -> Result<TissueMechanics, ModelError> {
        TissueMechanics::new(
            self.material.to_material(),
            Rupture {
                critical_force: self.rupture_force_n,
                shear_weight: self.shear_weight,
                modulus_factor: self.modulus_factor,
                rate_exponent: self.rupture_rate_exponent,
            },
            Cutting {
                toughness: self.toughness_j_m2,
                toughness_per_speed: self.toughness_per_speed_j_m2_per_mm_s * 1e3,
            },
            self.winkler_kpa_per_mm * 1e6,
            self.puncture_grip_n,
            range,
        )
        .map_err(|e| rename_si_error(e, self))
    }
}

/// The model checks SI values; name the profile's fields and units instead.
fn rename_si_error(e: ModelError, spec: &TissueSpec) -> ModelError {
    let ModelError::Invalid {
        field,
        value,
        allowed,
    } = e
    else {
        return e;
    };
    let renamed = match field.as_str() {
        "rupture.critical_force" => ("rupture_force_n", spec.rupture_force_n, "0.0001..100"),
        "rupture.shear_weight" => ("shear_weight", spec.shear_weight, "0..1"),
        "rupture.modulus_factor" => ("modulus_factor", spec.modulus_factor, "0.001..10"),
        "rupture.rate_exponent" => ("rupture_rate_exponent", spec.rupture_rate_exponent, "0..2"),
        "cutting.toughness" => ("toughness_j_m2", spec.toughness_j_m2, "0..1e6"),
        "cutting.toughness_per_speed" => (
            "toughness_per_speed_j_m2_per_mm_s",
            spec.toughness_per_speed_j_m2_per_mm_s,
            "0..1e5",
        ),
        "winkler_modulus" => ("winkler_kpa_per_mm", spec.winkler_kpa_per_mm, "0..1e7"),
        "puncture_grip" => ("puncture_grip_n", spec.puncture_grip_n, "0..100"),
        // Material fields are already named as in the profile (or in Pa for the moduli).
        _ => {
            return ModelError::Invalid {
                field,
                value,
                allowed,
            };
        }
    };
    ModelError::invalid(renamed.0, renamed.1, renamed.2)
}

/// One layer in a profile.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LayerSpec {
    /// Name (`skin`, `fat`, ...).
    pub name: String,
    /// Thickness, mm.
    pub thickness_mm: f64,
    /// Force-law parameters.
    #[serde(flatten)]
    pub tissue: TissueSpec,
}

/// The vessel in a profile.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct VesselSpec {
    /// Depth of the vessel's axis below the skin, mm.
    pub depth_mm: f64,
    /// Lateral position of the axis, mm (default 0).
    #[serde(default)]
    pub lateral_mm: f64,
    /// Outer diameter, mm.
    pub outer_diameter_mm: f64,
    /// Inner diameter, mm.
    pub inner_diameter_mm: f64,
    /// Lateral tether stiffness, N/mm (default: inf, fixed).
    #[serde(default = "infinite")]
    pub tether_n_per_mm: f64,
    /// Blood pressure, kPa (default 1).
    #[serde(default = "one")]
    pub blood_pressure_kpa: f64,
    /// Bevel-roll effect on the wall's deflection at rupture (default 0).
    #[serde(default)]
    pub roll_deflection_gain: f64,
    /// Bevel-roll effect: extra grip of the wall's hole, bevel down, N (default 0).
    #[serde(default)]
    pub roll_extra_grip_n: f64,
    /// The wall tissue.
    pub wall: TissueSpec,
}

fn infinite() -> f64 {
    f64::INFINITY
}

/// The needle in a profile.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NeedleSpec {
    /// Gauge (sets the outer diameter).
    pub gauge: u32,
    /// Bevel angle, deg.
    pub bevel_deg: f64,
    /// Free length, mm.
    pub length_mm: f64,
    /// Mass on the sensor, g (default 2).
    #[serde(default = "two")]
    pub mass_g: f64,
    /// Lateral tip force per tip force from the bevel (default 0.1).
    #[serde(default = "tenth")]
    pub bevel_lateral_ratio: f64,
}

fn two() -> f64 {
    2.0
}
fn tenth() -> f64 {
    0.1
}

/// Friction in a profile.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FrictionSpec {
    /// mu_s.
    pub static_coefficient: f64,
    /// mu_k.
    pub kinetic_coefficient: f64,
    /// Stribeck speed, mm/s.
    pub stribeck_speed_mm_s: f64,
    /// Viscous coefficient, N s/m (default 0).
    #[serde(default)]
    pub viscous_n_s_per_m: f64,
}

/// The nominal insertion of a profile.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InsertionSpec {
    /// Pitch, deg.
    pub pitch_deg: f64,
    /// Yaw, deg (default 0).
    #[serde(default)]
    pub yaw_deg: f64,
    /// Roll of the bevel, deg (default 0).
    #[serde(default)]
    pub roll_deg: f64,
    /// Feed speed, mm/s.
    pub speed_mm_s: f64,
    /// Start distance of the tip above the skin along the needle, mm (default 1).
    #[serde(default = "one")]
    pub approach_mm: f64,
    /// Feed distance past the vessel's centre at which an open-loop insertion stops, mm
    /// (default 0: stop at the centre, as the paper's simulations).
    #[serde(default)]
    pub past_centre_mm: f64,
}

/// Sensor in a profile.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Resolution, N (default 1/80).
    #[serde(default = "eightieth")]
    pub resolution_n: f64,
    /// Noise sd, N (default 0.003).
    #[serde(default = "noise")]
    pub noise_sd_n: f64,
    /// Initial bias sd, N (default 0.05).
    #[serde(default = "bias")]
    pub bias_sd_n: f64,
    /// Drift, N/sqrt(s) (default 0.001).
    #[serde(default = "drift")]
    pub drift_n_per_sqrt_s: f64,
}

fn eightieth() -> f64 {
    1.0 / 80.0
}
fn noise() -> f64 {
    0.003
}
fn bias() -> f64 {
    0.05
}
fn drift() -> f64 {
    0.001
}

/// Drucker stability range of a profile.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DruckerSpec {
    /// Smallest principal stretch checked.
    pub min_stretch: f64,
    /// Largest principal stretch checked.
    pub max_stretch: f64,
}

/// A whole profile, as written.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// Name.
    pub name: String,
    /// One-line description.
    pub description: String,
    /// Needle.
    pub needle: NeedleSpec,
    /// Nominal insertion.
    pub insertion: InsertionSpec,
    /// Sensor.
    pub sensor: SensorSpec,
    /// Friction.
    pub friction: FrictionSpec,
    /// Stretch range for the Drucker check (default 0.7..1.5).
    pub drucker: Option<DruckerSpec>,
    /// Layers, skin first.
    pub layers: Vec<LayerSpec>,
    /// The vein.
    pub vessel: VesselSpec,
    /// Subject variability for cohorts.
    #[serde(default)]
    pub variability: Variability,
}

/// Overrides of a profile's nominal insertion, in domain units (CLI flags).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InsertionOverrides {
    /// Pitch, deg.
    pub pitch_deg: Option<f64>,
    /// Yaw, deg.
    pub yaw_deg: Option<f64>,
    /// Roll, deg.
    pub roll_deg: Option<f64>,
    /// Speed, mm/s.
    pub speed_mm_s: Option<f64>,
    /// Sample rate, Hz.
    pub rate_hz: Option<f64>,
}

/// A profile resolved into SI model objects.
#[derive(Clone, Debug, PartialEq)]
pub struct Setup {
    /// The scenario (nominal subject, aimed at the vessel's centre).
    pub scenario: Scenario,
    /// Feed speed, m/s.
    pub speed: f64,
    /// Start of the tip above the skin, m.
    pub approach: f64,
    /// Feed past the vessel centre where open-loop insertions stop, m.
    pub past_centre: f64,
    /// The sensor.
    pub sensor: SensorModel,
}

/// How short of the hub an open-loop insertion stops, in m: the needle is never driven in to
/// its hub.
pub const HUB_MARGIN: f64 = 0.5e-3;

impl Setup {
    /// The profile's open-loop insertion of `scenario` (the nominal one or a sampled subject):
    /// from the approach distance above the skin to `past_centre` (m) beyond the vessel's centre,
    /// capped [`HUB_MARGIN`] short of the hub, at the profile's speed and sensor.
    pub fn open_loop(&self, scenario: &Scenario, past_centre: f64, seed: u64) -> InsertionConfig {
        let end = (scenario.vessel_centre_distance() + past_centre)
            .min(scenario.needle.length - HUB_MARGIN);
        InsertionConfig {
            feed: FeedProfile::constant(-self.approach, end, self.speed),
            sensor: self.sensor,
            seed,
        }
    }
}

impl Profile {
    /// A built-in profile by name, or a TOML file by path.
    pub fn load(name_or_path: &str) -> Result<Self, ProfileError> {
        if let Some((name, text)) = BUILTIN.iter().find(|(n, _)| *n == name_or_path) {
            return Self::parse(text, name);
        }
        let path = FsPath::new(name_or_path);
        let unknown = |source| ProfileError::Unknown {
            name: name_or_path.into(),
            source,
        };
        // Read through a bounded reader: a hostile path (`/dev/zero`) must not fill the memory.
        let mut text = String::new();
        std::fs::File::open(path)
            .and_then(|f| f.take(MAX_PROFILE_BYTES + 1).read_to_string(&mut text))
            .map_err(unknown)?;
        if text.len() as u64 > MAX_PROFILE_BYTES {
            return Err(ProfileError::TooLarge {
                name: name_or_path.into(),
                max: MAX_PROFILE_BYTES,
            });
        }
        Self::parse(&text, name_or_path)
    }

    /// Parses and validates TOML text; `source_name` names it in errors.
    pub fn parse(text: &str, source_name: &str) -> Result<Self, ProfileError> {
        let profile: Profile = toml::from_str(text).map_err(|source| ProfileError::Parse {
            source_name: source_name.into(),
            source,
        })?;
        profile
            .setup(&InsertionOverrides::default())
            .map_err(|error| ProfileError::Invalid {
                source_name: source_name.into(),
                error,
            })?;
        profile
            .variability
            .validate()
            .map_err(|error| ProfileError::Invalid {
                source_name: source_name.into(),
                error,
            })?;
        Ok(profile)
    }

    /// The Drucker range.
    pub fn stretch_range(&self) -> StretchRange {
        self.drucker
            .as_ref()
            .map_or_else(StretchRange::default, |d| StretchRange {
                min: d.min_stretch,
                max: d.max_stretch,
            })
    }

    /// Resolves the profile, with `overrides`, into model objects; checks every value.
    pub fn setup(&self, overrides: &InsertionOverrides) -> Result<Setup, ModelError> {
        let range = self.stretch_range();
        if !(range.min > 0.0 && range.min < 1.0 && range.max > 1.0 && range.max < 10.0) {
            return Err(ModelError::invalid(
                "drucker.min_stretch/max_stretch",
                range.min,
                "0 < min_stretch < 1 < max_stretch < 10",
            ));
        }
        let mut layers = Vec::with_capacity(self.layers.len());
        for l in &self.layers {
            let ctx = format!("layers.{}", l.name);
            positive(
                &format!("{ctx}.thickness_mm"),
                l.thickness_mm,
                "0.001..200 mm",
                1e-3,
                200.0,
            )?;
            let mechanics = l.tissue.to_mechanics(range).map_err(|e| e.within(&ctx))?;
            layers.push(Layer {
                name: l.name.clone(),
                thickness: l.thickness_mm * 1e-3,
                mechanics,
            });
        }
        let stack = TissueStack::new(layers)?;
        let v = &self.vessel;
        positive(
            "vessel.outer_diameter_mm",
            v.outer_diameter_mm,
            "0.1..30 mm",
            0.1,
            30.0,
        )?;
        positive(
            "vessel.inner_diameter_mm",
            v.inner_diameter_mm,
            "0.05 mm .. outer_diameter_mm (exclusive)",
            0.05,
            v.outer_diameter_mm - 1e-3,
        )?;
        if !(v.tether_n_per_mm > 0.0) {
            return Err(ModelError::invalid(
                "vessel.tether_n_per_mm",
                v.tether_n_per_mm,
                "> 0 N/mm (inf: fixed)",
            ));
        }
        positive(
            "vessel.roll_deflection_gain",
            v.roll_deflection_gain,
            "0..10",
            0.0,
            10.0,
        )?;
        positive(
            "vessel.roll_extra_grip_n",
            v.roll_extra_grip_n,
            "0..10 N",
            0.0,
            10.0,
        )?;
        let vessel = Vessel {
            centre_depth: v.depth_mm * 1e-3,
            lateral_position: v.lateral_mm * 1e-3,
            outer_radius: 0.5 * v.outer_diameter_mm * 1e-3,
            inner_radius: 0.5 * v.inner_diameter_mm * 1e-3,
            wall: v
                .wall
                .to_mechanics(range)
                .map_err(|e| e.within("vessel.wall"))?,
            tether_stiffness: v.tether_n_per_mm * 1e3,
            blood_pressure: v.blood_pressure_kpa * 1e3,
            roll_effect: BevelRollEffect {
                deflection_gain: v.roll_deflection_gain,
                extra_grip: v.roll_extra_grip_n,
            },
        };
        let n = &self.needle;
        // The profile's keys in its units, so that an error names what the user wrote (the
        // model's own checks, in SI, back these up).
        positive("needle.bevel_deg", n.bevel_deg, "1..60 deg", 1.0, 60.0)?;
        positive("needle.length_mm", n.length_mm, "2..100 mm", 2.0, 100.0)?;
        positive("needle.mass_g", n.mass_g, "0..500 g", 0.0, 500.0)?;
        positive(
            "needle.bevel_lateral_ratio",
            n.bevel_lateral_ratio,
            "0..1",
            0.0,
            1.0,
        )?;
        let needle = Needle {
            outer_radius: 0.5
                * Needle::gauge_outer_diameter(n.gauge).map_err(|e| e.within("needle"))?,
            bevel_angle: n.bevel_deg.to_radians(),
            length: n.length_mm * 1e-3,
            mass: n.mass_g * 1e-3,
            bevel_lateral_ratio: n.bevel_lateral_ratio,
        };
        let f = &self.friction;
        positive(
            "friction.static_coefficient",
            f.static_coefficient,
            "0..5",
            0.0,
            5.0,
        )?;
        positive(
            "friction.kinetic_coefficient",
            f.kinetic_coefficient,
            "0..static_coefficient",
            0.0,
            f.static_coefficient,
        )?;
        positive(
            "friction.stribeck_speed_mm_s",
            f.stribeck_speed_mm_s,
            "0.001..10000 mm/s",
            1e-3,
            1e4,
        )?;
        positive(
            "friction.viscous_n_s_per_m",
            f.viscous_n_s_per_m,
            "0..10000 N s/m",
            0.0,
            1e4,
        )?;
        let friction = Friction {
            static_coefficient: f.static_coefficient,
            kinetic_coefficient: f.kinetic_coefficient,
            stribeck_speed: f.stribeck_speed_mm_s * 1e-3,
            viscous_coefficient: f.viscous_n_s_per_m,
        };
        let ins = &self.insertion;
        let pitch_deg = overrides.pitch_deg.unwrap_or(ins.pitch_deg);
        let speed_mm_s = overrides.speed_mm_s.unwrap_or(ins.speed_mm_s);
        let yaw_deg = overrides.yaw_deg.unwrap_or(ins.yaw_deg);
        let roll_deg = overrides.roll_deg.unwrap_or(ins.roll_deg);
        let rate_hz = overrides.rate_hz.unwrap_or(self.sensor.rate_hz);
        limits::PITCH_DEG.check("insertion.pitch_deg", pitch_deg)?;
        limits::YAW_DEG.check("insertion.yaw_deg", yaw_deg)?;
        limits::ROLL_DEG.check("insertion.roll_deg", roll_deg)?;
        limits::SPEED_MM_S.check("insertion.speed_mm_s", speed_mm_s)?;
        limits::RATE_HZ.check("sensor.rate_hz", rate_hz)?;
        // The needle enters the skin depth / tan(pitch) before the vein: within a metre.
        let entry_mm = v.depth_mm / pitch_deg.to_radians().tan();
        if entry_mm.abs() > 1000.0 {
            let least = (v.depth_mm.abs() / 1000.0).atan().to_degrees();
            return Err(ModelError::invalid(
                "insertion.pitch_deg",
                pitch_deg,
                format!(
                    "at least {least:.2} deg for a vessel {} mm deep: the needle would enter \
                     the skin {entry_mm:.0} mm from it (at most 1000 mm)",
                    v.depth_mm
                ),
            ));
        }
        positive(
            "insertion.approach_mm",
            ins.approach_mm,
            "0..20 mm",
            0.0,
            20.0,
        )?;
        positive(
            "insertion.past_centre_mm",
            ins.past_centre_mm,
            "-20..20 mm",
            -20.0,
            20.0,
        )?;
        let pose = NeedlePose::aimed_at(
            pitch_deg.to_radians(),
            yaw_deg.to_radians(),
            roll_deg.to_radians(),
            [0.0, vessel.lateral_position],
            vessel.centre_depth,
        );
        let s = &self.sensor;
        let sensor = SensorModel {
            rate_hz,
            resolution: s.resolution_n,
            noise_sd: s.noise_sd_n,
            bias_sd: s.bias_sd_n,
            drift: s.drift_n_per_sqrt_s,
            ..SensorModel::default()
        };
        sensor.validate()?;
        let scenario = Scenario {
            stack,
            vessel,
            needle,
            friction,
            pose,
        };
        scenario.validate()?;
        Ok(Setup {
            scenario,
            speed: speed_mm_s * 1e-3,
            approach: ins.approach_mm * 1e-3,
            past_centre: ins.past_centre_mm * 1e-3,
            sensor,
        })
    }
}

fn positive(field: &str, value: f64, allowed: &str, lo: f64, hi: f64) -> Result<(), ModelError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(ModelError::invalid(field, value, allowed))
    }
}
