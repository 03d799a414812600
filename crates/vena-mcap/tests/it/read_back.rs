//! A trial written as MCAP and read back with the `mcap` crate: every sample, phase change and
//! event, with the store's values, at the log time of its `t_s`; the metadata record; topics
//! per trial in a file of several.

use std::collections::BTreeMap;

use mcap::records::Record;
use serde_json::{Value, json};
use vena_mcap::{McapExportError, TRIAL_METADATA, write_trial, write_trials};
use vena_store::{RecordedSample, Store, TrialKind, TrialMeta, TrialOutcome};

/// A store with one run-like trial: samples from `t0_s` on, two phases, a contact and a
/// detection, an outcome.
fn store_with_trial(t0_s: f64) -> (tempfile::TempDir, Store, i64) {
    let dir = tempfile::tempdir().expect("temp dir");
    let store = Store::open(&dir.path().join("vena.db")).expect("store");
    let meta = TrialMeta {
        kind: TrialKind::Run,
        label: None,
        profile: Some("rabbit-ear".into()),
        config: vena_store::TrialConfig {
            pitch_deg: Some(10.0),
            speed_mm_s: Some(10.0),
            ..vena_store::TrialConfig::default()
        },
    };
    let mut w = store.begin_trial(&meta).expect("begin");
    for i in 0..50 {
        let t_s = t0_s + f64::from(i) * 1e-3;
        w.push(RecordedSample {
            t_s,
            depth_mm: (i >= 10).then(|| f64::from(i - 10) * 0.01),
            fz_n: 0.1 + f64::from(i) * 0.003 + 1e-9,
            phase: Some(if i < 20 { "approach" } else { "insertion" }.into()),
            fx_n: Some(0.01 - f64::from(i) * 1e-4),
            fy_n: Some(-0.02),
            tx_nmm: Some(0.5),
            ty_nmm: Some(-0.25),
            tz_nmm: Some(f64::from(i) * 1e-3),
            axis_mm: Some(1.0 + f64::from(i) * 0.01),
            command_mm_s: Some(if i < 40 { 10.0 } else { 0.0 }),
        })
        .expect("push");
    }
    w.event(&vena_store::Event::Contact {
        t_s: t0_s + 0.010,
        axis_mm: 1.5,
    })
    .expect("event");
    w.event(&vena_store::Event::Detection {
        t_s: t0_s + 0.049,
        axis_mm: Some(1.8),
        force_n: 0.17,
        peak_force_n: 0.247,
        peak_t_s: t0_s + 0.040,
        drop_pct: 31.0,
    })
    .expect("event");
    let id = w.id();
    w.finish(
        Some(TrialOutcome::Success),
        Some(&vena_store::TrialMetrics {
            peak_force_n: Some(0.247),
            ..vena_store::TrialMetrics::empty()
        }),
    )
    .expect("finish");
    (dir, store, id)
}

/// A message as read: its JSON, and its text (serde_json's default parser may round a number
/// to a neighbouring f64: the values are compared as [`number`] reads them from the text).
struct Read {
    json: Value,
    text: String,
}

impl std::ops::Index<&str> for Read {
    type Output = Value;
    fn index(&self, key: &str) -> &Value {
        &self.json[key]
    }
}

/// The number `key` holds in a message's text, parsed exactly (`str::parse`).
fn number(m: &Read, key: &str) -> Option<f64> {
    let start = m.text.find(&format!("\"{key}\":"))? + key.len() + 3;
    let len = m.text[start..].find([',', '}'])?;
    m.text[start..start + len].parse().ok()
}

/// The messages of a file, by topic: (log_time, message).
fn messages(file: &[u8]) -> BTreeMap<String, Vec<(u64, Read)>> {
    let mut by_topic: BTreeMap<String, Vec<(u64, Read)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(file).expect("stream") {
        let m = m.expect("message");
        assert_eq!(m.channel.message_encoding, "json");
        let schema = m.channel.schema.as_ref().expect("a schema");
        assert_eq!(schema.encoding, "jsonschema");
        let parsed: Value = serde_json::from_slice(&schema.data).expect("schema is JSON");
        assert_eq!(parsed["type"], "object");
        let value = Read {
            json: serde_json::from_slice(&m.data).expect("message is JSON"),
            text: String::from_utf8(m.data.to_vec()).expect("UTF-8"),
        };
        by_topic
            .entry(m.channel.topic.clone())
            .or_default()
            .push((m.log_time, value));
    }
    by_topic
}

fn metadata(file: &[u8]) -> Vec<BTreeMap<String, String>> {
    mcap::read::LinearReader::new(file)
        .expect("reader")
        .filter_map(|r| match r.expect("record") {
            Record::Metadata(m) if m.name == TRIAL_METADATA => Some(m.metadata),
            _ => None,
        })
        .collect()
}

#[test]
fn every_sample_and_event_reads_back_with_its_value_and_time() {
    let (_dir, store, id) = store_with_trial(0.0);
    let file = write_trial(&store, id).expect("export");
    let by_topic = messages(&file);
    let samples = store.samples(id).expect("samples");

    let wrench = &by_topic["/vena/wrench"];
    assert_eq!(wrench.len(), samples.len());
    for ((log_time, m), s) in wrench.iter().zip(&samples) {
        assert_eq!(number(m, "t_s"), Some(s.t_s));
        assert_eq!(number(m, "fz_n"), Some(s.fz_n));
        assert_eq!(number(m, "fx_n"), s.fx_n);
        assert_eq!(number(m, "fy_n"), s.fy_n);
        assert_eq!(number(m, "tx_nmm"), s.tx_nmm);
        assert_eq!(number(m, "ty_nmm"), s.ty_nmm);
        assert_eq!(number(m, "tz_nmm"), s.tz_nmm);
        assert_eq!(*log_time, (s.t_s * 1e9).round() as u64);
    }
    // Every sample has an axis position, so every one is on the feed channel.
    let feed = &by_topic["/vena/feed"];
    assert_eq!(feed.len(), samples.len());
    for ((_, m), s) in feed.iter().zip(&samples) {
        assert_eq!(number(m, "t_s"), Some(s.t_s));
        assert_eq!(number(m, "depth_mm"), s.depth_mm);
        assert_eq!(number(m, "axis_mm"), s.axis_mm);
        assert_eq!(number(m, "command_mm_s"), s.command_mm_s);
    }
    assert!(
        feed[0].1.json.get("depth_mm").is_none(),
        "no depth before contact"
    );
    assert_eq!(feed[45].1["command_mm_s"], 0.0);
    let phases: Vec<(&str, f64)> = by_topic["/vena/phase"]
        .iter()
        .map(|(_, m)| {
            (
                m["phase"].as_str().expect("text"),
                number(m, "t_s").expect("t"),
            )
        })
        .collect();
    assert_eq!(
        phases,
        [("approach", samples[0].t_s), ("insertion", samples[20].t_s)]
    );

    let events = &by_topic["/vena/events"];
    let kinds: Vec<&str> = events
        .iter()
        .map(|(_, m)| m["kind"].as_str().expect("kind"))
        .collect();
    assert_eq!(kinds, ["contact", "detection"]);
    assert_eq!(events[1].1["drop_pct"], 31.0);
    assert_eq!(events[1].1["axis_mm"], 1.8);
    assert_eq!(events[1].0, 49_000_000);

    let meta = metadata(&file);
    assert_eq!(meta.len(), 1);
    assert_eq!(meta[0]["id"], id.to_string());
    assert_eq!(meta[0]["outcome"], "success");
    assert_eq!(meta[0]["profile"], "rabbit-ear");
    let config: Value = serde_json::from_str(&meta[0]["config"]).expect("config JSON");
    assert_eq!(config["pitch_deg"], 10.0);
    let metrics: Value = serde_json::from_str(&meta[0]["metrics"]).expect("metrics JSON");
    assert_eq!(metrics["peak_force_n"], 0.247);
    assert_eq!(meta[0]["log_time_offset_s"], "0");
}

#[test]
fn a_clock_before_zero_is_shifted_and_the_shift_recorded() {
    let (_dir, store, id) = store_with_trial(-2.5);
    let file = write_trial(&store, id).expect("export");
    let wrench = &messages(&file)["/vena/wrench"];
    assert_eq!(wrench[0].0, 0);
    assert_eq!(wrench[0].1["t_s"], -2.5);
    assert_eq!(wrench[10].0, 10_000_000);
    assert_eq!(metadata(&file)[0]["log_time_offset_s"], "2.5");
}

#[test]
fn several_trials_get_their_own_topics_and_metadata() {
    let (_dir, store, first) = store_with_trial(0.0);
    let second = store
        .import(
            "bench",
            "x.csv",
            &[RecordedSample {
                t_s: 0.5,
                fz_n: 0.2,
                ..RecordedSample::default()
            }],
        )
        .expect("import");
    let file = write_trials(&store, &[first, second]).expect("export");
    let by_topic = messages(&file);
    assert_eq!(by_topic[&format!("/vena/trial/{first}/wrench")].len(), 50);
    let imported = &by_topic[&format!("/vena/trial/{second}/wrench")];
    assert_eq!(imported.len(), 1);
    assert_eq!(imported[0].1.json, json!({ "t_s": 0.5, "fz_n": 0.2 }));
    // No depth, no phase, no event: those channels carry no message for the import.
    assert!(!by_topic.contains_key(&format!("/vena/trial/{second}/feed")));
    let meta = metadata(&file);
    let ids: Vec<&str> = meta.iter().map(|m| m["id"].as_str()).collect();
    assert_eq!(ids, [first.to_string(), second.to_string()]);
    assert_eq!(meta[1]["kind"], "import");
    assert_eq!(meta[1]["topic_prefix"], format!("/vena/trial/{second}"));
}

#[test]
fn a_missing_trial_and_an_empty_list_are_bad_input() {
    let (_dir, store, id) = store_with_trial(0.0);
    let missing = write_trial(&store, id + 100).expect_err("no such trial");
    assert!(missing.is_bad_input(), "{missing}");
    assert_eq!(
        missing.to_string(),
        format!("no trial {} in this database", id + 100)
    );
    let empty = write_trials(&store, &[]).expect_err("nothing to export");
    assert!(matches!(empty, McapExportError::NoTrials) && empty.is_bad_input());
}
