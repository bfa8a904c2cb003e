//! Timing files: parsed entries, validated on the way in, and matched to a transcript.
//!
//! # Matching entries to syllables
//! Silence entries (empty text, `sil`, `sp`, `<sil>`, `<eps>`, or punctuation only) mark pauses
//! and are otherwise skipped. The spoken entries are matched to the transcript's syllables in
//! order, each step trying two keys:
//! 1. **Text**: the entry's text, without whitespace and punctuation and lower-cased, against
//!    the syllables' `text` (syllables read from one source piece, such as the digits of a
//!    number, count as one piece). One entry may cover several pieces (a word such as `西瓜`),
//!    and several entries may make up one piece.
//! 2. **Pinyin**, when the text differs: the entry read as pinyin (tone digits and tone marks
//!    dropped, `ü`/`u:` written `v`, spaces and apostrophes ignored) against the syllables'
//!    pinyin without tones, so `xi1 gua1`, `xīguā` and `xigua` all match 西瓜. An entry in
//!    Hanzi, or with digits, is read by the text front end ([`crate::text::read`], default
//!    configuration) for its pinyin, so a file that writes a number out (`三点四十五`, or
//!    `三` `点` `四十五`) matches the syllables of `3:45`, and one that writes digits (`3:45`)
//!    matches syllables read from `三点四十五`. English syllables (`"lang": "en"`) match by
//!    text (a forced aligner labels the word: `WiFi`) or by their phone spelling.
//!
//! The first divergence is an error naming the entry, the syllable and its text position.
//!
//! # Times
//! An entry covering one syllable gives it its span. An entry covering several syllables is
//! divided among them in proportion to their weights: 1 for full tones and
//! [`TimingConfig::neutral_tone_weight`] for neutral tones (syllable durations vary far less
//! than that in running speech, so the split is accurate to a fraction of a syllable; a word
//! tier still cannot say where inside the word its syllables meet). Several entries making one
//! syllable give it their combined span. Gaps between syllables are pauses when at least
//! [`TimingConfig::min_pause_s`] long or marked by a silence entry; the silence before the first
//! and after the last syllable always is.

use std::fmt;

use super::{SourceAudio, Timeline, TimingConfig, TimingError, push_pause, syllable_weight};
use crate::syllable::{Pause, Syllable};

/// The two timing-file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TimingFormat {
    /// `[{"text": "一", "start_s": 0.25, "end_s": 0.46}, …]`.
    Json,
    /// A Praat TextGrid (long or short text format, UTF-8 or UTF-16).
    TextGrid,
}

/// Where an entry is in its file, for messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EntryLocation {
    /// The 1-based index of the entry in a JSON array.
    Entry(usize),
    /// A TextGrid interval: the 1-based file line of its start time, and its 1-based index in
    /// the tier.
    Interval {
        /// 1-based line.
        line: usize,
        /// 1-based interval index in the tier.
        interval: usize,
    },
}

impl fmt::Display for EntryLocation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EntryLocation::Entry(index) => write!(f, "entry {index}"),
            EntryLocation::Interval { line, interval } => {
                write!(f, "line {line} (interval {interval})")
            }
        }
    }
}

/// One timed span of a timing file.
#[derive(Debug, Clone, PartialEq)]
pub struct TimingEntry {
    /// The text as the file gives it (one character, a word, pinyin, or a silence label).
    pub text: String,
    /// Start, seconds (finite, ≥ 0).
    pub start_s: f64,
    /// End, seconds (finite, > `start_s`).
    pub end_s: f64,
    /// Where the entry is in its file.
    pub location: EntryLocation,
}

impl TimingEntry {
    /// Whether the entry marks silence: empty text, a silence label (`sil`, `sp`, `<sil>`,
    /// `<eps>`, any case) or punctuation only.
    pub fn is_silence(&self) -> bool {
        let trimmed = self.text.trim();
        let lower = trimmed.to_lowercase();
        matches!(lower.as_str(), "sil" | "sp" | "<sil>" | "<eps>") || text_key(trimmed).is_empty()
    }
}

/// A parsed timing file: entries in time order, each with `0 ≤ start_s < end_s`, none
/// overlapping the one before.
#[derive(Debug, Clone, PartialEq)]
pub struct TimingFile {
    /// The file's name, as errors quote it.
    pub source_name: String,
    /// Which format it was read from.
    pub format: TimingFormat,
    /// The entries, silence included, in time order.
    pub entries: Vec<TimingEntry>,
}

impl TimingFile {
    /// Parses a timing file, telling JSON (first non-blank character `[` or `{`) from a
    /// TextGrid (`File type = "ooTextFile"`); anything else is
    /// [`TimingError::UnknownFormat`].
    /// `textgrid_tier` picks the TextGrid tier (see [`TimingConfig::textgrid_tier`]).
    pub fn parse(
        source_name: &str,
        bytes: &[u8],
        textgrid_tier: Option<&str>,
    ) -> Result<TimingFile, TimingError> {
        let text = decode_text(source_name, bytes)?;
        let start = text.trim_start();
        if start.starts_with(['[', '{']) {
            TimingFile::from_json_str(source_name, &text)
        } else if start.starts_with("File type") || start.starts_with("ooBinaryFile") {
            TimingFile::from_textgrid_str(source_name, &text, textgrid_tier)
        } else {
            Err(TimingError::UnknownFormat {
                source_name: source_name.to_string(),
            })
        }
    }

    /// Parses a JSON timing file (UTF-8, optionally with a byte-order mark).
    pub fn from_json(source_name: &str, bytes: &[u8]) -> Result<TimingFile, TimingError> {
        TimingFile::from_json_str(source_name, &decode_text(source_name, bytes)?)
    }

    /// Parses a Praat TextGrid (UTF-8 or UTF-16 with a byte-order mark), reading the tier
    /// `tier` or, when `None`, the default (see [`TimingConfig::textgrid_tier`]).
    pub fn from_textgrid(
        source_name: &str,
        bytes: &[u8],
        tier: Option<&str>,
    ) -> Result<TimingFile, TimingError> {
        TimingFile::from_textgrid_str(source_name, &decode_text(source_name, bytes)?, tier)
    }

    fn from_json_str(source_name: &str, text: &str) -> Result<TimingFile, TimingError> {
        let entries = super::json::parse(source_name, text)?;
        TimingFile::validated(source_name, TimingFormat::Json, entries)
    }

    fn from_textgrid_str(
        source_name: &str,
        text: &str,
        tier: Option<&str>,
    ) -> Result<TimingFile, TimingError> {
        let entries = super::textgrid::parse(source_name, text, tier)?;
        TimingFile::validated(source_name, TimingFormat::TextGrid, entries)
    }

    /// Checks each entry's numbers and their order.
    fn validated(
        source_name: &str,
        format: TimingFormat,
        mut entries: Vec<TimingEntry>,
    ) -> Result<TimingFile, TimingError> {
        /// Rounding slack when an entry starts a hair before the previous one ends.
        const EPSILON_S: f64 = 1e-6;
        let entry_error = |entry: &TimingEntry, message: String| TimingError::Entry {
            source_name: source_name.to_string(),
            location: entry.location,
            message,
        };
        let mut previous_end_s = f64::NEG_INFINITY;
        for entry in &mut entries {
            for (field, value) in [("start", entry.start_s), ("end", entry.end_s)] {
                if !value.is_finite() {
                    return Err(entry_error(
                        entry,
                        format!(
                            "`{}`: {field} time {value} is not a finite number",
                            entry.text
                        ),
                    ));
                }
            }
            if entry.start_s < 0.0 {
                return Err(entry_error(
                    entry,
                    format!("`{}` starts at {} s, before 0", entry.text, entry.start_s),
                ));
            }
            if entry.start_s >= entry.end_s {
                return Err(entry_error(
                    entry,
                    format!(
                        "`{}` starts at {} s but ends at {} s: the start must be before the end",
                        entry.text, entry.start_s, entry.end_s
                    ),
                ));
            }
            if entry.start_s < previous_end_s {
                if entry.start_s < previous_end_s - EPSILON_S {
                    return Err(TimingError::Overlap {
                        source_name: source_name.to_string(),
                        location: entry.location,
                        text: entry.text.clone(),
                        start_s: entry.start_s,
                        previous_end_s,
                    });
                }
                entry.start_s = previous_end_s.min(entry.end_s);
            }
            previous_end_s = entry.end_s;
        }
        Ok(TimingFile {
            source_name: source_name.to_string(),
            format,
            entries,
        })
    }
}

/// UTF-8 (BOM optional) or UTF-16 LE/BE with a BOM, as Praat writes non-ASCII TextGrids.
fn decode_text(source_name: &str, bytes: &[u8]) -> Result<String, TimingError> {
    let encoding_error = |message: String| TimingError::Encoding {
        source_name: source_name.to_string(),
        message,
    };
    let utf16 = |rest: &[u8], little_endian: bool| -> Result<String, TimingError> {
        if !rest.len().is_multiple_of(2) {
            return Err(encoding_error(
                "UTF-16 text with an odd number of bytes (truncated?)".to_string(),
            ));
        }
        let units = rest.chunks_exact(2).map(|pair| match pair {
            [a, b] if little_endian => u16::from_le_bytes([*a, *b]),
            [a, b] => u16::from_be_bytes([*a, *b]),
            _ => 0,
        });
        char::decode_utf16(units)
            .enumerate()
            .map(|(k, c)| {
                c.map_err(|_| encoding_error(format!("invalid UTF-16 at code unit {}", k + 1)))
            })
            .collect()
    };
    match bytes {
        [0xFF, 0xFE, rest @ ..] => utf16(rest, true),
        [0xFE, 0xFF, rest @ ..] => utf16(rest, false),
        _ => {
            let body = bytes.strip_prefix(&[0xEF, 0xBB, 0xBF]).unwrap_or(bytes);
            std::str::from_utf8(body).map(str::to_string).map_err(|e| {
                let line = 1 + body
                    .get(..e.valid_up_to())
                    .map_or(0, |b| b.iter().filter(|&&c| c == b'\n').count());
                encoding_error(format!(
                    "line {line}: not UTF-8 (invalid byte at offset {})",
                    e.valid_up_to()
                ))
            })
        }
    }
}

/// Whether `c` is punctuation: ASCII, general (U+2000–U+206F), CJK symbols (U+3000–U+303F) or
/// full-width forms.
pub(crate) fn is_punctuation(c: char) -> bool {
    c.is_ascii_punctuation()
        || matches!(c,
            '\u{2000}'..='\u{206F}'
            | '\u{3000}'..='\u{303F}'
            | '\u{FF01}'..='\u{FF0F}'
            | '\u{FF1A}'..='\u{FF20}'
            | '\u{FF3B}'..='\u{FF40}'
            | '\u{FF5B}'..='\u{FF65}'
            | '\u{FE10}'..='\u{FE1F}'
            | '\u{FE30}'..='\u{FE4F}'
            | '·')
}

/// Text key: without whitespace and punctuation, lower-cased.
pub(crate) fn text_key(text: &str) -> String {
    text.chars()
        .filter(|c| !c.is_whitespace() && !is_punctuation(*c))
        .flat_map(char::to_lowercase)
        .collect()
}

/// Pinyin key: letters only, tones dropped, ü as `v`; `None` when the text holds anything that
/// cannot be pinyin (a Han character, say).
pub(crate) fn pinyin_key(text: &str) -> Option<String> {
    let mut key = String::with_capacity(text.len());
    let lower = text.to_lowercase().replace("u:", "v");
    for c in lower.chars() {
        let base = match c {
            'a'..='z' => c,
            'ā' | 'á' | 'ǎ' | 'à' => 'a',
            'ē' | 'é' | 'ě' | 'è' | 'ê' => 'e',
            'ī' | 'í' | 'ǐ' | 'ì' => 'i',
            'ō' | 'ó' | 'ǒ' | 'ò' => 'o',
            'ū' | 'ú' | 'ǔ' | 'ù' => 'u',
            'ü' | 'ǖ' | 'ǘ' | 'ǚ' | 'ǜ' => 'v',
            'ḿ' => 'm',
            'ń' | 'ň' | 'ǹ' => 'n',
            '0'..='5' | '\'' | '-' | '\u{2019}' => continue,
            // Combining tone marks (decomposed input) and the circumflex of ê.
            '\u{0300}' | '\u{0301}' | '\u{0302}' | '\u{0304}' | '\u{030C}' | '\u{0308}' => continue,
            c if c.is_whitespace() || is_punctuation(c) => continue,
            _ => return None,
        };
        key.push(base);
    }
    (!key.is_empty()).then_some(key)
}

/// Pinyin key of an entry that is not pinyin (Hanzi, digits, symbols): the toneless pinyin of
/// its syllables as the text front end reads it; `None` if it reads as nothing.
fn spoken_key(text: &str) -> Option<String> {
    let transcript = crate::text::read(text, &crate::text::TextConfig::default()).ok()?;
    let key: String = transcript
        .syllables()
        .filter_map(|s| pinyin_key(&s.pinyin))
        .collect();
    (!key.is_empty()).then_some(key)
}

/// One matched step: entries `entries` (indices into the spoken entries) cover syllables
/// `syllables`.
struct Group {
    entries: std::ops::Range<usize>,
    syllables: std::ops::Range<usize>,
}

/// Which key a matching attempt compares.
#[derive(Clone, Copy)]
enum Key {
    Text,
    Pinyin,
}

/// The transcript side of matching: per syllable, its piece (syllables sharing a text
/// position) and both keys.
struct SyllableKeys {
    /// Index one past the last syllable of the piece that syllable `i` starts, or `i + 1`
    /// when `i` is inside a piece.
    piece_end: Vec<usize>,
    /// Text key of the piece starting at `i` (empty inside a piece).
    text: Vec<String>,
    /// Pinyin key of syllable `i`.
    pinyin: Vec<String>,
}

impl SyllableKeys {
    fn new(syllables: &[&Syllable]) -> SyllableKeys {
        let n = syllables.len();
        let mut piece_end = vec![0; n];
        let mut text = vec![String::new(); n];
        let mut i = 0;
        while i < n {
            let Some(first) = syllables.get(i) else { break };
            let mut j = i + 1;
            while syllables
                .get(j)
                .is_some_and(|s| s.position == first.position && s.text == first.text)
            {
                j += 1;
            }
            for k in i..j {
                if let Some(slot) = piece_end.get_mut(k) {
                    *slot = if k == i { j } else { k + 1 };
                }
            }
            if let Some(slot) = text.get_mut(i) {
                *slot = text_key(&first.text);
            }
            i = j;
        }
        let pinyin = syllables
            .iter()
            .map(|s| pinyin_key(&s.pinyin).unwrap_or_default())
            .collect();
        SyllableKeys {
            piece_end,
            text,
            pinyin,
        }
    }

    /// The key of the step starting at syllable `i`, and the syllable after it.
    fn step(&self, key: Key, i: usize) -> Option<(&str, usize)> {
        match key {
            Key::Text => {
                let end = *self.piece_end.get(i)?;
                let text = self.text.get(i)?;
                // Inside a piece (or at a syllable without text) text matching cannot start.
                (!text.is_empty()).then_some((text.as_str(), end))
            }
            Key::Pinyin => {
                let p = self.pinyin.get(i)?;
                (!p.is_empty()).then_some((p.as_str(), i + 1))
            }
        }
    }
}

/// Grows entry and syllable concatenations from (`e`, `i`) until they are equal; `None` when
/// one stops being a prefix of the other or a side runs out.
fn match_step(
    key: Key,
    entry_keys: &[(String, Option<String>)],
    syllables: &SyllableKeys,
    e: usize,
    i: usize,
) -> Option<Group> {
    let entry_key = |k: usize| -> Option<&str> {
        let (text, pinyin) = entry_keys.get(k)?;
        match key {
            Key::Text => Some(text.as_str()),
            Key::Pinyin => pinyin.as_deref(),
        }
    };
    let mut left = entry_key(e)?.to_string();
    let mut next_entry = e + 1;
    let (first, mut next_syllable) = syllables.step(key, i)?;
    let mut right = first.to_string();
    loop {
        if left == right {
            return Some(Group {
                entries: e..next_entry,
                syllables: i..next_syllable,
            });
        }
        if left.len() < right.len() {
            if !right.starts_with(left.as_str()) {
                return None;
            }
            left.push_str(entry_key(next_entry)?);
            next_entry += 1;
        } else {
            if !left.starts_with(right.as_str()) {
                return None;
            }
            let (more, after) = syllables.step(key, next_syllable)?;
            right.push_str(more);
            next_syllable = after;
        }
    }
}

/// Times the syllables from a timing file (see the module documentation).
pub(crate) fn timeline(
    file: &TimingFile,
    syllables: &[&Syllable],
    audio: Option<SourceAudio<'_>>,
    config: &TimingConfig,
) -> Result<Timeline, TimingError> {
    let source_name = file.source_name.as_str();
    let mut entries: Vec<TimingEntry> = file.entries.clone();
    let duration_s = match audio {
        Some(audio) => {
            let duration_s = audio.audio.duration_s();
            let limit_s = duration_s + config.audio_tolerance_s;
            let mut kept = Vec::with_capacity(entries.len());
            for mut entry in entries {
                let silence = entry.is_silence();
                if entry.end_s > limit_s || (!silence && entry.start_s >= duration_s) {
                    return Err(TimingError::OutsideAudio {
                        source_name: source_name.to_string(),
                        location: entry.location,
                        text: entry.text,
                        end_s: entry.end_s,
                        audio_name: audio.source_name.to_string(),
                        audio_duration_s: duration_s,
                    });
                }
                entry.end_s = entry.end_s.min(duration_s);
                if entry.start_s < entry.end_s {
                    kept.push(entry);
                }
            }
            entries = kept;
            duration_s
        }
        None => entries.last().map_or(0.0, |e| e.end_s),
    };

    let (spoken, silences): (Vec<&TimingEntry>, Vec<&TimingEntry>) =
        entries.iter().partition(|e| !e.is_silence());
    let entry_keys: Vec<(String, Option<String>)> = spoken
        .iter()
        .map(|e| {
            let pinyin = pinyin_key(&e.text).or_else(|| spoken_key(&e.text));
            (text_key(&e.text), pinyin)
        })
        .collect();
    let keys = SyllableKeys::new(syllables);

    let mut spans: Vec<(f64, f64)> = Vec::with_capacity(syllables.len());
    let (mut e, mut i) = (0, 0);
    while i < syllables.len() {
        let Some(entry) = spoken.get(e) else {
            let syllable = syllables.get(i);
            return Err(TimingError::TooFewEntries {
                source_name: source_name.to_string(),
                entries: spoken.len(),
                covered: i,
                syllable_number: i + 1,
                syllable_text: syllable.map(|s| s.text.clone()).unwrap_or_default(),
                position: syllable.map_or(0, |s| s.position),
            });
        };
        let group = match_step(Key::Text, &entry_keys, &keys, e, i)
            .or_else(|| match_step(Key::Pinyin, &entry_keys, &keys, e, i));
        let Some(group) = group else {
            let syllable = syllables.get(i);
            return Err(TimingError::Mismatch {
                source_name: source_name.to_string(),
                location: entry.location,
                entry_text: entry.text.clone(),
                syllable_number: i + 1,
                syllable_text: syllable.map(|s| s.text.clone()).unwrap_or_default(),
                position: syllable.map_or(0, |s| s.position),
            });
        };
        let (Some(first), Some(last)) = (
            spoken.get(group.entries.start),
            group.entries.end.checked_sub(1).and_then(|k| spoken.get(k)),
        ) else {
            break;
        };
        let covered = syllables.get(group.syllables.clone()).unwrap_or_default();
        divide(first.start_s, last.end_s, covered, config, &mut spans);
        e = group.entries.end;
        i = group.syllables.end;
    }
    if let Some(extra) = spoken.get(e) {
        return Err(TimingError::TooManyEntries {
            source_name: source_name.to_string(),
            location: extra.location,
            entry_text: extra.text.clone(),
            syllables: syllables.len(),
        });
    }

    let pauses = pauses_between(&spans, &silences, duration_s, config.min_pause_s);
    Ok(Timeline {
        spans,
        pauses,
        duration_s,
        diagnostics: Vec::new(),
    })
}

/// Divides `[start_s, end_s]` among `covered` in proportion to their weights.
fn divide(
    start_s: f64,
    end_s: f64,
    covered: &[&Syllable],
    config: &TimingConfig,
    spans: &mut Vec<(f64, f64)>,
) {
    let weights: Vec<f64> = covered.iter().map(|s| syllable_weight(s, config)).collect();
    let total: f64 = weights.iter().sum();
    let mut acc = 0.0;
    let mut t = start_s;
    for (k, w) in weights.iter().enumerate() {
        acc += w;
        let end = if k + 1 == weights.len() || total <= 0.0 {
            end_s
        } else {
            start_s + (end_s - start_s) * acc / total
        };
        spans.push((t, end));
        t = end;
    }
}

/// The silent spans: leading and trailing silence, and gaps between syllables that are long
/// enough or overlap a silence entry.
fn pauses_between(
    spans: &[(f64, f64)],
    silences: &[&TimingEntry],
    duration_s: f64,
    min_pause_s: f64,
) -> Vec<Pause> {
    let mut pauses = Vec::new();
    let Some((&(first_start, _), &(_, last_end))) = spans.first().zip(spans.last()) else {
        return pauses;
    };
    push_pause(&mut pauses, 0.0, first_start);
    for ((_, end), (start, _)) in spans.iter().zip(spans.iter().skip(1)) {
        let gap = start - end;
        let marked = silences
            .iter()
            .any(|s| s.start_s < *start && s.end_s > *end);
        if gap > 0.0 && (gap >= min_pause_s || marked) {
            push_pause(&mut pauses, *end, *start);
        }
    }
    push_pause(&mut pauses, last_end, duration_s);
    pauses
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys() {
        assert_eq!(text_key(" 西瓜，"), "西瓜");
        assert_eq!(text_key("Ge4"), "ge4");
        assert_eq!(pinyin_key("xi1 gua1").as_deref(), Some("xigua"));
        assert_eq!(pinyin_key("xīguā").as_deref(), Some("xigua"));
        assert_eq!(pinyin_key("lü4").as_deref(), Some("lv"));
        assert_eq!(pinyin_key("lu:4").as_deref(), Some("lv"));
        assert_eq!(pinyin_key("Xi'an").as_deref(), Some("xian"));
        assert_eq!(pinyin_key("西"), None);
        assert_eq!(pinyin_key("5"), None);
    }

    #[test]
    fn silence_labels() {
        let entry = |text: &str| TimingEntry {
            text: text.to_string(),
            start_s: 0.0,
            end_s: 1.0,
            location: EntryLocation::Entry(1),
        };
        for text in ["", " ", "sil", "SP", "<eps>", "<sil>", "，", "..."] {
            assert!(entry(text).is_silence(), "{text:?}");
        }
        for text in ["一", "yi1", "spa"] {
            assert!(!entry(text).is_silence(), "{text:?}");
        }
    }

    #[test]
    fn text_decoding() {
        assert_eq!(decode_text("f", b"\xEF\xBB\xBFab").unwrap(), "ab");
        let utf16le: Vec<u8> = [0xFF, 0xFE]
            .into_iter()
            .chain("一a".encode_utf16().flat_map(u16::to_le_bytes))
            .collect();
        assert_eq!(decode_text("f", &utf16le).unwrap(), "一a");
        let utf16be: Vec<u8> = [0xFE, 0xFF]
            .into_iter()
            .chain("一a".encode_utf16().flat_map(u16::to_be_bytes))
            .collect();
        assert_eq!(decode_text("f", &utf16be).unwrap(), "一a");
        let err = decode_text("f.json", b"a\nb\xFF").unwrap_err().to_string();
        assert!(err.contains("f.json") && err.contains("line 2"), "{err}");
        assert!(decode_text("f", &[0xFF, 0xFE, 0x41]).is_err());
    }
}
