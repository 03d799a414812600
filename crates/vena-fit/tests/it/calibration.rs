//! The calibrated values in the profiles are what the fit gives: re-run it and compare.

use std::sync::atomic::{AtomicU64, Ordering};
use vena_sim::Profile;

use vena_fit::calibrate::{ParamError, fit, fit_params, fit_stages, fit_with_progress, set_param};
use vena_sim::table2::Columns;

/// Asserts the shipped profile `name` holds the values its fit gives, and that the README's
/// optimiser table has the fit's objective and evaluations.
fn assert_reproduced(name: &str, columns: Columns) {
    let shipped = Profile::load(name).unwrap();
    // The same fit, with its progress counted: one call per stage, as many as a bar's length.
    let stages = AtomicU64::new(0);
    let result = fit_with_progress(&shipped, columns, &|| {
        stages.fetch_add(1, Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(stages.into_inner(), fit_stages(columns));
    assert_eq!(result.values.len(), fit_params(columns).len());
    crate::readme::assert_readme_row(name, "nelder-mead", &result);
    let text = vena_sim::profile::BUILTIN
        .iter()
        .find(|(n, _)| *n == name)
        .unwrap()
        .1;
    let toml: toml::Table = text.parse().unwrap();
    for (key, value) in &result.values {
        let mut item = toml::Value::Table(toml.clone());
        for part in key.split('.') {
            item = match item {
                toml::Value::Table(t) => t[part].clone(),
                toml::Value::Array(a) => toml::Value::Table(
                    a.iter()
                        .find(|l| l.get("name").and_then(|n| n.as_str()) == Some(part))
                        .and_then(|l| l.as_table().cloned())
                        .unwrap(),
                ),
                other => panic!("{key}: {other:?}"),
            };
        }
        let shipped_value = item
            .as_float()
            .or(item.as_integer().map(|i| i as f64))
            .unwrap();
        let tol = 0.01 * value.abs().max(1e-3);
        assert!(
            (shipped_value - value).abs() <= tol,
            "{name}: {key} is {shipped_value} in the profile but the fit gives {value}: run `vena calibrate {name} --write profiles/{name}.toml`"
        );
    }
}

#[test]
fn paper_ansys_values_are_the_fits() {
    assert_reproduced("paper-ansys", Columns::Simulation);
}

#[test]
fn pork_phantom_values_are_the_fits() {
    assert_reproduced("pork-phantom", Columns::InVitro);
}

/// The README's CMA-ES rows (issue 21 item 7): the objective and evaluations of each profile
/// refitted with `--optimiser cma-es` (a few seconds each: vena-fit is built optimised).
#[test]
fn the_readmes_cma_es_rows_are_the_fits() {
    use vena_fit::calibrate::{Optimiser, fit_rows_with};
    for (name, columns) in [
        ("paper-ansys", Columns::Simulation),
        ("pork-phantom", Columns::InVitro),
    ] {
        let shipped = Profile::load(name).unwrap();
        let rows = vena_sim::table2::paper_rows(columns);
        let result = fit_rows_with(&shipped, columns, &rows, Optimiser::Cmaes, &|| {}).unwrap();
        crate::readme::assert_readme_row(name, "cma-es", &result);
    }
}

#[test]
fn a_fit_parameter_the_profile_does_not_have_is_an_error() {
    let mut p = Profile::load("paper-ansys").unwrap();
    let before = p.clone();
    for key in [
        "friction.kinetic_coefficent",
        "vessel.wall.toughness",
        "layers.wall.rupture_force_n", // the vessel wall is `vessel.wall`, not a layer
        "vessel.skin.rupture_force_n", // a layer is `layers.NAME`, not under the vessel
        "variability.rupture_factor.mean", // a log-normal has a median and a sigma
        "variability.bogus.sigma",
        "friction",
        "",
    ] {
        let e = set_param(&mut p, key, 0.5).unwrap_err();
        assert!(e.is_bad_input(), "{key}: {e}");
        assert!(e.to_string().contains(&format!("'{key}'")), "{key}: {e}");
    }
    let e = set_param(&mut p, "layers.dermis.winkler_kpa_per_mm", 1.0).unwrap_err();
    assert!(
        matches!(&e, ParamError::NoLayer { layer, layers, .. } if layer == "dermis" && layers == "skin, fat, muscle"),
        "{e}"
    );
    let e = set_param(&mut p, "variability.vessel_gap_mm.mean", 1.0).unwrap_err();
    assert!(matches!(e, ParamError::NoDistribution { .. }), "{e}");
    assert_eq!(p, before, "nothing was set");
    set_param(&mut p, "layers.fat.winkler_kpa_per_mm", 123.0).unwrap();
    assert_eq!(p.layers[1].tissue.winkler_kpa_per_mm, 123.0);
    set_param(&mut p, "variability.rupture_factor.sigma", 0.3).unwrap();
    assert_ne!(p, before);
}

#[test]
fn a_profile_without_a_fitted_layer_is_refused_before_the_fit() {
    let text = vena_sim::profile::BUILTIN
        .iter()
        .find(|(n, _)| *n == "paper-ansys")
        .unwrap()
        .1
        .replace("name = \"fat\"", "name = \"adipose\"");
    let profile = Profile::parse(&text, "mine.toml").unwrap();
    let e = fit(&profile, Columns::Simulation).unwrap_err();
    assert!(
        matches!(&e, ParamError::NoLayer { key, .. } if key == "layers.fat.winkler_kpa_per_mm"),
        "{e}"
    );
}
