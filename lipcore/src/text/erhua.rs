//! 儿化 (erhua): when 儿 is a rhotic suffix rather than a syllable of its own.
//!
//! In an erhua word (哪儿, 这儿, 一点儿, 玩儿, 一会儿, 小孩儿, …) 儿 is not pronounced as
//! the syllable er: it curls the tongue tip at the end of the previous syllable's final, which
//! becomes one rhotacized syllable (哪儿 nǎr, 一点儿 yìdiǎnr). The output merges the two
//! characters into one syllable: `text` is both characters, `position` the first's, `pinyin`
//! the base syllable with `r` before the tone digit (`nar3`, `dianr3`), `final` the base final
//! with `r` (`ar`, `ianr`), and the visemes the base final's, coda i/n deleted, ending in the
//! retroflex V7_ZH (the phonetic rules are in [`crate::phonology`], rule 11).
//!
//! 儿 is the erhua suffix only in a word the lexicon lists that ends in it (这儿, 哪儿, 一会儿,
//! 一点儿, 小孩儿, 花儿, 玩儿, 事儿, …: the characters before it and 儿 are a lexicon word), and
//! it is **its own syllable** `er2` when:
//! - it starts a word of the lexicon (儿童, 儿子, 儿科, 儿歌, 儿女: 自闭症儿童 keeps its five
//!   syllables, whatever the segmentation made of the characters before), starts a word of the
//!   segmentation, or follows no Han syllable (text start, a pause);
//! - no word of the lexicon ends in it (a name or transliteration: 笛卡儿, 瑚儿);
//! - it means "child, son" after one of the morphemes in [`CHILD_MORPHEMES`] (女儿, 婴儿,
//!   幼儿园, 孤儿, 健儿, 托儿所, 新生儿, 宠儿, …): these are compounds with the noun 儿, read
//!   with a full syllable;
//! - the syllable before has no rhotic form (er, ê, m, n, ng);
//! - [`TextConfig::erhua`](super::TextConfig::erhua) is off.
//!
//! The lexicon (jieba's word list) lists the common erhua words, with the noun compounds of
//! 儿, which the rules above tell apart.

use super::Reading;
use super::polyphone::{PhraseDictionary, Segment};

/// Morphemes before which 儿 is the noun "child, son" and keeps its own syllable.
pub const CHILD_MORPHEMES: &[char] = &[
    '女', '婴', '幼', '孤', '健', '男', '胎', '宠', '少', '孙', '侄', '乳', '弃', '产', '患', '妻',
    '育', '托', '生', '血', '潮', '运', '馨', '犬',
];

/// The characters `from..to` of `chars` as a string, if in range.
fn word(chars: &[char], from: usize, to: usize) -> Option<String> {
    chars.get(from..to).map(|w| w.iter().collect())
}

/// True if a word of the lexicon of 2–4 characters ends with character `i`.
fn ends_listed_word(chars: &[char], i: usize) -> bool {
    let dict = PhraseDictionary::get();
    (1..=3).any(|k| {
        i.checked_sub(k)
            .and_then(|from| word(chars, from, i + 1))
            .is_some_and(|w| dict.count(&w).is_some())
    })
}

/// True if a word of the lexicon of 2–4 characters starts with character `i`.
fn starts_listed_word(chars: &[char], i: usize) -> bool {
    let dict = PhraseDictionary::get();
    (2..=4).any(|k| word(chars, i, i + k).is_some_and(|w| dict.count(&w).is_some()))
}

/// One spoken syllable of a run, after erhua merging.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct RunSyllable {
    /// Index of its first character in the run.
    pub(crate) start: usize,
    /// Number of characters (2 for a merged erhua syllable).
    pub(crate) len: usize,
    pub(crate) reading: Reading,
}

/// Merges erhua 儿 into the previous syllable, by the rules above.
pub(crate) fn merge(
    chars: &[char],
    segments: &[Segment],
    readings: &[Reading],
    enabled: bool,
) -> Vec<RunSyllable> {
    let mut out: Vec<RunSyllable> = Vec::with_capacity(readings.len());
    // For each character: its offset in its word and the word's length.
    let mut segment_of = Vec::with_capacity(chars.len());
    for seg in segments {
        for offset in 0..seg.len {
            segment_of.push((offset, seg.len));
        }
    }
    for (i, &reading) in readings.iter().enumerate() {
        let starts_word = segment_of
            .get(i)
            .is_none_or(|&(offset, len)| offset == 0 && len > 1);
        let after_child_morpheme = i
            .checked_sub(1)
            .and_then(|j| chars.get(j))
            .is_some_and(|c| CHILD_MORPHEMES.contains(c));
        let is_er = chars.get(i) == Some(&'儿');
        let is_suffix = enabled
            && is_er
            && !starts_word
            && !after_child_morpheme
            && ends_listed_word(chars, i)
            && !starts_listed_word(chars, i);
        if is_suffix
            && let Some(last) = out.last_mut()
            && last.len == 1
            && let Ok(rhotic) = last.reading.syllable.with_erhua()
        {
            last.reading.syllable = rhotic;
            last.len = 2;
            continue;
        }
        out.push(RunSyllable {
            start: i,
            len: 1,
            reading,
        });
    }
    out
}
