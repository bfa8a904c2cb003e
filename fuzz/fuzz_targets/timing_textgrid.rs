#![no_main]
//! `lipcore::timing::TimingFile::from_textgrid` on arbitrary bytes, default tier and a named
//! tier (and `parse`, which sniffs the format).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = lipcore::timing::TimingFile::from_textgrid("fuzz.TextGrid", data, None);
    let _ = lipcore::timing::TimingFile::from_textgrid("fuzz.TextGrid", data, Some("words"));
    let _ = lipcore::timing::TimingFile::parse("fuzz.TextGrid", data, None);
});
