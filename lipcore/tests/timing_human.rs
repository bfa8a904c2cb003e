//! Audio-only syllable timing on real human recordings.
//!
//! 1. `../shared/data/human-speech/chao1922/` (Y. R. Chao's 1922 phonograph records, one male
//!    voice reading words, with hand-placed syllable intervals; see its README). Skipped, with
//!    a printed reason, when `../shared` is absent. Each word (the syllables between two `sil`
//!    intervals) is one comma-separated item of the text. A syllable's true onset is its
//!    label's start, or the start of the unlabelled interval right before it inside a word (a
//!    stop closure or weak initial): forced aligners count those with the syllable, and so
//!    does the segmenter. Asserted: every syllable inside its recording's speech, and a median
//!    and p90 onset error that would catch a regression (the figures are printed, overall and
//!    by where the syllable starts: first in a word after an aspirated initial or any other,
//!    inside a word after a vowel, after a nasal coda, see `Boundary` for why they differ;
//!    and by half of the set, the even- and the odd-numbered words of each recording, so that
//!    a change made looking at one half can be checked on the other).
//! 2. `LIPBENCH_REAL_DIR=DIR` (optional, for development): every `DIR/ID.wav` with a
//!    `DIR/ID.lab` of tone-numbered pinyin (THCHS-30 style, words separated by spaces).
//!    No boundaries, so only what the text and the audio alone can tell: that the first
//!    syllable starts and the last ends inside the speech (printed, with the syllable
//!    confidences and the run's diagnostics).

use lipcore::audio::decode_wav;
use lipcore::syllable::{PauseKind, Transcript, TranscriptItem};
use lipcore::timing::{SourceAudio, TimingConfig, TimingSource, time};
use lipcore_testkit::material;
use lipcore_testkit::onsets::{print_detail, syllable};

/// Where a syllable of `chao1922` starts, for the breakdown of the errors: the labels follow
/// a forced aligner's convention (the consonant's start) only inside words after a syllable
/// without a nasal coda. Before a word the labeller's `sil` holds the aspiration of p t k q
/// c ch (the label starts at the vowel, where an aligner starts at the release), and after
/// a nasal coda the unlabelled stretch read as the next syllable's initial holds the coda
/// too (an aligner gives the coda to its own syllable).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Boundary {
    WordInitialAspirated,
    WordInitial,
    Internal,
    AfterNasal,
}

impl Boundary {
    fn describe(self) -> &'static str {
        match self {
            Boundary::WordInitialAspirated => "first in a word, aspirated (p t k q c ch)",
            Boundary::WordInitial => "first in a word, any other initial",
            Boundary::Internal => "inside a word, after a vowel",
            Boundary::AfterNasal => "inside a word, after a nasal coda",
        }
    }
}

/// An interval of a TextGrid's first tier.
#[derive(Debug, Clone)]
struct Interval {
    start_s: f64,
    end_s: f64,
    text: String,
}

fn intervals(textgrid: &str) -> Vec<Interval> {
    let mut out = Vec::new();
    let mut cur: (Option<f64>, Option<f64>) = (None, None);
    for line in textgrid.lines().map(str::trim) {
        let value = |l: &str| l.split('=').nth(1).map(|v| v.trim().to_string());
        if line.starts_with("xmin") {
            cur.0 = value(line).and_then(|v| v.parse().ok());
        } else if line.starts_with("xmax") {
            cur.1 = value(line).and_then(|v| v.parse().ok());
        } else if line.starts_with("text")
            && let (Some(a), Some(b)) = cur
        {
            let t = value(line).unwrap_or_default();
            out.push(Interval {
                start_s: a,
                end_s: b,
                text: t.trim_matches('"').to_string(),
            });
        }
    }
    out
}

/// A transcript of words, each a list of pinyin syllables, separated by commas.
fn transcript(words: &[Vec<String>]) -> Transcript {
    let mut items = Vec::new();
    let mut position = 0;
    for (w, word) in words.iter().enumerate() {
        if w > 0 {
            items.push(TranscriptItem::Pause {
                kind: PauseKind::Short,
                position,
            });
            position += 1;
        }
        for s in word {
            items.push(TranscriptItem::Syllable(syllable(s, position)));
            position += 1;
        }
    }
    Transcript {
        items,
        diagnostics: vec![],
    }
}

/// The labeller's tones: 6 is the neutral tone (5 for lipbench), 5 the old entering tone
/// (a full tone).
fn modern(label: &str) -> String {
    if let Some(stem) = label.strip_suffix('6') {
        format!("{stem}5")
    } else if let Some(stem) = label.strip_suffix('5') {
        format!("{stem}4")
    } else {
        label.to_string()
    }
}

#[test]
fn chao1922_onsets() {
    let Some(shared) = material::shared_dir("chao1922_onsets") else {
        return;
    };
    let names = material::chao1922_wavs(&shared);
    let config = TimingConfig::default();
    let mut all = Vec::new();
    let mut by_kind: std::collections::BTreeMap<Boundary, Vec<f64>> = Default::default();
    let mut by_half: [Vec<f64>; 2] = Default::default();
    for wav in names {
        let name = wav.file_name().unwrap().to_string_lossy().to_string();
        let grid = std::fs::read_to_string(wav.with_extension("TextGrid")).unwrap();
        let ivs = intervals(&grid);
        let mut words: Vec<Vec<String>> = vec![vec![]];
        let mut onsets = Vec::new();
        let mut kinds = Vec::new();
        // Which half of the set each syllable is in: its word's index in the recording, even
        // or odd.
        let mut halves = Vec::new();
        for (k, iv) in ivs.iter().enumerate() {
            match iv.text.as_str() {
                "sil" => {
                    if !words.last().unwrap().is_empty() {
                        words.push(vec![]);
                    }
                }
                "" => {}
                label => {
                    let before = words.last().unwrap().last();
                    halves.push((words.len() - 1) % 2);
                    kinds.push(match before {
                        None if ["p", "t", "k", "q", "c", "ch"]
                            .contains(&syllable(label, 0).initial.as_str()) =>
                        {
                            Boundary::WordInitialAspirated
                        }
                        None => Boundary::WordInitial,
                        Some(p)
                            if p.trim_end_matches(|c: char| c.is_ascii_digit())
                                .ends_with('n')
                                || p.trim_end_matches(|c: char| c.is_ascii_digit())
                                    .ends_with("ng") =>
                        {
                            Boundary::AfterNasal
                        }
                        Some(_) => Boundary::Internal,
                    });
                    words.last_mut().unwrap().push(modern(label));
                    let closure = k
                        .checked_sub(1)
                        .map(|j| &ivs[j])
                        .filter(|p| p.text.is_empty() && k >= 2 && ivs[k - 2].text != "sil");
                    onsets.push(closure.map_or(iv.start_s, |p| p.start_s));
                }
            }
        }
        words.retain(|w| !w.is_empty());
        let spoken: Vec<&Interval> = ivs
            .iter()
            .filter(|i| !i.text.is_empty() && i.text != "sil")
            .collect();
        let first_s = spoken.first().unwrap().start_s;
        let last_end_s = spoken.last().unwrap().end_s;
        let audio = decode_wav(&name, &std::fs::read(&wav).unwrap()).unwrap();
        let u = time(
            &transcript(&words),
            TimingSource::Audio(SourceAudio {
                source_name: &name,
                audio: &audio,
            }),
            &config,
        )
        .unwrap();
        assert_eq!(u.syllables.len(), onsets.len(), "{name}");
        let errors: Vec<f64> = u
            .syllables
            .iter()
            .zip(&onsets)
            .map(|(s, t)| (s.start_s - t).abs() * 1000.0)
            .collect();
        if std::env::var_os("LIPBENCH_SEG_DETAIL").is_some() {
            let truth: Vec<Option<f64>> = onsets.iter().copied().map(Some).collect();
            print_detail(&u, &truth);
        }
        let (median, p90) = material::median_p90(&errors);
        println!(
            "{name:<40} {:>3} syl  median {median:6.1} ms  p90 {p90:6.1} ms  worst {:6.0} ms",
            errors.len(),
            errors.iter().copied().fold(0.0, f64::max)
        );
        for (kind, e) in kinds.iter().zip(&errors) {
            by_kind.entry(*kind).or_default().push(*e);
        }
        for (half, e) in halves.iter().zip(&errors) {
            if let Some(h) = by_half.get_mut(*half) {
                h.push(*e);
            }
        }
        let first = u.syllables.first().unwrap();
        let last = u.syllables.last().unwrap();
        assert!(
            first.start_s > first_s - 0.1 && last.end_s < last_end_s + 0.3,
            "{name}: syllables outside the speech"
        );
        all.extend(errors);
    }
    for (kind, e) in &by_kind {
        let (m, p) = material::median_p90(e);
        println!(
            "  {:<44} {:>3} syl  median {m:5.1} ms  p90 {p:5.1} ms",
            kind.describe(),
            e.len()
        );
    }
    for (half, e) in ["even", "odd"].iter().zip(&by_half) {
        let (m, p) = material::median_p90(e);
        println!(
            "  {:<44} {:>3} syl  median {m:5.1} ms  p90 {p:5.1} ms",
            format!("{half}-numbered words of each recording"),
            e.len()
        );
    }
    let (median, p90) = material::median_p90(&all);
    println!(
        "chao1922 overall {} syllables  median {median:.1} ms  p90 {p90:.1} ms",
        all.len()
    );
    // Regression guards at the figures reached (median 23 ms, p90 86 ms on 171 syllables;
    // inside words after a syllable without a nasal coda, the boundaries labelled as a
    // forced aligner places them, 15 / 63 ms): not yet issue 10's bar of 30 / 60 ms overall,
    // most of the p90 being the labels' conventions (see `Boundary`).
    assert!(
        median <= 26.0 && p90 <= 90.0,
        "median {median:.1} p90 {p90:.1}"
    );
}

#[test]
fn real_continuous_speech_counts_and_edges() {
    let Some(dir) = std::env::var_os("LIPBENCH_REAL_DIR").map(std::path::PathBuf::from) else {
        println!("skipping real_continuous_speech_counts_and_edges: LIPBENCH_REAL_DIR not set");
        return;
    };
    let config = TimingConfig::default();
    let mut labs: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension()? == "lab").then_some(p)
        })
        .collect();
    labs.sort();
    for lab in labs {
        let text = std::fs::read_to_string(&lab).unwrap();
        let words: Vec<Vec<String>> = text
            .split_whitespace()
            .map(|w| {
                let mut out = Vec::new();
                let mut cur = String::new();
                for c in w.chars() {
                    cur.push(c);
                    if c.is_ascii_digit() {
                        out.push(std::mem::take(&mut cur));
                    }
                }
                out
            })
            .collect();
        let flat: Vec<Vec<String>> = vec![words.concat()];
        let wav = lab.with_extension("wav");
        let name = wav.file_name().unwrap().to_string_lossy().to_string();
        let audio = decode_wav(&name, &std::fs::read(&wav).unwrap()).unwrap();
        let u = time(
            &transcript(&flat),
            TimingSource::Audio(SourceAudio {
                source_name: &name,
                audio: &audio,
            }),
            &config,
        )
        .unwrap();
        let first = u.syllables.first().unwrap();
        let last = u.syllables.last().unwrap();
        let low: Vec<String> = u
            .syllables
            .iter()
            .filter(|s| s.confidence < 0.5)
            .map(|s| format!("{}@{:.2}", s.syllable.pinyin, s.start_s))
            .collect();
        println!(
            "{name:<32} {:>3} syl  speech {:.3}–{:.3} of {:.3} s  mean confidence {:.2}  low: {}",
            u.syllables.len(),
            first.start_s,
            last.end_s,
            u.duration_s,
            u.syllables.iter().map(|s| s.confidence).sum::<f64>() / u.syllables.len() as f64,
            low.join(" ")
        );
        if std::env::var_os("LIPBENCH_SEG_DETAIL").is_some() {
            for s in &u.syllables {
                println!(
                    "  {:<8} {:7.3}–{:7.3} confidence {:.2}",
                    s.syllable.pinyin, s.start_s, s.end_s, s.confidence
                );
            }
        }
        for d in &u.diagnostics {
            println!("  diagnostic: {}", d.message);
        }
    }
}
