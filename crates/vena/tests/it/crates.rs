//! The crates by concern (docs/DESIGN.md "Workspace"), read from the manifests: what the Python
//! wheel and vena-api link (their normal dependencies, transitively) holds no DDS, no device
//! server and no driver; bench support is a dev-dependency only.

use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};

/// The workspace's root (this crate is `crates/vena`).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Each workspace member's name and its manifest, parsed.
fn manifests() -> HashMap<String, toml_edit::DocumentMut> {
    let mut out = HashMap::new();
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(root().join("crates"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    dirs.push(root().join("python"));
    for dir in dirs {
        let Ok(text) = std::fs::read_to_string(dir.join("Cargo.toml")) else {
            continue;
        };
        let doc: toml_edit::DocumentMut = text.parse().unwrap();
        let name = doc["package"]["name"].as_str().unwrap().to_owned();
        out.insert(name, doc);
    }
    out
}

/// The names in a manifest's table `table` (`dependencies`, `dev-dependencies`).
fn deps(doc: &toml_edit::DocumentMut, table: &str) -> Vec<String> {
    doc.get(table)
        .and_then(|t| t.as_table())
        .map(|t| t.iter().map(|(k, _)| k.to_owned()).collect())
        .unwrap_or_default()
}

/// Whether `doc`'s normal dependency `dep` is optional (behind a feature).
fn optional(doc: &toml_edit::DocumentMut, dep: &str) -> bool {
    doc.get("dependencies")
        .and_then(|t| t.get(dep))
        .and_then(|d| d.get("optional"))
        .and_then(toml_edit::Item::as_bool)
        .unwrap_or(false)
}

/// Every crate `name` links, by normal dependencies, transitively (ours and third-party),
/// leaving out optional ones: the features that turn them on are checked apart
/// ([`the_api_and_the_wheel_link_no_dds_and_no_device_server`]).
fn closure(all: &HashMap<String, toml_edit::DocumentMut>, name: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut todo = vec![name.to_owned()];
    while let Some(n) = todo.pop() {
        let Some(doc) = all.get(&n) else { continue };
        for d in deps(doc, "dependencies") {
            if optional(doc, &d) {
                continue;
            }
            if seen.insert(d.clone()) {
                todo.push(d);
            }
        }
    }
    seen
}

#[test]
fn the_api_and_the_wheel_link_no_dds_and_no_device_server() {
    let all = manifests();
    assert!(all.contains_key("vena-rig-sim") && all.contains_key("vena-api"));
    for front in ["vena-api", "vena-python", "vena-lab"] {
        let linked = closure(&all, front);
        assert!(linked.contains("vena-rig"), "{front}: {linked:?}");
        for banned in [
            "rustdds",
            "vena-ros2",
            "vena-rig-sim",
            "vena-hw",
            "vena-bench",
        ] {
            assert!(
                !linked.contains(banned),
                "{front} links {banned}: {linked:?}"
            );
        }
    }
    // vena-runtime's drivers are behind its `devices` feature: off in the workspace's entry,
    // and never asked for by the API or the wheel (which run trials through its session).
    let root_doc: toml_edit::DocumentMut = std::fs::read_to_string(root().join("Cargo.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let entry = &root_doc["workspace"]["dependencies"]["vena-runtime"];
    assert_eq!(entry["default-features"].as_bool(), Some(false), "{entry}");
    assert!(optional(&all["vena-runtime"], "vena-hw"));
    for front in ["vena-api", "vena-python", "vena-lab"] {
        let features = all[front]
            .get("dependencies")
            .and_then(|t| t.get("vena-runtime"))
            .and_then(|d| d.get("features"));
        assert!(
            features.is_none(),
            "{front} turns on vena-runtime's {features:?}"
        );
    }
    // The in-process rig links no network, pty or DDS code, and the optimisers are not the
    // simulator's.
    let rig = closure(&all, "vena-rig");
    assert!(
        !rig.contains("rustix") && !rig.contains("vena-hw"),
        "{rig:?}"
    );
    assert!(!closure(&all, "vena-sim").contains("vena-fit"));
}

#[test]
fn bench_support_is_a_dev_dependency_only() {
    let all = manifests();
    for (name, doc) in &all {
        assert!(
            !deps(doc, "dependencies").contains(&"vena-bench".to_owned()),
            "{name} links vena-bench"
        );
    }
    let bench = &all["vena-bench"];
    assert_eq!(bench["package"]["publish"].as_bool(), Some(false));
    for user in ["vena-control", "vena-runtime", "vena-ros2"] {
        assert!(deps(&all[user], "dev-dependencies").contains(&"vena-bench".to_owned()));
    }
}
