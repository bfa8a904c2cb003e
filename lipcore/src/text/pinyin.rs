//! Reading pinyin text: tone digits, tone marks (precomposed or combining), no tones; ü as
//! `ü`, `v` or `u:`; words written together split into syllables.

use super::hanzi::{is_shared, read_shared};
use super::{Output, PinyinProblem, Reading, SkipKind, TextConfig, TextError};
use crate::phonology::{PlainSyllable, Tone};

/// One normalized letter of a pinyin word: `a`–`z`, `v` for ü, `ê`; with a tone mark if it
/// carried one, and the index of the source character it came from.
#[derive(Debug, Clone, Copy)]
struct Letter {
    letter: char,
    mark: Option<Tone>,
    source: usize,
}

/// A run of letters between separators and tone digits, with the digit that ends it.
#[derive(Debug, Default)]
struct LetterRun {
    letters: Vec<Letter>,
    /// The tone digits after the run, as written, and the index of the last one.
    digits: String,
    digits_end: usize,
    /// True if the run starts a chunk (after a space, apostrophe or hyphen): a syllable
    /// starting with a, o or e may begin it.
    chunk_start: bool,
}

/// Reads the whole text as pinyin.
pub(crate) fn read(chars: &[char], config: &TextConfig, out: &mut Output) -> Result<(), TextError> {
    let mut i = 0;
    while let Some(&c) = chars.get(i) {
        if is_word_start(c) {
            let end = word_end(chars, i);
            let mut next = end;
            let mut word = Output::default();
            match read_word(chars, i, end, &mut word) {
                Ok(()) => out.append(word),
                // An English word in Latin text (`OK`, `ni hao OK`): read as in Hanzi text.
                Err(e) if super::latin::is_english(chars, &e) => {
                    let mut j = i;
                    while j < end {
                        j = if chars
                            .get(j)
                            .is_some_and(|&c| super::latin::is_latin_letter(c))
                        {
                            super::latin::read(chars, j, out)
                        } else if let Some(next) = read_shared(chars, j, config, out) {
                            next
                        } else {
                            j + 1
                        };
                    }
                    next = j.max(end);
                }
                Err(e) => return Err(e),
            }
            i = next;
        } else if let Some(next) = read_shared(chars, i, config, out) {
            i = next;
        } else {
            i = out.skip_run(chars, i, |j| skipped(chars, j));
        }
    }
    Ok(())
}

/// The kind of character `i` and why it is skipped, if pinyin reading skips it.
fn skipped(chars: &[char], i: usize) -> Option<(SkipKind, &'static str)> {
    let &c = chars.get(i)?;
    let read = is_word_start(c) || is_shared(chars, i);
    (!read).then(|| {
        (
            SkipKind::of(c),
            "not a pinyin letter, digit or punctuation mark",
        )
    })
}

fn is_combining_mark(c: char) -> bool {
    ('\u{0300}'..='\u{036F}').contains(&c)
}

fn is_word_start(c: char) -> bool {
    c.is_alphabetic()
}

fn is_apostrophe(c: char) -> bool {
    matches!(c, '\'' | '’' | '‘' | 'ʼ' | '-' | '‐' | '‑')
}

/// The end of the word starting at `start`: letters, combining marks, tone digits after a
/// letter, `:` after u, and apostrophes or hyphens between letters.
fn word_end(chars: &[char], start: usize) -> usize {
    let mut i = start;
    while let Some(&c) = chars.get(i) {
        let prev = i.checked_sub(1).and_then(|j| chars.get(j)).copied();
        let next = chars.get(i + 1).copied();
        let continues = c.is_alphabetic()
            || is_combining_mark(c)
            || (c.is_ascii_digit() && i > start)
            || (c == ':' && matches!(prev, Some('u' | 'U')))
            || (is_apostrophe(c) && next.is_some_and(char::is_alphabetic));
        if !continues {
            break;
        }
        i += 1;
    }
    i
}

/// Splits the word `chars[start..end]` into letter runs, normalizing letters and marks.
fn letter_runs(chars: &[char], start: usize, end: usize) -> Result<Vec<LetterRun>, PinyinProblem> {
    let mut runs = Vec::new();
    let mut run = LetterRun {
        chunk_start: true,
        ..LetterRun::default()
    };
    let mut i = start;
    while i < end {
        let Some(&c) = chars.get(i) else { break };
        if is_apostrophe(c) {
            if !run.letters.is_empty() {
                runs.push(std::mem::take(&mut run));
            }
            run.chunk_start = true;
        } else if c.is_ascii_digit() {
            run.digits.push(c);
            run.digits_end = i;
            let next_is_digit = chars.get(i + 1).is_some_and(char::is_ascii_digit) && i + 1 < end;
            if !next_is_digit {
                runs.push(std::mem::take(&mut run));
                // Tone digits delimit syllables: no apostrophe is needed after one (xi1an1).
                run.chunk_start = true;
            }
        } else if c == ':' {
            // u: is ü (the `:` only continues a word after u).
            if let Some(last) = run.letters.last_mut() {
                last.letter = 'v';
            }
        } else if is_combining_mark(c) {
            let Some(last) = run.letters.last_mut() else {
                return Err(PinyinProblem::NotPinyinLetter(c, u32::from(c)));
            };
            match c {
                '\u{0304}' => set_mark(last, Tone::First)?,
                '\u{0301}' => set_mark(last, Tone::Second)?,
                '\u{030C}' => set_mark(last, Tone::Third)?,
                '\u{0300}' => set_mark(last, Tone::Fourth)?,
                '\u{0308}' if last.letter == 'u' => last.letter = 'v',
                '\u{0302}' if last.letter == 'e' => last.letter = 'ê',
                _ => return Err(PinyinProblem::NotPinyinLetter(c, u32::from(c))),
            }
        } else {
            for lower in c.to_lowercase() {
                if is_combining_mark(lower) {
                    // Lower-casing can decompose (İ → i̇): not pinyin.
                    return Err(PinyinProblem::NotPinyinLetter(c, u32::from(c)));
                }
                let (letter, mark) =
                    normalize(lower).ok_or(PinyinProblem::NotPinyinLetter(c, u32::from(c)))?;
                if !run.digits.is_empty() {
                    runs.push(std::mem::take(&mut run));
                }
                run.letters.push(Letter {
                    letter,
                    mark,
                    source: i,
                });
            }
        }
        i += 1;
    }
    if !run.letters.is_empty() || !run.digits.is_empty() {
        runs.push(run);
    }
    Ok(runs)
}

fn set_mark(letter: &mut Letter, tone: Tone) -> Result<(), PinyinProblem> {
    if letter.mark.is_some() {
        return Err(PinyinProblem::TwoToneMarks(letter.letter.to_string()));
    }
    letter.mark = Some(tone);
    Ok(())
}

/// A lower-case character as a pinyin letter and its tone mark.
fn normalize(c: char) -> Option<(char, Option<Tone>)> {
    use Tone::{First, Fourth, Second, Third};
    Some(match c {
        'a'..='z' => (c, None),
        'ü' => ('v', None),
        'ê' => ('ê', None),
        'ā' => ('a', Some(First)),
        'á' => ('a', Some(Second)),
        'ǎ' => ('a', Some(Third)),
        'à' => ('a', Some(Fourth)),
        'ē' => ('e', Some(First)),
        'é' => ('e', Some(Second)),
        'ě' => ('e', Some(Third)),
        'è' => ('e', Some(Fourth)),
        'ế' => ('ê', Some(Second)),
        'ề' => ('ê', Some(Fourth)),
        'ī' => ('i', Some(First)),
        'í' => ('i', Some(Second)),
        'ǐ' => ('i', Some(Third)),
        'ì' => ('i', Some(Fourth)),
        'ō' => ('o', Some(First)),
        'ó' => ('o', Some(Second)),
        'ǒ' => ('o', Some(Third)),
        'ò' => ('o', Some(Fourth)),
        'ū' => ('u', Some(First)),
        'ú' => ('u', Some(Second)),
        'ǔ' => ('u', Some(Third)),
        'ù' => ('u', Some(Fourth)),
        'ǖ' => ('v', Some(First)),
        'ǘ' => ('v', Some(Second)),
        'ǚ' => ('v', Some(Third)),
        'ǜ' => ('v', Some(Fourth)),
        'ń' => ('n', Some(Second)),
        'ň' => ('n', Some(Third)),
        'ǹ' => ('n', Some(Fourth)),
        'ḿ' => ('m', Some(Second)),
        _ => return None,
    })
}

/// Syllables that only stand alone as a whole word: the interjections ê, m, n, ng, hm, hng.
/// Inside a longer word they would split real syllables (hen → he + n).
fn is_standalone_only(s: &str) -> bool {
    matches!(s, "ê" | "m" | "n" | "ng" | "hm" | "hng")
}

/// The syllable a spelled candidate is, accepting the informal spellings `lue`/`nue` (for
/// lüe/nüe) and `jv`, `qv`, `xv`, `yv` (for ju, qu, xu, yu).
fn candidate(spelling: &str) -> Option<PlainSyllable> {
    if let Ok(s) = PlainSyllable::parse(spelling) {
        return Some(s);
    }
    let fixed = match spelling {
        "lue" | "nue" | "luer" | "nuer" => spelling.replacen('u', "v", 1),
        _ if spelling.starts_with(['j', 'q', 'x', 'y']) && spelling.get(1..2) == Some("v") => {
            spelling.replacen('v', "u", 1)
        }
        _ => return None,
    };
    PlainSyllable::parse(&fixed).ok()
}

/// A split of a letter run: syllables with their letter ranges.
type Split = Vec<(PlainSyllable, usize, usize)>;

/// Splits `letters` into syllables, or `None` if they are not pinyin.
///
/// Under the orthography rule (a syllable starting with a, o or e inside a word follows an
/// apostrophe), with ê m n ng hm hng only as whole words, the split is unique: where two
/// splits first differ, one takes a syllable X and the other X + w; the first then needs a
/// syllable starting with w that leaves, once w is removed, the start of a syllable again. No
/// w does: after n, g, r (erhua) or ng every continuation starts with a vowel (blocked) or
/// spells nothing, and no syllable starts with i, u, o, e, or a unless it is word-initial.
/// `lipcore/tests/text_front_end.rs` checks every pair of syllables.
fn split(letters: &[char], chunk_start: bool) -> Option<Split> {
    let n = letters.len();
    // first[p]: the first syllable (and its length) of a split of letters[p..], if any; the
    // longest that leaves a splittable rest. Linear in the run's length.
    let mut first: Vec<Option<(PlainSyllable, usize)>> = vec![None; n];
    let splittable = |first: &[Option<(PlainSyllable, usize)>], p: usize| {
        p == n || first.get(p).is_some_and(Option::is_some)
    };
    for p in (0..n).rev() {
        let found = (1..=7.min(n - p)).rev().find_map(|len| {
            if !splittable(&first, p + len) {
                return None;
            }
            let spelling: String = letters.iter().skip(p).take(len).collect();
            let syllable = candidate(&spelling)?;
            let whole = p == 0 && len == n;
            if is_standalone_only(&syllable.spelling()) && !whole {
                return None;
            }
            if spelling.starts_with(['a', 'o', 'e', 'ê']) && !(p == 0 && chunk_start) {
                return None;
            }
            Some((syllable, len))
        });
        if let Some(slot) = first.get_mut(p) {
            *slot = found;
        }
    }
    let mut split = Vec::new();
    let mut p = 0;
    while p < n {
        let (syllable, len) = (*first.get(p)?)?;
        split.push((syllable, p, p + len));
        p += len;
    }
    Some(split)
}

/// Reads the word `chars[start..end]`.
pub(crate) fn read_word(
    chars: &[char],
    start: usize,
    end: usize,
    out: &mut Output,
) -> Result<(), TextError> {
    let word: String = chars.get(start..end).unwrap_or_default().iter().collect();
    let not_pinyin = |problem| TextError::NotPinyin {
        word: word.clone(),
        position: start,
        problem,
    };
    let runs = letter_runs(chars, start, end).map_err(not_pinyin)?;
    for run in runs {
        let letters: Vec<char> = run.letters.iter().map(|l| l.letter).collect();
        if letters.is_empty() {
            return Err(not_pinyin(PinyinProblem::BadToneDigit(run.digits)));
        }
        let digit_tone = match run.digits.as_str() {
            "" => None,
            d => {
                let mut it = d.chars();
                let tone = it.next().and_then(Tone::from_digit);
                match (tone, it.next()) {
                    (Some(tone), None) => Some(tone),
                    _ => return Err(not_pinyin(PinyinProblem::BadToneDigit(run.digits))),
                }
            }
        };
        let Some(split) = split(&letters, run.chunk_start) else {
            return Err(not_pinyin(PinyinProblem::NotSyllables));
        };
        let count = split.len();
        for (k, (syllable, a, b)) in split.into_iter().enumerate() {
            // `split` cuts `letters`, which are the run's letters: every span is in the run.
            let span = run.letters.get(a..b);
            debug_assert!(
                span.is_some(),
                "span {a}..{b} of {} letters",
                run.letters.len()
            );
            let Some(span) = span else { continue };
            let spelled: String = span.iter().map(|l| l.letter).collect();
            let marks: Vec<Tone> = span.iter().filter_map(|l| l.mark).collect();
            let mark = match marks.as_slice() {
                [] => None,
                [tone] => Some(*tone),
                _ => return Err(not_pinyin(PinyinProblem::TwoToneMarks(spelled))),
            };
            let is_last = k + 1 == count;
            let tone = match (mark, is_last.then_some(digit_tone).flatten()) {
                (Some(_), Some(_)) => return Err(not_pinyin(PinyinProblem::MarkAndDigit(spelled))),
                (Some(t), None) | (None, Some(t)) => Some(t),
                (None, None) => None,
            };
            let first = span.first().map_or(start, |l| l.source);
            let mut last = span.last().map_or(start, |l| l.source);
            if is_last && digit_tone.is_some() {
                last = run.digits_end;
            }
            let text: String = chars.get(first..=last).unwrap_or_default().iter().collect();
            out.syllable(text, first, Reading { syllable, tone });
        }
    }
    Ok(())
}
