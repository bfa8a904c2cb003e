#![no_main]
//! `lipcore::timing::TimingFile::from_json` on arbitrary bytes (and `parse`, which sniffs the
//! format).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = lipcore::timing::TimingFile::from_json("fuzz.json", data);
    let _ = lipcore::timing::TimingFile::parse("fuzz.json", data, None);
});
