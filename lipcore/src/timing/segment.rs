//! Audio segmentation: cutting speech into a known number of syllables.
//!
//! The transcript says how many syllables there are, which end in a nasal, which start with a
//! sonorant, and after which the text asks for a pause; the audio says where the speech is.
//!
//! 1. **Features** ([`analyze`]), every [`SegmentationConfig::hop_s`] (5 ms): the energy of the
//!    whole signal; of a low band (60 Hz – [`SegmentationConfig::low_band_hz`], where vowels and
//!    sonorants are loud and fricatives and closures are not); and of a high band (above
//!    [`SegmentationConfig::high_band_hz`]: frication, and the upper formants that glides and
//!    vowels have and nasal murmurs lack), the two bands smoothed over 25 ms; all in dB.
//! 2. **Speech and silence**: a noise floor (a low percentile of the frame energies) and two
//!    thresholds above it. Speech is a stretch above the *edge* threshold (4 dB over the floor)
//!    that somewhere exceeds the *core* one (8 dB, or 15 % of the floor-to-peak range, whichever
//!    is larger); bursts under 25 ms are clicks. The first and last speech frames bound the
//!    utterance (before and after is leading and trailing silence); silent stretches inside it
//!    are *gaps*.
//! 3. **Boundary candidates**:
//!    - every gap, read as a pause (the syllable before ends at its start, the next starts at
//!      its end) and, when shorter than [`SegmentationConfig::pause_min_s`], also as a stop
//!      closure inside speech (the next syllable starts at its start: the closure belongs to
//!      the stop that follows, as in forced alignment);
//!    - every valley of the low band between two vowel-like peaks (a consonant between two
//!      nuclei), placed where the energy falls fastest into it — where the consonant begins;
//!      after a nasal coda followed by a sonorant, glide or vowel, where the high band first
//!      rises out of the dark nasal murmur instead;
//!    - evenly spaced fallbacks in stretches with neither, so any syllable count can be placed.
//! 4. **Dynamic programming** chooses the `N − 1` boundaries in order, minimising a log-normal
//!    duration prior around each syllable's expected length (the speech's length shared by
//!    weight, neutral tones shorter), plus a penalty for each candidate a syllable swallows
//!    (in proportion to a valley's depth; more for a gap; a pause-length gap inside a syllable
//!    is effectively forbidden), plus a cost for a punctuation boundary that is not a pause and
//!    for a pause where the text has none. Punctuation pauses thus land on silent stretches
//!    when there are any (a comma with no pause in the audio is reported as a diagnostic), and
//!    long unpunctuated silences become pauses. Boundary `j` is only looked for within a band
//!    of syllables around where the mean rate puts it, and a syllable within
//!    [`SegmentationConfig::max_duration_factor`] mean lengths.
//!
//! A syllable after a pause or the leading silence starts when the sound resumes: a stop's
//! closure after silence is itself silence. When the programme has no solution (far more
//! syllables than the speech can hold) the speech is split in proportion to the weights.
//!
//! The work is linear in the audio (three filters per sample) plus the banded programme over
//! a few candidates per syllable; a 47 s passage takes a few milliseconds.
//!
//! **Accuracy** on espeak-ng Mandarin (`tests/data/speech`, exact boundaries from the
//! synthesizer; see its README): median absolute onset error about 4 ms and 90th percentile
//! about 9 ms on both the development and the held-out set. The hard cases are a nasal coda
//! before a nasal onset (`zen3 me5`), where nothing in the energy marks the boundary.

use serde::{Deserialize, Serialize};

use super::{SourceAudio, Timeline, TimingConfig, TimingError, push_pause, syllable_weight};
use crate::audio::Audio;
use crate::syllable::{Diagnostic, PauseKind, Syllable, Transcript};

/// Tunables of audio segmentation. Tuned on the development half of `tests/data/speech` only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SegmentationConfig {
    /// Feature frame hop, seconds.
    pub hop_s: f64,
    /// Smoothing window of the low-band energy used for valleys, seconds.
    pub valley_window_s: f64,
    /// Upper edge of the low (vowel) band, Hz.
    pub low_band_hz: f64,
    /// Lower edge of the high (frication) band, Hz.
    pub high_band_hz: f64,
    /// Percentile (0–1) of frame energies taken as the noise floor.
    pub noise_percentile: f64,
    /// Percentile (0–1) of frame energies taken as the speech peak level.
    pub peak_percentile: f64,
    /// The speech threshold is at least this far above the noise floor, dB.
    pub speech_margin_db: f64,
    /// … and at least this fraction of the floor-to-peak range above the floor.
    pub speech_fraction: f64,
    /// Speech extends from its loud core while the energy stays this far above the floor, dB.
    pub edge_margin_db: f64,
    /// Speech bursts shorter than this are clicks, not speech, seconds.
    pub min_speech_s: f64,
    /// Silent stretches shorter than this inside speech are ignored, seconds.
    pub min_gap_s: f64,
    /// A gap at least this long is a pause that no syllable may contain, seconds.
    pub pause_min_s: f64,
    /// Shallowest low-band valley (and smallest swing between peaks and valleys) taken as a
    /// boundary candidate, dB.
    pub valley_min_db: f64,
    /// A nasal coda ends at the first high-band rise at least this fraction (0–1) of the
    /// strongest rise out of its valley.
    pub rise_fraction: f64,
    /// The peaks around a valley must be within this much of the median low-band level of
    /// the speech (vowels), dB.
    pub nucleus_margin_db: f64,
    /// Weight of the squared log-ratio of a syllable's duration to its expected duration.
    pub duration_weight: f64,
    /// Penalty for a syllable containing a short gap.
    pub gap_penalty: f64,
    /// Penalty for a syllable containing a gap of [`Self::pause_min_s`] or more.
    pub pause_penalty: f64,
    /// Penalty per dB of valley depth for a syllable containing a valley.
    pub valley_penalty_per_db: f64,
    /// Cost of a punctuation boundary that is not on a gap.
    pub missing_pause_cost: f64,
    /// Cost of a pause where the text has no punctuation.
    pub unexpected_pause_cost: f64,
    /// Shortest syllable, as a fraction of the mean syllable duration.
    pub min_duration_fraction: f64,
    /// Longest syllable, as a multiple of the mean syllable duration.
    pub max_duration_factor: f64,
    /// Fallback candidates are spaced at this fraction of the mean syllable duration.
    pub fallback_spacing_fraction: f64,
    /// A boundary may be placed this fraction of the syllable count away from where the mean
    /// rate puts it (the programme's band) …
    pub band_fraction: f64,
    /// … but at least this many syllables …
    pub band_min_syllables: f64,
    /// … and at most this many (which bounds the work on long passages).
    pub band_max_syllables: f64,
}

impl Default for SegmentationConfig {
    /// Chosen on the development set only (see `tests/data/speech/README.md`); accuracy is
    /// flat around each value (halving or doubling any weight moves the development p90 by at
    /// most a few ms). Why each:
    /// - 5 ms hops resolve boundaries well inside the 30 ms target; a 25 ms smoothing window
    ///   spans two or three pitch periods (shorter windows track the periods, longer blur
    ///   consonants).
    /// - A 1 kHz low band holds F0 and F1 of every vowel; 2.5 kHz and up is frication and the
    ///   upper formants.
    /// - The 10th percentile is silence in any clip with a little lead-in, closures or pauses;
    ///   the 95th is the vowels. An edge 4 dB over the floor keeps weak onsets (h, f, s) down to
    ///   a −40 dBFS noise floor; a core 8 dB over it (or 15 % of the range) rejects noise.
    /// - 25 ms bursts are clicks and 10 ms gaps flicker, both shorter than any syllable or
    ///   closure; 150 ms of silence is a pause (closures are 30–100 ms).
    /// - Valleys of 2 dB between peaks within 20 dB of the median level catch sonorant onsets
    ///   (m, l, w) but not the aspiration after a closure.
    /// - The weights: a gap inside a syllable (6) costs about as much as a syllable twice its
    ///   expected length (4 · ln²2 ≈ 1.9) three times over; a valley 0.4 per dB; a missed comma
    ///   pause (4) more than an unpunctuated one (2).
    /// - Syllables between 0.2 and 3.5 mean lengths; fallbacks every 0.75 mean lengths; a band
    ///   of ±25 % of the syllables, at least 12 and at most 40, around the mean-rate position
    ///   (a 1,000-syllable espeak-ng passage needs ±20; 40 leaves room for a human speaker's
    ///   drift in rate and bounds the work on long passages).
    fn default() -> Self {
        SegmentationConfig {
            hop_s: 0.005,
            valley_window_s: 0.025,
            low_band_hz: 1000.0,
            high_band_hz: 2500.0,
            noise_percentile: 0.1,
            peak_percentile: 0.95,
            speech_margin_db: 8.0,
            speech_fraction: 0.15,
            edge_margin_db: 4.0,
            min_speech_s: 0.025,
            min_gap_s: 0.01,
            pause_min_s: 0.15,
            valley_min_db: 2.0,
            rise_fraction: 0.5,
            nucleus_margin_db: 20.0,
            duration_weight: 4.0,
            gap_penalty: 6.0,
            pause_penalty: 1000.0,
            valley_penalty_per_db: 0.4,
            missing_pause_cost: 4.0,
            unexpected_pause_cost: 2.0,
            min_duration_fraction: 0.2,
            max_duration_factor: 3.5,
            fallback_spacing_fraction: 0.75,
            band_fraction: 0.25,
            band_min_syllables: 12.0,
            band_max_syllables: 40.0,
        }
    }
}

impl SegmentationConfig {
    /// Checks every field is finite and in range; the error names the field.
    pub fn validate(&self) -> Result<(), TimingError> {
        let check = |field: &str, value: f64, ok: bool, rule: &str| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(TimingError::Config {
                    field: format!("segmentation.{field}"),
                    message: format!("{value} {rule}"),
                })
            }
        };
        check(
            "hop_s",
            self.hop_s,
            (0.001..=0.05).contains(&self.hop_s),
            "must be in 0.001–0.05 s",
        )?;
        let positive = [
            ("valley_window_s", self.valley_window_s),
            ("low_band_hz", self.low_band_hz),
            ("high_band_hz", self.high_band_hz),
            ("duration_weight", self.duration_weight),
            ("min_duration_fraction", self.min_duration_fraction),
            ("max_duration_factor", self.max_duration_factor),
            ("fallback_spacing_fraction", self.fallback_spacing_fraction),
            ("band_fraction", self.band_fraction),
            ("band_min_syllables", self.band_min_syllables),
            ("band_max_syllables", self.band_max_syllables),
        ];
        for (field, value) in positive {
            check(field, value, value > 0.0, "must be > 0")?;
        }
        let non_negative = [
            ("speech_margin_db", self.speech_margin_db),
            ("edge_margin_db", self.edge_margin_db),
            ("min_speech_s", self.min_speech_s),
            ("min_gap_s", self.min_gap_s),
            ("pause_min_s", self.pause_min_s),
            ("valley_min_db", self.valley_min_db),
            ("nucleus_margin_db", self.nucleus_margin_db),
            ("gap_penalty", self.gap_penalty),
            ("pause_penalty", self.pause_penalty),
            ("valley_penalty_per_db", self.valley_penalty_per_db),
            ("missing_pause_cost", self.missing_pause_cost),
            ("unexpected_pause_cost", self.unexpected_pause_cost),
        ];
        for (field, value) in non_negative {
            check(field, value, value >= 0.0, "must be ≥ 0")?;
        }
        for (field, value) in [
            ("noise_percentile", self.noise_percentile),
            ("peak_percentile", self.peak_percentile),
            ("speech_fraction", self.speech_fraction),
            ("rise_fraction", self.rise_fraction),
        ] {
            check(field, value, (0.0..=1.0).contains(&value), "must be in 0–1")?;
        }
        check(
            "max_duration_factor",
            self.max_duration_factor,
            self.max_duration_factor > 1.0 && self.min_duration_fraction < 1.0,
            "must be > 1 (and min_duration_fraction < 1)",
        )
    }
}

/// Frame features of a clip (see the module documentation), one value per hop.
#[derive(Debug, Clone, PartialEq)]
pub struct Features {
    /// Hop between frames, seconds; frame `k` covers `[k·hop_s, (k+1)·hop_s)`.
    pub hop_s: f64,
    /// Mean-square energy of each frame, dBFS.
    pub total_db: Vec<f64>,
    /// Low-band energy, smoothed over [`SegmentationConfig::valley_window_s`], dBFS.
    pub low_db: Vec<f64>,
    /// High-band energy, smoothed like `low_db`, dBFS.
    pub high_db: Vec<f64>,
}

/// The energy floor of the dB features (digital silence), dBFS.
const FLOOR_DB: f64 = -120.0;

/// A second-order section (RBJ cookbook, Butterworth Q), in transposed direct form II, `f64`.
#[derive(Debug, Clone, Copy)]
struct Biquad {
    b0: f64,
    b1: f64,
    b2: f64,
    a1: f64,
    a2: f64,
    s1: f64,
    s2: f64,
}

impl Biquad {
    fn new(sample_rate_hz: f64, corner_hz: f64, high_pass: bool) -> Biquad {
        let corner = corner_hz.clamp(1.0, 0.45 * sample_rate_hz);
        let w0 = 2.0 * std::f64::consts::PI * corner / sample_rate_hz;
        let (sin, cos) = w0.sin_cos();
        let alpha = sin / (2.0 * std::f64::consts::FRAC_1_SQRT_2);
        let a0 = 1.0 + alpha;
        let (b0, b1) = if high_pass {
            ((1.0 + cos) / 2.0, -(1.0 + cos))
        } else {
            ((1.0 - cos) / 2.0, 1.0 - cos)
        };
        Biquad {
            b0: b0 / a0,
            b1: b1 / a0,
            b2: b0 / a0,
            a1: -2.0 * cos / a0,
            a2: (1.0 - alpha) / a0,
            s1: 0.0,
            s2: 0.0,
        }
    }

    #[inline]
    fn step(&mut self, x: f64) -> f64 {
        let y = self.b0 * x + self.s1;
        self.s1 = self.b1 * x - self.a1 * y + self.s2;
        self.s2 = self.b2 * x - self.a2 * y;
        y
    }

    /// Zeroes a state that has decayed to nothing: in digital silence it would otherwise
    /// sink into subnormal numbers, which are two orders of magnitude slower to compute with.
    #[inline]
    fn flush(&mut self) {
        if self.s1.abs() < 1e-30 {
            self.s1 = 0.0;
        }
        if self.s2.abs() < 1e-30 {
            self.s2 = 0.0;
        }
    }
}

/// A one-pole low-pass, `f64`.
#[derive(Debug, Clone, Copy)]
struct OnePole {
    a: f64,
    y: f64,
}

impl OnePole {
    fn new(sample_rate_hz: f64, corner_hz: f64) -> OnePole {
        OnePole {
            a: 1.0 - (-2.0 * std::f64::consts::PI * corner_hz / sample_rate_hz).exp(),
            y: 0.0,
        }
    }

    #[inline]
    fn step(&mut self, x: f64) -> f64 {
        self.y += self.a * (x - self.y);
        self.y
    }

    #[inline]
    fn flush(&mut self) {
        if self.y.abs() < 1e-30 {
            self.y = 0.0;
        }
    }
}

fn to_db(mean_square: f64) -> f64 {
    if mean_square > 0.0 {
        (10.0 * mean_square.log10()).max(FLOOR_DB)
    } else {
        FLOOR_DB
    }
}

/// Centred moving average over `width` frames (odd), shrinking at the ends.
fn smooth(values: &[f64], width: usize) -> Vec<f64> {
    let half = width / 2;
    let mut prefix = Vec::with_capacity(values.len() + 1);
    let mut acc = 0.0;
    prefix.push(acc);
    for v in values {
        acc += v;
        prefix.push(acc);
    }
    (0..values.len())
        .map(|k| {
            let lo = k.saturating_sub(half);
            let hi = (k + half + 1).min(values.len());
            match (prefix.get(lo), prefix.get(hi)) {
                (Some(a), Some(b)) if hi > lo => (b - a) / (hi - lo) as f64,
                _ => 0.0,
            }
        })
        .collect()
}

/// Computes the frame features of `audio` (see [`Features`]).
pub fn analyze(audio: &Audio, config: &SegmentationConfig) -> Features {
    let rate = f64::from(audio.sample_rate_hz.max(1));
    let hop = ((config.hop_s * rate).round() as usize).max(1);
    let hop_s = hop as f64 / rate;
    let n_frames = audio.samples.len().div_ceil(hop);
    // The low band is a low-pass minus a 60 Hz one-pole (DC and rumble), computed side by
    // side rather than in series so the filters' latencies overlap.
    let mut low = Biquad::new(rate, config.low_band_hz, false);
    let mut rumble = OnePole::new(rate, 60.0);
    let mut high = Biquad::new(rate, config.high_band_hz, true);
    let mut total_ms = Vec::with_capacity(n_frames);
    let mut low_ms = Vec::with_capacity(n_frames);
    let mut high_ms = Vec::with_capacity(n_frames);
    for chunk in audio.samples.chunks(hop) {
        let (mut t, mut l, mut h) = (0.0f64, 0.0f64, 0.0f64);
        for &s in chunk {
            let x = f64::from(s);
            let y = low.step(x) - rumble.step(x);
            let z = high.step(x);
            t += x * x;
            l += y * y;
            h += z * z;
        }
        low.flush();
        rumble.flush();
        high.flush();
        let n = chunk.len() as f64;
        total_ms.push(t / n);
        low_ms.push(l / n);
        high_ms.push(h / n);
    }
    let width = ((config.valley_window_s / hop_s).round() as usize).max(1) | 1;
    Features {
        hop_s,
        total_db: total_ms.iter().map(|&v| to_db(v)).collect(),
        low_db: smooth(&low_ms, width).into_iter().map(to_db).collect(),
        high_db: smooth(&high_ms, width).into_iter().map(to_db).collect(),
    }
}

/// The `q`-quantile of `values` (nearest rank), or [`FLOOR_DB`] when empty.
fn percentile(values: &[f64], q: f64) -> f64 {
    let mut scratch: Vec<f64> = values.to_vec();
    if scratch.is_empty() {
        return FLOOR_DB;
    }
    let rank = ((scratch.len() as f64 - 1.0) * q.clamp(0.0, 1.0)).round() as usize;
    let rank = rank.min(scratch.len() - 1);
    let (_, value, _) = scratch.select_nth_unstable_by(rank, f64::total_cmp);
    *value
}

/// Where the speech is: its first and last frames (inclusive-exclusive) and the silent gaps
/// inside, as frame ranges.
#[derive(Debug, Clone, PartialEq)]
struct SpeechMap {
    start: usize,
    end: usize,
    gaps: Vec<(usize, usize)>,
}

fn speech_map(features: &Features, config: &SegmentationConfig) -> Option<SpeechMap> {
    let energy = &features.total_db;
    let floor = percentile(energy, config.noise_percentile);
    let peak = percentile(energy, config.peak_percentile);
    let core = floor
        + config
            .speech_margin_db
            .max(config.speech_fraction * (peak - floor));
    let edge = floor + config.edge_margin_db;
    let frames = |s: f64| ((s / features.hop_s).round() as usize).max(1);
    let min_speech = frames(config.min_speech_s);
    let min_gap = frames(config.min_gap_s);
    // Connectivity from a 3-frame smoothed energy (pitch-period ripple and noise flicker
    // average out), edges from the frames themselves.
    let mean_square: Vec<f64> = energy.iter().map(|&db| 10f64.powf(db / 10.0)).collect();
    let smoothed: Vec<f64> = smooth(&mean_square, 3).into_iter().map(to_db).collect();

    let mut regions: Vec<(usize, usize)> = Vec::new();
    let mut open: Option<usize> = None;
    for (k, &e) in smoothed.iter().enumerate() {
        match (e > edge, open) {
            (true, None) => open = Some(k),
            (false, Some(s)) => {
                regions.push((s, k));
                open = None;
            }
            _ => {}
        }
    }
    if let Some(s) = open {
        regions.push((s, smoothed.len()));
    }
    let loud = |&(s, e): &(usize, usize)| {
        energy
            .get(s..e)
            .is_some_and(|frames| frames.iter().any(|&v| v > core))
    };
    // Tighten each region to its own frames above the edge threshold.
    let tightened = regions.into_iter().filter(loud).filter_map(|(s, e)| {
        let first = (s..e).find(|&k| energy.get(k).is_some_and(|&v| v > edge))?;
        let last = (s..e)
            .rev()
            .find(|&k| energy.get(k).is_some_and(|&v| v > edge))?;
        Some((first, last + 1))
    });
    let mut merged: Vec<(usize, usize)> = Vec::new();
    for run in tightened {
        match merged.last_mut() {
            Some(last) if run.0.saturating_sub(last.1) < min_gap => last.1 = run.1,
            _ => merged.push(run),
        }
    }
    merged.retain(|&(s, e)| e - s >= min_speech);
    let (&(start, _), &(_, end)) = merged.first().zip(merged.last())?;
    let gaps = merged.windows(2).filter_map(|w| match w {
        [a, b] => Some((a.1, b.0)),
        _ => None,
    });
    Some(SpeechMap {
        start,
        end,
        gaps: gaps.collect(),
    })
}

/// What kind of evidence a candidate is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Evidence {
    /// A silent gap, taken as a pause (the next syllable starts at its end) or, when
    /// `as_pause` is false, as a stop closure inside speech (the next syllable starts at its
    /// start). A gap shorter than [`SegmentationConfig::pause_min_s`] is offered both ways.
    Gap {
        /// Whether this reading of the gap is a pause.
        as_pause: bool,
    },
    /// A valley of the low-band energy.
    Valley,
    /// No evidence: a fallback position.
    Fallback,
}

/// A place a syllable boundary may go.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate {
    /// Where the candidate is, for ordering and for telling which syllable swallows it
    /// (a gap's middle, a valley's lowest point), seconds.
    at_s: f64,
    /// Where a syllable ending here ends when it has no nasal coda: a gap's start, or where
    /// the energy falls fastest into the valley (the next consonant begins), seconds.
    end_s: f64,
    /// Where a syllable with a nasal coda (-n, -ng) ending here ends: a gap's start, or where
    /// the energy or spectrum rises fastest out of the valley (the coda is part of the
    /// valley; the next syllable begins where it ends), seconds.
    coda_end_s: f64,
    /// A gap's end: where the next syllable starts after a pause, seconds.
    gap_end_s: f64,
    /// Penalty for a syllable that swallows this candidate.
    swallow_penalty: f64,
    /// Kind of evidence.
    evidence: Evidence,
}

impl Candidate {
    fn at(t: f64, evidence: Evidence, swallow_penalty: f64) -> Candidate {
        Candidate {
            at_s: t,
            end_s: t,
            coda_end_s: t,
            gap_end_s: t,
            swallow_penalty,
            evidence,
        }
    }
}

/// Alternating peaks and valleys of `values[from..to]` with swings of at least `min_swing`
/// (a zig-zag filter): `(frame, is_peak)` in order.
fn extrema(values: &[f64], from: usize, to: usize, min_swing: f64) -> Vec<(usize, bool)> {
    let mut out = Vec::new();
    let Some(&first) = values.get(from) else {
        return out;
    };
    // Direction unknown at first: track both the running max and min.
    let (mut hi, mut hi_k, mut lo, mut lo_k) = (first, from, first, from);
    let mut rising: Option<bool> = None;
    for k in from + 1..to.min(values.len()) {
        let Some(&v) = values.get(k) else { break };
        match rising {
            None => {
                if v > hi {
                    (hi, hi_k) = (v, k);
                }
                if v < lo {
                    (lo, lo_k) = (v, k);
                }
                if hi - lo >= min_swing {
                    if hi_k > lo_k {
                        out.push((lo_k, false));
                        rising = Some(true);
                    } else {
                        out.push((hi_k, true));
                        rising = Some(false);
                    }
                    (hi, hi_k, lo, lo_k) = (v, k, v, k);
                }
            }
            Some(true) => {
                if v > hi {
                    (hi, hi_k) = (v, k);
                } else if hi - v >= min_swing {
                    out.push((hi_k, true));
                    rising = Some(false);
                    (lo, lo_k) = (v, k);
                }
            }
            Some(false) => {
                if v < lo {
                    (lo, lo_k) = (v, k);
                } else if v - lo >= min_swing {
                    out.push((lo_k, false));
                    rising = Some(true);
                    (hi, hi_k) = (v, k);
                }
            }
        }
    }
    match rising {
        Some(true) => out.push((hi_k, true)),
        Some(false) => out.push((lo_k, false)),
        None => {}
    }
    out
}

fn candidates(
    features: &Features,
    map: &SpeechMap,
    mean_s: f64,
    config: &SegmentationConfig,
) -> Vec<Candidate> {
    let hop = features.hop_s;
    let time = |frame: usize| frame as f64 * hop;
    let mut out: Vec<Candidate> = Vec::new();
    for &(gs, ge) in &map.gaps {
        let length_s = time(ge) - time(gs);
        let penalty = if length_s >= config.pause_min_s {
            config.pause_penalty
        } else {
            config.gap_penalty
        };
        let readings: &[bool] = if length_s >= config.pause_min_s {
            &[true]
        } else {
            &[false, true]
        };
        for &as_pause in readings {
            out.push(Candidate {
                at_s: 0.5 * (time(gs) + time(ge)),
                end_s: time(gs),
                coda_end_s: time(gs),
                gap_end_s: time(ge),
                swallow_penalty: penalty,
                evidence: Evidence::Gap { as_pause },
            });
        }
    }

    // Valleys of the low band inside each stretch of speech between gaps.
    let low = &features.low_db;
    let high = &features.high_db;
    let slope = |v: &[f64], k: usize| match (v.get(k + 1), k.checked_sub(1).and_then(|j| v.get(j)))
    {
        (Some(a), Some(b)) => a - b,
        _ => 0.0,
    };
    let lowest = |v: &[f64], range: std::ops::Range<usize>| {
        range.min_by(|&a, &b| {
            let va = v.get(a).copied().unwrap_or(f64::INFINITY);
            let vb = v.get(b).copied().unwrap_or(f64::INFINITY);
            va.total_cmp(&vb)
        })
    };
    let mut stretches = Vec::with_capacity(map.gaps.len() + 1);
    let mut from = map.start;
    for &(gs, ge) in &map.gaps {
        stretches.push((from, gs));
        from = ge;
    }
    stretches.push((from, map.end));
    // A valley lies between two vowel-like peaks, within `nucleus_margin_db` of the speech's
    // median low-band level: the frication or aspiration after a closure is not one.
    let nucleus_db =
        percentile(low.get(map.start..map.end).unwrap_or_default(), 0.5) - config.nucleus_margin_db;
    for (from, to) in stretches {
        let peaks: Vec<usize> = extrema(low, from, to, config.valley_min_db)
            .into_iter()
            .filter(|&(k, is_peak)| is_peak && low.get(k).is_some_and(|&v| v >= nucleus_db))
            .map(|(k, _)| k)
            .collect();
        for pair in peaks.windows(2) {
            let [left, right] = *pair else {
                continue;
            };
            let Some(k) = lowest(low, left + 1..right) else {
                continue;
            };
            let (Some(&l), Some(&v), Some(&r)) = (low.get(left), low.get(k), low.get(right)) else {
                continue;
            };
            let depth = l.min(r) - v;
            if depth < config.valley_min_db {
                continue;
            }
            // The next consonant begins where the energy falls fastest into the valley.
            let descent = (left + 1..=k)
                .min_by(|&a, &b| slope(low, a).total_cmp(&slope(low, b)))
                .unwrap_or(k);
            // After a nasal coda the fall is the coda's, not the next syllable's. A nasal
            // murmur is dark, its high band the quietest of the valley, and whatever follows it
            // (vowel, glide, liquid, fricative) brings high-band energy: the coda ends at the
            // first strong high-band rise after that lowest point.
            let murmur = lowest(high, descent..right).unwrap_or(k);
            let rise_db = |j: usize| slope(high, j).max(0.0);
            let strongest = (murmur..right).map(rise_db).fold(0.0, f64::max);
            let rise = (murmur..right)
                .find(|&j| rise_db(j) >= config.rise_fraction * strongest)
                .unwrap_or(k);
            out.push(Candidate {
                at_s: time(k),
                end_s: time(descent),
                coda_end_s: time(rise),
                gap_end_s: time(descent),
                swallow_penalty: config.valley_penalty_per_db * depth,
                evidence: Evidence::Valley,
            });
        }
    }
    out.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));

    // Fallbacks where there is no candidate for a while.
    let spacing = (config.fallback_spacing_fraction * mean_s).max(hop);
    let mut fallbacks = Vec::new();
    let mut previous = time(map.start);
    let bounds: Vec<(f64, f64)> = out
        .iter()
        .map(|c| (c.end_s.min(c.coda_end_s), c.gap_end_s.max(c.coda_end_s)))
        .chain(std::iter::once((time(map.end), time(map.end))))
        .collect();
    for (end_s, restart_s) in bounds {
        let span = end_s - previous;
        let count = (span / spacing).floor() as usize;
        for m in 1..count {
            let t = previous + span * m as f64 / count as f64;
            fallbacks.push(Candidate::at(t, Evidence::Fallback, 0.0));
        }
        previous = previous.max(restart_s);
    }
    out.extend(fallbacks);
    out.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    out
}

/// The result of segmenting one clip.
#[derive(Debug, Clone, PartialEq)]
pub struct Segmentation {
    /// `(start_s, end_s)` per syllable.
    pub spans: Vec<(f64, f64)>,
    /// Silent spans: leading and trailing silence, and the gaps chosen as pauses.
    pub pauses: Vec<(f64, f64)>,
    /// Indices (0-based) of the syllables after which the text asked for a pause but no
    /// silent gap was found.
    pub missing_pauses: Vec<usize>,
}

/// What the segmenter needs to know of the text, per syllable.
#[derive(Debug, Clone, PartialEq)]
pub struct SyllablePlan {
    /// Relative expected duration (1 for a full tone).
    pub weight: f64,
    /// The syllable ends in a nasal (-n, -ng): its end is where the valley after it rises,
    /// not where it falls.
    pub nasal_coda: bool,
    /// The syllable starts with a sonorant, a glide or its vowel (m n l r, y w, zero initial):
    /// after a nasal coda there is no fall in energy where it begins.
    pub sonorant_onset: bool,
    /// The text has punctuation after this syllable.
    pub pause_after: bool,
}

/// How boundary `j` (after syllable `j`) uses candidate `c`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Placement {
    /// Syllable `j` ends here.
    end_s: f64,
    /// Syllable `j + 1` starts here.
    next_start_s: f64,
    /// The boundary is a pause.
    pause: bool,
    /// Cost of the boundary itself.
    cost: f64,
}

fn placement(
    c: &Candidate,
    p: &SyllablePlan,
    next_sonorant: bool,
    config: &SegmentationConfig,
) -> Placement {
    let end_s = if p.nasal_coda && next_sonorant {
        c.coda_end_s
    } else {
        c.end_s
    };
    let (pause, cost) = match (c.evidence, p.pause_after) {
        (Evidence::Gap { as_pause: true }, true) => (true, 0.0),
        (Evidence::Gap { as_pause: true }, false) => (true, config.unexpected_pause_cost),
        (_, true) => (false, config.missing_pause_cost),
        (_, false) => (false, 0.0),
    };
    Placement {
        end_s,
        next_start_s: if pause { c.gap_end_s } else { end_s },
        pause,
        cost,
    }
}

/// Segments `audio` into `plan.len()` syllables. `None` when the audio holds no speech or
/// `plan` is empty.
pub fn segment(
    audio: &Audio,
    plan: &[SyllablePlan],
    config: &SegmentationConfig,
) -> Option<Segmentation> {
    let n = plan.len();
    if n == 0 || audio.sample_rate_hz == 0 {
        return None;
    }
    let features = analyze(audio, config);
    let map = speech_map(&features, config)?;
    let hop = features.hop_s;
    let start_s = map.start as f64 * hop;
    let end_s = (map.end as f64 * hop).min(audio.duration_s());
    let long_gaps_s: f64 = map
        .gaps
        .iter()
        .map(|&(gs, ge)| (ge - gs) as f64 * hop)
        .filter(|&g| g >= config.pause_min_s)
        .sum();
    let speech_s = (end_s - start_s - long_gaps_s).max(hop * n as f64);
    let mean_s = speech_s / n as f64;
    let cands = candidates(&features, &map, mean_s, config);

    let total_weight: f64 = plan.iter().map(|p| p.weight).sum();
    let expected_ln: Vec<f64> = plan
        .iter()
        .map(|p| {
            (speech_s * p.weight / total_weight.max(f64::MIN_POSITIVE))
                .max(hop)
                .ln()
        })
        .collect();
    let problem = Problem {
        cands: &cands,
        plan,
        expected_ln: &expected_ln,
        start_s,
        end_s,
        mean_s,
        config,
    };
    // The boundary placements: from the programme, or (when it has no solution, as when
    // the text has far more syllables than the speech can hold) a proportional split.
    let from_programme = problem.solve().and_then(|chosen| {
        chosen
            .iter()
            .zip(plan)
            .take(n - 1)
            .enumerate()
            .map(|(j, (c, p))| {
                let c = cands.get((*c)?)?;
                let next_sonorant = plan.get(j + 1).is_some_and(|q| q.sonorant_onset);
                Some(placement(c, p, next_sonorant, config))
            })
            .collect::<Option<Vec<Placement>>>()
    });
    let placements = from_programme.unwrap_or_else(|| proportional(plan, start_s, end_s, config));

    // Turn boundaries into spans and pauses.
    let mut spans = Vec::with_capacity(n);
    let mut pauses = Vec::new();
    let mut missing_pauses = Vec::new();
    if start_s > 0.0 {
        pauses.push((0.0, start_s));
    }
    let mut t = start_s;
    for (j, p) in plan.iter().enumerate() {
        let Some(place) = placements.get(j).filter(|_| j + 1 < n) else {
            spans.push((t, end_s.max(t)));
            continue;
        };
        let end = place.end_s.max(t);
        spans.push((t, end));
        if place.pause && place.next_start_s > end {
            pauses.push((end, place.next_start_s));
        }
        if p.pause_after && !place.pause {
            missing_pauses.push(j);
        }
        t = place.next_start_s.max(end);
    }
    let duration_s = audio.duration_s();
    if duration_s > end_s {
        pauses.push((end_s, duration_s));
    }
    Some(Segmentation {
        spans,
        pauses,
        missing_pauses,
    })
}

/// The boundary after each syllable: `Some(candidate index)` for all but the last, `None` for
/// the last (it ends with the speech).
type Boundaries = Vec<Option<usize>>;

/// The dynamic programme's inputs.
struct Problem<'a> {
    cands: &'a [Candidate],
    plan: &'a [SyllablePlan],
    expected_ln: &'a [f64],
    start_s: f64,
    end_s: f64,
    mean_s: f64,
    config: &'a SegmentationConfig,
}

impl Problem<'_> {
    /// Chooses the boundaries; `None` when no assignment is feasible.
    ///
    /// States are (boundary `j`, candidate `c`); a transition from `(j − 1, q)` to `(j, c)`
    /// adds syllable `j`'s duration cost, the penalties of the candidates it swallows and the
    /// boundary's own cost. Boundary `j` may only use candidates whose position in the speech
    /// is within a band of syllables around where the mean rate puts it, and a predecessor
    /// only within the longest syllable: the work is about candidates × window × band.
    fn solve(&self) -> Option<Boundaries> {
        let n = self.plan.len();
        let cands = self.cands;
        let cc = cands.len();
        let nb = n.checked_sub(1)?;
        if nb == 0 {
            return Some(vec![None]);
        }
        let config = self.config;
        let min_d = config.min_duration_fraction * self.mean_s;
        let max_d = config.max_duration_factor * self.mean_s;

        // The placement kind of boundary j: bit 0 = ends a nasal coda before a sonorant
        // onset, bit 1 = punctuation after syllable j.
        let kinds: Vec<usize> = (0..nb)
            .map(|j| {
                let p = self.plan.get(j);
                let coda = p.is_some_and(|p| p.nasal_coda)
                    && self.plan.get(j + 1).is_some_and(|q| q.sonorant_onset);
                usize::from(coda) | (usize::from(p.is_some_and(|p| p.pause_after)) << 1)
            })
            .collect();
        let kind_plan = |k: usize| SyllablePlan {
            weight: 1.0,
            nasal_coda: k & 1 != 0,
            sonorant_onset: false,
            pause_after: k & 2 != 0,
        };
        let places: Vec<[Placement; 4]> = cands
            .iter()
            .map(|c| [0, 1, 2, 3].map(|k| placement(c, &kind_plan(k), k & 1 != 0, config)))
            .collect();

        // Swallow penalties: a syllable between candidates q < c swallows every place strictly
        // between them (the two readings of one gap are one place).
        let mut group = Vec::with_capacity(cc);
        let mut group_prefix = vec![0.0];
        let mut last_at = f64::NAN;
        for c in cands {
            if c.at_s != last_at {
                let acc = group_prefix.last().copied().unwrap_or(0.0);
                group_prefix.push(acc + c.swallow_penalty);
                last_at = c.at_s;
            }
            group.push(group_prefix.len() - 2);
        }
        let n_groups = group_prefix.len() - 1;
        // Places strictly between groups a and b (a < b); `None` stands for the speech's edges.
        let between = |a: Option<usize>, b: Option<usize>| -> f64 {
            let from = a.map_or(0, |g| g + 1);
            let to = b.unwrap_or(n_groups);
            match (group_prefix.get(from), group_prefix.get(to)) {
                (Some(x), Some(y)) if to > from => y - x,
                _ => 0.0,
            }
        };
        let swallowed = |q: Option<usize>, c: Option<usize>| {
            between(
                q.and_then(|q| group.get(q).copied()),
                c.and_then(|c| group.get(c).copied()),
            )
        };

        // Bands: the boundary index the mean rate expects at each candidate, ± a margin.
        let band = (config.band_fraction * n as f64)
            .max(config.band_min_syllables)
            .ceil() as usize;
        let speech_s = (self.mean_s * n as f64).max(f64::MIN_POSITIVE);
        let mut silence_before = 0.0;
        let mut bands: Vec<(usize, usize)> = Vec::with_capacity(cc);
        for c in cands {
            let elapsed = (c.at_s - self.start_s - silence_before).max(0.0);
            let expected = (elapsed / speech_s * n as f64) as usize;
            let lo = expected.saturating_sub(band + 1);
            let hi = (expected + band + 1).min(nb);
            bands.push((lo, hi.max(lo)));
            let gap = c.gap_end_s - c.end_s;
            if matches!(c.evidence, Evidence::Gap { .. }) && gap >= config.pause_min_s {
                silence_before += gap;
            }
        }
        let mut offsets = Vec::with_capacity(cc + 1);
        let mut total = 0usize;
        offsets.push(0);
        for &(lo, hi) in &bands {
            total += hi - lo;
            offsets.push(total);
        }
        let slot = |c: usize, j: usize| -> Option<usize> {
            let &(lo, hi) = bands.get(c)?;
            (j >= lo && j < hi).then(|| offsets.get(c).map(|o| o + j - lo))?
        };
        let mut cost = vec![f64::INFINITY; total];
        let mut back = vec![usize::MAX; total];

        // Predecessor windows: q must be able to start syllable j within max_d of c's end.
        let latest_start: Vec<f64> = cands
            .iter()
            .map(|c| c.end_s.max(c.coda_end_s).max(c.gap_end_s))
            .collect();
        let mut running = f64::NEG_INFINITY;
        let prefix_max: Vec<f64> = latest_start
            .iter()
            .map(|&t| {
                running = running.max(t);
                running
            })
            .collect();

        let duration = |j: usize, ln_d: f64| -> f64 {
            let Some(&e) = self.expected_ln.get(j) else {
                return f64::INFINITY;
            };
            let r = ln_d - e;
            config.duration_weight * r * r
        };
        let ln_or_inf = |d: f64| {
            if d >= min_d && d <= max_d {
                d.ln()
            } else {
                f64::NAN
            }
        };

        for ci in 0..cc {
            let Some(&(lo, hi)) = bands.get(ci) else {
                break;
            };
            let Some(pc) = places.get(ci) else { break };
            // j = 0: the first syllable starts with the speech.
            if lo == 0 && hi > 0 {
                let place = pick(pc, kinds.first().copied().unwrap_or(0));
                let ln_d = ln_or_inf(place.end_s - self.start_s);
                if !ln_d.is_nan()
                    && let Some(k) = slot(ci, 0)
                    && let Some(entry) = cost.get_mut(k)
                {
                    *entry = duration(0, ln_d) + swallowed(None, Some(ci)) + place.cost;
                }
            }
            let Some(c) = cands.get(ci) else { break };
            let threshold = c.end_s.min(c.coda_end_s) - max_d;
            let from = prefix_max.partition_point(|&t| t < threshold);
            for qi in from..ci {
                let (Some(&(qlo, qhi)), Some(pq)) = (bands.get(qi), places.get(qi)) else {
                    continue;
                };
                let j_from = lo.max(qlo + 1).max(1);
                let j_to = hi.min(qhi + 1);
                if j_from >= j_to {
                    continue;
                }
                let sw = swallowed(Some(qi), Some(ci));
                // ln of the duration for the 4 × 4 kind pairs, computed once per pair.
                let mut ln_table = [[f64::NAN; 4]; 4];
                for (row, q) in ln_table.iter_mut().zip(pq) {
                    for (cell, c) in row.iter_mut().zip(pc) {
                        *cell = ln_or_inf(c.end_s - q.next_start_s);
                    }
                }
                // States (j − 1, q) and (j, c) for j in j_from..j_to are contiguous runs of
                // the flat arrays, q's before c's (q < c).
                let (Some(q_first), Some(c_first)) = (slot(qi, j_from - 1), slot(ci, j_from))
                else {
                    continue;
                };
                let len = j_to - j_from;
                let (before, from_c) = cost.split_at_mut(c_first);
                let (
                    Some(prev_costs),
                    Some(costs),
                    Some(backs),
                    Some(kq_run),
                    Some(kc_run),
                    Some(e_run),
                ) = (
                    before.get(q_first..q_first + len),
                    from_c.get_mut(..len),
                    back.get_mut(c_first..c_first + len),
                    kinds.get(j_from - 1..j_to - 1),
                    kinds.get(j_from..j_to),
                    self.expected_ln.get(j_from..j_to),
                )
                else {
                    continue;
                };
                let runs = prev_costs
                    .iter()
                    .zip(costs)
                    .zip(backs)
                    .zip(kq_run)
                    .zip(kc_run)
                    .zip(e_run);
                for (((((&prev, entry), bp), &kq), &kc), &e) in runs {
                    let ln_d = pick(&pick(&ln_table, kq), kc);
                    // NaN (duration out of range) and infinite predecessors fail the test.
                    let r = ln_d - e;
                    let candidate = prev + config.duration_weight * r * r + sw + pick(pc, kc).cost;
                    if candidate < *entry {
                        *entry = candidate;
                        *bp = qi;
                    }
                }
            }
        }

        // The last syllable ends with the speech.
        let last_kind = kinds.get(nb - 1).copied().unwrap_or(0);
        let (mut best, mut best_q) = (f64::INFINITY, usize::MAX);
        for qi in 0..cc {
            let (Some(k), Some(pq)) = (slot(qi, nb - 1), places.get(qi)) else {
                continue;
            };
            let Some(&prev) = cost.get(k) else { continue };
            let ln_d = ln_or_inf(self.end_s - pick(pq, last_kind).next_start_s);
            if !prev.is_finite() || ln_d.is_nan() {
                continue;
            }
            let total = prev + duration(n - 1, ln_d) + swallowed(Some(qi), None);
            if total < best {
                (best, best_q) = (total, qi);
            }
        }
        if !best.is_finite() {
            return None;
        }
        let mut chosen: Boundaries = vec![None; n];
        let mut c = best_q;
        for j in (0..nb).rev() {
            if let Some(entry) = chosen.get_mut(j) {
                *entry = Some(c);
            }
            c = slot(c, j)
                .and_then(|k| back.get(k).copied())
                .unwrap_or(usize::MAX);
        }
        Some(chosen)
    }
}

/// Element `k` (taken modulo 4) of a placement-kind table.
fn pick<T: Copy>(table: &[T; 4], k: usize) -> T {
    let [a, b, c, d] = *table;
    match k & 3 {
        0 => a,
        1 => b,
        2 => c,
        _ => d,
    }
}

/// When the programme has no solution: boundaries at a split of the speech in proportion
/// to the syllables' weights, none of them a pause.
fn proportional(
    plan: &[SyllablePlan],
    start_s: f64,
    end_s: f64,
    config: &SegmentationConfig,
) -> Vec<Placement> {
    let total: f64 = plan.iter().map(|p| p.weight).sum();
    let mut acc = 0.0;
    plan.iter()
        .take(plan.len().saturating_sub(1))
        .map(|p| {
            acc += p.weight;
            let t = start_s + (end_s - start_s) * acc / total.max(f64::MIN_POSITIVE);
            Placement {
                end_s: t,
                next_start_s: t,
                pause: false,
                cost: if p.pause_after {
                    config.missing_pause_cost
                } else {
                    0.0
                },
            }
        })
        .collect()
}

/// Times the syllables from the audio alone.
pub(crate) fn timeline(
    transcript: &Transcript,
    syllables: &[&Syllable],
    audio: SourceAudio<'_>,
    config: &TimingConfig,
) -> Result<Timeline, TimingError> {
    let source_name = audio.source_name;
    let a = audio.audio;
    let audio_error = |message: String| TimingError::Audio {
        source_name: source_name.to_string(),
        message,
    };
    if a.sample_rate_hz == 0 {
        return Err(audio_error("the sample rate is 0 Hz".to_string()));
    }
    if a.samples.is_empty() {
        return Err(audio_error("the audio holds no samples".to_string()));
    }
    if let Some(k) = a.samples.iter().position(|s| !s.is_finite()) {
        return Err(audio_error(format!("sample {k} is not a finite number")));
    }
    let (_, after) = super::pauses_after_syllables(transcript);
    let last = syllables.len().saturating_sub(1);
    let plan: Vec<SyllablePlan> = syllables
        .iter()
        .enumerate()
        .map(|(i, s)| SyllablePlan {
            weight: syllable_weight(s, config),
            nasal_coda: {
                let toneless = s.pinyin.trim_end_matches(|c: char| c.is_ascii_digit());
                toneless.ends_with('n') || toneless.ends_with("ng")
            },
            sonorant_onset: matches!(s.initial.as_str(), "" | "m" | "n" | "l" | "r")
                || s.pinyin.starts_with(['y', 'w']),
            pause_after: i < last && after.get(i).is_some_and(Option::is_some),
        })
        .collect();
    let Some(seg) = segment(a, &plan, &config.segmentation) else {
        return Err(audio_error(
            "no speech found: the audio is silent or holds only noise".to_string(),
        ));
    };
    let mut pauses = Vec::new();
    for &(s, e) in &seg.pauses {
        push_pause(&mut pauses, s, e);
    }
    let diagnostics = seg
        .missing_pauses
        .iter()
        .filter_map(|&j| {
            let (kind, position) = after.get(j).copied().flatten()?;
            let mark = match kind {
                PauseKind::Short => "comma",
                PauseKind::Long => "sentence end",
            };
            Some(Diagnostic {
                position,
                message: format!(
                    "{source_name}: no pause found in the audio at the {mark} (character \
                     {position}); the syllables around it are cut at the likeliest boundary \
                     instead"
                ),
            })
        })
        .collect();
    Ok(Timeline {
        spans: seg.spans,
        pauses,
        duration_s: a.duration_s(),
        diagnostics,
    })
}
