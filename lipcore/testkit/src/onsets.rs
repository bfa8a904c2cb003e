//! Scoring audio-only syllable timing against reference boundaries: what the chao1922 test
//! (`tests/timing_human.rs`) and the development evaluation on real continuous speech
//! (`examples/timing_real.rs`) share.
//!
//! - [`INITIALS`], [`split_initial`], [`syllable`]: a pinyin syllable as the timing stage
//!   sees it (its initial decides the boundary kind), built without the text front end.
//! - [`syllables_from_phones`]: a forced aligner's phone tier grouped into syllables (an
//!   initial with the final after it, or a final alone), as its syllable onsets.
//! - [`Score`]: per syllable onset errors, and the syllables placed in the reference's
//!   non-speech; [`print_detail`] prints one utterance syllable by syllable.

use lipcore::syllable::{Syllable, Utterance};
use lipcore::timing::TimingEntry;

/// The pinyin initials, two-letter ones first (so `zh` is found before `z`).
pub const INITIALS: [&str; 21] = [
    "zh", "ch", "sh", "b", "p", "m", "f", "d", "t", "n", "l", "g", "k", "h", "j", "q", "x", "r",
    "z", "c", "s",
];

/// A pinyin syllable's initial (empty for a zero initial) and its toneless final.
pub fn split_initial(pinyin: &str) -> (&str, &str) {
    let initial = INITIALS
        .into_iter()
        .find(|i| pinyin.starts_with(i))
        .unwrap_or("");
    let toneless = pinyin.trim_end_matches(|c: char| c.is_ascii_digit());
    (initial, toneless.get(initial.len()..).unwrap_or(""))
}

/// A syllable for a tone-numbered pinyin reading at `position`, with a placeholder viseme
/// (timing reads only the initial and final).
pub fn syllable(pinyin: &str, position: usize) -> Syllable {
    let (initial, final_) = split_initial(pinyin);
    Syllable {
        text: pinyin.to_string(),
        position,
        pinyin: pinyin.to_string(),
        initial: initial.to_string(),
        final_: final_.to_string(),
        visemes: vec![lipcore::viseme::VisemeId::V8A],
        lang: Default::default(),
    }
}

/// Whether a reference label marks non-speech: [`TimingEntry::is_silence`]'s labels, and
/// `NULL` and `#` (how some aligners and SPPAS mark it).
pub fn is_non_speech(entry: &TimingEntry) -> bool {
    entry.is_silence() || matches!(entry.text.trim(), "NULL" | "#" | "<unk>" | "spn")
}

/// A forced aligner's phone tier (initials and finals, as Mandarin aligners label them)
/// grouped into syllables: `(start_s, end_s)` of each. A phone that is an initial starts a
/// syllable and the final after it joins it; any other phone after a final starts a
/// zero-initial syllable.
pub fn syllables_from_phones(phones: &[TimingEntry]) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut after_initial = false;
    for p in phones {
        if is_non_speech(p) {
            after_initial = false;
            continue;
        }
        let label = p.text.trim().trim_end_matches(|c: char| c.is_ascii_digit());
        let is_initial = INITIALS.contains(&label);
        match out.last_mut() {
            Some(last) if after_initial => last.1 = p.end_s,
            _ => out.push((p.start_s, p.end_s)),
        }
        after_initial = is_initial;
    }
    out
}

/// How an utterance's syllables compare with reference onsets.
#[derive(Debug, Clone, Default)]
pub struct Score {
    /// Each syllable's onset error against its reference onset, ms (absolute).
    pub errors_ms: Vec<f64>,
    /// Syllables whose middle lies in the reference's non-speech (a silence at least
    /// [`NON_SPEECH_MIN_S`] long, or before the first or after the last speech).
    pub in_non_speech: usize,
}

/// The shortest reference silence that counts as non-speech for [`Score::in_non_speech`], s
/// (shorter ones are stop closures and aligner jitter).
pub const NON_SPEECH_MIN_S: f64 = 0.1;

impl Score {
    /// Scores `u` against `onsets` (one per syllable, in order; the two lengths must match)
    /// and the reference's entries (for its non-speech).
    pub fn new(u: &Utterance, onsets: &[f64], reference: &[TimingEntry]) -> Score {
        assert_eq!(u.syllables.len(), onsets.len(), "syllable counts differ");
        let errors_ms = u
            .syllables
            .iter()
            .zip(onsets)
            .map(|(s, t)| (s.start_s - t).abs() * 1000.0)
            .collect();
        Score {
            errors_ms,
            in_non_speech: count_in_non_speech(u, reference),
        }
    }
}

/// How many of `u`'s syllables have their middle in the reference's non-speech (see
/// [`Score::in_non_speech`]).
pub fn count_in_non_speech(u: &Utterance, reference: &[TimingEntry]) -> usize {
    u.syllables
        .iter()
        .filter(|s| in_non_speech(0.5 * (s.start_s + s.end_s), reference))
        .count()
}

/// Whether time `t` lies in the reference's non-speech (see [`Score::in_non_speech`]).
pub fn in_non_speech(t: f64, reference: &[TimingEntry]) -> bool {
    let speech: Vec<&TimingEntry> = reference.iter().filter(|e| !is_non_speech(e)).collect();
    let (Some(first), Some(last)) = (speech.first(), speech.last()) else {
        return true;
    };
    if t < first.start_s || t > last.end_s {
        return true;
    }
    reference.iter().any(|e| {
        is_non_speech(e) && e.end_s - e.start_s >= NON_SPEECH_MIN_S && e.start_s < t && t < e.end_s
    })
}

/// Prints `u` syllable by syllable against `onsets` (`None` where there is no reference
/// onset), with its diagnostics and pauses.
pub fn print_detail(u: &Utterance, onsets: &[Option<f64>]) {
    for (s, t) in u.syllables.iter().zip(onsets) {
        match t {
            Some(t) => println!(
                "  {:<8} true {t:7.3}  got {:7.3}–{:7.3}  error {:6.0} ms  confidence {:.2}",
                s.syllable.pinyin,
                s.start_s,
                s.end_s,
                (s.start_s - t).abs() * 1000.0,
                s.confidence
            ),
            None => println!(
                "  {:<8}               got {:7.3}–{:7.3}                    confidence {:.2}",
                s.syllable.pinyin, s.start_s, s.end_s, s.confidence
            ),
        }
    }
    for d in &u.diagnostics {
        println!("  diagnostic: {}", d.message);
    }
    for p in &u.pauses {
        println!("  pause {:.3}–{:.3}", p.start_s, p.end_s);
    }
}
