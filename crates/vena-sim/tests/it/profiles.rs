//! Profiles: the built-ins load; bad input gets a clear error naming the field and range.

use vena_sim::profile::{BUILTIN, builtin_names};
use vena_sim::{Profile, ProfileError};

fn base() -> String {
    BUILTIN
        .iter()
        .find(|(n, _)| *n == "paper-ansys")
        .unwrap()
        .1
        .to_string()
}

/// The message and its causes, as the CLI prints them.
fn chain(e: &dyn std::error::Error) -> String {
    let mut msg = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        msg.push_str(&format!(": {c}"));
        cause = c.source();
    }
    msg
}

fn error_of(text: &str) -> String {
    match Profile::parse(text, "test.toml") {
        Ok(_) => panic!("accepted"),
        Err(e) => {
            assert!(e.is_bad_input(), "{e}");
            chain(&e)
        }
    }
}

#[test]
fn builtins_load_and_carry_their_variability() {
    for (name, _) in BUILTIN {
        let p = Profile::load(name).unwrap();
        assert_eq!(p.name, name);
        p.setup(&Default::default()).unwrap();
    }
    let rabbit = Profile::load("rabbit-ear").unwrap();
    assert!(rabbit.variability.vessel_outer_diameter_mm.is_some());
    assert!(rabbit.variability.targeting_error_mm.is_some());
}

#[test]
fn every_value_has_its_provenance() {
    for (name, text) in BUILTIN {
        for (i, line) in text.lines().enumerate() {
            let code = line.split('#').next().unwrap_or("").trim();
            let assigns = code.contains('=') && !code.starts_with('[');
            let multiline_value = code.starts_with("name") || code.starts_with("description");
            if assigns && !multiline_value {
                assert!(
                    line.contains("# ["),
                    "{name}.toml line {}: no provenance comment: {line}",
                    i + 1
                );
            }
        }
    }
}

#[test]
fn unknown_profile_lists_the_builtins() {
    let e = Profile::load("no-such-profile").unwrap_err();
    assert!(matches!(e, ProfileError::Unknown { .. }));
    assert!(e.is_bad_input());
    let source = std::error::Error::source(&e).and_then(|s| s.downcast_ref::<std::io::Error>());
    assert_eq!(
        source.map(|s| s.kind()),
        Some(std::io::ErrorKind::NotFound),
        "the cause is kept"
    );
    let msg = e.to_string();
    assert!(msg.contains(&builtin_names()), "{msg}");
    assert!(
        msg.contains("paper-ansys") && msg.contains("rabbit-ear"),
        "{msg}"
    );
}

#[test]
fn syntax_error_names_file_and_line() {
    let text = base().replacen("[friction]", "[friction", 1);
    let msg = error_of(&text);
    let line = base()
        .lines()
        .position(|l| l.starts_with("[friction]"))
        .unwrap()
        + 1;
    assert!(msg.starts_with("test.toml:"), "{msg}");
    assert!(msg.contains(&format!("line {line}")), "{msg}");
}

#[test]
fn type_error_names_the_field() {
    let text = base().replacen("pitch_deg = 30 ", "pitch_deg = \"thirty\" ", 1);
    let msg = error_of(&text);
    assert!(msg.contains("pitch_deg"), "{msg}");
    assert!(msg.contains("line"), "{msg}");
    let msg = error_of(&base().replacen("[friction]", "[friction]\nstatic_coeficient = 0.5", 1));
    assert!(msg.contains("static_coeficient"), "unknown field: {msg}");
}

#[test]
fn negative_thickness_is_refused_with_its_range() {
    let msg = error_of(&base().replacen("thickness_mm = 1.0 ", "thickness_mm = -1.0 ", 1));
    assert!(msg.contains("layers.skin.thickness_mm"), "{msg}");
    assert!(msg.contains("-1") && msg.contains("allowed"), "{msg}");
}

#[test]
fn incompressible_linear_material_is_refused() {
    let text = BUILTIN
        .iter()
        .find(|(n, _)| *n == "pork-phantom")
        .unwrap()
        .1;
    let msg = error_of(&text.replacen("poisson_ratio = 0.49", "poisson_ratio = 0.5", 1));
    assert!(msg.contains("vessel.wall.poisson_ratio"), "{msg}");
    assert!(msg.contains("0.5"), "{msg}");
}

#[test]
fn vessel_outside_the_tissue_is_refused() {
    let msg = error_of(&base().replacen("depth_mm = 3.0 ", "depth_mm = 12.0 ", 1));
    assert!(msg.contains("vessel outside the tissue"), "{msg}");
    assert!(msg.contains("vessel.depth_mm must lie in"), "{msg}");
}

#[test]
fn pitch_outside_1_89_is_refused() {
    for bad in ["0", "0.0001", "90", "-5", "120"] {
        let msg = error_of(&base().replacen("pitch_deg = 30 ", &format!("pitch_deg = {bad} "), 1));
        assert!(
            msg.contains("insertion.pitch_deg") && msg.contains("(allowed: 1..89 deg)"),
            "{bad}: {msg}"
        );
    }
}

#[test]
fn errors_name_the_key_the_user_wrote_with_its_unit() {
    for (from, to, expected) in [
        (
            "bevel_deg = ",
            "bevel_deg = 0 #",
            "needle.bevel_deg = 0 is out of range (allowed: 1..60 deg)",
        ),
        (
            "length_mm = ",
            "length_mm = 0.5 #",
            "needle.length_mm = 0.5 is out of range (allowed: 2..100 mm)",
        ),
        (
            "speed_mm_s = 10 ",
            "speed_mm_s = 0.0001 ",
            "insertion.speed_mm_s = 0.0001 is out of range (allowed: 0.1..30 mm/s)",
        ),
        (
            "speed_mm_s = 10 ",
            "speed_mm_s = 50 ",
            "insertion.speed_mm_s = 50 is out of range (allowed: 0.1..30 mm/s)",
        ),
        (
            "stribeck_speed_mm_s = ",
            "stribeck_speed_mm_s = 0 #",
            "friction.stribeck_speed_mm_s = 0",
        ),
        (
            "rate_hz = ",
            "rate_hz = 0.5 #",
            "sensor.rate_hz = 0.5 is out of range (allowed: 1..7000 Hz)",
        ),
    ] {
        let text = base().replacen(from, to, 1);
        assert_ne!(text, base(), "{from}");
        let msg = error_of(&text);
        assert!(msg.contains(expected), "{to}: {msg}");
        assert!(
            !msg.contains("bevel_angle") && !msg.contains("entry.x"),
            "{msg}"
        );
    }
}

#[test]
fn unstable_material_is_refused() {
    // Fat with C01 = -0.09: mu0 = 0.02 MPa, unstable in compression within the checked range.
    let msg = error_of(&base().replacen("c01_mpa = -0.04", "c01_mpa = -0.09", 1));
    assert!(
        msg.contains("layers.fat") && msg.contains("Drucker"),
        "{msg}"
    );
    // Widening the checked range makes Table 1's muscle unstable too.
    let msg = error_of(&base().replacen("min_stretch = 0.7", "min_stretch = 0.5", 1));
    assert!(msg.contains("Drucker"), "{msg}");
}

#[test]
fn an_endless_file_is_refused_at_the_size_limit() {
    let started = std::time::Instant::now();
    let err = Profile::load("/dev/zero").unwrap_err();
    assert!(
        matches!(err, vena_sim::ProfileError::TooLarge { max: 1_048_576, .. }),
        "{err:?}"
    );
    assert!(err.is_bad_input());
    assert_eq!(
        err.to_string(),
        "/dev/zero: larger than 1048576 bytes, not a profile"
    );
    assert!(started.elapsed().as_secs() < 5);
}
