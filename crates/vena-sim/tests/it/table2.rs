//! The paper's Table 2 reproduced within the tolerances, and its trends.

use vena_sim::Profile;
use vena_sim::table2::{Columns, Factor, PaperRow, VenaRow, paper_rows, run_table};
use vena_sim::{FeedProfile, InsertionConfig, SensorModel, simulate};

fn rows(profile: &str, columns: Columns) -> Vec<(PaperRow, VenaRow)> {
    run_table(&Profile::load(profile).unwrap(), columns).unwrap()
}

fn series(rows: &[(PaperRow, VenaRow)], factor: Factor) -> Vec<VenaRow> {
    let mut v: Vec<VenaRow> = rows
        .iter()
        .filter(|r| r.1.factor == factor)
        .map(|r| r.1)
        .collect();
    v.sort_by(|a, b| a.value.total_cmp(&b.value));
    v
}

#[test]
fn the_reference_numbers_are_the_papers() {
    let sim = paper_rows(Columns::Simulation);
    assert_eq!(sim.len(), 12);
    assert_eq!((sim[0].peak_force_n, sim[0].drop_pct), (0.490, 42.70));
    assert_eq!(paper_rows(Columns::InVitro).len(), 7);
}

#[test]
fn paper_ansys_reproduces_every_simulation_row() {
    for (p, v) in rows("paper-ansys", Columns::Simulation) {
        let what = format!("{:?} {}", p.factor, p.value);
        let peak_err = (v.peak_force_n / p.peak_force_n - 1.0).abs();
        assert!(
            peak_err <= 0.10,
            "{what}: peak {} vs {}",
            v.peak_force_n,
            p.peak_force_n
        );
        assert!(
            (v.drop_pct - p.drop_pct).abs() <= 5.0,
            "{what}: drop {} vs {}",
            v.drop_pct,
            p.drop_pct
        );
        let d = p.vessel_deformation_mm.unwrap();
        assert!(
            (v.vessel_deformation_mm / d - 1.0).abs() <= 0.15,
            "{what}: deformation {} vs {d}",
            v.vessel_deformation_mm
        );
    }
}

#[test]
fn paper_ansys_trends_are_exact() {
    let r = rows("paper-ansys", Columns::Simulation);
    let strictly = |v: &[VenaRow], f: fn(&VenaRow) -> f64, falling: bool| {
        v.windows(2).all(|w| {
            if falling {
                f(&w[1]) < f(&w[0])
            } else {
                f(&w[1]) > f(&w[0])
            }
        })
    };
    let pitch = series(&r, Factor::Pitch);
    let speed = series(&r, Factor::Speed);
    let roll = series(&r, Factor::Roll);
    assert!(
        strictly(&pitch, |r| r.peak_force_n, true),
        "peak falls with pitch: {pitch:?}"
    );
    assert!(
        strictly(&speed, |r| r.peak_force_n, true),
        "peak falls with speed: {speed:?}"
    );
    assert!(
        strictly(&roll, |r| r.drop_pct, true),
        "drop falls from roll 0 to 180: {roll:?}"
    );
    assert!(
        strictly(&pitch, |r| r.vessel_deformation_mm, false),
        "deformation grows with pitch"
    );
    assert!(
        strictly(&roll, |r| r.vessel_deformation_mm, false),
        "deformation grows with roll"
    );
}

#[test]
fn pork_phantom_reproduces_the_in_vitro_rows() {
    for (p, v) in rows("pork-phantom", Columns::InVitro) {
        let what = format!("{:?} {}", p.factor, p.value);
        assert!(
            (v.peak_force_n / p.peak_force_n - 1.0).abs() <= 0.10,
            "{what}: peak {}",
            v.peak_force_n
        );
        assert!(
            (v.drop_pct - p.drop_pct).abs() <= 8.0,
            "{what}: drop {}",
            v.drop_pct
        );
    }
}

/// The ruptures after which the noise-free force drops by more than `min_drop` within 20 um
/// of feed: the peaks a force curve shows. (surface, force at the peak)
fn peaks(profile: &str, min_drop: f64) -> Vec<(String, f64)> {
    let p = Profile::load(profile).unwrap();
    let setup = p.setup(&Default::default()).unwrap();
    let sc = &setup.scenario;
    let config = InsertionConfig {
        feed: FeedProfile::constant(
            -setup.approach,
            sc.vessel_centre_distance().min(18e-3),
            setup.speed,
        ),
        sensor: SensorModel::ideal(7000.0),
        seed: 1,
    };
    let ins = simulate(sc, &config);
    ins.truth
        .ruptures
        .iter()
        .filter(|r| {
            let at = r.feed_mm * 1e-3 + 20e-6;
            let after = ins
                .trace
                .iter()
                .find(|s| s.feed >= at)
                .map_or(r.force_n, |s| s.true_axial);
            after < (1.0 - min_drop) * r.force_n
        })
        .map(|r| (r.surface_name.clone(), r.force_n))
        .collect()
}

#[test]
fn paper_ansys_trace_shows_the_three_peaks_of_fig_10a() {
    let found = peaks("paper-ansys", 0.05);
    let layers: Vec<&str> = found.iter().map(|p| p.0.as_str()).collect();
    assert_eq!(layers, vec!["skin", "fat", "vessel"], "{found:?}");
    assert!(
        found[2].1 > found[1].1 && found[1].1 > found[0].1,
        "{found:?}"
    );
}

#[test]
fn pork_phantom_shows_one_dominant_peak() {
    let found = peaks("pork-phantom", 0.05);
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(found[0].0, "vessel", "{found:?}");
}

/// The sampled metrics converge on the exact ones as the rate rises, and at 20 Hz a rupture that
/// loads within one sample shows a smaller peak than the exact one.
#[test]
fn sampled_metrics_approach_the_exact_ones() {
    use vena_sim::table2::row_overrides;
    use vena_sim::{entry_metrics, sampled_entry_metrics};
    let profile = Profile::load("paper-ansys").unwrap();
    let setup = profile.setup(&row_overrides(Factor::Pitch, 30.0)).unwrap();
    let (sc, v) = (&setup.scenario, setup.speed);
    let exact = entry_metrics(sc, v).unwrap();
    let fine = sampled_entry_metrics(sc, v, 7000.0).unwrap();
    assert!(
        (fine.peak_force_n - exact.peak_force_n).abs() < 0.01 * exact.peak_force_n,
        "{fine:?} vs {exact:?}"
    );
    assert!(
        (fine.drop_pct - exact.drop_pct).abs() < 2.0,
        "{fine:?} vs {exact:?}"
    );
    assert_eq!(fine.vessel_deformation_mm, exact.vessel_deformation_mm);
    let coarse = sampled_entry_metrics(sc, v, 20.0).unwrap();
    assert!(
        coarse.peak_force_n < exact.peak_force_n,
        "{coarse:?} vs {exact:?}"
    );
}
