//! The types that flow between the front end (text → syllables → visemes), the timing stage
//! (syllables → times) and generation (timed visemes → trajectories).

use serde::{Deserialize, Serialize};

use crate::viseme::VisemeId;

/// One spoken syllable, before timing.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Syllable {
    /// The text the syllable was read from: one Han character, a pinyin word, or the digits of
    /// a number it is part of.
    pub text: String,
    /// 0-based position of `text` in the input, counted in Unicode scalar values (`char`s).
    pub position: usize,
    /// Pinyin with a tone digit (`ge4`; `5` is the neutral tone), or without a digit when the
    /// input was pinyin without tones. `ü` is written `v` (`lv4`).
    pub pinyin: String,
    /// The initial as pinyin spells it (`zh`, `b`, …); `""` for a zero-initial syllable.
    pub initial: String,
    /// The final as pinyin spells it after the initial (`uang`, `i`, …).
    #[serde(rename = "final")]
    pub final_: String,
    /// The 1–3 visemes the syllable is articulated with, in order.
    pub visemes: Vec<VisemeId>,
    /// The language the syllable is spoken in: Mandarin, or English (a Latin letter or word
    /// inside Mandarin text, see [`crate::text::latin`]). Serialized only for English
    /// (`"lang": "en"`), so Mandarin syllables read as before.
    #[serde(default, skip_serializing_if = "Lang::is_zh")]
    pub lang: Lang,
}

/// The language of a syllable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Lang {
    /// Mandarin: `pinyin`, `initial` and `final` are pinyin and the visemes follow from them
    /// ([`crate::phonology`]).
    #[default]
    Zh,
    /// English inside Mandarin text: a letter said by its Mandarin-speaker name (`pinyin` is
    /// the name's syllable, `ei` for A), or a syllable of an English word (`pinyin` is its
    /// phones in lower-case ARPAbet without stress, `initial` the onset and `final` the rest:
    /// `w` + `ay`). The visemes come from the phones directly
    /// ([`crate::text::latin`]'s table), not from a pinyin spelling.
    En,
}

impl Lang {
    /// True for Mandarin (the default, not serialized).
    pub fn is_zh(&self) -> bool {
        *self == Lang::Zh
    }
}

/// How long a pause the text asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PauseKind {
    /// Comma-class punctuation (，、,;：…).
    Short,
    /// Sentence-final punctuation (。！？.!?).
    Long,
}

/// One item of a transcript: a syllable, or a pause the text asks for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TranscriptItem {
    /// A syllable to speak.
    Syllable(Syllable),
    /// A pause from punctuation, at its character position.
    Pause {
        /// Short or long.
        kind: PauseKind,
        /// 0-based `char` position of the punctuation in the input.
        position: usize,
    },
}

/// A problem in the input that did not stop the run (a skipped character, say).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Diagnostic {
    /// 0-based `char` position in the input text.
    pub position: usize,
    /// What was found, where (the message names its character or characters), and what was
    /// done about it.
    pub message: String,
}

/// The text front end's output: syllables and pauses in order, and what was skipped.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Transcript {
    /// Syllables and pauses, in spoken order.
    pub items: Vec<TranscriptItem>,
    /// Non-fatal findings, in input order.
    pub diagnostics: Vec<Diagnostic>,
}

impl Transcript {
    /// The syllables alone, in order.
    pub fn syllables(&self) -> impl Iterator<Item = &Syllable> {
        self.items.iter().filter_map(|item| match item {
            TranscriptItem::Syllable(s) => Some(s),
            TranscriptItem::Pause { .. } => None,
        })
    }
}

/// A viseme's share of a syllable's time, in seconds on the utterance's timeline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VisemeSlot {
    /// Which viseme.
    pub viseme: VisemeId,
    /// Start, seconds.
    pub start_s: f64,
    /// End, seconds.
    pub end_s: f64,
}

/// A syllable with its time span and the spans of its visemes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimedSyllable {
    /// The syllable.
    #[serde(flatten)]
    pub syllable: Syllable,
    /// Start of the syllable, seconds.
    pub start_s: f64,
    /// End of the syllable, seconds.
    pub end_s: f64,
    /// The visemes' spans, contiguous from `start_s` to `end_s`.
    pub slots: Vec<VisemeSlot>,
    /// How sure the timing stage is of this span, 0–1: 1 for times from a timing file, 0 for
    /// times from the text alone (a speaking rate), and for times found in the audio the
    /// strength of the evidence for its boundaries and its voiced nucleus.
    #[serde(default)]
    pub confidence: f64,
}

/// A silent span on the utterance's timeline: leading or trailing silence, a pause from
/// punctuation, or a pause found in the audio.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pause {
    /// Start, seconds.
    pub start_s: f64,
    /// End, seconds.
    pub end_s: f64,
}

/// A timed utterance: what generation consumes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Utterance {
    /// Syllables in order, with non-overlapping, increasing spans.
    pub syllables: Vec<TimedSyllable>,
    /// Silent spans between, before and after syllables.
    pub pauses: Vec<Pause>,
    /// Non-fatal findings from the text and timing stages.
    pub diagnostics: Vec<Diagnostic>,
    /// Total length of the utterance (the audio's length when there is audio), seconds.
    pub duration_s: f64,
}

/// The rule that divides a syllable's time among its visemes.
///
/// Acoustically an initial takes under about a fifth of a Mandarin syllable (the paper) and a
/// medial glide about as much again; the nucleus and coda carry the rest. Visually the same
/// proportions hold well enough for slot boundaries, which only methods A and B use directly
/// (C and D blend over the whole syllable).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SlotRule {
    /// Share of the syllable taken by the first of several visemes (an initial, or the glide of
    /// a zero-initial syllable such as `wa`).
    pub first_share: f64,
    /// Share taken by the middle viseme of a three-viseme syllable (a medial glide, as in `gua`).
    pub medial_share: f64,
}

impl Default for SlotRule {
    fn default() -> Self {
        SlotRule {
            first_share: 0.2,
            medial_share: 0.2,
        }
    }
}

impl SlotRule {
    /// Divides `[start_s, end_s]` among `visemes` by this rule. The slots are contiguous and
    /// cover the span exactly; an empty viseme list gives no slots.
    pub fn slots(&self, visemes: &[VisemeId], start_s: f64, end_s: f64) -> Vec<VisemeSlot> {
        let d = end_s - start_s;
        let shares: &[f64] = match visemes.len() {
            0 => &[],
            1 => &[1.0],
            2 => &[self.first_share, 1.0 - self.first_share],
            _ => &[
                self.first_share,
                self.medial_share,
                1.0 - self.first_share - self.medial_share,
            ],
        };
        let mut t = start_s;
        let last = visemes.len().saturating_sub(1).min(2);
        visemes
            .iter()
            .zip(shares)
            .enumerate()
            .map(|(i, (&viseme, share))| {
                let slot_start = t;
                let slot_end = if i == last { end_s } else { t + share * d };
                t = slot_end;
                VisemeSlot {
                    viseme,
                    start_s: slot_start,
                    end_s: slot_end,
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slots_are_contiguous_and_cover_the_syllable() {
        let rule = SlotRule::default();
        for visemes in [
            vec![VisemeId::V8A],
            vec![VisemeId::V1Bpm, VisemeId::V8A],
            vec![VisemeId::V4Gkh, VisemeId::V12U, VisemeId::V8A],
        ] {
            let slots = rule.slots(&visemes, 1.0, 1.5);
            assert_eq!(slots.len(), visemes.len());
            assert_eq!(slots[0].start_s, 1.0);
            assert_eq!(slots.last().unwrap().end_s, 1.5);
            for pair in slots.windows(2) {
                assert_eq!(pair[0].end_s, pair[1].start_s);
            }
        }
        let slots = rule.slots(&[VisemeId::V1Bpm, VisemeId::V8A], 0.0, 1.0);
        assert!((slots[0].end_s - 0.2).abs() < 1e-12);
        assert!(rule.slots(&[], 0.0, 1.0).is_empty());
    }
}
