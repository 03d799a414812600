//! The simulated stage controller on ROS 2: a `joint_trajectory_controller` playing the five
//! simulated stages of vena-rig ([`SimStages`]) in real time. It takes
//! `trajectory_msgs/msg/JointTrajectory` on its trajectory topic (the last point's positions
//! are the target, by joint name; a trajectory without points holds the stages where they
//! are; one naming a joint it does not have is refused, as a controller does) and publishes
//! the five joints' `sensor_msgs/msg/JointState` (positions in m and rad) at its rate. Its
//! faults are the stages' that JointState can show ([`StageFaults`]: lost status, an axis
//! drifting beyond its accuracy), and one of its own: a joint left out of every joint state
//! ([`StagePeerConfig::missing_joint`]). The stages' clock, and so the faults' times, start at
//! the first trajectory (as the ROS 2 robot's faults count from its first command): until
//! then the stages rest where they were parked and report so.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use vena_hal::StageJoints;
use vena_rig::{SimStages, StageFaults};
use vena_ros2::msg::{Header, JointState, JointTrajectory, Time};
use vena_ros2::{DdsNetwork, Ros2Error, StageTopics, command_qos, reader, sensor_qos, writer};

/// How the simulated controller runs.
#[derive(Clone, Debug)]
pub struct StagePeerConfig {
    /// The DDS domain (default 0).
    pub domain: u16,
    /// Where DDS talks (default: loopback only).
    pub network: DdsNetwork,
    /// Its topics and joint names.
    pub topics: StageTopics,
    /// Joint states per second (default 100: a `joint_state_broadcaster`'s usual rate).
    pub rate_hz: f64,
    /// The joint (index in `vena_hal::STAGE_AXES`) left out of every joint state (default:
    /// none).
    pub missing_joint: Option<usize>,
}

impl Default for StagePeerConfig {
    fn default() -> Self {
        Self {
            domain: 0,
            network: DdsNetwork::Loopback,
            topics: StageTopics::default(),
            rate_hz: 100.0,
            missing_joint: None,
        }
    }
}

/// What the controller counted.
#[derive(Debug, Default)]
struct Counts {
    trajectories: AtomicU64,
    refused: AtomicU64,
}

/// The running controller; dropping it stops it.
#[derive(Debug)]
pub struct StagePeer {
    stop: Arc<AtomicBool>,
    counts: Arc<Counts>,
    thread: Option<JoinHandle<()>>,
}

impl StagePeer {
    /// Joins DDS and starts playing `stages` (their faults counted from the first trajectory).
    ///
    /// # Errors
    /// [`Ros2Error`]: a bad topic or joint name, a rate outside 1..1000 Hz, DDS refused.
    pub fn start(stages: SimStages, config: &StagePeerConfig) -> Result<StagePeer, Ros2Error> {
        config.topics.validate()?;
        if !(config.rate_hz.is_finite() && (1.0..=1000.0).contains(&config.rate_hz)) {
            return Err(Ros2Error::Dds(format!(
                "stage rate {} Hz is out of range: must be 1..1000",
                config.rate_hz
            )));
        }
        let participant = vena_ros2::participant(config.domain, &config.network)?;
        let t = &config.topics;
        let state = writer::<JointState>(&participant, &t.state, &sensor_qos())?;
        let trajectory = reader::<JointTrajectory>(&participant, &t.trajectory, &command_qos())?;
        let stop = Arc::new(AtomicBool::new(false));
        let counts = Arc::new(Counts::default());
        let (flag, c) = (Arc::clone(&stop), Arc::clone(&counts));
        let config = config.clone();
        let thread = std::thread::Builder::new()
            .name("ros2-stages".into())
            .spawn(move || {
                let _participant = participant;
                let mut peer = Peer {
                    stages,
                    state,
                    trajectory,
                    config,
                    counts: c,
                    first: None,
                };
                peer.run(&flag);
            })
            .map_err(|e| Ros2Error::Dds(format!("the stage controller's thread: {e}")))?;
        Ok(StagePeer {
            stop,
            counts,
            thread: Some(thread),
        })
    }

    /// Trajectories taken so far (each a move or a hold).
    pub fn trajectories(&self) -> u64 {
        self.counts.trajectories.load(Ordering::Acquire)
    }

    /// Trajectories refused (a joint it does not have, a point without five positions).
    pub fn refused(&self) -> u64 {
        self.counts.refused.load(Ordering::Acquire)
    }

    /// Stops the controller and leaves DDS.
    pub fn shutdown(mut self) {
        self.stop_thread();
    }

    fn stop_thread(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for StagePeer {
    fn drop(&mut self) {
        self.stop_thread();
    }
}

struct Peer {
    stages: SimStages,
    state: rustdds::no_key::DataWriter<JointState>,
    trajectory: rustdds::no_key::DataReader<JointTrajectory>,
    config: StagePeerConfig,
    counts: Arc<Counts>,
    /// When the first trajectory came: the stages' clock's origin.
    first: Option<Instant>,
}

impl Peer {
    fn run(&mut self, stop: &AtomicBool) {
        let period = Duration::from_secs_f64(1.0 / self.config.rate_hz);
        let mut next = Instant::now();
        while !stop.load(Ordering::Relaxed) {
            let now = Instant::now();
            if now < next {
                std::thread::sleep((next - now).min(Duration::from_millis(1)));
                continue;
            }
            next += period;
            if now.saturating_duration_since(next) > 50 * period {
                next = now + period;
            }
            self.step();
        }
    }

    /// The stages' clock, in s: from the first trajectory (0 before it).
    fn now(&self) -> f64 {
        self.first.map_or(0.0, |t0| t0.elapsed().as_secs_f64())
    }

    fn step(&mut self) {
        for _ in 0..64 {
            match self.trajectory.take_next_sample() {
                Ok(Some(s)) => {
                    let msg = s.value().clone();
                    self.first.get_or_insert_with(Instant::now);
                    self.follow(&msg, self.now());
                }
                _ => break,
            }
        }
        let t = self.now();
        if self.first.is_some() && self.stages.silent_at(t) {
            return;
        }
        let report = self.stages.report_at(t);
        let mut msg = JointState {
            header: Header {
                stamp: Time::now(),
                frame_id: String::new(),
            },
            ..JointState::default()
        };
        for (i, joint) in self.config.topics.joints.iter().enumerate() {
            if self.config.missing_joint != Some(i) {
                msg.name.push(joint.clone());
                msg.position.push(report.position.axes[i]);
            }
        }
        let _ = self.state.write(msg, None);
    }

    /// Takes a trajectory: its last point is the target; none is a hold.
    fn follow(&mut self, msg: &JointTrajectory, t: f64) {
        let joints = &self.config.topics.joints;
        let index: Option<Vec<usize>> = msg
            .joint_names
            .iter()
            .map(|n| joints.iter().position(|j| j == n))
            .collect();
        let Some(index) = index else {
            self.counts.refused.fetch_add(1, Ordering::AcqRel);
            return;
        };
        let Some(point) = msg.points.last() else {
            self.stages.hold_at(t);
            self.counts.trajectories.fetch_add(1, Ordering::AcqRel);
            return;
        };
        if point.positions.len() != index.len() || point.positions.iter().any(|p| !p.is_finite()) {
            self.counts.refused.fetch_add(1, Ordering::AcqRel);
            return;
        }
        // Joints the trajectory leaves out stay where they are.
        let mut target: StageJoints = self.stages.report_at(t).position;
        for (&i, &p) in index.iter().zip(&point.positions) {
            target.axes[i] = p;
        }
        // The move plays from now on, replacing one under way; its outcome is the joint
        // states'. A target out of travel is refused, as a controller refuses it.
        if self.stages.start_move_at(t, &target).is_err() {
            self.counts.refused.fetch_add(1, Ordering::AcqRel);
            return;
        }
        self.counts.trajectories.fetch_add(1, Ordering::AcqRel);
    }
}

/// The faults of a simulated ROS 2 stage controller: those of the stages JointState can show.
pub fn faults(lost_status_after_s: Option<f64>, drift_after_s: Option<f64>) -> StageFaults {
    StageFaults {
        lost_status: lost_status_after_s,
        // z creeps at 0.1 mm/s, beyond its accuracy within 0.1 s.
        drift: drift_after_s.map(|t| (t, 2, 1e-4)),
        ..StageFaults::default()
    }
}
