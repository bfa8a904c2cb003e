#![no_main]
//! `lipcore::audio::decode_wav` on arbitrary bytes.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = lipcore::audio::decode_wav("fuzz.wav", data);
});
