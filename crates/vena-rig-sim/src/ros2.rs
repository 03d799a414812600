//! The simulated rig as a ROS 2 robot on DDS (`vena rig-sim --ros2`): it publishes the rig's
//! wrench (`geometry_msgs/msg/WrenchStamped`, best effort) and the feed joint's state
//! (`sensor_msgs/msg/JointState`, position in m, velocity in m/s) at the sensor's rate, and
//! follows the velocity commands (`std_msgs/msg/Float64MultiArray`, one value in m/s; 0 is a
//! stop). One subject per process: the needle starts withdrawn at axis position 0, time from
//! the start. The stall faults of [`DeviceFaults`] apply: the wrench (`stall_after_s`) or the
//! joint state (`feed_silent_after_s`) stops, counted from the first command.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use vena_hal::{AxisCommand, FeedAxis, ForceSensor};
use vena_hw::driver::Mounting;
use vena_ros2::msg::{
    Float64MultiArray, Header, JointState, Time, Vector3, Wrench, WrenchStamped, unix_now,
};
use vena_ros2::{DdsNetwork, Ros2Error, Topics, command_qos, reader, sensor_qos, writer};

use super::DeviceFaults;
use vena_rig::SimRig;

/// How the robot runs.
#[derive(Clone, Debug)]
pub struct RobotConfig {
    /// The DDS domain (default 0).
    pub domain: u16,
    /// Where DDS talks (default: loopback only).
    pub network: DdsNetwork,
    /// Its topics and joint name.
    pub topics: Topics,
    /// Publishing rate, in Hz (the profile's sensor rate).
    pub rate_hz: f64,
    /// How its sensor is mounted (`--axial`: the wrench published in the sensor's frame).
    pub mounting: Mounting,
    /// Faults to inject.
    pub faults: DeviceFaults,
    /// SCHED_FIFO priority of the robot's loop thread (`None`: not asked).
    pub rt_priority: Option<u8>,
}

/// The running robot; dropping it stops it.
#[derive(Debug)]
pub struct Ros2Robot {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    realtime: Option<vena_rt::Realtime>,
}

impl Ros2Robot {
    /// Joins DDS and starts publishing `rig`.
    ///
    /// # Errors
    /// [`Ros2Error`]: a bad topic, the interface unknown, DDS refused.
    pub fn start(rig: SimRig, config: &RobotConfig) -> Result<Ros2Robot, Ros2Error> {
        config.topics.validate()?;
        if !(config.rate_hz.is_finite() && (1.0..=7000.0).contains(&config.rate_hz)) {
            return Err(Ros2Error::Dds(format!(
                "rate {} Hz is out of range: must be 1..7000",
                config.rate_hz
            )));
        }
        let participant = vena_ros2::participant(config.domain, &config.network)?;
        let t = &config.topics;
        let (sensor_qos, command_qos) = (sensor_qos(), command_qos());
        let wrench = writer::<WrenchStamped>(&participant, &t.wrench, &sensor_qos)?;
        let joint = writer::<JointState>(&participant, &t.feed_state, &sensor_qos)?;
        let command = reader::<Float64MultiArray>(&participant, &t.feed_command, &command_qos)?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let config = config.clone();
        let (rt_tx, rt_rx) = std::sync::mpsc::channel();
        let priority = config.rt_priority;
        let thread = std::thread::Builder::new()
            .name("ros2-robot".into())
            .spawn(move || {
                let _ = rt_tx.send(vena_rt::make_realtime(priority));
                // The participant lives as long as its writers.
                let _participant = participant;
                let mut robot = Loop {
                    rig,
                    wrench,
                    joint,
                    command,
                    config,
                    first_command: None,
                };
                robot.run(&flag);
            })
            .map_err(|e| Ros2Error::Dds(format!("the robot's thread: {e}")))?;
        Ok(Ros2Robot {
            stop,
            thread: Some(thread),
            realtime: rt_rx.recv_timeout(Duration::from_secs(5)).ok(),
        })
    }

    /// What the robot's loop thread got of real-time priority.
    pub fn realtime(&self) -> Option<&vena_rt::Realtime> {
        self.realtime.as_ref()
    }

    /// Stops publishing and leaves DDS.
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

impl Drop for Ros2Robot {
    fn drop(&mut self) {
        self.stop_thread();
    }
}

struct Loop {
    rig: SimRig,
    wrench: rustdds::no_key::DataWriter<WrenchStamped>,
    joint: rustdds::no_key::DataWriter<JointState>,
    command: rustdds::no_key::DataReader<Float64MultiArray>,
    config: RobotConfig,
    first_command: Option<Instant>,
}

impl Loop {
    fn run(&mut self, stop: &AtomicBool) {
        let start = Instant::now();
        let period = Duration::from_secs_f64(1.0 / self.config.rate_hz);
        let mut next = start;
        while !stop.load(Ordering::Relaxed) {
            let now = Instant::now();
            if now < next {
                std::thread::sleep((next - now).min(Duration::from_millis(1)));
                continue;
            }
            next += period;
            // Far behind (the machine stalled): do not burst, restart the schedule.
            if now.saturating_duration_since(next) > 50 * period {
                next = now + period;
            }
            self.step(start.elapsed().as_secs_f64());
        }
    }

    fn faulted(&self, at: Option<f64>) -> bool {
        at.zip(self.first_command)
            .is_some_and(|(at, t0)| t0.elapsed().as_secs_f64() >= at)
    }

    fn step(&mut self, t: f64) {
        let mut newest = None;
        for _ in 0..256 {
            match self.command.take_next_sample() {
                Ok(Some(s)) => newest = s.value().data.first().copied(),
                _ => break,
            }
        }
        if let Some(v) = newest.filter(|v| v.is_finite()) {
            self.first_command.get_or_insert_with(Instant::now);
            let command = if v == 0.0 {
                AxisCommand::Stop
            } else {
                AxisCommand::Velocity(v)
            };
            let _ = FeedAxis::write(&mut self.rig, t, command);
        }
        let stamp = Time::from_secs_f64(unix_now());
        let header = |frame: &str| Header {
            stamp,
            frame_id: frame.into(),
        };
        if let Ok(Some(reading)) = ForceSensor::read(&mut self.rig, t)
            && !self.faulted(self.config.faults.stall_after_s)
        {
            let w = self.config.mounting.to_needle(reading.wrench.axes());
            let msg = WrenchStamped {
                header: header("ft_sensor"),
                wrench: Wrench {
                    force: Vector3::from_array([w[0], w[1], w[2]]),
                    torque: Vector3::from_array([w[3], w[4], w[5]]),
                },
            };
            let _ = self.wrench.write(msg, None);
        }
        if let Ok(state) = FeedAxis::read(&mut self.rig, t)
            && !self.faulted(self.config.faults.feed_silent_after_s)
        {
            let msg = JointState {
                header: header(""),
                name: vec![self.config.topics.feed_joint.clone()],
                position: vec![state.position],
                velocity: vec![state.velocity],
                effort: Vec::new(),
            };
            let _ = self.joint.write(msg, None);
        }
    }
}
