//! Image decoding and spot detection on arbitrary bytes: never a panic, bounded cost.
//! Seeds: the images of `fixtures/` and `../shared/realdata/` (see `fuzz/run.sh`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use spotcal::spots::{Detector, DetectorConfig, Frame, Polarity};

fuzz_target!(|data: &[u8]| {
    let Ok(frame) = Frame::decode(data) else {
        return;
    };
    // Decoded frames are bounded by the decoder's allocation limit; keep the fuzzer's
    // iterations short by skipping the largest.
    if frame.width() * frame.height() > 1 << 22 {
        return;
    }
    for polarity in [Polarity::Bright, Polarity::Dark] {
        if let Ok(d) = Detector::new(DetectorConfig::default().polarity(polarity)) {
            let _ = d.detect(&frame);
        }
    }
});
