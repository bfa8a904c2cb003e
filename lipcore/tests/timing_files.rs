//! Timing files at the boundary: JSON and TextGrid in, timed syllables out, or an error that
//! names the file, the entry or line, and the problem. Every committed espeak-ng boundary file
//! doubles as a timing-file input and must reproduce its own times exactly.

use lipcore::audio::Audio;
use lipcore::syllable::{Transcript, Utterance};
use lipcore::timing::{SourceAudio, TimingConfig, TimingFile, TimingSource, time};
use lipcore_testkit::material;

fn transcript() -> Transcript {
    material::transcript("一个大西瓜", "yi2 ge4 da4 xi1 gua1")
}

/// Times `transcript` from a timing file given as text; `Err` carries the message.
fn run(
    name: &str,
    text: &str,
    transcript: &Transcript,
    audio_s: Option<f64>,
) -> Result<Utterance, String> {
    let config = TimingConfig::default();
    let file = TimingFile::parse(name, text.as_bytes(), None).map_err(|e| e.to_string())?;
    let audio = audio_s.map(|s| Audio {
        sample_rate_hz: 16_000,
        samples: vec![0.0; (s * 16_000.0) as usize],
    });
    let source = TimingSource::File {
        file: &file,
        audio: audio.as_ref().map(|a| SourceAudio {
            source_name: "speech.wav",
            audio: a,
        }),
    };
    time(transcript, source, &config).map_err(|e| e.to_string())
}

/// `check(file text, expected (start, end) per syllable)`.
fn check(text: &str, expected: &[(f64, f64)]) {
    let u = run("t.json", text, &transcript(), None).unwrap();
    let got: Vec<(f64, f64)> = u.syllables.iter().map(|s| (s.start_s, s.end_s)).collect();
    assert_eq!(got.len(), expected.len(), "{got:?}");
    for (g, e) in got.iter().zip(expected) {
        assert!(
            (g.0 - e.0).abs() < 1e-9 && (g.1 - e.1).abs() < 1e-9,
            "{got:?} vs {expected:?}"
        );
    }
}

/// `check_error(file name, text, fragments the message must contain)`.
fn check_error(name: &str, text: &str, fragments: &[&str]) {
    let err = run(name, text, &transcript(), None).unwrap_err();
    for f in fragments {
        assert!(err.contains(f), "`{f}` not in: {err}");
    }
}

#[test]
fn json_per_character() {
    check(
        r#"[{"text": "", "start_s": 0, "end_s": 0.25},
            {"text": "一", "start_s": 0.25, "end_s": 0.46}, {"text": "个", "start_s": 0.46, "end_s": 0.6},
            {"text": "大", "start_s": 0.6, "end_s": 0.8}, {"text": "西", "start_s": 0.8, "end_s": 1.0},
            {"text": "瓜", "start_s": 1.0, "end_s": 1.3}, {"text": "", "start_s": 1.3, "end_s": 1.6}]"#,
        &[
            (0.25, 0.46),
            (0.46, 0.6),
            (0.6, 0.8),
            (0.8, 1.0),
            (1.0, 1.3),
        ],
    );
}

#[test]
fn json_per_word_divides_the_span_in_proportion() {
    // 西瓜 spans two full-tone syllables: halves.
    check(
        r#"[{"text": "一个", "start_s": 0.2, "end_s": 0.6}, {"text": "大", "start_s": 0.6, "end_s": 0.8},
            {"text": "西瓜", "start_s": 0.8, "end_s": 1.4}]"#,
        &[(0.2, 0.4), (0.4, 0.6), (0.6, 0.8), (0.8, 1.1), (1.1, 1.4)],
    );
    // A neutral tone takes 0.6 of a full tone: 师傅 over 0.8 s → 0.5 + 0.3.
    let t = material::transcript("师傅", "shi1 fu5");
    let u = run(
        "w.json",
        r#"[{"text": "师傅", "start_s": 0.0, "end_s": 0.8}]"#,
        &t,
        None,
    )
    .unwrap();
    assert!(
        (u.syllables[0].end_s - 0.5).abs() < 1e-9,
        "{:?}",
        u.syllables
    );
}

#[test]
fn json_pinyin_entries_match_without_tones() {
    for entries in [
        r#"[{"text": "yi2", "start_s": 0.2, "end_s": 0.4}, {"text": "ge", "start_s": 0.4, "end_s": 0.6},
            {"text": "dà", "start_s": 0.6, "end_s": 0.8}, {"text": "xi1 gua1", "start_s": 0.8, "end_s": 1.4}]"#,
        r#"[{"text": "yi2 ge4", "start_s": 0.2, "end_s": 0.6}, {"text": "DA", "start_s": 0.6, "end_s": 0.8},
            {"text": "xīguā", "start_s": 0.8, "end_s": 1.4}]"#,
    ] {
        check(
            entries,
            &[(0.2, 0.4), (0.4, 0.6), (0.6, 0.8), (0.8, 1.1), (1.1, 1.4)],
        );
    }
}

#[test]
fn json_whisper_field_names_and_extra_fields_are_accepted() {
    check(
        r#"[{"word": "一个大", "start": 0.0, "end": 0.6, "probability": 0.9},
            {"word": "西瓜", "start": 0.6, "end": 1.0, "speaker": "A"}]"#,
        &[(0.0, 0.2), (0.2, 0.4), (0.4, 0.6), (0.6, 0.8), (0.8, 1.0)],
    );
}

#[test]
fn whisper_objects_are_read_as_their_words() {
    let words = r#"{"text": "一个大西瓜", "segments": [
        {"start": 0.0, "end": 0.6, "text": "一个大", "words": [
            {"word": "一个", "start": 0.0, "end": 0.4}, {"word": "大", "start": 0.4, "end": 0.6}]},
        {"start": 0.6, "end": 1.0, "text": "西瓜", "words": [{"word": "西瓜", "start": 0.6, "end": 1.0}]}]}"#;
    check(
        words,
        &[(0.0, 0.2), (0.2, 0.4), (0.4, 0.6), (0.6, 0.8), (0.8, 1.0)],
    );
    check(
        r#"{"words": [{"word": "一个大西瓜", "start": 0.0, "end": 1.0}]}"#,
        &[(0.0, 0.2), (0.2, 0.4), (0.4, 0.6), (0.6, 0.8), (0.8, 1.0)],
    );
    check_error(
        "w.json",
        r#"{"segments": [{"text": "一个大西瓜"}]}"#,
        &["w.json", "segment 1 has no \"words\""],
    );
}

#[test]
fn several_entries_may_make_one_syllable() {
    // An engine that split 瓜 into two timed pieces "gu" + "a".
    check(
        r#"[{"text": "一个大西", "start_s": 0.0, "end_s": 0.8}, {"text": "gu", "start_s": 0.8, "end_s": 0.9},
            {"text": "a", "start_s": 0.9, "end_s": 1.2}]"#,
        &[(0.0, 0.2), (0.2, 0.4), (0.4, 0.6), (0.6, 0.8), (0.8, 1.2)],
    );
}

#[test]
fn pauses_come_from_gaps_and_silence_entries() {
    let t = material::transcript("你好，再见。", "ni3 hao3，zai4 jian4。");
    let text = r#"[{"text": "你", "start_s": 0.3, "end_s": 0.5}, {"text": "好", "start_s": 0.5, "end_s": 0.7},
        {"text": "sil", "start_s": 0.7, "end_s": 0.76}, {"text": "再", "start_s": 0.76, "end_s": 1.0},
        {"text": "见", "start_s": 1.03, "end_s": 1.3}, {"text": "。", "start_s": 1.3, "end_s": 1.5}]"#;
    let u = run("p.json", text, &t, None).unwrap();
    let pauses: Vec<(f64, f64)> = u.pauses.iter().map(|p| (p.start_s, p.end_s)).collect();
    // Leading silence, the marked 60 ms silence, not the unmarked 30 ms gap, the trailing one.
    assert_eq!(pauses, vec![(0.0, 0.3), (0.7, 0.76), (1.3, 1.5)]);
    assert_eq!(u.duration_s, 1.5);
    // With audio the utterance lasts as long as the audio.
    let u = run("p.json", text, &t, Some(2.0)).unwrap();
    assert_eq!(u.duration_s, 2.0);
    assert_eq!(
        u.pauses.last().map(|p| (p.start_s, p.end_s)),
        Some((1.3, 2.0))
    );
}

#[test]
fn slots_follow_the_rule() {
    let u = run(
        "s.json",
        r#"[{"text": "一个大西瓜", "start_s": 0.0, "end_s": 1.0}]"#,
        &transcript(),
        None,
    )
    .unwrap();
    for s in &u.syllables {
        assert_eq!(s.slots.len(), s.syllable.visemes.len());
        assert_eq!(s.slots.first().unwrap().start_s, s.start_s);
        assert_eq!(s.slots.last().unwrap().end_s, s.end_s);
    }
    // 个 = g + e: the initial takes 20 %.
    let ge = &u.syllables[1];
    assert!((ge.slots[0].end_s - (ge.start_s + 0.2 * (ge.end_s - ge.start_s))).abs() < 1e-12);
}

#[test]
fn mismatches_name_the_entry_and_the_syllable() {
    check_error(
        "timing.json",
        r#"[{"text": "一", "start_s": 0, "end_s": 0.1}, {"text": "个", "start_s": 0.1, "end_s": 0.2},
            {"text": "大", "start_s": 0.2, "end_s": 0.3}, {"text": "瓜", "start_s": 0.3, "end_s": 0.4}]"#,
        &["timing.json: entry 4 `瓜` does not match syllable 4 `西` (text position 3)"],
    );
    check_error(
        "timing.json",
        r#"[{"text": "一个大", "start_s": 0, "end_s": 0.3}]"#,
        &[
            "timing.json: the entries end before syllable 4 `西` (text position 3)",
            "1 spoken entries cover only the first 3",
        ],
    );
    check_error(
        "timing.json",
        r#"[{"text": "一个大西瓜", "start_s": 0, "end_s": 0.5}, {"text": "们", "start_s": 0.5, "end_s": 0.6}]"#,
        &["timing.json: entry 2 `们`", "only 5"],
    );
    check_error(
        "timing.json",
        r#"[{"text": "yi ge da xi hua", "start_s": 0, "end_s": 1}]"#,
        &["entry 1"],
    );
}

#[test]
fn bad_numbers_and_order_are_errors() {
    let cases: [(&str, &[&str]); 10] = [
        (
            r#"[{"text": "一", "start_s": 0.5, "end_s": 0.5}]"#,
            &["b.json: entry 1", "start must be before the end"],
        ),
        (
            r#"[{"text": "一", "start_s": -0.1, "end_s": 0.5}]"#,
            &["entry 1", "before 0"],
        ),
        (
            r#"[{"text": "一", "start_s": 1e999, "end_s": 2}]"#,
            &["b.json: line 1", "invalid JSON"],
        ),
        (
            r#"[{"text": "一", "start_s": "0", "end_s": 2}]"#,
            &["entry 1", "`start_s` must be a number"],
        ),
        (
            r#"[{"text": "一", "end_s": 2}]"#,
            &["entry 1", "missing `start_s`"],
        ),
        (
            r#"[{"start_s": 0, "end_s": 2}]"#,
            &["entry 1", "missing `text`"],
        ),
        (r#"[1]"#, &["entry 1", "expected an object"]),
        (
            r#"{"text": "一"}"#,
            &["b.json: line 1", "expected an array", "\"segments\""],
        ),
        (
            r#""一""#,
            &["b.json: line 1: not a timing file", "TextGrid"],
        ),
        (
            r#"[{"text": "一", "start_s": 0, "end_s": 0.5}, {"text": "个", "start_s": 0.4, "end_s": 0.6}]"#,
            &["b.json: entry 2 (`个`) starts at 0.4 s, before the previous entry ends (0.5 s)"],
        ),
    ];
    for (text, fragments) in cases {
        check_error("b.json", text, fragments);
    }
    check_error(
        "b.json",
        "[{\"text\": \"一\",\n \"start_s\": 0,\n",
        &["b.json: line 3", "invalid JSON"],
    );
}

#[test]
fn entries_must_lie_inside_the_audio() {
    let text = r#"[{"text": "一个大西瓜", "start_s": 0.1, "end_s": 1.0}]"#;
    assert!(
        run("a.json", text, &transcript(), Some(0.98)).is_ok(),
        "within the tolerance"
    );
    let err = run("a.json", text, &transcript(), Some(0.9)).unwrap_err();
    assert!(
        err.contains("a.json: entry 1") && err.contains("speech.wav (0.900 s)"),
        "{err}"
    );
}

/// A long-format TextGrid with a `phones` tier before the `words` tier, as MFA writes it.
fn long_textgrid(words: &[(&str, f64, f64)]) -> String {
    let mut s = String::from(
        "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0 \nxmax = 1.6 \ntiers? <exists> \nsize = 2 \nitem []: \n",
    );
    s.push_str("    item [1]:\n        class = \"IntervalTier\" \n        name = \"phones\" \n        xmin = 0 \n        xmax = 1.6 \n        intervals: size = 1 \n        intervals [1]:\n            xmin = 0 \n            xmax = 1.6 \n            text = \"x\" \n");
    s.push_str(&format!(
        "    item [2]:\n        class = \"IntervalTier\" \n        name = \"words\" \n        xmin = 0 \n        xmax = 1.6 \n        intervals: size = {} \n",
        words.len()
    ));
    for (k, (text, a, b)) in words.iter().enumerate() {
        s.push_str(&format!(
            "        intervals [{}]:\n            xmin = {a} \n            xmax = {b} \n            text = \"{text}\" \n",
            k + 1
        ));
    }
    s
}

/// The same grid in the short format, `words` tier only, with a point tier after it.
fn short_textgrid(words: &[(&str, f64, f64)]) -> String {
    let mut s = String::from(
        "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n0\n1.6\n<exists>\n2\n\"IntervalTier\"\n\"words\"\n0\n1.6\n",
    );
    s.push_str(&format!("{}\n", words.len()));
    for (text, a, b) in words {
        s.push_str(&format!("{a}\n{b}\n\"{text}\"\n"));
    }
    s.push_str("\"TextTier\"\n\"events\"\n0\n1.6\n1\n0.5\n\"click\"\n");
    s
}

const WORDS: [(&str, f64, f64); 5] = [
    ("", 0.0, 0.2),
    ("一个", 0.2, 0.6),
    ("大", 0.6, 0.8),
    ("西瓜", 0.8, 1.4),
    ("sil", 1.4, 1.6),
];

#[test]
fn textgrids_long_and_short_read_the_words_tier() {
    for text in [long_textgrid(&WORDS), short_textgrid(&WORDS)] {
        let u = run("a.TextGrid", &text, &transcript(), None).unwrap();
        let got: Vec<(f64, f64)> = u.syllables.iter().map(|s| (s.start_s, s.end_s)).collect();
        let want = [(0.2, 0.4), (0.4, 0.6), (0.6, 0.8), (0.8, 1.1), (1.1, 1.4)];
        for (g, w) in got.iter().zip(want) {
            assert!(
                (g.0 - w.0).abs() < 1e-9 && (g.1 - w.1).abs() < 1e-9,
                "{got:?}"
            );
        }
        assert_eq!(u.duration_s, 1.6);
    }
}

#[test]
fn textgrid_in_utf16_with_bom_and_tier_by_name() {
    let text = long_textgrid(&WORDS);
    let utf16: Vec<u8> = [0xFF, 0xFE]
        .into_iter()
        .chain(text.encode_utf16().flat_map(u16::to_le_bytes))
        .collect();
    let file = TimingFile::parse("u.TextGrid", &utf16, None).unwrap();
    assert_eq!(file.entries.len(), 5);
    let phones = TimingFile::parse("u.TextGrid", text.as_bytes(), Some("phones")).unwrap();
    assert_eq!(phones.entries.len(), 1);
    let err = TimingFile::parse("u.TextGrid", text.as_bytes(), Some("syllables"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("u.TextGrid: no interval tier `syllables`; interval tiers: `phones`, `words`"),
        "{err}"
    );
}

#[test]
fn textgrid_errors_name_the_line() {
    let good = long_textgrid(&WORDS);
    // Line of the interval `西瓜`'s xmin, as the mismatch error quotes it.
    let t = material::transcript("一个大冬瓜", "yi2 ge4 da4 dong1 gua1");
    let err = run("m.TextGrid", &good, &t, None).unwrap_err();
    let line = good.lines().position(|l| l.contains("xmin = 0.8")).unwrap() + 1;
    assert!(
        err.contains(&format!(
            "m.TextGrid: line {line} (interval 4) `西瓜` does not match syllable 4 `冬`"
        )),
        "{err}"
    );

    let truncated = &good[..good.len() - 40];
    let err = TimingFile::parse("t.TextGrid", truncated.as_bytes(), None)
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("t.TextGrid: line ") && err.contains("truncated"),
        "{err}"
    );

    let backwards = long_textgrid(&[("一个", 0.2, 0.6), ("大", 0.5, 0.8)]);
    let err = TimingFile::parse("b.TextGrid", backwards.as_bytes(), None)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("b.TextGrid: line ")
            && err.contains("(interval 2)")
            && err.contains("before the previous entry ends"),
        "{err}"
    );

    for (text, fragment) in [
        (
            "File type = \"ooTextFile\"\nObject class = \"Pitch 1\"\n",
            "line 2: object class is \"Pitch 1\"",
        ),
        ("File type", "line 1: the file ends where the file type"),
        ("hello", "line 1: not a timing file"),
        (
            "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n0\n1\n<exists>\n1\n\"IntervalTier\"\n\"w\"\n0\n1\nx\n",
            "line 11: the file ends",
        ),
        (
            "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n0\n1\n<exists>\n1\n\"Bogus\"\n",
            "unknown tier class \"Bogus\"",
        ),
        (
            "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n0\n1\n<absent>\n",
            "no interval tier",
        ),
    ] {
        let err = TimingFile::parse("e.TextGrid", text.as_bytes(), None)
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("e.TextGrid: ") && err.contains(fragment),
            "`{fragment}` not in {err}"
        );
    }
}

#[test]
fn every_committed_boundary_file_reproduces_itself() {
    for dir in [material::speech_dir(), material::scenario_dir()] {
        for clip in material::clips(&dir) {
            let name = format!("{}.json", clip.id);
            let bytes = std::fs::read(dir.join(&name)).unwrap();
            let t = material::transcript(&clip.hanzi, &clip.pinyin);
            let wav = format!("{}.wav", clip.id);
            let audio =
                lipcore::audio::decode_wav(&wav, &std::fs::read(dir.join(&wav)).unwrap()).unwrap();
            let file = TimingFile::parse(&name, &bytes, None).unwrap();
            let source = TimingSource::File {
                file: &file,
                audio: Some(SourceAudio {
                    source_name: &wav,
                    audio: &audio,
                }),
            };
            let u = time(&t, source, &TimingConfig::default()).unwrap();
            let truth = material::truth(&dir, &clip.id);
            assert_eq!(u.syllables.len(), truth.len(), "{name}");
            for (s, tr) in u.syllables.iter().zip(&truth) {
                assert_eq!(
                    (s.start_s, s.end_s),
                    (tr.start_s, tr.end_s),
                    "{name} {}",
                    tr.text
                );
            }
            assert_eq!(u.duration_s, audio.duration_s(), "{name}");
            // Pauses: exactly the file's silence entries (espeak's are all ≥ 0.1 s or marked).
            let all: Vec<material::Truth> = serde_json::from_slice(&bytes).unwrap();
            // The trailing silence runs to the end of the audio (the file's last time is rounded
            // at espeak-ng's rate).
            let mut silences: Vec<(f64, f64)> = all
                .iter()
                .filter(|e| e.text.is_empty())
                .map(|e| (e.start_s, e.end_s))
                .collect();
            if let Some(last) = silences.last_mut() {
                assert!((last.1 - audio.duration_s()).abs() < 1e-3, "{name}");
                last.1 = audio.duration_s();
            }
            let pauses: Vec<(f64, f64)> = u.pauses.iter().map(|p| (p.start_s, p.end_s)).collect();
            assert_eq!(pauses, silences, "{name}");
        }
    }
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    const CHARS: [(&str, &str); 8] = [
        ("一", "yi1"),
        ("个", "ge4"),
        ("大", "da4"),
        ("西", "xi1"),
        ("瓜", "gua1"),
        ("妈", "ma1"),
        ("的", "de5"),
        ("绿", "lv4"),
    ];

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
            let _ = TimingFile::parse("x", &bytes, None);
            let mut prefixed = b"File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n".to_vec();
            prefixed.extend_from_slice(&bytes);
            let _ = TimingFile::parse("x", &prefixed, None);
            let mut json = b"[{\"text\": ".to_vec();
            json.extend_from_slice(&bytes);
            let _ = TimingFile::parse("x", &json, None);
        }

        /// Any grouping of the syllables into timed words, as Hanzi or pinyin, gives each word's
        /// span to its syllables (divided inside the word) and keeps the invariants.
        #[test]
        fn any_word_grouping_times_every_syllable(
            picks in proptest::collection::vec(0usize..8, 1..30),
            cuts in proptest::collection::vec(any::<bool>(), 30),
            as_pinyin in proptest::collection::vec(any::<bool>(), 30),
            gaps in proptest::collection::vec(0.0f64..0.3, 30),
        ) {
            let hanzi: String = picks.iter().map(|&k| CHARS[k].0).collect();
            let pinyin: Vec<&str> = picks.iter().map(|&k| CHARS[k].1).collect();
            let t = material::transcript(&hanzi, &pinyin.join(" "));
            let mut entries = Vec::new();
            let mut word: Vec<usize> = Vec::new();
            let mut time_s = 0.1;
            let mut words = Vec::new();
            for (i, &k) in picks.iter().enumerate() {
                word.push(k);
                if cuts[i] || i + 1 == picks.len() {
                    let text: String = if as_pinyin[i] {
                        word.iter().map(|&k| CHARS[k].1).collect::<Vec<_>>().join(" ")
                    } else {
                        word.iter().map(|&k| CHARS[k].0).collect()
                    };
                    let end = time_s + 0.2 * word.len() as f64;
                    entries.push(format!(r#"{{"text": "{text}", "start_s": {time_s}, "end_s": {end}}}"#));
                    words.push((time_s, end, word.len()));
                    time_s = end + gaps[i];
                    word.clear();
                }
            }
            let u = run("p.json", &format!("[{}]", entries.join(", ")), &t, None).unwrap();
            prop_assert_eq!(u.syllables.len(), picks.len());
            let mut k = 0;
            for (start, end, len) in words {
                let first = &u.syllables[k];
                let last = &u.syllables[k + len - 1];
                prop_assert!((first.start_s - start).abs() < 1e-9 && (last.end_s - end).abs() < 1e-9);
                for pair in u.syllables[k..k + len].windows(2) {
                    prop_assert!(pair[0].end_s == pair[1].start_s && pair[0].end_s > pair[0].start_s);
                }
                k += len;
            }
        }
    }
}
