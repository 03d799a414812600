//! `vena trials`: list, show, export, import and delete recorded trials.

use std::io::Write as _;
use std::path::Path;

use vena_store::{RecordedSample, Store, StoreError, TrialFilter, TrialOutcome};

use crate::cli::{TrialsArgs, TrialsCommand};
use crate::error::bad;
use crate::output::{print_json, shown, write_atomic, write_atomic_with};

/// A store error as the CLI reports it: a refused file or a missing trial is the user's input.
pub fn store_error(e: StoreError) -> anyhow::Error {
    if e.is_bad_input() {
        // These carry no cause: their message is the whole story.
        bad(e.to_string())
    } else {
        anyhow::Error::new(e)
    }
}

/// Opens the trial database for a command that only reads it: read-only, never created (a
/// missing file is bad input naming it). Only an older schema is written: it is upgraded, as
/// on any open.
pub fn open_for_reading(db: &Path) -> anyhow::Result<Store> {
    vena_api::store::open_for_reading(db).map_err(store_error)
}

/// Runs `vena trials`.
pub fn run(args: &TrialsArgs) -> anyhow::Result<()> {
    if let TrialsCommand::Export { out: Some(out), .. } = &args.command {
        crate::paths::check_outputs(&[("--db", &args.db)], &[("--out", out)])?;
    }
    let store = match &args.command {
        TrialsCommand::List { .. } | TrialsCommand::Show { .. } | TrialsCommand::Export { .. } => {
            open_for_reading(&args.db)?
        }
        TrialsCommand::Import { .. } | TrialsCommand::Delete { .. } => {
            Store::open(&args.db).map_err(store_error)?
        }
    };
    match &args.command {
        TrialsCommand::List {
            kind,
            outcome,
            profile,
            label,
            json,
        } => {
            let filter = TrialFilter {
                kind: *kind,
                outcome: *outcome,
                profile: profile.clone(),
                label: label.clone(),
            };
            let rows = store.list(&filter).map_err(store_error)?;
            if *json {
                return print_json(&TrialList { trials: &rows });
            }
            outln!(
                "{:>6}  {:<20}  {:<11}  {:<10}  {:>8}  {:<12}  {:<7}  label",
                "id",
                "started_at",
                "status",
                "outcome",
                "samples",
                "profile",
                "kind"
            )?;
            for r in rows {
                let status = serde_json::to_value(r.status)?;
                outln!(
                    "{:>6}  {:<20}  {:<11}  {:<10}  {:>8}  {:<12}  {:<7}  {}",
                    r.id,
                    r.started_at,
                    status.as_str().unwrap_or("?"),
                    r.outcome.map_or("-", TrialOutcome::as_str),
                    r.samples,
                    shown(r.profile.as_deref().unwrap_or("-")),
                    r.kind,
                    shown(r.label.as_deref().unwrap_or(""))
                )?;
            }
            Ok(())
        }
        TrialsCommand::Show { id, json } => {
            let s = store.show(*id).map_err(store_error)?;
            if *json {
                return print_json(&s);
            }
            print_show(&s)
        }
        TrialsCommand::Export {
            id,
            json,
            mcap,
            all,
            out,
            ..
        } => {
            if *mcap {
                return export_mcap(&store, *id, *all, out.as_deref());
            }
            let id = id.ok_or_else(|| bad("trials export: give a trial id (or --all --mcap)"))?;
            // Streamed as read from the store: a trial of any length is never whole in memory.
            store.show(id).map_err(store_error)?;
            let mut write = |w: &mut dyn std::io::Write| -> anyhow::Result<()> {
                let written = if *json {
                    let export = vena_store::TrialExport {
                        id,
                        trial: None,
                        samples: vena_store::StoredSamples::new(&store, id),
                    };
                    vena_store::write_trial_json(&export, true, w)
                } else {
                    vena_store::write_samples_csv(&store, id, w)
                };
                written.map_err(|e| match e {
                    vena_store::ExportError::Store(e) => store_error(e),
                    vena_store::ExportError::Write(e) => anyhow::Error::new(e),
                })
            };
            match out {
                Some(path) => write_atomic_with(path, &mut write),
                None => {
                    let mut stdout = std::io::BufWriter::new(std::io::stdout().lock());
                    write(&mut stdout)?;
                    Ok(stdout.flush()?)
                }
            }
        }
        TrialsCommand::Import { trace, label } => {
            let file = std::fs::File::open(trace)
                .map_err(|e| bad(format!("cannot read {}: {e}", trace.display())))?;
            let parsed = vena_detect::read_trace_rows(file)
                .map_err(|e| anyhow::Error::new(e).context(format!("trace {}", trace.display())))?;
            let samples: Vec<RecordedSample> = parsed
                .into_iter()
                .map(|s| RecordedSample {
                    t_s: s.t_s,
                    depth_mm: s.depth_mm,
                    fz_n: s.force_n,
                    phase: s.phase.map(Into::into),
                    ..RecordedSample::default()
                })
                .collect();
            let id = store
                .import(label, &trace.display().to_string(), &samples)
                .map_err(store_error)?;
            outln!("imported {} samples as trial {id}", samples.len())?;
            Ok(())
        }
        TrialsCommand::Delete { id } => {
            store.delete(*id).map_err(store_error)?;
            outln!("deleted trial {id}")?;
            Ok(())
        }
    }
}

/// `trials export --mcap`: one trial (`id`) or every trial (`all`) as an MCAP file, into `out`
/// or a pipe; a terminal is refused (the file is binary).
fn export_mcap(
    store: &Store,
    id: Option<i64>,
    all: bool,
    out: Option<&Path>,
) -> anyhow::Result<()> {
    use std::io::IsTerminal as _;
    if out.is_none() && std::io::stdout().is_terminal() {
        return Err(bad(
            "trials export --mcap: the file is binary; give --out FILE or redirect stdout",
        ));
    }
    let mcap_error = |e: vena_mcap::McapExportError| match e {
        vena_mcap::McapExportError::Store(e) => store_error(e),
        e if e.is_bad_input() => bad(e.to_string()),
        e => anyhow::Error::new(e),
    };
    let bytes = match (id, all) {
        (Some(id), false) => vena_mcap::write_trial(store, id).map_err(mcap_error)?,
        _ => {
            let ids: Vec<i64> = store
                .list(&TrialFilter::default())
                .map_err(store_error)?
                .iter()
                .rev() // oldest first
                .map(|r| r.id)
                .collect();
            vena_mcap::write_trials(store, &ids).map_err(mcap_error)?
        }
    };
    match out {
        Some(path) => write_atomic(path, &bytes),
        None => {
            use std::io::Write as _;
            let mut stdout = std::io::stdout().lock();
            stdout.write_all(&bytes)?;
            stdout.flush()?;
            Ok(())
        }
    }
}

/// `trials show` as text: the row, the configuration (the rig as its TOML), the metrics and the
/// events, one per line, in the record's own names and units.
fn print_show(s: &vena_store::TrialSummary) -> anyhow::Result<()> {
    let r = &s.row;
    let status = serde_json::to_value(r.status)?;
    outln!(
        "trial {}: {}, {}, outcome {}",
        r.id,
        r.kind,
        status.as_str().unwrap_or("?"),
        r.outcome.map_or("-", TrialOutcome::as_str)
    )?;
    outln!(
        "started {}, finished {}, vena {}",
        r.started_at,
        s.finished_at.as_deref().unwrap_or("-"),
        s.software_version.as_deref().unwrap_or("-")
    )?;
    outln!(
        "profile {}; label {}; {} samples",
        shown(r.profile.as_deref().unwrap_or("-")),
        shown(r.label.as_deref().unwrap_or("-")),
        r.samples
    )?;
    let rig = vena_store::TrialConfig {
        rig: None,
        ..s.config.clone()
    };
    outln!("config:")?;
    print_fields(&serde_json::to_value(&rig)?)?;
    if let Some(rig) = &s.config.rig {
        outln!("rig:")?;
        for line in toml::to_string(rig)?.lines() {
            outln!("  {line}")?;
        }
    }
    if let Some(m) = &s.metrics {
        outln!("metrics:")?;
        print_fields(&serde_json::to_value(m)?)?;
    }
    outln!("events:")?;
    for e in &s.events {
        let mut v = serde_json::to_value(e)?;
        let kind = v["kind"].as_str().unwrap_or("?").to_owned();
        if let Some(m) = v.as_object_mut() {
            m.remove("kind");
            m.remove("t_s");
        }
        let rest: Vec<String> = v
            .as_object()
            .map(|m| m.iter().map(|(k, v)| format!("{k} {}", field(v))).collect())
            .unwrap_or_default();
        outln!("  {:>9.4} s  {kind:<9}  {}", e.t_s(), rest.join(", "))?;
    }
    Ok(())
}

/// Each field of a record's part on its own line, `  key: value` (nulls left out).
fn print_fields(v: &serde_json::Value) -> anyhow::Result<()> {
    if let Some(m) = v.as_object() {
        for (k, v) in m.iter().filter(|(_, v)| !v.is_null()) {
            outln!("  {k}: {}", field(v))?;
        }
    }
    Ok(())
}

/// A field's value as text: strings bare, an object's fields `key value`, the rest as JSON.
fn field(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => shown(s).to_string(),
        serde_json::Value::Object(m) => m
            .iter()
            .map(|(k, v)| match v {
                serde_json::Value::String(s) if k == "kind" => shown(s).to_string(),
                _ => format!("{k} {}", field(v)),
            })
            .collect::<Vec<_>>()
            .join(" "),
        other => other.to_string(),
    }
}

/// `vena trials list --json`.
#[derive(serde::Serialize)]
struct TrialList<'a> {
    trials: &'a [vena_store::TrialRow],
}
