//! Latency from the wrench message that carries a force the feed must stop on to the stop
//! command (velocity 0) at the robot, over DDS on loopback, through the loop `vena ros2` runs:
//! the runner of vena-control ([`run_trial`], a cycle on each wrench message) driving
//! [`Ros2Devices`] with the controller and its supervisor, configured with the paper robot's ROS 2 margins (`RigConfig::ros2_margins`).
//!
//! A second participant in this process plays the robot: it publishes the wrench and the
//! feed joint's state at 1 kHz and timestamps the commands as they arrive. Each event is one
//! trial: it starts, the feed moves (a positive velocity arrives), and at a spread-out phase of
//! the stream a 2 N wrench (above the 1.5 N force limit) is published: the supervisor's stop.
//! Prints p50/p99 over 500 events, then lets criterion time the event.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use rustdds::mio1::{Events, Interest, Poll, Token};
use rustdds::no_key::DataWriter;
use rustdds::{DomainParticipant, TopicKind};
use vena_bench::{FeedEvent, StopEvents, Workers, device_config, p50_p99, run_trials};
use vena_ros2::msg::{
    Float64MultiArray, Header, JointState, RosMessage, Time, Vector3, Wrench, WrenchStamped,
    unix_now,
};
use vena_ros2::{DdsNetwork, NodeConfig, Ros2Devices, command_qos, participant, sensor_qos};

const DOMAIN: u16 = 60;
/// The overload the supervisor stops on, in N (its limit: 1.5 N).
const OVERLOAD_N: f64 = 2.0;

/// The robot's side: its wrench and joint-state writers and what it sends.
struct Robot {
    wrench: DataWriter<WrenchStamped>,
    joint: DataWriter<JointState>,
    force: AtomicU64,
    /// Serialises the two senders (the stream thread and the bench's overload).
    send_lock: Mutex<()>,
}

impl Robot {
    fn send(&self) {
        let _guard = self.send_lock.lock().unwrap();
        let stamp = Time::from_secs_f64(unix_now());
        let fz = f64::from_bits(self.force.load(Ordering::Relaxed));
        let _ = self.wrench.write(
            WrenchStamped {
                header: Header {
                    stamp,
                    frame_id: "ft_sensor".into(),
                },
                wrench: Wrench {
                    force: Vector3::from_array([0.0, 0.0, fz]),
                    torque: Vector3::default(),
                },
            },
            None,
        );
        let _ = self.joint.write(
            JointState {
                header: Header {
                    stamp,
                    frame_id: String::new(),
                },
                name: vec!["feed".into()],
                position: vec![0.0],
                velocity: vec![0.0],
                effort: Vec::new(),
            },
            None,
        );
    }
}

fn topic(
    p: &DomainParticipant,
    name: &str,
    type_name: &str,
    qos: &rustdds::QosPolicies,
) -> rustdds::Topic {
    p.create_topic(name.into(), type_name.into(), qos, TopicKind::NoKey)
        .unwrap()
}

struct Bench {
    robot: Arc<Robot>,
    events: StopEvents,
    /// Last: the threads are joined on drop.
    _workers: Workers,
}

impl Bench {
    fn start() -> Bench {
        let robot_dp = participant(DOMAIN, &DdsNetwork::Loopback).unwrap();
        let (sq, cq) = (sensor_qos(), command_qos());
        let publisher = robot_dp.create_publisher(&sq).unwrap();
        let wrench_topic = topic(
            &robot_dp,
            "rt/ft_sensor/wrench",
            WrenchStamped::TYPE_NAME,
            &sq,
        );
        let joint_topic = topic(
            &robot_dp,
            "rt/feed/joint_states",
            JointState::TYPE_NAME,
            &sq,
        );
        let command_topic = topic(
            &robot_dp,
            "rt/feed_controller/commands",
            Float64MultiArray::TYPE_NAME,
            &cq,
        );
        let robot = Arc::new(Robot {
            wrench: publisher
                .create_datawriter_no_key_cdr(&wrench_topic, None)
                .unwrap(),
            joint: publisher
                .create_datawriter_no_key_cdr(&joint_topic, None)
                .unwrap(),
            force: AtomicU64::new(0f64.to_bits()),
            send_lock: Mutex::new(()),
        });
        let mut commands = robot_dp
            .create_subscriber(&cq)
            .unwrap()
            .create_datareader_no_key_cdr::<Float64MultiArray>(&command_topic, Some(cq.clone()))
            .unwrap();
        let mut workers = Workers::new();
        let (tx, events) = mpsc::channel();
        let s = workers.quit();
        workers.spawn(move || {
            let _robot_dp = robot_dp;
            let mut poll = Poll::new().unwrap();
            poll.registry()
                .register(&mut commands, Token(0), Interest::READABLE)
                .unwrap();
            let mut ev = Events::with_capacity(4);
            let mut moving = false;
            while !s.load(Ordering::Relaxed) {
                let _ = poll.poll(&mut ev, Some(Duration::from_millis(5)));
                let at = Instant::now();
                while let Ok(Some(c)) = commands.take_next_sample() {
                    let v = c.value().data.first().copied().unwrap_or(0.0);
                    if v > 0.0 && !moving {
                        moving = true;
                        let _ = tx.send(FeedEvent::Moving);
                    } else if v == 0.0 && moving {
                        moving = false;
                        let _ = tx.send(FeedEvent::Stopped(at));
                    }
                }
            }
        });
        let r = Arc::clone(&robot);
        workers.spawn_stream(Duration::from_millis(1), move || r.send());
        let ts = workers.trial_stop();
        workers.spawn_control(move || {
            let config = device_config(
                1000.0,
                &vena_control::RigConfig::paper_robot().ros2_margins(),
            )
            .unwrap();
            let node = participant(DOMAIN, &DdsNetwork::Loopback).unwrap();
            let node_config = NodeConfig {
                domain: DOMAIN,
                max_age: config.controller.safety.watchdog,
                ..NodeConfig::default()
            };
            let mut devices = Ros2Devices::open(&node, &node_config, ts.clone()).unwrap();
            // Discovery first: the trials start once the stream arrives.
            let start = Instant::now();
            while start.elapsed() < Duration::from_secs(10) {
                use vena_hal::ForceSensor as _;
                if devices.sensor.read(0.0).unwrap().is_some() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(5));
            }
            // The next trial tares on the last 16 messages: let the overload's pass (the bench
            // clears it on the stop), or the bias would hide the next one.
            run_trials(&mut devices, &config, &ts, Duration::from_millis(40));
        });
        Bench {
            robot,
            events: StopEvents::new(events, Duration::from_secs(10)),
            _workers: workers,
        }
    }

    /// One event (see [`StopEvents::measure`]): the 2 N wrench to the stop command.
    fn event(&mut self) -> Duration {
        let robot = &self.robot;
        self.events
            .measure(
                || {
                    robot.force.store(OVERLOAD_N.to_bits(), Ordering::Relaxed);
                    let t0 = Instant::now();
                    robot.send();
                    t0
                },
                || robot.force.store(0f64.to_bits(), Ordering::Relaxed),
            )
            .unwrap()
    }
}

fn stop_latency(c: &mut Criterion) {
    let mut bench = Bench::start();
    let n = 500;
    let mut latencies: Vec<Duration> = (0..n).map(|_| bench.event()).collect();
    let (p50, p99) = p50_p99(&mut latencies).unwrap();
    println!(
        "ros2 stop latency: p50 {:.0} us, p99 {:.0} us over {n} events",
        p50.as_secs_f64() * 1e6,
        p99.as_secs_f64() * 1e6
    );
    let mut group = c.benchmark_group("ros2");
    group.sample_size(10);
    group.bench_function("wrench_to_stop_command", |b| b.iter(|| bench.event()));
    group.finish();
}

criterion_group!(benches, stop_latency);
criterion_main!(benches);
