//! Properties: no decoder panics on any bytes, encode/decode round-trips, the stream decoder
//! finds every frame in garbage under any chunking, and the sequence counters add up.

use proptest::collection::vec;
use proptest::prelude::*;
use vena_hw::las::{
    LAS_MAX_FRAME_LEN, LAS_MAX_PAYLOAD_LEN, LasFault, LasFrame, LasFrameDecoder, LasFrameKind,
    LasReply, LasRequest, LasStatus, LasStreamError, LasValues,
};
use vena_hw::netft::{
    Calibration, ForceUnit, RDT_RECORD_LEN, RdtCommand, RdtRecord, RdtRequest, SequenceClass,
    SequenceTracker, StatusWord, TorqueUnit, decode_datagram, encode_datagram,
};

fn record() -> impl Strategy<Value = RdtRecord> {
    (any::<u32>(), any::<u32>(), any::<u32>(), any::<[i32; 6]>()).prop_map(
        |(rdt_sequence, ft_sequence, status, counts)| RdtRecord {
            rdt_sequence,
            ft_sequence,
            status: StatusWord(status),
            counts,
        },
    )
}

fn las_request() -> impl Strategy<Value = LasRequest> {
    prop_oneof![
        any::<u8>().prop_map(|id| LasRequest::ReadStatus { id }),
        (any::<u8>(), any::<u16>(), any::<u8>()).prop_map(|(id, register, count)| {
            LasRequest::ReadRegisters {
                id,
                register,
                count,
            }
        }),
        (any::<u8>(), any::<u16>(), vec(any::<u16>(), 1..=126))
            .prop_map(|(id, register, values)| LasRequest::write(id, register, &values).unwrap()),
    ]
}

fn las_reply() -> impl Strategy<Value = LasReply> {
    let status = (
        any::<[i16; 3]>(),
        any::<[u16; 2]>(),
        any::<i8>(),
        any::<u8>(),
    )
        .prop_map(
            |(
                [target_position, actual_position, force],
                [current_ma, force_raw],
                temperature_c,
                fault,
            )| {
                LasStatus {
                    target_position,
                    actual_position,
                    current_ma,
                    force,
                    force_raw,
                    temperature_c,
                    fault: LasFault(fault),
                }
            },
        );
    prop_oneof![
        (any::<u8>(), status.clone()).prop_map(|(id, status)| LasReply::Status { id, status }),
        (any::<u8>(), any::<u16>(), vec(any::<u16>(), 0..=126)).prop_map(
            |(id, register, values)| LasReply::Registers {
                id,
                register,
                values: LasValues::try_from(&values[..]).unwrap(),
            }
        ),
        (any::<u8>(), any::<u16>(), status.clone()).prop_map(|(id, register, status)| {
            LasReply::Written {
                id,
                register,
                status,
            }
        }),
    ]
}

fn las_frame(kind: LasFrameKind) -> impl Strategy<Value = LasFrame> {
    (
        any::<u8>(),
        any::<u8>(),
        vec(any::<u8>(), 0..=LAS_MAX_PAYLOAD_LEN),
    )
        .prop_map(move |(id, command, payload)| LasFrame::new(kind, id, command, &payload).unwrap())
}

/// Splits `bytes` at the given cut points (taken modulo its length).
fn chunks(bytes: &[u8], cuts: &[usize]) -> Vec<Vec<u8>> {
    let mut at: Vec<usize> = cuts.iter().map(|cut| cut % (bytes.len() + 1)).collect();
    at.push(0);
    at.push(bytes.len());
    at.sort_unstable();
    at.windows(2).map(|w| bytes[w[0]..w[1]].to_vec()).collect()
}

/// Frames, checksum errors and garbage total of a decoding.
fn summarise(
    events: &[Result<LasFrame, LasStreamError>],
) -> (Vec<LasFrame>, Vec<LasStreamError>, usize) {
    let mut frames = Vec::new();
    let mut checksums = Vec::new();
    let mut garbage = 0;
    for event in events {
        match event {
            Ok(frame) => frames.push(frame.clone()),
            Err(LasStreamError::Garbage { skipped }) => garbage += skipped,
            Err(error) => checksums.push(error.clone()),
        }
    }
    (frames, checksums, garbage)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn rdt_request_decoder_total(bytes in vec(any::<u8>(), 0..16)) {
        if let Ok(request) = RdtRequest::decode(&bytes) {
            prop_assert_eq!(request.encode().to_vec(), bytes);
        }
    }

    #[test]
    fn rdt_request_round_trip(index in 0..4_usize, sample_count in any::<u32>()) {
        let request = RdtRequest { command: RdtCommand::ALL[index], sample_count };
        prop_assert_eq!(RdtRequest::decode(&request.encode()), Ok(request));
    }

    #[test]
    fn rdt_datagram_decoder_total(bytes in vec(any::<u8>(), 0..200)) {
        match decode_datagram(&bytes) {
            Ok(records) => {
                prop_assert_eq!(records.len() * RDT_RECORD_LEN, bytes.len());
                let records: Vec<RdtRecord> = records.collect();
                prop_assert_eq!(encode_datagram(&records), bytes);
            }
            Err(_) => prop_assert!(bytes.is_empty() || bytes.len() % RDT_RECORD_LEN != 0),
        }
    }

    #[test]
    fn rdt_datagram_round_trip(records in vec(record(), 1..12)) {
        let datagram = encode_datagram(&records);
        let decoded = decode_datagram(&datagram).map(Iterator::collect::<Vec<_>>);
        prop_assert_eq!(decoded, Ok(records));
    }

    #[test]
    fn netft_xml_reader_total(text in ".{0,300}") {
        let _ = Calibration::from_netft_xml(&text);
    }

    #[test]
    fn netft_xml_reader_total_on_near_misses(
        parts in vec(prop_oneof![
            Just("<cfgcpf>".to_owned()), Just("</cfgcpf>".to_owned()), Just("<cfgcpt".to_owned()),
            Just("<scfgfu/>".to_owned()), Just("</scfgtu>".to_owned()), Just("&#x".to_owned()),
            Just("&amp".to_owned()), Just(">".to_owned()), Just("<".to_owned()),
            "[0-9eE.+-]{0,8}", "[a-zé·-]{0,6}",
        ], 0..40),
    ) {
        let _ = Calibration::from_netft_xml(&parts.concat());
    }

    #[test]
    fn netft_xml_round_trip(
        counts_per_force in 1e-3..1e12_f64,
        counts_per_torque in 1e-3..1e12_f64,
        force in 0..6_usize,
        torque in 0..6_usize,
    ) {
        let calibration = Calibration {
            counts_per_force,
            counts_per_torque,
            force_unit: ForceUnit::ALL[force],
            torque_unit: TorqueUnit::ALL[torque],
        };
        prop_assert_eq!(Calibration::from_netft_xml(&calibration.to_netft_xml()), Ok(calibration));
    }

    #[test]
    fn counts_survive_si(counts in any::<[i32; 6]>(), force in 0..6_usize, torque in 0..6_usize,
                         cpf in 1.0..1e7_f64, cpt in 1.0..1e7_f64) {
        let scale = Calibration {
            counts_per_force: cpf,
            counts_per_torque: cpt,
            force_unit: ForceUnit::ALL[force],
            torque_unit: TorqueUnit::ALL[torque],
        }
        .scale()
        .unwrap();
        let back = scale.counts(&scale.wrench(&counts));
        for (a, b) in counts.iter().zip(back) {
            prop_assert!((i64::from(*a) - i64::from(b)).abs() <= 1, "{a} -> {b}");
        }
    }

    #[test]
    fn las_frame_decoder_total(bytes in vec(any::<u8>(), 0..300)) {
        if let Ok(frame) = LasFrame::decode(&bytes) {
            prop_assert_eq!(&frame.encode()[..], &bytes[..]);
        }
        let _ = LasRequest::decode(&bytes);
        let _ = LasReply::decode(&bytes);
    }

    #[test]
    fn las_messages_total_on_valid_frames(frame in las_frame(LasFrameKind::Request), reply in las_frame(LasFrameKind::Reply)) {
        if let Ok(request) = LasRequest::from_frame(&frame) {
            prop_assert_eq!(request.id(), frame.id);
        }
        if let Ok(decoded) = LasReply::from_frame(&reply) {
            prop_assert_eq!(decoded.id(), reply.id);
        }
    }

    #[test]
    fn las_frame_round_trip(frame in prop_oneof![las_frame(LasFrameKind::Request), las_frame(LasFrameKind::Reply)]) {
        prop_assert_eq!(LasFrame::decode(&frame.encode()), Ok(frame));
    }

    #[test]
    fn las_request_round_trip(request in las_request()) {
        prop_assert_eq!(LasRequest::decode(&request.encode()), Ok(request));
    }

    #[test]
    fn las_reply_round_trip(reply in las_reply()) {
        prop_assert_eq!(LasReply::decode(&reply.encode()), Ok(reply));
    }

    #[test]
    fn las_stream_decoder_total_and_chunk_invariant(
        bytes in vec(prop_oneof![Just(0x55_u8), Just(0xAA), Just(0x03), any::<u8>()], 0..2000),
        cuts in vec(any::<usize>(), 0..20),
    ) {
        let mut whole = LasFrameDecoder::requests();
        let all = whole.push(&bytes);
        prop_assert!(whole.buffered() < LAS_MAX_FRAME_LEN);
        let mut chunked = LasFrameDecoder::requests();
        let mut pieces = Vec::new();
        for chunk in chunks(&bytes, &cuts) {
            pieces.extend(chunked.push(&chunk));
            prop_assert!(chunked.buffered() < LAS_MAX_FRAME_LEN);
        }
        prop_assert_eq!(summarise(&all), summarise(&pieces));
        // Every byte is in a frame, a checksum error's header byte, garbage, or still buffered.
        let (frames, checksums, garbage) = summarise(&all);
        let framed: usize = frames.iter().map(|f| f.payload.len() + 6).sum();
        prop_assert_eq!(framed + checksums.len() + garbage + whole.buffered(), bytes.len());
    }

    #[test]
    fn las_stream_decoder_finds_every_frame_in_garbage(
        pieces in vec((vec(any::<u8>().prop_filter("no header byte", |b| *b != 0x55 && *b != 0xAA), 0..40),
                       las_frame(LasFrameKind::Request)), 1..8),
        tail in vec(any::<u8>().prop_filter("no header byte", |b| *b != 0x55 && *b != 0xAA), 0..40),
        cuts in vec(any::<usize>(), 0..30),
    ) {
        let mut stream = Vec::new();
        let mut expected = Vec::new();
        let mut garbage = tail.len();
        for (noise, frame) in &pieces {
            stream.extend_from_slice(noise);
            stream.extend_from_slice(&frame.encode());
            expected.push(frame.clone());
            garbage += noise.len();
        }
        stream.extend_from_slice(&tail);
        let mut decoder = LasFrameDecoder::requests();
        let mut events = Vec::new();
        for chunk in chunks(&stream, &cuts) {
            events.extend(decoder.push(&chunk));
        }
        let (frames, checksums, skipped) = summarise(&events);
        prop_assert_eq!(frames, expected);
        prop_assert!(checksums.is_empty());
        prop_assert_eq!(skipped, garbage);
    }

    #[test]
    fn sequence_identities_hold_for_any_input(sequences in vec(any::<u32>(), 1..200)) {
        let mut tracker = SequenceTracker::new();
        for &sequence in &sequences {
            let _ = tracker.observe(sequence);
        }
        let c = tracker.counters();
        prop_assert_eq!(c.received + c.garbage, sequences.len() as u64);
        prop_assert_eq!(c.received, 1 + c.advanced + c.duplicated + c.reordered);
        prop_assert!(c.recovered <= c.reordered && c.recovered <= c.lost);
        let span = tracker.head().unwrap().wrapping_sub(tracker.first().unwrap());
        prop_assert_eq!(u64::from(span), (c.advanced + c.lost) % (1 << 32));
    }

    #[test]
    fn sequence_counters_add_up(
        start_before_wrap in 0..150_u32,
        len in 1..300_u32,
        kept in vec(any::<bool>(), 300),
        jitter in vec(0..24_u32, 300),
        duplicates in vec((0..300_usize, 0..16_usize), 0..40),
    ) {
        // Sequences start before 2^32 and wrap; the first is kept, first in place.
        let first = u32::MAX - start_before_wrap;
        let offsets: Vec<u32> = (0..len).filter(|&k| k == 0 || kept[k as usize]).collect();
        // Local reordering: each moves back by less than 24 places.
        let mut order: Vec<(u32, u32)> = offsets.iter().map(|&k| (if k == 0 { 0 } else { k + jitter[k as usize] }, k)).collect();
        order.sort_unstable();
        let mut arrivals: Vec<u32> = order.into_iter().map(|(_, k)| k).collect();
        // Duplicates: a copy re-sent shortly after the original, while still within the
        // tracker's window of the head (beyond it a copy cannot be told from a late arrival).
        for &(which, delay) in &duplicates {
            let at = which % arrivals.len();
            let copy = arrivals[at];
            let to = (at + 1 + delay).min(arrivals.len());
            let head = arrivals[..to].iter().copied().max().unwrap_or(copy);
            if head - copy < SequenceTracker::WINDOW {
                arrivals.insert(to, copy);
            }
        }

        let mut tracker = SequenceTracker::new();
        for (n, &k) in arrivals.iter().enumerate() {
            let class = tracker.observe(first.wrapping_add(k));
            prop_assert_eq!(n == 0, class == SequenceClass::First);
        }
        let c = tracker.counters();
        let distinct = offsets.len() as u64;
        let highest = u64::from(*offsets.last().unwrap());
        prop_assert_eq!(c.received, arrivals.len() as u64);
        prop_assert_eq!(c.duplicated, c.received - distinct);
        prop_assert_eq!(c.recovered, c.reordered);
        prop_assert_eq!(c.lost - c.recovered, highest + 1 - distinct);
        prop_assert_eq!(c.received, 1 + c.advanced + c.duplicated + c.reordered);
        prop_assert_eq!(tracker.head(), Some(first.wrapping_add(highest as u32)));
        if len > start_before_wrap + 1 && highest > u64::from(start_before_wrap) {
            prop_assert!(tracker.head().unwrap() < first, "the stream wrapped");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Device URLs come from the command line: any text is a value or an error naming the URL.
    #[test]
    fn device_url_parsers_total(text in ".{0,80}", tail in "[a-z_=&?0-9.e/-]{0,60}") {
        use vena_hw::driver::{parse_las_url, parse_netft_url};
        for url in [text.clone(), format!("las:///dev/{tail}"), format!("netft://h:1{tail}")] {
            if let Err(e) = parse_las_url(&url) {
                prop_assert!(e.to_string().starts_with(&url));
            }
            if let Err(e) = parse_netft_url(&url) {
                prop_assert!(e.to_string().starts_with(&url));
            }
        }
    }

    /// What a feed URL says is what the driver is configured with.
    #[test]
    fn feed_url_round_trip(
        baud in 1..4_000_000_u32,
        id in 0..255_u8,
        counts_per_mm in 1.0..1000.0_f64,
        stroke_mm in 1.0..30.0_f64,
        speed in 0.01..10_000.0_f64,
    ) {
        use vena_hw::driver::parse_las_url;
        let url = format!(
            "las:///dev/ttyUSB0?baud={baud}&id={id}&counts_per_mm={counts_per_mm}\
             &stroke_mm={stroke_mm}&speed_raw_per_mm_s={speed}"
        );
        match parse_las_url(&url) {
            Ok((path, c)) => {
                prop_assert_eq!(path, "/dev/ttyUSB0");
                prop_assert_eq!(
                    (c.baud, c.las.id, c.las.counts_per_mm, c.las.stroke_mm, c.las.speed_raw_per_mm_s),
                    (baud, id, counts_per_mm, stroke_mm, speed)
                );
            }
            // Refused only when the stroke does not fit the 16-bit position.
            Err(e) => prop_assert!(
                (counts_per_mm * stroke_mm).round() > f64::from(i16::MAX),
                "{}", e
            ),
        }
    }
}
