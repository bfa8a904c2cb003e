//! The run report (`sim.json`): per actuator and per cable, the time fractions of each flag, the
//! peaks, every episode, and tracking error and lag. Documented field by field in
//! `sim/REPORT.md`; the `version` field changes whenever a field changes meaning or goes away.

use serde::{Deserialize, Serialize};

use crate::config::SimConfig;

pub use crate::limit::{Limit, LimitMap, Subject};

/// Version of the report layout.
pub const REPORT_VERSION: u32 = 1;

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimReport {
    /// Report layout version ([`REPORT_VERSION`]).
    pub version: u32,
    /// Model name.
    pub model: String,
    /// Physics rate, Hz.
    pub step_hz: f64,
    /// Output (trajectory) frame rate, Hz.
    pub frame_rate_hz: f64,
    /// Time of the first frame, s.
    pub start_s: f64,
    /// First to last frame, s.
    pub duration_s: f64,
    /// Output frames.
    pub frames: usize,
    /// Physics steps over the recorded span (the settling phase excluded).
    pub steps: u64,
    /// The settings used.
    pub config: SimConfig,
    /// The jaw's motion.
    pub jaw: JawReport,
    /// One per actuator, model order.
    pub actuators: Vec<ActuatorReport>,
    /// One per cable, model order.
    pub cables: Vec<CableReport>,
}

/// A peak value and when it happened.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Peak {
    /// The value (absolute where the quantity has a sign).
    pub value: f64,
    /// When, s.
    pub time_s: f64,
}

/// A maximal stretch of time during which a flag was set (gaps shorter than
/// `config.episode_merge_gap_s` merged).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// First flagged instant, s.
    pub start_s: f64,
    /// End of the last flagged step (or frame), s.
    pub end_s: f64,
    /// `end_s − start_s`.
    pub duration_s: f64,
    /// The most extreme value during the episode; its quantity depends on the flag (see
    /// `sim/REPORT.md`).
    pub peak: f64,
}

/// Peaks of an actuator.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ActuatorPeaks {
    /// Largest |motor torque|, N·m.
    pub torque_nm: Peak,
    /// Largest utilisation |τ|/τ_max(ω).
    pub utilisation: Peak,
    /// Largest |speed|, rad/s.
    pub speed_rad_s: Peak,
    /// Largest |command − position|, rad.
    pub tracking_error_rad: Peak,
}

/// How well the output follows the host's command signal.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Tracking {
    /// RMS of command − position over all steps, rad.
    pub rms_error_rad: f64,
    /// The same in normalised command units (fraction of the command range).
    pub rms_error_normalised: f64,
    /// Delay of the position behind the command at the peak of their cross-correlation, ms
    /// (`null` when the command does not move).
    pub lag_ms: Option<f64>,
    /// The normalised cross-correlation at that delay, in [−1, 1].
    pub lag_correlation: Option<f64>,
}

/// One actuator's summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActuatorReport {
    /// Actuator name.
    pub name: String,
    /// How far ahead the host played the trajectory, s (the model's `command_lead_s`).
    #[serde(default)]
    pub command_lead_s: f64,
    /// Per actuator flag ([`Limit::of`]`(`[`Subject::Actuator`]`)`): the fraction of physics
    /// steps with the flag set, in [0, 1] (for [`Limit::CommandClamp`], of frames).
    pub fractions: LimitMap<f64>,
    /// Peaks.
    pub peaks: ActuatorPeaks,
    /// Tracking error and lag.
    pub tracking: Tracking,
    /// Per actuator flag: every episode, in time order.
    pub episodes: LimitMap<Vec<Episode>>,
    /// Per actuator flag: the longest episode (`null` when there is none).
    pub longest: LimitMap<Option<Episode>>,
}

/// One cable's summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CableReport {
    /// Cable name.
    pub name: String,
    /// The servo that winds it.
    pub actuator: String,
    /// The anchor it pulls.
    pub anchor: String,
    /// Maximum tension allowed, N.
    pub max_tension_n: f64,
    /// Per cable flag ([`Limit::of`]`(`[`Subject::Cable`]`)`): the fraction of physics steps
    /// with the flag set, in [0, 1].
    pub fractions: LimitMap<f64>,
    /// Largest tension, N.
    pub peak_tension: Peak,
    /// Mean tension, N.
    pub mean_tension_n: f64,
    /// Per cable flag: every episode, in time order.
    pub episodes: LimitMap<Vec<Episode>>,
    /// Per cable flag: the longest episode (`null` when there is none).
    pub longest: LimitMap<Option<Episode>>,
}

/// The jaw's motion over the run.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct JawReport {
    /// Smallest jaw angle, rad.
    pub min_angle_rad: f64,
    /// Largest jaw angle, rad.
    pub max_angle_rad: f64,
}

impl ActuatorReport {
    /// True when any of torque, speed or travel was ever flagged, or the command clamped.
    pub fn saturated(&self) -> bool {
        self.fractions.iter().any(|(_, f)| *f > 0.0)
    }
}

/// Builds episodes from a flag sampled on a uniform grid.
#[derive(Debug, Clone, Default)]
pub(crate) struct EpisodeTracker {
    open: Option<(u64, u64, f64)>,
    merge_gap: u64,
    count: u64,
    episodes: Vec<(u64, u64, f64)>,
}

impl EpisodeTracker {
    /// `merge_gap` samples of unflagged time or fewer join two episodes.
    pub(crate) fn new(merge_gap: u64) -> Self {
        EpisodeTracker {
            merge_gap,
            ..Default::default()
        }
    }

    /// Records sample `index` (strictly increasing) with its flag and its value for the peak.
    pub(crate) fn record(&mut self, index: u64, flagged: bool, value: f64) {
        if !flagged {
            return;
        }
        self.count += 1;
        match &mut self.open {
            Some((_, last, peak)) if index <= *last + self.merge_gap + 1 => {
                *last = index;
                if value > *peak {
                    *peak = value;
                }
            }
            open => {
                if let Some(done) = open.take() {
                    self.episodes.push(done);
                }
                *open = Some((index, index, value));
            }
        }
    }

    /// Flagged samples.
    pub(crate) fn count(&self) -> u64 {
        self.count
    }

    /// The episodes, with sample `i` covering `[origin + i·period, origin + (i+1)·period)`.
    pub(crate) fn finish(mut self, origin_s: f64, period_s: f64) -> Vec<Episode> {
        if let Some(done) = self.open.take() {
            self.episodes.push(done);
        }
        self.episodes
            .into_iter()
            .map(|(first, last, peak)| {
                let start_s = origin_s + first as f64 * period_s;
                let end_s = origin_s + (last + 1) as f64 * period_s;
                Episode {
                    start_s,
                    end_s,
                    duration_s: end_s - start_s,
                    peak,
                }
            })
            .collect()
    }
}

/// The longest of `episodes` (the first among equals).
pub(crate) fn longest(episodes: &[Episode]) -> Option<Episode> {
    episodes
        .iter()
        .copied()
        .fold(None, |best: Option<Episode>, e| match best {
            Some(b) if b.duration_s >= e.duration_s => Some(b),
            _ => Some(e),
        })
}

/// Delay (in samples, fractional) of `y` behind `x` at the peak of their cross-correlation over
/// lags `−max_lag/4 ..= max_lag` (a lead is seen too): for each lag, the Pearson correlation of
/// the overlapping parts (so a shorter overlap is not penalised), searched coarse-to-fine (every
/// `stride`-th sample and lag, then every lag near the best) and refined by a parabola through
/// the peak. Returns `(lag, correlation)`; `None` when either signal is constant.
pub(crate) fn lag_samples<X: Copy + Into<f64>, Y: Copy + Into<f64>>(
    x: &[X],
    y: &[Y],
    max_lag: usize,
    stride: usize,
) -> Option<(f64, f64)> {
    let len = x.len().min(y.len());
    if len < 8 {
        return None;
    }
    let (x, y) = (x.get(..len)?, y.get(..len)?);
    fn spread<T: Copy + Into<f64>>(s: &[T]) -> f64 {
        let (lo, hi) = s
            .iter()
            .map(|&v| v.into())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v: f64| {
                (l.min(v), h.max(v))
            });
        hi - lo
    }
    if spread(x) <= 1e-12 || spread(y) <= 1e-12 {
        return None;
    }
    let max_lag = max_lag.min(len / 2) as i64;
    let min_lag = -(max_lag / 4);
    let stride = stride.max(1);
    let corr = |lag: i64, step: usize| -> f64 {
        let (x0, y0) = if lag >= 0 {
            (0, lag as usize)
        } else {
            ((-lag) as usize, 0)
        };
        let count = len - lag.unsigned_abs() as usize;
        let (mut n, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let mut i = 0;
        while i < count {
            if let (Some(&a), Some(&b)) = (x.get(x0 + i), y.get(y0 + i)) {
                let (a, b): (f64, f64) = (a.into(), b.into());
                n += 1.0;
                sx += a;
                sy += b;
                sxx += a * a;
                syy += b * b;
                sxy += a * b;
            }
            i += step;
        }
        let vx = sxx - sx * sx / n;
        let vy = syy - sy * sy / n;
        if vx <= 0.0 || vy <= 0.0 {
            return f64::NEG_INFINITY;
        }
        (sxy - sx * sy / n) / (vx * vy).sqrt()
    };
    let mut best = (0i64, f64::NEG_INFINITY);
    let mut lag = min_lag;
    while lag <= max_lag {
        let c = corr(lag, stride);
        if c > best.1 {
            best = (lag, c);
        }
        lag += stride as i64;
    }
    let lo = (best.0 - stride as i64).max(min_lag);
    let hi = (best.0 + stride as i64).min(max_lag);
    let mut fine = (best.0, f64::NEG_INFINITY);
    for lag in lo..=hi {
        let c = corr(lag, 1);
        if c > fine.1 {
            fine = (lag, c);
        }
    }
    let (l, c0) = fine;
    if !c0.is_finite() {
        return None;
    }
    let mut offset = 0.0;
    if l > min_lag && l < max_lag {
        let (cm, cp) = (corr(l - 1, 1), corr(l + 1, 1));
        let denominator = cm - 2.0 * c0 + cp;
        if denominator < 0.0 && cm.is_finite() && cp.is_finite() {
            offset = (0.5 * (cm - cp) / denominator).clamp(-0.5, 0.5);
        }
    }
    Some((l as f64 + offset, c0.clamp(-1.0, 1.0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn episodes_merge_short_gaps_and_keep_peaks() {
        let mut t = EpisodeTracker::new(2);
        for (i, f, v) in [
            (0, true, 1.0),
            (1, true, 3.0),
            (3, false, 9.0),
            (4, true, 2.0),
            (9, true, 5.0),
        ] {
            t.record(i, f, v);
        }
        assert_eq!(t.count(), 4);
        let e = t.finish(10.0, 0.5);
        assert_eq!(e.len(), 2);
        assert_eq!((e[0].start_s, e[0].end_s, e[0].peak), (10.0, 12.5, 3.0));
        assert_eq!((e[1].start_s, e[1].end_s, e[1].peak), (14.5, 15.0, 5.0));
        assert_eq!(longest(&e), Some(e[0]));
        assert_eq!(longest(&[]), None);
    }

    #[test]
    fn lag_of_a_delayed_sine_is_found_to_a_fraction_of_a_sample() {
        let x: Vec<f64> = (0..4000)
            .map(|i| (i as f64 * 0.01).sin() + (i as f64 * 0.0037).cos())
            .collect();
        for delay in [0.0, 7.0, 37.3, 120.6] {
            let y: Vec<f64> = (0..4000)
                .map(|i| {
                    let t = i as f64 - delay;
                    (t * 0.01).sin() + (t * 0.0037).cos()
                })
                .collect();
            let (lag, c) = lag_samples(&x, &y, 250, 4).unwrap();
            assert!((lag - delay).abs() < 0.2, "delay {delay}: {lag}");
            assert!(c > 0.95);
        }
        assert_eq!(lag_samples(&[1.0; 100], &x[..100], 10, 1), None);
    }
}
