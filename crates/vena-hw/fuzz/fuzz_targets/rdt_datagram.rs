//! Any bytes as an RDT datagram and as an RDT request: decode, and re-encode what decodes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use vena_hw::netft::{RdtRecord, RdtRequest, SequenceTracker, decode_datagram, encode_datagram};

fuzz_target!(|data: &[u8]| {
    if let Ok(decoded) = decode_datagram(data) {
        assert_eq!(decoded.len() * 36, data.len());
        let mut backwards: Vec<RdtRecord> = decoded.clone().rev().collect();
        backwards.reverse();
        let records: Vec<RdtRecord> = decoded.collect();
        assert_eq!(records, backwards);
        assert_eq!(encode_datagram(&records), data);
        let mut tracker = SequenceTracker::new();
        for record in &records {
            let _ = tracker.observe(record.rdt_sequence);
        }
    }
    if let Ok(request) = RdtRequest::decode(data) {
        assert_eq!(request.encode(), data);
    }
});
