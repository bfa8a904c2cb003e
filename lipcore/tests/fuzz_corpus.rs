//! The fuzz corpora (`fuzz/corpus/<target>/`, minimised with `cargo fuzz cmin`) and the inputs
//! that once failed (`fuzz/regressions/<target>/`), fed through the same entry points as the
//! fuzz targets in `fuzz/fuzz_targets/`: a bounded, deterministic run of the fuzzers in every
//! `cargo test`. Each input must return (`Ok` or a typed error) without panicking. A missing
//! directory is skipped with a printed reason (a crate published without the fuzz tree).
//!
//! Keep each `feed_*` in step with its fuzz target.

use std::path::{Path, PathBuf};

use lipcore::library::{LibraryOptions, VisemeLibrary};
use lipcore::text::TextConfig;
use lipcore::timing::TimingFile;

/// Every file of `fuzz/corpus/<target>` and `fuzz/regressions/<target>`, sorted by path.
fn inputs(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz");
    let mut found = Vec::new();
    for dir in ["corpus", "regressions"] {
        let dir = root.join(dir).join(target);
        let Ok(entries) = std::fs::read_dir(&dir) else {
            println!("skipped {}: no such directory", dir.display());
            continue;
        };
        for entry in entries {
            let path = entry.expect("directory entry").path();
            if path.is_file() {
                let bytes = std::fs::read(&path).expect("readable corpus file");
                found.push((path, bytes));
            }
        }
    }
    found.sort();
    println!("{target}: {} inputs", found.len());
    found
}

/// Feeds every input of `target` to `feed`, naming the file of a panic.
fn check(target: &str, feed: impl Fn(&[u8])) {
    for (path, bytes) in inputs(target) {
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| feed(&bytes)));
        assert!(outcome.is_ok(), "{target}: {} panicked", path.display());
    }
}

fn feed_wav(data: &[u8]) {
    let _ = lipcore::audio::decode_wav("fuzz.wav", data);
}

fn feed_livelink_csv(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let options = lipcore::livelink::ParseOptions::default();
    if let Ok(capture) = lipcore::livelink::parse("fuzz.csv", text, &options) {
        let _ = capture.gap_mask(60.0);
        let _ = capture.resample(60.0);
    }
}

fn feed_timing_json(data: &[u8]) {
    let _ = TimingFile::from_json("fuzz.json", data);
    let _ = TimingFile::parse("fuzz.json", data, None);
}

fn feed_timing_textgrid(data: &[u8]) {
    let _ = TimingFile::from_textgrid("fuzz.TextGrid", data, None);
    let _ = TimingFile::from_textgrid("fuzz.TextGrid", data, Some("words"));
    let _ = TimingFile::parse("fuzz.TextGrid", data, None);
}

fn feed_text(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = lipcore::text::read(text, &TextConfig::default());
}

const VISEME_FILES: [&str; 14] = [
    "V1_BPM.csv",
    "V2_F.csv",
    "V3_D.csv",
    "V4_GKH.csv",
    "V5_JQX.csv",
    "V6_ZCS.csv",
    "V7_ZH.csv",
    "V8_A.csv",
    "V9_O.csv",
    "V10_E.csv",
    "V11_I.csv",
    "V12_U.csv",
    "V13_V.csv",
    "V14_AI.csv",
];

/// The first byte picks which of the project's 14 viseme files the rest replaces.
fn feed_library_csv(own: &[(String, Vec<u8>)], data: &[u8]) {
    let Some((&pick, contents)) = data.split_first() else {
        return;
    };
    let replaced = usize::from(pick) % own.len();
    let files: Vec<(&str, &[u8])> = own
        .iter()
        .enumerate()
        .map(|(i, (name, bytes))| {
            let bytes = if i == replaced {
                contents
            } else {
                bytes.as_slice()
            };
            (name.as_str(), bytes)
        })
        .collect();
    if let Ok(library) = VisemeLibrary::load("fuzz", &files, &LibraryOptions::default()) {
        for viseme in library.visemes() {
            let _ = viseme.sample(0.5);
            let _ = viseme.peak();
        }
    }
}

#[test]
fn wav_corpus() {
    check("wav", feed_wav);
}

#[test]
fn livelink_csv_corpus() {
    check("livelink_csv", feed_livelink_csv);
}

#[test]
fn timing_json_corpus() {
    check("timing_json", feed_timing_json);
}

#[test]
fn timing_textgrid_corpus() {
    check("timing_textgrid", feed_timing_textgrid);
}

#[test]
fn text_corpus() {
    check("text", feed_text);
}

#[test]
fn library_csv_corpus() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../visemes");
    let own: Vec<(String, Vec<u8>)> = VISEME_FILES
        .iter()
        .map(|name| {
            let bytes = std::fs::read(dir.join(name)).expect("the project's viseme file");
            (name.to_string(), bytes)
        })
        .collect();
    check("library_csv", |data| feed_library_csv(&own, data));
}

/// The minimised input of a finding, from `fuzz/regressions/<target>/<name>`.
fn regression(target: &str, name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../fuzz/regressions")
        .join(target)
        .join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn livelink_error(name: &str) -> lipcore::livelink::LiveLinkError {
    let text = regression("livelink_csv", name);
    let options = lipcore::livelink::ParseOptions::default();
    lipcore::livelink::parse(name, &text, &options).expect_err("rejected")
}

/// Issue 16 (fuzzing, `livelink_csv`): two rows a day apart made `Capture::resample` at 60 Hz
/// allocate 5 million poses (1.1 GB); now a capture longer than two hours is an error naming the
/// row.
#[test]
fn issue_16_livelink_rows_hours_apart_are_rejected() {
    let err = livelink_error("oom_hours_apart.csv");
    assert!(
        matches!(
            err,
            lipcore::livelink::LiveLinkError::TooLong { row: 3, .. }
        ),
        "{err}"
    );
    assert!(
        err.to_string()
            .contains("line 3: timecode 23:59:59:00 is 86399 s after"),
        "{err}"
    );
}

/// Issue 16 (fuzzing, `livelink_csv`): 81 rows whose timecodes go back more than 12 hours
/// every other row (each counted as crossing midnight: 40 days) made `resample` ask for 3.6 GB.
#[test]
fn issue_16_livelink_repeated_midnights_are_rejected() {
    let err = livelink_error("oom_midnight_again_and_again.csv");
    assert!(
        matches!(
            err,
            lipcore::livelink::LiveLinkError::TooLong { row: 3, .. }
        ),
        "{err}"
    );
}

/// Issue 16 (review of the `livelink_csv` runs, which build without overflow checks): an hours
/// field of 10^16 overflowed `u64` in `parse_timecode` (a panic in debug builds); now it is not
/// a timecode.
#[test]
fn issue_16_livelink_timecode_hours_overflow_is_an_error() {
    assert_eq!(
        lipcore::livelink::parse_timecode("10000000000000000:00:00:00", 60.0),
        None
    );
    let err = livelink_error("timecode_hours_overflow.csv");
    assert!(
        matches!(
            err,
            lipcore::livelink::LiveLinkError::BadTimecode { row: 2, .. }
        ),
        "{err}"
    );
}
