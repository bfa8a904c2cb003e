#![no_main]
//! `lipcore::text::read` (the text front end) on arbitrary UTF-8 with the default `TextConfig`.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = lipcore::text::read(text, &lipcore::text::TextConfig::default());
});
