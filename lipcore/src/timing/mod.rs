//! Timing: a [`Transcript`]'s syllables and pauses placed on the audio's timeline.
//!
//! Three sources, best first (see [`TimingSource`]):
//! 1. **A timing file** ([`TimingFile`]: JSON as ASR and TTS engines emit it, or a Praat
//!    TextGrid as the Montreal Forced Aligner writes it). Its entries are matched to the
//!    transcript's syllables in order (Hanzi text, or pinyin compared without tones); an entry
//!    spanning a word is divided among its syllables. With the audio, times must lie inside it.
//! 2. **The audio alone** ([`segment`]): knowing how many syllables there are and where the text
//!    asks for pauses, the speech is found in the energy envelope and cut into syllables by
//!    dynamic programming over boundary evidence and a duration prior.
//! 3. **Nothing**: the text is spoken at [`TimingConfig::speaking_rate_syl_per_s`], with
//!    punctuation pauses of [`TimingConfig::short_pause_s`] / [`TimingConfig::long_pause_s`].
//!
//! Whatever the source, each syllable's visemes get slots by [`TimingConfig::slot_rule`] and the
//! result is an [`Utterance`]: syllables with non-overlapping, increasing spans, the silent spans
//! between them (leading and trailing silence included), and the transcript's diagnostics with
//! the timing stage's own appended.
//!
//! **Architecture invariant:** like all of `lipcore`, this module reads nothing from disk: files
//! arrive as bytes with the name to quote in errors, audio as an already decoded [`Audio`].

mod file;
mod json;
pub mod segment;
mod text;
mod textgrid;

use serde::{Deserialize, Serialize};

use crate::audio::Audio;
use crate::syllable::{
    Diagnostic, Pause, PauseKind, SlotRule, Syllable, TimedSyllable, Transcript, TranscriptItem,
    Utterance,
};

pub use file::{EntryLocation, TimingEntry, TimingFile, TimingFormat};
pub use segment::SegmentationConfig;

/// Every tunable of the timing stage. Read from TOML/JSON with unknown keys rejected; missing
/// keys take the defaults documented on [`TimingConfig::default`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimingConfig {
    /// Speaking rate for text-only timing: syllables per second of speech, pauses excluded.
    pub speaking_rate_syl_per_s: f64,
    /// Pause for comma-class punctuation in text-only timing, seconds.
    pub short_pause_s: f64,
    /// Pause for sentence-final punctuation in text-only timing, seconds.
    pub long_pause_s: f64,
    /// Silence before the first syllable in text-only timing, seconds.
    pub leading_silence_s: f64,
    /// Silence after the last syllable in text-only timing, seconds.
    pub trailing_silence_s: f64,
    /// Relative duration of a neutral-tone (tone 5) syllable against a full-tone one, used to
    /// divide time in text-only timing and when a timing-file entry spans several syllables.
    pub neutral_tone_weight: f64,
    /// How a syllable's time is divided among its visemes.
    pub slot_rule: SlotRule,
    /// Gaps between syllables in a timing file at least this long become pauses (shorter gaps
    /// stay gaps between syllables unless the file marks them as silence), seconds.
    pub min_pause_s: f64,
    /// How far past the end of the audio a timing-file entry may end (rounding in the
    /// producing tool) before it is an error; such ends are clamped to the audio, seconds.
    pub audio_tolerance_s: f64,
    /// The TextGrid tier to read. `None`: the tier named `words` (or ending in ` - words`, as
    /// the Montreal Forced Aligner names per-speaker tiers), else the first interval tier.
    pub textgrid_tier: Option<String>,
    /// Audio segmentation parameters.
    pub segmentation: SegmentationConfig,
}

impl Default for TimingConfig {
    /// - `speaking_rate_syl_per_s = 4.5`: Mandarin read speech is measured at about 5.2
    ///   syllables per second of speech (Pellegrino, Coupé & Marsico 2011, "A cross-language
    ///   perspective on speech information rate", *Language* 87(3)); a robot speaking clearly
    ///   sits a little below that, and espeak-ng's Mandarin voice at its default rate produces
    ///   4.0–4.8 on our test sentences.
    /// - `short_pause_s = 0.25`, `long_pause_s = 0.5`: typical comma and sentence pauses in
    ///   read Mandarin (commas 0.2–0.3 s, full stops 0.4–0.7 s); long enough for the mouth to
    ///   visibly rest at a full stop.
    /// - `leading_silence_s = trailing_silence_s = 0.2`: time for the mouth to leave and return
    ///   to rest, so the first and last syllables are not cut into the clip's edges.
    /// - `neutral_tone_weight = 0.6`: neutral-tone syllables are about half to two thirds as
    ///   long as full-tone ones in Mandarin.
    /// - `slot_rule`: [`SlotRule::default`] (the initial takes 20 %, the paper's "under ~20 %").
    /// - `min_pause_s = 0.1`: shorter gaps are stop closures and aligner jitter, not pauses.
    /// - `audio_tolerance_s = 0.05`: a few frames of rounding in the producing tool.
    /// - `textgrid_tier = None`: the Montreal Forced Aligner's `words` tier.
    fn default() -> Self {
        TimingConfig {
            speaking_rate_syl_per_s: 4.5,
            short_pause_s: 0.25,
            long_pause_s: 0.5,
            leading_silence_s: 0.2,
            trailing_silence_s: 0.2,
            neutral_tone_weight: 0.6,
            slot_rule: SlotRule::default(),
            min_pause_s: 0.1,
            audio_tolerance_s: 0.05,
            textgrid_tier: None,
            segmentation: SegmentationConfig::default(),
        }
    }
}

impl TimingConfig {
    /// Checks every field is finite and in range; the error names the field.
    pub fn validate(&self) -> Result<(), TimingError> {
        let positive = [
            ("speaking_rate_syl_per_s", self.speaking_rate_syl_per_s),
            ("neutral_tone_weight", self.neutral_tone_weight),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(config_error(field, value, "must be a finite number > 0"));
            }
        }
        let non_negative = [
            ("short_pause_s", self.short_pause_s),
            ("long_pause_s", self.long_pause_s),
            ("leading_silence_s", self.leading_silence_s),
            ("trailing_silence_s", self.trailing_silence_s),
            ("min_pause_s", self.min_pause_s),
            ("audio_tolerance_s", self.audio_tolerance_s),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(config_error(field, value, "must be a finite number ≥ 0"));
            }
        }
        let rule = self.slot_rule;
        let shares_ok = rule.first_share.is_finite()
            && rule.medial_share.is_finite()
            && rule.first_share > 0.0
            && rule.medial_share > 0.0
            && rule.first_share + rule.medial_share < 1.0;
        if !shares_ok {
            return Err(TimingError::Config {
                field: "slot_rule".to_string(),
                message: format!(
                    "first_share {} and medial_share {} must be > 0 with a sum < 1",
                    rule.first_share, rule.medial_share
                ),
            });
        }
        self.segmentation.validate()
    }
}

fn config_error(field: &str, value: f64, rule: &str) -> TimingError {
    TimingError::Config {
        field: field.to_string(),
        message: format!("{value} {rule}"),
    }
}

/// Decoded audio with the name to quote in errors and diagnostics.
#[derive(Debug, Clone, Copy)]
pub struct SourceAudio<'a> {
    /// The file the audio came from (or any label), as errors should name it.
    pub source_name: &'a str,
    /// The audio.
    pub audio: &'a Audio,
}

/// Where the times come from, best first.
#[derive(Debug, Clone, Copy)]
pub enum TimingSource<'a> {
    /// A parsed timing file. With `audio`, every entry must lie inside the audio (within
    /// [`TimingConfig::audio_tolerance_s`]) and the utterance lasts as long as the audio;
    /// without, it lasts until the file's last entry ends.
    File {
        /// The timing file.
        file: &'a TimingFile,
        /// The audio the file describes, if any.
        audio: Option<SourceAudio<'a>>,
    },
    /// The audio alone: segmented into syllables (see [`segment`]).
    Audio(SourceAudio<'a>),
    /// No timing information: the default speaking rate.
    Text,
}

/// What went wrong placing syllables in time. Messages name the file, the entry or line, and
/// the problem.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[allow(missing_docs)] // fields are named for what they hold
pub enum TimingError {
    #[error("the transcript has no syllables to time")]
    NoSyllables,
    #[error("timing configuration: `{field}`: {message}")]
    Config { field: String, message: String },
    #[error("{source_name}: {message}")]
    Encoding {
        source_name: String,
        message: String,
    },
    #[error(
        "{source_name}: line 1: not a timing file: expected JSON (starting with `[` or `{{`) or \
         a Praat TextGrid (starting with `File type = \"ooTextFile\"`)"
    )]
    UnknownFormat { source_name: String },
    #[error("{source_name}: line {line}, column {column}: invalid JSON: {message}")]
    Json {
        source_name: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{source_name}: {location}: {message}")]
    Entry {
        source_name: String,
        location: EntryLocation,
        message: String,
    },
    #[error("{source_name}: line {line}: {message}")]
    TextGrid {
        source_name: String,
        line: usize,
        message: String,
    },
    #[error("{source_name}: {message}")]
    Tier {
        source_name: String,
        message: String,
    },
    #[error(
        "{source_name}: {location} (`{text}`) starts at {start_s} s, before the previous entry \
         ends ({previous_end_s} s): entries must be in time order and must not overlap"
    )]
    Overlap {
        source_name: String,
        location: EntryLocation,
        text: String,
        start_s: f64,
        previous_end_s: f64,
    },
    #[error(
        "{source_name}: {location} (`{text}`) ends at {end_s} s, after the end of \
         {audio_name} ({audio_duration_s:.3} s)"
    )]
    OutsideAudio {
        source_name: String,
        location: EntryLocation,
        text: String,
        end_s: f64,
        audio_name: String,
        audio_duration_s: f64,
    },
    #[error(
        "{source_name}: {location} `{entry_text}` does not match syllable {syllable_number} \
         `{syllable_text}` (text position {position})"
    )]
    Mismatch {
        source_name: String,
        location: EntryLocation,
        entry_text: String,
        syllable_number: usize,
        syllable_text: String,
        position: usize,
    },
    #[error(
        "{source_name}: the entries end before syllable {syllable_number} `{syllable_text}` \
         (text position {position}): the file's {entries} spoken entries cover only the first \
         {covered} syllables"
    )]
    TooFewEntries {
        source_name: String,
        entries: usize,
        covered: usize,
        syllable_number: usize,
        syllable_text: String,
        position: usize,
    },
    #[error(
        "{source_name}: {location} `{entry_text}` and later entries have no syllable: the text \
         has only {syllables}"
    )]
    TooManyEntries {
        source_name: String,
        location: EntryLocation,
        entry_text: String,
        syllables: usize,
    },
    #[error("{source_name}: {message}")]
    Audio {
        source_name: String,
        message: String,
    },
}

/// Places `transcript`'s syllables in time from `source` (see the module documentation).
///
/// Errors: an invalid `config`, a transcript without syllables, a timing file that disagrees
/// with the text or the audio, or audio that holds no speech.
pub fn time(
    transcript: &Transcript,
    source: TimingSource<'_>,
    config: &TimingConfig,
) -> Result<Utterance, TimingError> {
    config.validate()?;
    let syllables: Vec<&Syllable> = transcript.syllables().collect();
    if syllables.is_empty() {
        return Err(TimingError::NoSyllables);
    }
    // Confidence: a timing file's times are taken as given (1), the text's are a guess (0),
    // the audio's carry the segmenter's own per-syllable figure.
    let (timeline, confidence) = match source {
        TimingSource::File { file, audio } => (
            file::timeline(file, &syllables, audio, config)?,
            Confidence::All(1.0),
        ),
        TimingSource::Audio(audio) => {
            let (timeline, each) = segment::timeline(transcript, &syllables, audio, config)?;
            (timeline, Confidence::Each(each))
        }
        TimingSource::Text => (
            text::timeline(transcript, &syllables, config),
            Confidence::All(0.0),
        ),
    };
    Ok(assemble(
        transcript,
        &syllables,
        timeline,
        &confidence,
        config,
    ))
}

/// A source's result before slots are cut: one span per syllable, the pauses, the total length
/// and the source's own diagnostics.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Timeline {
    /// `(start_s, end_s)` per syllable, in order.
    pub spans: Vec<(f64, f64)>,
    /// Silent spans, in time order.
    pub pauses: Vec<Pause>,
    /// Total length, seconds.
    pub duration_s: f64,
    /// Findings of the timing stage.
    pub diagnostics: Vec<Diagnostic>,
}

/// The confidence of every syllable of a timeline.
enum Confidence {
    /// The same for all.
    All(f64),
    /// One per syllable.
    Each(Vec<f64>),
}

fn assemble(
    transcript: &Transcript,
    syllables: &[&Syllable],
    timeline: Timeline,
    confidence: &Confidence,
    config: &TimingConfig,
) -> Utterance {
    let timed = syllables
        .iter()
        .zip(&timeline.spans)
        .enumerate()
        .map(|(i, (syllable, &(start_s, end_s)))| TimedSyllable {
            syllable: (*syllable).clone(),
            start_s,
            end_s,
            slots: config.slot_rule.slots(&syllable.visemes, start_s, end_s),
            confidence: match confidence {
                Confidence::All(c) => *c,
                // One per syllable: segment::timeline gives as many as it is given syllables.
                Confidence::Each(each) => {
                    debug_assert_eq!(each.len(), syllables.len(), "one confidence a syllable");
                    each.get(i).copied().unwrap_or(0.0)
                }
            },
        })
        .collect();
    let mut diagnostics = transcript.diagnostics.clone();
    diagnostics.extend(timeline.diagnostics);
    Utterance {
        syllables: timed,
        pauses: timeline.pauses,
        diagnostics,
        duration_s: timeline.duration_s,
    }
}

/// A pause the text asks for: its kind and the text position of its punctuation.
pub(crate) type AskedPause = Option<(PauseKind, usize)>;

/// The pause the text asks for after each syllable (`None` when none), merging runs of
/// punctuation into the longer kind; also the pause asked for before the first syllable.
pub(crate) fn pauses_after_syllables(transcript: &Transcript) -> (AskedPause, Vec<AskedPause>) {
    let mut before_first = None;
    let mut after: Vec<AskedPause> = Vec::new();
    for item in &transcript.items {
        match item {
            TranscriptItem::Syllable(_) => after.push(None),
            TranscriptItem::Pause { kind, position } => {
                let slot = match after.last_mut() {
                    Some(slot) => slot,
                    None => &mut before_first,
                };
                *slot = Some(match *slot {
                    Some((PauseKind::Long, p)) => (PauseKind::Long, p),
                    Some((PauseKind::Short, p)) if *kind == PauseKind::Short => {
                        (PauseKind::Short, p)
                    }
                    _ => (*kind, *position),
                });
            }
        }
    }
    (before_first, after)
}

/// The relative duration weight of a syllable: [`TimingConfig::neutral_tone_weight`] for a
/// neutral tone (pinyin ending in `5` or `0`), else 1.
pub(crate) fn syllable_weight(syllable: &Syllable, config: &TimingConfig) -> f64 {
    if syllable.pinyin.ends_with('5') || syllable.pinyin.ends_with('0') {
        config.neutral_tone_weight
    } else {
        1.0
    }
}

/// Adds `[start_s, end_s]` to `pauses` when it is not empty.
pub(crate) fn push_pause(pauses: &mut Vec<Pause>, start_s: f64, end_s: f64) {
    if end_s > start_s {
        pauses.push(Pause { start_s, end_s });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_config_is_valid_and_round_trips_through_toml_like_json() {
        let config = TimingConfig::default();
        config.validate().unwrap();
        let json = serde_json::to_string(&config).unwrap();
        let back: TimingConfig = serde_json::from_str(&json).unwrap();
        assert_eq!(back, config);
        let partial: TimingConfig =
            serde_json::from_str(r#"{"speaking_rate_syl_per_s": 5.0}"#).unwrap();
        assert_eq!(partial.speaking_rate_syl_per_s, 5.0);
        assert_eq!(partial.long_pause_s, config.long_pause_s);
        let unknown = serde_json::from_str::<TimingConfig>(r#"{"speaking_rate": 5.0}"#);
        assert!(unknown.unwrap_err().to_string().contains("unknown field"));
    }

    #[test]
    fn invalid_config_names_the_field() {
        type Mutation = fn(&mut TimingConfig);
        let cases: [(Mutation, &str); 4] = [
            (
                |c| c.speaking_rate_syl_per_s = 0.0,
                "speaking_rate_syl_per_s",
            ),
            (|c| c.short_pause_s = f64::NAN, "short_pause_s"),
            (|c| c.slot_rule.first_share = 0.9, "slot_rule"),
            (|c| c.segmentation.hop_s = -1.0, "segmentation.hop_s"),
        ];
        for (mutate, field) in cases {
            let mut config = TimingConfig::default();
            mutate(&mut config);
            let err = config.validate().unwrap_err().to_string();
            assert!(err.contains(field), "{err}");
        }
    }
}
