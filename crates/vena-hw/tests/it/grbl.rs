//! The Grbl codec's properties: every reply encodes to a line that decodes back the same;
//! any bytes split into lines and parsed never panic and give the same whatever the chunks.

use proptest::prelude::*;
use vena_hw::grbl::{GrblReply, GrblState, GrblStatus, MAX_LINE_LEN, PinState};
use vena_hw::lcr::LineDecoder;

fn state() -> impl Strategy<Value = GrblState> {
    prop_oneof![
        Just(GrblState::Idle),
        proptest::option::of(0..3_u8).prop_map(GrblState::Run),
        (0..2_u8).prop_map(GrblState::Hold),
        Just(GrblState::Jog),
        Just(GrblState::Home),
        proptest::option::of(1..20_u16).prop_map(GrblState::Alarm),
        (0..4_u8).prop_map(GrblState::Door),
        Just(GrblState::Check),
        Just(GrblState::Sleep),
        Just(GrblState::Tool),
    ]
}

fn reply() -> impl Strategy<Value = GrblReply> {
    let status = (
        state(),
        proptest::collection::vec(-999_999_i32..999_999, 1..=6),
        any::<bool>(),
        0..64_u8,
        0..512_u16,
    )
        .prop_map(|(state, milli, machine, limits, control)| {
            GrblReply::Status(GrblStatus {
                state,
                // Grbl prints three decimals: the values it can send.
                position: milli.iter().map(|&m| f64::from(m) / 1000.0).collect(),
                machine,
                pins: PinState { limits, control },
                other: vec!["FS:0,0".into()],
            })
        });
    prop_oneof![
        Just(GrblReply::Ok),
        any::<u16>().prop_map(GrblReply::Error),
        any::<u16>().prop_map(GrblReply::Alarm),
        "[ -~&&[^\\]]]{0,40}".prop_map(GrblReply::Feedback),
        ("1\\.1[a-h]", "\\['\\$' for help\\]").prop_map(|(version, rest)| GrblReply::Banner {
            firmware: "Grbl".into(),
            version,
            rest
        }),
        status,
    ]
}

fn lines(chunks: &[&[u8]]) -> Vec<String> {
    let mut decoder = LineDecoder::new();
    let mut out = Vec::new();
    for chunk in chunks {
        decoder.feed(chunk, |line| {
            out.push(match line {
                Ok(line) => format!("{:?}", GrblReply::decode(line)),
                Err(e) => e.to_string(),
            });
        });
    }
    assert!(decoder.pending() <= MAX_LINE_LEN);
    out
}

proptest! {
    #[test]
    fn every_reply_decodes_back_from_its_line(reply in reply()) {
        let line = reply.encode();
        prop_assert!(line.ends_with("\r\n"));
        let again = GrblReply::decode(line.trim_end_matches('\n').as_bytes());
        prop_assert_eq!(again, Ok(reply));
    }

    #[test]
    fn any_bytes_parse_without_panic_whatever_the_chunks(
        bytes in proptest::collection::vec(any::<u8>(), 0..600),
        cut in 0..600_usize,
    ) {
        let cut = cut.min(bytes.len());
        let whole = lines(&[&bytes]);
        let split = lines(&[&bytes[..cut], &bytes[cut..]]);
        prop_assert_eq!(whole, split);
    }

    #[test]
    fn a_status_with_noise_appended_is_refused_not_misread(
        reply in reply(), noise in "[^\\r\\n>]{1,8}",
    ) {
        if let GrblReply::Status(_) = reply {
            let mut line = reply.encode().trim_end().to_owned();
            line.insert_str(line.len() - 1, &format!("|{noise}"));
            // Either an unknown field kept as is, or a refusal; never a different position.
            if let Ok(GrblReply::Status(s)) = GrblReply::decode(line.as_bytes()) {
                let GrblReply::Status(orig) = &reply else { unreachable!() };
                prop_assert_eq!(&s.position, &orig.position);
            }
        }
    }
}
