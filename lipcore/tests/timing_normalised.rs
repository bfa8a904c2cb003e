//! Issue 19: timing files match normalised text — a number written out (`三点四十五` for
//! `3:45`), digits for a written-out number, and English words labelled by word.

use lipcore::syllable::Lang;
use lipcore::text::{TextConfig, read};
use lipcore::timing::{TimingConfig, TimingFile, TimingSource, time};

/// Times `text` from the JSON timing file `json`; the syllables' (pinyin, start, end).
fn timed(text: &str, json: &str) -> Result<Vec<(String, f64, f64)>, String> {
    let transcript = read(text, &TextConfig::default()).map_err(|e| e.to_string())?;
    let file = TimingFile::parse("t.json", json.as_bytes(), None).map_err(|e| e.to_string())?;
    let u = time(
        &transcript,
        TimingSource::File {
            file: &file,
            audio: None,
        },
        &TimingConfig::default(),
    )
    .map_err(|e| e.to_string())?;
    Ok(u.syllables
        .iter()
        .map(|s| (s.syllable.pinyin.clone(), s.start_s, s.end_s))
        .collect())
}

fn entries(items: &[(&str, f64, f64)]) -> String {
    let parts: Vec<String> = items
        .iter()
        .map(|(t, a, b)| format!(r#"{{"text": "{t}", "start_s": {a}, "end_s": {b}}}"#))
        .collect();
    format!("[{}]", parts.join(","))
}

#[test]
fn a_number_written_out_matches_its_digits() {
    // One entry per character of the written-out number.
    let json = entries(&[
        ("现", 0.0, 0.2),
        ("在", 0.2, 0.4),
        ("三", 0.4, 0.6),
        ("点", 0.6, 0.8),
        ("四", 0.8, 1.0),
        ("十", 1.0, 1.2),
        ("五", 1.2, 1.4),
    ]);
    let got = timed("现在3:45", &json).unwrap();
    assert_eq!(got.len(), 7);
    assert_eq!(got[2].0, "san1");
    assert!(
        (got[2].1 - 0.4).abs() < 1e-9 && (got[6].2 - 1.4).abs() < 1e-9,
        "{got:?}"
    );
    // Words of the written-out number.
    let json = entries(&[("三点", 0.0, 0.4), ("四十五", 0.4, 1.0)]);
    let got = timed("3:45", &json).unwrap();
    assert_eq!(got.len(), 5);
    assert!((got[1].2 - 0.4).abs() < 1e-9, "{got:?}");
    // The other way round: digits in the file, the number written out in the text.
    let json = entries(&[("3:45", 0.0, 1.0)]);
    assert_eq!(timed("三点四十五", &json).unwrap().len(), 5);
    // Units and phone numbers.
    let json = entries(&[("三", 0.0, 0.2), ("公里", 0.2, 0.6)]);
    assert_eq!(timed("3km", &json).unwrap().len(), 3);
    let json = entries(&[("请", 0.0, 0.2), ("拨打", 0.2, 0.6), ("幺幺零", 0.6, 1.2)]);
    assert_eq!(timed("请拨打110", &json).unwrap().len(), 6);
}

#[test]
fn english_words_match_by_word() {
    let json = entries(&[("打开", 0.0, 0.4), ("WiFi", 0.4, 1.0)]);
    let got = timed("打开WiFi", &json).unwrap();
    assert_eq!(got.len(), 4);
    assert!(
        (got[2].1 - 0.4).abs() < 1e-9 && (got[3].2 - 1.0).abs() < 1e-9,
        "{got:?}"
    );
    let transcript = read("打开WiFi", &TextConfig::default()).unwrap();
    assert!(transcript.syllables().skip(2).all(|s| s.lang == Lang::En));
    // Letters labelled one by one.
    let json = entries(&[("V", 0.0, 0.3), ("I", 0.3, 0.6), ("P", 0.6, 0.9)]);
    assert_eq!(timed("VIP", &json).map(|g| g.len()), Ok(3));
    // A wrong word is still an error.
    let json = entries(&[("打开", 0.0, 0.4), ("蓝牙", 0.4, 1.0)]);
    assert!(timed("打开WiFi", &json).is_err());
}
