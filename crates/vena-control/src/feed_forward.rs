//! The predictor fed forward in the insertion (issue 23, item 2; `vena run --predictive`,
//! `vena cohort --predictive`): each fresh sample of the insertion updates the model-based
//! predictor of [`vena_predict`], and its prediction
//!
//! - sets the feed speed: slower from a little above the predicted window of the vessel wall to
//!   its bottom, the insertion speed elsewhere ([`FeedForward::speed`]);
//! - gates the detector: it is fed only the samples inside the window, so no drop far from the
//!   predicted wall stops the needle ([`FeedForward::gate`]);
//! - asks for a redirection ([`FeedForward::trigger`]) when the vessel is being pushed aside (a
//!   lateral reaction beyond the bevel's share; a ramp much softer than the model's if
//!   configured), the window passed with no surface giving way in it, or a surface is pressed
//!   again after the entry's drop (the path grazes the wall).
//!
//! A redirection ([`Redirect`], run by the controller in [`crate::Phase::Redirect`]): stop;
//! withdraw along the needle to above the predicted wall, the tip still under the skin; pivot
//! the needle about its skin puncture with the stages (a yaw, which moves the tip sideways at
//! the vessel) toward the side the vessel's lateral reaction says it is on; insert again with the
//! predictor and the detector fresh. At most [`FeedForwardConfig::max_redirections`] (2) per skin
//! puncture. Everything stays under the supervisor: the feed's commands and the pivot pass
//! through it ([`crate::Supervisor::filter_pivot`]), a latched stop ends the redirection like
//! any other phase, and the depth limit set at contact is never raised.

use vena_predict::{Plan as WallPlan, Prediction, Predictor, PredictorConfig, Sample};

/// The feed-forward's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeedForwardConfig {
    /// The predictor's plan of the vessel wall (the planner's: the vein's planned depth on the
    /// profile's nominal subject).
    pub wall: WallPlan,
    /// The predictor's thresholds (default: [`PredictorConfig::default`] with no soft-ramp
    /// flag, `soft_ramp_ratio` 0).
    pub predictor: PredictorConfig,
    /// Feed speed near the predicted wall over the insertion speed, 0.05..=1 (default: 0.5).
    pub slow_factor: f64,
    /// How far above the predicted window the slow-down begins, vertical, in m (default:
    /// 0.3e-3).
    pub slow_ahead: f64,
    /// Redirections allowed per skin puncture, 0..=2 (default: 2).
    pub max_redirections: u8,
    /// Sideways move of the tip at the planned vessel centre by the first redirection, in m
    /// (default: 0.6 of the planned vessel's outer radius, set by the planner); each next one
    /// moves half as far.
    pub lateral_step: f64,
    /// Samples in a row the predictor must say "pushed aside" before a redirection (default:
    /// 2).
    pub pushed_samples: u32,
    /// Vertical distance above the predicted window's top the tip is withdrawn to, in m
    /// (default: 0.5e-3); never above [`FeedForwardConfig::min_depth`].
    pub withdraw_above: f64,
    /// Shallowest vertical depth below the skin a redirection withdraws the tip to, in m
    /// (default: 0.3e-3): the skin is not left.
    pub min_depth: f64,
}

impl FeedForwardConfig {
    /// The defaults for `wall`, the first redirection moving the tip `lateral_step` (m).
    pub fn new(wall: WallPlan, lateral_step: f64) -> Self {
        Self {
            wall,
            // A ramp softer than the model's alone does not redirect: on the tuning seed it
            // redirected, at 1 kHz, vessels that would have been entered (docs/prediction.md);
            // the lateral reaction, the window passed and a wall after the entry do.
            predictor: PredictorConfig {
                soft_ramp_ratio: 0.0,
                ..PredictorConfig::default()
            },
            slow_factor: 0.5,
            slow_ahead: 0.3e-3,
            max_redirections: 2,
            lateral_step,
            pushed_samples: 2,
            withdraw_above: 0.5e-3,
            min_depth: 0.3e-3,
        }
    }
}

/// Why a redirection began.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RedirectTrigger {
    /// The predictor saw the vessel pushed aside (a soft ramp, a lateral reaction).
    PushedAside,
    /// The predicted window passed and no surface gave way in it.
    WindowPassed,
    /// After the entry's drop, a surface pressed again before the planned centre: the path
    /// grazes the vessel's wall, not its lumen.
    WallAfterEntry,
}

impl RedirectTrigger {
    /// Name as written in records.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::PushedAside => "pushed_aside",
            Self::WindowPassed => "window_passed",
            Self::WallAfterEntry => "wall_after_entry",
        }
    }
}

/// One redirection, as the controller logged it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Redirection {
    /// When it began (the stop commanded), in s.
    pub t: f64,
    /// Why.
    pub trigger: RedirectTrigger,
    /// Feed axis position when it began, in m.
    pub from_position: f64,
    /// Feed axis position the tip is withdrawn to, in m.
    pub withdraw_to: f64,
    /// The pivot asked of the stages about the skin puncture, in rad (positive: the tip moves
    /// along the sensor's +x).
    pub yaw_delta: f64,
    /// Which redirection of the skin puncture, from 1.
    pub number: u8,
}

/// Where a redirection is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RedirectStep {
    /// The feed stopping.
    Stopping,
    /// Withdrawing along the needle to the position of [`Redirection::withdraw_to`].
    Withdrawing,
    /// At rest: the pivot asked of the stages.
    Pivoting,
    /// The pivot asked; waiting for the stages' answer.
    AwaitingPivot,
}

/// A redirection under way.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Redirect {
    /// What it does.
    pub redirection: Redirection,
    /// Where it is.
    pub step: RedirectStep,
    /// When it entered its step, in s.
    pub since: f64,
}

/// The predictor fed forward: O(1) and no allocation per sample.
#[derive(Clone, Debug)]
pub struct FeedForward {
    config: FeedForwardConfig,
    predictor: Predictor,
    last: Prediction,
    /// Depth of the last sample fed, in m.
    depth: f64,
    /// Lateral force (sensor x) before the tip met the wall: its running mean, in N.
    fx_free: f64,
    fx_free_n: f64,
    /// Lateral reaction on the wall (sensor x less its value above the window), the largest in
    /// size seen on this pass on the wall or inside the window, signed, in N.
    fx_push: f64,
    /// Samples in a row flagged "pushed aside".
    pushed_run: u32,
    /// A surface gave way inside the window on this pass (the predictor left the wall there).
    fell_in_window: bool,
    redirections: u8,
}

impl FeedForward {
    /// The feed-forward of a skin puncture, no sample seen.
    pub fn new(config: FeedForwardConfig) -> Self {
        let predictor = Predictor::new(config.wall, config.predictor);
        Self {
            last: predictor.prediction(),
            predictor,
            config,
            depth: f64::NEG_INFINITY,
            fx_free: 0.0,
            fx_free_n: 0.0,
            fx_push: 0.0,
            pushed_run: 0,
            fell_in_window: false,
            redirections: 0,
        }
    }

    /// The settings.
    pub fn config(&self) -> &FeedForwardConfig {
        &self.config
    }

    /// The last prediction.
    pub fn prediction(&self) -> Prediction {
        self.last
    }

    /// Redirections made so far in this skin puncture.
    pub fn redirections(&self) -> u8 {
        self.redirections
    }

    /// Feeds one fresh sample of the insertion: the tip's vertical depth below the contact
    /// (m), the axial force (N) and the lateral forces (sensor x, y; N).
    pub fn update(&mut self, t: f64, depth: f64, axial: f64, lateral: [f64; 2]) -> Prediction {
        let was_on_wall = self.last.on_wall;
        let p = self.predictor.update(&Sample {
            t_s: t,
            depth_m: depth,
            force_n: axial,
            lateral_n: Some(lateral[0].hypot(lateral[1])),
        });
        if depth.is_finite() {
            self.depth = depth;
        }
        // On the wall or inside the window (a vessel sliding aside may never show a ramp):
        // the vessel's reaction; above it, the lateral force the tip carries anyway.
        if p.on_wall || p.in_window(depth) {
            let push = lateral[0] - self.fx_free;
            if push.abs() > self.fx_push.abs() {
                self.fx_push = push;
            }
        } else {
            self.fx_free_n += 1.0;
            self.fx_free += (lateral[0] - self.fx_free) / self.fx_free_n;
        }
        if was_on_wall && !p.on_wall && self.last.in_window(depth) {
            self.fell_in_window = true;
        }
        self.pushed_run = if p.pushed_aside && p.on_wall {
            self.pushed_run + 1
        } else {
            0
        };
        self.last = p;
        p
    }

    /// The feed speed (m/s) at the last sample's depth for an insertion at `speed`: slower
    /// from [`FeedForwardConfig::slow_ahead`] above the predicted window to its bottom.
    pub fn speed(&self, speed: f64) -> f64 {
        let p = &self.last;
        let near = self.depth >= p.window_top_m - self.config.slow_ahead
            && self.depth <= p.window_bottom_m;
        if near {
            speed * self.config.slow_factor
        } else {
            speed
        }
    }

    /// Whether the detector is fed the sample at `depth` (m): inside the predicted window.
    pub fn gate(&self, depth: f64) -> bool {
        self.last.in_window(depth)
    }

    /// Why a redirection should begin now, if it should and one is left.
    pub fn trigger(&self) -> Option<RedirectTrigger> {
        if self.redirections >= self.config.max_redirections {
            return None;
        }
        if self.pushed_run >= self.config.pushed_samples {
            return Some(RedirectTrigger::PushedAside);
        }
        // Past the planned wall too: a window fitted to a shallower surface's ramp is no wall's.
        (self.last.window_passed
            && !self.fell_in_window
            && self.depth > self.config.wall.back_wall_depth_m)
            .then_some(RedirectTrigger::WindowPassed)
    }

    /// Whether a surface is pressed again after the entry (the predictor on a ramp anew), a
    /// redirection left: the path grazes the vessel's wall ([`RedirectTrigger::WallAfterEntry`]).
    pub fn wall_after_entry(&self) -> bool {
        self.redirections < self.config.max_redirections && self.last.on_wall
    }

    /// Whether the window passed with nothing giving way in it, a redirection left: at the end
    /// of the controller's entry window, a redirection rather than a stop.
    pub fn redirect_at_window_end(&self) -> bool {
        self.redirections < self.config.max_redirections && !self.fell_in_window
    }

    /// The redirection to make now, for `trigger`, at `now` with the axis at `position` (m),
    /// `contact` (m) the axis position at skin contact, `sin_pitch` and `lever` the horizontal
    /// distance (m) from the skin puncture to the planned vessel centre: the withdraw target
    /// and the pivot toward the vessel. None when none is left.
    pub fn plan_redirection(
        &self,
        trigger: RedirectTrigger,
        now: f64,
        position: f64,
        contact: f64,
        sin_pitch: f64,
        lever: f64,
    ) -> Option<Redirection> {
        if self.redirections >= self.config.max_redirections || !(lever > 0.0) {
            return None;
        }
        let c = &self.config;
        let above = (self.last.window_top_m - c.withdraw_above)
            .min(c.wall.wall_depth_m - c.withdraw_above)
            .max(c.min_depth);
        let withdraw_to = contact + above / sin_pitch;
        if withdraw_to >= position - c.withdraw_above / sin_pitch {
            // Already about as shallow as a redirection withdraws to: not under the vessel.
            return None;
        }
        // The reaction points away from the vessel: the tip moves the other way. With no contact
        // (a path beside the vessel) the largest lateral change is the sensor's noise, and the
        // side a guess; with none at all (a noiseless sensor), +x first, then back past the line.
        let side = if self.fx_push != 0.0 {
            -self.fx_push.signum()
        } else if self.redirections == 0 {
            1.0
        } else {
            -1.0
        };
        let step = c.lateral_step / f64::from(1u8 << self.redirections);
        Some(Redirection {
            t: now,
            trigger,
            from_position: position,
            withdraw_to,
            yaw_delta: side * step / lever,
            number: self.redirections + 1,
        })
    }

    /// A redirection is done: the next pass starts with the predictor fresh (the same plan).
    pub fn redirected(&mut self) {
        let made = self.redirections + 1;
        *self = Self::new(self.config);
        self.redirections = made;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall() -> WallPlan {
        WallPlan {
            sin_pitch: 0.5,
            wall_depth_m: 2.0e-3,
            wall_depth_sd_m: 0.5e-3,
            ramp_n_per_m2: 2.0e5,
            rupture_elastic_n: 0.1,
            cutting_around_n: 0.02,
            bevel_lateral_ratio: 0.1,
            back_wall_depth_m: 3.0e-3,
            around_top_m: 0.5e-3,
        }
    }

    #[test]
    fn slows_only_near_the_predicted_window_and_gates_outside_it() {
        let mut ff = FeedForward::new(FeedForwardConfig::new(wall(), 0.3e-3));
        ff.update(0.0, 0.2e-3, 0.01, [0.0; 2]);
        assert_eq!(ff.speed(0.01), 0.01);
        assert!(!ff.gate(0.2e-3));
        // The plan's window opens 2 sd above the wall: 1 mm; the slow-down 0.3 mm before.
        ff.update(0.1, 0.8e-3, 0.01, [0.0; 2]);
        assert_eq!(ff.speed(0.01), 0.005);
        ff.update(0.2, 1.2e-3, 0.01, [0.0; 2]);
        assert!(ff.gate(1.2e-3));
    }

    #[test]
    fn at_most_the_configured_redirections_and_each_step_halves() {
        let mut ff = FeedForward::new(FeedForwardConfig::new(wall(), 0.4e-3));
        let lever = 5e-3;
        let a = ff
            .plan_redirection(RedirectTrigger::WindowPassed, 1.0, 0.02, 0.01, 0.5, lever)
            .unwrap();
        assert_eq!(a.number, 1);
        assert!((a.yaw_delta * lever - 0.4e-3).abs() < 1e-12);
        // Withdrawn above the wall, never above the skin's minimum depth, never deeper.
        assert!(a.withdraw_to <= 0.02 && a.withdraw_to >= 0.01 + 0.3e-3 / 0.5 - 1e-12);
        ff.redirected();
        let b = ff
            .plan_redirection(RedirectTrigger::WindowPassed, 2.0, 0.02, 0.01, 0.5, lever)
            .unwrap();
        assert_eq!(b.number, 2);
        assert!((b.yaw_delta * lever + 0.2e-3).abs() < 1e-12, "{b:?}");
        ff.redirected();
        assert_eq!(ff.redirections(), 2);
        assert!(ff.trigger().is_none());
        assert!(!ff.redirect_at_window_end());
        assert!(
            ff.plan_redirection(RedirectTrigger::PushedAside, 3.0, 0.02, 0.01, 0.5, lever)
                .is_none()
        );
    }
}
