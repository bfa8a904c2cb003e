#![no_main]
//! `lipcore::livelink::parse` (Live Link Face CSV) on arbitrary UTF-8, default options; a
//! capture that parses is also resampled at 60 Hz, as the CLI does.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let options = lipcore::livelink::ParseOptions::default();
    if let Ok(capture) = lipcore::livelink::parse("fuzz.csv", text, &options) {
        let _ = capture.gap_mask(60.0);
        let _ = capture.resample(60.0);
    }
});
