//! The CDR codecs of the stage and view messages (JointTrajectory, JointState, TFMessage,
//! Duration): every message reads back as written; a truncated message, a sequence claiming
//! more elements than there are bytes, and any garbage are errors, never a panic. And `/tf`'s
//! message is the URDF's chain.

use proptest::prelude::*;
use vena_ros2::msg::{
    Duration, Header, JointState, JointTrajectory, JointTrajectoryPoint, Quaternion, TFMessage,
    Time, Transform, TransformStamped, Vector3, decode, encode,
};

fn finite() -> impl Strategy<Value = f64> {
    -1e6..1e6f64
}

fn name() -> impl Strategy<Value = String> {
    "[a-z_]{0,12}"
}

fn header() -> impl Strategy<Value = Header> {
    (any::<i32>(), 0..1_000_000_000u32, name()).prop_map(|(sec, nanosec, frame_id)| Header {
        stamp: Time { sec, nanosec },
        frame_id,
    })
}

fn point() -> impl Strategy<Value = JointTrajectoryPoint> {
    (
        prop::collection::vec(finite(), 0..6),
        prop::collection::vec(finite(), 0..6),
        prop::collection::vec(finite(), 0..3),
        prop::collection::vec(finite(), 0..3),
        any::<i32>(),
        0..1_000_000_000u32,
    )
        .prop_map(
            |(positions, velocities, accelerations, effort, sec, nanosec)| JointTrajectoryPoint {
                positions,
                velocities,
                accelerations,
                effort,
                time_from_start: Duration { sec, nanosec },
            },
        )
}

fn trajectory() -> impl Strategy<Value = JointTrajectory> {
    (
        header(),
        prop::collection::vec(name(), 0..6),
        prop::collection::vec(point(), 0..4),
    )
        .prop_map(|(header, joint_names, points)| JointTrajectory {
            header,
            joint_names,
            points,
        })
}

fn tf() -> impl Strategy<Value = TFMessage> {
    let edge = (
        header(),
        name(),
        prop::array::uniform3(finite()),
        prop::array::uniform4(finite()),
    )
        .prop_map(|(header, child_frame_id, t, q)| TransformStamped {
            header,
            child_frame_id,
            transform: Transform {
                translation: Vector3::from_array(t),
                rotation: Quaternion {
                    x: q[0],
                    y: q[1],
                    z: q[2],
                    w: q[3],
                },
            },
        });
    prop::collection::vec(edge, 0..9).prop_map(|transforms| TFMessage { transforms })
}

fn joint_state() -> impl Strategy<Value = JointState> {
    (
        header(),
        prop::collection::vec(name(), 0..6),
        prop::collection::vec(finite(), 0..6),
    )
        .prop_map(|(header, name, position)| JointState {
            header,
            name,
            velocity: position.clone(),
            position,
            effort: Vec::new(),
        })
}

/// Every strict prefix of `bytes` is an error.
fn truncations_fail<M: vena_ros2::msg::RosMessage + std::fmt::Debug>(bytes: &[u8]) {
    for k in 0..bytes.len() {
        assert!(
            decode::<M>(&bytes[..k]).is_err(),
            "{k} of {} bytes",
            bytes.len()
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn a_trajectory_reads_back_and_its_truncations_fail(m in trajectory()) {
        let bytes = encode(&m).unwrap();
        prop_assert_eq!(decode::<JointTrajectory>(&bytes).unwrap(), m);
        truncations_fail::<JointTrajectory>(&bytes);
    }

    #[test]
    fn a_tf_message_reads_back_and_its_truncations_fail(m in tf()) {
        let bytes = encode(&m).unwrap();
        prop_assert_eq!(decode::<TFMessage>(&bytes).unwrap(), m);
        truncations_fail::<TFMessage>(&bytes);
    }

    #[test]
    fn a_joint_state_reads_back_and_its_truncations_fail(m in joint_state()) {
        let bytes = encode(&m).unwrap();
        prop_assert_eq!(decode::<JointState>(&bytes).unwrap(), m);
        truncations_fail::<JointState>(&bytes);
    }

    #[test]
    fn garbage_is_an_error_or_a_message_never_a_panic(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        let _ = decode::<JointTrajectory>(&bytes);
        let _ = decode::<TFMessage>(&bytes);
        let _ = decode::<JointState>(&bytes);
    }

    #[test]
    fn a_duration_of_seconds_reads_back_within_a_nanosecond(s in 0.0..1e6f64) {
        let d = Duration::from_secs_f64(s);
        prop_assert!((d.as_secs_f64() - s).abs() <= 1e-9, "{} {}", s, d.as_secs_f64());
        prop_assert_eq!(Duration::from_secs_f64(-s), Duration::from_secs_f64(0.0));
    }
}

#[test]
fn a_sequence_longer_than_its_bytes_is_an_error() {
    // A header (stamp 0, frame "": 13 bytes, padded to 16), then the names' count: 2^32 - 1
    // names claimed, none there.
    for mut bytes in [
        encode(&JointTrajectory::default()).unwrap(),
        encode(&JointState::default()).unwrap(),
    ] {
        assert_eq!(&bytes[16..20], &[0; 4]);
        bytes[16..20].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(decode::<JointTrajectory>(&bytes).is_err());
        assert!(decode::<JointState>(&bytes).is_err());
    }
}

#[test]
fn the_tf_message_is_the_urdfs_chain() {
    let urdf = vena_control::urdf::Urdf::paper_robot().unwrap();
    let stamp = Time::from_secs_f64(1000.5);
    let m = vena_ros2::tf::tf_message(&urdf, stamp, |joint| match joint {
        "stage_x" => 0.03,
        "feed" => 0.004,
        _ => 0.0,
    });
    let edges: Vec<(&str, &str)> = m
        .transforms
        .iter()
        .map(|t| (t.header.frame_id.as_str(), t.child_frame_id.as_str()))
        .collect();
    assert_eq!(
        edges,
        [
            ("base_link", "x_carriage"),
            ("x_carriage", "y_carriage"),
            ("y_carriage", "z_carriage"),
            ("z_carriage", "yaw_link"),
            ("yaw_link", "end_effector"),
            ("end_effector", "feed_carriage"),
            ("feed_carriage", "ft_sensor"),
            ("feed_carriage", "needle_tip"),
        ]
    );
    assert!(m.transforms.iter().all(|t| t.header.stamp == stamp));
    assert_eq!(m.transforms[0].transform.translation.x, 0.03);
    assert_eq!(m.transforms[5].transform.translation.x, 0.004);
    // What goes on the wire reads back.
    assert_eq!(decode::<TFMessage>(&encode(&m).unwrap()).unwrap(), m);
}
