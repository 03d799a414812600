//! Net F/T: hand-worked bytes of each message, conversions, errors, the sequence tracker.

use vena_hw::netft::{
    Calibration, CalibrationError, CountLimits, ForceUnit, NetFtXmlError, RdtCommand, RdtError,
    RdtRecord, RdtRequest, SequenceClass, SequenceTracker, StatusBit, StatusWord, TorqueUnit,
    decode_datagram, encode_datagram,
};

fn records_of(datagram: &[u8]) -> Result<Vec<RdtRecord>, RdtError> {
    decode_datagram(datagram).map(Iterator::collect)
}

fn calibration(cpf: f64, cpt: f64, force: &str, torque: &str) -> Calibration {
    Calibration {
        counts_per_force: cpf,
        counts_per_torque: cpt,
        force_unit: force.parse().unwrap(),
        torque_unit: torque.parse().unwrap(),
    }
}

#[test]
fn requests_by_hand() {
    let cases = [
        (
            RdtRequest::start_real_time(),
            [0x12, 0x34, 0x00, 0x02, 0, 0, 0, 0],
        ),
        (RdtRequest::stop(), [0x12, 0x34, 0x00, 0x00, 0, 0, 0, 0]),
        (RdtRequest::set_bias(), [0x12, 0x34, 0x00, 0x42, 0, 0, 0, 0]),
        (
            RdtRequest {
                command: RdtCommand::StartBuffered,
                sample_count: 0x0102_0304,
            },
            [0x12, 0x34, 0x00, 0x03, 0x01, 0x02, 0x03, 0x04],
        ),
    ];
    for (request, bytes) in cases {
        assert_eq!(request.encode(), bytes);
        assert_eq!(RdtRequest::decode(&bytes), Ok(request));
    }
}

#[test]
fn request_errors() {
    assert_eq!(
        RdtRequest::decode(&[]),
        Err(RdtError::RequestLength { len: 0 })
    );
    assert_eq!(
        RdtRequest::decode(&[0x12, 0x34, 0, 2, 0, 0, 0]),
        Err(RdtError::RequestLength { len: 7 })
    );
    assert_eq!(
        RdtRequest::decode(&[0x12, 0x34, 0, 2, 0, 0, 0, 0, 0]),
        Err(RdtError::RequestLength { len: 9 })
    );
    assert_eq!(
        RdtRequest::decode(&[0x34, 0x12, 0, 2, 0, 0, 0, 0]),
        Err(RdtError::RequestHeader { found: 0x3412 })
    );
    assert_eq!(
        RdtRequest::decode(&[0x12, 0x34, 0, 1, 0, 0, 0, 0]),
        Err(RdtError::UnknownCommand { code: 0x0001 })
    );
    let message = RdtError::RequestHeader { found: 0x3412 }.to_string();
    assert_eq!(message, "RDT request header is 0x3412, expected 0x1234");
}

#[test]
fn record_by_hand() {
    let record = RdtRecord {
        rdt_sequence: 0x0102_0304,
        ft_sequence: 0x0A0B_0C0D,
        status: StatusWord(0x8002_0000),
        counts: [1, -1, 1_000_000, i32::MIN, i32::MAX, 0],
    };
    #[rustfmt::skip]
    let bytes = [
        0x01, 0x02, 0x03, 0x04,
        0x0A, 0x0B, 0x0C, 0x0D,
        0x80, 0x02, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x01,
        0xFF, 0xFF, 0xFF, 0xFF,
        0x00, 0x0F, 0x42, 0x40,
        0x80, 0x00, 0x00, 0x00,
        0x7F, 0xFF, 0xFF, 0xFF,
        0x00, 0x00, 0x00, 0x00,
    ];
    assert_eq!(record.encode(), bytes);
    assert_eq!(RdtRecord::decode(&bytes), record);
    assert_eq!(records_of(&bytes), Ok(vec![record]));

    // Buffered streaming: three records back to back.
    let records: Vec<RdtRecord> = (0..3)
        .map(|k| RdtRecord {
            rdt_sequence: k,
            ft_sequence: 10 * k,
            ..record
        })
        .collect();
    let datagram = encode_datagram(&records);
    assert_eq!(datagram.len(), 108);
    assert_eq!(&datagram[36..40], &[0, 0, 0, 1]);
    assert_eq!(records_of(&datagram), Ok(records));
    // Decoded lazily, from either end.
    let decoded = decode_datagram(&datagram).unwrap();
    assert_eq!(decoded.len(), 3);
    assert_eq!(
        decoded.rev().map(|r| r.rdt_sequence).collect::<Vec<_>>(),
        [2, 1, 0]
    );
}

#[test]
fn datagram_lengths_refused() {
    for len in [0, 1, 8, 35, 37, 71, 73] {
        let bytes = vec![0; len];
        assert_eq!(records_of(&bytes), Err(RdtError::DatagramLength { len }));
    }
    assert_eq!(
        RdtError::DatagramLength { len: 35 }.to_string(),
        "RDT datagram is 35 bytes long, not a positive multiple of 36"
    );
}

#[test]
fn counts_to_si() {
    let record = RdtRecord {
        rdt_sequence: 1,
        ft_sequence: 1,
        status: StatusWord(0),
        counts: [2_000_000, -1_000_000, 0, 1_000_000, 0, -2_000],
    };
    let wrench = record
        .wrench(&calibration(1e6, 1e6, "lbf", "lbf-in"))
        .unwrap();
    assert!((wrench.force[0] - 8.896_443_230_521).abs() < 1e-12);
    assert!((wrench.force[1] + 4.448_221_615_260_5).abs() < 1e-12);
    assert_eq!(wrench.force[2], 0.0);
    assert!((wrench.torque[0] - 0.112_984_829_027_616_7).abs() < 1e-15);
    assert!((wrench.torque[2] + 0.002 * 0.112_984_829_027_616_7).abs() < 1e-15);

    let si = record.wrench(&calibration(1e6, 1e3, "N", "N-mm")).unwrap();
    assert_eq!(si.force, [2.0, -1.0, 0.0]);
    assert_eq!(si.torque, [1.0, 0.0, -0.002]);

    let kgf = calibration(1e6, 1e6, "kgf", "kgf-cm").scale().unwrap();
    assert_eq!(kgf.force_n(1_000_000), 9.806_65);
    assert!((kgf.torque_nm(1_000_000) - 0.098_066_5).abs() < 1e-15);
    let klbf = calibration(1e6, 1e6, "klbf", "lbf-ft").scale().unwrap();
    assert!((klbf.force_n(1_000_000) - 4_448.221_615_260_5).abs() < 1e-9);
    assert!((klbf.torque_nm(1_000_000) - 1.355_817_948_331_400_4).abs() < 1e-12);
}

#[test]
fn unit_spellings() {
    for (text, unit) in [
        ("N", ForceUnit::Newton),
        (" n ", ForceUnit::Newton),
        ("kN", ForceUnit::Kilonewton),
        ("LBF", ForceUnit::PoundForce),
        ("klbf", ForceUnit::KilopoundForce),
        ("kgf", ForceUnit::KilogramForce),
        ("g", ForceUnit::GramForce),
    ] {
        assert_eq!(ForceUnit::parse(text), Ok(unit), "{text}");
    }
    for (text, unit) in [
        ("N-m", TorqueUnit::NewtonMetre),
        ("Nm", TorqueUnit::NewtonMetre),
        ("N·m", TorqueUnit::NewtonMetre),
        ("Nmm", TorqueUnit::NewtonMillimetre),
        ("N-mm", TorqueUnit::NewtonMillimetre),
        ("lbf-in", TorqueUnit::PoundForceInch),
        ("in-lbf", TorqueUnit::PoundForceInch),
        ("lbf-ft", TorqueUnit::PoundForceFoot),
        ("kgf-cm", TorqueUnit::KilogramForceCentimetre),
        ("kN-m", TorqueUnit::KilonewtonMetre),
    ] {
        assert_eq!(TorqueUnit::parse(text), Ok(unit), "{text}");
    }
    for unit in ForceUnit::ALL {
        assert_eq!(ForceUnit::parse(unit.symbol()), Ok(unit));
    }
    for unit in TorqueUnit::ALL {
        assert_eq!(TorqueUnit::parse(&unit.to_string()), Ok(unit));
    }
}

#[test]
fn calibration_errors() {
    // A unit is a type: an unknown one is refused where the text is read.
    assert_eq!(
        "furlong".parse::<ForceUnit>(),
        Err(CalibrationError::UnknownForceUnit("furlong".to_owned()))
    );
    assert_eq!(
        "N".parse::<TorqueUnit>(),
        Err(CalibrationError::UnknownTorqueUnit("N".to_owned()))
    );
    assert_eq!(
        "N-m".parse::<ForceUnit>(),
        Err(CalibrationError::UnknownForceUnit("N-m".to_owned()))
    );
    assert_eq!(
        CalibrationError::UnknownTorqueUnit("J".to_owned()).to_string(),
        "unknown torque unit \"J\" (known: N-m, N-mm, kN-m, lbf-in, lbf-ft, kgf-cm)"
    );
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let error = calibration(bad, 1e6, "N", "N-m").scale().unwrap_err();
        assert!(matches!(
            error,
            CalibrationError::CountsPerUnit {
                quantity: "force",
                ..
            }
        ));
        let error = calibration(1e6, bad, "N", "N-m").scale().unwrap_err();
        assert!(matches!(
            error,
            CalibrationError::CountsPerUnit {
                quantity: "torque",
                ..
            }
        ));
    }
    let record = RdtRecord {
        rdt_sequence: 0,
        ft_sequence: 0,
        status: StatusWord(0),
        counts: [0; 6],
    };
    assert!(record.wrench(&calibration(0.0, 1e6, "N", "N-m")).is_err());
    // Untrusted text is clipped in the message.
    let long = "x".repeat(1000);
    let CalibrationError::UnknownForceUnit(kept) = ForceUnit::parse(&long).unwrap_err() else {
        panic!("wrong error")
    };
    assert_eq!(kept.len(), 64);
}

/// Shaped like the device's page (several dozen elements, only four of them read).
const DEVICE_PAGE: &str = r#"<?xml version="1.0"?><netft>
<runstat>0x00000000</runstat><runrate>7000</runrate>
<cfgnam>vena</cfgnam><cfgcalsel>0</cfgcalsel><cfgcalsn>FT00000</cfgcalsn>
<scfgfu>N</scfgfu><scfgtu>Nm</scfgtu>
<cfgtfx>0;0;0;0;0;0</cfgtfx><scfgtdu>mm</scfgtdu><scfgtau>degrees</scfgtau>
<cfgcpfx>1</cfgcpfx>
<cfgcpf>1000000</cfgcpf><cfgcpt>1000000</cfgcpt>
<cfgmr>145;145;400;5;5;5</cfgmr>
<comrdte>1</comrdte><comrdtrate>1000</comrdtrate>
</netft>"#;

#[test]
fn calibration_page() {
    let calibration = Calibration::from_netft_xml(DEVICE_PAGE).unwrap();
    assert_eq!(calibration.counts_per_force, 1e6);
    assert_eq!(calibration.counts_per_torque, 1e6);
    assert_eq!(calibration.force_unit, ForceUnit::Newton);
    // The device spells it `Nm`; the fakes `N-m`.
    assert_eq!(calibration.torque_unit, TorqueUnit::NewtonMetre);

    let tolerant = "<NETFT><CfgCpf attr='1'> 250 </CfgCpf>\n<cfgcpt>2.5e3</cfgcpt>\
                    <scfgfu>lbf</scfgfu><scfgtu>lbf&#45;in</scfgtu></NETFT>";
    let calibration = Calibration::from_netft_xml(tolerant).unwrap();
    assert_eq!(calibration.counts_per_force, 250.0);
    assert_eq!(calibration.counts_per_torque, 2500.0);
    assert_eq!(calibration.force_unit, ForceUnit::PoundForce);
    assert_eq!(calibration.torque_unit, TorqueUnit::PoundForceInch);

    let served = calibration.to_netft_xml();
    assert!(served.contains("<cfgcpf>250</cfgcpf>"));
    assert_eq!(Calibration::from_netft_xml(&served), Ok(calibration));
}

#[test]
fn calibration_page_errors() {
    let without = |element: &str| {
        let open = format!("<{element}>");
        let close = format!("</{element}>");
        let start = DEVICE_PAGE.find(&open).unwrap();
        let end = DEVICE_PAGE[start..].find(&close).unwrap() + start + close.len();
        format!("{}{}", &DEVICE_PAGE[..start], &DEVICE_PAGE[end..])
    };
    for element in ["cfgcpf", "cfgcpt", "scfgfu", "scfgtu"] {
        let page = without(element);
        let error = Calibration::from_netft_xml(&page).unwrap_err();
        assert!(
            matches!(&error, NetFtXmlError::Missing { element: e } if *e == element),
            "{element}: {error}"
        );
        assert_eq!(
            error.to_string(),
            format!("netftapi2.xml: element <{element}> is missing")
        );
    }
    let replace = |from: &str, to: &str| DEVICE_PAGE.replace(from, to);
    assert_eq!(
        Calibration::from_netft_xml(&replace("<cfgcpf>1000000", "<cfgcpf>lots")),
        Err(NetFtXmlError::NotANumber {
            element: "cfgcpf",
            text: "lots".to_owned()
        })
    );
    assert_eq!(
        Calibration::from_netft_xml(&replace("<cfgcpt>1000000", "<cfgcpt>")),
        Err(NetFtXmlError::NotANumber {
            element: "cfgcpt",
            text: String::new()
        })
    );
    assert!(matches!(
        Calibration::from_netft_xml(&replace("<cfgcpt>1000000", "<cfgcpt>-3")),
        Err(NetFtXmlError::Invalid {
            element: "cfgcpt",
            reason: CalibrationError::CountsPerUnit { .. }
        })
    ));
    assert!(matches!(
        Calibration::from_netft_xml(&replace("<cfgcpf>1000000", "<cfgcpf>NaN")),
        Err(NetFtXmlError::Invalid {
            element: "cfgcpf",
            ..
        })
    ));
    assert!(matches!(
        Calibration::from_netft_xml(&replace("<scfgfu>N", "<scfgfu>stone")),
        Err(NetFtXmlError::Invalid {
            element: "scfgfu",
            reason: CalibrationError::UnknownForceUnit(_)
        })
    ));
    assert!(matches!(
        Calibration::from_netft_xml(&replace("<scfgtu>Nm", "<scfgtu>J")),
        Err(NetFtXmlError::Invalid {
            element: "scfgtu",
            reason: CalibrationError::UnknownTorqueUnit(_)
        })
    ));
    // A page that is not well-formed XML says where it breaks.
    for (page, line, column) in [
        // Faults of the whole document are placed at its start.
        ("<netft><cfgcpf>1000000", 1, 1),
        ("", 1, 1),
        ("<netft>\n<cfgcpf>1000000</cfgcpt></netft>", 2, 16),
        ("<netft><scfgfu>N & m</scfgfu></netft>", 1, 18),
        ("<netft><scfgfu>&bogus;</scfgfu></netft>", 1, 16),
        ("<!DOCTYPE netft [<!ENTITY u \"N\">]><netft/>", 1, 1),
    ] {
        let error = Calibration::from_netft_xml(page).unwrap_err();
        let NetFtXmlError::Malformed {
            line: l, column: c, ..
        } = error
        else {
            panic!("{page:?}: {error}")
        };
        assert_eq!((l, c), (line, column), "{page:?}: {error}");
        assert!(
            error
                .to_string()
                .starts_with("netftapi2.xml is not well-formed XML: "),
            "{error}"
        );
    }
}

#[test]
fn status_word() {
    let healthy = StatusWord(0);
    assert!(!healthy.is_error());
    assert_eq!(healthy.to_string(), "healthy");
    let saturated = StatusWord(0x8002_0000);
    assert!(saturated.is_error());
    assert!(saturated.is_saturated());
    assert!(!saturated.is_monitor_latched());
    assert_eq!(
        saturated.bits().collect::<Vec<_>>(),
        [StatusBit::Error, StatusBit::Saturation]
    );
    assert_eq!(
        saturated.to_string(),
        "0x80020000 (error summary, transducer saturation or A/D error)"
    );
    assert_eq!(
        StatusWord(0x8001_8001).to_string(),
        "0x80018001 (error summary, monitor condition latched, undocumented bits 0x8001)"
    );
    let masks: u32 = StatusBit::ALL.iter().map(|bit| bit.mask()).sum();
    assert_eq!(masks | StatusWord::UNDOCUMENTED, u32::MAX);
    assert_eq!(masks & StatusWord::UNDOCUMENTED, 0);
}

#[test]
fn saturation() {
    let scale = calibration(1e6, 1e6, "N", "N-m").scale().unwrap();
    let limits = CountLimits::from_rated_range(&scale, [145.0, 145.0, 400.0], [5.0; 3], 0.9);
    assert_eq!(
        limits.0,
        [
            130_500_000,
            130_500_000,
            360_000_000,
            4_500_000,
            4_500_000,
            4_500_000
        ]
    );
    let record = RdtRecord {
        rdt_sequence: 0,
        ft_sequence: 0,
        status: StatusWord(0),
        counts: [0, -130_500_000, 359_999_999, 0, 0, i32::MIN],
    };
    let saturation = record.saturation(&limits);
    assert_eq!(saturation.axes, [false, true, false, false, false, true]);
    assert!(!saturation.status_flag);
    assert!(saturation.any());
    let flagged = RdtRecord {
        counts: [0; 6],
        status: StatusWord(1 << 17),
        ..record
    };
    assert!(flagged.saturation(&limits).any());
    assert!(
        !RdtRecord {
            counts: [0; 6],
            ..record
        }
        .saturation(&limits)
        .any()
    );
}

#[test]
fn sequence_by_hand() {
    let mut tracker = SequenceTracker::new();
    let expected = [
        (0xFFFF_FFFE, SequenceClass::First),
        (0xFFFF_FFFF, SequenceClass::Fresh),
        (0, SequenceClass::Fresh),
        (3, SequenceClass::Gap { lost: 2 }),
        (3, SequenceClass::Duplicate),
        (1, SequenceClass::Reordered { behind: 2 }),
        (1, SequenceClass::Duplicate),
        (0xFFFF_FFFF, SequenceClass::Duplicate),
        // Before the first record: reordered, not a recovered loss.
        (0xFFFF_FFF0, SequenceClass::Reordered { behind: 19 }),
        (4, SequenceClass::Fresh),
        // Half range ahead (or just under) is neither newer nor older: garbage.
        (4_u32.wrapping_add(1 << 31), SequenceClass::Garbage),
        (4 + (1 << 31) - 1, SequenceClass::Garbage),
        // The farthest plausible jump, each way.
        (
            4 + SequenceTracker::MAX_JUMP,
            SequenceClass::Gap {
                lost: SequenceTracker::MAX_JUMP - 1,
            },
        ),
        (4 + SequenceTracker::MAX_JUMP + 1, SequenceClass::Fresh),
        (
            4 + 2 * SequenceTracker::MAX_JUMP + 2,
            SequenceClass::Garbage,
        ),
        (4, SequenceClass::Garbage),
        (
            5,
            SequenceClass::Reordered {
                behind: SequenceTracker::MAX_JUMP,
            },
        ),
    ];
    for (sequence, class) in expected {
        assert_eq!(tracker.observe(sequence), class, "sequence {sequence:#x}");
    }
    let counters = tracker.counters();
    assert_eq!(counters.received, 13);
    assert_eq!(counters.garbage, 4);
    assert_eq!(counters.advanced, 6);
    assert_eq!(counters.duplicated, 3);
    assert_eq!(counters.reordered, 3);
    assert_eq!(counters.recovered, 1);
    assert_eq!(counters.lost, 2 + u64::from(SequenceTracker::MAX_JUMP) - 1);
    assert_eq!(tracker.first(), Some(0xFFFF_FFFE));
    tracker.reset();
    assert_eq!(tracker.head(), None);
    assert_eq!(tracker.observe(7), SequenceClass::First);
    // A jump past the window forgets what was seen: an old copy is then merely reordered.
    assert_eq!(tracker.observe(100), SequenceClass::Gap { lost: 92 });
    assert_eq!(tracker.observe(7), SequenceClass::Reordered { behind: 93 });
}

/// Once the stream is anchored, a record from far away is garbage: counted apart, the head
/// kept, nothing lost.
#[test]
fn far_records_are_garbage() {
    let mut tracker = SequenceTracker::new();
    assert_eq!(tracker.observe(1), SequenceClass::First);
    assert_eq!(tracker.observe(0xDEAD_BEEF), SequenceClass::Garbage);
    assert_eq!(tracker.observe(2), SequenceClass::Fresh);
    assert_eq!(tracker.observe(2 + (1 << 31)), SequenceClass::Garbage);
    assert_eq!(tracker.observe(3), SequenceClass::Fresh);
    let c = tracker.counters();
    assert_eq!((c.received, c.garbage, c.lost), (3, 2, 0), "{c:?}");
    assert_eq!(tracker.head(), Some(3));
}

#[test]
fn sensor_urls() {
    use vena_hw::driver::Mounting;
    use vena_hw::driver::{NetFtUrlError, parse_netft_url};
    let plain = parse_netft_url("netft://192.168.1.1:49152/").unwrap();
    assert_eq!(plain.addr, "192.168.1.1:49152");
    assert_eq!(plain.calibration, None);
    assert_eq!(plain.mounting, Mounting::PlusZ);
    let url = parse_netft_url(
        "netft://sensor.lab:49152?counts_per_force=1000000&counts_per_torque=1000&torque_unit=N-mm&axial=-z",
    )
    .unwrap();
    assert_eq!(url.addr, "sensor.lab:49152");
    assert_eq!(url.mounting, Mounting::MinusZ);
    let calibration = url.calibration.unwrap();
    assert_eq!(calibration.counts_per_force, 1e6);
    assert_eq!(calibration.force_unit, ForceUnit::Newton);
    assert_eq!(calibration.torque_unit, TorqueUnit::NewtonMillimetre);
    assert!(calibration.scale().is_ok());
    for (bad, kind) in [
        ("udp://127.0.0.1:9", "form"),
        ("netft://", "form"),
        ("netft://h:1?counts_per_force=1", "incomplete"),
        ("netft://h:1?force_unit=N", "incomplete"),
        (
            "netft://h:1?counts_per_force=x&counts_per_torque=1",
            "calibration",
        ),
        (
            "netft://h:1?counts_per_force=-1&counts_per_torque=1",
            "calibration",
        ),
        (
            "netft://h:1?counts_per_force=1&counts_per_torque=1&force_unit=st",
            "calibration",
        ),
        ("netft://h:1?rate=7000", "unknown"),
        ("netft://h:1?axial=x", "mounting"),
        // What the URL parser refuses, and what it would take but a device URL does not have.
        ("netft://h:99999", "form"),
        ("netft://:1", "form"),
        ("netft:h:1", "form"),
        ("netft://user@h:1", "form"),
        ("netft://h:1#x", "form"),
        ("netft://h:1/rdt", "form"),
        (" netft://h:1", "form"),
        ("netft://h:\t1", "form"),
        ("netft://h h:1", "form"),
        // A value percent-decodes to what it says (here a number that is not one).
        (
            "netft://h:1?counts_per_force=1%2C5&counts_per_torque=1",
            "calibration",
        ),
    ] {
        let e = parse_netft_url(bad).unwrap_err();
        if let NetFtUrlError::Calibration { detail, .. } = &e {
            assert!(!detail.contains('%'), "{bad}: {e}");
        }
        let found = match e {
            NetFtUrlError::Form { .. } => "form",
            NetFtUrlError::Incomplete { .. } => "incomplete",
            NetFtUrlError::Calibration { .. } => "calibration",
            NetFtUrlError::Unknown { .. } => "unknown",
            NetFtUrlError::Mounting { .. } => "mounting",
        };
        assert_eq!(found, kind, "{bad}: {e}");
        assert!(e.to_string().starts_with(bad), "{bad}: {e}");
    }
    assert_eq!(
        parse_netft_url("netft://h:99999").unwrap_err().to_string(),
        "netft://h:99999: invalid port number; expected \
         netft://HOST:PORT[?counts_per_force=X&counts_per_torque=X&force_unit=U&torque_unit=U&axial=+z|-z]"
    );
    assert!(
        parse_netft_url("netft://h:1#x")
            .unwrap_err()
            .to_string()
            .starts_with("netft://h:1#x: a #fragment has no place here; expected")
    );
    // `+` is a plus sign (not a form's space), percent escapes are decoded, IPv6 in brackets.
    for (url, addr, mounting) in [
        (
            "netft://[::1]:49152?axial=+z",
            "[::1]:49152",
            Mounting::PlusZ,
        ),
        (
            "netft://[::1]:49152?axial=%2Bz",
            "[::1]:49152",
            Mounting::PlusZ,
        ),
        ("netft://h:1?axial=%2dz&&", "h:1", Mounting::MinusZ),
        ("NETFT://h:1?axial=z", "h:1", Mounting::PlusZ),
        // No port: kept as given, refused where it is resolved (`vena run` says "not an address").
        ("netft://nowhere", "nowhere", Mounting::PlusZ),
    ] {
        let parsed = parse_netft_url(url).unwrap();
        assert_eq!(
            (parsed.addr.as_str(), parsed.mounting),
            (addr, mounting),
            "{url}"
        );
    }
    let url = parse_netft_url(
        "netft://h:1?counts_per_force=1e6&counts_per_torque=1e3&force_unit=lbf&torque_unit=lbf%2Din",
    )
    .unwrap();
    let calibration = url.calibration.unwrap();
    assert_eq!(calibration.torque_unit, TorqueUnit::PoundForceInch);
    assert_eq!(calibration.force_unit, ForceUnit::PoundForce);
    // Parameters given twice: the last one counts, as before.
    let twice = parse_netft_url("netft://h:1?axial=-z&axial=+z").unwrap();
    assert_eq!(twice.mounting, Mounting::PlusZ);
}

/// A sensor mounted the other way round reads the needle's axial force with its sign restored:
/// the needle frame is the sensor's turned half round x (a rotation, not a mirror).
#[test]
fn mounting_turns_the_wrench_into_the_needle_frame() {
    use vena_hw::driver::Mounting;
    let raw = [1.0, 2.0, -3.0, 0.1, 0.2, -0.3];
    assert_eq!(Mounting::PlusZ.to_needle(raw), raw);
    let turned = Mounting::MinusZ.to_needle(raw);
    assert_eq!(turned, [1.0, -2.0, 3.0, 0.1, -0.2, 0.3]);
    // Twice round is the identity; the force's magnitude is kept.
    assert_eq!(Mounting::MinusZ.to_needle(turned), raw);
    let norm = |w: [f64; 6]| w[..3].iter().map(|x| x * x).sum::<f64>();
    assert_eq!(norm(turned), norm(raw));
}
