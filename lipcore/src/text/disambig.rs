//! A learned polyphone disambiguator: an averaged perceptron over the context of each
//! polyphonic character, with a character BiLSTM's second opinion, applied after the dictionary
//! and the context rules of [`polyphone`](super::polyphone).
//!
//! # What it decides
//! For each character the model knows (the characters of its training data with more than one
//! candidate reading; 儿 is left to [`erhua`](super::erhua)), it scores each candidate reading
//! — the readings the training data gave the character, plus the reading the dictionary and
//! rules gave it here (the *system* reading) — and keeps the best. The features of a candidate
//! are, each paired with the character and the candidate:
//! - a bias (the character's prior over its readings);
//! - the characters at offsets −3…+3 and the n-grams (−2,−1), (−1,+1), (+1,+2), (−3…−1),
//!   (−2,−1,+1), (−1,+1,+2), (+1…+3) around it (non-Han characters as their class: digit,
//!   letter, pause, other; `^`/`$` beyond the text);
//! - the word of the unigram segmentation that holds it, its place in that word, and the words
//!   before and after;
//! - the system reading and where it came from (a phrase-dictionary word, a context rule, or
//!   the character's default);
//! - for each string of 2 to 4 Han characters around it that is not a word of the phrase
//!   dictionary, whether a large phrase list (phrase-pinyin-data's `large_pinyin`, 400,000
//!   words and set phrases; `data/phrase_readings.bin`) reads the character there as the
//!   candidate, by the string's length (also shared by all characters): word knowledge for
//!   the contexts that twenty sentences a character never show (操纵杆 gǎn, 贴吧 bā). The
//!   phrase dictionary's own words are left out: their reading is already the system reading
//!   (大夫 dàifu, where the list has the official dàfū);
//!
//! and, shared by all characters (the evidence that a rare character's few examples cannot
//! give), whether the candidate *is* the system reading, by where that came from, and whether it
//! has the system reading's syllable.
//!
//! # A second opinion
//! The perceptron learns from CPP's development split (9,900 sentences, about 16 per
//! character). g2pM's character BiLSTM (`text::bilstm`, private) learned from its training
//! split (79,000) and misses other sentences: of the dev split's lines, the two models miss 288
//! and 259, only 98 of them both. Each candidate's score is the mean of the two models'
//! log-probabilities (this model's softmax at `TEMPERATURE` over its own candidates, the
//! BiLSTM's over all the candidates; a model that does not weigh a candidate gives it
//! `FLOOR`). The candidates are this model's, the readings the `pinyin` crate's data gives
//! the character, and the BiLSTM's own best reading there. Two exceptions keep this model
//! alone: the characters of `RULED` (the context rules decide them), and a reading from a
//! phrase-dictionary word (的确 dí, 目的地 dì: CPP's sample reads 的 only as de, and the
//! BiLSTM is sure of it).
//!
//! # Accuracy
//! On the CPP benchmark's dev split (the marked polyphone of each sentence, toneful), the whole
//! front end in 5-fold cross-validation (this model trained on four fifths, the BiLSTM as
//! shipped: it never saw dev sentences in training, though g2pM's authors chose its checkpoint
//! on dev): **97.62 %** (toneless 98.86 %), against 97.05 % (98.56 %) for this model alone;
//! the BiLSTM alone reads 97.37 %. The shipped model is trained on all of dev
//! (`tools/polyphone/README.md` has the figures and what was tried).
//!
//! # The data
//! `lipcore/data/polyphone_model.bin`, written by `lipcore/examples/train_polyphone.rs`
//! (format there and in [`Model::parse`]), embedded with `include_bytes!` and read in place:
//! the candidate table (a few kB) is parsed once, the weights (sorted hashed keys, `i16`
//! weights) are binary-searched where they lie. Keys are 32-bit FNV-1a hashes of feature,
//! character and candidate: a collision costs a little accuracy, never correctness. The phrase
//! list is `data/phrase_readings.bin` (`tools/polyphone/phrase_readings.py`, sources and licence
//! in `data/LICENSE-phrase-readings.txt`): sorted 32-bit hashes of (phrase, place, reading),
//! binary-searched in place.
//!
//! The BiLSTM's weights are `data/g2pm_bilstm.bin` (see `text::bilstm`).
//!
//! The confidence of a decision is the softmax probability of the chosen candidate over all
//! candidates (of the combined scores); it and the alternatives are what [`Choice`] reports.

use std::collections::HashMap;
use std::sync::OnceLock;

use super::Reading;
use super::bilstm::{CharLstm, Encoded, sentence_around};
use super::polyphone::{PhraseDictionary, Segment};

const MODEL: &[u8] = include_bytes!("../../data/polyphone_model.bin");
const MAGIC: &[u8; 4] = b"LPM1";

/// The minority readings of polyphonic characters in a large phrase list
/// (`tools/polyphone/phrase_readings.py`): `LPR1`, u32 n, n ascending u32 [`phrase_key`]s.
const PHRASE_READINGS: &[u8] = include_bytes!("../../data/phrase_readings.bin");

/// The key of `phrase` reading its character at `position` as `reading` (tone-numbered).
fn phrase_key(phrase: &[char], position: usize, reading: &str) -> u32 {
    let mut h = Fnv::new().bytes(b"lp");
    let mut utf8 = [0u8; 4];
    for &c in phrase {
        h = h.bytes(c.encode_utf8(&mut utf8).as_bytes());
    }
    let h = h
        .bytes(&[position.min(255) as u8])
        .bytes(reading.as_bytes())
        .0;
    (h >> 32) as u32 ^ (h as u32)
}

/// True if the phrase list reads `phrase`'s character at `position` as `reading`, a reading
/// that is not the character's most frequent one in the list.
fn phrase_reads(phrase: &[char], position: usize, reading: &str) -> bool {
    let Some(keys) = PHRASE_READINGS
        .strip_prefix(b"LPR1")
        .and_then(|r| r.get(4..))
    else {
        return false;
    };
    let key = phrase_key(phrase, position, reading);
    let key_at = |i: usize| -> u32 {
        keys.get(4 * i..4 * i + 4)
            .and_then(|b| b.try_into().ok())
            .map_or(u32::MAX, u32::from_le_bytes)
    };
    let (mut lo, mut hi) = (0, keys.len() / 4);
    while lo < hi {
        let mid = (lo + hi) / 2;
        match key_at(mid).cmp(&key) {
            std::cmp::Ordering::Less => lo = mid + 1,
            std::cmp::Ordering::Greater => hi = mid,
            std::cmp::Ordering::Equal => return true,
        }
    }
    false
}

/// The characters of the context rules (`polyphone`'s table, 为 among them) and 传: their readings are
/// grammatical constructions (particles, verb or classifier, V不了; 为 wèi "for" or wéi "be, as")
/// that twenty Wikipedia sentences a character cannot teach, and the rules and defaults read
/// everyday text better than the model (为人民服务). 传 is the verb chuán in running text;
/// zhuàn "biography" comes in words the lexicon reads (传记, 自传, 水浒传), while CPP's balanced
/// sampling taught the model zhuàn before verb complements (上传到, 传给).
const RULED: &[char] = &[
    '得', '地', '了', '着', '长', '数', '教', '还', '背', '行', '种', '觉', '削', '剥', '嚼', '系',
    '盛', '为', '传',
];

/// Decisions less confident than this are reported as ambiguous (with
/// [`TextConfig::ambiguity_diagnostics`](super::TextConfig::ambiguity_diagnostics)).
pub const AMBIGUOUS: f64 = 0.8;

/// The softmax temperature of the confidence, in perceptron units: the one of least log-loss
/// of the gold reading in `train_polyphone`'s cross-validation (`CV=1`; 2–24 tried, 4 best).
const TEMPERATURE: f64 = 4.0;

impl Choice {
    /// The diagnostic message for the decision on character `c` at text position `position`:
    /// `ambiguous reading of 行 at character 5: read hang2 (confidence 0.62); alternatives:
    /// xing2 (0.38)`.
    pub(crate) fn message(&self, c: char, position: usize) -> String {
        let alternatives: Vec<String> = self
            .alternatives
            .iter()
            .map(|(r, p)| format!("{r} ({p:.2})"))
            .collect();
        format!(
            "ambiguous reading of {c} at character {position}: read {} (confidence {:.2}); \
             alternatives: {}",
            self.reading,
            self.confidence,
            alternatives.join(", ")
        )
    }
}

/// For a character with more than one reading in training, when this model decides alone (a
/// phrase-dictionary word's reading), the context (all features but the bias) must favour the
/// new reading over the system one by more than this many perceptron units: the training data
/// samples each reading of such a character about equally, so its prior there is not its prior
/// in running text.
pub const CONTEXT_MARGIN: f64 = 1.0;

/// Whether a phrase-dictionary word's reading is kept whatever the model says.
const PROTECT_DICT: bool = false;

/// Where the system reading of a character came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Source {
    /// A word of the phrase dictionary with its reading.
    Dict,
    /// A context rule changed the default.
    Rule,
    /// The character's default reading.
    Default,
}

impl Source {
    fn tag(self) -> u8 {
        match self {
            Source::Dict => b'd',
            Source::Rule => b'r',
            Source::Default => b'-',
        }
    }
}

/// A run as the disambiguator sees it.
pub(crate) struct RunView<'a> {
    /// The whole text (its characters width-folded).
    pub(crate) text: &'a [char],
    /// The whole text as written (the same characters before width folding): what the
    /// BiLSTM reads, as it was trained on.
    pub(crate) raw: &'a [char],
    /// Index of the run's first character in `text`.
    pub(crate) run_start: usize,
    /// The run's words (the unigram segmentation).
    pub(crate) words: &'a [Segment],
    /// The run's finer segments (what readings come from).
    pub(crate) segments: &'a [Segment],
    /// The characters' default readings.
    pub(crate) defaults: &'a [Reading],
}

/// A decision of the model on one character: what it read, how sure it is, and the readings it
/// weighed against it.
#[derive(Debug, Clone, PartialEq)]
pub struct Choice {
    /// Index of the character in the run.
    pub(crate) index: usize,
    /// The reading chosen, tone-numbered pinyin.
    pub reading: String,
    /// Softmax probability of the chosen reading, 0–1.
    pub confidence: f64,
    /// The other candidates, most probable first, as tone-numbered pinyin with their
    /// probabilities.
    pub alternatives: Vec<(String, f64)>,
}

/// FNV-1a, 64 bits.
#[derive(Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    const fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(mut self, bytes: &[u8]) -> Fnv {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
        self
    }
    fn char(self, c: char) -> Fnv {
        self.bytes(&u32::from(c).to_le_bytes())
    }
}

/// The key of feature `feature` for character `c` (`*` for a shared feature) and candidate
/// `candidate` (`=` for the agreement features).
fn key(feature: u64, c: char, candidate: &str) -> u32 {
    let h = Fnv::new()
        .bytes(&feature.to_le_bytes())
        .char(c)
        .bytes(candidate.as_bytes())
        .0;
    (h >> 32) as u32 ^ (h as u32)
}

/// The class a context character is seen as.
fn class(c: Option<char>, before: bool) -> char {
    match c {
        None if before => '^',
        None => '$',
        Some(c) if super::hanzi::is_han(c) => c,
        Some(c) if c.is_ascii_digit() || super::numerals::digit_value(c).is_some() => '0',
        Some(c) if c.is_alphabetic() => 'a',
        Some(c) => match super::pause_kind(c) {
            Some(super::PauseKind::Long) => '。',
            Some(super::PauseKind::Short) => '，',
            None => '_',
        },
    }
}

/// The features of character `i` of the run: context features (paired with character and
/// candidate) and the system reading's source.
pub(crate) struct Features {
    /// The character.
    pub(crate) c: char,
    context: Vec<u64>,
    source: Source,
    /// The system reading, tone-numbered.
    sys: String,
    /// Its syllable without tone.
    sys_plain: String,
    /// The Han strings of 2 to 4 characters around the character, each with the character's
    /// place in it (what [`phrase_reads`] is asked about).
    spans: Vec<(Vec<char>, usize)>,
}

impl Features {
    /// The keys of `candidate` without the bias (the character's prior): what the context, the
    /// system reading and the agreement with it say.
    pub(crate) fn context_keys(&self, candidate: &str) -> Vec<u32> {
        let mut keys = self.keys(candidate);
        if !keys.is_empty() {
            keys.remove(0);
        }
        keys
    }

    /// The keys of candidate `candidate` (tone-numbered pinyin).
    pub(crate) fn keys(&self, candidate: &str) -> Vec<u32> {
        let mut keys: Vec<u32> = self
            .context
            .iter()
            .map(|&f| key(f, self.c, candidate))
            .collect();
        if candidate == self.sys {
            let f = Fnv::new().bytes(b"agree").bytes(&[self.source.tag()]).0;
            keys.push(key(f, '*', "="));
            keys.push(key(f, self.c, "="));
        }
        for (span, place) in &self.spans {
            if phrase_reads(span, *place, candidate) {
                let f = Fnv::new().bytes(b"lp").bytes(&[span.len() as u8]).0;
                keys.push(key(f, '*', "="));
                keys.push(key(f, self.c, candidate));
            }
        }
        if candidate.trim_end_matches(|c: char| c.is_ascii_digit()) == self.sys_plain {
            let f = Fnv::new().bytes(b"plain").bytes(&[self.source.tag()]).0;
            keys.push(key(f, '*', "="));
        }
        keys
    }

    /// True if the model may change the system reading: not for the characters the context
    /// rules read ([`RULED`]), nor in a word of the phrase dictionary (whose reading is
    /// attested for the word, where the model knows only the character).
    pub(crate) fn decides(&self) -> bool {
        !RULED.contains(&self.c) && (!PROTECT_DICT || self.source != Source::Dict)
    }

    /// The system reading.
    pub(crate) fn sys(&self) -> &str {
        &self.sys
    }
}

/// The features of character `i` of the run, whose readings so far are `readings`.
pub(crate) fn features(view: &RunView<'_>, readings: &[Reading], i: usize) -> Option<Features> {
    let at = view.run_start + i;
    let &c = view.text.get(at)?;
    let ctx = |o: isize| -> char {
        let j = at as isize + o;
        class(
            usize::try_from(j)
                .ok()
                .and_then(|j| view.text.get(j))
                .copied(),
            o < 0,
        )
    };
    let mut context = Vec::with_capacity(24);
    let mut push = |tag: &[u8], chars: &[char]| {
        let mut h = Fnv::new().bytes(tag);
        for &c in chars {
            h = h.char(c);
        }
        context.push(h.0);
    };
    push(b"b", &[]);
    let (m3, m2, m1, p1, p2, p3) = (ctx(-3), ctx(-2), ctx(-1), ctx(1), ctx(2), ctx(3));
    push(b"-3", &[m3]);
    push(b"-2", &[m2]);
    push(b"-1", &[m1]);
    push(b"+1", &[p1]);
    push(b"+2", &[p2]);
    push(b"+3", &[p3]);
    push(b"-21", &[m2, m1]);
    push(b"-1+1", &[m1, p1]);
    push(b"+12", &[p1, p2]);
    push(b"-321", &[m3, m2, m1]);
    push(b"-21+1", &[m2, m1, p1]);
    push(b"-1+12", &[m1, p1, p2]);
    push(b"+123", &[p1, p2, p3]);
    // The word holding the character, its place in it, and its neighbours.
    let run = view
        .text
        .get(view.run_start..view.run_start + view.defaults.len())
        .unwrap_or_default();
    let word_chars = |w: &Segment| run.get(w.start..w.start + w.len).unwrap_or_default();
    if let Some(w) = view
        .words
        .iter()
        .position(|w| w.start <= i && i < w.start + w.len)
    {
        let word = view.words.get(w);
        if let Some(word) = word {
            push(b"w", word_chars(word));
            let place = char::from(b'0' + (i - word.start).min(9) as u8);
            let len = char::from(b'0' + word.len.min(9) as u8);
            push(b"wp", &[place, len]);
        }
        match w.checked_sub(1).and_then(|p| view.words.get(p)) {
            Some(prev) => push(b"w-", word_chars(prev)),
            None => push(b"w-", &[m1]),
        }
        match view.words.get(w + 1) {
            Some(next) => push(b"w+", word_chars(next)),
            None => push(b"w+", &[p1]),
        }
    }
    let sys_reading = readings.get(i)?;
    let sys = sys_reading.syllable.pinyin(sys_reading.tone);
    let in_phrase = view
        .segments
        .iter()
        .find(|s| s.start <= i && i < s.start + s.len)
        .is_some_and(|s| {
            s.len > 1
                && run.get(s.start..s.start + s.len).is_some_and(|w| {
                    PhraseDictionary::get().is_phrase(&w.iter().collect::<String>())
                })
        });
    let source = if in_phrase {
        Source::Dict
    } else if view.defaults.get(i) != Some(sys_reading) {
        Source::Rule
    } else {
        Source::Default
    };
    {
        let mut h = Fnv::new().bytes(b"sys").bytes(&[source.tag()]);
        h = h.bytes(sys.as_bytes());
        context.push(h.0);
    }
    let mut spans = Vec::new();
    for len in 2..=4usize {
        for start in (at + 1).saturating_sub(len)..=at {
            // A word of the phrase dictionary speaks for itself (its reading is the system
            // reading's source): the list is asked about the strings it does not have.
            if let Some(span) = view.text.get(start..start + len)
                && span.iter().all(|&c| super::hanzi::is_han(c))
                && !PhraseDictionary::get().is_phrase(&span.iter().collect::<String>())
            {
                spans.push((span.to_vec(), at - start));
            }
        }
    }
    Some(Features {
        c,
        context,
        source,
        spans,
        sys_plain: sys_reading.syllable.spelling(),
        sys,
    })
}

/// The parsed model: candidates per character, and the weights in place.
pub(crate) struct Model {
    candidates: HashMap<char, Vec<(String, Reading)>>,
    keys: &'static [u8],
    weights: &'static [u8],
    /// Weights are perceptron units × `scale`.
    scale: f64,
}

impl Model {
    /// The embedded model, parsed on first use (an unreadable model is an empty one: a test
    /// checks the shipped one reads).
    pub(crate) fn get() -> &'static Model {
        static MODEL_CELL: OnceLock<Model> = OnceLock::new();
        MODEL_CELL.get_or_init(|| Model::parse(MODEL).unwrap_or_else(Model::empty))
    }

    fn empty() -> Model {
        Model {
            candidates: HashMap::new(),
            keys: &[],
            weights: &[],
            scale: 1.0,
        }
    }

    /// `LPM1`, u32 scale, u32 length + UTF-8 candidate lines `C<TAB>r1 r2 …\n`, u32 n, n u32
    /// keys (ascending), n i16 weights; little-endian.
    fn parse(data: &'static [u8]) -> Option<Model> {
        let rest = data.strip_prefix(MAGIC)?;
        let u32_at = |b: &[u8], at: usize| -> Option<u32> {
            Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
        };
        let scale = f64::from(u32_at(rest, 0)?.max(1));
        let text_len = u32_at(rest, 4)? as usize;
        let text = std::str::from_utf8(rest.get(8..8 + text_len)?).ok()?;
        let rest = rest.get(8 + text_len..)?;
        let n = u32_at(rest, 0)? as usize;
        let keys = rest.get(4..4 + 4 * n)?;
        let weights = rest.get(4 + 4 * n..4 + 6 * n)?;
        let mut candidates = HashMap::new();
        for line in text.lines() {
            let (c, readings) = line.split_once('\t')?;
            let mut chars = c.chars();
            let c = chars.next()?;
            let parsed: Vec<(String, Reading)> = readings
                .split(' ')
                .filter_map(|r| Reading::parse(r).map(|p| (r.to_string(), p)))
                .collect();
            candidates.insert(c, parsed);
        }
        Some(Model {
            candidates,
            keys,
            weights,
            scale,
        })
    }

    /// The characters the model decides, with their candidate readings.
    pub(crate) fn candidates(&self, c: char) -> Option<&[(String, Reading)]> {
        self.candidates.get(&c).map(Vec::as_slice)
    }

    fn weight(&self, key: u32) -> i32 {
        let n = self.keys.len() / 4;
        let key_at = |i: usize| -> u32 {
            self.keys
                .get(4 * i..4 * i + 4)
                .and_then(|b| b.try_into().ok())
                .map_or(u32::MAX, u32::from_le_bytes)
        };
        let (mut lo, mut hi) = (0, n);
        while lo < hi {
            let mid = (lo + hi) / 2;
            match key_at(mid).cmp(&key) {
                std::cmp::Ordering::Less => lo = mid + 1,
                std::cmp::Ordering::Greater => hi = mid,
                std::cmp::Ordering::Equal => {
                    return self
                        .weights
                        .get(2 * mid..2 * mid + 2)
                        .and_then(|b| b.try_into().ok())
                        .map_or(0, |b| i32::from(i16::from_le_bytes(b)));
                }
            }
        }
        0
    }

    /// The score of the context features alone: what the characters and words around say.
    fn context_score(&self, features: &Features, candidate: &str) -> i32 {
        features
            .context_keys(candidate)
            .iter()
            .map(|&k| self.weight(k))
            .sum()
    }

    /// The score of `candidate`: the sum of its features' weights (perceptron units × scale).
    fn score(&self, features: &Features, candidate: &str) -> i32 {
        features
            .keys(candidate)
            .iter()
            .map(|&k| self.weight(k))
            .sum()
    }
}

/// The weight of this model's log-probabilities in a decision; the BiLSTM's
/// (`text::bilstm`, private) get the rest. Equal weights (a product of the two models'
/// probabilities), the best on the training part's folds: on the CPP dev split, this model
/// from 5-fold cross-validation and the BiLSTM as shipped read 97.08 and 97.37 % alone, 97.79 %
/// together, and every weight from 0.3 to 0.7 gave 97.6–97.8 % (`tools/polyphone/ensemble.py`,
/// with CC-CEDICT's candidates; the whole front end with its own, 97.62 %).
const OWN_WEIGHT: f64 = 0.5;

/// The log-probability a model gives a candidate it does not weigh: for this model a reading
/// only the `pinyin` crate's data gives the character, for the BiLSTM a reading it has no
/// class for.
const FLOOR: f64 = -7.0;

/// A candidate reading: its spelling, the reading, and this model's score if it weighs it.
type Candidate = (String, Reading, Option<i32>);

/// Decides the characters of a run that the model knows; returns the decisions where more than
/// one reading was weighed. Each candidate's score is the weighted sum of the two models'
/// log-probabilities ([`OWN_WEIGHT`]); ties keep the system reading, then the candidate order.
/// `sentence` caches the BiLSTM's encoding of the sentence around the run across the runs of
/// one text.
pub(crate) fn apply(
    view: &RunView<'_>,
    readings: &mut [Reading],
    sentence: &mut Option<Encoded>,
) -> Vec<Choice> {
    let model = Model::get();
    let mut choices = Vec::new();
    if model.keys.is_empty() {
        return choices;
    }
    let run = view
        .text
        .get(view.run_start..view.run_start + readings.len())
        .unwrap_or_default();
    let unit = model.scale * TEMPERATURE;
    for (i, &c) in run.iter().enumerate() {
        if c == '儿' {
            continue;
        }
        let Some(candidates) = model.candidates(c) else {
            continue;
        };
        // One candidate, and it is the reading already: nothing to decide.
        if let ([(_, only)], Some(sys)) = (candidates, readings.get(i))
            && only == sys
        {
            continue;
        }
        let Some(features) = features(view, readings, i).filter(Features::decides) else {
            continue;
        };
        let Some(&sys) = readings.get(i) else {
            continue;
        };
        let mut scored: Vec<Candidate> = candidates
            .iter()
            .map(|(s, r)| (s.clone(), *r, Some(model.score(&features, s))))
            .collect();
        if !scored.iter().any(|(s, _, _)| s == features.sys()) {
            let s = features.sys().to_string();
            let score = model.score(&features, &s);
            scored.push((s, sys, Some(score)));
        }
        // More candidates, which only the BiLSTM weighs: the readings the `pinyin` crate's
        // data gives the character, and the BiLSTM's own best reading of it here.
        let at = view.run_start + i;
        // The network is decoded the first time a character needs it, not before.
        let net = (features.source != Source::Dict)
            .then(CharLstm::get)
            .flatten();
        // The network and its dense output at this character (read by both uses below).
        let encoded = net.and_then(|net| {
            if !sentence.as_ref().is_some_and(|e| e.covers(at)) {
                let (start, len) =
                    sentence_around(view.raw, view.run_start, view.run_start + run.len());
                *sentence = Some(net.encode(view.raw, start, len));
            }
            Some((net, net.dense_at(sentence.as_ref()?, at)))
        });
        let best_of_net = encoded
            .as_ref()
            .and_then(|(net, d)| net.best(d.as_ref()?))
            .and_then(|s| Reading::parse(s).map(|r| (s, r)));
        let extras = super::polyphone::char_readings(c)
            .into_iter()
            .map(|r| (r.syllable.pinyin(r.tone), r))
            .chain(best_of_net.map(|(s, r)| (s.to_string(), r)));
        for (s, r) in extras {
            if !scored.iter().any(|(t, _, _)| *t == s) {
                scored.push((s, r, None));
            }
        }
        if scored.len() < 2 {
            continue;
        }
        // This model's log-probabilities among the candidates it weighs.
        let own_top = scored
            .iter()
            .filter_map(|(_, _, s)| *s)
            .max()
            .map_or(0.0, f64::from);
        let own_z: f64 = scored
            .iter()
            .filter_map(|(_, _, s)| *s)
            .map(|s| ((f64::from(s) - own_top) / unit).exp())
            .sum();
        let own =
            |s: Option<i32>| s.map_or(FLOOR, |s| (f64::from(s) - own_top) / unit - own_z.ln());
        let spellings: Vec<&str> = scored.iter().map(|(s, _, _)| s.as_str()).collect();
        // Without the BiLSTM's opinion (a phrase-dictionary word's reading), this model decides
        // alone.
        let (own_weight, theirs): (f64, Vec<f64>) = match encoded {
            Some((net, dense)) => (
                OWN_WEIGHT,
                net.log_probs(dense.as_ref(), &spellings)
                    .into_iter()
                    .map(|l| l.unwrap_or(FLOOR))
                    .collect(),
            ),
            None => (1.0, vec![0.0; scored.len()]),
        };
        let mut ranked: Vec<(Candidate, f64)> = scored
            .into_iter()
            .zip(theirs)
            .map(|(cand, l)| {
                let total = own_weight * own(cand.2) + (1.0 - own_weight) * l;
                (cand, total)
            })
            .collect();
        // Best first; ties keep the system reading, then the candidate order (a stable sort).
        ranked.sort_by(|a, b| {
            b.1.total_cmp(&a.1)
                .then_with(|| (b.0.0 == features.sys()).cmp(&(a.0.0 == features.sys())))
        });
        // Alone, this model keeps its old rule: for a character with more than one training
        // reading, the context (all features but the bias) must favour the best over the
        // system reading by more than CONTEXT_MARGIN (比我差一点 chà, where the bias says chā).
        if own_weight == 1.0
            && candidates.len() > 1
            && let Some(sys_at) = ranked.iter().position(|(c, _)| c.0 == features.sys())
            && let (Some((best, _)), Some((sys, _))) = (ranked.first(), ranked.get(sys_at))
            && best.0 != sys.0
            && f64::from(
                model.context_score(&features, &best.0) - model.context_score(&features, &sys.0),
            ) <= CONTEXT_MARGIN * model.scale
        {
            let sys = ranked.remove(sys_at);
            ranked.insert(0, sys);
        }
        let Some(((best, best_reading, _), top)) = ranked.first() else {
            continue;
        };
        if let Some(r) = readings.get_mut(i) {
            *r = *best_reading;
        }
        let exps: Vec<f64> = ranked.iter().map(|(_, l)| (l - top).exp()).collect();
        let total: f64 = exps.iter().sum();
        choices.push(Choice {
            index: i,
            reading: best.clone(),
            confidence: exps.first().copied().unwrap_or(1.0) / total,
            alternatives: ranked
                .iter()
                .zip(&exps)
                .skip(1)
                .map(|(((s, _, _), _), e)| (s.clone(), e / total))
                .collect(),
        });
    }
    choices
}

/// One training example: the features of a character in context, and how to get the keys of
/// any candidate reading.
pub struct TrainingExample {
    /// The character.
    pub ch: char,
    features: Features,
}

impl TrainingExample {
    /// The keys the model scores candidate `reading` (tone-numbered pinyin) with.
    pub fn keys(&self, reading: &str) -> Vec<u32> {
        self.features.keys(reading)
    }

    /// The keys of the context features alone ([`Self::keys`] without bias, system reading
    /// and agreement).
    pub fn context_keys(&self, reading: &str) -> Vec<u32> {
        self.features.context_keys(reading)
    }

    /// True if the model decides this character (not one a context rule read).
    pub fn decides(&self) -> bool {
        self.features.decides()
    }

    /// The reading the dictionary and rules give the character (what the model starts from).
    pub fn system_reading(&self) -> &str {
        self.features.sys()
    }
}

/// The training example for character `target` (a `char` index) of `text`, read with the
/// default configuration; `None` if it is not a readable Han character.
pub fn training_example_at(text: &str, target: usize) -> Option<TrainingExample> {
    let chars: Vec<char> = text.chars().collect();
    super::hanzi::training_example(&chars, target)
}

pub(crate) fn training_example(features: Features) -> TrainingExample {
    TrainingExample {
        ch: features.c,
        features,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::text::{TextConfig, read};

    fn pinyin(text: &str) -> Vec<String> {
        let t = read(text, &TextConfig::default()).unwrap();
        t.syllables().map(|s| s.pinyin.clone()).collect()
    }

    #[test]
    fn the_shipped_model_reads() {
        let model = Model::get();
        assert!(model.candidates.len() > 500, "{}", model.candidates.len());
        assert!(model.keys.len() / 4 > 10_000);
        assert_eq!(model.keys.len() / 4, model.weights.len() / 2);
        // Keys ascend (the binary search needs it).
        let keys: Vec<u32> = model
            .keys
            .chunks_exact(4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        assert!(keys.windows(2).all(|w| w[0] < w[1]));
        assert!(Model::parse(b"LPM0").is_none());
        assert!(Model::parse(b"LPM1\x01\0\0\0\xff\0\0\0").is_none());
    }

    #[test]
    fn the_phrase_list_reads() {
        let keys: Vec<u32> = PHRASE_READINGS
            .strip_prefix(b"LPR1")
            .unwrap()
            .chunks_exact(4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        assert_eq!(keys[0] as usize, keys.len() - 1);
        assert!(keys.len() > 100_000);
        // Keys ascend (the binary search needs it).
        assert!(keys[1..].windows(2).all(|w| w[0] < w[1]));
        let chars = |s: &str| s.chars().collect::<Vec<char>>();
        assert!(phrase_reads(&chars("操纵杆"), 2, "gan3"));
        assert!(!phrase_reads(&chars("操纵杆"), 2, "gan1"));
        assert!(phrase_reads(&chars("贴吧"), 1, "ba1"));
        assert!(!phrase_reads(&chars("贴吧"), 1, "ba5"));
    }

    #[test]
    fn rare_characters_take_their_attested_reading() {
        // The `pinyin` crate's first readings of 剌 (lá) and 町 (tīng) are not the ones names
        // and words use (阿剌 là, 町 tǐng as in 畹町).
        assert_eq!(pinyin("乖剌")[1], "la4");
        assert_eq!(pinyin("畹町")[1], "ting3");
    }

    #[test]
    fn ambiguous_decisions_are_diagnosed_when_asked() {
        let on = TextConfig {
            ambiguity_diagnostics: true,
            ..TextConfig::default()
        };
        // Over a set of sentences with polyphones the model weighs, some decision is reported,
        // each message names its character, confidence and alternatives, and the default
        // configuration reports none.
        // (Not sentences of the CPP dev split: the shipped model is trained on all of it.)
        let texts = [
            "这种菌类的孢子很薄。",
            "她在书吧里看了一下午书。",
            "他的劲头很足。",
            "仓库里的钉子生锈了。",
            "铺子里卖的东西很杂。",
        ];
        let mut reported = 0;
        for text in texts {
            let t = read(text, &on).unwrap();
            for d in &t.diagnostics {
                assert!(
                    d.message.starts_with("ambiguous reading of "),
                    "{}",
                    d.message
                );
                assert!(d.message.contains("confidence 0."), "{}", d.message);
                assert!(d.message.contains("alternatives: "), "{}", d.message);
                reported += 1;
            }
            assert!(
                read(text, &TextConfig::default())
                    .unwrap()
                    .diagnostics
                    .is_empty()
            );
        }
        assert!(reported > 0);
    }

    #[test]
    fn decisions_are_deterministic() {
        let text = "他出生于晟州，后来在町里当了一名普通的工匠。";
        assert_eq!(pinyin(text), pinyin(text));
        let chars: Vec<char> = text.chars().collect();
        let ex = super::super::hanzi::training_example(&chars, 4).unwrap();
        assert_eq!(ex.ch, '晟');
        assert!(!ex.keys("sheng4").is_empty());
        assert_ne!(ex.keys("sheng4"), ex.keys("cheng2"));
    }
}
