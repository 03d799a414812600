//! The insertion plant: the quasi-static needle-tissue interaction along the path, stepped by
//! the feed distance. It keeps what history the force law needs (which surfaces have ruptured,
//! where the vessel has been pushed) and reports ground-truth events as they happen.
//!
//! Force law (paper Eq. 16, generalised to layers, DESIGN.md):
//! - elastic stage while the tip deflects a surface: F = F_f + F_E(h) (Eq. 8);
//! - cutting stage inside a tissue: F = F_f + F_C (Eq. 12);
//! - vascular entry stage in the lumen: F = F_f (Eq. 15);
//!
//! with F_f the friction on every pierced layer (Eq. 13-15) plus the grip of pierced membranes.

use std::f64::consts::PI;

use vena_model::force::{deflection_at_force, elastic_force, winkler_normal_load};
use vena_model::path::{MIN_SIN_THETA, Medium, NeedlePose, Path, Surface};
use vena_model::vessel::BevelRollEffect;

use std::ops::Deref;

use crate::scenario::Scenario;

/// What the tip is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Not yet at the skin.
    Approach,
    /// Deflecting a surface (elastic deformation stage).
    Elastic,
    /// Cutting through a tissue (tissue cutting stage).
    Cutting,
    /// In the lumen (vascular entry stage).
    Lumen,
    /// Not moving.
    Rest,
    /// Moving back along the channel it cut.
    Withdrawal,
}

impl Stage {
    /// Name as written in traces.
    pub fn as_str(&self) -> &'static str {
        match self {
            Stage::Approach => "approach",
            Stage::Elastic => "elastic",
            Stage::Cutting => "cutting",
            Stage::Lumen => "lumen",
            Stage::Rest => "rest",
            Stage::Withdrawal => "withdrawal",
        }
    }
}

/// A ground-truth event.
#[derive(Clone, Debug, PartialEq)]
pub enum PlantEvent {
    /// A surface ruptured.
    Rupture {
        /// Which surface.
        surface: Surface,
        /// Time, in s.
        t: f64,
        /// Feed distance, in m.
        d: f64,
        /// Axial force just before the rupture (the peak), in N.
        force: f64,
        /// Deflection of the surface at rupture, in m.
        deflection: f64,
    },
    /// The tip entered the lumen.
    LumenEntry {
        /// Time, in s.
        t: f64,
        /// Feed distance, in m.
        d: f64,
        /// Axial force on entry, in N.
        force: f64,
    },
    /// The vessel slid away from under the tip.
    RolledAway {
        /// Time, in s.
        t: f64,
        /// Feed distance, in m.
        d: f64,
        /// Lateral displacement of the vessel, in m.
        shift: f64,
    },
}

/// The plant's output at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantOutput {
    /// Axial resistance on the needle, positive against the feed, in N.
    pub axial: f64,
    /// Lateral force on the tip in the sensor frame (x, y), in N.
    pub lateral: [f64; 2],
    /// What the tip is doing.
    pub stage: Stage,
    /// What the tip is in (`None` before the skin).
    pub medium: Option<Medium>,
}

/// The stateful plant for one insertion, on a scenario it borrows (`&Scenario`) or shares
/// (`Arc<Scenario>`).
#[derive(Debug)]
pub struct Plant<S: Deref<Target = Scenario>> {
    sc: S,
    /// The needle's pose: the scenario's, until a redirection pivots it about its skin
    /// puncture ([`Plant::redirect`]).
    pose: NeedlePose,
    /// The needle's unit direction in the tissue frame (the pose's).
    u: [f64; 3],
    path: Path,
    /// Winkler normal load of all segments before segment i, in N.
    cum_load: Vec<f64>,
    seg: usize,
    pressing: bool,
    /// Total grip of pierced membranes and the feed distance where each was pierced.
    grips: Vec<(f64, f64)>,
    shift: f64,
    rolled_away: bool,
    deepest: f64,
    last_t: f64,
    last_d: f64,
    roll_g: f64,
    speed: f64,
    /// Deflection the current surface already had when the tip reached it, in m: the tip's
    /// load on the tissue above (its cutting force) was already pressing on it.
    preload_deflection: f64,
    /// Ground-truth events so far.
    pub events: Vec<PlantEvent>,
}

impl<S: Deref<Target = Scenario>> Plant<S> {
    /// A plant with the tip just touching the skin (feed distance 0).
    pub fn new(sc: S) -> Self {
        let path = Path::new(&sc.stack, &sc.vessel, &sc.pose, 0.0, sc.needle.length);
        let pose = sc.pose;
        let u = pose.direction();
        let roll_g = BevelRollEffect::roll_factor(pose.roll);
        let mut plant = Self {
            sc,
            pose,
            u,
            cum_load: Vec::new(),
            path,
            seg: 0,
            pressing: true,
            grips: Vec::new(),
            shift: 0.0,
            rolled_away: false,
            deepest: 0.0,
            last_t: 0.0,
            last_d: f64::NEG_INFINITY,
            roll_g,
            speed: 0.0,
            preload_deflection: 0.0,
            events: Vec::new(),
        };
        plant.update_loads();
        plant
    }

    /// The needle's pose now (the scenario's, or where redirections pivoted it).
    pub fn pose(&self) -> NeedlePose {
        self.pose
    }

    /// Redirects the needle with its tip at feed `d` (m), withdrawn inside the tissue above
    /// the vessel (the skin not left): the stages pivot it about its skin puncture by
    /// `yaw_delta` (rad), so the puncture stays and the tip moves sideways in the tissue (DESIGN
    /// "Redirection"). The tissue below the tip on the new line is uncut: the tip cuts its way
    /// on from `d`, the channel above it is the one already cut. The vessel, no longer pressed,
    /// is back where its tether holds it (quasi-static: its shift relaxes to 0). Returns false,
    /// changing nothing, when the tip is not inside the tissue above the vessel (`d` at or above
    /// the skin, or past the vessel's top) or has reached the lumen.
    pub fn redirect(&mut self, d: f64, yaw_delta: f64) -> bool {
        let above_vessel = self
            .path
            .segments
            .iter()
            .find(|s| s.entry == Surface::VesselOuter)
            .is_none_or(|s| d < s.start);
        // A tip that reached the lumen is not redirected; one that only cut the wall (a path
        // grazing the tube) may be: the slit it left is off the new line.
        let reached_lumen = self
            .events
            .iter()
            .any(|e| matches!(e, PlantEvent::LumenEntry { .. }));
        let may = d > 0.0 && d <= self.deepest && yaw_delta.is_finite() && above_vessel;
        if !may || reached_lumen {
            return false;
        }
        self.pose.yaw += yaw_delta;
        self.u = self.pose.direction();
        self.shift = 0.0;
        self.rolled_away = false;
        self.grips.retain(|(at, _)| *at <= d);
        self.path = Path::new(
            &self.sc.stack,
            &self.sc.vessel,
            &self.pose,
            0.0,
            self.sc.needle.length,
        );
        self.seg = self.path.segment_index(d);
        self.pressing = false;
        self.preload_deflection = 0.0;
        self.deepest = d;
        self.last_d = d;
        self.update_loads();
        true
    }

    /// Lateral reaction of the vessel on the tip pressing its outer surface, along the sensor's
    /// x (the horizontal normal to the needle, [-sin yaw, cos yaw, 0] in the tissue frame), in
    /// N: the wall's normal load C h^2 (the one the tether balances in
    /// [`Plant::equilibrium_shift`]) along the tip's radial offset from the vessel's axis. It
    /// points away from the vessel: the side the vessel is on is the other one.
    fn vessel_reaction(&self, d: f64) -> f64 {
        let s = &self.path.segments[self.seg];
        if !self.pressing || s.entry != Surface::VesselOuter {
            return 0.0;
        }
        let (h, sin_theta) = self.deflection(d, self.shift);
        if h <= 0.0 {
            return 0.0;
        }
        let (c, _) = self.surface_law(sin_theta);
        let (dy, _, rho) = self.radial(d, self.shift);
        c * h * h * dy / rho * self.pose.yaw.cos()
    }

    /// Lateral displacement of the vessel so far, in m.
    pub fn vessel_shift(&self) -> f64 {
        self.shift
    }

    /// The path as it is now (with the vessel where it was pushed).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether the vessel slid away from under the tip.
    pub fn rolled_away(&self) -> bool {
        self.rolled_away
    }

    fn update_loads(&mut self) {
        let r = self.sc.needle.outer_radius;
        self.cum_load.clear();
        let mut acc = 0.0;
        for s in &self.path.segments {
            self.cum_load.push(acc);
            acc += winkler_normal_load(self.winkler(s.medium), r, s.end - s.start);
        }
    }

    fn winkler(&self, medium: Medium) -> f64 {
        self.sc.mechanics(medium).map_or(0.0, |m| m.winkler_modulus)
    }

    /// Normal load on the shaft with the tip at `d` (Eq. 14 summed over layers, plus grips).
    fn normal_load(&self, d: f64) -> f64 {
        let s = &self.path.segments[self.seg];
        let inside = if self.pressing {
            0.0
        } else {
            (d - s.start).max(0.0)
        };
        let grip: f64 = self
            .grips
            .iter()
            .filter(|(at, _)| *at <= d)
            .map(|(_, g)| g)
            .sum();
        self.cum_load[self.seg]
            + winkler_normal_load(self.winkler(s.medium), self.sc.needle.outer_radius, inside)
            + grip
    }

    fn friction(&self, d: f64, speed: f64) -> f64 {
        self.sc.friction.force(self.normal_load(d), speed)
    }

    /// Extra compliance of the surface from the bevel's roll (vessel wall only).
    fn roll_compliance(&self, surface: Surface) -> f64 {
        if Scenario::is_vessel_wall_surface(surface) {
            1.0 + self.sc.vessel.roll_effect.deflection_gain * self.roll_g
        } else {
            1.0
        }
    }

    /// Radial offset of the tip from the (shifted) vessel axis, (dy, dz, rho).
    fn radial(&self, d: f64, shift: f64) -> (f64, f64, f64) {
        // The tip at feed d: the entry plus d along the needle (`Pose::tip`).
        let tip_y = self.pose.entry[1] + d * self.u[1];
        let dy = tip_y - (self.sc.vessel.lateral_position + shift);
        let dz = d * self.u[2] + self.sc.vessel.centre_depth;
        (dy, dz, (dy * dy + dz * dz).sqrt().max(1e-12))
    }

    /// Deflection h and sin(theta) of the current surface with the tip at `d` and the vessel
    /// shifted by `shift`.
    fn deflection(&self, d: f64, shift: f64) -> (f64, f64) {
        let s = &self.path.segments[self.seg];
        let v = &self.sc.vessel;
        let u = self.u;
        let (dy, dz, rho) = self.radial(d, shift);
        let sin_theta = || {
            ((u[1] * dy + u[2] * dz) / rho)
                .abs()
                .clamp(MIN_SIN_THETA, 1.0)
        };
        let h0 = self.preload_deflection;
        match s.entry {
            Surface::Skin | Surface::LayerTop(_) => (h0 + (d - s.start) * s.sin_theta, s.sin_theta),
            Surface::VesselOuter => (h0 + v.outer_radius - rho, sin_theta()),
            Surface::BackWall => (h0 + rho - v.inner_radius, sin_theta()),
            Surface::VesselExit => (h0 + rho - v.outer_radius, sin_theta()),
            Surface::LumenEntry => (0.0, 1.0),
        }
    }

    /// Elastic coefficient and rupture force of the current surface at `sin_theta`.
    fn surface_law(&self, sin_theta: f64) -> (f64, f64) {
        let s = &self.path.segments[self.seg];
        let Some(m) = self.sc.mechanics(s.medium) else {
            return (0.0, f64::INFINITY);
        };
        let c = m.elastic_coefficient(self.sc.needle.bevel_angle, self.roll_compliance(s.entry));
        (c, m.rupture_force(sin_theta, self.speed))
    }

    /// Quasi-static lateral shift of the vessel with the tip at `d` pressing its outer surface:
    /// k_t shift = -F_n n_y, F_n = F_E sin(theta) = C h^2 the normal load (frictionless contact).
    fn equilibrium_shift(&self, d: f64) -> f64 {
        let kt = self.sc.vessel.tether_stiffness;
        let s = &self.path.segments[self.seg];
        if !kt.is_finite() || s.entry != Surface::VesselOuter {
            return self.shift;
        }
        let mut shift = self.shift;
        for _ in 0..30 {
            let (h, sin_theta) = self.deflection(d, shift);
            let (c, _) = self.surface_law(sin_theta);
            let (dy, _, rho) = self.radial(d, shift);
            let push = if h > 0.0 {
                -c * h * h * dy / rho / kt
            } else {
                shift
            };
            let next = 0.5 * shift + 0.5 * push;
            if (next - shift).abs() < 1e-9 {
                return next;
            }
            shift = next;
        }
        shift
    }

    /// Elastic force minus rupture force of the current surface at `d`, with the shift.
    fn rupture_margin(&self, d: f64) -> (f64, f64, f64, f64) {
        let shift = self.equilibrium_shift(d);
        let (h, sin_theta) = self.deflection(d, shift);
        let (c, f_r) = self.surface_law(sin_theta);
        (elastic_force(c, h, sin_theta) - f_r, h, shift, sin_theta)
    }

    fn time_at(&self, d: f64, t: f64, d_now: f64) -> f64 {
        if d_now > self.last_d && self.last_d.is_finite() {
            self.last_t + (d - self.last_d) / (d_now - self.last_d) * (t - self.last_t)
        } else {
            t
        }
    }

    /// Moves the tip to feed distance `d` (m) at time `t` (s), moving at `speed` (m/s), and
    /// returns the force on it. Events on the way are appended to `self.events`.
    pub fn advance(&mut self, t: f64, d: f64, speed: f64) -> PlantOutput {
        self.speed = speed;
        if d > self.deepest && d >= 0.0 {
            self.progress(t, d);
            self.deepest = d;
        }
        self.last_t = t;
        self.last_d = d;
        self.output(d, speed)
    }

    /// Walks the state forward from the deepest point so far to `d`.
    fn progress(&mut self, t: f64, d: f64) {
        loop {
            let seg = self.path.segments[self.seg];
            if self.pressing {
                let plane = matches!(seg.entry, Surface::Skin | Surface::LayerTop(_));
                let rupture_d = if plane {
                    let (c, f_r) = self.surface_law(seg.sin_theta);
                    let h = deflection_at_force(c, f_r, seg.sin_theta);
                    let at = seg.start + (h - self.preload_deflection).max(0.0) / seg.sin_theta;
                    (at <= d).then_some(at)
                } else {
                    self.find_rupture(d)
                };
                match rupture_d {
                    Some(at) => self.rupture(t, d, at),
                    None => {
                        if seg.entry == Surface::VesselOuter {
                            self.shift = self.equilibrium_shift(d);
                            self.check_rolled(t, d);
                        }
                        return;
                    }
                }
            } else if d >= seg.end && self.seg + 1 < self.path.segments.len() {
                let carried = self.cutting_force(seg.medium, self.speed);
                self.seg += 1;
                let next = self.path.segments[self.seg];
                self.pressing = next.entry.must_pierce();
                self.preload_deflection = 0.0;
                if self.pressing {
                    self.preload(next.start, carried);
                }
                if next.medium == Medium::Lumen {
                    let force = self.friction(next.start, self.speed);
                    let at = next.start;
                    self.events.push(PlantEvent::LumenEntry {
                        t: self.time_at(at, t, d),
                        d: at,
                        force,
                    });
                }
            } else {
                return;
            }
        }
    }

    /// Sets the deflection the current surface starts with, reached at feed distance `at` where
    /// the tip carries `carried` (N): the surface already bears that load. A tethered vessel has
    /// already moved aside under it, so the deflection is solved together with its shift, and the
    /// force stays continuous.
    fn preload(&mut self, at: f64, carried: f64) {
        let sin_theta = self.path.segments[self.seg].sin_theta;
        let (c, _) = self.surface_law(sin_theta);
        self.preload_deflection = deflection_at_force(c, carried, sin_theta);
        if self.path.segments[self.seg].entry != Surface::VesselOuter
            || !self.sc.vessel.tether_stiffness.is_finite()
        {
            return;
        }
        for _ in 0..20 {
            let shift = self.equilibrium_shift(at);
            let (h, sin_theta) = self.deflection(at, shift);
            let (c, _) = self.surface_law(sin_theta);
            let missing = deflection_at_force(c, carried, sin_theta) - h;
            self.shift = shift;
            if missing.abs() < 1e-10 {
                break;
            }
            self.preload_deflection += missing;
        }
    }

    /// Feed distance in (deepest, d] where the current curved surface ruptures, if it does.
    fn find_rupture(&self, d: f64) -> Option<f64> {
        let seg = self.path.segments[self.seg];
        if self.rupture_margin(d).0 < 0.0 {
            return None;
        }
        let (mut lo, mut hi) = (self.deepest.max(seg.start), d);
        if self.rupture_margin(lo).0 >= 0.0 {
            return Some(lo);
        }
        for _ in 0..48 {
            let mid = 0.5 * (lo + hi);
            if self.rupture_margin(mid).0 < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(hi)
    }

    fn rupture(&mut self, t: f64, d: f64, at: f64) {
        let seg = self.path.segments[self.seg];
        let (_, h, shift, sin_theta) = self.rupture_margin(at);
        let (c, _) = self.surface_law(sin_theta);
        let force = self.friction(at, self.speed) + elastic_force(c, h, sin_theta);
        self.events.push(PlantEvent::Rupture {
            surface: seg.entry,
            t: self.time_at(at, t, d),
            d: at,
            force,
            deflection: h,
        });
        if let Some(m) = self.sc.mechanics(seg.medium) {
            let extra = if Scenario::is_vessel_wall_surface(seg.entry) {
                self.sc.vessel.roll_effect.extra_grip * self.roll_g
            } else {
                0.0
            };
            let grip = m.puncture_grip + extra;
            if grip > 0.0 {
                self.grips.push((at, grip));
            }
        }
        self.pressing = false;
        if shift != self.shift {
            self.shift = shift;
            self.repath(at);
            self.keep_inside(at, seg.medium);
        }
    }

    /// After the vessel moved, the tip that has just ruptured into `medium` at `at` stays in it:
    /// the pre-loaded surface was already deflected ahead of the tube's undeformed outline, so
    /// the new path may put that outline a little further on; the segment is moved back to `at`.
    fn keep_inside(&mut self, at: f64, medium: Medium) {
        let segments = &mut self.path.segments;
        if segments[self.seg].medium == medium {
            return;
        }
        let Some(i) = (self.seg + 1..segments.len()).find(|&i| segments[i].medium == medium) else {
            return;
        };
        segments.drain(self.seg + 1..i);
        segments[self.seg].end = at;
        segments[self.seg + 1].start = at;
        self.seg += 1;
        self.update_loads();
    }

    /// Cutting counterforce (Eq. 12) of the tip moving through `medium` at `speed`, in N.
    /// None in the lumen, and none in the vessel wall: the wall is perforated when it ruptures,
    /// the crack running through its thickness, and the tip slides on through the hole (paper
    /// Eq. 16: the vascular entry stage follows the wall's elastic stage; "the cutting
    /// counterforce disappears").
    fn cutting_force(&self, medium: Medium, speed: f64) -> f64 {
        if medium == Medium::VesselWall {
            return 0.0;
        }
        self.sc
            .mechanics(medium)
            .map_or(0.0, |m| m.cutting_force(self.sc.needle.outer_radius, speed))
    }

    /// Recomputes the path after the vessel moved, keeping the tip at `d`.
    fn repath(&mut self, d: f64) {
        self.path = Path::new(
            &self.sc.stack,
            &self.sc.vessel,
            &self.pose,
            self.shift,
            self.sc.needle.length,
        );
        self.seg = self.path.segment_index(d);
        self.update_loads();
    }

    /// The vessel has rolled away when the tip no longer touches it and has passed the point of
    /// closest approach to its axis: the needle goes on beside it.
    fn check_rolled(&mut self, t: f64, d: f64) {
        let (h, _) = self.deflection(d, self.shift);
        let u = self.u;
        let (dy, dz, _) = self.radial(d, self.shift);
        let moving_away = u[1] * dy + u[2] * dz > 0.0;
        if h <= 0.0 && moving_away && !self.rolled_away {
            self.rolled_away = true;
            // The tube rests against the shaft's side: clear the line by the needle's radius.
            let r = self.sc.vessel.outer_radius + self.sc.needle.outer_radius;
            let side = if dy >= 0.0 { -1.0 } else { 1.0 };
            let tip_y = self.pose.tip(d)[1];
            let needed = tip_y + side * r - self.sc.vessel.lateral_position;
            if needed.abs() > self.shift.abs() {
                self.shift = needed;
            }
            self.events.push(PlantEvent::RolledAway {
                t,
                d,
                shift: self.shift,
            });
            self.pressing = false;
            self.preload_deflection = 0.0;
            self.repath(d);
        }
    }

    fn output(&self, d: f64, speed: f64) -> PlantOutput {
        if d < 0.0 {
            return PlantOutput {
                axial: 0.0,
                lateral: [0.0; 2],
                stage: Stage::Approach,
                medium: None,
            };
        }
        let seg = self.path.segments[self.seg];
        let r = self.sc.needle.outer_radius;
        if d < self.deepest - 1e-12 {
            // Back in the channel already cut: friction only, against the motion.
            let load_scale = (d / self.deepest).clamp(0.0, 1.0);
            let f = self
                .sc
                .friction
                .force(self.normal_load(self.deepest) * load_scale, speed);
            return PlantOutput {
                axial: if speed < 0.0 { -f } else { f },
                lateral: [0.0; 2],
                stage: if speed == 0.0 {
                    Stage::Rest
                } else {
                    Stage::Withdrawal
                },
                medium: Some(seg.medium),
            };
        }
        let friction = self.friction(d, speed);
        let (tip, stage) = if self.pressing {
            let (h, sin_theta) = self.deflection(d, self.shift);
            let (c, _) = self.surface_law(sin_theta);
            let f_e = elastic_force(c, h, sin_theta);
            // Pressing a vessel that slides aside, the tip still moves through the tissue
            // around it: it carries at least that tissue's cutting force. (The paper saw the
            // force keep rising when a vein rolled away, section 5.)
            let around = if seg.entry == Surface::VesselOuter {
                let outside = self.path.segments[self.seg.saturating_sub(1)].medium;
                self.cutting_force(outside, speed)
            } else {
                0.0
            };
            (f_e.max(around), Stage::Elastic)
        } else {
            match seg.medium {
                Medium::Lumen => (self.sc.vessel.blood_pressure * PI * r * r, Stage::Lumen),
                medium => (self.cutting_force(medium, speed), Stage::Cutting),
            }
        };
        let stage = if speed == 0.0 && stage != Stage::Elastic {
            Stage::Rest
        } else {
            stage
        };
        let lateral_mag = self.sc.needle.bevel_lateral_ratio * tip;
        let (sr, cr) = self.pose.roll.sin_cos();
        PlantOutput {
            axial: friction + tip,
            lateral: [lateral_mag * sr + self.vessel_reaction(d), lateral_mag * cr],
            stage,
            medium: Some(seg.medium),
        }
    }
}
