//! Building a dynamic viseme library from raw Live Link Face captures of repeated
//! pronunciations: the paper's Fig. 3 (filter, segment into cycles at peaks, align by dynamic
//! time warping, fuse by the mean, normalise the duration).
//!
//! # The steps, for one viseme
//! Every parameter named here is a field of [`BuildConfig`] (the `[library]` section of the
//! command line's configuration).
//!
//! 1. **Resampling.** Each take (a capture, or a time range of one) is resampled uniformly at
//!    `sample_rate_hz` from its timecodes, so 30 Hz and 60 Hz exports read alike. Tracking gaps
//!    are bridged as [`crate::livelink`] documents; frames inside held (long) gaps are marked.
//! 2. **Low-pass filter.** A second-order Butterworth low-pass at `lowpass_hz` (20 Hz), run
//!    forwards and backwards (zero phase, so cycles are not shifted in time) with reflected
//!    ends; for a capture recorded at a lower rate than that supports, at `lowpass_nyquist` ×
//!    its own Nyquist frequency (13.5 Hz for a 30 Hz export), as above it the resampling adds
//!    only noise. A lower cut-off (12 Hz before 2026-12-24) blunts the fast rises and pauses
//!    the cycle starts are read from.
//! 3. **Active channels.** The viseme's `active_channels` channels with the largest robust
//!    range (2nd to 98th percentile) over its takes. A viseme whose largest robust range is
//!    below `min_motion` has no motion: it is built as its rest pose held, with a warning.
//! 4. **Rest pose.** From the neutral capture when one is given (per-channel median of its
//!    tracked frames). Otherwise from the take's quiet stretches: the frames whose speed over
//!    the active channels is below `quiet_fraction` of the take's 95th-percentile speed (or
//!    among its slowest fifth, when tremor keeps every frame above that), and of
//!    those the quarter least activated (the mouth at rest is the least deformed quiet pose);
//!    their per-channel median. That rest is then refined to the pose the face comes back to
//!    after each cycle: the median of the first `hold_min_s` of quiet frames after every fall
//!    from a large excursion (above half the take's peak activity), since the least activated
//!    quiet pose can be a cycle's lead posture (the published `V1_BPM` holds one below rest),
//!    held longer than the rest between repetitions.
//! 5. **Activity and period.** The activity is the distance from rest over the active
//!    channels. Its autocorrelation gives the take's period (the strongest peak between
//!    `min_period_s` and `max_period_s`; the shortest lag within 90 % of it, so a multiple of
//!    the period is not taken for it).
//! 6. **Segmentation at peaks.** A cycle is an excursion of the activity above
//!    `departure_threshold` × the take's peak activity (its 99th percentile) that reaches
//!    `peak_threshold` × it. An excursion holding several peaks at least half a period apart,
//!    with the activity falling between them below `split_dip` × the lower peak, is split at
//!    the minima (a speaker who does not rest between repetitions). Each cycle is extended to
//!    the rest level on both sides (to the local minima of the activity).
//! 7. **Ends** (`ends`). With `articulation` (the default) a fast transition (at most
//!    `transition_max_s`) out of a hold at the end of a cycle is not part of the articulation:
//!    the cycle ends where the fall back to rest begins, after the final hold (or after the
//!    target's last movement, as the published `V12_U`'s rises at its end). A hold is `hold_min_s` or longer with every
//!    active channel within `hold_tolerance` × the cycle's peak activity, away from rest. This
//!    reads a take whose cycles, like those of the published library, end on the held target
//!    (its `V8_A` ends at jawOpen 0.95) without the speaker's return to rest. The start is
//!    found from the rise (the first frame above the departure threshold, back down to its
//!    foot) and what comes before it, after the previous cycle:
//!    - a **lead posture** before the rise, however close to rest (the published `V1_BPM`
//!      holds a near-rest posture for a third of its cycle, `V7_ZH` and `V10_E` drift towards
//!      rest before rising): the best single change of level (least squares over the active
//!      channels) between the previous cycle and the rise, at most as long as the articulation
//!      after it and after the last held tracking gap, that stands out — the two levels at
//!      least `lead_contrast` × the frames' RMS deviation from their own level apart, the
//!      earlier one at rest (within the noise floor), the later further from it. The cycle
//!      starts where the lead posture is reached (with `rest`, where the face left rest for
//!      it);
//!    - else, for a cycle that ends on a held target, the fast approach from rest into a
//!      hold (the hold starting within `transition_max_s` of the cycle's start and followed by
//!      more motion, the move into it one movement: without a pause on its way, below), or,
//!      without such a hold, a pause of the move from rest within
//!      `transition_max_s` of the rise — its first slowing (an approach is one movement: a
//!      pause after the speed has risen again is the articulation's), when its speed falls
//!      below `approach_pause` × its peak there, the motion going on after it rather than
//!      turning back (that is the articulation's peak) —
//!      or, without a pause, where the path bends off the straight line an approach runs on
//!      (every channel in step, within 0.3 × the noise floor), is the approach, left out —
//!      provided the move took every channel straight from rest, and unless, over the
//!      viseme's takes, the durations of the moves read so correlate with those of their
//!      cycles (Pearson r ≥ `approach_scaling`, 8 or more of them): a speaker's approach takes
//!      its own time, what belongs to the articulation lasts in proportion to it, so such
//!      moves are kept. With `approach_regression` (off by default) that reading is
//!      continuous instead: over the viseme's takes (5 or more such moves), the least-squares slope β ≥ 0
//!      of the moves' durations on the durations of the rest of their cycles; each such cycle
//!      starts β × the rest of it before the move's end (never before the move's start). An
//!      approach takes its own time (β ≈ 0: the cycle starts where it ends); a move that is
//!      the first τ of the articulation lasts in proportion to it (β ≈ τ / (1 − τ): the cycle
//!      starts at the move's start). It measured no better overall (544 against 541 of 624
//!      builds at the bar over the seed sets of the accuracy section; `V13_V` 35 of 48 against
//!      27, `V14_AI` 40 against 46);
//!    - else the cycle starts at the foot of the rise; for a cycle that ends on a held target,
//!      a quarter period of the low-pass's cut-off after it (`1 / (4 · cut-off)`, one frame
//!      at 12 to 20 Hz): such a cycle leaves rest at once, and the zero-phase filter spreads that
//!      onset earlier by about as much (a cycle that returns to rest by itself eases out of
//!      rest, and its foot at the noise floor is already past its start).
//!
//!    With `rest` the cycle is the whole excursion, rest to rest, and the fused cycle is pinned
//!    to the rest pose at both ends.
//! 8. **Rejection**, each with its reason in the report: a cycle touching a held tracking gap;
//!    shorter than `min_duration_ratio` or longer than `max_duration_ratio` × the median
//!    duration; with a peak activity below `min_amplitude_ratio` × the median; and, after
//!    alignment, a Pearson correlation with the fused mean (over the active channels) below
//!    `min_similarity`.
//! 9. **Alignment and fusion.** The kept cycles are resampled to the median length and aligned
//!    to a reference by dynamic time warping (squared distance over the active channels,
//!    Sakoe–Chiba band of `dtw_band` × the length); the reference starts as the cycle closest
//!    to the plain mean and becomes the mean of the aligned cycles (DTW barycentric averaging,
//!    `dtw_iterations` rounds). The final mean leaves out the values the tracker clamped at 1
//!    (at or above `saturated_above`: a repetition louder than the channel's range, which a
//!    plain mean pulls down): each cycle's gain about the rest pose is fitted against the mean
//!    on its unclamped values, the mean is taken of the unclamped values scaled to unit gain
//!    and multiplied by the mean gain (twice).
//! 10. **Duration normalisation** of the fused cycle to `frames` frames (60: one second at
//!     60 FPS, like the published library), values clamped to `[0, 1]`.
//!
//! Fewer than `min_cycles` kept cycles is an error naming the viseme. Everything is
//! deterministic: the same captures and configuration give bit-identical output.
//!
//! # Accuracy
//! Measured on synthetic captures made by `lipcore_testkit::synthetic` from the published
//! library (`../shared/reference/visemes-hust`), one capture per viseme with random settings
//! (`Settings::random`: 30 or 60 Hz, repetitions of 0.5–1.9 × the cycle's second, amplitudes
//! ±5–30 % about rest, rest gaps of 0.1–1.6 s, approaches from rest of 0–0.2 s, tracking noise
//! and tremor up to 0.015, lost-tracking bursts), against the source cycle on its nine most
//! active channels, with the default configuration (2026-12-24, measured by
//! `lipcore/examples/build_recovery.rs`; in brackets, the build before that day's changes —
//! the 20 Hz low-pass capped by the capture's rate, the mean without clamped values,
//! `approach_pause` 0.4 — then before 2026-12-22's cycle-start work):
//! - seeds 1–3, 40 s (the recovery test's): 13, 11 and 12 of 13 builds meet the bar
//!   (mean PCC ≥ 0.95 and RMSE ≤ 0.03) (12, 11, 11; 7, 5, 5);
//! - seeds 1–8, 40 s captures (developed on): 94 of 104 (88; 47), mean PCC 0.992 (0.989;
//!   0.930);
//! - seeds 101–110, 60 s (developed on): 108 of 130 (102; 48), mean PCC 0.989 (0.986; 0.925);
//! - seeds 201–210, 60 s, never tuned on: 117 of 130 (112; 60), mean PCC 0.990 (0.989; 0.913);
//! - seeds 301–320, 60 s, never looked at before the measurement: 225 of 260 (213), mean
//!   PCC 0.989 (0.976).
//!
//! Over the 48 sets of 1–8, 101–110, 201–210 and 301–320, `V1_BPM` meets the bar in 48,
//! `V9_O` 48, `V3_D` 47, `V7_ZH` 46, `V14_AI` 46, `V11_I` 44, `V6_ZCS` 43, `V8_A` 41,
//! `V4_GKH` 40, `V5_JQX` 39, `V10_E` 38, `V12_U` 37, `V13_V` 27. What is left is where a
//! cycle starts when the capture cannot say: a short fast move from rest at the start of
//! the articulation (`V4_GKH`'s rise into its first hold, `V13_V`'s first rise that slows at
//! a tenth of the cycle) reads like an approach, and a few frames are too short for their
//! durations to show whether they scale with the repetition, so some of a viseme's cycles
//! lose them and the fused start is a blend; `V10_E` opens with a tenth of a cycle drifting
//! within 0.05 of rest, not to be told from rest under tracking noise; `V12_U` needs its
//! start to the frame. The RMSE bar is also bounded by the captures themselves: the fused
//! amplitude is the mean of the repetitions' random amplitudes, so with ±30 % amplitudes and
//! 20–30 repetitions it is off by a few per cent (a fair share of the builds that miss the bar
//! meet it with the source's amplitude). Refining each cycle's ends against the fused cycle
//! (the ends moved to where the resampled cycle is closest to it) was tried and left out: it
//! converges on the majority's start, right or wrong, and measured no better.
//! The round trip (S1–S4 generated with a library built from such captures and with its
//! source) keeps jawOpen PCC ≥ 0.998 for the published library and ≥ 0.973 for ours
//! (`lipcore/tests/library_build.rs`).

use serde::{Deserialize, Serialize};

use crate::blendshape::{CHANNEL_COUNT, Channel, Pose};
use crate::livelink::Capture;
use crate::viseme::{VISEME_COUNT, VisemeId};

/// Where a built cycle starts and ends (see the module documentation, step 7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Ends {
    /// From the lead posture to the end of the final hold; transitions from and back to rest
    /// into and out of holds are left out.
    #[default]
    Articulation,
    /// The whole excursion, rest to rest, pinned to the rest pose at both ends.
    Rest,
}

/// Every parameter of a library build (the `[library]` configuration section).
///
/// Its 28 fields are flat on purpose, as rapier keeps its `IntegrationParameters`: each is one
/// key of `[library]` (`library.dtw_iterations` in `--set` and in errors), and a user tunes them
/// one at a time; nesting them would lengthen every key without grouping anything a user
/// changes together.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BuildConfig {
    /// Frames of each built viseme (default 60: one second at 60 FPS).
    pub frames: usize,
    /// Rate the takes are resampled to before processing, Hz (default 60).
    pub sample_rate_hz: f64,
    /// Cut-off of the zero-phase Butterworth low-pass, Hz (default 20: above the articulation's
    /// fast rises and pauses, below ARKit's frame-to-frame jitter; at most `lowpass_nyquist` ×
    /// a slower capture's Nyquist frequency; 0 turns the filter off).
    pub lowpass_hz: f64,
    /// The cut-off is at most this fraction of the capture's own Nyquist frequency (half its
    /// frame rate: 13.5 Hz for a 30 Hz export at the default 0.9).
    pub lowpass_nyquist: f64,
    /// How many of the viseme's most active channels drive segmentation and alignment
    /// (default 9).
    pub active_channels: usize,
    /// Below this largest robust channel range a viseme has no motion (default 0.05).
    pub min_motion: f64,
    /// Shortest period the autocorrelation looks for, s (default 0.3).
    pub min_period_s: f64,
    /// Longest period the autocorrelation looks for, s (default 5).
    pub max_period_s: f64,
    /// Quiet frames move slower than this fraction of the take's 95th-percentile speed
    /// (default 0.15).
    pub quiet_fraction: f64,
    /// An excursion starts above this fraction of the take's peak activity (default 0.15).
    pub departure_threshold: f64,
    /// A cycle's peak reaches at least this fraction of the take's peak activity (default 0.4).
    pub peak_threshold: f64,
    /// Two peaks of one excursion are two cycles when the activity between them falls below
    /// this fraction of the lower one (default 0.5).
    pub split_dip: f64,
    /// Where cycles start and end (default `articulation`).
    pub ends: Ends,
    /// A hold keeps every active channel within this fraction of the cycle's peak activity
    /// (default 0.08).
    pub hold_tolerance: f64,
    /// Shortest hold, s (default 0.1).
    pub hold_min_s: f64,
    /// Longest transition into or out of a hold that is trimmed, s (default 0.25).
    pub transition_max_s: f64,
    /// A posture held before a cycle's rise is its lead when its distance from the rest before
    /// it is at least this × the frames' RMS deviation from their own level (default 1.5).
    pub lead_contrast: f64,
    /// A move from rest without a lead posture is an approach (left out) where its speed
    /// falls below this fraction of its peak (default 0.5).
    pub approach_pause: f64,
    /// Moves read as approaches from rest whose durations correlate at least this much with
    /// the durations of their cycles scale with the articulation, so belong to it and are kept
    /// (default 0.6).
    pub approach_scaling: f64,
    /// Cycles shorter than this × the median duration are rejected (default 0.5).
    pub min_duration_ratio: f64,
    /// Cycles longer than this × the median duration are rejected (default 2).
    pub max_duration_ratio: f64,
    /// Cycles whose peak activity is below this × the median are rejected (default 0.4).
    pub min_amplitude_ratio: f64,
    /// Aligned cycles correlating less than this with the mean are rejected (default 0.8).
    pub min_similarity: f64,
    /// Sakoe–Chiba band of the time warping, as a fraction of the cycle length (default 0.2).
    pub dtw_band: f64,
    /// Rounds of DTW barycentric averaging (default 2).
    pub dtw_iterations: usize,
    /// Where a cycle whose move from rest was read as an approach starts: found by the
    /// regression of the moves' durations on the durations of the rest of their cycles (true),
    /// or at the move's end when `approach_scaling` says the moves are apart, else at its
    /// start (false, the default: the regression measured no better overall).
    pub approach_regression: bool,
    /// Fewest kept cycles a viseme needs (default 3).
    pub min_cycles: usize,
    /// Aligned values at or above this are taken as clamped at 1 by the tracker (a
    /// repetition louder than the channel's range) and left out of the fused mean, the others
    /// scaled to their cycle's gain about rest (default 0.97; 1 turns this off: the plain
    /// mean).
    pub saturated_above: f64,
}

impl Default for BuildConfig {
    fn default() -> Self {
        BuildConfig {
            frames: 60,
            sample_rate_hz: 60.0,
            lowpass_hz: 20.0,
            lowpass_nyquist: 0.9,
            active_channels: 9,
            min_motion: 0.05,
            min_period_s: 0.3,
            max_period_s: 5.0,
            quiet_fraction: 0.15,
            departure_threshold: 0.15,
            peak_threshold: 0.4,
            split_dip: 0.5,
            ends: Ends::Articulation,
            hold_tolerance: 0.08,
            hold_min_s: 0.1,
            transition_max_s: 0.25,
            lead_contrast: 1.5,
            approach_pause: 0.4,
            approach_scaling: 0.6,
            min_duration_ratio: 0.5,
            max_duration_ratio: 2.0,
            min_amplitude_ratio: 0.4,
            min_similarity: 0.8,
            dtw_band: 0.2,
            dtw_iterations: 2,
            approach_regression: false,
            min_cycles: 3,
            saturated_above: 0.97,
        }
    }
}

impl BuildConfig {
    /// Checks every parameter's range; the error names the field.
    pub fn validate(&self) -> Result<(), BuildError> {
        let bad = |field: &'static str, value: f64, expected: &'static str| {
            Err(BuildError::BadParameter {
                field,
                value,
                expected,
            })
        };
        let fraction = |v: f64| v.is_finite() && v > 0.0 && v < 1.0;
        if !(2..=10_000).contains(&self.frames) {
            return bad("frames", self.frames as f64, "2 to 10000");
        }
        if !(self.sample_rate_hz.is_finite() && (10.0..=1000.0).contains(&self.sample_rate_hz)) {
            return bad("sample_rate_hz", self.sample_rate_hz, "10 to 1000 Hz");
        }
        if !(self.lowpass_hz.is_finite() && self.lowpass_hz >= 0.0) {
            return bad(
                "lowpass_hz",
                self.lowpass_hz,
                "0 (off) or a positive frequency",
            );
        }
        if !(self.lowpass_nyquist.is_finite()
            && self.lowpass_nyquist > 0.0
            && self.lowpass_nyquist <= 1.0)
        {
            return bad("lowpass_nyquist", self.lowpass_nyquist, "in (0, 1]");
        }
        if !(1..=CHANNEL_COUNT).contains(&self.active_channels) {
            return bad("active_channels", self.active_channels as f64, "1 to 27");
        }
        if !(self.min_motion.is_finite() && self.min_motion >= 0.0) {
            return bad("min_motion", self.min_motion, "≥ 0");
        }
        if !(self.min_period_s.is_finite()
            && self.min_period_s > 0.0
            && self.max_period_s.is_finite()
            && self.max_period_s > self.min_period_s)
        {
            return bad(
                "max_period_s",
                self.max_period_s,
                "above min_period_s > 0, both finite",
            );
        }
        for (field, v) in [
            ("quiet_fraction", self.quiet_fraction),
            ("departure_threshold", self.departure_threshold),
            ("peak_threshold", self.peak_threshold),
            ("split_dip", self.split_dip),
            ("hold_tolerance", self.hold_tolerance),
            ("min_duration_ratio", self.min_duration_ratio),
            ("min_amplitude_ratio", self.min_amplitude_ratio),
            ("dtw_band", self.dtw_band),
            ("approach_pause", self.approach_pause),
        ] {
            if !fraction(v) {
                return bad(field, v, "strictly between 0 and 1");
            }
        }
        if self.peak_threshold <= self.departure_threshold {
            return bad(
                "peak_threshold",
                self.peak_threshold,
                "above departure_threshold",
            );
        }
        if !(self.approach_scaling.is_finite() && (-1.0..=1.0).contains(&self.approach_scaling)) {
            return bad("approach_scaling", self.approach_scaling, "in [-1, 1]");
        }
        if !(self.lead_contrast.is_finite() && self.lead_contrast > 0.0) {
            return bad("lead_contrast", self.lead_contrast, "above 0");
        }
        if !(self.min_similarity.is_finite() && (-1.0..1.0).contains(&self.min_similarity)) {
            return bad("min_similarity", self.min_similarity, "in [-1, 1)");
        }
        for (field, v) in [
            ("hold_min_s", self.hold_min_s),
            ("transition_max_s", self.transition_max_s),
        ] {
            if !(v.is_finite() && v > 0.0 && v < 10.0) {
                return bad(field, v, "between 0 and 10 s");
            }
        }
        if !(self.max_duration_ratio.is_finite() && self.max_duration_ratio > 1.0) {
            return bad("max_duration_ratio", self.max_duration_ratio, "above 1");
        }
        if !(self.saturated_above.is_finite() && self.saturated_above > 0.5) {
            return bad(
                "saturated_above",
                self.saturated_above,
                "above 0.5 (1 or more: off)",
            );
        }
        if self.dtw_iterations > 20 {
            return bad("dtw_iterations", self.dtw_iterations as f64, "0 to 20");
        }
        if self.min_cycles == 0 {
            return bad("min_cycles", 0.0, "at least 1");
        }
        Ok(())
    }
}

/// Why a library (or one viseme) could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[allow(missing_docs)] // fields are named for what they hold
pub enum BuildError {
    #[error("[library] {field} = {value}: expected {expected}")]
    BadParameter {
        field: &'static str,
        value: f64,
        expected: &'static str,
    },
    #[error("viseme {viseme}: no capture given for it")]
    NoTakes { viseme: VisemeId },
    #[error(
        "viseme {viseme}: {kept} usable cycle(s) of {found} found in {takes} take(s); at least \
         {needed} are needed ({reasons})"
    )]
    TooFewCycles {
        viseme: VisemeId,
        found: usize,
        kept: usize,
        needed: usize,
        takes: usize,
        reasons: String,
    },
    #[error(
        "no captures for {}: a library needs all 14 visemes",
        .missing.iter().map(|v| v.name()).collect::<Vec<_>>().join(", ")
    )]
    MissingVisemes { missing: Vec<VisemeId> },
}

/// One take of a viseme: a capture, or a time range of one.
#[derive(Debug, Clone, Copy)]
pub struct Take<'a> {
    /// How the take is named in the report (a file, with its range).
    pub name: &'a str,
    /// The capture.
    pub capture: &'a Capture,
    /// Seconds of the capture (its own timeline) to use; `None` for all of it.
    pub range_s: Option<(f64, f64)>,
}

/// A channel and a value, for reports.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChannelValue {
    /// The channel.
    pub channel: Channel,
    /// Its value.
    pub value: f64,
}

/// What happened to one take.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TakeReport {
    /// The take's name.
    pub name: String,
    /// Seconds processed.
    pub duration_s: f64,
    /// The period found by autocorrelation, s (`None`: no periodicity found).
    pub period_s: Option<f64>,
    /// Seconds inside held tracking gaps.
    pub gap_s: f64,
    /// Where its rest pose came from: `neutral capture` or `quiet stretches`.
    pub rest_from: String,
    /// The activity's noise floor at rest (see the module documentation, step 6).
    pub noise_floor: f64,
    /// The low-pass cut-off it was filtered with, Hz (step 2).
    pub lowpass_hz: f64,
    /// Cycles found in it.
    pub cycles_found: usize,
    /// True when the take has no motion (left out).
    pub still: bool,
}

/// One cycle found in a take.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleReport {
    /// Index of its take in [`VisemeBuild::takes`].
    pub take: usize,
    /// Start, take seconds.
    pub start_s: f64,
    /// End, take seconds.
    pub end_s: f64,
    /// Peak activity (distance from rest over the active channels).
    pub peak_activity: f64,
    /// Correlation with the fused mean after alignment (for cycles that got that far).
    pub similarity: Option<f64>,
    /// Whether it went into the mean.
    pub kept: bool,
    /// Why not, when it did not.
    pub rejected_because: Option<String>,
}

impl CycleReport {
    /// Duration, s.
    pub fn duration_s(&self) -> f64 {
        self.end_s - self.start_s
    }
}

/// The build of one viseme: the fused cycle and how it was made.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VisemeBuild {
    /// Which viseme.
    pub viseme: VisemeId,
    /// The fused, normalised cycle (`frames` poses).
    #[serde(skip)]
    pub frames: Vec<Pose>,
    /// The kept cycles after alignment, normalised to `frames` poses like the mean (for
    /// plots).
    #[serde(skip)]
    pub aligned_cycles: Vec<Vec<Pose>>,
    /// The active channels, most active first.
    pub active_channels: Vec<Channel>,
    /// The rest pose used (median over the takes).
    pub rest: Vec<ChannelValue>,
    /// The takes.
    pub takes: Vec<TakeReport>,
    /// Every cycle found, kept or not.
    pub cycles: Vec<CycleReport>,
    /// Cycles kept.
    pub kept: usize,
    /// Per-channel RMS of the aligned kept cycles around the mean, every channel.
    pub spread: Vec<ChannelValue>,
    /// True when no take moves: the viseme is the rest pose held.
    pub no_motion: bool,
    /// Findings for the user.
    pub warnings: Vec<String>,
}

/// A whole library's build: the 14 visemes in [`VisemeId::ALL`] order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LibraryBuild {
    /// The configuration used.
    pub config: BuildConfig,
    /// Whether the rest pose came from a neutral capture.
    pub neutral: bool,
    /// One build per viseme.
    pub visemes: Vec<VisemeBuild>,
}

impl LibraryBuild {
    /// The built cycles, ready for [`super::VisemeLibrary::from_frames`].
    pub fn frames(&self) -> [Vec<Pose>; VISEME_COUNT] {
        std::array::from_fn(|i| {
            self.visemes
                .get(i)
                .map(|v| v.frames.clone())
                .unwrap_or_default()
        })
    }

    /// Every warning, prefixed by nothing (each names its viseme).
    pub fn warnings(&self) -> impl Iterator<Item = &str> {
        self.visemes
            .iter()
            .flat_map(|v| v.warnings.iter().map(String::as_str))
    }
}

/// The rest pose from captures of the neutral face: the per-channel median of every tracked
/// frame. `None` when they hold no tracked frame.
pub fn neutral_rest(captures: &[&Capture], config: &BuildConfig) -> Option<Pose> {
    let mut frames = Vec::new();
    for capture in captures {
        let t = capture.resample(config.sample_rate_hz);
        let mask = capture.gap_mask(config.sample_rate_hz);
        frames.extend(
            t.frames
                .iter()
                .zip(mask.iter().chain(std::iter::repeat(&false)))
                .filter(|(_, m)| !**m)
                .map(|(p, _)| *p),
        );
    }
    if frames.is_empty() {
        None
    } else {
        Some(median_pose(&frames))
    }
}

/// Builds all 14 visemes. `inputs` holds each viseme's takes (a viseme may appear once);
/// `neutral` the rest pose from a neutral capture, if any.
pub fn build_library(
    inputs: &[(VisemeId, Vec<Take<'_>>)],
    neutral: Option<Pose>,
    config: &BuildConfig,
) -> Result<LibraryBuild, BuildError> {
    config.validate()?;
    let missing: Vec<VisemeId> = VisemeId::ALL
        .into_iter()
        .filter(|id| !inputs.iter().any(|(v, t)| v == id && !t.is_empty()))
        .collect();
    if !missing.is_empty() {
        return Err(BuildError::MissingVisemes { missing });
    }
    let mut visemes = Vec::with_capacity(VISEME_COUNT);
    for id in VisemeId::ALL {
        let takes: Vec<Take<'_>> = inputs
            .iter()
            .filter(|(v, _)| *v == id)
            .flat_map(|(_, t)| t.iter().copied())
            .collect();
        visemes.push(build_viseme(id, &takes, neutral, config)?);
    }
    Ok(LibraryBuild {
        config: config.clone(),
        neutral: neutral.is_some(),
        visemes,
    })
}

/// One take, resampled and filtered, column-major.
struct Signal {
    /// `filtered[c][i]`: channel `c` at frame `i` (after filtering); every column as long as
    /// `mask`.
    filtered: [Vec<f64>; CHANNEL_COUNT],
    /// Frames inside held gaps.
    mask: Vec<bool>,
    /// Seconds of frame 0 on the take's capture timeline.
    offset_s: f64,
    /// The low-pass cut-off used, Hz (step 2).
    cutoff_hz: f64,
}

impl Signal {
    fn len(&self) -> usize {
        self.mask.len()
    }

    /// Every frame of channel `c`.
    fn column(&self, c: Channel) -> &[f64] {
        &self.filtered[c.index()]
    }

    /// Channel `c` at frame `i`. Callers index frames below [`Signal::len`] only (every column
    /// has that length); a frame past the end is a bug, caught in debug builds, and reads 0.
    fn value(&self, c: Channel, i: usize) -> f64 {
        debug_assert!(i < self.len(), "frame {i} of a {}-frame take", self.len());
        self.column(c).get(i).copied().unwrap_or(0.0)
    }

    fn pose(&self, i: usize) -> Pose {
        Pose(Channel::ALL.map(|c| self.value(c, i)))
    }
}

fn signal(take: &Take<'_>, config: &BuildConfig) -> Signal {
    let rate = config.sample_rate_hz;
    let trajectory = take.capture.resample(rate);
    let mut mask = take.capture.gap_mask(rate);
    mask.resize(trajectory.frames.len(), false);
    let (lo, hi) = match take.range_s {
        Some((a, b)) => {
            let lo = ((a * rate).ceil().max(0.0) as usize).min(trajectory.frames.len());
            let hi = (((b * rate).floor().max(0.0) as usize) + 1).min(trajectory.frames.len());
            (lo, hi.max(lo))
        }
        None => (0, trajectory.frames.len()),
    };
    let frames = trajectory.frames.get(lo..hi).unwrap_or_default();
    let mask = mask.get(lo..hi).map(<[bool]>::to_vec).unwrap_or_default();
    // A capture holds nothing above its own Nyquist frequency (half its frame rate): the
    // cut-off stays below `lowpass_nyquist` × it, as its resampling adds only noise there.
    let mut steps: Vec<f64> = take
        .capture
        .times_s
        .windows(2)
        .filter_map(|w| match w {
            [a, b] if b > a => Some(b - a),
            _ => None,
        })
        .collect();
    steps.sort_by(f64::total_cmp);
    let native_hz = steps
        .get(steps.len() / 2)
        .map_or(rate, |dt| (1.0 / dt).min(rate));
    let cutoff_hz = config
        .lowpass_hz
        .min(config.lowpass_nyquist * native_hz / 2.0);
    let filtered = Channel::ALL.map(|c| {
        let column: Vec<f64> = frames.iter().map(|p| p.get(c)).collect();
        lowpass(&column, cutoff_hz, rate)
    });
    Signal {
        filtered,
        mask,
        offset_s: lo as f64 / rate,
        cutoff_hz,
    }
}

/// Zero-phase second-order Butterworth low-pass (forwards and backwards, ends reflected).
pub fn lowpass(x: &[f64], cutoff_hz: f64, rate_hz: f64) -> Vec<f64> {
    let n = x.len();
    let (Some(&first), Some(&last)) = (x.first(), x.last()) else {
        return Vec::new();
    };
    if n < 3 || cutoff_hz <= 0.0 || cutoff_hz >= 0.45 * rate_hz {
        return x.to_vec();
    }
    let k = (std::f64::consts::PI * cutoff_hz / rate_hz).tan();
    let sqrt2 = std::f64::consts::SQRT_2;
    let norm = 1.0 / (1.0 + sqrt2 * k + k * k);
    let b0 = k * k * norm;
    let b1 = 2.0 * b0;
    let b2 = b0;
    let a1 = 2.0 * (k * k - 1.0) * norm;
    let a2 = (1.0 - sqrt2 * k + k * k) * norm;
    let pad = ((3.0 * rate_hz / cutoff_hz).ceil() as usize).min(n - 1);
    // Odd reflection about the end values keeps the slope at the ends: x[pad] … x[1] before,
    // x[n − 2] … x[n − 1 − pad] after (pad ≤ n − 1).
    let mut ext = Vec::with_capacity(n + 2 * pad);
    ext.extend(x.iter().skip(1).take(pad).rev().map(|v| 2.0 * first - v));
    ext.extend_from_slice(x);
    ext.extend(x.iter().rev().skip(1).take(pad).map(|v| 2.0 * last - v));
    let run = |v: &mut Vec<f64>| {
        let Some(&x0) = v.first() else { return };
        let (mut z1, mut z2) = ((1.0 - b0) * x0, (b2 - a2) * x0);
        for s in v.iter_mut() {
            let xi = *s;
            let y = b0 * xi + z1;
            z1 = b1 * xi - a1 * y + z2;
            z2 = b2 * xi - a2 * y;
            *s = y;
        }
    };
    run(&mut ext);
    ext.reverse();
    run(&mut ext);
    ext.reverse();
    ext.get(pad..pad + n)
        .map(<[f64]>::to_vec)
        .unwrap_or_default()
}

/// The `q`-quantile of the finite `values`, linearly interpolated; 0 when there are none (an
/// empty series has no spread and no level: every caller reads 0 as "nothing there").
fn percentile(values: &[f64], q: f64) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let pos = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let i = pos.floor() as usize;
    let frac = pos - i as f64;
    match (v.get(i), v.get(i + 1)) {
        (Some(a), Some(b)) => a + frac * (b - a),
        (Some(a), None) => *a,
        _ => 0.0,
    }
}

/// The per-channel median of `poses` (all zero for none).
fn median_pose(poses: &[Pose]) -> Pose {
    let mut out = Pose::ZERO;
    let mut column = Vec::with_capacity(poses.len());
    for c in Channel::ALL {
        column.clear();
        column.extend(poses.iter().map(|p| p.get(c)));
        out.set(c, percentile(&column, 0.5));
    }
    out
}

/// Robust range (2nd to 98th percentile) of every channel over the unmasked frames.
fn robust_ranges(s: &Signal) -> [f64; CHANNEL_COUNT] {
    let mut out = [0.0; CHANNEL_COUNT];
    for (o, col) in out.iter_mut().zip(&s.filtered) {
        let v: Vec<f64> = col
            .iter()
            .zip(&s.mask)
            .filter(|(_, m)| !**m)
            .map(|(v, _)| *v)
            .collect();
        *o = percentile(&v, 0.98) - percentile(&v, 0.02);
    }
    out
}

/// Speed over the `active` channels, units per second, central differences.
fn speed(s: &Signal, active: &[Channel], rate: f64) -> Vec<f64> {
    let n = s.len();
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n.saturating_sub(1)));
            let dt = (b - a).max(1) as f64 / rate;
            active
                .iter()
                .map(|&c| {
                    let d = (s.value(c, b) - s.value(c, a)) / dt;
                    d * d
                })
                .sum::<f64>()
                .sqrt()
        })
        .collect()
}

/// The speed below which a frame is quiet: `quiet_fraction` × the take's 95th-percentile speed,
/// or the speed of its slowest fifth of frames when that is higher (tremor can keep every
/// frame above the fraction, rest and holds alike).
fn quiet_speed(sp: &[f64], config: &BuildConfig) -> f64 {
    (config.quiet_fraction * percentile(sp, 0.95)).max(percentile(sp, 0.2))
}

/// Rest from the quiet stretches (module documentation, step 4). `None` without quiet frames.
fn quiet_rest(s: &Signal, active: &[Channel], config: &BuildConfig) -> Option<Pose> {
    let sp = speed(s, active, config.sample_rate_hz);
    let threshold = quiet_speed(&sp, config);
    let quiet: Vec<usize> = s
        .mask
        .iter()
        .zip(&sp)
        .enumerate()
        .filter(|(_, (lost, v))| !**lost && **v <= threshold)
        .map(|(i, _)| i)
        .collect();
    if quiet.is_empty() {
        return None;
    }
    let activation = |i: usize| -> f64 { active.iter().map(|&c| s.value(c, i)).sum() };
    let sums: Vec<f64> = quiet.iter().map(|&i| activation(i)).collect();
    let cut = percentile(&sums, 0.25);
    let poses: Vec<Pose> = quiet
        .iter()
        .zip(&sums)
        .filter(|(_, v)| **v <= cut + 1e-12)
        .map(|(&i, _)| s.pose(i))
        .collect();
    Some(median_pose(&poses))
}

/// The distance from `rest` over the `active` channels, per frame.
fn activity(s: &Signal, active: &[Channel], rest: &Pose) -> Vec<f64> {
    (0..s.len())
        .map(|i| {
            active
                .iter()
                .map(|&c| {
                    let d = s.value(c, i) - rest.get(c);
                    d * d
                })
                .sum::<f64>()
                .sqrt()
        })
        .collect()
}

/// The activity's noise floor at rest: 2.5 × the median activity of the frames below the
/// departure threshold (mostly the rest between cycles: tracking noise, tremor and the rest
/// estimate's error).
fn noise_floor(a: &[f64], config: &BuildConfig) -> f64 {
    let dep = config.departure_threshold * percentile(a, 0.99);
    let below: Vec<f64> = a.iter().copied().filter(|v| *v <= dep).collect();
    2.5 * percentile(&below, 0.5)
}

/// The period by autocorrelation, in frames (module documentation, step 5).
fn period_frames(a: &[f64], config: &BuildConfig) -> Option<usize> {
    let rate = config.sample_rate_hz;
    let n = a.len();
    let lo = ((config.min_period_s * rate).round() as usize).max(2);
    let hi = ((config.max_period_s * rate).round() as usize).min(n / 2);
    if hi <= lo + 2 {
        return None;
    }
    let mean = a.iter().sum::<f64>() / n as f64;
    let x: Vec<f64> = a.iter().map(|v| v - mean).collect();
    let energy: f64 = x.iter().map(|v| v * v).sum();
    if energy <= 0.0 {
        return None;
    }
    let r: Vec<f64> = (0..=hi + 1)
        .map(|lag| {
            let s: f64 = x.iter().zip(x.iter().skip(lag)).map(|(p, q)| p * q).sum();
            s / energy
        })
        .collect();
    let peaks: Vec<(usize, f64)> = (lo..=hi)
        .filter_map(|lag| match (r.get(lag - 1), r.get(lag), r.get(lag + 1)) {
            (Some(p), Some(v), Some(q)) if v > p && v >= q && *v > 0.1 => Some((lag, *v)),
            _ => None,
        })
        .collect();
    let best = peaks.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    peaks.iter().find(|p| p.1 >= 0.9 * best).map(|p| p.0)
}

/// A candidate cycle: frames `[start, end]` of its take, with its peak activity.
#[derive(Debug, Clone, Copy)]
struct Segment {
    start: usize,
    end: usize,
    peak: f64,
}

/// Segmentation at peaks (module documentation, step 6).
fn segments(
    a: &[f64],
    floor: f64,
    period: Option<usize>,
    config: &BuildConfig,
) -> (Vec<Segment>, f64) {
    let n = a.len();
    let top = percentile(a, 0.99);
    if top <= 0.0 || n < 3 {
        return (Vec::new(), top);
    }
    let dep = config.departure_threshold * top;
    let noise = floor.min(dep);
    let min_sep = period.map_or(
        (config.min_period_s * config.sample_rate_hz).round() as usize,
        |p| p / 2,
    );
    // Every frame read below is in `0..n` (runs, their neighbours guarded by `s`/`e`, and
    // extensions bounded by `lo` and `ceil`).
    let at = |i: usize| {
        debug_assert!(i < n, "frame {i} of {n}");
        a.get(i).copied().unwrap_or(0.0)
    };
    // Excursions above the departure threshold; a dip below it shorter than the shortest
    // hold does not end one (noise on a small articulation).
    let bridge = ((config.hold_min_s * config.sample_rate_hz).round() as usize).max(1);
    let mut runs: Vec<(usize, usize)> = Vec::new();
    let mut i = 0;
    while i < n {
        if at(i) > dep {
            let s = i;
            while i < n && at(i) > dep {
                i += 1;
            }
            match runs.last_mut() {
                Some(last) if s - last.1 <= bridge => last.1 = i - 1,
                _ => runs.push((s, i - 1)),
            }
        } else {
            i += 1;
        }
    }
    let mut out: Vec<Segment> = Vec::new();
    for (s, e) in runs {
        // Peaks of the run, greedily by height, at least `min_sep` apart.
        let mut maxima: Vec<usize> = (s..=e)
            .filter(|&i| {
                let v = at(i);
                (i == s || at(i - 1) < v) && (i == e || at(i + 1) <= v)
            })
            .filter(|&i| at(i) >= config.peak_threshold * top)
            .collect();
        if maxima.is_empty() {
            // Never reaches the peak threshold: a twitch or noise, not a cycle.
            continue;
        }
        maxima.sort_by(|x, y| at(*y).total_cmp(&at(*x)).then(x.cmp(y)));
        let mut chosen: Vec<usize> = Vec::new();
        for m in maxima {
            if chosen.iter().all(|c| c.abs_diff(m) >= min_sep.max(1)) {
                chosen.push(m);
            }
        }
        chosen.sort_unstable();
        // Split where the activity between two chosen peaks dips deep enough.
        let mut cuts = Vec::new();
        for (&p, &q) in chosen.iter().zip(chosen.iter().skip(1)) {
            let (imin, vmin) = (p..=q)
                .map(|i| (i, at(i)))
                .fold((p, f64::INFINITY), |b, x| if x.1 < b.1 { x } else { b });
            if vmin < config.split_dip * at(p).min(at(q)) {
                cuts.push(imin);
            }
        }
        let mut start = s;
        for cut in cuts.into_iter().chain(std::iter::once(e + 1)) {
            let end = cut.saturating_sub(1).max(start);
            let end = if cut == e + 1 { e } else { end };
            let peak = (start..=end).map(at).fold(0.0, f64::max);
            out.push(Segment { start, end, peak });
            start = cut;
        }
    }
    // Extend each to the rest level: down to the local minimum on either side, never past a
    // neighbour.
    let mut extended = out.clone();
    for (k, seg) in extended.iter_mut().enumerate() {
        let lo = if k == 0 {
            0
        } else {
            out.get(k - 1).map_or(0, |p| p.end + 1)
        };
        let ceil = out.get(k + 1).map_or(n - 1, |q| q.start.saturating_sub(1));
        // Through a lead or tail posture that stands out from the rest's noise, then down to
        // the local minimum.
        while seg.start > lo && at(seg.start - 1) > noise {
            seg.start -= 1;
        }
        while seg.start > lo && at(seg.start - 1) < at(seg.start) {
            seg.start -= 1;
        }
        while seg.end < ceil && at(seg.end + 1) > noise {
            seg.end += 1;
        }
        while seg.end < ceil && at(seg.end + 1) < at(seg.end) {
            seg.end += 1;
        }
    }
    (extended, top)
}

/// Trims transitions into and out of holds (module documentation, step 7).
fn trim_to_articulation(
    s: &Signal,
    active: &[Channel],
    seg: Segment,
    a: &[f64],
    noise: f64,
    config: &BuildConfig,
) -> Segment {
    let rate = config.sample_rate_hz;
    let hold = ((config.hold_min_s * rate).round() as usize).max(2);
    let transition = (config.transition_max_s * rate).round() as usize;
    // Ranges of the active channels over the segment: the scale of holds and of motion.
    let channel_range = |c: Channel| -> f64 {
        let col = s.column(c).get(seg.start..=seg.end).unwrap_or_default();
        let (lo, hi) = col
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(*v), h.max(*v))
            });
        if hi >= lo { hi - lo } else { 0.0 }
    };
    let scale = active.iter().map(|&c| channel_range(c)).fold(0.0, f64::max);
    let tol = config.hold_tolerance * scale;
    let level = 0.3 * seg.peak;
    // Frames read are inside the segment, which lies in the take.
    let at = |i: usize| {
        debug_assert!(i < a.len(), "frame {i} of {}", a.len());
        a.get(i).copied().unwrap_or(0.0)
    };
    // The flat stretch starting at `j` going forwards (or ending at `j` going backwards):
    // its far end, with every active channel within `tol`.
    let flat_extent = |j: usize, forwards: bool, limit: usize| -> usize {
        let mut lo = [f64::INFINITY; CHANNEL_COUNT];
        let mut hi = [f64::NEG_INFINITY; CHANNEL_COUNT];
        let mut k = j;
        loop {
            let mut ok = true;
            for &c in active {
                let v = s.value(c, k);
                if let (Some(l), Some(h)) = (lo.get_mut(c.index()), hi.get_mut(c.index())) {
                    *l = l.min(v);
                    *h = h.max(v);
                    if *h - *l > tol {
                        ok = false;
                    }
                }
            }
            if !ok {
                return if forwards { k.saturating_sub(1) } else { k + 1 };
            }
            if k == limit {
                return k;
            }
            k = if forwards { k + 1 } else { k - 1 };
        }
    };
    let mut out = seg;
    // End: the latest frame within `transition` of the end that closes a hold.
    let mut j = seg.end;
    while j > seg.start && seg.end - j <= transition {
        if at(j) >= level {
            let first = flat_extent(j, false, seg.start);
            if j + 1 - first >= hold && first > seg.start {
                out.end = j;
                break;
            }
        }
        j -= 1;
    }
    // The return to rest is the fall that ends the excursion: the cycle goes on to where it
    // starts (the target may still move after the hold, as the published V12_U's does).
    if out.end != seg.end {
        let mut k = seg.end;
        while k > out.end && at(k - 1) > at(k) {
            k -= 1;
        }
        out.end = k;
    }
    // Start: the earliest frame within `transition` of the start that opens a hold followed
    // by more motion before the end (a lead hold; a rise into the final hold is articulation).
    // Only a cycle that ends on a held target (not back at rest) is read this way: one that
    // returns to rest by itself is a whole articulation, rises and all.
    let mut j = seg.start;
    while out.end != seg.end && j < out.end && j - seg.start <= transition {
        // A lead hold only needs to be told apart from rest.
        if at(j) > noise {
            let last = flat_extent(j, true, out.end);
            // A lead hold is followed by real motion, not a creep within a few tolerances.
            let moves_after = active.iter().any(|&c| {
                let at_hold = s.value(c, last);
                s.column(c)
                    .get(last..=out.end)
                    .unwrap_or_default()
                    .iter()
                    .any(|v| (v - at_hold).abs() > 0.25 * scale)
            });
            if last + 1 - j >= hold && last + hold < out.end && moves_after {
                out.start = j;
                break;
            }
        }
        j += 1;
    }
    out
}

/// Step 6b: where the cycle of the excursion `seg` starts, `lo` the first frame after the
/// previous excursion (module documentation). `held_end`: the cycle ends on a held target.
#[allow(clippy::too_many_arguments)]
fn cycle_start(
    s: &Signal,
    active: &[Channel],
    a: &[f64],
    seg: Segment,
    lo: usize,
    rest: &Pose,
    noise: f64,
    top: f64,
    ends: ReadEnds,
    config: &BuildConfig,
) -> Start {
    let ReadEnds {
        held_end,
        lead_hold,
    } = ends;
    let rate = config.sample_rate_hz;
    let at = |i: usize| a.get(i).copied().unwrap_or(0.0);
    let dep = config.departure_threshold * top;
    // The rise: its first frame above the departure threshold, back down to its foot.
    let lo = lo.min(seg.start);
    let mut rise = (seg.start..=seg.end)
        .find(|&i| at(i) > dep)
        .unwrap_or(seg.start);
    while rise > lo && at(rise - 1) < at(rise) && at(rise) > noise {
        rise -= 1;
    }
    let hold = ((config.hold_min_s * rate).round() as usize).max(2);
    // A lead posture lasts no longer than the articulation after it, and lies after the last
    // held tracking gap (held values are not a posture).
    let mut lead_lo = lo.max(rise.saturating_sub(seg.end.saturating_sub(rise)));
    if let Some(g) = (lead_lo..=rise)
        .rev()
        .find(|&i| s.mask.get(i).copied().unwrap_or(false))
    {
        lead_lo = g + 1;
    }
    if let Some(lead) = lead_posture(s, active, lead_lo, rise, hold, rest, noise, config) {
        let plain = match config.ends {
            Ends::Articulation => lead.reached,
            Ends::Rest => lead.left_rest,
        };
        return Start {
            plain,
            approach: None,
        };
    }
    // The zero-phase low-pass spreads a movement's onset earlier by about a quarter period of
    // its cut-off. A cycle that ends on a held target leaves rest at once (a jump or a fast
    // approach to its first pose), so its foot at rest lies that much before its first frame;
    // one that returns to rest by itself eases out of rest, and its foot at the noise floor is
    // already past its start.
    let spread = if config.ends == Ends::Articulation && held_end && at(rise) <= noise {
        onset_spread(config, s.cutoff_hz)
    } else {
        0
    };
    let plain = Start {
        plain: (rise + spread).min(seg.end),
        approach: None,
    };
    if config.ends == Ends::Rest || !held_end {
        return plain;
    }
    // An approach moves every active channel from rest straight to where the cycle starts.
    let tol = config.hold_tolerance * top;
    let straight = |to: usize| {
        active.iter().all(|&c| {
            let (v0, v1) = (s.value(c, rise), s.value(c, to));
            let (lo, hi) = (v0.min(v1) - tol, v0.max(v1) + tol);
            (rise..=to).all(|i| (lo..=hi).contains(&s.value(c, i)))
        })
    };
    let velocity = |i: usize| -> Vec<f64> {
        active
            .iter()
            .map(|&c| {
                s.value(c, (i + 1).min(s.len().saturating_sub(1))) - s.value(c, i.saturating_sub(1))
            })
            .collect()
    };
    let speed = |i: usize| velocity(i).iter().map(|v| v * v).sum::<f64>().sqrt();
    // The first slowing of the move from rest before `to`, if it slows to a pause (below
    // `approach_pause` × its peak, away from rest).
    let first_pause = |to: usize| -> Option<usize> {
        let mut peak = 0.0f64;
        for m in rise + 1..to {
            let (before, here, after) = (speed(m - 1), speed(m), speed(m + 1));
            peak = peak.max(before);
            if here <= before && here < after {
                return (here < config.approach_pause * peak && at(m) > 2.0 * noise).then_some(m);
            }
        }
        None
    };
    // An approach into a hold is one movement: one that pauses on its way has ended before.
    if let Some(start) = lead_hold.filter(|&h| h > rise && straight(h) && first_pause(h).is_none())
    {
        return Start {
            approach: Some(start),
            ..plain
        };
    }
    // No lead posture: a fast move from rest whose first slowing is a pause (its speed falls
    // below `approach_pause` × its peak, the motion going on the same way after) within
    // `transition_max_s` is the approach.
    let transition = (config.transition_max_s * rate).round() as usize;
    let last = (rise + transition).min(seg.end.saturating_sub(2));
    // Only the first slowing is read: an approach is one movement, so a pause after the speed
    // has risen again ends a movement of the articulation's own.
    if let Some(m) = first_pause(last) {
        // A pause, not the articulation turning back (its peak): no channel goes back the way
        // it came within `hold` frames.
        let turns_back = active.iter().any(|&c| {
            let (v0, vm) = (s.value(c, rise), s.value(c, m));
            let way = (vm - v0).signum();
            (m + 1..=(m + hold).min(seg.end)).any(|i| (s.value(c, i) - vm) * way < -tol)
        });
        if !turns_back && straight(m) {
            return Start {
                approach: Some(m),
                ..plain
            };
        }
    }
    // Nor a pause: an approach runs on a straight line from rest (every channel in step), so
    // where the path bends off its line (by 0.3 × the noise floor), within
    // `transition_max_s`, the articulation begins.
    let bend = bend_after(s, active, rise, last, 0.3 * noise);
    match bend {
        Some(m) if at(m) > 2.0 * noise && straight(m) => Start {
            approach: Some(m),
            ..plain
        },
        _ => plain,
    }
}

/// How much earlier, in frames, the low-pass makes a movement's onset appear: a quarter
/// period of its cut-off `cutoff_hz` (`1 / (4 · cutoff_hz)`; 21 ms at 12 Hz, 13 ms at 20 Hz),
/// none without the filter.
fn onset_spread(config: &BuildConfig, cutoff_hz: f64) -> usize {
    if cutoff_hz > 0.0 {
        (config.sample_rate_hz / (4.0 * cutoff_hz)).round() as usize
    } else {
        0
    }
}

/// The last frame `m` in `from + 2..last` up to which the path of the `active` channels from
/// `from` stays within `tol` of the straight line from `from` to `m`, when the path bends off
/// before `last`; `None` when it runs straight to `last` (or bends at once).
fn bend_after(s: &Signal, active: &[Channel], from: usize, last: usize, tol: f64) -> Option<usize> {
    let point = |i: usize| -> Vec<f64> { active.iter().map(|&c| s.value(c, i)).collect() };
    let p0 = point(from);
    let off_line = |m: usize| -> bool {
        let pm = point(m);
        let d: Vec<f64> = pm.iter().zip(&p0).map(|(a, b)| a - b).collect();
        let len2: f64 = d.iter().map(|v| v * v).sum();
        if len2 <= 0.0 {
            return false;
        }
        (from + 1..m).any(|i| {
            let x: Vec<f64> = point(i).iter().zip(&p0).map(|(a, b)| a - b).collect();
            let t = (x.iter().zip(&d).map(|(a, b)| a * b).sum::<f64>() / len2).clamp(0.0, 1.0);
            let e2: f64 = x.iter().zip(&d).map(|(a, b)| (a - t * b).powi(2)).sum();
            e2 > tol * tol
        })
    };
    let mut straight_to = None;
    for m in from + 2..last {
        if off_line(m) {
            return straight_to;
        }
        straight_to = Some(m);
    }
    None
}

/// How step 7 read a cycle's ends: whether it ends on a held target, and where the hold
/// after its approach from rest starts, if it found one.
#[derive(Clone, Copy)]
struct ReadEnds {
    held_end: bool,
    lead_hold: Option<usize>,
}

/// Where a cycle may start (step 7): at `plain`, or, when the move from rest before it is an
/// approach, where that approach ends.
#[derive(Clone, Copy)]
struct Start {
    plain: usize,
    approach: Option<usize>,
}

/// A cycle found in a take: its frames (starting at [`Start::plain`]) and where its approach
/// from rest ends, if it has one.
#[derive(Clone, Copy)]
struct Candidate {
    seg: Segment,
    approach: Option<usize>,
}

/// Step 7, over every take of a viseme: whether the moves read as approaches from rest are
/// left out. A speaker's approach takes its own time, while what belongs to the articulation
/// lasts in proportion to it; so when those moves' durations correlate with the durations of
/// their cycles (Pearson r ≥ `approach_scaling`, over 8 or more), they are part of the cycle
/// and kept.
fn approaches_are_apart<'a>(
    cycles: impl Iterator<Item = &'a Candidate>,
    config: &BuildConfig,
) -> bool {
    let (moves, rests): (Vec<f64>, Vec<f64>) = cycles
        .filter_map(|c| {
            let m = c.approach?;
            Some(((m - c.seg.start) as f64, (c.seg.end - c.seg.start) as f64))
        })
        .unzip();
    if moves.len() < 8 {
        return true;
    }
    crate::metrics::pearson(&moves, &rests).is_none_or(|r| r < config.approach_scaling)
}

/// Step 7 over every take of a viseme, the moves read as approaches from rest: the
/// least-squares slope of their durations on the durations of the rest of their cycles
/// (from the move's end to the cycle's end), at least 0. An approach takes its own time
/// (slope 0: the cycle starts where it ends); a move that belongs to the articulation lasts
/// in proportion to it (slope τ / (1 − τ) when it is the first τ of the cycle: the cycle
/// starts that much of the rest before the move's end). `None` with fewer than 5 moves or
/// no spread in the durations.
fn approach_slope<'a>(cycles: impl Iterator<Item = &'a Candidate>) -> Option<f64> {
    let (moves, rests): (Vec<f64>, Vec<f64>) = cycles
        .filter_map(|c| {
            let m = c.approach?;
            Some((
                m.saturating_sub(c.seg.start) as f64,
                c.seg.end.saturating_sub(m) as f64,
            ))
        })
        .unzip();
    if moves.len() < 5 {
        return None;
    }
    let n = moves.len() as f64;
    let (mx, my) = (rests.iter().sum::<f64>() / n, moves.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (x, y) in rests.iter().zip(&moves) {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx) * (x - mx);
    }
    (sxx > 0.0).then(|| (sxy / sxx).max(0.0))
}

/// The report and poses of the cycle `seg` of take number `ti` (signal `s`); a cycle touching
/// a held tracking gap is rejected.
fn cycle_of(ti: usize, s: &Signal, seg: Segment, rate: f64) -> (CycleReport, Vec<Pose>) {
    let poses: Vec<Pose> = (seg.start..=seg.end).map(|i| s.pose(i)).collect();
    let lost = s
        .mask
        .iter()
        .take(seg.end + 1)
        .skip(seg.start)
        .filter(|m| **m)
        .count();
    let cycle = CycleReport {
        take: ti,
        start_s: s.offset_s + seg.start as f64 / rate,
        end_s: s.offset_s + seg.end as f64 / rate,
        peak_activity: seg.peak,
        similarity: None,
        kept: lost == 0,
        rejected_because: (lost > 0).then(|| {
            format!(
                "tracking lost for {:.2} s inside the cycle",
                lost as f64 / rate
            )
        }),
    };
    (cycle, poses)
}

/// A posture held before the rise, away from the rest before it (see [`lead_posture`]).
struct Lead {
    /// The first frame off the rest before it.
    left_rest: usize,
    /// The first frame at the lead posture.
    reached: usize,
}

/// The best single change of level over `lo..=rise` (least squares over the `active`
/// channels), when the later level is a held posture (`hold` frames or more) that stands out:
/// its distance from the earlier level at least `lead_contrast` × the frames' RMS deviation
/// from their own level, the earlier level at rest (within the noise floor of `rest`), the
/// later one further from it.
#[allow(clippy::too_many_arguments)]
fn lead_posture(
    s: &Signal,
    active: &[Channel],
    lo: usize,
    rise: usize,
    hold: usize,
    rest: &Pose,
    noise: f64,
    config: &BuildConfig,
) -> Option<Lead> {
    const REST_MIN: usize = 3;
    let n = (rise + 1).checked_sub(lo)?;
    if n < REST_MIN + hold {
        return None;
    }
    // Prefix sums of each active channel and of its square over lo..=rise.
    let k = active.len();
    let mut sum = vec![0.0; (n + 1) * k];
    let mut sq = vec![0.0; n + 1];
    for i in 0..n {
        let mut q = 0.0;
        for (j, &c) in active.iter().enumerate() {
            let v = s.value(c, lo + i);
            let prev = sum.get(i * k + j).copied().unwrap_or(0.0);
            if let Some(x) = sum.get_mut((i + 1) * k + j) {
                *x = prev + v;
            }
            q += v * v;
        }
        let prev = sq.get(i).copied().unwrap_or(0.0);
        if let Some(x) = sq.get_mut(i + 1) {
            *x = prev + q;
        }
    }
    let mean = |a: usize, b: usize| -> Vec<f64> {
        (0..k)
            .map(|j| {
                let hi = sum.get(b * k + j).copied().unwrap_or(0.0);
                let lo = sum.get(a * k + j).copied().unwrap_or(0.0);
                (hi - lo) / (b - a) as f64
            })
            .collect()
    };
    let mut best: Option<(f64, usize)> = None;
    for c in REST_MIN..=n - hold {
        let (m1, m2) = (mean(0, c), mean(c, n));
        let d2: f64 = m1.iter().zip(&m2).map(|(x, y)| (x - y) * (x - y)).sum();
        let score = d2 * (c * (n - c)) as f64 / n as f64;
        if best.is_none_or(|b| score > b.0) {
            best = Some((score, c));
        }
    }
    let (_, c) = best?;
    let (m1, m2) = (mean(0, c), mean(c, n));
    let norm2 = |m: &[f64]| m.iter().map(|v| v * v).sum::<f64>();
    let total = sq.get(n).copied().unwrap_or(0.0);
    let within = (total - c as f64 * norm2(&m1) - (n - c) as f64 * norm2(&m2)).max(0.0);
    let rms = (within / n as f64).sqrt();
    let delta = m1
        .iter()
        .zip(&m2)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt();
    if delta < config.lead_contrast * rms {
        return None;
    }
    // The earlier level is the rest pose (not the end of the previous cycle), the later one
    // further from it.
    let from_rest = |m: &[f64]| -> f64 {
        active
            .iter()
            .zip(m)
            .map(|(&ch, v)| (v - rest.get(ch)).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    if from_rest(&m1) > noise || from_rest(&m2) <= from_rest(&m1) {
        return None;
    }
    let tol = (0.25 * delta).max(1.5 * rms);
    let dist = |i: usize, m: &[f64]| -> f64 {
        active
            .iter()
            .zip(m)
            .map(|(&ch, v)| (s.value(ch, i) - v).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let c = lo + c;
    let reached = (c..=rise).find(|&i| dist(i, &m2) <= tol).unwrap_or(c);
    let mut left_rest = c;
    while left_rest > lo && dist(left_rest - 1, &m1) > tol {
        left_rest -= 1;
    }
    Some(Lead { left_rest, reached })
}

/// Linear resampling of a cycle to `n` poses, uniform in τ.
fn resample_poses(poses: &[Pose], n: usize) -> Vec<Pose> {
    let m = poses.len();
    if m == 0 {
        return vec![Pose::ZERO; n];
    }
    (0..n)
        .map(|i| {
            let x = if n > 1 {
                i as f64 * (m - 1) as f64 / (n - 1) as f64
            } else {
                0.0
            };
            let k = (x.floor() as usize).min(m - 1);
            let frac = x - k as f64;
            match (poses.get(k), poses.get(k + 1)) {
                (Some(a), Some(b)) if frac > 0.0 => a.lerp(b, frac),
                (Some(a), _) => *a,
                _ => Pose::ZERO,
            }
        })
        .collect()
}

/// Squared distance of two poses over the `active` channels.
fn dist2(a: &Pose, b: &Pose, active: &[Channel]) -> f64 {
    active
        .iter()
        .map(|&c| {
            let d = a.get(c) - b.get(c);
            d * d
        })
        .sum()
}

/// DTW of `x` onto `reference` (equal lengths `l`) within a band; returns, for each reference
/// frame, the mean of the `x` frames mapped to it.
fn dtw_align(
    x: &[Pose],
    reference: &[Pose],
    active: &[Channel],
    band: usize,
    cost: &mut Vec<f64>,
) -> Vec<Pose> {
    let n = reference.len();
    let m = x.len();
    if n == 0 || m == 0 {
        return reference.to_vec();
    }
    let band = band.max(n.abs_diff(m) + 1);
    cost.clear();
    cost.resize(n * m, f64::INFINITY);
    let idx = |i: usize, j: usize| i * m + j;
    for i in 0..n {
        let jlo = i.saturating_sub(band);
        let jhi = (i + band).min(m - 1);
        for j in jlo..=jhi {
            let d = match (reference.get(i), x.get(j)) {
                (Some(r), Some(p)) => dist2(r, p, active),
                _ => 0.0,
            };
            let best = if i == 0 && j == 0 {
                0.0
            } else {
                let up = if i > 0 {
                    cost.get(idx(i - 1, j)).copied().unwrap_or(f64::INFINITY)
                } else {
                    f64::INFINITY
                };
                let left = if j > 0 {
                    cost.get(idx(i, j - 1)).copied().unwrap_or(f64::INFINITY)
                } else {
                    f64::INFINITY
                };
                let diag = if i > 0 && j > 0 {
                    cost.get(idx(i - 1, j - 1))
                        .copied()
                        .unwrap_or(f64::INFINITY)
                } else {
                    f64::INFINITY
                };
                diag.min(up).min(left)
            };
            if let Some(c) = cost.get_mut(idx(i, j)) {
                *c = d + best;
            }
        }
    }
    // Backtrack from the corner, preferring the diagonal on ties.
    let mut sums = vec![Pose::ZERO; n];
    let mut counts = vec![0usize; n];
    let (mut i, mut j) = (n - 1, m - 1);
    loop {
        if let (Some(s), Some(c), Some(p)) = (sums.get_mut(i), counts.get_mut(i), x.get(j)) {
            for (a, b) in s.0.iter_mut().zip(p.0.iter()) {
                *a += b;
            }
            *c += 1;
        }
        if i == 0 && j == 0 {
            break;
        }
        let get = |a: usize, b: usize| cost.get(idx(a, b)).copied().unwrap_or(f64::INFINITY);
        let diag = if i > 0 && j > 0 {
            get(i - 1, j - 1)
        } else {
            f64::INFINITY
        };
        let up = if i > 0 { get(i - 1, j) } else { f64::INFINITY };
        let left = if j > 0 { get(i, j - 1) } else { f64::INFINITY };
        if diag <= up && diag <= left {
            i -= 1;
            j -= 1;
        } else if up <= left {
            i -= 1;
        } else {
            j -= 1;
        }
    }
    sums.into_iter()
        .zip(counts)
        .zip(reference)
        .map(|((s, c), r)| {
            if c == 0 {
                *r
            } else {
                Pose(s.0.map(|v| v / c as f64))
            }
        })
        .collect()
}

fn mean_of(cycles: &[&Vec<Pose>], n: usize) -> Vec<Pose> {
    let mut out = vec![Pose::ZERO; n];
    if cycles.is_empty() {
        return out;
    }
    for cycle in cycles {
        for (o, p) in out.iter_mut().zip(cycle.iter()) {
            for (a, b) in o.0.iter_mut().zip(p.0.iter()) {
                *a += b;
            }
        }
    }
    let k = cycles.len() as f64;
    for o in &mut out {
        for a in &mut o.0 {
            *a /= k;
        }
    }
    out
}

/// Pearson correlation of two cycles over the active channels, each channel centred on its
/// own mean (so the shape counts, not the level). `None` when either is flat.
fn similarity(x: &[Pose], y: &[Pose], active: &[Channel]) -> Option<f64> {
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for &c in active {
        let xs: Vec<f64> = x.iter().map(|p| p.get(c)).collect();
        let ys: Vec<f64> = y.iter().map(|p| p.get(c)).collect();
        let mx = xs.iter().sum::<f64>() / xs.len().max(1) as f64;
        let my = ys.iter().sum::<f64>() / ys.len().max(1) as f64;
        for (a, b) in xs.iter().zip(&ys) {
            sxy += (a - mx) * (b - my);
            sxx += (a - mx) * (a - mx);
            syy += (b - my) * (b - my);
        }
    }
    if sxx <= 1e-12 || syy <= 1e-12 {
        None
    } else {
        Some(sxy / (sxx * syy).sqrt())
    }
}

/// Builds one viseme from its takes (module documentation). `neutral` is the rest pose from a
/// neutral capture, if any.
pub fn build_viseme(
    viseme: VisemeId,
    takes: &[Take<'_>],
    neutral: Option<Pose>,
    config: &BuildConfig,
) -> Result<VisemeBuild, BuildError> {
    config.validate()?;
    if takes.is_empty() {
        return Err(BuildError::NoTakes { viseme });
    }
    let signals: Vec<Signal> = takes.iter().map(|t| signal(t, config)).collect();
    let ranges: Vec<[f64; CHANNEL_COUNT]> = signals.iter().map(robust_ranges).collect();
    let builder = Builder {
        viseme,
        active: active_channels(&ranges, config.active_channels),
        neutral,
        rest: Pose::ZERO,
        config,
    };

    // Steps 4 to 8 take by take: rest, activity, period, cycles, tracking gaps.
    let Takes {
        reports: take_reports,
        found,
        trim,
        rests,
        mut warnings,
    } = builder.cut_takes(takes, &signals, &ranges);
    let rest = median_pose(&rests);
    let rest_values: Vec<ChannelValue> = rest
        .iter()
        .map(|(channel, value)| ChannelValue { channel, value })
        .collect();
    if take_reports.iter().all(|t| t.still) {
        warnings.push(format!(
            "viseme {viseme}: no motion in any take; built as the rest pose held (a still mouth)"
        ));
        return Ok(VisemeBuild {
            viseme,
            frames: vec![rest.clamped(); config.frames],
            aligned_cycles: Vec::new(),
            active_channels: builder.active,
            rest: rest_values,
            takes: take_reports,
            cycles: Vec::new(),
            kept: 0,
            spread: Channel::ALL
                .into_iter()
                .map(|channel| ChannelValue {
                    channel,
                    value: 0.0,
                })
                .collect(),
            no_motion: true,
            warnings,
        });
    }

    // Steps 7 (the starts) to 9: duration and amplitude outliers, alignment and fusion,
    // shape outliers.
    let builder = Builder { rest, ..builder };
    let Fused {
        cycles,
        length,
        fusion,
    } = builder.read_and_fuse(&found, &signals, trim);
    let Fusion { fused, aligned } = fusion;
    let kept_aligned: Vec<&Vec<Pose>> = cycles
        .iter()
        .zip(&aligned)
        .filter(|(c, _)| c.kept)
        .filter_map(|(_, a)| a.as_ref())
        .collect();
    let kept = cycles.iter().filter(|c| c.kept).count();
    if kept < config.min_cycles || fused.is_empty() {
        return Err(BuildError::TooFewCycles {
            viseme,
            found: cycles.len(),
            kept,
            needed: config.min_cycles,
            takes: takes.len(),
            reasons: rejection_summary(&cycles),
        });
    }

    // Step 10: the spread around the mean, duration normalisation.
    let spread = spread(&kept_aligned, &fused, length);
    let mut frames = resample_poses(&fused, config.frames);
    if config.ends == Ends::Rest {
        pin_to_rest(&mut frames, &rest);
    }
    let frames: Vec<Pose> = frames.iter().map(Pose::clamped).collect();
    let aligned_cycles = kept_aligned
        .iter()
        .map(|w| resample_poses(w, config.frames))
        .collect();
    Ok(VisemeBuild {
        viseme,
        frames,
        aligned_cycles,
        active_channels: builder.active,
        rest: rest_values,
        takes: take_reports,
        cycles,
        kept,
        spread,
        no_motion: false,
        warnings,
    })
}

/// Step 3: the `count` channels with the largest robust range pooled over the takes (mean of
/// each take's `ranges`), ties in channel order.
fn active_channels(ranges: &[[f64; CHANNEL_COUNT]], count: usize) -> Vec<Channel> {
    let mut pooled = [0.0; CHANNEL_COUNT];
    for r in ranges {
        for (p, v) in pooled.iter_mut().zip(r) {
            *p += v / ranges.len() as f64;
        }
    }
    let mut order = Channel::ALL;
    order.sort_by(|a, b| {
        pooled[b.index()]
            .total_cmp(&pooled[a.index()])
            .then(a.index().cmp(&b.index()))
    });
    order.into_iter().take(count).collect()
}

/// What every take of one viseme is read with.
struct Builder<'a> {
    viseme: VisemeId,
    /// The active channels (step 3).
    active: Vec<Channel>,
    /// The rest pose of a neutral capture, if any.
    neutral: Option<Pose>,
    /// The viseme's rest pose (the median of its takes'), once they are read.
    rest: Pose,
    config: &'a BuildConfig,
}

/// One take cut into cycles.
struct Cut {
    report: TakeReport,
    /// The take's rest pose.
    rest: Pose,
    /// The cycles found, each with the end of its approach from rest if it has one.
    cycles: Vec<Candidate>,
    /// Why the take was left out, if it was.
    warning: Option<String>,
}

/// The cycles of a viseme, fused.
struct Fused {
    cycles: Vec<CycleReport>,
    /// The length the cycles were fused at.
    length: usize,
    fusion: Fusion,
}

/// The fused cycle and, per cycle, its alignment to it (`None` for a cycle never aligned).
struct Fusion {
    fused: Vec<Pose>,
    aligned: Vec<Option<Vec<Pose>>>,
}

/// Every take of a viseme cut into cycles, in take order.
struct Takes {
    reports: Vec<TakeReport>,
    /// The cycles found, with the number of their take.
    found: Vec<(usize, Candidate)>,
    /// Whether the moves read as approaches from rest are left out, by their durations
    /// ([`approaches_are_apart`]).
    trim: bool,
    /// Each take's rest pose.
    rests: Vec<Pose>,
    warnings: Vec<String>,
}

impl Builder<'_> {
    /// [`Builder::cut_take`] for every take, gathered.
    fn cut_takes(
        &self,
        takes: &[Take<'_>],
        signals: &[Signal],
        ranges: &[[f64; CHANNEL_COUNT]],
    ) -> Takes {
        let mut out = Takes {
            reports: Vec::new(),
            found: Vec::new(),
            trim: true,
            rests: Vec::new(),
            warnings: Vec::new(),
        };
        for (ti, ((take, s), range)) in takes.iter().zip(signals).zip(ranges).enumerate() {
            let cut = self.cut_take(take, s, range);
            out.warnings.extend(cut.warning);
            out.rests.push(cut.rest);
            out.found.extend(cut.cycles.into_iter().map(|c| (ti, c)));
            out.reports.push(cut.report);
        }
        out.trim = approaches_are_apart(out.found.iter().map(|(_, c)| c), self.config);
        out
    }

    /// The end of step 7 and steps 8 and 9 for the cycles `found` (with the number of their
    /// take): where each starts (its approach from rest left out as `approach_regression`
    /// says, or when `trim`), duration and amplitude outliers, alignment and fusion, shape
    /// outliers.
    fn read_and_fuse(&self, found: &[(usize, Candidate)], signals: &[Signal], trim: bool) -> Fused {
        let config = self.config;
        let rate = config.sample_rate_hz;
        let mut cycles = Vec::with_capacity(found.len());
        let mut poses = Vec::with_capacity(found.len());
        let scaling = if config.approach_regression {
            approach_slope(found.iter().map(|(_, c)| c))
        } else {
            None
        };
        for &(ti, c) in found {
            let Some(s) = signals.get(ti) else { continue };
            let seg = match (c.approach, scaling) {
                (Some(m), Some(beta)) => {
                    let back = (beta * (c.seg.end.saturating_sub(m)) as f64).round() as usize;
                    Segment {
                        start: m.saturating_sub(back).max(c.seg.start),
                        ..c.seg
                    }
                }
                (Some(start), None) if trim => Segment { start, ..c.seg },
                _ => c.seg,
            };
            let (cycle, p) = cycle_of(ti, s, seg, rate);
            cycles.push(cycle);
            poses.push(p);
        }
        reject_outliers(&mut cycles, config);
        let (length, fusion) = self.fuse(&mut cycles, &poses);
        Fused {
            cycles,
            length,
            fusion,
        }
    }

    /// Steps 4 to 7 for one take, `s` its signal and `range` its robust ranges: the rest and
    /// the cycles, with their approaches from rest (which [`Builder::cut_takes`] decides on).
    fn cut_take(&self, take: &Take<'_>, s: &Signal, range: &[f64; CHANNEL_COUNT]) -> Cut {
        let (config, active) = (self.config, &self.active[..]);
        let rate = config.sample_rate_hz;
        let take_range = range.iter().copied().fold(0.0, f64::max);
        let still = take_range < config.min_motion || s.len() < 3;
        let quiet = if self.neutral.is_none() && !still {
            quiet_rest(s, active, config)
        } else {
            None
        };
        let (rest, rest_from) = match (self.neutral, quiet) {
            (Some(neutral), _) => (neutral, "neutral capture"),
            (None, Some(quiet)) => (quiet, "quiet stretches"),
            (None, None) => {
                let poses: Vec<Pose> = (0..s.len()).map(|i| s.pose(i)).collect();
                (median_pose(&poses), "median of the take")
            }
        };
        let mut report = TakeReport {
            name: take.name.to_string(),
            duration_s: s.len().saturating_sub(1) as f64 / rate,
            period_s: None,
            gap_s: s.mask.iter().filter(|m| **m).count() as f64 / rate,
            rest_from: rest_from.to_string(),
            noise_floor: 0.0,
            lowpass_hz: s.cutoff_hz,
            cycles_found: 0,
            still,
        };
        if still {
            let warning = format!(
                "{}: viseme {}: take {} has no motion (largest channel range {:.3}, below \
                 min_motion {}); left out",
                take.name, self.viseme, take.name, take_range, config.min_motion
            );
            return Cut {
                report,
                rest,
                cycles: Vec::new(),
                warning: Some(warning),
            };
        }
        let rest = if quiet.is_some() {
            refine_rest(s, active, rest, config)
        } else {
            rest
        };
        let a = activity(s, active, &rest);
        let period = period_frames(&a, config);
        report.period_s = period.map(|p| p as f64 / rate);
        let noise = noise_floor(&a, config);
        report.noise_floor = noise;
        let (segs, top) = segments(&a, noise, period, config);
        report.cycles_found = segs.len();
        let floors: Vec<usize> = std::iter::once(0)
            .chain(segs.iter().map(|g| g.end + 1))
            .collect();
        let cycles = segs
            .into_iter()
            .zip(floors)
            .map(|(seg, lo)| {
                let trimmed = match config.ends {
                    Ends::Articulation => trim_to_articulation(s, active, seg, &a, noise, config),
                    Ends::Rest => seg,
                };
                let held_end = trimmed.end != seg.end;
                let lead_hold = (trimmed.start != seg.start).then_some(trimmed.start);
                let ends = ReadEnds {
                    held_end,
                    lead_hold,
                };
                let start = cycle_start(s, active, &a, seg, lo, &rest, noise, top, ends, config);
                let end = trimmed.end;
                Candidate {
                    seg: Segment {
                        start: start.plain.min(end),
                        ..trimmed
                    },
                    approach: start.approach.map(|m| m.min(end)),
                }
            })
            .collect();
        Cut {
            report,
            rest,
            cycles,
            warning: None,
        }
    }

    /// Step 9 on the kept cycles' `poses`: their median length, and their fusion at it.
    fn fuse(&self, cycles: &mut [CycleReport], poses: &[Vec<Pose>]) -> (usize, Fusion) {
        let rate = self.config.sample_rate_hz;
        let kept_durations: Vec<f64> = cycles
            .iter()
            .filter(|c| c.kept)
            .map(CycleReport::duration_s)
            .collect();
        let length = ((percentile(&kept_durations, 0.5) * rate).round() as usize + 1)
            .clamp(16, (8.0 * rate) as usize);
        let normalised: Vec<Vec<Pose>> = poses.iter().map(|p| resample_poses(p, length)).collect();
        let fusion = self.align_and_fuse(cycles, &normalised, length);
        (length, fusion)
    }

    /// Step 9 with the shape outliers of step 8: the kept cycles (`normalised` to `length`)
    /// aligned and fused; those unlike the fused mean rejected, then once more without them.
    fn align_and_fuse(
        &self,
        cycles: &mut [CycleReport],
        normalised: &[Vec<Pose>],
        length: usize,
    ) -> Fusion {
        let (config, active) = (self.config, &self.active[..]);
        let band = ((config.dtw_band * length as f64).round() as usize).max(2);
        let mut cost = Vec::new();
        let mut fused = Vec::new();
        let mut aligned: Vec<Option<Vec<Pose>>> = vec![None; cycles.len()];
        for round in 0..2 {
            let members: Vec<&Vec<Pose>> = cycles
                .iter()
                .zip(normalised)
                .filter(|(c, _)| c.kept)
                .map(|(_, p)| p)
                .collect();
            if members.len() < config.min_cycles {
                break;
            }
            let (reference, warped) = self.dtw_mean(&members, band, length, &mut cost);
            let kept = cycles
                .iter_mut()
                .zip(aligned.iter_mut())
                .filter(|(c, _)| c.kept);
            for ((c, slot), w) in kept.zip(warped) {
                c.similarity = similarity(&w, &reference, active);
                *slot = Some(w);
            }
            fused = reference;
            if round == 0 && !reject_unlike(cycles, config) {
                break;
            }
        }
        Fusion { fused, aligned }
    }

    /// DTW barycentric averaging of `members` (step 9): the mean and every member aligned to
    /// it.
    fn dtw_mean(
        &self,
        members: &[&Vec<Pose>],
        band: usize,
        length: usize,
        cost: &mut Vec<f64>,
    ) -> (Vec<Pose>, Vec<Vec<Pose>>) {
        let (config, active) = (self.config, &self.active[..]);
        let plain = mean_of(members, length);
        // Start from the cycle nearest the plain mean.
        let start = members
            .iter()
            .map(|c| {
                c.iter()
                    .zip(&plain)
                    .map(|(p, q)| dist2(p, q, active))
                    .sum::<f64>()
            })
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |b, (i, d)| if d < b.1 { (i, d) } else { b },
            )
            .0;
        let mut reference = members.get(start).map(|c| (*c).clone()).unwrap_or(plain);
        let mut warped: Vec<Vec<Pose>> = members.iter().map(|c| (*c).clone()).collect();
        for _ in 0..config.dtw_iterations.max(1) {
            warped = members
                .iter()
                .map(|c| dtw_align(c, &reference, active, band, cost))
                .collect();
            let refs: Vec<&Vec<Pose>> = warped.iter().collect();
            reference = mean_of(&refs, length);
        }
        if config.dtw_iterations == 0 {
            warped = members.iter().map(|c| (*c).clone()).collect();
            let refs: Vec<&Vec<Pose>> = warped.iter().collect();
            reference = mean_of(&refs, length);
        }
        if config.saturated_above < 1.0 {
            reference = self.unclamped_mean(&warped, reference);
        }
        (reference, warped)
    }

    /// The mean of the aligned cycles `warped` without the tracker's clamping at 1 (step 9):
    /// each cycle's gain about the rest pose against `mean` (least squares over the active
    /// channels, values at or above `saturated_above` left out), then per frame and channel
    /// the mean of the unclamped values scaled to unit gain, times the mean gain; where every
    /// cycle is clamped, the plain mean. Twice, the second time against the first's result.
    fn unclamped_mean(&self, warped: &[Vec<Pose>], mut mean: Vec<Pose>) -> Vec<Pose> {
        let (active, rest) = (&self.active[..], &self.rest);
        let level = self.config.saturated_above;
        if warped.is_empty() {
            return mean;
        }
        for _ in 0..2 {
            let gains: Vec<f64> = warped
                .iter()
                .map(|w| {
                    let (mut xy, mut yy) = (0.0, 0.0);
                    for (p, m) in w.iter().zip(&mean) {
                        for &c in active {
                            let v = p.get(c);
                            if v < level {
                                let (x, y) = (v - rest.get(c), m.get(c) - rest.get(c));
                                xy += x * y;
                                yy += y * y;
                            }
                        }
                    }
                    if yy > 0.0 {
                        (xy / yy).clamp(0.3, 3.0)
                    } else {
                        1.0
                    }
                })
                .collect();
            let mean_gain = gains.iter().sum::<f64>() / gains.len() as f64;
            let mut next = mean.clone();
            for (i, out) in next.iter_mut().enumerate() {
                for c in Channel::ALL {
                    let r = rest.get(c);
                    let (mut sum, mut count, mut plain) = (0.0, 0usize, 0.0);
                    for (w, g) in warped.iter().zip(&gains) {
                        let v = w.get(i).map_or(r, |p| p.get(c));
                        plain += v;
                        if v < level {
                            sum += (v - r) / g;
                            count += 1;
                        }
                    }
                    out.set(
                        c,
                        if count > 0 {
                            r + mean_gain * sum / count as f64
                        } else {
                            plain / warped.len() as f64
                        },
                    );
                }
            }
            mean = next;
        }
        mean
    }
}

/// Step 4, without a neutral capture: the rest refined from the quiet stretches' `rest` to
/// the pose the face comes back to after each cycle — the median of the `hold_min_s` of
/// quiet frames that follow each fall from the take's large excursions (above half its peak
/// activity) — since the least activated quiet pose can be a cycle's lead posture, held
/// longer than the rest between repetitions; `rest` itself when fewer than 10 such frames
/// are tracked.
fn refine_rest(s: &Signal, active: &[Channel], rest: Pose, config: &BuildConfig) -> Pose {
    let a = activity(s, active, &rest);
    let n = a.len();
    let high = 0.5 * percentile(&a, 0.99);
    let sp = speed(s, active, config.sample_rate_hz);
    let quiet = quiet_speed(&sp, config);
    let hold = ((config.hold_min_s * config.sample_rate_hz).round() as usize).max(2);
    let above = |i: usize| a.get(i).is_some_and(|v| *v > high);
    let mut after: Vec<Pose> = Vec::new();
    let mut i = 0;
    while i < n {
        if !above(i) || above(i + 1) {
            i += 1;
            continue;
        }
        // The end of a large excursion: through the fall, then its first quiet frames.
        let mut j = i + 1;
        while j < n && !above(j) && sp.get(j).is_some_and(|v| *v > quiet) {
            j += 1;
        }
        let mut k = j;
        while k < n && k < j + hold && !above(k) && sp.get(k).is_some_and(|v| *v <= quiet) {
            if !s.mask.get(k).copied().unwrap_or(true) {
                after.push(s.pose(k));
            }
            k += 1;
        }
        i = k.max(i + 1);
    }
    if after.len() >= 10 {
        median_pose(&after)
    } else {
        rest
    }
}

/// Rejects `cycle` for `why`.
fn reject(cycle: &mut CycleReport, why: String) {
    cycle.kept = false;
    cycle.rejected_because = Some(why);
}

/// Step 8: duration and amplitude outliers, against the medians of the cycles still in.
fn reject_outliers(cycles: &mut [CycleReport], config: &BuildConfig) {
    let rate = config.sample_rate_hz;
    let in_play = || cycles.iter().filter(|c| c.kept);
    let durations: Vec<f64> = in_play().map(CycleReport::duration_s).collect();
    let peaks: Vec<f64> = in_play().map(|c| c.peak_activity).collect();
    let (median_d, median_a) = (percentile(&durations, 0.5), percentile(&peaks, 0.5));
    for c in cycles.iter_mut().filter(|c| c.kept) {
        let (d, a) = (c.duration_s(), c.peak_activity);
        let min_d = (config.min_duration_ratio * median_d).max(2.0 / rate);
        if d < min_d {
            reject(
                c,
                format!(
                    "too short: {d:.2} s, below {min_d:.2} s ({} × the median {median_d:.2} s)",
                    config.min_duration_ratio
                ),
            );
        } else if d > config.max_duration_ratio * median_d {
            reject(
                c,
                format!(
                    "too long: {d:.2} s, above {} × the median {median_d:.2} s",
                    config.max_duration_ratio
                ),
            );
        } else if a < config.min_amplitude_ratio * median_a {
            reject(
                c,
                format!(
                    "too weak: peak activity {a:.3}, below {} × the median {median_a:.3}",
                    config.min_amplitude_ratio
                ),
            );
        }
    }
}

/// Step 8 after alignment: rejects the kept cycles unlike the fused mean. Whether any was.
fn reject_unlike(cycles: &mut [CycleReport], config: &BuildConfig) -> bool {
    let mut any = false;
    for c in cycles.iter_mut().filter(|c| c.kept) {
        let sim = c.similarity;
        if sim.is_none_or(|s| s < config.min_similarity) {
            any = true;
            reject(
                c,
                match sim {
                    Some(s) => format!(
                        "unlike the others: correlation {s:.2} with the mean after alignment, below {}",
                        config.min_similarity
                    ),
                    None => "unlike the others: flat after alignment".to_string(),
                },
            );
        }
    }
    any
}

/// Why too few cycles were kept: each kind of rejection with its count, in order of first
/// appearance.
fn rejection_summary(cycles: &[CycleReport]) -> String {
    let mut reasons: Vec<(String, usize)> = Vec::new();
    for r in cycles.iter().filter_map(|c| c.rejected_because.as_ref()) {
        let key = r.split([':', ' ']).take(2).collect::<Vec<_>>().join(" ");
        match reasons.iter_mut().find(|(k, _)| *k == key) {
            Some((_, n)) => *n += 1,
            None => reasons.push((key, 1)),
        }
    }
    if reasons.is_empty() {
        "no rejections: too few cycles found; check the capture shows repeated pronunciations"
            .to_string()
    } else {
        reasons
            .iter()
            .map(|(k, n)| format!("{n} {k}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The RMS deviation of the `aligned` cycles (each `length` poses) from the `fused` mean,
/// per channel.
fn spread(aligned: &[&Vec<Pose>], fused: &[Pose], length: usize) -> Vec<ChannelValue> {
    let mut spread = [0.0; CHANNEL_COUNT];
    for w in aligned {
        for (p, m) in w.iter().zip(fused) {
            for ((s, a), b) in spread.iter_mut().zip(p.0.iter()).zip(m.0.iter()) {
                *s += (a - b) * (a - b);
            }
        }
    }
    let count = (aligned.len() * length).max(1) as f64;
    Channel::ALL
        .into_iter()
        .zip(spread)
        .map(|(channel, s)| ChannelValue {
            channel,
            value: (s / count).sqrt(),
        })
        .collect()
}

/// Adds the linear ramp that puts the first and last frames on `rest`.
fn pin_to_rest(frames: &mut [Pose], rest: &Pose) {
    let n = frames.len();
    let (Some(first), Some(last)) = (frames.first().copied(), frames.last().copied()) else {
        return;
    };
    for (i, f) in frames.iter_mut().enumerate() {
        let tau = if n > 1 {
            i as f64 / (n - 1) as f64
        } else {
            0.0
        };
        for c in Channel::ALL {
            let r = rest.get(c);
            let d0 = r - first.get(c);
            let d1 = r - last.get(c);
            // The ramp summed first, then added (as `+=` does): the same bits as before.
            f.set(c, f.get(c) + ((1.0 - tau) * d0 + tau * d1));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lowpass_keeps_dc_and_slow_waves_and_removes_fast_ones() {
        let n = 600;
        let slow: Vec<f64> = (0..n)
            .map(|i| 0.5 + 0.3 * (i as f64 / 60.0 * 1.0 * std::f64::consts::TAU).sin())
            .collect();
        let fast: Vec<f64> = (0..n)
            .map(|i| 0.05 * (i as f64 / 60.0 * 25.0 * std::f64::consts::TAU).sin())
            .collect();
        let mixed: Vec<f64> = slow.iter().zip(&fast).map(|(a, b)| a + b).collect();
        let out = lowpass(&mixed, 8.0, 60.0);
        // Away from the ends (odd reflection pins the end values, noise included).
        let err = out
            .iter()
            .zip(&slow)
            .skip(10)
            .take(n - 20)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 0.01, "{err}");
        let dc = lowpass(&[0.3; 50], 8.0, 60.0);
        assert!(dc.iter().all(|v| (v - 0.3).abs() < 1e-12));
    }

    #[test]
    fn dtw_undoes_a_time_shift() {
        let mk = |shift: f64| -> Vec<Pose> {
            (0..60)
                .map(|i| {
                    let mut p = Pose::ZERO;
                    let t = i as f64 / 59.0 - shift;
                    p.set(Channel::JawOpen, (-(t - 0.5) * (t - 0.5) / 0.01).exp());
                    p
                })
                .collect()
        };
        let (a, b) = (mk(0.0), mk(0.08));
        let mut cost = Vec::new();
        let active = [Channel::JawOpen];
        let warped = dtw_align(&b, &a, &active, 12, &mut cost);
        let before: f64 = a.iter().zip(&b).map(|(p, q)| dist2(p, q, &active)).sum();
        let after: f64 = a
            .iter()
            .zip(&warped)
            .map(|(p, q)| dist2(p, q, &active))
            .sum();
        assert!(after < 0.1 * before, "{before} → {after}");
    }

    #[test]
    fn the_period_comes_from_the_autocorrelation() {
        let a: Vec<f64> = (0..1200)
            .map(|i| (i as f64 / 57.0 * std::f64::consts::TAU).sin().max(0.0))
            .collect();
        let p = period_frames(&a, &BuildConfig::default()).unwrap();
        assert!(p.abs_diff(57) <= 1, "{p}");
    }

    #[test]
    fn bad_parameters_name_the_field() {
        let config = BuildConfig {
            dtw_band: 1.5,
            ..BuildConfig::default()
        };
        assert!(
            config
                .validate()
                .unwrap_err()
                .to_string()
                .contains("dtw_band")
        );
        assert!(BuildConfig::default().validate().is_ok());
    }
}
