//! Latin letters inside Hanzi text: English words, letters and acronyms, and pinyin.
//!
//! A **word** is a run of Latin letters (ASCII, or full-width folded to ASCII), with an
//! apostrophe or hyphen between letters kept inside it (`Wi-Fi`, `don't`). Every syllable of a
//! word has the whole word as its `text` and the word's start as its `position` (so a timing
//! file that labels the word, as a forced aligner does, matches it). Each word is read by the
//! first rule that applies:
//!
//! 1. **Pinyin with tone digits** (`ni3 hao3`, `xi1an1`: lower case, two or more letters, each
//!    syllable's digit 1–5 right after it) is read as pinyin: Mandarin syllables, `lang` zh.
//!    The digits are tones, never a number (issue 16).
//! 2. **One letter** is said by its name ([`letter_name`]): `A` ei, `B` bi.
//! 3. **All capitals**: read as an English word only when the dictionary has it, it has four
//!    or more letters, and its pronunciation has fewer syllables than letters (it is not spelled
//!    out: `NASA`, `WIFI`, `IKEA`); otherwise spelled letter by letter by their names, as
//!    Mandarin speakers and TTS systems read acronyms (`VIP` wei ai pi, `CEO` xi yi ou, `APP`
//!    ei pi pi, `OK` ou kai, `HTTP`, `CCTV`).
//! 4. **A dictionary word** (any case: `WiFi`, `iPhone`, `hello`): its CMUdict pronunciation,
//!    in syllables with their visemes ([`super::english`]).
//! 5. **CamelCase** parts (`WeChat` → We + Chat, `AirPods`), each read by rules 4 and 6.
//! 6. **Pinyin without tones** (`Huawei`, `Xiaomi`, `Beijing` when the dictionary lacks it):
//!    a word that splits into pinyin syllables is read as pinyin.
//! 7. **Spelling rules** for any other pronounceable word (`Tiktok`, `zoomy`), with a
//!    diagnostic that the word is not in the dictionary; an unpronounceable one (`xkcd`) is
//!    spelled by letter names.
//!
//! English syllables have `lang` en ([`crate::syllable::Lang`]).

use super::Output;
use super::english::{self, EnglishSyllable, Phone};
use crate::phonology::PlainSyllable;
use crate::syllable::{Lang, Syllable, TranscriptItem};
use crate::viseme::VisemeId::{self, V4Gkh, V13V};

/// The name of an ASCII letter as Mandarin speakers say it, in toneless pinyin syllables.
///
/// | letter | name | letter | name | letter | name |
/// |---|---|---|---|---|---|
/// | A | ei | J | jie | S | ai si |
/// | B | bi | K | kai | T | ti |
/// | C | xi | L | ai lu | U | you |
/// | D | di | M | ai mu | V | wei |
/// | E | yi | N | en | W | da bu liu |
/// | F | ai fu | O | ou | X | ai ke si |
/// | G | ji | P | pi | Y | wai |
/// | H | ai qi | Q | kiu | Z | zei |
/// | I | ai | R | ar | | |
///
/// `kiu` is not a Mandarin syllable: it is k + the iu of `jiu` (V4_GKH V13_V). `ar` is a with
/// the erhua r. The others are ordinary syllables and take their visemes by
/// [`crate::phonology`].
pub fn letter_name(letter: char) -> &'static [&'static str] {
    match letter.to_ascii_uppercase() {
        'A' => &["ei"],
        'B' => &["bi"],
        'C' => &["xi"],
        'D' => &["di"],
        'E' => &["yi"],
        'F' => &["ai", "fu"],
        'G' => &["ji"],
        'H' => &["ai", "qi"],
        'I' => &["ai"],
        'J' => &["jie"],
        'K' => &["kai"],
        'L' => &["ai", "lu"],
        'M' => &["ai", "mu"],
        'N' => &["en"],
        'O' => &["ou"],
        'P' => &["pi"],
        'Q' => &["kiu"],
        'R' => &["ar"],
        'S' => &["ai", "si"],
        'T' => &["ti"],
        'U' => &["you"],
        'V' => &["wei"],
        'W' => &["da", "bu", "liu"],
        'X' => &["ai", "ke", "si"],
        'Y' => &["wai"],
        'Z' => &["zei"],
        _ => &[],
    }
}

/// Whether Latin text without Han characters that failed to read as pinyin with `error` is
/// English instead: it has no tone marks and no digit right after a lower-case letter, and the word that failed is in the English dictionary, or has
/// capitals inside or only capitals (`OK`, `iPhone`, `hello`; not the typo `henng`).
pub(crate) fn is_english(chars: &[char], error: &super::TextError) -> bool {
    let super::TextError::NotPinyin { word, .. } = error else {
        return false;
    };
    // A tone mark, or a digit right after a lower-case letter (`ni3`, `ma7`; not `CA1234`).
    let toned = chars.iter().enumerate().any(|(i, c)| {
        (!c.is_ascii() && c.is_alphabetic())
            || (c.is_ascii_digit()
                && i > 0
                && chars.get(i - 1).is_some_and(char::is_ascii_lowercase))
    });
    let letters: String = word.chars().filter(|c| is_letter(*c)).collect();
    let english = english::lookup(&letters).is_some()
        || (letters.chars().count() >= 2
            && letters.chars().skip(1).any(|c| c.is_ascii_uppercase()))
        || (!letters.is_empty() && letters.chars().all(|c| c.is_ascii_uppercase()));
    !toned && english
}

/// True for an ASCII letter (full-width letters are folded to ASCII before reading).
fn is_letter(c: char) -> bool {
    c.is_ascii_alphabetic()
}

/// True for a Latin letter that starts a word: ASCII, or accented (Latin-1 Supplement and
/// Extended-A/B, Latin Extended Additional: `é`, `ü`, tone-marked pinyin `ǎ`).
pub(crate) fn is_latin_letter(c: char) -> bool {
    c.is_ascii_alphabetic()
        || (matches!(c, '\u{00C0}'..='\u{024F}' | '\u{1E00}'..='\u{1EFF}') && c.is_alphabetic())
}

/// The ASCII letter an accented Latin letter is written on (`é` → e, `ü` → u, `ǎ` → a), for
/// reading it as English; `None` for letters without one.
fn base_letter(c: char) -> Option<char> {
    if c.is_ascii_alphabetic() {
        return Some(c);
    }
    let lower = c.to_lowercase().next()?;
    let base = match lower {
        'à' | 'á' | 'â' | 'ã' | 'ä' | 'å' | 'ā' | 'ă' | 'ą' | 'ǎ' => 'a',
        'ç' | 'ć' | 'č' => 'c',
        'ď' | 'đ' => 'd',
        'è' | 'é' | 'ê' | 'ë' | 'ē' | 'ė' | 'ę' | 'ě' | 'ế' | 'ề' => 'e',
        'ì' | 'í' | 'î' | 'ï' | 'ī' | 'ǐ' => 'i',
        'ñ' | 'ń' | 'ň' | 'ǹ' => 'n',
        'ò' | 'ó' | 'ô' | 'õ' | 'ö' | 'ø' | 'ō' | 'ő' | 'ǒ' => 'o',
        'ŕ' | 'ř' => 'r',
        'ś' | 'š' | 'ş' => 's',
        'ť' | 'ţ' => 't',
        'ù' | 'ú' | 'û' | 'ü' | 'ū' | 'ů' | 'ű' | 'ǔ' | 'ǖ' | 'ǘ' | 'ǚ' | 'ǜ' => 'u',
        'ý' | 'ÿ' => 'y',
        'ź' | 'ż' | 'ž' => 'z',
        'ḿ' => 'm',
        _ => return None,
    };
    Some(base)
}

/// The end of the word at `start`: Latin letters and combining marks, with `'` or `-`
/// between two letters.
fn word_end(chars: &[char], start: usize) -> usize {
    let mut i = start;
    while let Some(&c) = chars.get(i) {
        let joins = matches!(c, '\'' | '’' | '-')
            && i > start
            && chars.get(i + 1).copied().is_some_and(is_latin_letter);
        let mark = i > start && ('\u{0300}'..='\u{036F}').contains(&c);
        if !(is_latin_letter(c) || mark || joins) {
            break;
        }
        i += 1;
    }
    i
}

/// The end of pinyin with tone digits at `start` (rule 1), if the word is that.
fn toned_pinyin_end(chars: &[char], start: usize) -> Option<usize> {
    let mut i = start;
    let mut syllables = 0;
    let mut letters = 0;
    loop {
        let letters_start = i;
        while chars
            .get(i)
            .is_some_and(|c| c.is_ascii_lowercase() || (i == start && c.is_ascii_uppercase()))
        {
            i += 1;
        }
        if i == letters_start {
            break;
        }
        letters += i - letters_start;
        if !chars.get(i).is_some_and(|c| matches!(c, '1'..='5')) {
            return None;
        }
        i += 1;
        syllables += 1;
        if chars.get(i).is_some_and(char::is_ascii_digit) {
            return None;
        }
    }
    (syllables > 0 && letters >= 2).then_some(i)
}

/// Reads the Latin word at `start` (a letter); returns the index after it.
pub(crate) fn read(chars: &[char], start: usize, out: &mut Output) -> usize {
    if let Some(end) = toned_pinyin_end(chars, start) {
        let mut scratch = Output::default();
        if super::pinyin::read_word(chars, start, end, &mut scratch).is_ok() {
            out.append(scratch);
            return end;
        }
    }
    let end = word_end(chars, start).max(start + 1);
    let word: String = chars.get(start..end).unwrap_or_default().iter().collect();
    if !word.is_ascii() {
        // Tone-marked pinyin (`nǐ hǎo`) is pinyin; other accents are read on their letters.
        let mut scratch = Output::default();
        if super::pinyin::read_word(chars, start, end, &mut scratch).is_ok() {
            out.append(scratch);
            return end;
        }
    }
    let letters: String = word.chars().filter_map(base_letter).collect();
    if letters.is_empty() {
        return end;
    }
    if in_pinyin_run(chars, start, end)
        && let Some(syllables) = pinyin_split(&letters, 1)
    {
        for mut syllable in syllables {
            syllable.text = word.clone();
            syllable.position = start;
            out.push(TranscriptItem::Syllable(syllable));
        }
        return end;
    }
    let mut reader = WordReader {
        out,
        text: &word,
        position: start,
        noted: false,
    };
    let n = letters.chars().count();
    let capitals = letters.chars().filter(char::is_ascii_uppercase).count();
    let adjacent_capitals = letters
        .as_bytes()
        .windows(2)
        .any(|w| w.iter().all(u8::is_ascii_uppercase));
    if n == 1 || (n <= 4 && adjacent_capitals && capitals < n) {
        // One letter, or a short word with capitals together but not only capitals (`iOS`,
        // `macOS` is longer): spelled.
        reader.letters(&letters);
    } else if letters.chars().all(|c| c.is_ascii_uppercase()) {
        match english::lookup(&letters) {
            Some(phones) if n >= 4 && english::syllabify(phones).len() < n => {
                reader.phones(phones);
            }
            _ => reader.letters(&letters),
        }
    } else if let Some(phones) = english::lookup(&letters) {
        if english::is_spelled(&letters, phones) {
            // The dictionary spells it (`usb`, `abc`): Mandarin speakers spell it too, by
            // their own letter names.
            reader.letters(&letters);
        } else {
            reader.phones(phones);
        }
    } else {
        let parts = camel_parts(&letters);
        for part in &parts {
            reader.part(part, parts.len() > 1);
        }
    }
    end
}

/// Splits `WeChat` into `We` `Chat` (a lower-case letter followed by a capital starts a part);
/// a word without such a boundary is one part.
fn camel_parts(letters: &str) -> Vec<String> {
    let mut parts = Vec::new();
    let mut current = String::new();
    let mut prev_lower = false;
    for c in letters.chars() {
        if c.is_ascii_uppercase() && prev_lower && !current.is_empty() {
            parts.push(std::mem::take(&mut current));
        }
        prev_lower = c.is_ascii_lowercase();
        current.push(c);
    }
    if !current.is_empty() {
        parts.push(current);
    }
    parts
}

/// Writes the syllables of one word.
struct WordReader<'a> {
    out: &'a mut Output,
    text: &'a str,
    position: usize,
    /// The not-in-dictionary diagnostic was given for this word.
    noted: bool,
}

impl WordReader<'_> {
    /// A part of a word not in the dictionary as a whole (rules 4–7).
    fn part(&mut self, part: &str, camel: bool) {
        if camel && let Some(phones) = english::lookup(part) {
            self.phones(phones);
        } else if let Some(syllables) = pinyin_split(part, 2) {
            for mut syllable in syllables {
                syllable.text = self.text.to_string();
                syllable.position = self.position;
                self.out.push(TranscriptItem::Syllable(syllable));
            }
        } else if part.chars().all(|c| c.is_ascii_uppercase()) && part.chars().count() <= 3 {
            self.letters(part);
        } else if english::pronounceable(part) {
            if std::mem::replace(&mut self.noted, true) {
                self.phones(&english::spelling_rules(part));
                return;
            }
            self.out.diagnostic(
                self.position,
                format!(
                    "{:?} at character {} is not in the English dictionary: read by spelling \
                     rules",
                    self.text, self.position
                ),
            );
            self.phones(&english::spelling_rules(part));
        } else {
            self.letters(part);
        }
    }

    /// Letters by their names.
    fn letters(&mut self, letters: &str) {
        for c in letters.chars() {
            for &name in letter_name(c) {
                let (pinyin, initial, final_, visemes): (String, String, String, Vec<VisemeId>) =
                    match PlainSyllable::parse(name) {
                        Ok(s) => (
                            name.to_string(),
                            s.initial_spelling().to_string(),
                            s.final_spelling(),
                            s.visemes(),
                        ),
                        // kiu: k + iu.
                        Err(_) => (
                            name.to_string(),
                            "k".to_string(),
                            "iu".to_string(),
                            vec![V4Gkh, V13V],
                        ),
                    };
                self.push(pinyin, initial, final_, visemes);
            }
        }
    }

    /// English phones, in syllables.
    fn phones(&mut self, phones: &[Phone]) {
        for s in english::syllabify(phones) {
            self.syllable(&s);
        }
    }

    fn syllable(&mut self, s: &EnglishSyllable) {
        let (onset, rest) = s.onset_and_rest();
        self.push(s.spelling(), onset, rest, s.visemes());
    }

    fn push(&mut self, pinyin: String, initial: String, final_: String, visemes: Vec<VisemeId>) {
        self.out.push(TranscriptItem::Syllable(Syllable {
            text: self.text.to_string(),
            position: self.position,
            pinyin,
            initial,
            final_,
            visemes,
            lang: Lang::En,
        }));
    }
}

/// The toneless pinyin syllables `word` splits into (rule 6), if it is pinyin of at least
/// `min` syllables (alone, a single syllable such as `Ma` is more likely a name or a word than
/// pinyin).
fn pinyin_split(word: &str, min: usize) -> Option<Vec<Syllable>> {
    let chars: Vec<char> = word.to_ascii_lowercase().chars().collect();
    let mut scratch = Output::default();
    super::pinyin::read_word(&chars, 0, chars.len(), &mut scratch).ok()?;
    let syllables = scratch.into_syllables();
    (syllables.len() >= min).then_some(syllables)
}

/// True if the lower-case word `chars[start..end]` is one of two or more lower-case words
/// joined by single spaces that are each one pinyin syllable (`我说ni hao`, `xie xie 你`): the run is read as
/// pinyin (rule 0), though `ni` and `hao` alone are also in the English dictionary.
fn in_pinyin_run(chars: &[char], start: usize, end: usize) -> bool {
    let lower_word = |a: usize, b: usize| {
        b > a
            && chars
                .get(a..b)
                .is_some_and(|w| w.iter().all(char::is_ascii_lowercase))
    };
    if !lower_word(start, end) {
        return false;
    }
    // One syllable each: `ti me` is not a way to write pinyin, `time` is English.
    let is_pinyin = |a: usize, b: usize| {
        let word: String = chars.get(a..b).unwrap_or_default().iter().collect();
        pinyin_split(&word, 1).is_some_and(|s| s.len() == 1)
    };
    let mut words = 1;
    // Words to the left.
    let mut b = start;
    while b >= 2 && chars.get(b - 1) == Some(&' ') {
        let mut a = b - 1;
        while a > 0 && chars.get(a - 1).is_some_and(char::is_ascii_lowercase) {
            a -= 1;
        }
        if !lower_word(a, b - 1) || !is_pinyin(a, b - 1) {
            break;
        }
        words += 1;
        b = a;
    }
    // Words to the right.
    let mut a = end;
    while chars.get(a) == Some(&' ') {
        let mut b = a + 1;
        while chars.get(b).is_some_and(char::is_ascii_lowercase) {
            b += 1;
        }
        if !lower_word(a + 1, b) || !is_pinyin(a + 1, b) {
            break;
        }
        words += 1;
        a = b;
    }
    words >= 2 && is_pinyin(start, end)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_letter_has_a_name_that_reads() {
        for c in 'A'..='Z' {
            let names = letter_name(c);
            assert!(!names.is_empty(), "{c}");
            for name in names {
                assert!(
                    PlainSyllable::parse(name).is_ok() || *name == "kiu",
                    "{c}: {name}"
                );
            }
        }
        assert!(letter_name('1').is_empty());
    }

    #[test]
    fn camel_case() {
        assert_eq!(camel_parts("WeChat"), ["We", "Chat"]);
        assert_eq!(camel_parts("iPhone"), ["i", "Phone"]);
        assert_eq!(camel_parts("hello"), ["hello"]);
    }

    #[test]
    fn toned_pinyin() {
        let chars: Vec<char> = "ni3 hao3".chars().collect();
        assert_eq!(toned_pinyin_end(&chars, 0), Some(3));
        let chars: Vec<char> = "CA1234".chars().collect();
        assert_eq!(toned_pinyin_end(&chars, 0), None);
        let chars: Vec<char> = "a4".chars().collect();
        assert_eq!(toned_pinyin_end(&chars, 0), None);
        let chars: Vec<char> = "xi1an1".chars().collect();
        assert_eq!(toned_pinyin_end(&chars, 0), Some(6));
    }
}
