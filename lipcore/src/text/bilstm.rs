//! A second opinion on polyphones: the character BiLSTM of g2pM (Park & Lee, Interspeech 2020;
//! Kakao Brain, Apache-2.0), trained by its authors on the CPP benchmark's training split — the
//! 79,000 sentences our own model never sees (it learns from the 9,900 of the development
//! split). [`disambig`](super::disambig) weighs its readings against its own.
//!
//! # The network
//! One sentence in (a start token, its characters, an end token), each character embedded
//! (64), one bidirectional LSTM layer (32 per direction), and at the polyphone's place the two
//! directions' states through a dense layer (32, ReLU) to a score for each of 876 readings.
//! Here the scores are read only for the candidate readings, as log-probabilities among them.
//!
//! # The data
//! `data/g2pm_bilstm.bin` (1.65 MB), written by `tools/polyphone/g2pm_weights.py` from the
//! g2pM 0.1.2.5 package (format there); licence and source in
//! `data/LICENSE-g2pm-bilstm.txt`. Embedded with `include_bytes!`, decoded into `f32` arrays
//! the first time a sentence needs it (not at start-up: text without a polyphone the model
//! decides never touches it), the weight matrices transposed so that every step is a run of
//! contiguous multiply–adds; each character's input projection is computed the first time it
//! is read and kept. Arithmetic is `f32` in a fixed order: the same sentence gives the same
//! bits.

use std::sync::OnceLock;

const DATA: &[u8] = include_bytes!("../../data/g2pm_bilstm.bin");
const MAGIC: &[u8; 4] = b"LGM1";

/// The longest stretch of text the network reads around a run, characters: a sentence longer
/// than this is cut to a window around the run (the benchmark's sentences average under 50).
pub(crate) const MAX_SENTENCE: usize = 256;

/// One direction of the LSTM: the input and recurrent weights transposed (input-major: the
/// 4H gate weights of input `j` are contiguous), and the summed biases.
struct Direction {
    wih_t: Vec<f32>,
    whh_t: Vec<f32>,
    bias: Vec<f32>,
}

/// The network and its vocabularies.
pub(crate) struct CharLstm {
    dim: usize,
    hidden: usize,
    dense: usize,
    unk: usize,
    bos: usize,
    eos: usize,
    /// (code point, index) pairs sorted by code point, as stored.
    vocab: &'static [u8],
    /// The readings of the classes, tone-numbered, ü as `v`, sorted with their class index.
    classes: Vec<(&'static str, usize)>,
    embedding: Vec<f32>,
    /// Each token's input projections with the biases (`4H` forward, then `4H` backward),
    /// computed the first time the token is read: a sentence's steps then cost only their
    /// recurrent part.
    projections: Vec<OnceLock<Vec<f32>>>,
    forward: Direction,
    backward: Direction,
    /// The dense layer transposed (input-major, 2H × F) and its bias.
    dense_t: Vec<f32>,
    dense_bias: Vec<f32>,
    /// The output layer (class-major, C × F), the same transposed (F × C), and its bias.
    out: Vec<f32>,
    out_t: Vec<f32>,
    out_bias: Vec<f32>,
}

/// A sentence encoded: both directions' hidden states at every character.
pub(crate) struct Encoded {
    /// Index in the text of the sentence's first character.
    pub(crate) start: usize,
    /// Its length, characters.
    pub(crate) len: usize,
    /// H states per character, forward then backward, character-major: `2H` per character.
    states: Vec<f32>,
}

impl Encoded {
    /// Whether text position `at` is inside the encoded sentence.
    pub(crate) fn covers(&self, at: usize) -> bool {
        self.start <= at && at < self.start + self.len
    }
}

fn u32_at(b: &[u8], at: usize) -> Option<usize> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?) as usize)
}

/// `n` little-endian `f32`s from `data` at `*at`, advancing it.
fn floats(data: &[u8], at: &mut usize, n: usize) -> Option<Vec<f32>> {
    let bytes = data.get(*at..*at + 4 * n)?;
    *at += 4 * n;
    Some(
        bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect(),
    )
}

/// `m` (rows × cols, row-major) transposed.
fn transpose(m: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut t = vec![0.0; m.len()];
    for r in 0..rows {
        for c in 0..cols {
            if let (Some(dst), Some(&src)) = (t.get_mut(c * rows + r), m.get(r * cols + c)) {
                *dst = src;
            }
        }
    }
    t
}

/// `acc += x · m`, `m` input-major (`x.len()` rows of `acc.len()`): contiguous multiply–adds
/// in a fixed order.
fn accumulate(acc: &mut [f32], x: &[f32], m: &[f32]) {
    for (&xj, row) in x.iter().zip(m.chunks_exact(acc.len())) {
        for (a, &w) in acc.iter_mut().zip(row) {
            *a += xj * w;
        }
    }
}

/// `e^x` in plain `f32` arithmetic (Cephes' `expf`: `2^n · e^r` with `n = round(x / ln 2)`,
/// `e^r` by a polynomial; within 2 ulp of `f32::exp`), so that a loop of it vectorises; the
/// library's `expf` is a call per value, and the gates' exponentials were the reader's largest
/// cost. `x` is clamped to ±87, where `e^x` is still a normal `f32`.
fn exp(x: f32) -> f32 {
    // Adding and subtracting 1.5 · 2^23 rounds to the nearest integer.
    const ROUND: f32 = 12_582_912.0;
    // The exponent's bits come from the same rounding trick below, not an `as` cast (whose
    // saturation keeps the loop scalar).
    let x = x.clamp(-87.0, 87.0);
    let n = (x * std::f32::consts::LOG2_E + ROUND) - ROUND;
    // ln 2 in two parts, so that r = x − n ln 2 keeps its low bits.
    let r = x - n * 0.693_359_4 + n * 2.121_944_4e-4;
    let p = 1.987_569_2e-4_f32;
    let p = p * r + 1.398_2e-3;
    let p = p * r + 8.333_452e-3;
    let p = p * r + 4.166_579_6e-2;
    let p = p * r + 0.166_666_65;
    let p = p * r + 0.5;
    let y = p * r * r + r + 1.0;
    // 2^n from the exponent bits: n + 127 (in 1…253 here) is the low mantissa bits of
    // 1.5 · 2^23 + n + 127.
    let biased = (n + (127.0 + ROUND))
        .to_bits()
        .wrapping_sub(ROUND.to_bits());
    y * f32::from_bits(biased << 23)
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

/// tanh through `exp` (`1 − 2 / (e^{2x} + 1)`; `f32::tanh` cost three times as much).
fn tanh(x: f32) -> f32 {
    1.0 - 2.0 / (exp(2.0 * x) + 1.0)
}

impl CharLstm {
    /// The embedded network, decoded on first use; `None` if the data does not parse.
    pub(crate) fn get() -> Option<&'static CharLstm> {
        static CELL: OnceLock<Option<CharLstm>> = OnceLock::new();
        CELL.get_or_init(|| CharLstm::parse(DATA)).as_ref()
    }

    fn parse(data: &'static [u8]) -> Option<CharLstm> {
        let rest = data.strip_prefix(MAGIC)?;
        let (v, d, h, f, c) = (
            u32_at(rest, 0)?,
            u32_at(rest, 4)?,
            u32_at(rest, 8)?,
            u32_at(rest, 12)?,
            u32_at(rest, 16)?,
        );
        let (unk, bos, eos) = (u32_at(rest, 20)?, u32_at(rest, 24)?, u32_at(rest, 28)?);
        let pairs = u32_at(rest, 32)?;
        let vocab = rest.get(36..36 + 8 * pairs)?;
        let mut at = 36 + 8 * pairs;
        let text_len = u32_at(rest, at)?;
        let text = std::str::from_utf8(rest.get(at + 4..at + 4 + text_len)?).ok()?;
        at += 4 + text_len;
        let mut classes: Vec<(&'static str, usize)> =
            text.split('\n').enumerate().map(|(i, r)| (r, i)).collect();
        if classes.len() != c || [unk, bos, eos].iter().any(|&i| i >= v) {
            return None;
        }
        classes.sort_unstable();
        let embedding = floats(rest, &mut at, v * d)?;
        let direction = |at: &mut usize| -> Option<Direction> {
            let wih = floats(rest, at, 4 * h * d)?;
            let whh = floats(rest, at, 4 * h * h)?;
            Some(Direction {
                wih_t: transpose(&wih, 4 * h, d),
                whh_t: transpose(&whh, 4 * h, h),
                bias: floats(rest, at, 4 * h)?,
            })
        };
        let forward = direction(&mut at)?;
        let backward = direction(&mut at)?;
        let dense = floats(rest, &mut at, f * 2 * h)?;
        let dense_bias = floats(rest, &mut at, f)?;
        let out = floats(rest, &mut at, c * f)?;
        let out_bias = floats(rest, &mut at, c)?;
        (at == rest.len()).then_some(CharLstm {
            dim: d,
            hidden: h,
            dense: f,
            unk,
            bos,
            eos,
            vocab,
            classes,
            embedding,
            projections: (0..v).map(|_| OnceLock::new()).collect(),
            forward,
            backward,
            dense_t: transpose(&dense, f, 2 * h),
            dense_bias,
            out_t: transpose(&out, c, f),
            out,
            out_bias,
        })
    }

    /// The vocabulary index of `c` (the unknown token's if it has none).
    fn index(&self, c: char) -> usize {
        let key = u32::from(c) as usize;
        let n = self.vocab.len() / 8;
        let (mut lo, mut hi) = (0, n);
        while lo < hi {
            let mid = (lo + hi) / 2;
            match u32_at(self.vocab, 8 * mid).map(|k| k.cmp(&key)) {
                Some(std::cmp::Ordering::Less) => lo = mid + 1,
                Some(std::cmp::Ordering::Greater) => hi = mid,
                Some(std::cmp::Ordering::Equal) => {
                    return u32_at(self.vocab, 8 * mid + 4).unwrap_or(self.unk);
                }
                None => break,
            }
        }
        self.unk
    }

    /// The class index of a tone-numbered reading, if the network has it.
    fn class(&self, reading: &str) -> Option<usize> {
        self.classes
            .binary_search_by(|(r, _)| (*r).cmp(reading))
            .ok()
            .and_then(|i| self.classes.get(i))
            .map(|&(_, k)| k)
    }

    /// Token `token`'s input projections with the biases, both directions (empty for an index
    /// out of range).
    fn projection(&self, token: usize) -> &[f32] {
        let Some(cell) = self.projections.get(token) else {
            return &[];
        };
        cell.get_or_init(|| {
            let Some(x) = self.embedding.get(token * self.dim..(token + 1) * self.dim) else {
                return Vec::new();
            };
            let mut p = Vec::with_capacity(8 * self.hidden);
            for dir in [&self.forward, &self.backward] {
                let mut gates = dir.bias.clone();
                accumulate(&mut gates, x, &dir.wih_t);
                p.extend_from_slice(&gates);
            }
            p
        })
    }

    /// One direction over `tokens`, writing its state for each into `states` at `offset` of
    /// each character's `2H` slots (token 0 and the last are the start and end tokens, which
    /// have no slot).
    fn run(
        &self,
        dir: &Direction,
        tokens: &[usize],
        reverse: bool,
        states: &mut [f32],
        offset: usize,
    ) {
        let h = self.hidden;
        let mut state = vec![0.0f32; h];
        let mut cell = vec![0.0f32; h];
        let mut gates = vec![0.0f32; 4 * h];
        let n = tokens.len();
        for step in 0..n {
            let t = if reverse { n - 1 - step } else { step };
            let Some(&token) = tokens.get(t) else { break };
            let part = if reverse { 4 * h..8 * h } else { 0..4 * h };
            match self.projection(token).get(part) {
                Some(p) => gates.copy_from_slice(p),
                None => gates.copy_from_slice(&dir.bias),
            }
            accumulate(&mut gates, &state, &dir.whh_t);
            // Gates i, f, g, o (PyTorch's order); each loop runs over H contiguous values.
            let (i_f, g_o) = gates.split_at_mut(2 * h);
            let (gg, og) = g_o.split_at_mut(h);
            for v in i_f.iter_mut() {
                *v = sigmoid(*v);
            }
            for v in og.iter_mut() {
                *v = sigmoid(*v);
            }
            for v in gg.iter_mut() {
                *v = tanh(*v);
            }
            let (ig, fg) = i_f.split_at(h);
            for (((c, &i), &f), &g) in cell.iter_mut().zip(ig).zip(fg.iter()).zip(gg.iter()) {
                *c = f * *c + i * g;
            }
            for ((s, &c), &o) in state.iter_mut().zip(&cell).zip(og.iter()) {
                *s = o * tanh(c);
            }
            // Characters are tokens 1..n-1; character t-1's slot.
            if (1..n - 1).contains(&t)
                && let Some(slot) =
                    states.get_mut((t - 1) * 2 * h + offset..(t - 1) * 2 * h + offset + h)
            {
                slot.copy_from_slice(&state);
            }
        }
    }

    /// Encodes `text[start..start + len]` as one sentence.
    pub(crate) fn encode(&self, text: &[char], start: usize, len: usize) -> Encoded {
        let chars = text.get(start..start + len).unwrap_or_default();
        let mut tokens = Vec::with_capacity(chars.len() + 2);
        tokens.push(self.bos);
        tokens.extend(chars.iter().map(|&c| self.index(c)));
        tokens.push(self.eos);
        let mut states = vec![0.0f32; chars.len() * 2 * self.hidden];
        self.run(&self.forward, &tokens, false, &mut states, 0);
        self.run(&self.backward, &tokens, true, &mut states, self.hidden);
        Encoded {
            start,
            len: chars.len(),
            states,
        }
    }

    /// The dense layer's output for the character at text position `at` of an encoded
    /// sentence, or `None` outside it: what [`CharLstm::best`] and [`CharLstm::log_probs`]
    /// read, computed once per character.
    pub(crate) fn dense_at(&self, encoded: &Encoded, at: usize) -> Option<Dense> {
        let h2 = 2 * self.hidden;
        let state = at
            .checked_sub(encoded.start)
            .filter(|_| encoded.covers(at))
            .and_then(|i| encoded.states.get(i * h2..(i + 1) * h2))?;
        let mut dense = self.dense_bias.clone();
        accumulate(&mut dense, state, &self.dense_t);
        for x in &mut dense {
            *x = x.max(0.0);
        }
        Some(Dense(dense))
    }

    /// The logit of class `k` from a dense output.
    fn logit(&self, dense: &Dense, k: usize) -> Option<f32> {
        let row = self.out.get(k * self.dense..(k + 1) * self.dense)?;
        let dot: f32 = row.iter().zip(&dense.0).map(|(w, x)| w * x).sum();
        Some(dot + self.out_bias.get(k).copied().unwrap_or(0.0))
    }

    /// The reading the network rates highest, among all its classes, for a character's dense
    /// output (ties to the lower class index).
    pub(crate) fn best(&self, dense: &Dense) -> Option<&'static str> {
        let mut logits = self.out_bias.clone();
        accumulate(&mut logits, &dense.0, &self.out_t);
        let mut best: Option<(usize, f32)> = None;
        for (k, &l) in logits.iter().enumerate() {
            if best.is_none_or(|(_, b)| l > b) {
                best = Some((k, l));
            }
        }
        let (k, _) = best?;
        self.classes.iter().find(|&&(_, i)| i == k).map(|&(r, _)| r)
    }

    /// The log-probabilities of `readings` for a character's dense output, normalised over
    /// those the network knows; `None` for a reading it does not have (and for all without a
    /// dense output).
    pub(crate) fn log_probs(&self, dense: Option<&Dense>, readings: &[&str]) -> Vec<Option<f64>> {
        let Some(dense) = dense else {
            return vec![None; readings.len()];
        };
        let logits: Vec<Option<f64>> = readings
            .iter()
            .map(|r| self.logit(dense, self.class(r)?).map(f64::from))
            .collect();
        let top = logits
            .iter()
            .flatten()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let z: f64 = logits.iter().flatten().map(|l| (l - top).exp()).sum();
        let log_z = top + z.ln();
        logits.into_iter().map(|l| l.map(|l| l - log_z)).collect()
    }
}

/// The dense layer's output (ReLU) at one character of an encoded sentence.
pub(crate) struct Dense(Vec<f32>);

/// The sentence around text positions `start..end` (a run): from after the last sentence end
/// before it to the first sentence end after it (inclusive), at most [`MAX_SENTENCE`]
/// characters around the run. Returns `(start, len)`.
pub(crate) fn sentence_around(text: &[char], start: usize, end: usize) -> (usize, usize) {
    let ends = |c: char| c == '\n' || super::pause_kind(c) == Some(super::PauseKind::Long);
    let room = MAX_SENTENCE.saturating_sub(end.saturating_sub(start)) / 2;
    let mut lo = start;
    while lo > 0 && start - lo < room && text.get(lo - 1).is_some_and(|&c| !ends(c)) {
        lo -= 1;
    }
    let mut hi = end;
    while hi < text.len() && hi - end < room {
        let Some(&c) = text.get(hi) else { break };
        hi += 1;
        if ends(c) {
            break;
        }
    }
    (lo, hi - lo)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_network_parses_and_knows_its_vocabulary() {
        let net = CharLstm::get().expect("the embedded network parses");
        assert_ne!(net.index('行'), net.unk);
        assert_eq!(net.index('\u{10FFFF}'), net.unk);
        assert!(net.class("hang2").is_some() && net.class("xing2").is_some());
        assert!(net.class("lv4").is_some(), "ü is written v");
        assert_eq!(net.class("qqq9"), None);
    }

    #[test]
    fn it_reads_hang_and_xing_from_context() {
        let net = CharLstm::get().expect("parses");
        let text: Vec<char> = "他在银行工作。我们一起步行回家。".chars().collect();
        let read = |at: usize| {
            let (s, l) = sentence_around(&text, at, at + 1);
            let enc = net.encode(&text, s, l);
            let lp = net.log_probs(net.dense_at(&enc, at).as_ref(), &["hang2", "xing2"]);
            (lp[0].unwrap(), lp[1].unwrap())
        };
        let (h, x) = read(3);
        assert!(h > x, "银行: hang2 {h} xing2 {x}");
        let (h, x) = read(12);
        assert!(x > h, "步行: hang2 {h} xing2 {x}");
        // Log-probabilities among the readings asked for: they sum to one.
        assert!(((h.exp() + x.exp()) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn sentences_end_at_sentence_punctuation_and_stay_bounded() {
        let text: Vec<char> = "甲乙。丙丁，戊己！庚".chars().collect();
        assert_eq!(sentence_around(&text, 3, 5), (3, 6));
        assert_eq!(sentence_around(&text, 0, 2), (0, 3));
        assert_eq!(sentence_around(&text, 9, 10), (9, 1));
        let long: Vec<char> = std::iter::repeat_n('甲', 2000).collect();
        let (s, l) = sentence_around(&long, 1000, 1002);
        assert!(l <= MAX_SENTENCE && s <= 1000 && s + l >= 1002);
    }

    #[test]
    fn exp_is_within_two_ulp_of_the_library_and_clamps() {
        let mut x = -87.0f32;
        while x <= 87.0 {
            let (a, b) = (exp(x), x.exp());
            assert!(
                (a - b).abs() <= 2.5 * f32::EPSILON * b,
                "exp({x}) = {a}, library {b}"
            );
            x += 0.013;
        }
        assert_eq!(exp(0.0), 1.0);
        assert!(exp(-1e4) > 0.0 && exp(1e4).is_finite());
        assert!(exp(f32::NEG_INFINITY) > 0.0 && exp(f32::INFINITY).is_finite());
        assert!((sigmoid(0.0) - 0.5).abs() < 1e-7 && (tanh(0.0)).abs() < 1e-7);
        assert!((tanh(0.5) - 0.5f32.tanh()).abs() < 1e-6 && (tanh(-20.0) + 1.0).abs() < 1e-6);
    }

    #[test]
    fn encoding_is_deterministic() {
        let net = CharLstm::get().expect("parses");
        let text: Vec<char> = "长城很长，我们走了很长时间。".chars().collect();
        let a = net.encode(&text, 0, text.len());
        let b = net.encode(&text, 0, text.len());
        assert_eq!(
            a.states.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            b.states.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
    }
}
