//! The plan as the predictor uses it: the model's curve for the planned geometry (paper Eq. 8,
//! 12 and the rupture envelope of `vena_model::force`), in the tip's vertical depth.

#[cfg(feature = "scenario")]
use vena_model::NeedlePose;
#[cfg(feature = "scenario")]
use vena_model::path::{Medium, Path, Surface};
#[cfg(feature = "scenario")]
use vena_sim::Scenario;

/// Why a plan cannot be predicted from.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PlanError {
    /// The planned path does not meet the vessel.
    #[error(
        "the planned path misses the vessel (pitch {pitch_deg:.1} deg, vein at {depth_mm:.2} mm): nothing to predict"
    )]
    MissesVessel {
        /// The plan's pitch, in deg.
        pitch_deg: f64,
        /// The vein's centre depth, in mm.
        depth_mm: f64,
    },
    /// A value is outside its range.
    #[error("{name} = {value} is outside {range}")]
    OutOfRange {
        /// Which value.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range.
        range: &'static str,
    },
}

/// What the predictor knows before the needle moves: the planned wall and the model's law for
/// it, all in SI, depths vertical below the skin (the `depth_m` of `vena_detect`'s samples).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    /// sin of the pitch.
    pub sin_pitch: f64,
    /// Depth where the tip meets the wall's undeformed outer surface on the planned path, in m.
    pub wall_depth_m: f64,
    /// Standard deviation of that depth (the image's or the profile's uncertainty), in m
    /// (default: 0.5 mm).
    pub wall_depth_sd_m: f64,
    /// The wall's elastic ramp in depth: F_E = k (z - z0)^2 with k = C sin(theta) / sin(pitch)^2
    /// (Eq. 8 with h = (z - z0) sin(theta) / sin(pitch)), in N/m^2.
    pub ramp_n_per_m2: f64,
    /// Elastic force at which the wall ruptures (the rupture envelope at the planned angle and
    /// speed), in N.
    pub rupture_elastic_n: f64,
    /// Cutting force (Eq. 12) in the tissue around the vessel at the planned speed, in N: what
    /// the tip carries into the wall.
    pub cutting_around_n: f64,
    /// Lateral force per axial tip force of the bevel (the needle's), dimensionless.
    pub bevel_lateral_ratio: f64,
    /// Depth of the vessel's far side on the planned path, in m.
    pub back_wall_depth_m: f64,
    /// Depth where the path enters the tissue around the vessel (its layer's top), and at least
    /// the skin's thickness, in m: the wall's ramp cannot start above it.
    pub around_top_m: f64,
}

impl Plan {
    /// The plan for `scenario` (the planned subject: the profile's nominal one aimed by the
    /// plan's pose) at feed speed `speed` (m/s).
    ///
    /// # Errors
    /// [`PlanError::MissesVessel`] when the path does not meet the vessel;
    /// [`PlanError::OutOfRange`] for a speed outside 0.1..30 mm/s.
    #[cfg(feature = "scenario")]
    pub fn from_scenario(scenario: &Scenario, speed: f64) -> Result<Self, PlanError> {
        if !(1e-4..=3e-2).contains(&speed) {
            return Err(PlanError::OutOfRange {
                name: "speed_mm_s",
                value: speed * 1e3,
                range: "0.1..30 mm/s",
            });
        }
        let sin_pitch = scenario.pose.pitch.sin();
        let path = Path::new(
            &scenario.stack,
            &scenario.vessel,
            &scenario.pose,
            0.0,
            scenario.needle.length,
        );
        let misses = || PlanError::MissesVessel {
            pitch_deg: scenario.pose.pitch.to_degrees(),
            depth_mm: scenario.vessel.centre_depth * 1e3,
        };
        let i = path
            .segments
            .iter()
            .position(|s| s.entry == Surface::VesselOuter)
            .ok_or_else(misses)?;
        let wall = path.segments[i];
        let before = i.checked_sub(1).map(|j| path.segments[j]);
        let around = match before.map(|s| s.medium) {
            Some(m @ Medium::Layer(_)) => scenario.mechanics(m),
            _ => None,
        };
        let m = &scenario.vessel.wall;
        let roll = vena_model::vessel::BevelRollEffect::roll_factor(scenario.pose.roll);
        let compliance = 1.0 + scenario.vessel.roll_effect.deflection_gain * roll;
        let c = m.elastic_coefficient(scenario.needle.bevel_angle, compliance);
        // F_E = C h^2 / sin(theta) with h = (d - d0) sin(theta) along the needle, d = z / sin(p).
        let k = c * wall.sin_theta / (sin_pitch * sin_pitch);
        let back = path
            .segments
            .iter()
            .find(|s| s.entry == Surface::BackWall)
            .map_or(wall.end, |s| s.start);
        Ok(Self {
            sin_pitch,
            wall_depth_m: wall.start * sin_pitch,
            wall_depth_sd_m: 0.5e-3,
            ramp_n_per_m2: k,
            rupture_elastic_n: m.rupture_force(wall.sin_theta, speed),
            cutting_around_n: around.map_or(0.0, |t| {
                t.cutting_force(scenario.needle.outer_radius, speed)
            }),
            bevel_lateral_ratio: scenario.needle.bevel_lateral_ratio,
            back_wall_depth_m: back * sin_pitch,
            // A vein never lies in the skin: a plan that puts it there (a shallow depth
            // estimate) still waits for the skin's own ramp and rupture to pass.
            around_top_m: (before.map_or(0.0, |s| s.start) * sin_pitch)
                .max(scenario.stack.layers.first().map_or(0.0, |l| l.thickness)),
        })
    }

    /// The plan of an insertion aimed at a vein whose centre the planner puts at
    /// `planned_centre_depth_m` (vertical, below the skin: the image's or the profile's
    /// estimate), on `nominal` (the profile's nominal subject at the insertion's pitch), at feed
    /// speed `speed` (m/s): the nominal subject with its vein at that depth, the needle aimed at
    /// its centre. A vein never lies in the skin: a centre that would put its wall within
    /// 0.05 mm under the skin is taken 0.05 mm below it (as the rig's planner does).
    ///
    /// # Errors
    /// As [`Plan::from_scenario`].
    #[cfg(feature = "scenario")]
    pub fn for_planned_vein(
        nominal: &Scenario,
        planned_centre_depth_m: f64,
        speed: f64,
    ) -> Result<Self, PlanError> {
        if !(planned_centre_depth_m.is_finite() && (0.0..=0.05).contains(&planned_centre_depth_m)) {
            return Err(PlanError::OutOfRange {
                name: "vein_depth_mm",
                value: planned_centre_depth_m * 1e3,
                range: "0..50 mm",
            });
        }
        let mut planned = nominal.clone();
        let skin = planned.stack.layers.first().map_or(0.0, |l| l.thickness);
        planned.vessel.centre_depth =
            planned_centre_depth_m.max(skin + planned.vessel.outer_radius + 0.05e-3);
        let pose = planned.pose;
        planned.pose = NeedlePose::aimed_at(
            pose.pitch,
            pose.yaw,
            pose.roll,
            [0.0, planned.vessel.lateral_position],
            planned.vessel.centre_depth,
        );
        Self::from_scenario(&planned, speed)
    }

    /// Depth travelled on the model's ramp from the force `from_n` to `to_n` (elastic), in m.
    pub fn ramp_depth(k: f64, from_n: f64, to_n: f64) -> f64 {
        (to_n.max(0.0) / k).sqrt() - (from_n.max(0.0) / k).sqrt()
    }
}
