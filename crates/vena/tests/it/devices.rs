//! Bad flags of `vena rig-sim` and of `vena run` on the devices: exit 2, a message naming the
//! flag and what it accepts, no panic, nothing written. None of these reaches a device.

use crate::support::{stderr, vena_in};

#[test]
fn bad_device_flags_exit_2_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let run = |extra: &[&'static str]| {
        let mut a = vec!["run", "--no-record", "--out", "o"];
        a.extend_from_slice(extra);
        a
    };
    let sensor = ["--sensor", "netft://127.0.0.1:9"];
    let feed = ["--feed", "las:///dev/null"];
    let with = |extra: &[&'static str]| {
        let mut a = run(&sensor);
        a.extend_from_slice(&feed);
        a.extend_from_slice(extra);
        a
    };
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["rig-sim", "--rate", "9000"], "must be 1..7000 Hz"),
        (vec!["rig-sim", "--rate", "0"], "must be 1..7000 Hz"),
        (
            vec!["rig-sim", "--loss", "150"],
            "--loss 150 is out of range",
        ),
        (
            vec!["rig-sim", "--reorder", "NaN"],
            "--reorder NaN is out of range",
        ),
        (
            vec!["rig-sim", "--duplicate", "lots"],
            "invalid value 'lots'",
        ),
        (
            vec!["rig-sim", "--stall-after-s", "inf"],
            "--stall-after-s inf",
        ),
        (
            vec!["rig-sim", "--feed-silent-after-s", "NaN"],
            "must be at least 0 s",
        ),
        (
            vec!["rig-sim", "--netft", "nowhere"],
            "--netft nowhere: not an address",
        ),
        (
            vec!["rig-sim", "--http", "127.0.0.1:99999"],
            "--http 127.0.0.1:99999: not an address",
        ),
        (vec!["rig-sim", "--profile", "nope"], "rabbit-ear"),
        (
            vec!["rig-sim", "--axial", "x"],
            "--axial x: must be +z or -z",
        ),
        (
            run(&["--sensor", "udp://127.0.0.1:9", "--feed", "las:///dev/null"]),
            "expected netft://HOST:PORT",
        ),
        (
            run(&["--sensor", "netft://127.0.0.1:9", "--feed", "ttyUSB0"]),
            "expected las:///dev/DEVICE",
        ),
        (
            run(&[
                "--sensor",
                "netft://127.0.0.1:9",
                "--feed",
                "las:///dev/null?speed=3",
            ]),
            "unknown parameter \"speed\"",
        ),
        (
            run(&[
                "--sensor",
                "netft://127.0.0.1:9",
                "--feed",
                "las:///dev/null?id=255",
            ]),
            "id=255 must be 0..254",
        ),
        (
            run(&[
                "--sensor",
                "netft://127.0.0.1:9",
                "--feed",
                "las:///dev/null?baud=fast",
            ]),
            "baud=fast must be a positive integer",
        ),
        (
            run(&[
                "--sensor",
                "netft://127.0.0.1:9",
                "--feed",
                "las:///dev/null?counts_per_mm=5000&stroke_mm=16",
            ]),
            "must fit the 16-bit position",
        ),
        (
            run(&["--sensor", "netft://nowhere", "--feed", "las:///dev/null"]),
            "not an address",
        ),
        (run(&sensor), "--feed"),
        (
            run(&[
                "--sensor",
                "netft://127.0.0.1:9?counts_per_force=1000000",
                "--feed",
                "las:///dev/null",
            ]),
            "give both counts_per_force and counts_per_torque",
        ),
        (
            run(&[
                "--sensor",
                "netft://127.0.0.1:9?counts_per_force=1e6&counts_per_torque=1e3&force_unit=furlong",
                "--feed",
                "las:///dev/null",
            ]),
            "furlong",
        ),
        (
            run(&[
                "--sensor",
                "netft://127.0.0.1:9?cpf=1",
                "--feed",
                "las:///dev/null",
            ]),
            "unknown parameter \"cpf\"",
        ),
        (
            run(&[
                "--sensor",
                "netft://127.0.0.1:9?counts_per_force=1e6&counts_per_torque=1e6",
                "--netft-http",
                "127.0.0.1:9",
                "--feed",
                "las:///dev/null",
            ]),
            "give one",
        ),
        (with(&["--seed", "3"]), "cannot be used with"),
        (with(&["--response-s", "0.1"]), "--response-s"),
        (with(&["--pitch", "45"]), "pitch"),
        (
            run(&[
                "--sensor",
                "netft://127.0.0.1:9?axial=y",
                "--feed",
                "las:///dev/null",
            ]),
            "axial=y must be +z or -z",
        ),
        (with(&["--netft-http", "nowhere"]), "--netft-http nowhere"),
        (
            run(&[
                "--sensor",
                "netft://127.0.0.1:1",
                "--feed",
                "las:///dev/nonexistent",
            ]),
            "--feed las:///dev/nonexistent: /dev/nonexistent does not exist",
        ),
    ];
    for (args, needle) in cases {
        let o = vena_in(Some(dir.path()), &args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        let said: Vec<_> = err.lines().filter(|l| l.starts_with("error:")).collect();
        assert_eq!(said.len(), 1, "{args:?}: one error: {err}");
    }
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert!(left.is_empty(), "nothing written on bad input: {left:?}");
}

#[test]
fn rig_sim_on_a_taken_port_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let taken = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let o = vena_in(
        Some(dir.path()),
        &["rig-sim", "--netft", &addr, "--http", "127.0.0.1:0"],
    );
    let err = stderr(&o);
    assert_ne!(o.status.code(), Some(0), "{err}");
    assert!(err.contains(&addr), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// `vena rig-sim --help` says that each run is a fresh subject and one client drives the feed.
#[test]
fn rig_sim_help_tells_one_subject_per_stream() {
    let o = crate::support::vena(&["rig-sim", "--help"]);
    assert!(o.status.success());
    let text = crate::support::stdout(&o).replace("\n", " ");
    let text = text.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(text.contains("begins a fresh subject"), "{text}");
    assert!(text.contains("with the needle withdrawn"), "{text}");
    assert!(text.contains("in use"), "{text}");
}

#[test]
fn rig_sim_with_a_bad_profile_says_why_and_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let text = vena_sim::profile::BUILTIN
        .iter()
        .find(|(n, _)| *n == "rabbit-ear")
        .unwrap()
        .1;
    let bevel = text
        .lines()
        .map(|l| {
            if l.starts_with("bevel_deg") {
                "bevel_deg = 0".to_owned()
            } else {
                l.to_owned()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let path = dir.path().join("bevel.toml");
    std::fs::write(&path, bevel).unwrap();
    for (args, expected) in [
        (
            vec!["rig-sim", "--profile", path.to_str().unwrap()],
            "needle.bevel_deg = 0 is out of range (allowed: 1..60 deg)",
        ),
        (
            vec!["rig-sim", "--profile", "/dev/zero"],
            "/dev/zero: larger than 1048576 bytes, not a profile",
        ),
        (
            vec!["simulate", "--profile", "/dev/zero"],
            "/dev/zero: larger than 1048576 bytes, not a profile",
        ),
    ] {
        let o = vena_in(Some(dir.path()), &args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    }
}
