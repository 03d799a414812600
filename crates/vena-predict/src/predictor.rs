//! The online predictor: the plan's curve, refitted to the force as it comes.

use crate::fit::LineFit;
use crate::plan::Plan;

/// One sample as the predictor sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time, in s.
    pub t_s: f64,
    /// Vertical depth of the tip below the skin, in m.
    pub depth_m: f64,
    /// Axial force, in N (positive against the feed).
    pub force_n: f64,
    /// Magnitude of the lateral force (Fx, Fy) on the needle, in N, if the sensor gives it.
    pub lateral_n: Option<f64>,
}

/// The predictor's thresholds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PredictorConfig {
    /// The window opens this many plan standard deviations above the planned wall and closes
    /// as far past the predicted rupture (default: 2).
    pub window_sds: f64,
    /// Rise above the carried force that starts the wall's ramp, in N (default: 0.02, a little
    /// over the sensor's 1/80 N count).
    pub onset_n: f64,
    /// Ramp samples before the fit replaces the plan's ramp (default: 3).
    pub min_ramp_samples: usize,
    /// A fitted ramp stiffer than this fraction of the model's is the wall deflecting; softer,
    /// it is sliding aside (default: 0.35).
    pub soft_ramp_ratio: f64,
    /// Lateral force beyond the bevel's share of the tip force that means a push aside, in N
    /// (default: 0.05).
    pub lateral_excess_n: f64,
}

impl Default for PredictorConfig {
    fn default() -> Self {
        Self {
            window_sds: 2.0,
            onset_n: 0.02,
            min_ramp_samples: 3,
            soft_ramp_ratio: 0.35,
            lateral_excess_n: 0.05,
        }
    }
}

/// What the predictor says after a sample.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Prediction {
    /// Top of the depth window of the vessel wall: where the tip meets it (fitted once the
    /// ramp is seen), in m.
    pub window_top_m: f64,
    /// Bottom of the window: the predicted rupture depth plus the margin, in m.
    pub window_bottom_m: f64,
    /// Predicted depth of the wall's rupture, in m.
    pub rupture_depth_m: f64,
    /// Predicted axial force at the rupture (the carried friction plus the wall's rupture
    /// load), in N; `None` before the force before the window is known.
    pub rupture_force_n: Option<f64>,
    /// Fitted ramp stiffness over the model's for the planned geometry, once fitted.
    pub ramp_ratio: Option<f64>,
    /// Whether the tip is on the wall's ramp.
    pub on_wall: bool,
    /// Whether the vessel is being pushed aside: a ramp softer than the model's, or a lateral
    /// force beyond the bevel's share.
    pub pushed_aside: bool,
    /// Whether the tip is past the window's bottom.
    pub window_passed: bool,
}

impl Prediction {
    /// Whether `depth_m` lies inside the window.
    pub fn in_window(&self, depth_m: f64) -> bool {
        depth_m >= self.window_top_m && depth_m <= self.window_bottom_m
    }
}

/// The model-based predictor for one insertion: O(1) work and no allocation per sample.
#[derive(Clone, Debug)]
pub struct Predictor {
    plan: Plan,
    config: PredictorConfig,
    /// Force against depth since the last surface gave way, before the wall's ramp.
    baseline: LineFit,
    /// Force carried into the wall (at the ramp's onset), in N.
    carried_n: Option<f64>,
    /// Depth of the first sample above the onset, in m.
    onset_depth_m: Option<f64>,
    /// sqrt(F_E) against depth on the ramp: sqrt(k) (z - z0).
    ramp: LineFit,
    /// Samples in a row above the onset, before the ramp is taken as started.
    above: usize,
    /// Largest elastic force seen on the ramp, in N.
    peak_elastic_n: f64,
    /// Depth of the previous sample, in m.
    last_depth_m: f64,
    /// Depth step between the last two samples, in m.
    step_m: f64,
    last: Prediction,
}

impl Predictor {
    /// A predictor for `plan`.
    pub fn new(plan: Plan, config: PredictorConfig) -> Self {
        let mut p = Self {
            plan,
            config,
            baseline: LineFit::default(),
            carried_n: None,
            onset_depth_m: None,
            ramp: LineFit::default(),
            above: 0,
            peak_elastic_n: 0.0,
            last_depth_m: f64::NAN,
            step_m: 0.0,
            last: Prediction {
                window_top_m: 0.0,
                window_bottom_m: 0.0,
                rupture_depth_m: 0.0,
                rupture_force_n: None,
                ramp_ratio: None,
                on_wall: false,
                pushed_aside: false,
                window_passed: false,
            },
        };
        p.last = p.predict(f64::NEG_INFINITY, None);
        p
    }

    /// The plan.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// The last prediction (the plan's before any sample).
    pub fn prediction(&self) -> Prediction {
        self.last
    }

    /// Forgets the force seen: ready for a new insertion on the same plan.
    pub fn reset(&mut self) {
        *self = Self::new(self.plan, self.config);
    }

    /// Where the window opens before the wall is seen: the plan's uncertainty above the wall,
    /// but not above the tissue around the vessel.
    fn window_open_m(&self) -> f64 {
        (self.plan.wall_depth_m - self.config.window_sds * self.plan.wall_depth_sd_m)
            .max(self.plan.around_top_m)
    }

    /// The baseline's force at `depth_m`, in N.
    fn baseline_at(&self, depth_m: f64) -> Option<f64> {
        match self.baseline.line() {
            Some((a, b)) if self.baseline.len() >= 4 => Some(a + b * depth_m),
            _ => self.baseline.mean_y(),
        }
    }

    /// Feeds one sample; returns the prediction after it. Samples with a non-finite depth or
    /// force leave the state as it was.
    pub fn update(&mut self, s: &Sample) -> Prediction {
        if !(s.depth_m.is_finite() && s.force_n.is_finite()) {
            return self.last;
        }
        let z = s.depth_m;
        if self.last_depth_m.is_finite() {
            self.step_m = (z - self.last_depth_m).abs();
        }
        self.last_depth_m = z;
        let open = self.window_open_m();
        if self.carried_n.is_none() && z >= 0.0 {
            match self.baseline_at(z).map(|b| s.force_n - b) {
                Some(rise) if rise > self.config.onset_n => {
                    // A surface is being pressed: the wall's, inside the window; above it, one
                    // the tip must pierce first (its drop restarts the baseline).
                    if z >= open {
                        self.above += 1;
                        if self.above == 1 {
                            self.onset_depth_m = Some(z);
                        }
                        if self.above >= 2 {
                            let start = self.onset_depth_m.unwrap_or(z);
                            self.carried_n = self.baseline_at(start);
                        }
                    }
                }
                Some(rise) if rise < -self.config.onset_n => {
                    // A surface gave way: the force the tip carries starts again from here.
                    self.baseline = LineFit::default();
                    self.baseline.add(z, s.force_n);
                    self.above = 0;
                    self.onset_depth_m = None;
                }
                _ => {
                    self.above = 0;
                    self.onset_depth_m = None;
                    self.baseline.add(z, s.force_n);
                }
            }
        }
        if let Some(carried) = self.carried_n {
            // F = F_f + F_E with F_f the carried force less the cutting force (the friction,
            // constant while the tip presses a surface: `vena_sim::plant`).
            let elastic = s.force_n - carried + self.plan.cutting_around_n;
            // Off the ramp by half its rise: the surface gave way (or slid off). If it was the
            // wall, the detector has stopped on it; if not (a layer above the vessel), the wall
            // is still ahead: look for its ramp again from here.
            let fell = elastic - self.plan.cutting_around_n
                < 0.5 * (self.peak_elastic_n - self.plan.cutting_around_n);
            if fell {
                self.carried_n = None;
                self.onset_depth_m = None;
                self.above = 0;
                self.ramp = LineFit::default();
                self.peak_elastic_n = 0.0;
                self.baseline = LineFit::default();
                self.baseline.add(z, s.force_n);
            } else if elastic > 0.0 {
                self.peak_elastic_n = self.peak_elastic_n.max(elastic);
                self.ramp.add(z, elastic.sqrt());
            }
        }
        self.last = self.predict(z, Some(s));
        self.last
    }

    fn predict(&self, z: f64, s: Option<&Sample>) -> Prediction {
        let plan = &self.plan;
        let k_model = plan.ramp_n_per_m2;
        let fitted = self
            .ramp
            .line()
            .filter(|_| self.ramp.len() >= self.config.min_ramp_samples)
            .filter(|&(_, b)| b > 0.0);
        // The wall's virtual zero-deflection depth z0 and its stiffness k.
        let (z0, k) = match fitted {
            Some((a, b)) => (-a / b, b * b),
            None => {
                let contact = self.onset_depth_m.unwrap_or(plan.wall_depth_m);
                (contact - (plan.cutting_around_n / k_model).sqrt(), k_model)
            }
        };
        let contact = z0 + (plan.cutting_around_n / k).sqrt();
        let rupture = z0 + (plan.rupture_elastic_n / k).sqrt();
        // Two samples' travel at least: the sample after a rupture still falls inside.
        let margin = 2.0 * self.step_m
            + if fitted.is_some() {
                0.25 * (rupture - contact).max(0.0) + 0.05e-3
            } else {
                self.config.window_sds * plan.wall_depth_sd_m
            };
        let top = if fitted.is_some() || self.onset_depth_m.is_some() {
            contact.min(self.onset_depth_m.unwrap_or(contact))
        } else {
            self.window_open_m()
        };
        let friction = self
            .carried_n
            .or_else(|| self.baseline_at(plan.wall_depth_m))
            .map(|c| c - plan.cutting_around_n);
        let ratio = fitted.map(|_| k / k_model);
        let on_wall = self.carried_n.is_some();
        let lateral_push = s.and_then(|s| s.lateral_n).is_some_and(|lat| {
            let tip = friction.map_or(0.0, |f| (s.map_or(0.0, |s| s.force_n) - f).max(0.0));
            lat - plan.bevel_lateral_ratio * tip > self.config.lateral_excess_n
        });
        let soft = ratio.is_some_and(|r| r < self.config.soft_ramp_ratio);
        Prediction {
            window_top_m: top,
            window_bottom_m: rupture + margin,
            rupture_depth_m: rupture,
            rupture_force_n: friction.map(|f| f + plan.rupture_elastic_n),
            ramp_ratio: ratio,
            on_wall,
            pushed_aside: soft || lateral_push,
            window_passed: z > rupture + margin,
        }
    }
}
