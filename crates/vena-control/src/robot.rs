//! The robot of paper section 3.1 and its limits, and the planning of an insertion from a target
//! as a user gives it from a vein image.

use vena_hal::StagePose;

/// The robot's reach and resolution, in SI units: a rig's ([`crate::RigConfig::limits`]); the
/// default is the paper's robot (section 3.1, `rigs/paper-robot.toml`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotLimits {
    /// Cartesian workspace (x, y, z), in m (default: 70 x 80 x 40 mm).
    pub workspace: [f64; 3],
    /// Positioning repeatability, in m (default: 0.006 mm).
    pub repeatability: f64,
    /// Yaw range, in rad (default: -45..45 deg).
    pub yaw: [f64; 2],
    /// Pitch range, in rad (default: 0..30 deg; 0 itself cannot pierce).
    pub pitch: [f64; 2],
    /// Angular repeatability, in rad (default: 0.06 deg).
    pub angular_repeatability: f64,
    /// Stroke of the feed axis (Inspire LASF16), in m (default: 16 mm).
    pub feed_stroke: f64,
    /// Accuracy of the feed axis, in m (default: 0.03 mm).
    pub feed_accuracy: f64,
}

impl Default for RobotLimits {
    /// The paper's robot ([`crate::RigConfig::paper_robot`]).
    fn default() -> Self {
        crate::RigConfig::paper_robot().limits()
    }
}

/// A target, as a user reads it off a vein image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// Puncture site on the skin (x, y), in m, in the robot's frame (workspace from the origin).
    pub site: [f64; 2],
    /// Depth of the vein's centre below the skin, in m.
    pub vein_depth: f64,
    /// Outer radius of the vein, in m (as seen on the image).
    pub vein_radius: f64,
    /// Direction of the vein in the skin plane, in rad from the robot's x axis.
    pub vein_direction: f64,
    /// Pitch to insert at, in rad.
    pub pitch: f64,
    /// Yaw of the needle relative to the vein, in rad (0: along it, as in the paper).
    pub yaw_to_vein: f64,
}

/// An insertion the robot can make.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    /// Where the stages put the needle.
    pub pose: StagePose,
    /// Feed distance from skin contact to the vein's upper wall, in m.
    pub wall_feed: f64,
    /// Feed distance from skin contact to the vein's centre, in m.
    pub centre_feed: f64,
    /// Planned depth of the vein's upper wall below the skin, in m (for the detector's gate).
    pub wall_depth: f64,
}

/// Why a target cannot be reached.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The site is outside the Cartesian workspace.
    #[error(
        "puncture site ({x_mm:.1}, {y_mm:.1}) mm is outside the workspace 0..{wx_mm:.0} x 0..{wy_mm:.0} mm"
    )]
    Site {
        /// x, in mm.
        x_mm: f64,
        /// y, in mm.
        y_mm: f64,
        /// Workspace x, in mm.
        wx_mm: f64,
        /// Workspace y, in mm.
        wy_mm: f64,
    },
    /// The pitch is outside the end effector's range.
    #[error("pitch {pitch_deg:.2} deg is outside the robot's range (0, {max_deg:.0}] deg")]
    Pitch {
        /// Asked, in deg.
        pitch_deg: f64,
        /// Largest, in deg.
        max_deg: f64,
    },
    /// The yaw is outside the end effector's range.
    #[error("yaw {yaw_deg:.2} deg is outside the robot's range {min_deg:.0}..{max_deg:.0} deg")]
    Yaw {
        /// Asked, in deg.
        yaw_deg: f64,
        /// Smallest, in deg.
        min_deg: f64,
        /// Largest, in deg.
        max_deg: f64,
    },
    /// The vein is deeper than the feed axis can reach.
    #[error(
        "the vein's centre is {feed_mm:.2} mm along the needle at this pitch, past the feed \
         stroke of {stroke_mm:.1} mm (approach included: {approach_mm:.1} mm)"
    )]
    Stroke {
        /// Feed needed, in mm.
        feed_mm: f64,
        /// Stroke, in mm.
        stroke_mm: f64,
        /// Approach, in mm.
        approach_mm: f64,
    },
    /// The sensor's rate is too low for the controller to see the entry and stop inside the
    /// window it has for it ([`Plan::min_rate_hz`]).
    #[error(
        "a sensor rate of {rate_hz} Hz is too low for this insertion: at {speed_mm_s} mm/s the needle feeds \
         {feed_per_sample_mm:.2} mm between two samples, and the controller has {window_mm:.2} mm \
         from the vein's upper wall to the end of its window (the vein's radius along the \
         needle plus {entry_window_mm} mm past its centre) to see the entry and stop: the feed \
         per sample, speed / rate, must be at most a quarter of that, so the rate at least \
         {} Hz", at_least(*.min_rate_hz, *.rate_hz)
    )]
    RateTooLow {
        /// The sensor's rate, in Hz.
        rate_hz: f64,
        /// The feed speed, in mm/s.
        speed_mm_s: f64,
        /// Feed between two samples, in mm.
        feed_per_sample_mm: f64,
        /// The window, in mm of feed.
        window_mm: f64,
        /// The part of the window past the vein's centre, in mm.
        entry_window_mm: f64,
        /// The lowest rate allowed, in Hz.
        min_rate_hz: f64,
    },
    /// The feed is too slow to reach the end of the entry window within the trial's time
    /// ([`Plan::check_speed`]).
    #[error(
        "a feed speed of {speed_mm_s} mm/s is too slow for this insertion: the needle must feed \
         {feed_mm:.2} mm (the approach, to the vein's centre and 0.5 mm past it) in at most half \
         the trial's {timeout_s} s (the other half is for the hold and the withdrawal), so the \
         speed must be at least {} mm/s", at_least(*.min_speed_mm_s, *.speed_mm_s)
    )]
    TooSlow {
        /// The feed speed, in mm/s.
        speed_mm_s: f64,
        /// The feed to the end of the window, in mm.
        feed_mm: f64,
        /// The trial's time limit, in s.
        timeout_s: f64,
        /// The slowest speed allowed, in mm/s.
        min_speed_mm_s: f64,
    },
    /// The axis stops too slowly for this insertion ([`Plan::check_response`]).
    #[error(
        "a response of {response_s} s is too slow for this insertion: stopping from \
         {speed_mm_s} mm/s takes {stop_mm:.2} mm of feed, and the supervisor stops the needle \
         where a stop would end past its depth limit ({depth_margin_mm} mm past the vein's \
         centre), so the needle, needing {room_mm:.2} mm from the vein's upper wall to that \
         limit less two samples' feed to see the entry, would be stopped before it: the response \
         must be at most {} s at this speed (or feed slower)", at_most(*.max_response_s, *.response_s)
    )]
    ResponseTooSlow {
        /// The response given, in s.
        response_s: f64,
        /// The feed speed, in mm/s.
        speed_mm_s: f64,
        /// Feed from the stop command to rest, in mm.
        stop_mm: f64,
        /// The supervisor's margin past the planned centre, in mm.
        depth_margin_mm: f64,
        /// The room the stop has, in mm.
        room_mm: f64,
        /// The slowest response allowed, in s.
        max_response_s: f64,
    },
    /// A value is not physical.
    #[error("{0}")]
    Invalid(String),
}

/// A lower limit as a message prints it: rounded up (so the number printed is itself
/// allowed) with one decimal more than the refused `value` has (at least one, at most 6), so
/// that the two never read the same: `--rate 8.3` against 8.3005 Hz prints 8.31, not 8.3.
pub fn at_least(limit: f64, value: f64) -> String {
    let value_decimals = (0..=6)
        .find(|&d| {
            let scale = 10f64.powi(d);
            ((value * scale).round() / scale - value).abs() <= 1e-9 * value.abs().max(1.0)
        })
        .unwrap_or(6);
    let decimals = (value_decimals + 1).clamp(1, 6);
    let scale = 10f64.powi(decimals);
    // Rounded up, less a hair of float noise (8.30000000001 is 8.3, not 8.31).
    let up = ((limit * scale) - 1e-6).ceil() / scale;
    #[allow(clippy::cast_sign_loss)] // decimals is 1..=6
    let d = decimals as usize;
    format!("{up:.d$}")
}

/// An upper limit as a message prints it: rounded down, with one decimal more than the
/// refused `value` (see [`at_least`]).
pub fn at_most(limit: f64, value: f64) -> String {
    let up = at_least(-limit, -value);
    match up.strip_prefix('-') {
        Some(rest) => rest.to_owned(),
        None if up.bytes().all(|b| b == b'0' || b == b'.') => up,
        None => format!("-{up}"),
    }
}

/// Samples the controller needs inside its entry window (see [`Plan::min_rate_hz`]).
pub const SAMPLES_IN_WINDOW: f64 = 4.0;

impl Plan {
    /// The feed, in m, from the vein's planned upper wall to where the controller stops for
    /// want of an entry: the vein's radius along the needle plus `entry_window` past its centre.
    pub fn entry_window(&self, entry_window: f64) -> f64 {
        (self.centre_feed - self.wall_feed) + entry_window
    }

    /// The lowest sensor rate, in Hz, at which the controller can stop on this plan's entry.
    ///
    /// The entry is the wall's rupture, at the earliest where the plan puts the upper wall.
    /// A detector sees the drop no earlier than the first sample after it, when the needle has
    /// fed up to `d = speed / rate` further; it confirms it on the next one; and the stop
    /// still needs feed after that. All of it must fit in the window `W` (see
    /// [`Plan::entry_window`]), beyond which the controller gives up (`no_entry_in_window`)
    /// and, a lumen later, the back wall is punctured. vena asks for [`SAMPLES_IN_WINDOW`]
    /// samples in it: `d <= W / 4`, i.e. `rate >= 4 speed / W`. (Rabbit ear at 10 deg and
    /// 10 mm/s: W = 4.819 mm, so 8.3005 Hz; the paper sampled at 20 Hz.)
    pub fn min_rate_hz(&self, speed: f64, entry_window: f64) -> f64 {
        SAMPLES_IN_WINDOW * speed / self.entry_window(entry_window)
    }

    /// Checks that the feed at `speed` (m/s) reaches the end of the entry window, from
    /// `approach` (m) above the skin, within half the trial's `timeout` (s): a trial that runs
    /// out of time ends without a stop reason, and the rest of the time is the hold's and the
    /// withdrawal's.
    ///
    /// # Errors
    /// [`PlanError::TooSlow`], with the rule and the numbers.
    pub fn check_speed(
        &self,
        approach: f64,
        speed: f64,
        entry_window: f64,
        timeout: f64,
    ) -> Result<(), PlanError> {
        let feed = approach + self.centre_feed + entry_window;
        let min_speed = feed / (0.5 * timeout);
        if speed >= min_speed {
            return Ok(());
        }
        Err(PlanError::TooSlow {
            speed_mm_s: speed * 1e3,
            feed_mm: feed * 1e3,
            timeout_s: timeout,
            min_speed_mm_s: min_speed * 1e3,
        })
    }

    /// Checks that `axis` slowed to stop in `response` s from `speed` (m/s)
    /// ([`crate::AxisModel::with_response`]) lets the needle reach the vein: the supervisor stops it
    /// wherever a stop would come to rest past its depth limit (`depth_margin` m past the
    /// planned centre), so the needle must be able to reach the vein's upper wall plus two
    /// samples' feed at `rate_hz` (the detection's earliest) with the stop still fitting before
    /// the limit. The slowest response, with the axis's acceleration `a`: `stop(R) = v R -
    /// v^2 / (2 a)` at most that room.
    ///
    /// # Errors
    /// [`PlanError::ResponseTooSlow`], with the rule and the numbers.
    pub fn check_response(
        &self,
        axis: &crate::AxisModel,
        response: f64,
        speed: f64,
        depth_margin: f64,
        rate_hz: f64,
    ) -> Result<(), PlanError> {
        let slowed = axis.with_response(response, speed);
        let acceleration = slowed.acceleration;
        // The supervisor's own prediction of the stop (safety.rs): latency, then deceleration.
        let stop_distance = speed * slowed.stop_latency + speed * speed / (2.0 * acceleration);
        let room = (self.centre_feed - self.wall_feed) + depth_margin - 2.0 * speed / rate_hz;
        if stop_distance <= room {
            return Ok(());
        }
        let max_response = (room + speed * speed / (2.0 * acceleration)) / speed;
        Err(PlanError::ResponseTooSlow {
            response_s: response,
            speed_mm_s: speed * 1e3,
            stop_mm: stop_distance * 1e3,
            depth_margin_mm: depth_margin * 1e3,
            room_mm: room * 1e3,
            max_response_s: max_response.max(0.0),
        })
    }

    /// Checks that `rate_hz` lets the controller stop on the entry ([`Plan::min_rate_hz`]).
    ///
    /// # Errors
    /// [`PlanError::RateTooLow`], with the rule and the numbers.
    pub fn check_rate(&self, speed: f64, rate_hz: f64, entry_window: f64) -> Result<(), PlanError> {
        let min_rate_hz = self.min_rate_hz(speed, entry_window);
        if rate_hz >= min_rate_hz {
            return Ok(());
        }
        Err(PlanError::RateTooLow {
            rate_hz,
            speed_mm_s: speed * 1e3,
            feed_per_sample_mm: speed / rate_hz * 1e3,
            window_mm: self.entry_window(entry_window) * 1e3,
            entry_window_mm: entry_window * 1e3,
            min_rate_hz,
        })
    }
}

impl RobotLimits {
    /// Plans the insertion of `target`, with `approach` (m) of feed before skin contact.
    pub fn plan(&self, target: &Target, approach: f64) -> Result<Plan, PlanError> {
        let [x, y] = target.site;
        let inside =
            (0.0..=self.workspace[0]).contains(&x) && (0.0..=self.workspace[1]).contains(&y);
        if !inside {
            return Err(PlanError::Site {
                x_mm: x * 1e3,
                y_mm: y * 1e3,
                wx_mm: self.workspace[0] * 1e3,
                wy_mm: self.workspace[1] * 1e3,
            });
        }
        if !(target.pitch > self.pitch[0] && target.pitch <= self.pitch[1]) {
            return Err(PlanError::Pitch {
                pitch_deg: target.pitch.to_degrees(),
                max_deg: self.pitch[1].to_degrees(),
            });
        }
        let yaw = target.vein_direction + target.yaw_to_vein;
        if !(yaw >= self.yaw[0] && yaw <= self.yaw[1]) {
            return Err(PlanError::Yaw {
                yaw_deg: yaw.to_degrees(),
                min_deg: self.yaw[0].to_degrees(),
                max_deg: self.yaw[1].to_degrees(),
            });
        }
        let physical = target.vein_radius > 0.0
            && target.vein_depth > target.vein_radius
            && target.vein_depth.is_finite();
        if !physical {
            return Err(PlanError::Invalid(format!(
                "vein depth {:.2} mm must exceed its radius {:.2} mm (> 0)",
                target.vein_depth * 1e3,
                target.vein_radius * 1e3
            )));
        }
        let sin_pitch = target.pitch.sin();
        let centre_feed = target.vein_depth / sin_pitch;
        let wall_feed = (target.vein_depth - target.vein_radius) / sin_pitch;
        if approach + centre_feed > self.feed_stroke {
            return Err(PlanError::Stroke {
                feed_mm: centre_feed * 1e3,
                stroke_mm: self.feed_stroke * 1e3,
                approach_mm: approach * 1e3,
            });
        }
        Ok(Plan {
            pose: StagePose {
                site: target.site,
                yaw,
                pitch: target.pitch,
            },
            wall_feed,
            centre_feed,
            wall_depth: target.vein_depth - target.vein_radius,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn target() -> Target {
        Target {
            site: [35e-3, 40e-3],
            vein_depth: 1.2e-3,
            vein_radius: 0.75e-3,
            vein_direction: 0.0,
            pitch: 10f64.to_radians(),
            yaw_to_vein: 0.0,
        }
    }

    #[test]
    fn plans_the_papers_insertion() {
        let plan = RobotLimits::default().plan(&target(), 1e-3).unwrap();
        let s = 10f64.to_radians().sin();
        assert!((plan.centre_feed - 1.2e-3 / s).abs() < 1e-12);
        assert!((plan.wall_feed - 0.45e-3 / s).abs() < 1e-12);
        assert!((plan.wall_depth - 0.45e-3).abs() < 1e-12);
    }

    #[test]
    fn refuses_what_the_robot_cannot_do() {
        let limits = RobotLimits::default();
        let bad = |t: Target| limits.plan(&t, 1e-3).unwrap_err();
        assert!(matches!(
            bad(Target {
                site: [80e-3, 0.0],
                ..target()
            }),
            PlanError::Site { .. }
        ));
        assert!(matches!(
            bad(Target {
                pitch: 35f64.to_radians(),
                ..target()
            }),
            PlanError::Pitch { .. }
        ));
        assert!(matches!(
            bad(Target {
                pitch: 0.0,
                ..target()
            }),
            PlanError::Pitch { .. }
        ));
        assert!(matches!(
            bad(Target {
                yaw_to_vein: 50f64.to_radians(),
                ..target()
            }),
            PlanError::Yaw { .. }
        ));
        let deep = Target {
            vein_depth: 4e-3,
            pitch: 10f64.to_radians(),
            ..target()
        };
        let e = bad(deep);
        assert!(matches!(e, PlanError::Stroke { .. }), "{e}");
        assert!(e.to_string().contains("16.0 mm"), "{e}");
    }
}
