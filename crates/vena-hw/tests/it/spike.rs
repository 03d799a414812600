//! Every record is checked: at 7 kHz a 1 kHz loop reads seven records a cycle, and a spike in
//! one of them that is not the newest still reaches the supervisor (the reading's batch).

use std::net::UdpSocket;
use std::time::Duration;

use vena_control::{OperatorInputs, SafetyLimits, StopReason, Supervisor};
use vena_hal::{AxisState, ForceSensor};
use vena_hw::defaults::sim_calibration;
use vena_hw::driver::NetFtSensor;
use vena_hw::netft::{RdtRecord, StatusWord, encode_datagram};

#[test]
fn a_single_record_spike_at_7_khz_is_stopped_within_one_cycle() {
    let device = UdpSocket::bind("127.0.0.1:0").unwrap();
    device
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let calibration = sim_calibration();
    let scale = calibration.scale().unwrap();
    let mut sensor = NetFtSensor::connect(device.local_addr().unwrap(), &calibration).unwrap();
    let mut buf = [0_u8; 64];
    let (_, client) = device.recv_from(&mut buf).unwrap(); // the start request
    let mut sequence = 0;
    // One 1 ms cycle of a 7 kHz stream, one record a datagram (RDT's real-time mode): 0.1 N,
    // but `spike` N in the record at `at`.
    let mut cycle = |spike: f64, at: usize| {
        for i in 0..7 {
            sequence += 1;
            let fz = if i == at { spike } else { 0.1 };
            let record = RdtRecord {
                rdt_sequence: sequence,
                ft_sequence: sequence,
                status: StatusWord(0),
                counts: [0, 0, scale.force_counts(fz), 0, 0, 0],
            };
            device.send_to(&encode_datagram(&[record]), client).unwrap();
        }
        // Loopback delivers at once; the loop reads a cycle later.
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut supervisor = Supervisor::new(SafetyLimits::for_rate(7000.0, 3.0), 0.01, 0.0);
    let axis = AxisState::default();
    let mut check = |sensor: &mut NetFtSensor| {
        let reading = sensor.read(0.0).unwrap().unwrap();
        let tripped = supervisor.check(0.0, Some(&reading), Some(&axis), OperatorInputs::default());
        (reading, tripped)
    };
    // A quiet cycle: seven records, one reading, nothing over the limit (1.5 N).
    cycle(0.1, 0);
    let (reading, tripped) = check(&mut sensor);
    assert_eq!(reading.batch.records, 6, "{reading:?}");
    assert_eq!(tripped, None);
    // The spike, 2 N in the third record of the next cycle: the newest reads 0.1 N, so a check
    // of the newest alone would let it pass; the batch stops it in this cycle.
    cycle(2.0, 2);
    let (reading, tripped) = check(&mut sensor);
    assert!((reading.axial_n() - 0.1).abs() < 1e-6, "{reading:?}");
    assert!((reading.peak_axial_n() - 2.0).abs() < 1e-6, "{reading:?}");
    assert!(
        matches!(tripped, Some(StopReason::ForceLimit { force_n }) if (force_n - 2.0).abs() < 1e-6),
        "{tripped:?}"
    );
}
