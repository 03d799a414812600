//! The LCR meter's codec and driver: properties of the line decoder and the measurement parser
//! (no panic on any bytes, round trips, any chunking), and the driver against a scripted meter
//! on loopback: readings dated at their trigger, a bad reply refused with the line named, the
//! readings after it kept, and a silent meter a dropout past the watchdog (bounded waits).

use std::io::{BufRead, BufReader, Write};
use std::net::TcpListener;
use std::time::{Duration, Instant};

use proptest::prelude::*;
use vena_hal::confirmation::{ConfirmationError, ConfirmationSensor, ConfirmationValue};
use vena_hw::driver::{LcrMeter, LcrMeterConfig};
use vena_hw::lcr::{LcrError, LineDecoder, MAX_LINE_LEN, Measurement, MeasurementStatus};

fn status() -> impl Strategy<Value = MeasurementStatus> {
    prop_oneof![
        Just(MeasurementStatus::Normal),
        Just(MeasurementStatus::Overload),
        Just(MeasurementStatus::SourceOverload),
        Just(MeasurementStatus::AlcUnregulated),
        Just(MeasurementStatus::NoData),
    ]
}

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>().prop_filter("finite", |v| v.is_finite()),
        0.0..1e7,
    ]
}

fn measurement() -> impl Strategy<Value = Measurement> {
    (
        finite(),
        finite(),
        status(),
        proptest::option::of(any::<i32>()),
    )
        .prop_map(|(magnitude_ohm, phase_rad, status, bin)| Measurement {
            magnitude_ohm,
            phase_rad,
            status,
            bin,
        })
}

fn lines(decoder: &mut LineDecoder, chunks: &[&[u8]]) -> Vec<Result<Vec<u8>, LcrError>> {
    let mut out = Vec::new();
    for chunk in chunks {
        decoder.feed(chunk, |l| out.push(l.map(<[u8]>::to_vec)));
    }
    out
}

proptest! {
    #[test]
    fn a_measurement_reads_back_as_encoded(m in measurement()) {
        let line = m.encode();
        prop_assert!(line.ends_with('\n') && line.is_ascii());
        let back = Measurement::decode(line.trim_end().as_bytes()).unwrap();
        prop_assert_eq!(back, m);
    }

    #[test]
    fn any_line_parses_or_is_refused_naming_it(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        match Measurement::decode(&bytes) {
            Ok(m) => {
                // Whatever parses is finite and re-encodes to a line that parses the same.
                prop_assert!(m.magnitude_ohm.is_finite() && m.phase_rad.is_finite());
                let again = Measurement::decode(m.encode().trim_end().as_bytes()).unwrap();
                prop_assert_eq!(again, m);
            }
            Err(e) => prop_assert!(e.to_string().starts_with("LCR reply"), "{e}"),
        }
    }

    #[test]
    fn the_decoder_finds_the_same_lines_under_any_chunking(
        text in proptest::collection::vec(any::<u8>(), 0..2000),
        cuts in proptest::collection::vec(any::<usize>(), 0..20),
    ) {
        let whole = lines(&mut LineDecoder::new(), &[&text]);
        let mut at: Vec<usize> = cuts.iter().map(|c| c % (text.len() + 1)).collect();
        at.sort_unstable();
        let mut chunks: Vec<&[u8]> = Vec::new();
        let mut from = 0;
        for cut in at {
            chunks.push(&text[from..cut]);
            from = cut;
        }
        chunks.push(&text[from..]);
        prop_assert_eq!(lines(&mut LineDecoder::new(), &chunks), whole.clone());
        // Every line is at most the limit, and one per newline (long ones as errors).
        let newlines = text.iter().filter(|&&b| b == b'\n').count();
        let ok = whole.iter().filter(|l| l.is_ok()).count();
        prop_assert!(ok <= newlines);
        for line in whole.iter().flatten() {
            prop_assert!(line.len() <= MAX_LINE_LEN && !line.contains(&b'\n'));
        }
    }
}

/// A meter that answers `*IDN?`, then each measurement request with the next line of
/// `script`, then keeps silent (reading on) until the client leaves or 10 s pass.
fn scripted_meter(script: Vec<&'static str>) -> std::net::SocketAddr {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    std::thread::spawn(move || {
        let (stream, _) = listener.accept().unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(10)))
            .unwrap();
        let mut writer = stream.try_clone().unwrap();
        let mut replies = script.into_iter();
        for line in BufReader::new(stream).lines().take(1000) {
            let Ok(line) = line else { return };
            if line.contains("*IDN?") {
                writer.write_all(b"Scripted,E4980A,0,1\n").unwrap();
            }
            if line.contains("FETC")
                && let Some(reply) = replies.next()
            {
                writer.write_all(reply.as_bytes()).unwrap();
            }
        }
    });
    addr
}

#[test]
fn the_driver_reads_refuses_bad_replies_and_watches_for_silence() {
    let addr = scripted_meter(vec![
        "+2.66100E+03,-1.00000E-02,+0\n",
        "+9.90000E+37,+9.90000E+37,+1\n",
        "INF,0,+0\n",
        "+1.48700E+03,+0.00000E+00,+0\n",
        "+1.4E+03,+0.0E+00,+3\n",
    ]);
    let config = LcrMeterConfig {
        watchdog_s: 0.3,
        ..LcrMeterConfig::default()
    };
    let mut meter = LcrMeter::connect(addr, config).unwrap();
    assert_eq!(meter.identity(), "Scripted,E4980A,0,1");
    let clock = Instant::now();
    let mut got: Vec<Result<(f64, ConfirmationValue), String>> = Vec::new();
    let mut sent_at = Vec::new();
    // Bounded: 5 s, 5000 reads; until the silence is a dropout.
    for _ in 0..5000 {
        let now = clock.elapsed().as_secs_f64();
        let triggered = meter.counters().triggered;
        match meter.read(now) {
            Ok(Some(r)) => got.push(Ok((r.t, r.value))),
            Ok(None) => {}
            Err(ConfirmationError::Dropout { silent_s, .. }) => {
                assert!(silent_s > 0.3 && silent_s < 2.0, "{silent_s}");
                break;
            }
            Err(e) => got.push(Err(e.to_string())),
        }
        if meter.counters().triggered > triggered {
            sent_at.push(now);
        }
        assert!(
            clock.elapsed() < Duration::from_secs(5),
            "no dropout: {got:?}"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
    assert_eq!(got.len(), 5, "{got:?}");
    // Each reading is dated at the trigger it answers.
    assert_eq!(
        got[0],
        Ok((
            sent_at[0],
            ConfirmationValue::TipImpedance {
                magnitude_ohm: 2661.0,
                phase_rad: -0.01
            }
        ))
    );
    assert_eq!(got[1], Ok((sent_at[1], ConfirmationValue::OverRange)));
    assert_eq!(
        got[2],
        Err(
            "LCR meter: refused a reading: LCR reply \"INF,0,+0\": the |Z| \"INF\" is not a \
             number"
                .into()
        )
    );
    assert_eq!(
        got[3],
        Ok((
            sent_at[3],
            ConfirmationValue::TipImpedance {
                magnitude_ohm: 1487.0,
                phase_rad: 0.0
            }
        ))
    );
    let Err(e) = &got[4] else { panic!("{got:?}") };
    assert!(e.contains("SourceOverload (+3): no measurement"), "{e}");
    let c = meter.counters();
    assert_eq!((c.readings, c.refused), (3, 2));
}

#[test]
fn a_meter_that_never_answers_is_named_at_connect() {
    // Accepts, reads, never answers.
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    std::thread::spawn(move || {
        let (_stream, _) = listener.accept().unwrap();
        std::thread::sleep(Duration::from_secs(2));
    });
    let config = LcrMeterConfig {
        connect_timeout_s: 0.2,
        ..LcrMeterConfig::default()
    };
    let start = Instant::now();
    let e = LcrMeter::connect(addr, config).unwrap_err().to_string();
    assert!(start.elapsed() < Duration::from_secs(1));
    assert!(e.contains("did not answer *IDN? within 0.200 s"), "{e}");
}
