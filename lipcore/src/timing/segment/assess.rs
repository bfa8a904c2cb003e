//! How far to trust the segmentation: a confidence per syllable, and findings where the
//! audio and the text disagree (too few voiced nuclei for the text, a syllable far longer
//! than the text explains, speech before the first or after the last syllable).

use super::SegmentationConfig;
use super::features::Features;
use super::speech::SpeechMap;

/// Boundary strength of a position with no evidence (a fallback or a proportional split).
pub(super) const NO_EVIDENCE: f64 = 0.1;
/// A low-band valley this deep (dB) is as clear a boundary as a silent gap.
pub(super) const CLEAR_VALLEY_DB: f64 = 8.0;
/// Voicing over this long (seconds) is a nucleus beyond doubt.
const CLEAR_NUCLEUS_S: f64 = 0.04;
/// A syllable this many times its expected length is unexplained speech …
const LONG_FACTOR: f64 = 2.5;
/// … when also at least this long, seconds.
const LONG_MIN_S: f64 = 0.6;
/// A syllable holding this many voiced nuclei is several syllables' worth of speech.
const CROWDED_NUCLEI: usize = 3;
/// Fewer voiced nuclei than this fraction of the syllables is a mismatch with the text.
const FEW_NUCLEI_FRACTION: f64 = 0.34;

/// What the assessment looks at.
pub(super) struct Assessment<'a> {
    pub features: &'a Features,
    pub map: &'a SpeechMap,
    /// Strength of each boundary (`n − 1`).
    pub strengths: &'a [f64],
    /// Expected duration of each syllable, seconds.
    pub expected_s: &'a [f64],
    /// The programme found a solution (else the split is proportional).
    pub fitted: bool,
    pub config: &'a SegmentationConfig,
}

impl Assessment<'_> {
    fn frame(&self, t: f64) -> usize {
        (t / self.features.hop_s).round().max(0.0) as usize
    }

    fn voiced_s(&self, a: f64, b: f64) -> f64 {
        let (i, j) = (self.frame(a), self.frame(b));
        let v = self.features.voicing.get(i..j.max(i)).unwrap_or_default();
        let count = v
            .iter()
            .filter(|&&x| x >= self.config.voicing_threshold)
            .count();
        count as f64 * self.features.hop_s
    }

    /// Confidence of each span: the geometric mean of its boundaries' strengths (the speech's
    /// edges are clear), times how clearly it holds a voiced nucleus, times a duration term
    /// that halves at twice or half the expected length.
    pub fn confidence(&self, spans: &[(f64, f64)]) -> Vec<f64> {
        let n = spans.len();
        spans
            .iter()
            .enumerate()
            .map(|(j, &(a, b))| {
                let before = j.checked_sub(1).map_or(1.0, |k| {
                    self.strengths.get(k).copied().unwrap_or(NO_EVIDENCE)
                });
                let after = if j + 1 == n {
                    1.0
                } else {
                    self.strengths.get(j).copied().unwrap_or(NO_EVIDENCE)
                };
                let nucleus = (self.voiced_s(a, b) / CLEAR_NUCLEUS_S).clamp(0.2, 1.0);
                let expected = self.expected_s.get(j).copied().unwrap_or(b - a).max(1e-3);
                let r = ((b - a).max(1e-3) / expected).ln() / std::f64::consts::LN_2;
                let duration = 0.5f64.powf(r * r);
                let c = (before * after).sqrt() * nucleus * duration;
                (c * 1000.0).round() / 1000.0
            })
            .collect()
    }

    /// Where the audio and the text disagree, each naming the time.
    pub fn findings(&self, spans: &[(f64, f64)]) -> Vec<(usize, String)> {
        let mut out = Vec::new();
        let n = spans.len();
        let hop = self.features.hop_s;
        let (start_s, end_s) = (self.map.start as f64 * hop, self.map.end as f64 * hop);
        if !self.fitted {
            out.push((
                0,
                format!(
                    "the text's {n} syllables cannot be fitted to the {:.2} s of speech found \
                     ({start_s:.2}–{end_s:.2} s): the audio is far shorter or longer than the \
                     text; the speech is split evenly instead",
                    end_s - start_s
                ),
            ));
        }
        let nuclei = self.nuclei();
        if n >= 4 && (nuclei as f64) < FEW_NUCLEI_FRACTION * n as f64 {
            out.push((
                0,
                format!(
                    "{start_s:.2}–{end_s:.2} s: the audio holds about {nuclei} voiced nuclei \
                     for the text's {n} syllables: the recording may be missing part of the \
                     text"
                ),
            ));
        }
        for (j, &(a, b)) in spans.iter().enumerate() {
            let expected = self.expected_s.get(j).copied().unwrap_or(b - a);
            let crowded = self.nuclei_in(self.frame(a), self.frame(b)) >= CROWDED_NUCLEI;
            if b - a < LONG_MIN_S || (b - a < LONG_FACTOR * expected && !crowded) {
                continue;
            }
            let what = if j + 1 == n && n > 1 {
                format!("speech continues after the text's last syllable (around {a:.2}–{b:.2} s)")
            } else if j == 0 && n > 1 {
                format!("speech before the text's first syllable (around {a:.2}–{b:.2} s)")
            } else {
                format!(
                    "{a:.2}–{b:.2} s: a long stretch of speech that the text explains with one \
                     syllable (words missing from the text?)"
                )
            };
            out.push((j, what));
        }
        out
    }

    /// Voiced runs of at least [`SegmentationConfig::min_voiced_s`] inside the speech.
    fn nuclei(&self) -> usize {
        self.nuclei_in(self.map.start, self.map.end)
    }

    /// Voiced runs of at least [`SegmentationConfig::min_voiced_s`] in frames `from..to`.
    fn nuclei_in(&self, from: usize, to: usize) -> usize {
        let min = self.features.frames(self.config.min_voiced_s);
        let v = self
            .features
            .voicing
            .get(from..to.max(from))
            .unwrap_or_default();
        let mut count = 0;
        let mut run = 0;
        for &x in v.iter().chain(std::iter::once(&0.0)) {
            if x >= self.config.voicing_threshold {
                run += 1;
            } else {
                if run >= min {
                    count += 1;
                }
                run = 0;
            }
        }
        count
    }
}
