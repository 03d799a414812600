//! rig-sim's LCR meter read through vena-hw's driver while the LAS driver moves the needle: the
//! impedance follows the simulated tip (open circuit above the skin, tissue on the way in, the
//! jump to blood on entry, within the model's noise), and a meter that falls silent is a
//! dropout on the driver's own watchdog (bounded waits, loopback only).

use std::time::{Duration, Instant};

use vena_hal::confirmation::{
    ConfirmationError, ConfirmationSensor, ConfirmationValue, ConfirmationWatchdog,
};
use vena_hal::{AxisCommand, FeedAxis};
use vena_hw::driver::{LasAxis, LasAxisConfig, LcrMeter, LcrMeterConfig};
use vena_model::path::Medium;
use vena_rig::profile_rig;
use vena_rig_sim::{DeviceConfig, DeviceFaults, RigDevices};
use vena_sim::impedance::{Conductivities, ImpedanceModel};

/// The devices with the meter on a free port; the scenario's cell constant (1/m) and the
/// conductivity of each layer (S/m).
fn start(faults: DeviceFaults) -> (RigDevices, f64, Vec<f64>) {
    let (rig, setup) = profile_rig(
        "rabbit-ear",
        Some(1000.0),
        1,
        vena_control::AxisModel::default(),
    )
    .unwrap();
    let model = ImpedanceModel::default();
    let k = model.cell_constant(&setup.scenario);
    let c = Conductivities::default();
    let layers = setup
        .scenario
        .stack
        .layers
        .iter()
        .map(|l| c.of_layer(&l.name))
        .collect();
    let config = DeviceConfig {
        netft: "127.0.0.1:0".parse().unwrap(),
        http: "127.0.0.1:0".parse().unwrap(),
        impedance: Some("127.0.0.1:0".parse().unwrap()),
        // More readings per millimetre than the default 5 ms gives.
        measuring_time_s: 0.001,
        faults,
        ..DeviceConfig::default()
    };
    (RigDevices::start(rig, &config).unwrap(), k, layers)
}

/// A reading with what the tip was in just after its trigger and at the read that took it.
#[derive(Debug)]
struct Seen {
    value: ConfirmationValue,
    before: Option<Medium>,
    after: Option<Medium>,
}

#[test]
fn the_impedance_follows_the_tip_into_the_vessel() {
    let (devices, k, layers) = start(DeviceFaults::default());
    let relaxed = LasAxisConfig {
        no_reply_after: 10.0,
        no_reply_requests: 100_000,
        ..LasAxisConfig::default()
    };
    let mut axis = LasAxis::open(devices.feed_path(), relaxed).unwrap();
    // A loaded host may hold the meter's thread: the watchdog is not under test here.
    let config = LcrMeterConfig {
        watchdog_s: 5.0,
        ..LcrMeterConfig::default()
    };
    let addr = devices.impedance_addr().unwrap();
    let mut meter = LcrMeter::connect(addr, config).unwrap();
    assert!(meter.identity().starts_with("vena,rig-sim LCR meter"));
    let clock = Instant::now();
    let now = || clock.elapsed().as_secs_f64();
    let mut seen = Vec::new();
    // What the tip was in when each measurement was triggered (just after), by trigger time.
    let mut triggers: Vec<(f64, Option<Medium>)> = Vec::new();
    let mut entered_at = None;
    // Bounded: 6 s, 6000 cycles; in at 10 mm/s, then 200 ms at rest in the vessel.
    for _ in 0..6000 {
        let t = now();
        let _ = axis.read(t).unwrap();
        let triggered = meter.counters().triggered;
        let reading = meter.read(t).unwrap();
        let after = devices.truth().1;
        if meter.counters().triggered > triggered {
            triggers.push((t, after));
        }
        if let Some(r) = reading {
            let before = triggers
                .iter()
                .find(|(at, _)| *at == r.t)
                .expect("its trigger")
                .1;
            seen.push(Seen {
                value: r.value,
                before,
                after,
            });
        }
        if after == Some(Medium::Lumen) && entered_at.is_none() {
            entered_at = Some(t);
        }
        match entered_at {
            None => axis.write(t, AxisCommand::Velocity(0.01)).unwrap(),
            Some(at) if t > at + 0.2 => break,
            Some(_) => axis.write(t, AxisCommand::Stop).unwrap(),
        }
        assert!(
            clock.elapsed() < Duration::from_secs(6),
            "not in the vessel"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(entered_at.is_some(), "the tip never reached the lumen");
    let elapsed = now();
    // The model's bounds: 2% noise (5 sigma), the series resistance from 0 to
    // 150 ohm + 20 ohm/s + a random walk of 20 ohm/sqrt(s) (5 sigma).
    let noise = 0.10;
    let series_max = 150.0 + 20.0 * elapsed + 5.0 * 20.0 * elapsed.sqrt();
    let threshold = (0.68_f64 * 0.362).sqrt();
    let (mut air, mut tissue, mut blood) = (0, 0, 0);
    let mut by_medium: Vec<(Option<Medium>, f64)> = Vec::new();
    for s in seen.iter().filter(|s| s.before == s.after) {
        if let Some(ohm) = s.value.magnitude_ohm() {
            by_medium.push((s.after, ohm));
        }
        match (s.after, s.value) {
            (None, v) => {
                assert_eq!(v, ConfirmationValue::OverRange, "{s:?}");
                air += 1;
            }
            (Some(medium), ConfirmationValue::TipImpedance { magnitude_ohm, .. }) => {
                let sigma = match medium {
                    Medium::Layer(i) => layers[i],
                    Medium::VesselWall => Conductivities::default().vessel_wall_s_m,
                    Medium::Lumen => Conductivities::default().blood_s_m,
                };
                let low = k / sigma * (1.0 - noise);
                let high = (k / sigma + series_max) * (1.0 + noise);
                assert!(
                    (low..=high).contains(&magnitude_ohm),
                    "{s:?}: {magnitude_ohm} ohm outside {low}..{high}"
                );
                // The blood-or-tissue decision (vena_detect::confirmation's rule) is right.
                let says_blood = k / magnitude_ohm > threshold;
                assert_eq!(says_blood, medium == Medium::Lumen, "{s:?}");
                if medium == Medium::Lumen {
                    blood += 1;
                } else {
                    tissue += 1;
                }
            }
            (_, v) => panic!("{v:?} with the tip in tissue: {s:?}"),
        }
    }
    let last_tissue = by_medium
        .iter()
        .rev()
        .find(|(m, _)| *m != Some(Medium::Lumen));
    let first_blood = by_medium.iter().find(|(m, _)| *m == Some(Medium::Lumen));
    eprintln!(
        "{air} readings in air, {tissue} in tissue, {blood} in blood; the last in tissue \
         {last_tissue:?} ohm, the first in blood {first_blood:?} ohm"
    );
    // At some hundred readings a second (a loaded host: fewer), several in each medium.
    assert!(
        air >= 5 && tissue >= 10 && blood >= 10,
        "{air} {tissue} {blood}"
    );
    let c = meter.counters();
    assert_eq!(c.refused, 0);
    drop(axis);
    devices.shutdown();
}

#[test]
fn a_silent_meter_is_a_dropout_on_the_drivers_watchdog() {
    let (devices, _, _) = start(DeviceFaults {
        impedance_silent_after_s: Some(0.3),
        ..DeviceFaults::default()
    });
    let watchdog_s = ConfirmationWatchdog::default().timeout_s;
    let addr = devices.impedance_addr().unwrap();
    let mut meter = LcrMeter::connect(addr, LcrMeterConfig::default()).unwrap();
    let clock = Instant::now();
    let mut last_reading = None;
    let mut previous_read = 0.0;
    // Bounded: 5 s, 5000 reads.
    for _ in 0..5000 {
        let t = clock.elapsed().as_secs_f64();
        match meter.read(t) {
            Ok(Some(r)) => last_reading = Some(r.t),
            Ok(None) => {}
            Err(ConfirmationError::Dropout {
                silent_s,
                watchdog_s: w,
                ..
            }) => {
                let last = last_reading.expect("readings before the silence");
                // The meter fell silent 0.3 s after the connection; the dropout is said at
                // the first read past one watchdog after the last reading.
                assert!(last > 0.2, "{last}");
                assert_eq!(w, watchdog_s);
                assert!((silent_s - (t - last)).abs() < 1e-12, "{silent_s}");
                assert!(silent_s > watchdog_s && previous_read - last <= watchdog_s);
                devices.shutdown();
                return;
            }
            Err(e) => panic!("{e}"),
        }
        previous_read = t;
        assert!(clock.elapsed() < Duration::from_secs(5));
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("no dropout in 5 s");
}
