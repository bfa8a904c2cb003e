//! Reading Hanzi text: runs of Han characters, numbers, punctuation, and diagnostics for the
//! rest.

use pinyin::ToPinyin;

use super::bilstm::Encoded;
use super::disambig::{self, RunView};
use super::polyphone::{self, Context};
use super::{
    Output, Reading, SkipKind, TextConfig, erhua, is_silent, latin, normalize, pause_kind, sandhi,
};

/// True for a Han character: the CJK ideograph blocks, 〇, and anything the `pinyin` crate
/// has a reading for.
pub(crate) fn is_han(c: char) -> bool {
    matches!(c,
        '\u{3007}'
        | '\u{3400}'..='\u{4DBF}'
        | '\u{4E00}'..='\u{9FFF}'
        | '\u{F900}'..='\u{FAFF}'
        | '\u{20000}'..='\u{2FA1F}'
        | '\u{30000}'..='\u{323AF}')
        || c.to_pinyin().is_some()
}

/// Symbols read as words: the temperature units.
fn symbol_words(c: char) -> Option<&'static str> {
    match c {
        '℃' => Some("摄氏度"),
        '℉' => Some("华氏度"),
        _ => None,
    }
}

/// Reads a symbol as its words, each syllable with the symbol as its text.
fn read_symbol(c: char, words: &str, position: usize, out: &mut Output) {
    for reading in words.chars().filter_map(polyphone::char_default) {
        out.syllable(c.to_string(), position, reading);
    }
}

/// Reads what Hanzi and pinyin text read alike at character `i`: a number, a symbol read as
/// words, a pause, a silent character. Returns the index after it, or `None` (nothing read)
/// when character `i` is none of these.
pub(crate) fn read_shared(
    chars: &[char],
    i: usize,
    config: &TextConfig,
    out: &mut Output,
) -> Option<usize> {
    let &c = chars.get(i)?;
    if let Some(next) = normalize::read(chars, i, config, out) {
        Some(next)
    } else if let Some(words) = symbol_words(c) {
        read_symbol(c, words, i, out);
        Some(i + 1)
    } else if let Some(kind) = pause_kind(c) {
        out.pause(kind, i);
        Some(i + 1)
    } else if is_silent(c) {
        Some(i + 1) // Nothing to say.
    } else {
        None
    }
}

/// True if [`read_shared`] reads character `i`.
pub(crate) fn is_shared(chars: &[char], i: usize) -> bool {
    chars.get(i).is_some_and(|&c| {
        normalize::starts(chars, i)
            || symbol_words(c).is_some()
            || pause_kind(c).is_some()
            || is_silent(c)
    })
}

/// A reading written after a Han character, `行(hang2)` or `行（hang2）`: the reading (pinyin
/// with a tone digit, ü as `v`, `u:` or `ü`) and the index after the closing bracket. `None`
/// if character `i` is not a Han character followed by such a group (the brackets are then
/// silent, as everywhere). The overridden character is a word of its own: the run of Han
/// characters ends before it (a 一 or 不 just before it takes the tone of a run's end).
fn override_at(chars: &[char], i: usize) -> Option<(Reading, usize)> {
    if !chars.get(i).is_some_and(|&c| is_han(c)) || !matches!(chars.get(i + 1), Some('(' | '（')) {
        return None;
    }
    let mut spelling = String::new();
    let mut j = i + 2;
    loop {
        match chars.get(j) {
            Some(')' | '）') => break,
            Some(&c)
                if (c.is_ascii_alphanumeric() || c == ':' || c == 'ü') && spelling.len() < 12 =>
            {
                spelling.push(c.to_ascii_lowercase());
            }
            _ => return None,
        }
        j += 1;
    }
    let spelling = spelling.replace("u:", "v").replace('ü', "v");
    let reading = Reading::parse(&spelling).filter(|r| r.tone.is_some())?;
    Some((reading, j + 1))
}

/// Reads the whole text as Hanzi.
pub(crate) fn read(chars: &[char], raw: &[char], config: &TextConfig, out: &mut Output) {
    let mut i = 0;
    // The disambiguator's BiLSTM encoding of the current sentence, shared by its runs.
    let mut sentence = None;
    while let Some(&c) = chars.get(i) {
        if let Some((reading, after)) = override_at(chars, i) {
            // The reading the text gives the character: its own syllable, as written.
            out.syllable(c.to_string(), i, reading);
            i = after;
        } else if is_han(c)
            && let Some(first) = polyphone::char_default(c)
        {
            // The run of readable Han characters, with their default readings (computed once:
            // they are the readings of every character no phrase covers).
            let mut defaults = vec![first];
            let mut end = i + 1;
            while let Some(reading) = chars
                .get(end)
                .filter(|&&c| is_han(c) && override_at(chars, end).is_none())
                .and_then(|&c| polyphone::char_default(c))
            {
                defaults.push(reading);
                end += 1;
            }
            read_run(chars, raw, i, &defaults, config, &mut sentence, out);
            i = end;
        } else if latin::is_latin_letter(c) {
            i = latin::read(chars, i, out);
        } else if let Some(next) = read_shared(chars, i, config, out) {
            i = next;
        } else {
            i = out.skip_run(chars, i, |j| skipped(chars, j));
        }
    }
}

/// The kind of character `i` and why it is skipped, if Hanzi reading skips it.
fn skipped(chars: &[char], i: usize) -> Option<(SkipKind, &'static str)> {
    let &c = chars.get(i)?;
    let read = (is_han(c) && polyphone::char_default(c).is_some()) || is_shared(chars, i);
    if read {
        None
    } else if is_han(c) {
        Some((
            SkipKind::UnreadableHan,
            "no reading is known for this Han character",
        ))
    } else if c.is_alphabetic() {
        Some((
            SkipKind::of(c),
            "letters of other scripts are not read in Hanzi text",
        ))
    } else {
        Some((
            SkipKind::of(c),
            "not a Han character, digit or punctuation mark",
        ))
    }
}

/// The readings of the run of readable Han characters at `start` (default readings
/// `defaults`) before the learned disambiguator, with what it needs to see them.
struct RunReadings {
    segmentation: polyphone::Segmentation,
    readings: Vec<Reading>,
}

fn run_readings(
    chars: &[char],
    start: usize,
    defaults: &[Reading],
    config: &TextConfig,
) -> Option<RunReadings> {
    let run = chars.get(start..start + defaults.len())?;
    let text: String = run.iter().collect();
    let byte_at = polyphone::byte_offsets(&text);

    let segmentation = polyphone::segment(&text, &byte_at);
    let segments = &segmentation.segments;
    let mut readings = polyphone::word_readings(&text, &byte_at, defaults, segments);
    if readings.len() != run.len() {
        // The segments cover the run, so this cannot happen; read the characters' defaults
        // rather than misalign.
        readings = defaults.to_vec();
    }
    if config.context_rules {
        let ctx = Context {
            text: chars,
            run_start: start,
            words: &segmentation.words,
            segments,
        };
        polyphone::apply_context_rules(&ctx, &mut readings);
    }
    Some(RunReadings {
        segmentation,
        readings,
    })
}

/// The run of readable Han characters that holds character `target`: its start and defaults.
fn run_at(chars: &[char], target: usize) -> Option<(usize, Vec<Reading>)> {
    let readable = |j: usize| {
        chars
            .get(j)
            .filter(|&&c| is_han(c))
            .and_then(|&c| polyphone::char_default(c))
    };
    readable(target)?;
    let mut start = target;
    while start > 0 && readable(start - 1).is_some() {
        start -= 1;
    }
    let mut defaults = Vec::new();
    let mut end = start;
    while let Some(r) = readable(end) {
        defaults.push(r);
        end += 1;
    }
    Some((start, defaults))
}

/// The disambiguator's training example for character `target` of `chars` (default config).
pub(crate) fn training_example(chars: &[char], target: usize) -> Option<disambig::TrainingExample> {
    let (start, defaults) = run_at(chars, target)?;
    let config = TextConfig::default();
    let r = run_readings(chars, start, &defaults, &config)?;
    let view = RunView {
        text: chars,
        raw: chars,
        run_start: start,
        words: &r.segmentation.words,
        segments: &r.segmentation.segments,
        defaults: &defaults,
    };
    disambig::features(&view, &r.readings, target - start).map(disambig::training_example)
}

/// Reads the run of readable Han characters at `start`, whose default readings are `defaults`.
fn read_run(
    chars: &[char],
    raw: &[char],
    start: usize,
    defaults: &[Reading],
    config: &TextConfig,
    sentence: &mut Option<Encoded>,
    out: &mut Output,
) {
    let Some(run) = chars.get(start..start + defaults.len()) else {
        return;
    };
    let Some(RunReadings {
        segmentation,
        mut readings,
    }) = run_readings(chars, start, defaults, config)
    else {
        return;
    };
    if config.context_rules {
        let view = RunView {
            text: chars,
            raw,
            run_start: start,
            words: &segmentation.words,
            segments: &segmentation.segments,
            defaults,
        };
        let choices = disambig::apply(&view, &mut readings, sentence);
        polyphone::apply_surnames(chars, start, &segmentation.segments, &mut readings);
        if config.ambiguity_diagnostics {
            // A decision the surname rule overruled is no longer the reading (nor ambiguous).
            let still_read = |c: &&disambig::Choice| {
                readings
                    .get(c.index)
                    .is_some_and(|r| r.syllable.pinyin(r.tone) == c.reading)
            };
            for choice in choices
                .iter()
                .filter(|c| c.confidence < disambig::AMBIGUOUS)
                .filter(still_read)
            {
                if let Some(&c) = run.get(choice.index) {
                    let position = start + choice.index;
                    out.diagnostic(position, choice.message(c, position));
                }
            }
        }
    }
    sandhi::apply(run, &mut readings, config.tone_sandhi);
    for syllable in erhua::merge(run, &segmentation.segments, &readings, config.erhua) {
        let text: String = run.iter().skip(syllable.start).take(syllable.len).collect();
        out.syllable(text, start + syllable.start, syllable.reading);
    }
}
