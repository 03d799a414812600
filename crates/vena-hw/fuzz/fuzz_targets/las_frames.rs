//! Any bytes, cut into chunks by the first byte, through both stream decoders (`feed`, the
//! drivers' path without allocation); every frame that comes out re-encodes to itself, and its
//! request or reply (if any) too.
#![no_main]

use libfuzzer_sys::fuzz_target;
use vena_hw::las::{LAS_MAX_FRAME_LEN, LasConfig, LasFrame, LasFrameDecoder, LasReply, LasRequest};

fuzz_target!(|data: &[u8]| {
    let Some((&step, stream)) = data.split_first() else { return };
    let step = usize::from(step).max(1);
    let config = LasConfig::default();
    for mut decoder in [LasFrameDecoder::requests(), LasFrameDecoder::replies()] {
        for chunk in stream.chunks(step) {
            decoder.feed(chunk, |event| {
                let Ok(frame) = event else { return };
                let bytes = frame.encode();
                assert_eq!(LasFrame::decode(&bytes), Ok(frame.clone()));
                if let Ok(request) = LasRequest::from_frame(&frame) {
                    let _ = config.commands(&request);
                    assert_eq!(LasRequest::decode(&request.encode()), Ok(request));
                }
                if let Ok(reply) = LasReply::from_frame(&frame) {
                    assert_eq!(LasReply::decode(&reply.encode()), Ok(reply));
                }
            });
            assert!(decoder.buffered() < LAS_MAX_FRAME_LEN);
        }
        let _ = decoder.reset();
    }
    let _ = LasFrame::decode(stream);
});
