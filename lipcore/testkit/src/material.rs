//! Shared test material: the paper's four sentences as timed utterances, the espeak-ng speech
//! test set and transcripts built from its manifest (so the timing tests pin the timing stage
//! alone, without the text front end), and helpers.

use std::path::{Path, PathBuf};

use lipcore::syllable::{
    Pause, PauseKind, SlotRule, Syllable, TimedSyllable, Transcript, TranscriptItem, Utterance,
};
use lipcore::viseme::VisemeId::{self, *};

/// One syllable: text, pinyin, visemes.
pub type Spec = (&'static str, &'static str, &'static [VisemeId]);

/// S1 一个大西瓜.
pub const S1: &[Spec] = &[
    ("一", "yi1", &[V11I]),
    ("个", "ge4", &[V4Gkh, V10E]),
    ("大", "da4", &[V3D, V8A]),
    ("西", "xi1", &[V5Jqx, V11I]),
    ("瓜", "gua1", &[V4Gkh, V12U, V8A]),
];
/// S2 师傅喝绿茶.
pub const S2: &[Spec] = &[
    ("师", "shi1", &[V7Zh, V11I]),
    ("傅", "fu5", &[V2F, V12U]),
    ("喝", "he1", &[V4Gkh, V10E]),
    ("绿", "lv4", &[V3D, V13V]),
    ("茶", "cha2", &[V7Zh, V8A]),
];
/// S3 爸爸买白菜.
pub const S3: &[Spec] = &[
    ("爸", "ba4", &[V1Bpm, V8A]),
    ("爸", "ba5", &[V1Bpm, V8A]),
    ("买", "mai3", &[V1Bpm, V14Ai]),
    ("白", "bai2", &[V1Bpm, V14Ai]),
    ("菜", "cai4", &[V6Zcs, V14Ai]),
];
/// S4 自己做早餐.
pub const S4: &[Spec] = &[
    ("自", "zi4", &[V6Zcs, V11I]),
    ("己", "ji3", &[V5Jqx, V11I]),
    ("做", "zuo4", &[V6Zcs, V12U, V9O]),
    ("早", "zao3", &[V6Zcs, V8A]),
    ("餐", "can1", &[V6Zcs, V8A]),
];

/// The four sentences with their names.
pub const SENTENCES: [(&str, &[Spec]); 4] = [("S1", S1), ("S2", S2), ("S3", S3), ("S4", S4)];

/// A timed utterance: `lead_s` of silence, then the syllables with the given durations
/// back to back, then `tail_s` of silence. Slots by the default slot rule; the leading and
/// trailing silences are pauses.
pub fn timed(specs: &[Spec], durations_s: &[f64], lead_s: f64, tail_s: f64) -> Utterance {
    let rule = SlotRule::default();
    let mut t = lead_s;
    let mut syllables = Vec::new();
    for (i, (text, pinyin, visemes)) in specs.iter().enumerate() {
        let d = durations_s[i % durations_s.len()];
        syllables.push(TimedSyllable {
            syllable: Syllable {
                text: text.to_string(),
                position: i,
                pinyin: pinyin.to_string(),
                initial: String::new(),
                final_: String::new(),
                visemes: visemes.to_vec(),
                lang: Default::default(),
            },
            start_s: t,
            end_s: t + d,
            slots: rule.slots(visemes, t, t + d),
            confidence: 1.0,
        });
        t += d;
    }
    let mut pauses = Vec::new();
    if lead_s > 0.0 {
        pauses.push(Pause {
            start_s: 0.0,
            end_s: lead_s,
        });
    }
    if tail_s > 0.0 {
        pauses.push(Pause {
            start_s: t,
            end_s: t + tail_s,
        });
    }
    Utterance {
        syllables,
        pauses,
        diagnostics: Vec::new(),
        duration_s: t + tail_s,
    }
}

/// A sentence spoken at a plausible pace: 0.3 s of leading silence, syllables of 0.2 s with
/// some variation and a lengthened final syllable, 0.4 s of trailing silence. Every time is a
/// whole number of 60 FPS frames so that frame counts are exact.
pub fn sentence(specs: &[Spec]) -> Utterance {
    let n = specs.len();
    let durations: Vec<f64> = (0..n)
        .map(|i| {
            if i + 1 == n {
                0.3
            } else {
                [0.2, 0.2 + 1.0 / 60.0, 0.2 - 1.0 / 60.0][i % 3]
            }
        })
        .collect();
    timed(specs, &durations, 0.3, 0.4)
}

/// A smooth synthetic RMS envelope for an utterance at `fps`: silence-level noise floor, a
/// rise and fall over each syllable, quieter toward the sentence end.
pub fn envelope(utterance: &Utterance, fps: f64) -> Vec<f64> {
    let n = (utterance.duration_s * fps + 1e-9).floor() as usize + 1;
    (0..n)
        .map(|i| {
            let t = i as f64 / fps;
            let mut e = 1e-4;
            for (k, s) in utterance.syllables.iter().enumerate() {
                if t >= s.start_s && t < s.end_s {
                    let x = (t - s.start_s) / (s.end_s - s.start_s);
                    let loudness = 0.3 * (1.0 - 0.1 * k as f64);
                    e += loudness * (std::f64::consts::PI * x).sin().powf(0.5);
                }
            }
            e
        })
        .collect()
}

/// The repository root (this crate is `lipcore/testkit/` in it).
pub fn repository() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Locates `../shared` (the reference material beside the repository), honouring
/// `LIPBENCH_SHARED`; `None` (with a printed reason) when it is absent.
pub fn shared_dir(test: &str) -> Option<std::path::PathBuf> {
    let path = std::env::var_os("LIPBENCH_SHARED")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| repository().join("../shared"));
    if path.is_dir() {
        Some(path)
    } else {
        println!("skipping {test}: {} not found", path.display());
        None
    }
}

/// The WAV files of `../shared`'s real human recordings (`data/human-speech/chao1922`), sorted
/// by name; each has its hand-placed `TextGrid` beside it.
pub fn chao1922_wavs(shared: &std::path::Path) -> Vec<PathBuf> {
    let dir = shared.join("data/human-speech/chao1922");
    let mut wavs: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension()? == "wav").then_some(p)
        })
        .collect();
    wavs.sort();
    wavs
}

/// Reads every file of a directory as `(path, bytes)`, sorted by name.
pub fn read_dir(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| (p.display().to_string(), std::fs::read(&p).unwrap()))
        .collect();
    files.sort();
    files
}

/// `tests/data/speech` at the repository root.
pub fn speech_dir() -> PathBuf {
    repository().join("tests/data/speech")
}

/// `scenarios/audio` at the repository root.
pub fn scenario_dir() -> PathBuf {
    repository().join("scenarios/audio")
}

/// One row of an `index.tsv` written by `tools/espeak-timing/regenerate.sh`.
#[derive(Debug, Clone)]
pub struct Clip {
    /// The clip's name: `ID.wav`, `ID.json`.
    pub id: String,
    /// `dev`, `heldout`, `scenario`, ….
    pub set: String,
    /// The text, punctuation included.
    pub hanzi: String,
    /// Its pinyin with tone digits, as espeak-ng was given it (SSML included).
    pub pinyin: String,
    /// The WAV's sample rate, Hz.
    pub sample_rate_hz: u32,
    /// The WAV's sample format (`pcm16`, …).
    pub format: String,
    /// The WAV's channel count.
    pub channels: u16,
    /// Spoken syllables.
    pub syllables: usize,
    /// Length of the WAV, s.
    pub duration_s: f64,
}

/// Reads `dir/index.tsv`.
pub fn clips(dir: &std::path::Path) -> Vec<Clip> {
    let text = std::fs::read_to_string(dir.join("index.tsv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split('\t').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|line| {
            let f: Vec<&str> = line.split('\t').collect();
            Clip {
                id: f[col("id")].to_string(),
                set: f[col("set")].to_string(),
                hanzi: f[col("hanzi")].to_string(),
                pinyin: f[col("pinyin")].to_string(),
                sample_rate_hz: f[col("sample_rate_hz")].parse().unwrap(),
                format: f[col("format")].to_string(),
                channels: f[col("channels")].parse().unwrap(),
                syllables: f[col("syllables")].parse().unwrap(),
                duration_s: f[col("duration_s")].parse().unwrap(),
            }
        })
        .collect()
}

fn is_han(c: char) -> bool {
    matches!(c, '\u{4E00}'..='\u{9FFF}' | '\u{3400}'..='\u{4DBF}')
}

/// The pinyin syllables of a manifest pinyin string (SSML and punctuation dropped).
pub fn pinyin_syllables(pinyin: &str) -> Vec<String> {
    let mut without_ssml = String::new();
    let mut in_tag = false;
    for c in pinyin.chars() {
        match c {
            '<' => in_tag = true,
            '>' => in_tag = false,
            _ if !in_tag => without_ssml.push(c),
            _ => {}
        }
    }
    without_ssml
        .split(|c: char| !c.is_ascii_alphanumeric())
        .filter(|s| !s.is_empty())
        .map(str::to_string)
        .collect()
}

/// A rough initial → viseme mapping, enough for slot tests (the real one is the front end's).
fn visemes(pinyin: &str) -> Vec<VisemeId> {
    let initial = match pinyin.chars().next() {
        Some('b' | 'p' | 'm') => Some(VisemeId::V1Bpm),
        Some('f') => Some(VisemeId::V2F),
        Some('d' | 't' | 'n' | 'l') => Some(VisemeId::V3D),
        Some('g' | 'k' | 'h') => Some(VisemeId::V4Gkh),
        Some('j' | 'q' | 'x' | 'y') => Some(VisemeId::V5Jqx),
        Some('z' | 'c' | 's')
            if !pinyin.starts_with("zh")
                && !pinyin.starts_with("ch")
                && !pinyin.starts_with("sh") =>
        {
            Some(VisemeId::V6Zcs)
        }
        Some('z' | 'c' | 's' | 'r') => Some(VisemeId::V7Zh),
        Some('w') => Some(VisemeId::V12U),
        _ => None,
    };
    let nucleus = if pinyin.contains('a') {
        VisemeId::V8A
    } else if pinyin.contains('o') {
        VisemeId::V9O
    } else if pinyin.contains('e') {
        VisemeId::V10E
    } else if pinyin.contains('u') {
        VisemeId::V12U
    } else {
        VisemeId::V11I
    };
    initial
        .into_iter()
        .chain(std::iter::once(nucleus))
        .collect()
}

/// A transcript for `hanzi` read as `pinyin`: one syllable per Han character, a pause per
/// punctuation mark (`，、；：` short, `。！？` long).
pub fn transcript(hanzi: &str, pinyin: &str) -> Transcript {
    let readings = pinyin_syllables(pinyin);
    let mut readings = readings.into_iter();
    let mut items = Vec::new();
    for (position, c) in hanzi.chars().enumerate() {
        if is_han(c) {
            let reading = readings
                .next()
                .expect("more Han characters than pinyin syllables");
            let initial = [
                "zh", "ch", "sh", "b", "p", "m", "f", "d", "t", "n", "l", "g", "k", "h", "j", "q",
                "x", "r", "z", "c", "s",
            ]
            .into_iter()
            .find(|i| reading.starts_with(i))
            .unwrap_or("");
            let toneless = reading.trim_end_matches(|c: char| c.is_ascii_digit());
            items.push(TranscriptItem::Syllable(Syllable {
                text: c.to_string(),
                position,
                pinyin: reading.clone(),
                initial: initial.to_string(),
                final_: toneless[initial.len()..].to_string(),
                visemes: visemes(&reading),
                lang: Default::default(),
            }));
        } else if "，、；：,;:".contains(c) {
            items.push(TranscriptItem::Pause {
                kind: PauseKind::Short,
                position,
            });
        } else if "。！？.!?".contains(c) {
            items.push(TranscriptItem::Pause {
                kind: PauseKind::Long,
                position,
            });
        }
    }
    assert!(
        readings.next().is_none(),
        "more pinyin syllables than Han characters"
    );
    Transcript {
        items,
        diagnostics: vec![],
    }
}

/// One entry of a boundary file.
#[derive(Debug, Clone, serde::Deserialize)]
pub struct Truth {
    /// The syllable as written (empty for a silence entry).
    pub text: String,
    /// Its start, s.
    pub start_s: f64,
    /// Its end, s.
    pub end_s: f64,
}

/// The spoken entries of `dir/ID.json`.
pub fn truth(dir: &std::path::Path, id: &str) -> Vec<Truth> {
    let bytes = std::fs::read(dir.join(format!("{id}.json"))).unwrap();
    let all: Vec<Truth> = serde_json::from_slice(&bytes).unwrap();
    all.into_iter().filter(|t| !t.text.is_empty()).collect()
}

/// Median and 90th percentile (nearest rank) of `values`.
pub fn median_p90(values: &[f64]) -> (f64, f64) {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() as f64 - 1.0) * q).round() as usize];
    (at(0.5), at(0.9))
}
