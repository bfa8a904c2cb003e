//! The Mandarin text front end: Hanzi or pinyin text → syllables (initial, final, visemes) and
//! pauses, in spoken order.
//!
//! [`read`] is the entry point. Text with any Han character is read as **Hanzi**; text without
//! is read as **pinyin**.
//!
//! # Hanzi
//! - Runs of Han characters are segmented into their most probable sequence of words under a
//!   unigram model (word counts from jieba's dictionary, MIT) and read word by word: a word's
//!   reading from the phrase dictionary (47,111 words from pypinyin / phrase-pinyin-data, MIT),
//!   else the readings of the phrase words inside it, else each character's default reading
//!   from the `pinyin` crate (all in [`polyphone`]). A few context rules (the table in
//!   [`polyphone`]) then read the particles and free-standing characters
//!   a dictionary cannot (得 de/dé/děi, 地 de/dì, 了 le/liǎo, 长, 数, …), 一 and 不 take
//!   their tone sandhi ([`TextConfig::tone_sandhi`]), and 儿 merges into the syllable before it
//!   in erhua words ([`TextConfig::erhua`], rules in [`erhua`]).
//! - A reading in brackets right after a Han character overrides it: `行(hang2)`, `重（chong2）`
//!   (pinyin with a tone digit; the character is then a word of its own).
//! - Digits, currency signs and symbols are said as TTS front ends say them: times, dates,
//!   scores, ranges, fractions, codes, years, units, currency, symbols ([`normalize`], with
//!   the numeral rules of [`numerals`]); full-width forms are read as ASCII. Each syllable of
//!   such a span has the whole span as its `text` and its start as its `position`.
//! - Latin letters are read ([`latin`]): letters by their Mandarin names, acronyms, English
//!   words from the embedded dictionary ([`english`]) with syllables `lang` en, pinyin with
//!   tone digits (`ni3 hao3 世界`) as pinyin.
//! - Emoji, other scripts and stray symbols are skipped with a [`Diagnostic`]:
//!   one per run of characters of one kind (Cyrillic, Hangul, …, emoji, symbols;
//!   spaces and invisible joiners between them stay in the run), naming the characters, their
//!   kind, the U+ codes of the first and last, and the position range:
//!   `skipped "привет" (Cyrillic letters, U+043F…U+0442) at characters 2–7: …`, with the run's
//!   start as the diagnostic's `position`. Han characters without a known reading are skipped
//!   the same way, and terminal escape sequences (`ESC [ 31 m`) are skipped whole.
//!
//! # Pinyin
//! Syllables with tone digits (`yi2 ge4`, `xi1gua1`), tone marks (`yí gè`, `Xī'ān`, precomposed
//! or combining) or no tones (`yi ge da`, `xigua`), with ü written `ü`, `v` or `u:`, upper or
//! lower case. Words written together are split into syllables by the pinyin orthography rule
//! that a syllable starting with a, o or e inside a word follows an apostrophe (`xian` is one
//! syllable, `xi'an` two; tone digits also separate: `xi1an1`); under that rule the split is
//! always unique (proof at the splitting code, and a test over every pair of syllables). An
//! erhua `r` stays on its syllable (`nar3`); ê m n ng hm hng are read only as whole words. A
//! word that is not pinyin is an error ([`TextError::NotPinyin`]) naming the word and its
//! position. Digit strings that are not tone digits are read as numerals, as in Hanzi text
//! (with tone digits, whatever the rest of the input). Other symbols are diagnosed and skipped.
//! A word that is not pinyin but English (`OK`, `Hello world`: the text has no tone marks or
//! digits after lower-case letters, and the word is in the English dictionary or written
//! with capitals) is read as in Hanzi text ([`latin`]); a pinyin typo stays an error.
//!
//! # Both
//! - Punctuation: comma-class `，、；：,;:—…` (and their full-width and small forms) → a
//!   [`PauseKind::Short`] pause; sentence-final `。！？.!?` → [`PauseKind::Long`]. Consecutive
//!   pause marks (`！？`, `……`, `——`) make one pause of the longer kind at the first mark.
//! - Quotes, brackets, middle dots, hyphens, tildes, slashes and whitespace are silent: no
//!   pause, no diagnostic.
//! - Empty or whitespace-only text is [`TextError::Empty`]; text with nothing to speak is
//!   [`TextError::NothingToSpeak`].
//!
//! The syllable's `pinyin` has the tone digit at the end (`5` neutral); pinyin input without
//! tones gives no digit. `initial` is the initial as written, including `y` and `w`
//! (`ya` = "y" + "a", `wu` = "w" + "u", `yu` = "y" + "u"); `final` is the rest of the
//! spelling, erhua `r` included (`nar` = "n" + "ar"). Whether the y/w is a glide or silent is
//! the viseme mapping's business ([`crate::phonology`]).
//!
//! **Architecture invariant:** pure. The lexicon table and the polyphone model are embedded
//! (`include_bytes!`, built at compile time) and read in place; no I/O, no clock; the same text
//! and config give the same transcript.

mod bilstm;
pub mod disambig;
pub mod english;
pub mod erhua;
mod hanzi;
pub mod latin;
mod lexicon_table;
pub mod normalize;
pub mod numerals;
mod pinyin;
pub mod polyphone;
pub mod sandhi;

use serde::{Deserialize, Serialize};

use crate::phonology::{PlainSyllable, Tone};
use crate::syllable::{Diagnostic, Lang, PauseKind, Syllable, Transcript, TranscriptItem};

/// Every tunable of the text front end.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TextConfig {
    /// Merge 儿 into the syllable before it in erhua words (哪儿 → `nar3`). Default `true`:
    /// erhua is how Putonghua speakers say these words, and the rhotic end is visible (V7).
    /// `false` reads every 儿 as its own syllable `er2`, as some southern speakers do.
    pub erhua: bool,
    /// Apply the tone sandhi of 一 and 不 (一个 yí gè, 一天 yì tiān, 不是 bú shì). Default
    /// `true`: the output reads as spoken. Tone plays no part in the visemes; the third-tone
    /// sandhi (3+3 → 2+3) is never applied, as pinyin is conventionally written without it.
    /// `false` gives the citation tones yī and bù.
    pub tone_sandhi: bool,
    /// Apply the context rules for particles and free-standing polyphones that the phrase
    /// dictionary cannot decide (documented in [`polyphone`]). Default `true`.
    pub context_rules: bool,
    /// How digit strings are read.
    pub numerals: numerals::NumeralConfig,
    /// Report each polyphone the learned disambiguator ([`disambig`]) read with a confidence
    /// under [`disambig::AMBIGUOUS`] as a diagnostic naming the reading, its confidence and the
    /// alternatives (`lipbench syllables --json --set text.ambiguity_diagnostics=true`).
    /// Default `false`.
    pub ambiguity_diagnostics: bool,
}

impl Default for TextConfig {
    fn default() -> Self {
        TextConfig {
            erhua: true,
            tone_sandhi: true,
            context_rules: true,
            numerals: numerals::NumeralConfig::default(),
            ambiguity_diagnostics: false,
        }
    }
}

/// Why a piece of pinyin input is not pinyin.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PinyinProblem {
    /// The letters cannot be split into Mandarin syllables.
    #[error("it cannot be split into Mandarin syllables")]
    NotSyllables,
    /// A syllable has two tone marks.
    #[error("syllable `{0}` has two tone marks")]
    TwoToneMarks(String),
    /// A syllable has both a tone mark and a tone digit.
    #[error("syllable `{0}` has both a tone mark and a tone digit")]
    MarkAndDigit(String),
    /// The digits after a syllable are not one tone digit 0–5.
    #[error("`{0}` is not a tone digit (1–4, or 5 or 0 for neutral)")]
    BadToneDigit(String),
    /// A letter or mark that pinyin does not use.
    #[error("`{0}` (U+{1:04X}) is not used in pinyin")]
    NotPinyinLetter(char, u32),
}

/// Errors of [`read`]. Positions are 0-based `char` indices into the text.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TextError {
    /// The text is empty or only whitespace.
    #[error("the text is empty or only whitespace: nothing to speak")]
    Empty,
    /// The text is only punctuation, symbols and spaces.
    #[error("the text is only punctuation and spaces: nothing to speak")]
    OnlyPunctuation,
    /// The text has characters, but none that can be spoken.
    #[error("the text has no speakable syllable ({skipped} character(s) skipped; first: {first})")]
    NothingToSpeak {
        /// How many characters were skipped with a diagnostic (a diagnostic covers a run).
        skipped: usize,
        /// The first diagnostic's message.
        first: String,
    },
    /// A word of pinyin input is not pinyin.
    #[error("`{word}` at character {position} is not pinyin: {problem}")]
    NotPinyin {
        /// The word as written.
        word: String,
        /// Position of the word's first character.
        position: usize,
        /// What is wrong.
        problem: PinyinProblem,
    },
}

/// Reads `text` (Hanzi or pinyin) into syllables and pauses. See the module documentation for
/// every rule.
///
/// ```
/// use lipcore::text::{read, TextConfig};
/// let transcript = read("一个大西瓜。", &TextConfig::default()).unwrap();
/// let pinyin: Vec<_> = transcript.syllables().map(|s| s.pinyin.as_str()).collect();
/// assert_eq!(pinyin, ["yi2", "ge4", "da4", "xi1", "gua1"]);
/// ```
pub fn read(text: &str, config: &TextConfig) -> Result<Transcript, TextError> {
    if text.trim().is_empty() {
        return Err(TextError::Empty);
    }
    let original: Vec<char> = text.chars().collect();
    let chars: Vec<char> = original.iter().map(|&c| normalize::fold_width(c)).collect();
    let mut out = Output::default();
    if chars.iter().any(|&c| hanzi::is_han(c)) {
        hanzi::read(&chars, &original, config, &mut out);
    } else {
        pinyin::read(&chars, config, &mut out)?;
    }
    let skipped = out.skipped_chars;
    let mut transcript = out.finish();
    if original != chars {
        // Syllables keep the text as written (folding is one character for one).
        for item in &mut transcript.items {
            if let TranscriptItem::Syllable(s) = item {
                let n = s.text.chars().count();
                if let Some(written) = original.get(s.position..s.position + n) {
                    s.text = written.iter().collect();
                }
            }
        }
    }
    if transcript.syllables().next().is_none() {
        return Err(match transcript.diagnostics.first() {
            Some(d) => TextError::NothingToSpeak {
                skipped,
                first: d.message.clone(),
            },
            None => TextError::OnlyPunctuation,
        });
    }
    Ok(transcript)
}

/// A reading: a syllable and its tone (`None` for toneless pinyin input).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Reading {
    pub(crate) syllable: PlainSyllable,
    pub(crate) tone: Option<Tone>,
}

impl Reading {
    /// Parses a tone-numbered reading (`hang2`, `lv4`, `zi5`, `nar3`); a reading without a
    /// digit is toneless.
    pub(crate) fn parse(s: &str) -> Option<Reading> {
        let (body, tone) = match s.chars().last() {
            Some(c) if c.is_ascii_digit() => (s.get(..s.len() - 1)?, Some(Tone::from_digit(c)?)),
            _ => (s, None),
        };
        Some(Reading {
            syllable: PlainSyllable::parse(body).ok()?,
            tone,
        })
    }
}

/// Collects transcript items, merging consecutive pauses.
#[derive(Default)]
pub(crate) struct Output {
    items: Vec<TranscriptItem>,
    diagnostics: Vec<Diagnostic>,
    /// Characters skipped with a diagnostic (a diagnostic covers a run of them).
    skipped_chars: usize,
}

impl Output {
    pub(crate) fn syllable(&mut self, text: String, position: usize, reading: Reading) {
        let s = reading.syllable;
        self.items.push(TranscriptItem::Syllable(Syllable {
            text,
            position,
            pinyin: s.pinyin(reading.tone),
            initial: s.initial_spelling().to_string(),
            final_: s.final_spelling(),
            visemes: s.visemes(),
            lang: Lang::Zh,
        }));
    }

    /// Appends an item as it is (pauses are not merged: use [`Output::pause`] for those).
    pub(crate) fn push(&mut self, item: TranscriptItem) {
        self.items.push(item);
    }

    /// Appends everything `other` collected.
    pub(crate) fn append(&mut self, other: Output) {
        self.items.extend(other.items);
        self.diagnostics.extend(other.diagnostics);
        self.skipped_chars += other.skipped_chars;
    }

    /// The syllables collected, without pauses and diagnostics.
    pub(crate) fn into_syllables(self) -> Vec<Syllable> {
        self.items
            .into_iter()
            .filter_map(|item| match item {
                TranscriptItem::Syllable(s) => Some(s),
                TranscriptItem::Pause { .. } => None,
            })
            .collect()
    }

    pub(crate) fn pause(&mut self, kind: PauseKind, position: usize) {
        if let Some(TranscriptItem::Pause { kind: last, .. }) = self.items.last_mut() {
            if kind == PauseKind::Long {
                *last = PauseKind::Long;
            }
            return;
        }
        self.items.push(TranscriptItem::Pause { kind, position });
    }

    pub(crate) fn diagnostic(&mut self, position: usize, message: String) {
        self.diagnostics.push(Diagnostic { position, message });
    }

    /// Reports the run of skipped characters that starts at `start` as one diagnostic and
    /// returns the index after it; `skip(j)` is the kind of character `j` and why it is
    /// skipped, if the reader skips it (`None` at `start` reports nothing and returns
    /// `start + 1`). The run is the characters of one kind, with the spaces and invisible
    /// joiners between them (`Hello world`, an emoji ZWJ sequence) and the variation selectors
    /// after an emoji. The message names the characters, their kind, the codes of the first and
    /// last, the position range and the reason:
    /// `skipped "привет" (Cyrillic letters, U+043F…U+0442) at characters 2–7: …`.
    pub(crate) fn skip_run(
        &mut self,
        chars: &[char],
        start: usize,
        skip: impl Fn(usize) -> Option<(SkipKind, &'static str)>,
    ) -> usize {
        let Some((kind, why)) = skip(start) else {
            return start + 1;
        };
        let same = |j: usize| skip(j).is_some_and(|(k, _)| k == kind);
        let mut end = start + 1;
        loop {
            let mut j = end;
            while chars
                .get(j)
                .is_some_and(|&c| c.is_whitespace() || is_invisible(c))
            {
                j += 1;
            }
            if !same(j) {
                break;
            }
            end = j + 1;
        }
        if kind == SkipKind::Emoji {
            while chars
                .get(end)
                .is_some_and(|&c| is_invisible(c) && !c.is_whitespace())
            {
                end += 1;
            }
        }
        let run = chars.get(start..end).unwrap_or_default();
        self.skipped_chars += (start..end).filter(|&j| same(j)).count();
        let text: String = run.iter().collect();
        let code = |c: Option<&char>| c.map_or(0, |&c| u32::from(c));
        let (first, last) = (code(run.first()), code(run.last()));
        let codes = if run.len() == 1 {
            format!("U+{first:04X}")
        } else {
            format!("U+{first:04X}…U+{last:04X}")
        };
        let at = if run.len() == 1 {
            format!("character {start}")
        } else {
            format!("characters {start}–{}", end - 1)
        };
        self.diagnostic(
            start,
            format!(
                "skipped {text:?} ({}, {codes}) at {at}: {why}",
                kind.describe()
            ),
        );
        end
    }

    fn finish(self) -> Transcript {
        Transcript {
            items: self.items,
            diagnostics: self.diagnostics,
        }
    }
}

/// The kind of a skipped character: a run of one kind makes one diagnostic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum SkipKind {
    /// A Han character that the `pinyin` crate has no reading for.
    UnreadableHan,
    /// Latin letters, ASCII, accented or full-width.
    Latin,
    /// Greek letters.
    Greek,
    /// Cyrillic letters.
    Cyrillic,
    /// Hebrew letters.
    Hebrew,
    /// Arabic letters.
    Arabic,
    /// Devanagari letters.
    Devanagari,
    /// Thai letters.
    Thai,
    /// Hangul (Korean).
    Hangul,
    /// Hiragana and katakana (Japanese).
    Kana,
    /// Letters of any other script.
    OtherLetters,
    /// Emoji and pictographs.
    Emoji,
    /// Any other symbol.
    Symbol,
}

impl SkipKind {
    /// The kind of `c`, a character that is not a Han character.
    pub(crate) fn of(c: char) -> SkipKind {
        match c {
            'A'..='Z'
            | 'a'..='z'
            | '\u{00C0}'..='\u{024F}'
            | '\u{1E00}'..='\u{1EFF}'
            | '\u{FF21}'..='\u{FF3A}'
            | '\u{FF41}'..='\u{FF5A}'
                if c.is_alphabetic() =>
            {
                SkipKind::Latin
            }
            '\u{0370}'..='\u{03FF}' | '\u{1F00}'..='\u{1FFF}' => SkipKind::Greek,
            '\u{0400}'..='\u{052F}' => SkipKind::Cyrillic,
            '\u{0590}'..='\u{05FF}' => SkipKind::Hebrew,
            '\u{0600}'..='\u{06FF}' | '\u{0750}'..='\u{077F}' => SkipKind::Arabic,
            '\u{0900}'..='\u{097F}' => SkipKind::Devanagari,
            '\u{0E00}'..='\u{0E7F}' => SkipKind::Thai,
            '\u{1100}'..='\u{11FF}' | '\u{3130}'..='\u{318F}' | '\u{AC00}'..='\u{D7AF}' => {
                SkipKind::Hangul
            }
            '\u{3040}'..='\u{30FF}' | '\u{31F0}'..='\u{31FF}' | '\u{FF66}'..='\u{FF9F}' => {
                SkipKind::Kana
            }
            '\u{1F000}'..='\u{1FAFF}'
            | '\u{2300}'..='\u{23FF}'
            | '\u{2600}'..='\u{27BF}'
            | '\u{2B00}'..='\u{2BFF}'
            | '\u{E0020}'..='\u{E007F}' => SkipKind::Emoji,
            _ if c.is_alphabetic() => SkipKind::OtherLetters,
            _ => SkipKind::Symbol,
        }
    }

    /// The kind as the diagnostic names it.
    fn describe(self) -> &'static str {
        match self {
            SkipKind::UnreadableHan => "Han characters without a known reading",
            SkipKind::Latin => "Latin letters",
            SkipKind::Greek => "Greek letters",
            SkipKind::Cyrillic => "Cyrillic letters",
            SkipKind::Hebrew => "Hebrew letters",
            SkipKind::Arabic => "Arabic letters",
            SkipKind::Devanagari => "Devanagari letters",
            SkipKind::Thai => "Thai letters",
            SkipKind::Hangul => "Hangul",
            SkipKind::Kana => "kana",
            SkipKind::OtherLetters => "letters of another script",
            SkipKind::Emoji => "emoji",
            SkipKind::Symbol => "symbols",
        }
    }
}

/// Invisible characters: zero-width spaces and joiners, the word joiner, the byte-order mark and
/// variation selectors.
fn is_invisible(c: char) -> bool {
    matches!(c, '\u{200B}'..='\u{200D}' | '\u{2060}' | '\u{FEFF}' | '\u{FE00}'..='\u{FE0F}')
}

/// The pause a punctuation mark asks for, if any.
pub(crate) fn pause_kind(c: char) -> Option<PauseKind> {
    match c {
        '，' | '、' | '；' | '：' | ',' | ';' | ':' | '—' | '…' | '‥' | '⋯' | '︰' | '﹐'
        | '﹑' | '﹔' | '﹕' | '､' => Some(PauseKind::Short),
        '。' | '！' | '？' | '.' | '!' | '?' | '｡' | '．' | '︒' | '﹒' | '﹗' | '﹖' | '‼'
        | '⁇' | '⁈' | '⁉' => Some(PauseKind::Long),
        _ => None,
    }
}

/// Characters read as nothing at all: whitespace, quotes, brackets, middle dots, joiners.
pub(crate) fn is_silent(c: char) -> bool {
    c.is_whitespace()
        || matches!(
            c,
            '"' | '\''
                | '“'
                | '”'
                | '‘'
                | '’'
                | '„'
                | '‟'
                | '「'
                | '」'
                | '『'
                | '』'
                | '《'
                | '》'
                | '〈'
                | '〉'
                | '('
                | ')'
                | '（'
                | '）'
                | '['
                | ']'
                | '［'
                | '］'
                | '{'
                | '}'
                | '｛'
                | '｝'
                | '【'
                | '】'
                | '〔'
                | '〕'
                | '〖'
                | '〗'
                | '«'
                | '»'
                | '‹'
                | '›'
                | '＂'
                | '＇'
                | '·'
                | '・'
                | '‧'
                | '•'
                | '-'
                | '－'
                | '‐'
                | '‑'
                | '–'
                | '~'
                | '～'
                | '〜'
                | '/'
                | '／'
                | '\u{200B}'
                | '\u{200C}'
                | '\u{200D}'
                | '\u{2060}'
                | '\u{FEFF}'
        )
        || ('\u{FE00}'..='\u{FE0F}').contains(&c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reading_parse() {
        let r = Reading::parse("lv4").unwrap();
        assert_eq!(r.syllable.spelling(), "lv");
        assert_eq!(r.tone, Some(Tone::Fourth));
        assert_eq!(Reading::parse("zi5").unwrap().tone, Some(Tone::Neutral));
        assert_eq!(Reading::parse("ma").unwrap().tone, None);
        assert!(Reading::parse("xx1").is_none());
        assert!(Reading::parse("ma7").is_none());
        assert!(Reading::parse("").is_none());
    }

    #[test]
    fn pauses_merge() {
        let mut out = Output::default();
        out.pause(PauseKind::Short, 3);
        out.pause(PauseKind::Long, 4);
        assert_eq!(
            out.items,
            [TranscriptItem::Pause {
                kind: PauseKind::Long,
                position: 3
            }]
        );
    }
}
