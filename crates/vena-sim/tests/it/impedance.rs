//! The impedance at the tip follows the medium the tip is in: open circuit in air, the
//! tissues' readings in them, blood's in the lumen, with its own noise stream.

use vena_model::path::Medium;
use vena_sim::impedance::ImpedanceModel;
use vena_sim::{InsertionOverrides, Profile, simulate};

#[test]
fn the_reading_follows_the_tips_medium_on_a_rabbit_ear_insertion() {
    let profile = Profile::load("rabbit-ear").unwrap();
    let overrides = InsertionOverrides {
        rate_hz: Some(1000.0),
        ..InsertionOverrides::default()
    };
    let setup = profile.setup(&overrides).unwrap();
    let config = setup.open_loop(&setup.scenario, 0.0, 7);
    let insertion = simulate(&setup.scenario, &config);
    let model = ImpedanceModel::default();
    let z = model.trace(&setup.scenario, &insertion.trace, 11);
    assert_eq!(z.len(), insertion.trace.len());
    let k = model.cell_constant(&setup.scenario);
    let c = model.conductivities;
    let (mut air, mut lumen, mut tissue) = (0, 0, 0);
    for (s, &z) in insertion.trace.iter().zip(&z) {
        match s.medium {
            None => {
                assert_eq!(z, model.open_circuit_ohm);
                air += 1;
            }
            Some(Medium::Lumen) => {
                // Within 5 noise sd and the drift of a second of insertion.
                let expected = k / c.blood_s_m + model.electrode_ohm;
                assert!(
                    (z - expected).abs() < 0.1 * expected + 100.0,
                    "{z} vs {expected}"
                );
                lumen += 1;
            }
            Some(m) => {
                let sigma = c.at_tip(&setup.scenario, Some(m)).unwrap();
                assert!(sigma < 0.5 * (c.blood_s_m + c.vessel_wall_s_m));
                assert!(
                    z > 1.5 * (k / c.blood_s_m + model.electrode_ohm),
                    "{m:?}: {z}"
                );
                tissue += 1;
            }
        }
    }
    assert!(air > 0 && lumen > 0 && tissue > 0, "{air} {lumen} {tissue}");
    // Its own stream: the same seed repeats, another changes only the impedance.
    assert_eq!(z, model.trace(&setup.scenario, &insertion.trace, 11));
    assert_ne!(z, model.trace(&setup.scenario, &insertion.trace, 12));
}
