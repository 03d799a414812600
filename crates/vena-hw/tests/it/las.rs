//! LAS/LASF: hand-worked frames of each message, the register map, every error, the decoder.

use vena_hw::las::{
    LAS_MAX_FRAME_LEN, LAS_MAX_PAYLOAD_LEN, LAS_MAX_VALUES, LasCommand, LasConfig, LasConfigError,
    LasControlMode, LasFault, LasFrame, LasFrameDecoder, LasFrameError, LasFrameKind,
    LasMessageError, LasReply, LasRequest, LasStatus, LasStreamError, LasValues, checksum,
};

fn values(values: &[u16]) -> LasValues {
    LasValues::try_from(values).unwrap()
}

fn round_trip_request(request: &LasRequest, bytes: &[u8]) {
    assert_eq!(&request.encode()[..], bytes, "{request:?}");
    assert_eq!(&LasRequest::decode(bytes).unwrap(), request);
}

#[test]
fn requests_by_hand() {
    let config = LasConfig::default();
    // Checksums: the 8-bit sum from the length byte through the last data byte.
    // 05+01+32+18+00+01+00 = 0x51.
    round_trip_request(
        &config.clear_fault(),
        &[0x55, 0xAA, 0x05, 0x01, 0x32, 0x18, 0x00, 0x01, 0x00, 0x51],
    );
    // 5 mm × 200 counts/mm = 1000 = 0x03E8; 05+01+32+29+00+E8+03 = 0x14C.
    round_trip_request(
        &config.move_to(5.0).unwrap(),
        &[0x55, 0xAA, 0x05, 0x01, 0x32, 0x29, 0x00, 0xE8, 0x03, 0x4C],
    );
    round_trip_request(
        &config.emergency_stop(),
        &[0x55, 0xAA, 0x05, 0x01, 0x32, 0x19, 0x00, 0x01, 0x00, 0x52],
    );
    round_trip_request(
        &config.pause(),
        &[0x55, 0xAA, 0x05, 0x01, 0x32, 0x1A, 0x00, 0x01, 0x00, 0x53],
    );
    // 03+01+30+00+00 = 0x34.
    round_trip_request(
        &config.read_status(),
        &[0x55, 0xAA, 0x03, 0x01, 0x30, 0x00, 0x00, 0x34],
    );
    round_trip_request(
        &LasRequest::ReadRegisters {
            id: 1,
            register: 0x29,
            count: 1,
        },
        &[0x55, 0xAA, 0x04, 0x01, 0x31, 0x29, 0x00, 0x01, 0x60],
    );
    round_trip_request(
        &LasRequest::WriteRegisters {
            id: 0xFF,
            register: 0x0125,
            values: values(&[0x0203, 0xFFFF]),
        },
        &[
            0x55, 0xAA, 0x07, 0xFF, 0x32, 0x25, 0x01, 0x03, 0x02, 0xFF, 0xFF, 0x61,
        ],
    );
    // Frames published in an open LAF client (its IDs 5 and 2): clear fault and positioning mode.
    let other = LasConfig { id: 5, ..config };
    assert_eq!(
        &other.clear_fault().encode()[..],
        [0x55, 0xAA, 0x05, 0x05, 0x32, 0x18, 0x00, 0x01, 0x00, 0x55]
    );
    let other = LasConfig { id: 2, ..config };
    assert_eq!(
        &other.set_control_mode(LasControlMode::Positioning).encode()[..],
        [0x55, 0xAA, 0x05, 0x02, 0x32, 0x25, 0x00, 0x00, 0x00, 0x5E]
    );
    // The read-status form without a register is accepted too.
    assert_eq!(
        LasRequest::decode(&[0x55, 0xAA, 0x01, 0x07, 0x30, 0x38]),
        Ok(LasRequest::ReadStatus { id: 7 })
    );
}

#[test]
fn replies_by_hand() {
    let status = LasStatus {
        target_position: 1000,
        actual_position: 998,
        current_ma: 300,
        force: 100,
        force_raw: 2048,
        temperature_c: 36,
        fault: LasFault(0),
    };
    let reply = LasReply::Status { id: 1, status };
    #[rustfmt::skip]
    let bytes = [
        0xAA, 0x55, 0x0F, 0x01, 0x30, 0x00, 0x00,
        0xE8, 0x03, 0xE6, 0x03, 0x2C, 0x01, 0x64, 0x00, 0x00, 0x08, 0x24, 0x00,
        0xD1,
    ];
    assert_eq!(&reply.encode()[..], bytes);
    assert_eq!(LasReply::decode(&bytes), Ok(reply));

    let negative = LasStatus {
        actual_position: -2,
        temperature_c: -5,
        fault: LasFault(0x04),
        ..status
    };
    let LasReply::Status { status: back, .. } = LasReply::decode(
        &LasReply::Status {
            id: 1,
            status: negative,
        }
        .encode(),
    )
    .unwrap() else {
        panic!("not a status reply")
    };
    assert_eq!(back, negative);
    assert!(back.fault.is_fault());

    let registers = LasReply::Registers {
        id: 1,
        register: 0x29,
        values: values(&[1000]),
    };
    let bytes = [0xAA, 0x55, 0x05, 0x01, 0x31, 0x29, 0x00, 0xE8, 0x03, 0x4B];
    assert_eq!(&registers.encode()[..], bytes);
    assert_eq!(LasReply::decode(&bytes), Ok(registers));
    // A write is answered with the status block after the register (L = 0x0F, as for 0x30).
    let written = LasReply::Written {
        id: 1,
        register: 0x18,
        status: LasStatus {
            actual_position: 1000,
            ..LasStatus::default()
        },
    };
    let mut bytes = vec![0xAA, 0x55, 0x0F, 0x01, 0x32, 0x18, 0x00];
    bytes.extend_from_slice(&[0, 0, 0xE8, 0x03, 0, 0, 0, 0, 0, 0, 0, 0]);
    let sum: u32 = bytes[2..].iter().map(|&b| u32::from(b)).sum();
    bytes.push((sum & 0xFF) as u8);
    assert_eq!(bytes.len(), 20);
    assert_eq!(&written.encode()[..], bytes);
    assert_eq!(LasReply::decode(&bytes), Ok(written));
    assert_eq!(LasReply::decode(&bytes).unwrap().id(), 1);
    // The echo of the values written (one older assumption) is refused, naming the length.
    let echo = [0xAA, 0x55, 0x05, 0x01, 0x32, 0x18, 0x00, 0x01, 0x00, 0x51];
    assert!(matches!(
        LasReply::decode(&echo),
        Err(LasMessageError::PayloadLength { len: 4, .. })
    ));
}

#[test]
fn frame_errors() {
    assert_eq!(
        LasFrame::decode(&[0x55, 0xAA, 0x01, 0x01, 0x30]),
        Err(LasFrameError::TooShort { len: 5 })
    );
    assert_eq!(
        LasFrame::decode(&[0x55, 0x55, 0x01, 0x01, 0x30, 0x32]),
        Err(LasFrameError::Header {
            found: [0x55, 0x55]
        })
    );
    assert_eq!(
        LasFrame::decode(&[0x55, 0xAA, 0x00, 0x01, 0x30, 0x31]),
        Err(LasFrameError::ZeroLength)
    );
    assert_eq!(
        LasFrame::decode(&[0x55, 0xAA, 0x03, 0x01, 0x30, 0x34]),
        Err(LasFrameError::Length {
            declared: 3,
            len: 6
        })
    );
    assert_eq!(
        LasFrame::decode(&[0x55, 0xAA, 0x03, 0x01, 0x30, 0x00, 0x00, 0x35]),
        Err(LasFrameError::Checksum {
            expected: 0x34,
            found: 0x35
        })
    );
    // A payload longer than a frame holds cannot be built.
    assert_eq!(
        LasFrame::new(LasFrameKind::Request, 1, 0x32, &[0; 255]),
        Err(LasFrameError::PayloadTooLong { len: 255 })
    );
    let longest = LasFrame::new(LasFrameKind::Request, 1, 0x32, &[0; LAS_MAX_PAYLOAD_LEN]).unwrap();
    assert_eq!(longest.encode().len(), LAS_MAX_FRAME_LEN);
    assert_eq!(LasFrame::decode(&longest.encode()), Ok(longest));
    assert_eq!(
        LasFrameError::Length {
            declared: 3,
            len: 6
        }
        .to_string(),
        "LAS frame declares length 3 (8 bytes in all) but is 6 bytes"
    );
    assert_eq!(checksum(&[0xFF, 0x02]), 0x01);
}

#[test]
fn message_errors() {
    let request = |command: u8, payload: &[u8]| {
        LasFrame::new(LasFrameKind::Request, 1, command, payload).unwrap()
    };
    let reply = |command: u8, payload: &[u8]| LasFrame {
        kind: LasFrameKind::Reply,
        ..request(command, payload)
    };
    assert_eq!(
        LasRequest::from_frame(&reply(0x30, &[0, 0])),
        Err(LasMessageError::Kind {
            expected: LasFrameKind::Request,
            found: LasFrameKind::Reply
        })
    );
    assert_eq!(
        LasReply::from_frame(&request(0x30, &[0, 0])),
        Err(LasMessageError::Kind {
            expected: LasFrameKind::Reply,
            found: LasFrameKind::Request
        })
    );
    assert_eq!(
        LasRequest::from_frame(&request(0x21, &[])),
        Err(LasMessageError::UnknownCommand { command: 0x21 })
    );
    assert_eq!(
        LasReply::from_frame(&reply(0x04, &[])),
        Err(LasMessageError::UnknownCommand { command: 0x04 })
    );
    for (command, payload) in [
        (0x30, &[0][..]),
        (0x30, &[0, 0, 0]),
        (0x31, &[0x29, 0]),
        (0x31, &[0x29, 0, 1, 0]),
        (0x32, &[0x29]),
        (0x32, &[0x29, 0, 1]),
    ] {
        assert!(
            matches!(
                LasRequest::from_frame(&request(command, payload)),
                Err(LasMessageError::PayloadLength { .. })
            ),
            "{command:#x} {payload:?}"
        );
    }
    assert_eq!(
        LasRequest::from_frame(&request(0x32, &[0x29, 0])),
        Err(LasMessageError::ValueCount { count: 0 })
    );
    for (command, payload) in [
        (0x30, &[0; 13][..]),
        (0x30, &[0; 15]),
        (0x31, &[0x29]),
        (0x32, &[0x29, 0, 1]),
    ] {
        assert!(
            matches!(
                LasReply::from_frame(&reply(command, payload)),
                Err(LasMessageError::PayloadLength { .. })
            ),
            "{command:#x} {payload:?}"
        );
    }
    // More values than a frame holds, or none, cannot be built.
    assert_eq!(
        LasRequest::write(1, 0, &[0; LAS_MAX_VALUES + 1]),
        Err(LasMessageError::ValueCount { count: 127 })
    );
    assert_eq!(
        LasRequest::write(1, 0, &[]),
        Err(LasMessageError::ValueCount { count: 0 })
    );
    let most = LasRequest::write(1, 0, &[0; LAS_MAX_VALUES]).unwrap();
    assert_eq!(most.encode().len(), LAS_MAX_FRAME_LEN);
    assert_eq!(LasRequest::decode(&most.encode()), Ok(most));
    // Framing errors come through.
    assert_eq!(
        LasRequest::decode(&[0x55]),
        Err(LasMessageError::Frame(LasFrameError::TooShort { len: 1 }))
    );
    assert!(LasReply::decode(&[0xAA, 0x55, 0x03, 0x01, 0x30, 0, 0, 0]).is_err());
}

#[test]
fn config_scale_and_errors() {
    let config = LasConfig::default();
    assert_eq!(config.max_counts(), Ok(2000));
    assert_eq!(config.position_counts(0.0), Ok(0));
    assert_eq!(config.position_counts(10.0), Ok(2000));
    assert_eq!(config.position_counts(6.502), Ok(1300));
    assert_eq!(config.position_mm(1300), 6.5);
    for bad in [-0.001, 10.001, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(
            matches!(config.move_to(bad), Err(LasConfigError::OutOfStroke { .. })),
            "{bad}"
        );
    }
    assert_eq!(
        config.move_to_counts(2001),
        Err(LasConfigError::CountsOutOfStroke {
            counts: 2001,
            max_counts: 2000
        })
    );
    assert_eq!(
        config.move_to_counts(-1),
        Err(LasConfigError::CountsOutOfStroke {
            counts: -1,
            max_counts: 2000
        })
    );
    assert_eq!(config.move_to_counts(2000), config.move_to(10.0));
    for (counts_per_mm, stroke_mm) in [
        (0.0, 10.0),
        (-1.0, 10.0),
        (f64::NAN, 10.0),
        (200.0, 0.0),
        (200.0, f64::INFINITY),
        (4000.0, 10.0),
    ] {
        let bad = LasConfig {
            counts_per_mm,
            stroke_mm,
            ..config
        };
        assert!(matches!(bad.validate(), Err(LasConfigError::Scale { .. })));
        assert!(matches!(
            bad.move_to(1.0),
            Err(LasConfigError::Scale { .. })
        ));
    }
    let bla = LasConfig::bla();
    assert_eq!(bla.max_counts(), Ok(16384));
    assert_eq!(
        bla.move_to(10.0).unwrap(),
        LasRequest::WriteRegisters {
            id: 1,
            register: 0x24,
            values: values(&[16384])
        }
    );
    assert_eq!(
        bla.emergency_stop(),
        LasRequest::WriteRegisters {
            id: 1,
            register: 0x09,
            values: values(&[1])
        }
    );
    for mode in [
        LasControlMode::Positioning,
        LasControlMode::Servo,
        LasControlMode::Speed,
        LasControlMode::Force,
        LasControlMode::Voltage,
    ] {
        assert_eq!(LasControlMode::from_code(mode.code()), Some(mode));
    }
    assert_eq!(LasControlMode::from_code(5), None);
}

#[test]
fn simulated_actuator_view() {
    let config = LasConfig::default();
    let commands =
        |request: LasRequest| config.commands(&LasRequest::decode(&request.encode()).unwrap());
    assert_eq!(
        commands(config.move_to(2.5).unwrap()),
        [LasCommand::MoveTo { counts: 500 }]
    );
    assert_eq!(
        commands(config.emergency_stop()),
        [LasCommand::EmergencyStop]
    );
    assert_eq!(commands(config.pause()), [LasCommand::Pause]);
    assert_eq!(commands(config.clear_fault()), [LasCommand::ClearFault]);
    assert_eq!(commands(config.read_status()), [LasCommand::ReadStatus]);
    assert_eq!(
        commands(config.set_speed(300)),
        [LasCommand::SetSpeed { raw: 300 }]
    );
    assert_eq!(
        commands(LasRequest::ReadRegisters {
            id: 1,
            register: 0x29,
            count: 2
        }),
        [LasCommand::ReadRegisters {
            register: 0x29,
            count: 2
        }]
    );
    // The block write of an open LAF client: mode, voltage, force, speed, position from 0x25 on.
    let block = LasRequest::WriteRegisters {
        id: 1,
        register: 0x25,
        values: values(&[0, 0, 0, 500, 1200]),
    };
    assert_eq!(
        config.commands(&block),
        [
            LasCommand::SetControlMode { code: 0 },
            LasCommand::WriteOther {
                register: 0x26,
                value: 0
            },
            LasCommand::WriteOther {
                register: 0x27,
                value: 0
            },
            LasCommand::SetSpeed { raw: 500 },
            LasCommand::MoveTo { counts: 1200 },
        ]
    );
    // Writing 0 to a trigger register triggers nothing.
    assert_eq!(
        config.command_of_write(0x19, 0),
        LasCommand::WriteOther {
            register: 0x19,
            value: 0
        }
    );
    assert_eq!(
        config.command_of_write(0x29, 0xFFFE),
        LasCommand::MoveTo { counts: -2 }
    );
    // Register addresses wrap instead of overflowing.
    let wrapping = LasRequest::WriteRegisters {
        id: 1,
        register: 0xFFFF,
        values: values(&[1, 2]),
    };
    assert_eq!(
        wrapping.register_writes().collect::<Vec<_>>(),
        [(0xFFFF, 1), (0x0000, 2)]
    );
}

#[test]
fn decoder_resynchronises() {
    let config = LasConfig::default();
    let first = config.clear_fault().encode();
    let second = config.read_status().encode();
    let mut corrupted = config.move_to(1.0).unwrap().encode();
    *corrupted.last_mut().unwrap() ^= 0xFF;

    let mut stream = vec![0x00, 0x55, 0x13, 0xAA];
    stream.extend_from_slice(&first);
    stream.extend_from_slice(&corrupted);
    stream.extend_from_slice(&[0x55, 0x55]);
    stream.extend_from_slice(&second);

    let frame = |bytes: &[u8]| LasFrame::decode(bytes).unwrap();
    let mut decoder = LasFrameDecoder::requests();
    let events = decoder.push(&stream);
    assert_eq!(
        events,
        [
            Err(LasStreamError::Garbage { skipped: 4 }),
            Ok(frame(&first)),
            Err(LasStreamError::Checksum {
                id: 1,
                command: 0x32,
                expected: corrupted[9] ^ 0xFF,
                found: corrupted[9]
            }),
            // The rest of the corrupted frame, and two 0x55 not followed by 0xAA.
            Err(LasStreamError::Garbage { skipped: 9 + 2 }),
            Ok(frame(&second)),
        ]
    );
    assert_eq!(decoder.buffered(), 0);

    // One byte at a time: the same frames.
    let mut decoder = LasFrameDecoder::requests();
    let frames: Vec<LasFrame> = stream
        .iter()
        .flat_map(|byte| decoder.push(&[*byte]))
        .filter_map(Result::ok)
        .collect();
    assert_eq!(frames, [frame(&first), frame(&second)]);

    // A frame cut short waits; a reset reports it as garbage.
    let mut decoder = LasFrameDecoder::requests();
    assert_eq!(decoder.push(&first[..6]), []);
    assert_eq!(decoder.buffered(), 6);
    assert_eq!(
        decoder.reset(),
        Some(LasStreamError::Garbage { skipped: 6 })
    );
    assert_eq!(decoder.reset(), None);

    // A reply decoder ignores requests, and finds replies.
    let reply = LasReply::Written {
        id: 1,
        register: 0x18,
        status: LasStatus::default(),
    }
    .encode();
    let mut decoder = LasFrameDecoder::replies();
    let mut both = first.to_vec();
    both.extend_from_slice(&reply);
    let events = decoder.push(&both);
    assert_eq!(events.last(), Some(&Ok(LasFrame::decode(&reply).unwrap())));
    assert!(matches!(events[0], Err(LasStreamError::Garbage { .. })));

    // A zero length byte after a header is noise.
    let mut decoder = LasFrameDecoder::requests();
    let mut stream = vec![0x55, 0xAA, 0x00];
    stream.extend_from_slice(&second);
    let events = decoder.push(&stream);
    assert_eq!(
        events,
        [
            Err(LasStreamError::Garbage { skipped: 3 }),
            Ok(frame(&second))
        ]
    );
}

#[test]
fn feed_urls() {
    use vena_hw::driver::{LasAxisConfig, LasUrlError, parse_las_url};
    let (path, config) = parse_las_url("las:///dev/ttyUSB0").unwrap();
    assert_eq!(path, "/dev/ttyUSB0");
    assert_eq!(config, LasAxisConfig::default());
    assert_eq!(config.baud, 921_600);
    assert_eq!(config.las.counts_per_mm * config.las.stroke_mm, 2000.0);
    let (path, config) = parse_las_url(
        "las:///dev/ttyUSB1?baud=115200&id=3&counts_per_mm=100&stroke_mm=10&speed_raw_per_mm_s=10",
    )
    .unwrap();
    assert_eq!(path, "/dev/ttyUSB1");
    assert_eq!(config.baud, 115_200);
    assert_eq!(config.las.id, 3);
    assert_eq!(config.las.counts_per_mm, 100.0);
    assert_eq!(config.las.stroke_mm, 10.0);
    assert_eq!(config.las.speed_raw(0.005), 50);
    assert_eq!(config.las.speed_of_raw(50), 0.005);
    for bad in [
        "serial:///dev/ttyUSB0",
        "las://dev/ttyUSB0",
        "las:///",
        "las:///dev/x?stroke_mm=-1",
        "las:///dev/x?stroke_mm=NaN",
        "las:///dev/x?baud=0",
        "las:///dev/x?id=256",
        "las:///dev/x?counts_per_mm",
        "las:///dev/x?mode=speed",
        "las:/dev/ttyUSB0",
        "las://localhost/dev/ttyUSB0",
        "las:///dev/ttyUSB0#x",
        "las://me@/dev/ttyUSB0",
        "las:///dev/ttyUSB0 ",
        "las:///dev/x?baud=%31%30x",
    ] {
        let e = parse_las_url(bad).unwrap_err();
        assert!(e.to_string().starts_with(bad), "{bad}: {e}");
        assert!(
            !matches!(e, LasUrlError::Unknown { .. }) || bad.contains("mode"),
            "{bad}: {e}"
        );
    }
    assert!(
        parse_las_url("las://dev/ttyUSB0")
            .unwrap_err()
            .to_string()
            .starts_with(
                "las://dev/ttyUSB0: the device is a path after three slashes, not a host (dev); \
                 expected las:///dev/DEVICE"
            )
    );
    // The path and the values are percent-decoded; `+` stays a plus.
    let (path, config) =
        parse_las_url("las:///dev/serial/by-id/usb-FTDI%20x-if00?baud=%3115200&stroke_mm=+16")
            .unwrap();
    assert_eq!(path, "/dev/serial/by-id/usb-FTDI x-if00");
    assert_eq!(config.baud, 115_200);
    assert_eq!(config.las.stroke_mm, 16.0);
    let e = parse_las_url("las:///dev/x?baud=%31%30x").unwrap_err();
    assert!(
        matches!(&e, LasUrlError::Value { name, value, .. } if name == "baud" && value == "10x"),
        "{e}"
    );
}

#[test]
fn fault_bits_named() {
    use vena_hw::las::LasFault;
    assert!(LasFault::NONE.names().is_empty());
    assert!(!LasFault::NONE.is_fault());
    assert_eq!(LasFault::STALL.names(), ["stall"]);
    assert_eq!(
        LasFault(LasFault::OVER_CURRENT.0 | LasFault::FLASH.0 | 0x80).names(),
        ["over_current", "flash", "bit7"]
    );
    assert_eq!(LasFault::OVER_TEMPERATURE.names(), ["over_temperature"]);
    assert_eq!(LasFault::MOTOR.names(), ["motor"]);
    assert_eq!(
        LasFault(0xFF).names(),
        [
            "stall",
            "over_temperature",
            "over_current",
            "motor",
            "flash",
            "bit5",
            "bit6",
            "bit7"
        ]
    );
    assert_eq!(LasFault(0x60).names(), ["bit5", "bit6"]);
    // The set operations of flags; bits no source names are kept through them.
    let code = LasFault::STALL | LasFault::FLASH;
    assert_eq!(code, LasFault(0x11));
    assert!(code.contains(LasFault::FLASH) && !code.contains(LasFault::MOTOR));
    assert!(code.intersects(LasFault::STALL | LasFault::MOTOR));
    assert_eq!(LasFault::from_bits_retain(0xA0).bits(), 0xA0);
    assert_eq!((LasFault(0x81) - LasFault::STALL).0, 0x80);
    assert_eq!(LasFault::all().0, 0xFF);
    assert_eq!(
        LasFault(0x85)
            .iter_names()
            .map(|(name, _)| name)
            .collect::<Vec<_>>(),
        ["STALL", "OVER_CURRENT"]
    );
}
