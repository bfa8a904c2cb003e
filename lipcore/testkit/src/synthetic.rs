//! Synthetic raw captures of repeated pronunciations, made from a finished viseme library: each
//! viseme's cycle repeated with random durations and amplitudes, rest gaps, transitions to
//! and from rest, tracking noise and tremor, lost-tracking rows, at 30 or 60 Hz on a 60 FPS
//! timecode, written as Live Link Face CSV text in the shapes real exports have. Used by the
//! library build tests and benchmark, and by the application's `visemes build` test.

use std::fmt::Write as _;

use lipcore::blendshape::{CHANNEL_COUNT, Channel, LIVE_LINK_COLUMNS, Pose};
use lipcore::livelink::format_timecode;

/// The generator [`Settings::random`] and [`make_capture`] draw from.
pub use crate::rng::Rng;

/// How one synthetic capture is made.
#[derive(Debug, Clone)]
pub struct Settings {
    /// Length of the capture, s.
    pub seconds: f64,
    /// 30 or 60.
    pub rate_hz: u32,
    /// Each repetition's duration is the cycle's 1 s × a factor in this range.
    pub duration: (f64, f64),
    /// Amplitude factor about rest.
    pub amplitude: (f64, f64),
    /// Rest between repetitions, s.
    pub gap: (f64, f64),
    /// Transition from rest into the cycle and from the cycle back to rest, s (0: a jump).
    pub transition: (f64, f64),
    /// Standard deviation of white tracking noise.
    pub noise: f64,
    /// Tremor amplitude.
    pub tremor: f64,
    /// Tremor frequency range, Hz.
    pub tremor_hz: (f64, f64),
    /// Lost-tracking bursts per minute.
    pub lost_per_min: f64,
    /// Length range of a lost-tracking burst, frames.
    pub lost_frames: (usize, usize),
    /// Offset of the rest pose from the library's, per channel (uniform ±).
    pub rest_jitter: f64,
    /// First timecode, s of the day.
    pub start_s: f64,
    /// Write 52 columns (no head/eye rotations) instead of 61.
    pub arkit_52: bool,
    /// Spell the header `BlendShapeCount`.
    pub capital_s: bool,
}

impl Settings {
    /// Random settings over a wide range.
    pub fn random(rng: &mut Rng, seconds: f64) -> Settings {
        let d_lo = rng.range(0.5, 1.0);
        let a_lo = rng.range(0.7, 0.95);
        let g_lo = rng.range(0.1, 0.6);
        let t_hi = rng.range(0.0, 0.2);
        Settings {
            seconds,
            rate_hz: if rng.chance(0.5) { 30 } else { 60 },
            duration: (d_lo, d_lo + rng.range(0.2, 0.9)),
            amplitude: (a_lo, 2.0 - a_lo),
            gap: (g_lo, g_lo + rng.range(0.1, 1.0)),
            transition: (0.0, t_hi),
            noise: rng.range(0.0, 0.015),
            tremor: rng.range(0.0, 0.015),
            tremor_hz: (3.0, 9.0),
            lost_per_min: rng.range(0.0, 6.0),
            lost_frames: (1, 30),
            rest_jitter: rng.range(0.0, 0.02),
            start_s: if rng.chance(0.3) {
                86_400.0 - rng.range(0.0, 30.0)
            } else {
                rng.range(0.0, 80_000.0)
            },
            arkit_52: rng.chance(0.3),
            capital_s: rng.chance(0.5),
        }
    }
}

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    0.5 - 0.5 * (std::f64::consts::PI * x).cos()
}

/// The cycle (uniform in τ) sampled at `tau`.
fn sample(cycle: &[Pose], tau: f64) -> Pose {
    let n = cycle.len();
    let x = tau.clamp(0.0, 1.0) * (n - 1) as f64;
    let i = (x.floor() as usize).min(n - 1);
    match cycle.get(i + 1) {
        Some(b) => cycle[i].lerp(b, x - i as f64),
        None => cycle[i],
    }
}

/// One stretch of a synthetic capture's timeline.
enum Piece {
    Rest,
    Into { to: Pose },
    Cycle { amp: f64 },
    Out { from: Pose },
}

/// `p` scaled by `amp` about `rest`, clamped to `[0, 1]`.
fn scaled(p: &Pose, rest: &Pose, amp: f64) -> Pose {
    let mut out = Pose::ZERO;
    for c in 0..CHANNEL_COUNT {
        out.0[c] = (rest.0[c] + amp * (p.0[c] - rest.0[c])).clamp(0.0, 1.0);
    }
    out
}

/// The timeline of pieces `(start_s, end_s, piece)`: rest, then repetitions of the cycle with
/// their transitions and rest gaps until `settings.seconds`.
fn pieces(
    cycle: &[Pose],
    rest: &Pose,
    settings: &Settings,
    rng: &mut Rng,
) -> Vec<(f64, f64, Piece)> {
    let mut pieces: Vec<(f64, f64, Piece)> = Vec::new();
    let mut t = rng.range(0.2, 1.0);
    pieces.push((0.0, t, Piece::Rest));
    while t < settings.seconds {
        let amp = rng.range(settings.amplitude.0, settings.amplitude.1);
        let ti = rng.range(settings.transition.0, settings.transition.1);
        let to = scaled(&cycle[0], rest, amp);
        pieces.push((t, t + ti, Piece::Into { to }));
        t += ti;
        let d = rng.range(settings.duration.0, settings.duration.1);
        pieces.push((t, t + d, Piece::Cycle { amp }));
        t += d;
        let to = rng.range(settings.transition.0, settings.transition.1);
        let from = scaled(&cycle[cycle.len() - 1], rest, amp);
        pieces.push((t, t + to, Piece::Out { from }));
        t += to;
        let g = rng.range(settings.gap.0, settings.gap.1);
        pieces.push((t, t + g, Piece::Rest));
        t += g;
    }
    pieces
}

/// Which of `frames` rows lost tracking: `settings.lost_per_min` bursts at random places.
fn lost_rows(settings: &Settings, frames: usize, rng: &mut Rng) -> Vec<bool> {
    let mut lost = vec![false; frames];
    let bursts = (settings.lost_per_min * settings.seconds / 60.0).round() as usize;
    for _ in 0..bursts {
        let at = (rng.unit() * frames as f64) as usize;
        let len = settings.lost_frames.0
            + (rng.unit() * (settings.lost_frames.1 - settings.lost_frames.0 + 1) as f64) as usize;
        for l in lost.iter_mut().skip(at).take(len) {
            *l = true;
        }
    }
    lost
}

/// A Live Link Face CSV of `cycle` repeated about `rest` as `settings` say, drawn from `rng`:
/// the clean signal built per output frame directly, then noise and tremor.
pub fn make_capture(cycle: &[Pose], rest: &Pose, settings: &Settings, rng: &mut Rng) -> String {
    make_timed_capture(cycle, rest, settings, rng).0
}

/// [`make_capture`] with the truth: the capture's text and where each repetition of the cycle
/// lies on its timeline, `(start_s, end_s)` from the capture's first row (the same draws, so
/// the text is the one [`make_capture`] makes).
pub fn make_timed_capture(
    cycle: &[Pose],
    rest: &Pose,
    settings: &Settings,
    rng: &mut Rng,
) -> (String, Vec<(f64, f64)>) {
    // A cycle without lip motion (the published V2_F) is a face that does not move: repeating
    // it is holding its pose, not jumping between it and the rest pose.
    let still = Channel::ALL.into_iter().all(|c| {
        let (lo, hi) = cycle
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                (l.min(p.get(c)), h.max(p.get(c)))
            });
        hi - lo < 0.01
    });
    let mut rest = match (still, cycle.first()) {
        (true, Some(pose)) => *pose,
        _ => *rest,
    };
    for v in rest.0.iter_mut() {
        *v = (*v + rng.range(-settings.rest_jitter, settings.rest_jitter)).clamp(0.0, 1.0);
    }
    let pieces = pieces(cycle, &rest, settings, rng);
    let spans = pieces
        .iter()
        .filter(|p| matches!(p.2, Piece::Cycle { .. }))
        .map(|p| (p.0, p.1))
        .collect();
    let rate = settings.rate_hz as f64;
    let frames = (settings.seconds * rate) as usize;
    // Tremor: one sinusoid per channel, random phase, one frequency.
    let f_tremor = rng.range(settings.tremor_hz.0, settings.tremor_hz.1);
    let phases: Vec<f64> = (0..CHANNEL_COUNT)
        .map(|_| rng.range(0.0, std::f64::consts::TAU))
        .collect();
    let lost = lost_rows(settings, frames, rng);
    let columns: Vec<&str> = if settings.arkit_52 {
        LIVE_LINK_COLUMNS[..52].to_vec()
    } else {
        LIVE_LINK_COLUMNS.to_vec()
    };
    let lip: Vec<Option<Channel>> = columns.iter().map(|c| Channel::from_name(c)).collect();
    let mut out = String::new();
    out.push_str(if settings.capital_s {
        "Timecode,BlendShapeCount"
    } else {
        "Timecode,BlendshapeCount"
    });
    for c in &columns {
        out.push(',');
        out.push_str(c);
    }
    out.push('\n');
    let mut k = 0usize;
    for (i, &is_lost) in lost.iter().enumerate() {
        let t = i as f64 / rate;
        while k + 1 < pieces.len() && pieces[k].1 <= t {
            k += 1;
        }
        let (s, e, piece) = &pieces[k];
        let x = if e > s { (t - s) / (e - s) } else { 1.0 };
        let clean = match piece {
            Piece::Rest => rest,
            Piece::Into { to } => rest.lerp(to, smoothstep(x)),
            Piece::Out { from } => from.lerp(&rest, smoothstep(x)),
            Piece::Cycle { amp } => scaled(&sample(cycle, x), &rest, *amp),
        };
        let tc = format_timecode((settings.start_s + t).rem_euclid(86_400.0), 60.0);
        if is_lost {
            let _ = writeln!(out, "{tc},0");
            continue;
        }
        let _ = write!(out, "{tc},{}", columns.len());
        for ch in &lip {
            match ch {
                Some(c) => {
                    let v = clean.get(*c)
                        + settings.noise * rng.normal()
                        + settings.tremor
                            * (std::f64::consts::TAU * f_tremor * t + phases[c.index()]).sin();
                    let _ = write!(out, ",{:.6}", v.clamp(0.0, 1.0));
                }
                None => out.push_str(",0.0"),
            }
        }
        out.push('\n');
    }
    (out, spans)
}

/// The `n` channels with the largest range over `cycle`, most active first.
pub fn most_active(cycle: &[Pose], n: usize) -> Vec<Channel> {
    let mut ranked: Vec<(f64, Channel)> = Channel::ALL
        .into_iter()
        .map(|c| {
            let (lo, hi) = cycle
                .iter()
                .map(|p| p.get(c))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                    (l.min(v), h.max(v))
                });
            (hi - lo, c)
        })
        .collect();
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    ranked.into_iter().take(n).map(|(_, c)| c).collect()
}

/// Mean PCC and RMSE of `built` against `source` over `channels` (equal lengths; the source is
/// resampled to the built length if not).
pub fn recovery(built: &[Pose], source: &[Pose], channels: &[Channel]) -> (f64, f64) {
    let n = built.len();
    let src: Vec<Pose> = (0..n)
        .map(|i| sample(source, i as f64 / (n - 1).max(1) as f64))
        .collect();
    let mut pcc_sum = 0.0;
    let mut se = 0.0;
    for &c in channels {
        let x: Vec<f64> = built.iter().map(|p| p.get(c)).collect();
        let y: Vec<f64> = src.iter().map(|p| p.get(c)).collect();
        let (mx, my) = (
            x.iter().sum::<f64>() / n as f64,
            y.iter().sum::<f64>() / n as f64,
        );
        let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
        for (a, b) in x.iter().zip(&y) {
            sxy += (a - mx) * (b - my);
            sxx += (a - mx) * (a - mx);
            syy += (b - my) * (b - my);
            se += (a - b) * (a - b);
        }
        pcc_sum += if sxx > 0.0 && syy > 0.0 {
            sxy / (sxx * syy).sqrt()
        } else {
            0.0
        };
    }
    (
        pcc_sum / channels.len() as f64,
        (se / (channels.len() * n) as f64).sqrt(),
    )
}

/// The part of `source` a capture can identify: without the leading and trailing frames that
/// sit at `rest` (every one of `channels` within `tolerance`), since in a capture those are
/// indistinguishable from the rest between repetitions. Returns the cycle unchanged when it
/// has no such frames.
pub fn identifiable(
    source: &[Pose],
    rest: &Pose,
    channels: &[Channel],
    tolerance: f64,
) -> Vec<Pose> {
    let at_rest = |p: &Pose| {
        channels
            .iter()
            .all(|&c| (p.get(c) - rest.get(c)).abs() <= tolerance)
    };
    let first = source.iter().position(|p| !at_rest(p)).unwrap_or(0);
    let last = source
        .iter()
        .rposition(|p| !at_rest(p))
        .unwrap_or(source.len() - 1);
    // Keep the last rest frame before the motion and the first after it: the motion starts
    // from there.
    let (first, last) = (first.saturating_sub(1), (last + 1).min(source.len() - 1));
    source[first..=last].to_vec()
}
