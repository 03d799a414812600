//! The LAS driver on a line whose actuator side never reads: the controller's loop must not
//! block in a write (it could then neither stop the feed nor notice the silence).

use std::time::{Duration, Instant};

use vena_hal::{AxisCommand, AxisFault, FeedAxis};
use vena_hw::driver::{LasAxis, LasAxisConfig};

#[test]
fn a_line_nobody_reads_never_blocks_the_driver() {
    // The actuator's side of the pty is held open and never read: the line's buffer fills.
    let (_actuator, path, _held) = vena_hw::serial::open_pty().unwrap();
    let (done, finished) = std::sync::mpsc::channel();
    let driver = std::thread::spawn(move || {
        let mut axis = LasAxis::open(&path, LasAxisConfig::default()).unwrap();
        let clock = Instant::now();
        let (mut failed_writes, mut last) = (0, None);
        // 3000 cycles of a move command and a status read: 20 bytes and more each, far past a
        // pty's 4 KiB buffer.
        for k in 0..3000 {
            let now = clock.elapsed().as_secs_f64();
            let speed = if k % 2 == 0 { 0.01 } else { 0.011 };
            failed_writes += usize::from(axis.write(now, AxisCommand::Velocity(speed)).is_err());
            last = Some(axis.read(now));
            if clock.elapsed() > Duration::from_secs(20) {
                break;
            }
        }
        let last = last.map(|r| match r {
            Ok(state) => format!("{:?}", state.fault),
            Err(e) => e.to_string(),
        });
        let _ = done.send((failed_writes, last));
    });
    let (failed_writes, last) = finished
        .recv_timeout(Duration::from_secs(30))
        .expect("the driver blocked writing to a line nobody reads");
    driver.join().unwrap();
    // The writes that did not fit failed (the trial's supervisor then sees the silence).
    assert!(failed_writes > 0, "no write failed");
    // And the read says so: its status request could not be written, or no reply came.
    let last = last.unwrap();
    assert!(
        last.contains("writing a frame") || last == format!("{:?}", Some(AxisFault::NoReply)),
        "{last}"
    );
}

#[test]
fn a_line_closed_under_the_driver_is_an_error_not_a_spin() {
    let (actuator, path, held) = vena_hw::serial::open_pty().unwrap();
    let (done, finished) = std::sync::mpsc::channel();
    let driver = std::thread::spawn(move || {
        let mut axis = LasAxis::open(&path, LasAxisConfig::default()).unwrap();
        let clock = Instant::now();
        let _ = axis.read(clock.elapsed().as_secs_f64());
        // The actuator goes away: both its ends close.
        let _ = done.send(());
        std::thread::sleep(Duration::from_millis(50));
        axis.read(clock.elapsed().as_secs_f64()).map(|s| s.fault)
    });
    finished.recv_timeout(Duration::from_secs(5)).unwrap();
    drop((actuator, held));
    let deadline = Instant::now() + Duration::from_secs(10);
    while !driver.is_finished() {
        assert!(
            Instant::now() < deadline,
            "the driver spins on a closed line"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    // An error (the kernel's EIO on a pty whose other side closed, or the end of the line),
    // which the supervisor sees as the axis's fault.
    let result = driver.join().unwrap();
    assert!(result.is_err(), "{result:?}");
}
