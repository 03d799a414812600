//! Any bytes as the LCR meter's reply stream: split into lines, parse each, and re-encode what
//! parses (it must parse back the same).
#![no_main]

use libfuzzer_sys::fuzz_target;
use vena_hw::lcr::{LineDecoder, MAX_LINE_LEN, Measurement};

fuzz_target!(|data: &[u8]| {
    let mut decoder = LineDecoder::new();
    decoder.feed(data, |line| {
        if let Ok(line) = line {
            assert!(line.len() <= MAX_LINE_LEN);
            if let Ok(m) = Measurement::decode(line) {
                let again = Measurement::decode(m.encode().trim_end().as_bytes());
                assert_eq!(again, Ok(m));
                let _ = m.value("fuzz");
            }
        }
    });
    assert!(decoder.pending() <= MAX_LINE_LEN);
});
