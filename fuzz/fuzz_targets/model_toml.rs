#![no_main]
//! `sim::model::HeadModel::from_toml_str` (head model TOML → validated model) on arbitrary UTF-8.
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = sim::model::HeadModel::from_toml_str("fuzz.toml", text);
});
