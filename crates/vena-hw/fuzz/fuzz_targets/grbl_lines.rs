//! Any bytes as a Grbl controller's reply stream: split into lines, parse each, and re-encode
//! what parses as a reply the controller sends (it must parse back the same).
#![no_main]

use libfuzzer_sys::fuzz_target;
use vena_hw::grbl::{GrblReply, MAX_LINE_LEN};
use vena_hw::lcr::LineDecoder;

fuzz_target!(|data: &[u8]| {
    let mut decoder = LineDecoder::new();
    decoder.feed(data, |line| {
        if let Ok(line) = line {
            assert!(line.len() <= MAX_LINE_LEN);
            if let Ok(reply) = GrblReply::decode(line) {
                // Positions print with three decimals: compare the re-encoded lines.
                let once = reply.encode();
                let again = GrblReply::decode(once.trim_end_matches('\n').as_bytes())
                    .map(|r| r.encode());
                assert_eq!(again, Ok(once));
            }
        }
    });
    assert!(decoder.pending() <= MAX_LINE_LEN);
});
