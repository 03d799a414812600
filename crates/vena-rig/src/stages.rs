//! The five positioning stages simulated in process, implementing [`Positioner`]: each axis
//! moves on a trapezoidal velocity profile within its limits (speed, acceleration and
//! deceleration from the rig configuration), lags its command by up to its following error
//! while moving, rings within it over its settle time, and comes to rest within its accuracy
//! (a seeded residual of at most half of it). A move is refused before any motion when a
//! target is outside an axis's travel; a move that does not settle within its timeout (a
//! drifting axis, a pose too far for the time), or meets an alarm or a limit switch, ends with
//! that reason. Faults are scheduled on the stages' own clock ([`StageFaults`]).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vena_control::RigConfig;
use vena_hal::{
    HwError, Positioner, STAGE_AXES, StageAxisModel, StageError, StageJoints, StageMotion,
    StageMove, StageStatus,
};

/// Faults of the simulated stages, each from a time on the stages' clock (s). Default: none.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageFaults {
    /// The controller goes into alarm (time, code).
    pub alarm: Option<(f64, u16)>,
    /// An axis's limit switch closes (time, axis index in [`STAGE_AXES`]).
    pub limit: Option<(f64, usize)>,
    /// No status from this time on.
    pub lost_status: Option<f64>,
    /// An axis creeps away from where it rests (time, axis index, speed in m/s or rad/s).
    pub drift: Option<(f64, usize, f64)>,
}

impl StageFaults {
    /// The same faults, each `by` s later.
    pub fn delayed(&self, by: f64) -> StageFaults {
        StageFaults {
            alarm: self.alarm.map(|(t, c)| (t + by, c)),
            limit: self.limit.map(|(t, i)| (t + by, i)),
            lost_status: self.lost_status.map(|t| t + by),
            drift: self.drift.map(|(t, i, v)| (t + by, i, v)),
        }
    }
}

/// How the simulated stages are run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimStagesConfig {
    /// Longest a move may take to settle, in s (default 10).
    pub move_timeout_s: f64,
    /// Between status reports, in s (default 0.005: a Grbl controller polled at 200 Hz).
    pub status_period_s: f64,
    /// Seed of the rest residuals (default 0).
    pub seed: u64,
}

impl Default for SimStagesConfig {
    fn default() -> Self {
        Self {
            move_timeout_s: 10.0,
            status_period_s: 0.005,
            seed: 0,
        }
    }
}

/// The simulated stages.
#[derive(Clone, Debug)]
pub struct SimStages {
    axes: [StageAxisModel; 5],
    config: SimStagesConfig,
    faults: StageFaults,
    rng: ChaCha8Rng,
    /// The stages' clock, in s: the end of the last move or the newest status asked.
    now: f64,
    from: StageJoints,
    target: StageJoints,
    /// When the move to `target` started, in s.
    start: f64,
    /// Where each axis rests after settling, relative to its target (within half its accuracy).
    residual: [f64; 5],
    /// Where the stages were held, and when.
    held: Option<(f64, StageJoints)>,
    last_report: Option<f64>,
}

impl SimStages {
    /// The stages of `rig`, at rest at `park`.
    pub fn new(rig: &RigConfig, park: StageJoints, config: SimStagesConfig) -> Self {
        Self {
            axes: rig.stage_axes(),
            config,
            faults: StageFaults::default(),
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            now: 0.0,
            from: park,
            target: park,
            start: f64::NEG_INFINITY,
            residual: [0.0; 5],
            held: None,
            last_report: None,
        }
    }

    /// Schedules faults.
    pub fn with_faults(mut self, faults: StageFaults) -> Self {
        self.faults = faults;
        self
    }

    /// Schedules faults in place of those scheduled.
    pub fn set_faults(&mut self, faults: StageFaults) {
        self.faults = faults;
    }

    /// The stages' clock, in s.
    pub fn now(&self) -> f64 {
        self.now
    }

    /// The axes' models.
    pub fn axes(&self) -> &[StageAxisModel; 5] {
        &self.axes
    }

    /// Between status reports, in s.
    pub fn status_period_s(&self) -> f64 {
        self.config.status_period_s
    }

    /// The time the present move takes to settle, from its start, in s.
    fn settle_time(&self) -> f64 {
        (0..5)
            .map(|i| {
                let d = self.target.axes[i] - self.from.axes[i];
                if d == 0.0 {
                    0.0
                } else {
                    self.axes[i].move_time(d) + self.axes[i].settle
                }
            })
            .fold(0.0, f64::max)
    }

    /// Where the axes are at `t` (s), and whether the move is still under way.
    pub fn position_at(&self, t: f64) -> (StageJoints, bool) {
        if let Some((held_t, at)) = self.held
            && t >= held_t
        {
            return (at, false);
        }
        let tau = t - self.start;
        let mut moving = false;
        let axes = std::array::from_fn(|i| {
            let a = &self.axes[i];
            let d = self.target.axes[i] - self.from.axes[i];
            let mut p = self.target.axes[i];
            if d != 0.0 {
                let total = a.move_time(d);
                if tau < total {
                    let (s, v) = a.profile(d, tau);
                    p = self.from.axes[i] + s - a.following_error * v / a.max_speed;
                    moving = true;
                } else if tau < total + a.settle {
                    // Rings within half its following error, dying out over the settle time.
                    let k = (tau - total) / a.settle;
                    p += self.residual[i] * k
                        + 0.5
                            * a.following_error
                            * (std::f64::consts::PI * 3.0 * k).sin()
                            * (1.0 - k);
                    moving = true;
                } else {
                    p += self.residual[i];
                }
            }
            if let Some((t0, axis, speed)) = self.faults.drift
                && axis == i
                && t > t0
            {
                p += speed * (t - t0);
            }
            p
        });
        (StageJoints { axes }, moving)
    }

    /// What the stages are doing at `t` (s), for a peer that plays them in real time (the
    /// move's profile replayed; no status period, no lost status).
    pub fn report_at(&self, t: f64) -> StageStatus {
        let (position, moving) = self.position_at(t);
        let motion = match self.alarm_by(t) {
            Some(code) => StageMotion::Alarm(code),
            None if self.held.is_some_and(|(held_t, _)| t >= held_t) => StageMotion::Hold,
            None if moving => StageMotion::Moving,
            None => StageMotion::Idle,
        };
        StageStatus {
            t,
            position,
            motion,
            limit_pins: self.limit_by(t).map_or(0, |i| 1 << i),
        }
    }

    /// Whether the status is lost at `t` (s).
    pub fn silent_at(&self, t: f64) -> bool {
        self.faults.lost_status.is_some_and(|t0| t0 <= t)
    }

    /// Sets the stages' clock to `t` (s), if later.
    pub fn advance_to(&mut self, t: f64) {
        self.now = self.now.max(t);
    }

    /// Holds the stages at `t` (s).
    pub fn hold_at(&mut self, t: f64) {
        if self.held.is_none() {
            let (at, _) = self.position_at(t);
            self.held = Some((t, at));
        }
    }

    /// Starts a move to `target` at `t` (s) from where the axes are then, replacing a move
    /// under way (as a trajectory controller replaces its trajectory), for a peer that plays
    /// the stages in real time: the move's outcome is in its reports ([`SimStages::report_at`]).
    ///
    /// # Errors
    /// [`StageError::NotFinite`] or [`StageError::OutOfTravel`]: nothing moves.
    pub fn start_move_at(&mut self, t: f64, target: &StageJoints) -> Result<(), StageError> {
        StageAxisModel::check_target(&self.axes, target)?;
        let (here, _) = self.position_at(t);
        self.from = here;
        self.target = *target;
        self.start = t;
        self.held = None;
        self.residual =
            std::array::from_fn(|i| self.rng.random_range(-0.5..=0.5) * self.axes[i].accuracy);
        self.now = self.now.max(t);
        Ok(())
    }

    fn alarm_by(&self, t: f64) -> Option<u16> {
        self.faults.alarm.filter(|&(t0, _)| t0 <= t).map(|(_, c)| c)
    }

    fn limit_by(&self, t: f64) -> Option<usize> {
        self.faults.limit.filter(|&(t0, _)| t0 <= t).map(|(_, i)| i)
    }
}

impl Positioner for SimStages {
    fn move_to(&mut self, target: &StageJoints) -> Result<StageMove, StageError> {
        StageAxisModel::check_target(&self.axes, target)?;
        if let Some(code) = self.alarm_by(self.now) {
            return Err(StageError::Alarm {
                code,
                detail: "the simulated controller is in alarm".into(),
            });
        }
        let (here, _) = self.position_at(self.now);
        self.from = here;
        self.target = *target;
        self.start = self.now;
        self.held = None;
        self.residual =
            std::array::from_fn(|i| self.rng.random_range(-0.5..=0.5) * self.axes[i].accuracy);
        let settle = self.settle_time();
        let end = self.start + settle.min(self.config.move_timeout_s);
        // A fault during the move ends it there (the controller stops).
        let faults = [
            self.faults.alarm.map(|(t, _)| t),
            self.faults.limit.map(|(t, _)| t),
        ];
        if let Some(t) = faults
            .into_iter()
            .flatten()
            .filter(|&t| t < end)
            .reduce(f64::min)
        {
            let t = t.max(self.start);
            let (at, _) = self.position_at(t);
            self.held = Some((t, at));
            self.now = t;
            if let Some(code) = self.alarm_by(t) {
                return Err(StageError::Alarm {
                    code,
                    detail: "the simulated controller went into alarm during the move".into(),
                });
            }
            let axis = self.limit_by(t).map_or("?", |i| STAGE_AXES[i]);
            return Err(StageError::Limit { axis });
        }
        self.now = end;
        let (reached, _) = self.position_at(end);
        let worst = (0..5)
            .map(|i| {
                let e = (reached.axes[i] - target.axes[i]).abs();
                (i, e, e > self.axes[i].accuracy)
            })
            .filter(|&(_, _, off)| off)
            .max_by(|a, b| a.1.total_cmp(&b.1));
        if settle > self.config.move_timeout_s || worst.is_some() {
            let (i, e) = worst.map_or_else(
                || {
                    (0..5)
                        .map(|i| (i, (reached.axes[i] - target.axes[i]).abs()))
                        .max_by(|a, b| a.1.total_cmp(&b.1))
                        .unwrap_or((0, 0.0))
                },
                |(i, e, _)| (i, e),
            );
            let a = &self.axes[i];
            return Err(StageError::Timeout {
                axis: STAGE_AXES[i],
                timeout_s: self.config.move_timeout_s.min(settle),
                error: a.to_user(e),
                accuracy: a.to_user(a.accuracy),
                unit: a.unit(),
            });
        }
        Ok(StageMove {
            reached,
            duration_s: end - self.start,
        })
    }

    fn status(&mut self, now: f64) -> Result<Option<StageStatus>, HwError> {
        self.now = self.now.max(now);
        let now = self.now;
        if self.faults.lost_status.is_some_and(|t| t <= now) {
            return Ok(None);
        }
        if self
            .last_report
            .is_some_and(|t| now - t < self.config.status_period_s)
        {
            return Ok(None);
        }
        self.last_report = Some(now);
        Ok(Some(self.report_at(now)))
    }

    fn hold(&mut self) -> Result<(), HwError> {
        self.hold_at(self.now);
        Ok(())
    }
}

/// The simulated stages of an in-process trial, read on the trial's clock. A move runs on the
/// stages' own clock and takes none of the trial's (the simulated rig's manual clock is not
/// moved, so an insertion is the same with the stages as without them); the first status
/// asked after a move sets the trial's clock to the move's end, and the stages age with it
/// from then on (their faults too, on their own clock).
#[derive(Clone, Debug)]
pub struct OnTrialClock {
    stages: SimStages,
    /// The stages' clock minus the trial's, once a status was asked after the last move.
    offset: Option<f64>,
}

impl OnTrialClock {
    /// The stages on a trial's clock.
    pub fn new(stages: SimStages) -> Self {
        Self {
            stages,
            offset: None,
        }
    }

    /// The stages.
    pub fn stages(&self) -> &SimStages {
        &self.stages
    }
}

impl Positioner for OnTrialClock {
    fn move_to(&mut self, target: &StageJoints) -> Result<StageMove, StageError> {
        self.offset = None;
        self.stages.move_to(target)
    }

    fn status(&mut self, now: f64) -> Result<Option<StageStatus>, HwError> {
        let offset = *self.offset.get_or_insert(self.stages.now() - now);
        self.stages.status(now + offset)
    }

    fn hold(&mut self) -> Result<(), HwError> {
        self.stages.hold()
    }
}
