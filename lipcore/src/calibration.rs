//! The calibration loop's pure parts (the paper's hybrid calibration of W, step by step): an
//! excitation plan, the alignment of a face capture to it, the settled samples of each hold, and
//! the fit of (W, b) against the design prior with its weight chosen by cross-validation.
//!
//! # The loop
//! 1. [`plan`]: a sequence of held poses that makes W identifiable — every channel the robot
//!    produces alone at several levels (fractions of the channel's largest value in the library
//!    it will play), then pairs that interact (the jaw with the lower lip, with pucker, with the
//!    smile; pucker with the smile; the two rolls; the upper lip's rise with the lower lip's
//!    drop), each reached by a smooth move from rest, held long enough to settle, and returned
//!    to rest. The robot plays it through its current map; the plan is excited in blendshape
//!    space, so antagonist cables follow as the map makes them (a lip servo driven alone would
//!    fight the cables its map lets follow).
//! 2. The robot's face is filmed (Live Link Face) while it plays the plan. The phone and the
//!    robot share no clock: [`align`] finds the capture's lag by the correlation of the mouth's
//!    activity (the sum of its lip channels) with the plan's over a range of lags — the rests
//!    between holds vary, so the plan is not periodic and only one lag fits — and refuses a
//!    capture whose best lag is weak or not clearly better than the best one away from it (a
//!    wrong file, another robot, a capture of something else).
//! 3. [`samples`]: the settled part of each hold (all but its first [`SETTLE_S`]), averaged over the
//!    frames the capture has (tracking gaps left out): the pose the face showed for the commands
//!    the robot held.
//! 4. [`fit`]: first the face's response to the commands, `V ≈ F·M + c` (27 × K gains, ridge
//!    chosen by k-fold cross-validation over the holds on the held-out captures); then the map
//!    W that makes that face show the requested poses of the holds most closely, pulled toward
//!    the prior map with a weight μ chosen by cross-validation (the designed map's error on
//!    held-out holds' requested poses). Fitting the inverse directly —
//!    commands regressed on captured poses, `Retargeting::calibrate` — learns the camera's
//!    cross-talk as if it were the face: on head14 with the virtual capture it recovered 12 % of
//!    the PCC a wrong W had lost, the forward fit 91 % (85 % when every row is scaled alike, 85–94 %
//!    through a noisy 30 Hz capture with gaps; `sim/tests/calibration.rs`). The prior pulls
//!    each row toward its direction, not its scale: a row's scale is what a calibration
//!    measures best (pulled toward the whole prior, a uniformly scaled wrong W stayed near
//!    itself: 63 %). The prior's offsets b are kept: rest is where the
//!    servos rest (fitting b moved the jaw's rest below its range, a clamp at every pause).
//!    Each channel's error counts by the inverse of its spread over the targets, as in a
//!    per-channel correlation (unweighted, 40 %); the commands of the holds and of every frame
//!    of the library the head will play are kept in [0, 1] (penalised where the robot would
//!    clamp them: a clamped command is motion the fit counted on and the head does not make).
//!    Reported per channel: the residual on held-out holds before (the prior's inverse of the commands) and
//!    after (the fitted response); the channels the robot cannot produce; the conditioning.

use crate::blendshape::{CHANNEL_COUNT, Channel, Pose};
use nalgebra::{DMatrix, DVector};

use crate::retarget::{RetargetError, Retargeting};
use crate::trajectory::Trajectory;

/// What can go wrong in the calibration loop.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    /// A setting is out of range.
    #[error("calibration: {0}")]
    Config(String),
    /// The plan has nothing to excite.
    #[error("calibration: the map produces none of the 27 channels: nothing to plan")]
    NothingToExcite,
    /// The capture does not follow the plan.
    #[error(
        "the capture does not match the plan: its best alignment (lag {lag_s:+.2} s) correlates \
         {score:.2} with the plan's motion (needs ≥ {min_score:.2}), the best alignment away from \
         it {runner_up:.2} (needs to be ≥ {margin:.2} below): is it the capture of this robot \
         playing this plan?"
    )]
    Mismatch {
        /// The best lag, s (positive: the capture starts before the plan's poses appear).
        lag_s: f64,
        /// PCC of the activities at the best lag.
        score: f64,
        /// The best score at least half a hold away.
        runner_up: f64,
        /// The smallest acceptable score.
        min_score: f64,
        /// The margin the best must have over the runner-up.
        margin: f64,
    },
    /// Too few holds were captured to fit.
    #[error(
        "calibration: {usable} of {holds} holds were captured (settled, outside tracking gaps); \
         at least {needed} are needed"
    )]
    TooFewHolds {
        /// Holds with a settled capture.
        usable: usize,
        /// Holds in the plan.
        holds: usize,
        /// The minimum.
        needed: usize,
    },
    /// The face's response cannot be fitted: the held commands do not vary enough.
    #[error(
        "calibration: the face's response to the commands cannot be fitted from {holds} holds: \
         the held commands do not vary independently enough"
    )]
    Singular {
        /// Holds the fit was given.
        holds: usize,
    },
    /// The fit itself failed.
    #[error(transparent)]
    Retarget(#[from] RetargetError),
}

/// How the plan is laid out.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanConfig {
    /// Levels of each channel alone, as fractions of its largest value in the library.
    pub levels: Vec<f64>,
    /// Level of each channel of a pair.
    pub pair_level: f64,
    /// Rest before the first move, s.
    pub lead_in_s: f64,
    /// Each move from rest to a pose and back, s (a smoothstep).
    pub move_s: f64,
    /// Each hold, s.
    pub hold_s: f64,
    /// Rest after each return, s.
    pub rest_s: f64,
    /// Frame rate of the plan, Hz.
    pub frame_rate_hz: f64,
}

impl Default for PlanConfig {
    fn default() -> Self {
        PlanConfig {
            levels: vec![0.35, 0.7, 1.0],
            pair_level: 0.7,
            lead_in_s: 1.0,
            move_s: 0.25,
            hold_s: 1.0,
            rest_s: 0.35,
            frame_rate_hz: 60.0,
        }
    }
}

/// Channels that interact on a mouth, excited together in the plan.
pub const PAIRS: [&[Channel]; 7] = [
    &[
        Channel::JawOpen,
        Channel::MouthLowerDownLeft,
        Channel::MouthLowerDownRight,
    ],
    &[Channel::JawOpen, Channel::MouthPucker],
    &[
        Channel::JawOpen,
        Channel::MouthSmileLeft,
        Channel::MouthSmileRight,
    ],
    &[
        Channel::MouthPucker,
        Channel::MouthSmileLeft,
        Channel::MouthSmileRight,
    ],
    &[Channel::JawOpen, Channel::MouthFunnel],
    &[Channel::MouthRollUpper, Channel::MouthRollLower],
    &[
        Channel::MouthUpperUpLeft,
        Channel::MouthUpperUpRight,
        Channel::MouthLowerDownLeft,
        Channel::MouthLowerDownRight,
    ],
];

/// One held pose of a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Hold {
    /// What is held (`mouthSmileLeft 0.70`, `jawOpen+mouthPucker 0.70`).
    pub label: String,
    /// The requested pose.
    pub pose: Pose,
    /// When the pose is reached, s on the plan's timeline.
    pub start_s: f64,
    /// When the return to rest begins, s.
    pub end_s: f64,
}

/// An excitation plan: its holds and the requested poses frame by frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Every hold, in time order.
    pub holds: Vec<Hold>,
    /// The requested poses at the plan's frame rate from 0 s (rest between holds).
    pub requested: Trajectory,
}

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// The plan for a map that produces `channels`, each channel's largest library value in
/// `upper` (by [`Channel::index`]); see the module documentation.
pub fn plan(
    upper: &[f64; CHANNEL_COUNT],
    channels: &[Channel],
    config: &PlanConfig,
) -> Result<Plan, CalibrationError> {
    let finite = |v: f64| v.is_finite() && v > 0.0;
    if !(finite(config.hold_s)
        && finite(config.move_s)
        && finite(config.frame_rate_hz)
        && config.rest_s >= 0.0
        && config.lead_in_s >= 0.0
        && config.levels.iter().all(|l| finite(*l) && *l <= 1.0)
        && finite(config.pair_level)
        && config.pair_level <= 1.0)
    {
        return Err(CalibrationError::Config(format!(
            "the plan's settings are out of range: {config:?}"
        )));
    }
    let level_of = |c: Channel| upper.get(c.index()).copied().unwrap_or(0.0);
    let excited: Vec<Channel> = Channel::ALL
        .iter()
        .copied()
        .filter(|c| channels.contains(c) && level_of(*c) > 1e-3)
        .collect();
    if excited.is_empty() {
        return Err(CalibrationError::NothingToExcite);
    }
    let mut poses: Vec<(String, Pose)> = Vec::new();
    for &c in &excited {
        for &level in &config.levels {
            let mut pose = Pose::default();
            pose.set(c, level * level_of(c));
            poses.push((format!("{} {level:.2}", c.arkit_name()), pose));
        }
    }
    for group in PAIRS {
        if group.iter().all(|c| excited.contains(c)) {
            let mut pose = Pose::default();
            for &c in group {
                pose.set(c, config.pair_level * level_of(c));
            }
            let names: Vec<&str> = group.iter().map(|c| c.arkit_name()).collect();
            poses.push((
                format!("{} {:.2}", names.join("+"), config.pair_level),
                pose,
            ));
        }
    }
    let mut holds = Vec::with_capacity(poses.len());
    let mut t = config.lead_in_s;
    for (i, (label, pose)) in poses.into_iter().enumerate() {
        let start_s = t + config.move_s;
        let end_s = start_s + config.hold_s;
        holds.push(Hold {
            label,
            pose,
            start_s,
            end_s,
        });
        // Rests of 0.6–1.4 × rest_s in a golden-ratio sequence: the plan is not periodic, so
        // a capture aligns to it at one lag only.
        let jitter = 0.6 + 0.8 * ((i as f64 * 0.618_033_988_749_895).fract());
        t = end_s + config.move_s + jitter * config.rest_s;
    }
    let fps = config.frame_rate_hz;
    let frames = (t * fps).ceil() as usize + 1;
    let mut requested = Trajectory::new(fps);
    requested.frames = (0..frames)
        .map(|i| {
            let time = i as f64 / fps;
            let mut pose = Pose::default();
            for h in &holds {
                let weight = if time < h.start_s {
                    smoothstep((time - (h.start_s - config.move_s)) / config.move_s)
                } else {
                    1.0 - smoothstep((time - h.end_s) / config.move_s)
                };
                if weight > 0.0 {
                    for (p, v) in pose.0.iter_mut().zip(h.pose.0) {
                        *p += weight * v;
                    }
                }
            }
            pose
        })
        .collect();
    Ok(Plan { holds, requested })
}

/// How a capture lines up with a plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alignment {
    /// The capture's time of the plan's 0 s, s (the plan's poses appear this much later in
    /// the capture).
    pub lag_s: f64,
    /// PCC of the plan's and the capture's activity at that lag.
    pub score: f64,
    /// The best score at least half a hold (and 0.25 s) away from the best lag.
    pub runner_up: f64,
}

/// The acceptance of an alignment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignConfig {
    /// Lags searched: from `-max_lag_s` to `max_lag_s`, s.
    pub max_lag_s: f64,
    /// The smallest acceptable score.
    pub min_score: f64,
    /// The margin the best score must have over the runner-up.
    pub margin: f64,
}

impl Default for AlignConfig {
    fn default() -> Self {
        AlignConfig {
            max_lag_s: 20.0,
            min_score: 0.5,
            margin: 0.15,
        }
    }
}

/// The PCC of `plan` (frames `i`) and `capture` (frames `i + lag`) over the frames both have
/// and the capture does not skip; `None` with less than a second of overlap.
fn score_at(plan: &[f64], capture: &[f64], skip: &[bool], lag: i64, fps: f64) -> Option<f64> {
    let n = plan.len() as i64;
    let m = capture.len() as i64;
    let from = 0.max(-lag);
    let to = n.min(m - lag);
    let (mut sx, mut sy, mut sxx, mut syy, mut sxy, mut k) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for i in from..to {
        let j = (i + lag) as usize;
        if skip.get(j).copied().unwrap_or(false) {
            continue;
        }
        let (Some(&x), Some(&y)) = (plan.get(i as usize), capture.get(j)) else {
            continue;
        };
        sx += x;
        sy += y;
        sxx += x * x;
        syy += y * y;
        sxy += x * y;
        k += 1.0;
    }
    if k < fps {
        return None;
    }
    let vx = sxx - sx * sx / k;
    let vy = syy - sy * sy / k;
    let cov = sxy - sx * sy / k;
    Some(if vx > 1e-12 && vy > 1e-12 {
        cov / (vx * vy).sqrt()
    } else {
        0.0
    })
}

/// How much the mouth moves at each frame: the sum of its lip channels.
fn activity(t: &Trajectory) -> Vec<f64> {
    t.frames.iter().map(|p| p.0.iter().sum()).collect()
}

/// Aligns `capture` (at the plan's frame rate, from 0 s; `skip` marks its tracking gaps) to
/// `plan`; an error when the best alignment is weak or ambiguous (see [`AlignConfig`]).
pub fn align(
    plan: &Plan,
    capture: &Trajectory,
    skip: &[bool],
    config: &AlignConfig,
) -> Result<Alignment, CalibrationError> {
    let fps = plan.requested.frame_rate_hz;
    if (capture.frame_rate_hz - fps).abs() > 1e-9 {
        return Err(CalibrationError::Config(format!(
            "the capture is at {} Hz, the plan at {fps} Hz: resample it first",
            capture.frame_rate_hz
        )));
    }
    let (p, c) = (activity(&plan.requested), activity(capture));
    let max_lag = (config.max_lag_s * fps).round() as i64;
    let scores: Vec<(i64, f64)> = (-max_lag..=max_lag)
        .filter_map(|lag| score_at(&p, &c, skip, lag, fps).map(|s| (lag, s)))
        .collect();
    let Some(&(best_lag, score)) = scores
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.abs().cmp(&a.0.abs())))
    else {
        return Err(CalibrationError::Mismatch {
            lag_s: 0.0,
            score: 0.0,
            runner_up: 0.0,
            min_score: config.min_score,
            margin: config.margin,
        });
    };
    let hold_s = plan
        .holds
        .first()
        .map_or(0.5, |h| h.end_s - h.start_s)
        .max(0.5);
    let away = ((0.5 * hold_s).max(0.25) * fps).round() as i64;
    let runner_up = scores
        .iter()
        .filter(|(lag, _)| (lag - best_lag).abs() >= away)
        .map(|(_, s)| *s)
        .fold(-1.0, f64::max);
    let alignment = Alignment {
        lag_s: best_lag as f64 / fps,
        score,
        runner_up,
    };
    if score < config.min_score || score - runner_up < config.margin {
        return Err(CalibrationError::Mismatch {
            lag_s: alignment.lag_s,
            score,
            runner_up,
            min_score: config.min_score,
            margin: config.margin,
        });
    }
    Ok(alignment)
}

/// How long the start of each hold is left out of its sample, s: a servo loop of ζ ≈ 0.7 at
/// 10 Hz settles in about 0.1 s, and a phone's tracking adds its latency jitter. The rest of
/// the hold is averaged: the more frames, the less tracking noise in the sample.
pub const SETTLE_S: f64 = 0.15;

/// One hold as captured.
#[derive(Debug, Clone, PartialEq)]
pub struct HoldSample {
    /// The hold's label.
    pub label: String,
    /// The requested pose.
    pub requested: Pose,
    /// The mean captured pose over the hold's settled part.
    pub captured: Pose,
    /// The normalised commands the robot held.
    pub commands: Vec<f64>,
    /// Capture frames averaged.
    pub frames: usize,
}

/// The settled part of each hold of `plan` in `capture` (aligned by `alignment`; `skip` marks
/// its tracking gaps): the hold after its first `settle_s` (see [`SETTLE_S`]), averaged, with `commands[i]`
/// the robot held in hold `i`. Holds with fewer than 3 captured frames are left out.
pub fn samples(
    plan: &Plan,
    commands: &[Vec<f64>],
    capture: &Trajectory,
    skip: &[bool],
    alignment: &Alignment,
    settle_s: f64,
) -> Result<Vec<HoldSample>, CalibrationError> {
    if !(settle_s.is_finite() && settle_s >= 0.0) {
        return Err(CalibrationError::Config(format!(
            "settle_s {settle_s} must be ≥ 0"
        )));
    }
    if commands.len() != plan.holds.len() {
        return Err(CalibrationError::Config(format!(
            "{} command sets for {} holds",
            commands.len(),
            plan.holds.len()
        )));
    }
    let fps = capture.frame_rate_hz;
    let mut out = Vec::new();
    for (hold, m) in plan.holds.iter().zip(commands) {
        let from = (hold.start_s + settle_s).min(hold.end_s) + alignment.lag_s;
        let to = hold.end_s + alignment.lag_s;
        let first = ((from - capture.start_s) * fps).ceil().max(0.0) as usize;
        let last = ((to - capture.start_s) * fps).floor().max(0.0) as usize;
        let mut sum = [0.0; CHANNEL_COUNT];
        let mut frames = 0usize;
        for j in first..=last.min(capture.len().saturating_sub(1)) {
            if skip.get(j).copied().unwrap_or(false) {
                continue;
            }
            if let Some(p) = capture.frames.get(j) {
                for (s, v) in sum.iter_mut().zip(p.0) {
                    *s += v;
                }
                frames += 1;
            }
        }
        if frames < 3 || capture.is_empty() {
            continue;
        }
        out.push(HoldSample {
            label: hold.label.clone(),
            requested: hold.pose,
            captured: Pose(sum.map(|s| s / frames as f64)),
            commands: m.clone(),
            frames,
        });
    }
    Ok(out)
}

/// How the fit is made.
#[derive(Debug, Clone, PartialEq)]
pub struct FitConfig {
    /// Candidate ridges of the face's response (relative to the mean command energy).
    pub response_ridges: Vec<f64>,
    /// Candidate weights μ of the prior map (relative to the problem's scale).
    pub prior_weights: Vec<f64>,
    /// Folds of the cross-validation over holds (hold `i` is in fold `i % folds`).
    pub folds: usize,
    /// A channel is one the robot cannot produce when no hold captured more than this of it
    /// while one asked for at least twice as much.
    pub produce_floor: f64,
}

impl Default for FitConfig {
    fn default() -> Self {
        FitConfig {
            response_ridges: vec![1e-4, 1e-3, 1e-2, 1e-1],
            prior_weights: vec![1e-4, 1e-3, 1e-2, 1e-1, 1.0],
            folds: 5,
            produce_floor: 0.05,
        }
    }
}

/// Per channel, RMS over the held-out holds: how well a map of the held commands predicts the
/// captured face.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelResidual {
    /// The channel.
    pub channel: Channel,
    /// The prior map's inverse of the commands (the pose the prior expects) against the capture.
    pub before: f64,
    /// The fitted response of the face to the commands against the capture.
    pub after: f64,
}

/// The face's response to the commands, fitted on holds: `V ≈ F·M + c`.
#[derive(Debug, Clone, PartialEq)]
pub struct Response {
    /// `F`, 27 × K (rows by [`Channel::index`]).
    pub gain: DMatrix<f64>,
    /// `c`, 27.
    pub offset: DVector<f64>,
}

impl Response {
    /// The pose the face shows for `commands`.
    pub fn predict(&self, commands: &[f64]) -> DVector<f64> {
        &self.gain * DVector::from_column_slice(commands) + &self.offset
    }
}

/// The result of [`fit`].
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The fitted map (the prior's names and inverse ridge).
    pub retargeting: Retargeting,
    /// The face's response to the commands, fitted on every hold.
    pub response: Response,
    /// The response ridge chosen, and every candidate with its held-out capture RMS.
    pub response_ridge: (f64, Vec<(f64, f64)>),
    /// The prior's weight μ chosen, and every candidate with its held-out requested-vs-predicted
    /// RMS.
    pub prior_weight: (f64, Vec<(f64, f64)>),
    /// Per channel, on the held-out holds.
    pub residuals: Vec<ChannelResidual>,
    /// Channels asked for but never seen.
    pub unproducible: Vec<Channel>,
    /// Condition number of the commands' design matrix `Σ x xᵀ` (x = [M; 1]) over the holds:
    /// large means some actuators' effects are barely told apart.
    pub condition: f64,
    /// Holds used.
    pub holds: usize,
}

/// The fewest holds a fit takes.
pub const MIN_HOLDS: usize = 10;

/// `[v; 1]`.
fn augmented(v: &[f64]) -> DVector<f64> {
    DVector::from_iterator(v.len() + 1, v.iter().copied().chain(std::iter::once(1.0)))
}

/// The face's response fitted on `holds` with ridge `ridge` (relative to the mean command
/// energy) on the gains, not the offset.
fn fit_response(holds: &[&HoldSample], k: usize, ridge: f64) -> Option<Response> {
    let n = k + 1;
    let mut a = DMatrix::<f64>::zeros(n, n);
    let mut rhs = DMatrix::<f64>::zeros(n, CHANNEL_COUNT);
    for h in holds {
        let x = augmented(&h.commands);
        a.ger(1.0, &x, &x, 1.0);
        for (c, v) in h.captured.0.iter().enumerate() {
            rhs.column_mut(c).axpy(*v, &x, 1.0);
        }
    }
    let scale = (0..k).map(|i| a[(i, i)]).sum::<f64>() / k.max(1) as f64;
    for i in 0..k {
        a[(i, i)] += ridge * scale.max(1e-12);
    }
    let theta = a.cholesky()?.solve(&rhs); // n × 27
    let gain = theta.rows(0, k).transpose();
    let offset = theta.row(k).transpose();
    Some(Response { gain, offset })
}

/// The map W whose commands, with the prior's offsets b kept (rest stays where the servos rest),
/// the face as `response` predicts it turns into `targets` most closely, each row pulled toward
/// the direction of the prior's (and a hundredth as much toward the row itself) with weight
/// `weight` (relative to the problem's scale), each channel's error
/// weighted ([`channel_weights`]), and no command of a target or of an `in_range` pose outside
/// [0, 1] (the clamp the robot would apply): the normal equations
/// `(S ⊗ FᵀΩF + μ I + λ Σ_v V Vᵀ ⊗ e_k e_kᵀ) vec W = vec(FᵀΩ T + μ W₀) + λ Σ_v (bound − b_k) e_k Vᵀ`
/// over the K × 27 weights, with `S = Σ V Vᵀ`, `T = Σ (V − c − F b) Vᵀ`, solved by Cholesky; the
/// violations `v` (a target's command for actuator k below 0 or above 1) are found and
/// penalised in up to [`CLAMP_ROUNDS`] rounds.
fn design_map(
    response: &Response,
    targets: &[Pose],
    in_range: &[Pose],
    prior: &Retargeting,
    weight: f64,
) -> Result<Retargeting, RetargetError> {
    let k = prior.actuator_count();
    let n = CHANNEL_COUNT;
    let b = DVector::from_column_slice(prior.offset());
    let at_rest = &response.gain * &b + &response.offset;
    let weights = channel_weights(targets);
    let mut s = DMatrix::<f64>::zeros(n, n);
    let mut t = DMatrix::<f64>::zeros(CHANNEL_COUNT, n);
    for v in targets {
        let x = DVector::from_column_slice(&v.0);
        s.ger(1.0, &x, &x, 1.0);
        let target = (&x - &at_rest).component_mul(&weights);
        t.ger(1.0, &target, &x, 1.0);
    }
    let weighted_gain =
        DMatrix::<f64>::from_fn(CHANNEL_COUNT, k, |r, c| response.gain[(r, c)] * weights[r]);
    let ftf = response.gain.transpose() * &weighted_gain; // FᵀΩF, K × K
    let ft_t = response.gain.transpose() * t; // FᵀΩT, K × 27
    let scale = (ftf.trace() / k as f64) * (s.trace() / n as f64);
    let mu = weight * scale.max(1e-12);
    // The clamp penalty: far above the fit's own scale, so a violation is all but removed.
    let lambda = 1e3 * scale.max(1e-12) / (s.trace() / n as f64).max(1e-12);
    // vec W index: row a (actuator), column c (channel) → a + k·c (column-major).
    let index = |a: usize, c: usize| a + k * c;
    let mut base = DMatrix::<f64>::zeros(k * n, k * n);
    let mut rhs = DVector::<f64>::zeros(k * n);
    for c in 0..n {
        for d in 0..n {
            let scd = s[(c, d)];
            if scd == 0.0 {
                continue;
            }
            for a in 0..k {
                for e in 0..k {
                    base[(index(a, c), index(e, d))] += scd * ftf[(a, e)];
                }
            }
        }
        for a in 0..k {
            rhs[index(a, c)] = ft_t[(a, c)];
        }
    }
    // The prior pulls each row toward its own direction, not its scale: μ ‖(I − u uᵀ) w‖² with
    // u the prior row's unit direction, plus a hundredth of μ toward the prior itself.
    for a in 0..k {
        let row = prior.w()[a];
        let norm = row.iter().map(|x| x * x).sum::<f64>().sqrt();
        for c in 0..n {
            base[(index(a, c), index(a, c))] += mu;
            rhs[index(a, c)] += 0.01 * mu * row[c];
            if norm > 0.0 {
                for d in 0..n {
                    base[(index(a, c), index(a, d))] -= 0.99 * mu * row[c] * row[d] / (norm * norm);
                }
            }
        }
    }
    // Every pose whose commands must stay in range, indexed by the violations.
    let bounded: Vec<&Pose> = targets.iter().chain(in_range).collect();
    let mut violations: Vec<(usize, usize, f64)> = Vec::new();
    let mut w = prior.w().to_vec();
    for _ in 0..CLAMP_ROUNDS {
        let mut a_mat = base.clone();
        let mut r = rhs.clone();
        for &(act, j, bound) in &violations {
            let Some(v) = bounded.get(j) else {
                continue;
            };
            for c in 0..n {
                let vc = v.0[c];
                if vc == 0.0 {
                    continue;
                }
                for d in 0..n {
                    a_mat[(index(act, c), index(act, d))] += lambda * vc * v.0[d];
                }
                r[index(act, c)] += lambda * (bound - b[act]) * vc;
            }
        }
        let Some(cholesky) = a_mat.cholesky() else {
            return Err(RetargetError::Singular {
                ridge: mu,
                samples: targets.len(),
            });
        };
        let theta = cholesky.solve(&r);
        w = (0..k)
            .map(|a| std::array::from_fn(|c| theta[index(a, c)]))
            .collect();
        let mut found = false;
        for (j, v) in bounded.iter().enumerate() {
            for (act, row) in w.iter().enumerate() {
                let m = b[act] + row.iter().zip(v.0).map(|(x, y)| x * y).sum::<f64>();
                let bound = if m < 0.0 {
                    0.0
                } else if m > 1.0 {
                    1.0
                } else {
                    continue;
                };
                if !violations.iter().any(|&(x, y, _)| x == act && y == j) {
                    violations.push((act, j, bound));
                    found = true;
                }
            }
        }
        if !found {
            break;
        }
    }
    let offset: Vec<f64> = prior.offset().to_vec();
    Retargeting::with_inverse_ridge(
        prior.actuator_names().to_vec(),
        w,
        offset,
        prior.inverse_ridge(),
    )
}

/// Rounds of finding and penalising the targets' clamped commands in the design.
const CLAMP_ROUNDS: usize = 4;

/// The weight of each channel's error in the design: the inverse of its variance over
/// `targets` and rest, floored at 0.1², so a channel that moves little counts about as much as
/// the jaw, as it does in a per-channel correlation (floored at 0.05², the fit bent the jaw and
/// the lip servos into clamps to quiet the smallest channels' cross-talk).
fn channel_weights(targets: &[Pose]) -> DVector<f64> {
    let count = (targets.len() + 1) as f64;
    DVector::<f64>::from_fn(CHANNEL_COUNT, |c, _| {
        let mean = targets.iter().map(|v| v.0[c]).sum::<f64>() / count;
        let var =
            (targets.iter().map(|v| (v.0[c] - mean).powi(2)).sum::<f64>() + mean * mean) / count;
        1.0 / var.max(0.1 * 0.1)
    })
}

/// How far the face, as `response` predicts it, ends from each requested pose of `holds` when
/// `map` plays it, each channel weighted by `weights`: squared error summed, and the count of
/// values.
fn requested_error(
    response: &Response,
    map: &Retargeting,
    holds: &[&HoldSample],
    weights: &DVector<f64>,
) -> (f64, usize) {
    let mut sq = 0.0;
    let mut count = 0;
    for h in holds {
        let commands = map.apply(&h.requested).values;
        let predicted = response.predict(&commands);
        for ((p, v), w) in predicted.iter().zip(h.requested.0).zip(weights.iter()) {
            sq += w * (p - v) * (p - v);
            count += 1;
        }
    }
    (sq, count)
}

type Folds<'a> = Vec<(Vec<&'a HoldSample>, Vec<&'a HoldSample>)>;

fn folds(samples: &[HoldSample], folds: usize) -> Folds<'_> {
    (0..folds)
        .map(|f| {
            let (test, train): (Vec<_>, Vec<_>) = samples
                .iter()
                .enumerate()
                .partition(|(i, _)| i % folds == f);
            (
                train.into_iter().map(|(_, h)| h).collect(),
                test.into_iter().map(|(_, h)| h).collect(),
            )
        })
        .collect()
}

/// The candidate with the least held-out error, and every candidate with its error.
fn choose(
    candidates: &[f64],
    error: impl Fn(f64) -> Result<(f64, usize), CalibrationError>,
) -> Result<(f64, Vec<(f64, f64)>), CalibrationError> {
    let mut scored = Vec::with_capacity(candidates.len());
    for &c in candidates {
        let (sq, n) = error(c)?;
        scored.push((c, (sq / n.max(1) as f64).sqrt()));
    }
    let best = scored
        .iter()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(candidates.first().copied().unwrap_or(1.0), |(c, _)| *c);
    Ok((best, scored))
}

fn singular(holds: usize) -> CalibrationError {
    CalibrationError::Singular { holds }
}

/// Fits the face's response to the commands on `samples` and designs the map that makes the
/// face show the requested poses of the holds through it, against `prior`, with the commands of
/// the holds and of the `in_range` poses (e.g. every frame of the viseme library the robot will
/// play) kept inside [0, 1] (see the module documentation). `plan_holds` is the plan's hold
/// count, for the error when too few were captured.
pub fn fit(
    prior: &Retargeting,
    samples: &[HoldSample],
    in_range: &[Pose],
    config: &FitConfig,
    plan_holds: usize,
) -> Result<Calibration, CalibrationError> {
    let needed = MIN_HOLDS.max(config.folds);
    if samples.len() < needed {
        return Err(CalibrationError::TooFewHolds {
            usable: samples.len(),
            holds: plan_holds,
            needed,
        });
    }
    let positive = |v: &[f64]| !v.is_empty() && v.iter().all(|x| x.is_finite() && *x > 0.0);
    if config.folds < 2 || !positive(&config.response_ridges) || !positive(&config.prior_weights) {
        return Err(CalibrationError::Config(format!(
            "folds ≥ 2 and positive candidate weights needed: {config:?}"
        )));
    }
    let k = prior.actuator_count();
    if let Some(h) = samples.iter().find(|h| h.commands.len() != k) {
        return Err(CalibrationError::Config(format!(
            "hold `{}`: {} commands for {k} actuators",
            h.label,
            h.commands.len()
        )));
    }
    let split = folds(samples, config.folds);
    // The response ridge: held-out capture prediction.
    let response_ridge = choose(&config.response_ridges, |ridge| {
        let mut sq = 0.0;
        let mut n = 0;
        for (train, test) in &split {
            let r = fit_response(train, k, ridge).ok_or_else(|| singular(train.len()))?;
            for h in test {
                for (p, v) in r.predict(&h.commands).iter().zip(h.captured.0) {
                    sq += (p - v) * (p - v);
                    n += 1;
                }
            }
        }
        Ok((sq, n))
    })?;
    // The prior's weight: the designed map's error on held-out requested poses.
    let all: Vec<&HoldSample> = samples.iter().collect();
    let response = fit_response(&all, k, response_ridge.0).ok_or_else(|| singular(all.len()))?;
    let prior_weight = choose(&config.prior_weights, |weight| {
        let mut sq = 0.0;
        let mut n = 0;
        for (train, test) in &split {
            let targets: Vec<Pose> = train.iter().map(|h| h.requested).collect();
            let map = design_map(&response, &targets, in_range, prior, weight)?;
            let (e, c) = requested_error(&response, &map, test, &channel_weights(&targets));
            sq += e;
            n += c;
        }
        Ok((sq, n))
    })?;
    let targets: Vec<Pose> = samples.iter().map(|h| h.requested).collect();
    let retargeting = design_map(&response, &targets, in_range, prior, prior_weight.0)?;
    // Per-channel residuals on held-out holds.
    let mut before = [0.0; CHANNEL_COUNT];
    let mut after = [0.0; CHANNEL_COUNT];
    for (train, test) in &split {
        let r = fit_response(train, k, response_ridge.0).ok_or_else(|| singular(train.len()))?;
        for h in test {
            let expected = prior.achieved_from_commands(&h.commands)?;
            let predicted = r.predict(&h.commands);
            for (c, v) in h.captured.0.iter().enumerate() {
                before[c] += (expected.0[c] - v).powi(2);
                after[c] += (predicted[c] - v).powi(2);
            }
        }
    }
    let asked = |c: Channel| {
        samples
            .iter()
            .any(|h| h.requested.get(c) >= 2.0 * config.produce_floor)
    };
    let seen = |c: Channel| {
        samples
            .iter()
            .any(|h| h.captured.get(c) > config.produce_floor)
    };
    let unproducible: Vec<Channel> = Channel::ALL
        .iter()
        .copied()
        .filter(|c| asked(*c) && !seen(*c))
        .collect();
    let count = samples.len() as f64;
    let residuals = Channel::ALL
        .iter()
        .copied()
        .filter(|c| asked(*c) || seen(*c))
        .map(|channel| ChannelResidual {
            channel,
            before: (before[channel.index()] / count).sqrt(),
            after: (after[channel.index()] / count).sqrt(),
        })
        .collect();
    Ok(Calibration {
        retargeting,
        response,
        response_ridge,
        prior_weight,
        residuals,
        unproducible,
        condition: condition_number(samples, k),
        holds: samples.len(),
    })
}

/// The condition number of `Σ x xᵀ` with `x = [M; 1]` over the holds.
fn condition_number(samples: &[HoldSample], k: usize) -> f64 {
    let mut a = DMatrix::<f64>::zeros(k + 1, k + 1);
    for h in samples {
        let x = augmented(&h.commands);
        a.ger(1.0, &x, &x, 1.0);
    }
    let values = a.symmetric_eigenvalues();
    let max = values.iter().copied().fold(0.0, f64::max);
    let min = values.iter().copied().fold(f64::INFINITY, f64::min);
    if min > 0.0 { max / min } else { f64::INFINITY }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn upper() -> [f64; CHANNEL_COUNT] {
        [0.5; CHANNEL_COUNT]
    }

    fn some_channels() -> Vec<Channel> {
        vec![
            Channel::JawOpen,
            Channel::MouthPucker,
            Channel::MouthSmileLeft,
            Channel::MouthSmileRight,
        ]
    }

    #[test]
    fn the_plan_holds_each_pose_between_rests_and_is_not_periodic() {
        let plan = plan(&upper(), &some_channels(), &PlanConfig::default()).unwrap();
        // 4 channels × 3 levels, and the pairs whose channels are all there (jaw + pucker,
        // jaw + smile, pucker + smile).
        assert_eq!(plan.holds.len(), 12 + 3);
        let fps = plan.requested.frame_rate_hz;
        let mut gaps = Vec::new();
        for (h, next) in plan.holds.iter().zip(plan.holds.iter().skip(1)) {
            let mid = ((h.start_s + h.end_s) / 2.0 * fps).round() as usize;
            assert_eq!(plan.requested.frames[mid], h.pose, "{}", h.label);
            let between = ((h.end_s + next.start_s) / 2.0 * fps).round() as usize;
            assert!(plan.requested.frames[between].0.iter().all(|v| *v < 0.3));
            gaps.push(((next.start_s - h.end_s) * 1e3).round() as i64);
        }
        gaps.sort();
        gaps.dedup();
        assert!(gaps.len() > 5, "rests all alike: {gaps:?}");
        let nothing = super::plan(
            &[0.0; CHANNEL_COUNT],
            &some_channels(),
            &PlanConfig::default(),
        );
        assert_eq!(nothing, Err(CalibrationError::NothingToExcite));
    }

    #[test]
    fn a_shifted_scaled_capture_aligns_at_its_lag_and_a_still_one_is_refused() {
        let plan = plan(&upper(), &some_channels(), &PlanConfig::default()).unwrap();
        let lead = 90; // 1.5 s at 60 Hz
        let mut capture = Trajectory::new(60.0);
        capture.frames = vec![Pose::default(); lead];
        capture.frames.extend(plan.requested.frames.iter().map(|p| {
            let mut q = *p;
            for v in q.0.iter_mut() {
                *v *= 0.6;
            }
            q
        }));
        let a = align(&plan, &capture, &[], &AlignConfig::default()).unwrap();
        assert!((a.lag_s - 1.5).abs() < 1e-9, "{a:?}");
        assert!(a.score > 0.99);
        let mut still = Trajectory::new(60.0);
        still.frames = vec![Pose::default(); capture.len()];
        let err = align(&plan, &still, &[], &AlignConfig::default()).unwrap_err();
        assert!(matches!(err, CalibrationError::Mismatch { .. }), "{err}");
        let mut slow = capture.clone();
        slow.frame_rate_hz = 30.0;
        assert!(matches!(
            align(&plan, &slow, &[], &AlignConfig::default()),
            Err(CalibrationError::Config(_))
        ));
    }

    /// A face that is exactly linear in the commands: the fit recovers a map under which it
    /// shows the requested poses, from a prior with its rows scaled wrong.
    #[test]
    fn on_a_linear_face_the_fit_makes_the_requested_poses() {
        let names: Vec<String> = (0..4).map(|i| format!("a{i}")).collect();
        let channels = some_channels();
        let mut w = vec![[0.0; CHANNEL_COUNT]; 4];
        for (k, c) in channels.iter().enumerate() {
            w[k][c.index()] = 1.0;
        }
        // The face: V_c = M_k − 0.1 for the actuator of channel c (the inverse of the map W = I,
        // b = 0.1, which the fit should find).
        let face = |m: &[f64]| -> Pose {
            let mut p = Pose::default();
            for (k, c) in channels.iter().enumerate() {
                p.set(*c, m[k] - 0.1);
            }
            p
        };
        let scaled: Vec<[f64; CHANNEL_COUNT]> = w
            .iter()
            .enumerate()
            .map(|(k, row)| row.map(|v| v * [0.6, 1.4, 0.8, 1.2][k]))
            .collect();
        let prior = Retargeting::new(names, scaled, vec![0.1; 4]).unwrap();
        let plan = plan(&upper(), &channels, &PlanConfig::default()).unwrap();
        let samples: Vec<HoldSample> = plan
            .holds
            .iter()
            .map(|h| {
                let commands = prior.apply(&h.pose).values;
                HoldSample {
                    label: h.label.clone(),
                    requested: h.pose,
                    captured: face(&commands),
                    commands,
                    frames: 10,
                }
            })
            .collect();
        let fit = fit(
            &prior,
            &samples,
            &[],
            &FitConfig::default(),
            plan.holds.len(),
        )
        .unwrap();
        for h in &plan.holds {
            let shown = face(&fit.retargeting.apply(&h.pose).values);
            for c in &channels {
                assert!(
                    (shown.get(*c) - h.pose.get(*c)).abs() < 0.02,
                    "{}: {} shown {}",
                    h.label,
                    c.arkit_name(),
                    shown.get(*c)
                );
            }
        }
        assert!(fit.unproducible.is_empty());
        assert!(fit.residuals.iter().all(|r| r.after <= r.before + 1e-9));
        // Too few holds is an error that says how many.
        let err = super::fit(&prior, &samples[..5], &[], &FitConfig::default(), 14).unwrap_err();
        assert!(err.to_string().contains("5 of 14 holds"), "{err}");
    }
}
