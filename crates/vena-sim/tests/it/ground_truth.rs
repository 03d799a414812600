//! Ground truth decides by the typed surface, never by a layer's user-chosen name.

use vena_sim::profile::BUILTIN;
use vena_sim::{
    InsertionOverrides, InsertionSummary, Profile, SimOutcome, entry_metrics, simulate,
};

fn paper_ansys() -> &'static str {
    BUILTIN.iter().find(|(n, _)| *n == "paper-ansys").unwrap().1
}

/// (peak force, drop) from `entry_metrics` and from the summary of a sampled insertion, as bits.
fn peak_and_drop(text: &str) -> [u64; 4] {
    let profile = Profile::parse(text, "test.toml").unwrap();
    let setup = profile.setup(&InsertionOverrides::default()).unwrap();
    let exact = entry_metrics(&setup.scenario, setup.speed).expect("the vessel is entered");
    let config = setup.open_loop(&setup.scenario, setup.past_centre, 1);
    let insertion = simulate(&setup.scenario, &config);
    let summary = InsertionSummary::of(&setup.scenario, &insertion);
    [
        exact.peak_force_n.to_bits(),
        exact.drop_pct.to_bits(),
        summary.peak_force_n.to_bits(),
        summary.drop_pct.to_bits(),
    ]
}

#[test]
fn a_fat_layer_named_vessel_changes_nothing() {
    let text = paper_ansys();
    let renamed = text.replace("name = \"fat\"", "name = \"vessel\"");
    assert_ne!(renamed, text, "the fat layer is there to rename");
    assert_eq!(peak_and_drop(&renamed), peak_and_drop(text));
}

#[test]
fn a_fat_layer_named_back_wall_is_no_back_wall_puncture() {
    let text = paper_ansys();
    let renamed = text
        .replace("name = \"fat\"", "name = \"back_wall\"")
        .replace("name = \"muscle\"", "name = \"lumen\"");
    let profile = Profile::parse(&renamed, "test.toml").unwrap();
    let setup = profile.setup(&InsertionOverrides::default()).unwrap();
    let config = setup.open_loop(&setup.scenario, setup.past_centre, 1);
    let truth = simulate(&setup.scenario, &config).truth;
    assert!(!truth.back_wall_punctured(), "{truth:?}");
    assert_eq!(SimOutcome::of(&truth), SimOutcome::Lumen);
    assert_eq!(peak_and_drop(&renamed), peak_and_drop(text));
}
