//! The robot in the MCAP file, read back with the `mcap` crate: the URDF on
//! `/robot_description` and as an attachment, and at each sample the chain's frames on
//! `/vena/tf` (`foxglove.FrameTransforms`), the stages at the planned pose and the feed at the
//! sample's axis position.

use mcap::records::Record;
use serde_json::Value;
use vena_control::urdf::PAPER_ROBOT_URDF;
use vena_mcap::write_trial;
use vena_store::{RecordedSample, Store, TrialKind, TrialMeta, TrialOutcome};

/// A store with one trial of 20 samples, pitch 15 deg, the axis from 1 mm by 0.1 mm, the last
/// five without an axis position.
fn store() -> (tempfile::TempDir, Store, i64) {
    let dir = tempfile::tempdir().expect("temp dir");
    let store = Store::open(&dir.path().join("vena.db")).expect("store");
    let meta = TrialMeta {
        kind: TrialKind::Run,
        label: None,
        profile: Some("rabbit-ear".into()),
        config: vena_store::TrialConfig {
            pitch_deg: Some(15.0),
            ..vena_store::TrialConfig::default()
        },
    };
    let mut w = store.begin_trial(&meta).expect("begin");
    for i in 0..20 {
        w.push(RecordedSample {
            t_s: f64::from(i) * 1e-3,
            fz_n: 0.1,
            axis_mm: (i < 15).then(|| 1.0 + f64::from(i) * 0.1),
            ..RecordedSample::default()
        })
        .expect("push");
    }
    let id = w.id();
    w.finish(Some(TrialOutcome::Success), None).expect("finish");
    (dir, store, id)
}

/// The JSON messages of `topic`: (log_time, message).
fn on(file: &[u8], topic: &str) -> Vec<(u64, Value)> {
    mcap::MessageStream::new(file)
        .expect("stream")
        .map(|m| m.expect("message"))
        .filter(|m| m.channel.topic == topic)
        .map(|m| {
            let schema = m.channel.schema.as_ref().expect("a schema");
            assert_eq!(schema.encoding, "jsonschema");
            let parsed: Value = serde_json::from_slice(&schema.data).expect("schema is JSON");
            assert_eq!(parsed["type"], "object");
            (m.log_time, serde_json::from_slice(&m.data).expect("JSON"))
        })
        .collect()
}

fn schema_name(file: &[u8], topic: &str) -> String {
    mcap::MessageStream::new(file)
        .expect("stream")
        .map(|m| m.expect("message"))
        .find(|m| m.channel.topic == topic)
        .and_then(|m| m.channel.schema.as_ref().map(|s| s.name.clone()))
        .unwrap_or_default()
}

#[test]
fn each_sample_has_the_robots_frames_and_the_file_its_urdf() {
    let (_dir, store, id) = store();
    let file = write_trial(&store, id).expect("export");
    assert_eq!(schema_name(&file, "/vena/tf"), "foxglove.FrameTransforms");
    assert_eq!(
        schema_name(&file, "/robot_description"),
        "std_msgs/msg/String"
    );
    let description = on(&file, "/robot_description");
    assert_eq!(description.len(), 1);
    assert_eq!(description[0].0, 0);
    assert_eq!(description[0].1["data"], PAPER_ROBOT_URDF);
    let attached: Vec<_> = mcap::read::LinearReader::new(&file)
        .expect("reader")
        .filter_map(|r| match r.expect("record") {
            Record::Attachment { header, data, .. } => Some((header, data)),
            _ => None,
        })
        .collect();
    assert_eq!(attached.len(), 1);
    assert_eq!(attached[0].0.name, "robot.urdf");
    assert_eq!(attached[0].0.media_type, "application/xml");
    assert_eq!(&attached[0].1[..], PAPER_ROBOT_URDF.as_bytes());

    let tf = on(&file, "/vena/tf");
    assert_eq!(tf.len(), 20);
    let edge = |m: &Value, child: &str| -> Value {
        m["transforms"]
            .as_array()
            .expect("transforms")
            .iter()
            .find(|t| t["child_frame_id"] == child)
            .cloned()
            .unwrap_or_else(|| panic!("no {child}"))
    };
    for (i, (log_time, m)) in tf.iter().enumerate() {
        assert_eq!(*log_time, i as u64 * 1_000_000);
        assert_eq!(m["transforms"].as_array().map(Vec::len), Some(8));
        let tip = edge(m, "needle_tip");
        assert_eq!(tip["parent_frame_id"], "feed_carriage");
        assert_eq!(tip["timestamp"]["nsec"], *log_time);
        // The feed at the sample's axis position; the last one kept without it.
        let axis_mm = 1.0 + (i.min(14) as f64) * 0.1;
        let feed = edge(m, "feed_carriage")["translation"]["x"]
            .as_f64()
            .unwrap();
        assert!((feed - axis_mm * 1e-3).abs() < 1e-15, "{i}: {feed}");
        // The stages at the planned pose: the workspace's centre, the hub at half the z
        // travel, pitch 15 deg about +y.
        let x = edge(m, "x_carriage")["translation"]["x"].as_f64().unwrap();
        assert!((x - 0.035).abs() < 1e-15, "{x}");
        let z = edge(m, "z_carriage")["translation"]["z"].as_f64().unwrap();
        assert!((z - (0.01 + 0.02)).abs() < 1e-15, "{z}");
        let q = &edge(m, "end_effector")["rotation"];
        let angle = 2.0 * q["y"].as_f64().unwrap().atan2(q["w"].as_f64().unwrap());
        assert!((angle - 15f64.to_radians()).abs() < 1e-12, "{angle}");
    }
}
