//! The paper's metrics: Pearson correlation (PCC), root-mean-square error (RMSE) and mean
//! absolute jerk (MAJ), per channel and averaged, and the comparison of a trajectory with a
//! reference (usually a human capture), aligned in time.
//!
//! # Definitions
//! - **PCC** of two equal-length series: covariance over the product of standard deviations.
//!   Undefined — `None`, never NaN — when either series is constant (variance below
//!   [`MIN_VARIANCE`]) or shorter than 2.
//! - **RMSE**: `sqrt(mean((x − y)²))`, in blendshape units (activations in [0, 1]).
//! - **MAJ**: the third derivative by the third forward difference at the trajectory's frame
//!   rate, `j[i] = (x[i+3] − 3x[i+2] + 3x[i+1] − x[i]) · fps³`, averaged in absolute value, in
//!   1/s³ (activation per second cubed). Fields carry the unit: `*_maj_per_s3`; the paper
//!   reports 10³/s³, which [`per_s3_to_1e3`] converts to. The third difference of a cubic is
//!   exactly `6·c₃/fps³`, so a cubic's jerk is constant; for a linear ramp it is 0.
//!
//! # Channels
//! Each comparison reports every one of the 27 channels, `jawOpen` on its own, and two
//! averages: over the **nine most active channels** — the nine with the largest variance in the
//! *reference* (over the whole reference, before alignment), ties broken by ARKit channel order
//! ([`Channel::ALL`]) — and over all 27. The reference decides because activity is a property of
//! the speech being matched; a candidate that moves channels the reference does not should not
//! pick the channels it is scored on. A channel whose PCC is undefined is left out of the mean
//! PCC (the count that entered is reported) but not of the mean RMSE or MAJ.
//!
//! # Alignment
//! The reference is put on the candidate's frame grid: copied frame for frame when the rates
//! agree and the start times differ by a whole number of frames, linearly resampled otherwise.
//! An optional lag search tries every whole-frame lag within ±[`CompareOptions::max_lag_s`] and
//! keeps the one with the largest mean PCC over the nine most active channels (ties: the
//! smallest |lag|, then the negative one). Only the overlap of the two is compared.
//! `lag_ms > 0` means the reference moves *later* than the candidate: `reference(t + lag) ≈
//! candidate(t)`.

use serde::Serialize;

use crate::blendshape::{CHANNEL_COUNT, Channel};
use crate::livelink::Capture;
use crate::trajectory::Trajectory;

/// How many of the most active channels are averaged, as in the paper.
pub const ACTIVE_CHANNEL_COUNT: usize = 9;

/// The fewest overlapping frames a comparison accepts (MAJ needs 4).
pub const MIN_OVERLAP_FRAMES: usize = 4;

/// A series whose variance is below this (a standard deviation under 10⁻⁴: 0.01 % of an
/// activation's range, finer than face tracking resolves) counts as constant: its PCC is
/// undefined. Such a series does not move; its correlation with anything is the correlation
/// of its round-off. The twin's virtual capture holds a channel its mouth cannot make at 0
/// except for a solver blip of 5·10⁻⁴ in one frame (standard deviation 5·10⁻⁵ over 100
/// frames); with 10⁻¹⁸ (a standard deviation of 10⁻⁹) that blip's PCC of −0.06 entered a
/// mean over the active channels and moved it from 0.96 to 0.84. Computed variances of a
/// constant series are not exactly 0 (the mean is rounded), so 0 would not do.
pub const MIN_VARIANCE: f64 = 1e-8;

/// Converts a jerk in 1/s³ to the paper's unit, 10³/s³.
pub fn per_s3_to_1e3(value_per_s3: f64) -> f64 {
    value_per_s3 / 1e3
}

/// Mean of a series; `None` when empty.
fn mean(x: &[f64]) -> Option<f64> {
    if x.is_empty() {
        None
    } else {
        Some(x.iter().sum::<f64>() / x.len() as f64)
    }
}

/// Population variance (divided by n); 0 for fewer than 2 values.
pub fn variance(x: &[f64]) -> f64 {
    let Some(m) = mean(x) else {
        return 0.0;
    };
    if x.len() < 2 {
        return 0.0;
    }
    x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len() as f64
}

/// Pearson correlation of two series of equal length. `None` when the lengths differ, there are
/// fewer than 2 values, or either series is constant (variance below [`MIN_VARIANCE`]).
pub fn pearson(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.len() != y.len() || x.len() < 2 {
        return None;
    }
    let (mx, my) = (mean(x)?, mean(y)?);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        let (dx, dy) = (a - mx, b - my);
        sxy += dx * dy;
        sxx += dx * dx;
        syy += dy * dy;
    }
    let n = x.len() as f64;
    if sxx / n < MIN_VARIANCE || syy / n < MIN_VARIANCE {
        return None;
    }
    Some((sxy / (sxx * syy).sqrt()).clamp(-1.0, 1.0))
}

/// Root-mean-square difference of two series of equal length; `None` when the lengths differ
/// or the series are empty.
pub fn rmse(x: &[f64], y: &[f64]) -> Option<f64> {
    if x.len() != y.len() || x.is_empty() {
        return None;
    }
    let sum: f64 = x.iter().zip(y).map(|(a, b)| (a - b) * (a - b)).sum();
    Some((sum / x.len() as f64).sqrt())
}

/// Mean absolute jerk of a series sampled at `frame_rate_hz`, in 1/s³ (see the module
/// documentation). `None` for fewer than 4 samples or a non-positive rate.
pub fn mean_abs_jerk(x: &[f64], frame_rate_hz: f64) -> Option<f64> {
    if x.len() < 4 || !(frame_rate_hz > 0.0 && frame_rate_hz.is_finite()) {
        return None;
    }
    let fps3 = frame_rate_hz * frame_rate_hz * frame_rate_hz;
    let total: f64 = x
        .windows(4)
        .map(|w| match w {
            [a, b, c, d] => (d - 3.0 * c + 3.0 * b - a).abs(),
            _ => 0.0,
        })
        .sum();
    Some(total * fps3 / (x.len() - 3) as f64)
}

/// The `count` channels of largest variance in `reference`, largest first, ties by
/// [`Channel::ALL`] order.
pub fn most_active_channels(reference: &Trajectory, count: usize) -> Vec<Channel> {
    most_active_kept(reference, &[], count)
}

/// The metrics of one channel over the compared overlap.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChannelMetrics {
    /// Which channel.
    pub channel: Channel,
    /// Pearson correlation; `None` (JSON `null`) when either side is constant.
    pub pcc: Option<f64>,
    /// Root-mean-square error, activation units.
    pub rmse: f64,
    /// Mean absolute jerk of the candidate, 1/s³.
    pub candidate_maj_per_s3: f64,
    /// Mean absolute jerk of the reference, 1/s³.
    pub reference_maj_per_s3: f64,
    /// Variance of the reference over the whole reference (what "most active" ranks by).
    pub reference_variance: f64,
}

/// Averages over a set of channels.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// The channels averaged, in ranking order.
    pub channels: Vec<Channel>,
    /// Mean PCC over the channels where it is defined; `None` when it is defined for none.
    pub mean_pcc: Option<f64>,
    /// How many channels entered `mean_pcc`.
    pub pcc_channels: usize,
    /// Mean RMSE over all the channels.
    pub mean_rmse: f64,
    /// Mean of the candidate's MAJ, 1/s³.
    pub candidate_maj_per_s3: f64,
    /// Mean of the reference's MAJ, 1/s³.
    pub reference_maj_per_s3: f64,
}

impl Summary {
    fn of(channels: &[Channel], metrics: &[ChannelMetrics]) -> Summary {
        let picked: Vec<&ChannelMetrics> = channels
            .iter()
            .filter_map(|c| metrics.iter().find(|m| m.channel == *c))
            .collect();
        let pccs: Vec<f64> = picked.iter().filter_map(|m| m.pcc).collect();
        // The mean over the picked channels; 0 over none (an empty summary).
        let avg = |f: fn(&ChannelMetrics) -> f64| {
            mean(&picked.iter().map(|m| f(m)).collect::<Vec<_>>()).unwrap_or(0.0)
        };
        Summary {
            channels: channels.to_vec(),
            mean_pcc: mean(&pccs),
            pcc_channels: pccs.len(),
            mean_rmse: avg(|m| m.rmse),
            candidate_maj_per_s3: avg(|m| m.candidate_maj_per_s3),
            reference_maj_per_s3: avg(|m| m.reference_maj_per_s3),
        }
    }
}

/// How a comparison is made.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareOptions {
    /// Largest lag tried either way, seconds; 0 disables the search. Default 0.2: the ±200 ms
    /// within which audio-visual asynchrony of speech goes unnoticed or is plausibly a
    /// capture's clock offset.
    pub max_lag_s: f64,
    /// How many of the most active channels are averaged. Default 9, as in the paper.
    pub active_channels: usize,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions {
            max_lag_s: 0.2,
            active_channels: ACTIVE_CHANNEL_COUNT,
        }
    }
}

/// The result of comparing a candidate trajectory with a reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// The grid the comparison was made on (the candidate's), Hz.
    pub frame_rate_hz: f64,
    /// The lag applied, in frames of `frame_rate_hz`; positive: the reference is later.
    pub lag_frames: i64,
    /// The lag applied, milliseconds.
    pub lag_ms: f64,
    /// Frames of the overlap after the lag.
    pub overlap_frames: usize,
    /// Of which left out: the reference's frames in tracking gaps ([`compare_skipping`]);
    /// absent from JSON when 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub skipped_frames: usize,
    /// The compared overlap in candidate time: first and last frame, seconds.
    pub overlap_start_s: f64,
    /// Last compared frame, seconds (candidate time).
    pub overlap_end_s: f64,
    /// jawOpen alone.
    pub jaw_open: ChannelMetrics,
    /// Averages over the most active channels of the reference.
    pub active: Summary,
    /// Averages over all 27 channels.
    pub all: Summary,
    /// Every channel, in [`Channel::ALL`] order.
    pub channels: Vec<ChannelMetrics>,
}

/// Why two trajectories cannot be compared.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[allow(missing_docs)] // fields are named for what they hold
pub enum MetricsError {
    #[error("{which} trajectory has an invalid frame rate {frame_rate_hz} Hz")]
    BadFrameRate {
        which: &'static str,
        frame_rate_hz: f64,
    },
    #[error(
        "the trajectories overlap by {overlap} frame(s) at best (candidate {candidate_frames} \
         frames from {candidate_start_s} s, reference {reference_frames} from \
         {reference_start_s} s); at least {MIN_OVERLAP_FRAMES} are needed"
    )]
    NoOverlap {
        overlap: usize,
        candidate_frames: usize,
        candidate_start_s: f64,
        reference_frames: usize,
        reference_start_s: f64,
    },
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// Which frames of the gridded reference count, when a skip mask was given.
struct Kept {
    /// Per gridded reference frame: true when it counts.
    keep: Vec<bool>,
}

impl Kept {
    /// The gridded reference's kept frames; `None` when nothing is skipped. A gridded frame
    /// is left out when either reference frame it is interpolated from is skipped.
    fn new(
        candidate: &Trajectory,
        reference: &Trajectory,
        gridded: &Gridded,
        skip: &[bool],
    ) -> Option<Kept> {
        if !skip.iter().any(|&s| s) {
            return None;
        }
        let fps = candidate.frame_rate_hz;
        let n = gridded.channels.first().map_or(0, Vec::len);
        let keep = (0..n)
            .map(|j| {
                let t = candidate.start_s + (gridded.offset + j as i64) as f64 / fps;
                let r = (t - reference.start_s) * reference.frame_rate_hz;
                // On a reference frame exactly, that frame; between two, both.
                let (a, b) = if (r - r.round()).abs() < 1e-6 {
                    let i = r.round().max(0.0) as usize;
                    (i, i)
                } else {
                    (r.floor().max(0.0) as usize, r.ceil().max(0.0) as usize)
                };
                !(skip.get(a).copied().unwrap_or(false) || skip.get(b).copied().unwrap_or(false))
            })
            .collect();
        Some(Kept { keep })
    }

    fn kept(&self, j: usize) -> bool {
        self.keep.get(j).copied().unwrap_or(true)
    }

    /// Kept frames among gridded `[lo, hi)`.
    fn count(&self, lo: usize, hi: usize) -> usize {
        (lo..hi).filter(|&j| self.kept(j)).count()
    }

    /// The pairs of `x` and `y` (gridded frames from `rlo`) whose reference frame counts.
    fn pairs(&self, x: &[f64], y: &[f64], rlo: usize) -> (Vec<f64>, Vec<f64>) {
        x.iter()
            .zip(y)
            .enumerate()
            .filter(|(k, _)| self.kept(rlo + k))
            .map(|(_, (a, b))| (*a, *b))
            .unzip()
    }

    /// Mean absolute jerk of `v` (gridded frames from `rlo`) over the windows of four
    /// consecutive kept frames, 1/s³; `None` without one.
    fn jerk(&self, v: &[f64], rlo: usize, fps: f64) -> Option<f64> {
        let (mut total, mut windows) = (0.0, 0usize);
        for (k, w) in v.windows(4).enumerate() {
            if let [a, b, c, d] = w
                && (0..4).all(|i| self.kept(rlo + k + i))
            {
                total += (d - 3.0 * c + 3.0 * b - a).abs();
                windows += 1;
            }
        }
        (windows > 0).then(|| total * fps * fps * fps / windows as f64)
    }
}

/// The values of `v` whose frame is not marked in `skip`.
fn kept_values(v: &[f64], skip: &[bool]) -> Vec<f64> {
    v.iter()
        .enumerate()
        .filter(|(i, _)| !skip.get(*i).copied().unwrap_or(false))
        .map(|(_, x)| *x)
        .collect()
}

/// [`most_active_channels`] over the reference frames not marked in `skip` (all of them for an
/// empty mask).
fn most_active_kept(reference: &Trajectory, skip: &[bool], count: usize) -> Vec<Channel> {
    let mut scored: Vec<(f64, Channel)> = Channel::ALL
        .into_iter()
        .map(|c| (variance(&kept_values(&reference.channel(c), skip)), c))
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    scored.into_iter().take(count).map(|(_, c)| c).collect()
}

/// The reference on the candidate's grid: `frames[j]` is at candidate frame index `j + offset`.
struct Gridded {
    offset: i64,
    channels: Vec<Vec<f64>>,
}

fn grid(candidate: &Trajectory, reference: &Trajectory) -> Gridded {
    let fps = candidate.frame_rate_hz;
    let exact = (reference.start_s - candidate.start_s) * fps;
    let same_rate = ((reference.frame_rate_hz - fps) / fps).abs() < 1e-9;
    if same_rate && (exact - exact.round()).abs() < 1e-6 {
        return Gridded {
            offset: exact.round() as i64,
            channels: Channel::ALL.map(|c| reference.channel(c)).to_vec(),
        };
    }
    let offset = (exact - 1e-9).ceil() as i64;
    let end_s = reference.start_s + reference.duration_s();
    let mut channels = vec![Vec::new(); CHANNEL_COUNT];
    let mut j = 0i64;
    loop {
        let t = candidate.start_s + (offset + j) as f64 / fps;
        if t > end_s + 1e-9 {
            break;
        }
        let Some(pose) = reference.sample(t) else {
            break;
        };
        for (column, value) in channels.iter_mut().zip(pose.0) {
            column.push(value);
        }
        j += 1;
    }
    Gridded { offset, channels }
}

/// Candidate index range `[lo, hi)` overlapping the reference at `lag` frames.
fn overlap(n_candidate: usize, n_reference: usize, offset: i64, lag: i64) -> (usize, usize) {
    // candidate i ↔ reference j = i − offset + lag
    let lo = (offset - lag).max(0);
    let hi = (n_reference as i64 + offset - lag).min(n_candidate as i64);
    if hi <= lo {
        (0, 0)
    } else {
        (lo as usize, hi as usize)
    }
}

/// Compares `candidate` with `reference` (see the module documentation).
pub fn compare(
    candidate: &Trajectory,
    reference: &Trajectory,
    options: &CompareOptions,
) -> Result<Comparison, MetricsError> {
    compare_skipping(candidate, reference, &[], options)
}

/// [`compare`], leaving out the reference frames marked in `skip` (indexed like
/// `reference.frames`; a shorter mask leaves the rest in): the frames of a capture where
/// tracking was lost and the value was held, not measured ([`Capture::gap_mask`]). They count
/// in no correlation, RMSE or lag score, no jerk window that touches one, and not in the
/// channels' activity; [`Comparison::skipped_frames`] says how many fell in the overlap. An
/// empty mask gives exactly [`compare`].
pub fn compare_skipping(
    candidate: &Trajectory,
    reference: &Trajectory,
    skip: &[bool],
    options: &CompareOptions,
) -> Result<Comparison, MetricsError> {
    for (which, t) in [("candidate", candidate), ("reference", reference)] {
        if !(t.frame_rate_hz > 0.0 && t.frame_rate_hz.is_finite()) {
            return Err(MetricsError::BadFrameRate {
                which,
                frame_rate_hz: t.frame_rate_hz,
            });
        }
    }
    let fps = candidate.frame_rate_hz;
    let gridded = grid(candidate, reference);
    let n_ref = gridded.channels.first().map_or(0, Vec::len);
    let n_cand = candidate.len();
    let cand_channels: Vec<Vec<f64>> = Channel::ALL.map(|c| candidate.channel(c)).to_vec();
    let kept = Kept::new(candidate, reference, &gridded, skip);
    let active = most_active_kept(reference, skip, options.active_channels);
    let column = |channels: &[Vec<f64>], c: Channel, lo: usize, hi: usize| -> Vec<f64> {
        channels
            .get(c.index())
            .and_then(|v| v.get(lo..hi))
            .map(<[f64]>::to_vec)
            .unwrap_or_default()
    };
    let ref_range = |lo: usize, hi: usize, lag: i64| {
        let shift = lag - gridded.offset;
        ((lo as i64 + shift) as usize, (hi as i64 + shift) as usize)
    };

    let max_lag = if options.max_lag_s > 0.0 {
        (options.max_lag_s * fps + 1e-9).floor() as i64
    } else {
        0
    };
    let mut best: Option<(i64, f64)> = None;
    let mut best_overlap = 0usize;
    for step in 0..=2 * max_lag {
        // 0, −1, +1, −2, +2, …
        let lag = if step % 2 == 1 {
            -(step + 1) / 2
        } else {
            step / 2
        };
        let (lo, hi) = overlap(n_cand, n_ref, gridded.offset, lag);
        best_overlap = best_overlap.max(hi - lo);
        if hi - lo < MIN_OVERLAP_FRAMES {
            continue;
        }
        let (rlo, rhi) = ref_range(lo, hi, lag);
        if kept
            .as_ref()
            .is_some_and(|k| k.count(rlo, rhi) < MIN_OVERLAP_FRAMES)
        {
            continue;
        }
        let pccs: Vec<f64> = active
            .iter()
            .filter_map(|&c| {
                let x = column(&cand_channels, c, lo, hi);
                let y = column(&gridded.channels, c, rlo, rhi);
                match &kept {
                    None => pearson(&x, &y),
                    Some(k) => {
                        let (x, y) = k.pairs(&x, &y, rlo);
                        pearson(&x, &y)
                    }
                }
            })
            .collect();
        let score = mean(&pccs).unwrap_or(f64::NEG_INFINITY);
        match best {
            Some((_, s)) if score <= s + 1e-12 => {}
            _ => best = Some((lag, score)),
        }
    }
    let Some((lag, _)) = best else {
        return Err(MetricsError::NoOverlap {
            overlap: best_overlap,
            candidate_frames: n_cand,
            candidate_start_s: candidate.start_s,
            reference_frames: reference.len(),
            reference_start_s: reference.start_s,
        });
    };
    let (lo, hi) = overlap(n_cand, n_ref, gridded.offset, lag);
    let (rlo, rhi) = ref_range(lo, hi, lag);
    let channels: Vec<ChannelMetrics> = Channel::ALL
        .into_iter()
        .map(|c| {
            let x = column(&cand_channels, c, lo, hi);
            let y = column(&gridded.channels, c, rlo, rhi);
            // The best lag's overlap has at least MIN_OVERLAP_FRAMES (4) frames on both sides
            // (kept frames, with a mask), so RMSE is defined; MAJ is 0 without a whole window.
            debug_assert!(x.len() == y.len() && x.len() >= MIN_OVERLAP_FRAMES);
            match &kept {
                None => ChannelMetrics {
                    channel: c,
                    pcc: pearson(&x, &y),
                    rmse: rmse(&x, &y).unwrap_or(0.0),
                    candidate_maj_per_s3: mean_abs_jerk(&x, fps).unwrap_or(0.0),
                    reference_maj_per_s3: mean_abs_jerk(&y, fps).unwrap_or(0.0),
                    reference_variance: variance(&reference.channel(c)),
                },
                Some(k) => {
                    let (xk, yk) = k.pairs(&x, &y, rlo);
                    ChannelMetrics {
                        channel: c,
                        pcc: pearson(&xk, &yk),
                        rmse: rmse(&xk, &yk).unwrap_or(0.0),
                        candidate_maj_per_s3: k.jerk(&x, rlo, fps).unwrap_or(0.0),
                        reference_maj_per_s3: k.jerk(&y, rlo, fps).unwrap_or(0.0),
                        reference_variance: variance(&kept_values(&reference.channel(c), skip)),
                    }
                }
            }
        })
        .collect();
    let jaw_open = channels
        .iter()
        .find(|m| m.channel == Channel::JawOpen)
        .copied()
        .unwrap_or(ChannelMetrics {
            channel: Channel::JawOpen,
            pcc: None,
            rmse: 0.0,
            candidate_maj_per_s3: 0.0,
            reference_maj_per_s3: 0.0,
            reference_variance: 0.0,
        });
    Ok(Comparison {
        frame_rate_hz: fps,
        lag_frames: lag,
        lag_ms: lag as f64 * 1000.0 / fps,
        overlap_frames: hi - lo,
        skipped_frames: kept.as_ref().map_or(0, |k| (hi - lo) - k.count(rlo, rhi)),
        overlap_start_s: candidate.time_s(lo),
        overlap_end_s: candidate.time_s(hi.saturating_sub(1)),
        jaw_open,
        active: Summary::of(&active, &channels),
        all: Summary::of(&Channel::ALL, &channels),
        channels,
    })
}

/// Compares `candidate` with a Live Link Face capture: the capture's timecodes are taken
/// relative to its first row (so it starts at 0 s, like a generated trajectory) and resampled
/// at the candidate's frame rate, then compared leaving out the frames where tracking was lost
/// and the pose was held ([`compare_skipping`] with [`Capture::gap_mask`]).
pub fn compare_capture(
    candidate: &Trajectory,
    capture: &Capture,
    options: &CompareOptions,
) -> Result<Comparison, MetricsError> {
    if !(candidate.frame_rate_hz > 0.0 && candidate.frame_rate_hz.is_finite()) {
        return Err(MetricsError::BadFrameRate {
            which: "candidate",
            frame_rate_hz: candidate.frame_rate_hz,
        });
    }
    compare_skipping(
        candidate,
        &capture.resample(candidate.frame_rate_hz),
        &capture.gap_mask(candidate.frame_rate_hz),
        options,
    )
}
