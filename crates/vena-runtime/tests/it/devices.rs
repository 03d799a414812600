//! A trial on the devices (`vena rig-sim`'s, in this process, on 127.0.0.1 and a pty) as the
//! front-ends run it: nothing in the control loop makes an HTTP request; the simulator's ground
//! truth at rest is asked for once, after the trial.

use vena_control::{
    Clock, Devices, FeedAxis, ForceSensor, MonotonicClock, Observers, Outcome, RigConfig,
    StopSignal, TrialSettings, run_trial,
};
use vena_rig::profile_rig;
use vena_rig_sim::{DeviceConfig, RigDevices};
use vena_runtime::Wiring;
use vena_runtime::devices::las_margins;
use vena_runtime::hw::{Hw, HwRun, outcome};
use vena_sim::{InsertionOverrides, Profile};

/// The devices, noting at each cycle how many connections the simulator's web server has had.
struct Counting<'a> {
    hw: &'a mut Hw,
    server: &'a RigDevices,
    per_cycle: Vec<u64>,
}

impl Devices for Counting<'_> {
    fn sensor(&mut self) -> &mut dyn ForceSensor {
        self.hw.sensor()
    }

    fn feed(&mut self) -> &mut dyn FeedAxis {
        self.hw.feed()
    }

    fn wait(&mut self, clock: &mut dyn Clock, deadline: f64) {
        self.per_cycle.push(self.server.http_connections());
        self.hw.wait(clock, deadline);
    }
}

#[test]
fn the_loop_makes_no_http_request_and_the_truth_comes_after_the_trial() {
    let (rig, _) = profile_rig(
        "rabbit-ear",
        Some(1000.0),
        0,
        vena_control::AxisModel::default(),
    )
    .unwrap();
    let local = "127.0.0.1:0".parse().unwrap();
    let server = RigDevices::start(
        rig,
        &DeviceConfig {
            netft: local,
            http: local,
            rate_hz: 1000.0,
            ..DeviceConfig::default()
        },
    )
    .unwrap();
    let http = server.http_addr().to_string();
    let wiring = Wiring::parse(
        &format!("netft://{}", server.netft_addr()),
        &format!("las://{}", server.feed_path()),
        Some(&http),
    )
    .unwrap();
    // The calibration page was read: one connection, before any trial.
    let before = server.http_connections();
    assert!(before >= 1, "the calibration was not read over HTTP");
    let profile = Profile::load("rabbit-ear").unwrap();
    let setup = profile.setup(&InsertionOverrides::default()).unwrap();
    let rig = RigConfig::default();
    let margins = las_margins(&rig, &wiring.feed_config);
    let run = HwRun::prepare(
        &profile.name,
        &setup,
        TrialSettings::default(),
        &rig,
        &margins,
    )
    .unwrap();
    let mut hw = wiring.open().unwrap();
    let mut devices = Counting {
        hw: &mut hw,
        server: &server,
        per_cycle: Vec::with_capacity(100_000),
    };
    let result = run_trial(
        &mut devices,
        &mut MonotonicClock::new(),
        &run.config,
        &mut Observers::new(),
        &StopSignal::new(),
    )
    .unwrap();
    let per_cycle = std::mem::take(&mut devices.per_cycle);
    assert!(
        result.log.rest.is_some(),
        "the needle never came to rest: {:?}",
        result.log.stop_reason
    );
    assert!(per_cycle.len() > 100, "{} cycles", per_cycle.len());
    // Not one connection to the web server from the first cycle to the last.
    assert!(
        per_cycle.iter().all(|&n| n == before),
        "HTTP connections during the loop: {before} before it, then {:?}",
        per_cycle
            .iter()
            .filter(|&&n| n != before)
            .take(3)
            .collect::<Vec<_>>()
    );
    // After the trial the truth is asked for once: the needle rested in the lumen.
    let truth = hw
        .truth_after_trial()
        .expect("rig-sim tells its ground truth");
    assert_eq!(server.http_connections(), before + 1);
    assert_eq!(truth.medium, "lumen", "{truth:?}");
    assert_eq!(
        outcome(&result.log, result.phase, Some(&truth)),
        Outcome::Success
    );
}
