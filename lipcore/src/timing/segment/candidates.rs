//! Boundary candidates: gaps, valleys, voicing changes, evenly spaced fallbacks and splits.

use super::SegmentationConfig;
use super::features::{Features, percentile};
use super::speech::SpeechMap;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Evidence {
    /// A silent gap, taken as a pause (the next syllable starts at its end) or, when
    /// `as_pause` is false, as a stop closure inside speech (the next syllable starts at its
    /// start). A gap shorter than [`SegmentationConfig::closure_max_s`] is offered both ways
    /// (a pause-length one read as a closure only before an obstruent, see `placement`).
    Gap {
        /// Whether this reading of the gap is a pause.
        as_pause: bool,
    },
    /// A valley of the low-band energy.
    Valley,
    /// A sharp fall of the high band against the low band inside voiced speech: the oral
    /// tract closing for a nasal or narrowing for a liquid (m n l r) between vowels. Only a
    /// boundary before such an onset may use it (see `programme.rs`), and swallowing it
    /// costs nothing: elsewhere the same fall is a vowel's formant moving.
    SonorantFall,
    /// No evidence: a fallback position.
    Fallback,
    /// No evidence: the middle of a stretch between two candidates, for a syllable the audio
    /// hides there (a weak initial under noise); using it costs something.
    Split,
}

/// A place a syllable boundary may go.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Candidate {
    /// Where the candidate is, for ordering and for telling which syllable swallows it
    /// (a gap's middle, a valley's lowest point), seconds.
    pub at_s: f64,
    /// Where a syllable ending here ends when it has no nasal coda: a gap's start, or where
    /// the energy falls fastest into the valley (the next consonant begins), seconds.
    pub end_s: f64,
    /// Where a syllable with a nasal coda (-n, -ng) ending here ends: a gap's start, or where
    /// the energy or spectrum rises fastest out of the valley (the coda is part of the
    /// valley; the next syllable begins where it ends), seconds.
    pub coda_end_s: f64,
    /// Where a syllable with a nasal coda ends here before a nasal or liquid onset (m n l r):
    /// the coda and the onset share the valley, and the boundary lies midway between the fall
    /// into it and the rise out of it, seconds.
    pub shared_end_s: f64,
    /// A gap's end: where the next syllable starts after a pause, seconds.
    pub gap_end_s: f64,
    /// Penalty for a syllable that swallows this candidate.
    pub swallow_penalty: f64,
    /// How clearly the audio marks a boundary here, 0–1 (for the syllables' confidence).
    pub strength: f64,
    /// Kind of evidence.
    pub evidence: Evidence,
}

impl Candidate {
    fn at(t: f64, evidence: Evidence, swallow_penalty: f64) -> Candidate {
        Candidate {
            at_s: t,
            end_s: t,
            coda_end_s: t,
            shared_end_s: t,
            gap_end_s: t,
            swallow_penalty,
            strength: super::assess::NO_EVIDENCE,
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

pub(super) fn candidates(
    features: &Features,
    map: &SpeechMap,
    mean_s: f64,
    config: &SegmentationConfig,
) -> Vec<Candidate> {
    let hop = features.hop_s;
    let time = |frame: usize| frame as f64 * hop;
    // A vowel-like peak (between which a valley lies, or where a sonorant's fall holds)
    // stands within `nucleus_margin_db` of the speech's median low-band level: the frication
    // or aspiration after a closure is not one.
    let nucleus_db = percentile(
        features.low_db.get(map.start..map.end).unwrap_or_default(),
        0.5,
    ) - config.nucleus_margin_db;
    let mut out = gaps(features, map, config);
    out.extend(valleys(features, map, nucleus_db, config));
    out.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    let voicing = voicing_breaks(features, map, &out, config);
    out.extend(voicing);
    out.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    // Both from the evidence so far: the fallbacks do not see the sonorant falls, nor these
    // the fallbacks.
    let sonorant = sonorant_falls(features, map, &out, nucleus_db, config);
    let fallbacks = fallbacks(&out, time(map.start), time(map.end), mean_s, hop, config);
    out.extend(fallbacks);
    out.extend(sonorant);
    out.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    let splits = splits(&out, time(map.start), time(map.end), mean_s, config);
    out.extend(splits);
    out.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    out
}

/// A split candidate in the middle of every stretch between neighbouring candidates (and the
/// speech's edges) at least [`SegmentationConfig::split_min_fraction`] mean syllables long:
/// where the audio shows no boundary but a syllable may still end, as when a weak initial
/// sinks under noise and two syllables share one visible nucleus. Using one costs
/// [`SegmentationConfig::split_cost`]; swallowing one costs nothing.
fn splits(
    out: &[Candidate],
    start_s: f64,
    end_s: f64,
    mean_s: f64,
    config: &SegmentationConfig,
) -> Vec<Candidate> {
    let min_s = config.split_min_fraction * mean_s;
    stretches(out, start_s, end_s)
        .into_iter()
        .filter(|&(from, to)| to - from >= min_s)
        .map(|(from, to)| Candidate::at(0.5 * (from + to), Evidence::Split, 0.0))
        .collect()
}

/// Where a nasal or liquid onset (m n l r) may begin between two vowels without a valley of
/// the low band: the murmur of m n keeps the low band as loud as the vowel (louder, often)
/// and l r keep most of it, but closing or narrowing the oral tract takes the upper formants
/// (F2–F3 and up, the high band) away. So the high band falls fast against the low band
/// while the low band holds and the voice goes on: the steepest point of that fall, at least
/// [`SegmentationConfig::sonorant_fall_db`] over [`SegmentationConfig::sonorant_fall_s`],
/// is a candidate, unless a gap, valley or voicing break already ends near it (within
/// [`SegmentationConfig::voicing_merge_s`]). The fallbacks are placed without these, so
/// nothing else changes.
fn sonorant_falls(
    features: &Features,
    map: &SpeechMap,
    existing: &[Candidate],
    nucleus_db: f64,
    config: &SegmentationConfig,
) -> Vec<Candidate> {
    let hop = features.hop_s;
    let low = &features.low_db;
    let high = &features.high_db;
    let half = features.frames(0.5 * config.sonorant_fall_s);
    let ratio = |k: usize| match (high.get(k), low.get(k)) {
        (Some(h), Some(l)) => h - l,
        _ => f64::NAN,
    };
    let voiced = |k: usize| voiced_at(features, config, k);
    // The fall of the ratio over the window centred on k, where the cue holds; else 0.
    let fall = |k: usize| -> f64 {
        let (Some(a), b) = (k.checked_sub(half), k + half) else {
            return 0.0;
        };
        if a < map.start || b >= map.end {
            return 0.0;
        }
        let drop = ratio(a) - ratio(b);
        let (Some(&la), Some(&lb), Some(&lk)) = (low.get(a), low.get(b), low.get(k)) else {
            return 0.0;
        };
        let holds = la - lb <= config.sonorant_low_drop_db
            && lk >= nucleus_db
            && lb >= nucleus_db
            && voiced(a)
            && voiced(k)
            && voiced(b);
        if holds && drop.is_finite() { drop } else { 0.0 }
    };
    let falls: Vec<f64> = (map.start..map.end).map(fall).collect();
    let at = |k: usize| {
        k.checked_sub(map.start)
            .and_then(|i| falls.get(i))
            .copied()
            .unwrap_or(0.0)
    };
    let ends = Ends::of(existing);
    let mut out = Vec::new();
    for k in map.start..map.end {
        let v = at(k);
        if v < config.sonorant_fall_db {
            continue;
        }
        // The steepest point within the window on either side (the first of equal ones).
        let lo = k.saturating_sub(half).max(map.start);
        let hi = (k + half).min(map.end.saturating_sub(1));
        let peak = (lo..=hi).all(|j| at(j) < v || (at(j) == v && j >= k));
        if !peak {
            continue;
        }
        let t = k as f64 * hop;
        if ends.near(t, config.voicing_merge_s) {
            continue;
        }
        out.push(Candidate {
            strength: (v / super::assess::CLEAR_VALLEY_DB).clamp(0.3, 1.0),
            ..Candidate::at(t, Evidence::SonorantFall, 0.0)
        });
    }
    out
}

/// Where candidates end, in order: what a new candidate near one would only repeat.
struct Ends(Vec<f64>);

impl Ends {
    fn of(candidates: &[Candidate]) -> Ends {
        let mut ends: Vec<f64> = candidates.iter().map(|c| c.end_s).collect();
        ends.sort_by(f64::total_cmp);
        Ends(ends)
    }

    /// Whether a candidate ends within `within_s` of `t` (`|end − t| ≤ within_s`).
    fn near(&self, t: f64, within_s: f64) -> bool {
        // From the first end that can be near (twice the distance, so rounding cannot skip
        // one), the exact test.
        let from = self.0.partition_point(|&e| e < t - 2.0 * within_s);
        self.0
            .get(from..)
            .unwrap_or_default()
            .iter()
            .take_while(|&&e| e <= t + 2.0 * within_s)
            .any(|&e| (e - t).abs() <= within_s)
    }
}

/// Whether frame `k` is voiced ([`SegmentationConfig::voicing_threshold`]); a frame past the
/// end is not.
fn voiced_at(features: &Features, config: &SegmentationConfig, k: usize) -> bool {
    features
        .voicing
        .get(k)
        .is_some_and(|&v| v >= config.voicing_threshold)
}

/// Every gap, as a pause and (when it may be one) as a closure.
fn gaps(features: &Features, map: &SpeechMap, config: &SegmentationConfig) -> Vec<Candidate> {
    let time = |frame: usize| frame as f64 * features.hop_s;
    let mut out: Vec<Candidate> = Vec::new();
    for &(gs, ge) in &map.gaps {
        let length_s = time(ge) - time(gs);
        let penalty = if length_s >= config.pause_min_s {
            config.pause_penalty
        } else {
            config.gap_penalty
        };
        // A pause-length gap may be a closure and a consonant the noise hides only where the
        // noise floor is within `masking_range_db` of the speech around it.
        let mid = (gs + ge) / 2;
        let range_db = match (features.peak_db.get(mid), features.floor_db.get(mid)) {
            (Some(p), Some(f)) => p - f,
            _ => f64::INFINITY,
        };
        let closure = length_s < config.pause_min_s
            || (length_s < config.closure_max_s && range_db < config.masking_range_db);
        let readings: &[bool] = if closure { &[false, true] } else { &[true] };
        for &as_pause in readings {
            out.push(Candidate {
                at_s: 0.5 * (time(gs) + time(ge)),
                end_s: time(gs),
                coda_end_s: time(gs),
                shared_end_s: time(gs),
                gap_end_s: time(ge),
                swallow_penalty: penalty,
                strength: 1.0,
                evidence: Evidence::Gap { as_pause },
            });
        }
    }
    out
}

/// Valleys of the low band inside each stretch of speech between gaps.
fn valleys(
    features: &Features,
    map: &SpeechMap,
    nucleus_db: f64,
    config: &SegmentationConfig,
) -> Vec<Candidate> {
    let hop = features.hop_s;
    let time = |frame: usize| frame as f64 * hop;
    let mut out: Vec<Candidate> = Vec::new();
    let low = &features.low_db;
    let high = &features.high_db;
    let fade = features.frames(FADE_S);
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
    // A valley lies between two vowel-like peaks (at `nucleus_db` or more).
    for (from, to) in stretches {
        let peaks: Vec<usize> = extrema(low, from, to, config.valley_min_db)
            .into_iter()
            .filter(|&(k, is_peak)| is_peak && low.get(k).is_some_and(|&v| v >= nucleus_db))
            .map(|(k, _)| k)
            .collect();
        let peaks = without_ripples(low, peaks);
        for (&left, &right) in peaks.iter().zip(peaks.iter().skip(1)) {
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
            // The next consonant begins where the energy falls fastest into the valley, or
            // where it has fallen halfway there (in dB) when that is [`FADE_S`] or more later:
            // a vowel that fades before its closure, whose steepest fall is the fade's; the
            // consonant begins where the fade ends.
            let steepest = (left + 1..=k)
                .min_by(|&a, &b| slope(low, a).total_cmp(&slope(low, b)))
                .unwrap_or(k);
            let halfway = halfway_down(low, left, k).unwrap_or(steepest);
            let descent = if halfway >= steepest + fade {
                halfway
            } else {
                steepest
            };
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
                shared_end_s: 0.5 * (time(descent) + time(rise.max(descent))),
                gap_end_s: time(descent),
                swallow_penalty: config.valley_penalty_per_db * depth,
                strength: (depth / super::assess::CLEAR_VALLEY_DB).clamp(0.3, 1.0),
                evidence: Evidence::Valley,
            });
        }
    }
    out
}

/// A voiceless stretch between two voiced ones inside the speech: a voiceless initial (the
/// stops b d g p t k, the fricatives and affricates f s sh x h z zh j c ch q), which begins
/// where the voicing of the vowel before it stops. Robust where noise fills the energy
/// valleys; skipped where a gap or valley already marks the boundary nearby.
fn voicing_breaks(
    features: &Features,
    map: &SpeechMap,
    existing: &[Candidate],
    config: &SegmentationConfig,
) -> Vec<Candidate> {
    let hop = features.hop_s;
    let voiced = |k: usize| voiced_at(features, config, k);
    let min_run = features.frames(config.min_voiced_s);
    let min_break = features.frames(config.min_voicing_break_s);
    let ends = Ends::of(existing);
    let mut out = Vec::new();
    // Voiced runs of at least `min_run` frames, in order.
    let mut runs: Vec<(usize, usize)> = Vec::new();
    let mut open: Option<usize> = None;
    for k in map.start..=map.end {
        match (k < map.end && voiced(k), open) {
            (true, None) => open = Some(k),
            (false, Some(s)) => {
                if k - s >= min_run {
                    runs.push((s, k));
                }
                open = None;
            }
            _ => {}
        }
    }
    for (&(_, offset), &(onset, _)) in runs.iter().zip(runs.iter().skip(1)) {
        if onset - offset < min_break {
            continue;
        }
        let end_s = offset as f64 * hop;
        if ends.near(end_s, config.voicing_merge_s) {
            continue;
        }
        out.push(Candidate {
            at_s: 0.5 * (offset + onset) as f64 * hop,
            end_s,
            coda_end_s: end_s,
            shared_end_s: end_s,
            gap_end_s: end_s,
            swallow_penalty: config.voicing_break_penalty,
            strength: 0.8,
            evidence: Evidence::Valley,
        });
    }
    out
}

/// The stretches of speech without a candidate, `(from, to)` seconds: from `start_s`, or where
/// the previous candidate lets the next syllable start, to where the next candidate (or
/// `end_s`) lets the syllable before it end. `out` sorted by position.
fn stretches(out: &[Candidate], start_s: f64, end_s: f64) -> Vec<(f64, f64)> {
    let mut previous = start_s;
    out.iter()
        .map(|c| (c.end_s.min(c.coda_end_s), c.gap_end_s.max(c.coda_end_s)))
        .chain(std::iter::once((end_s, end_s)))
        .map(|(end_s, restart_s)| {
            let stretch = (previous, end_s);
            previous = previous.max(restart_s);
            stretch
        })
        .collect()
}

/// Evenly spaced fallback candidates where there is no candidate for a while.
fn fallbacks(
    out: &[Candidate],
    start_s: f64,
    end_s: f64,
    mean_s: f64,
    hop: f64,
    config: &SegmentationConfig,
) -> Vec<Candidate> {
    let spacing = (config.fallback_spacing_fraction * mean_s).max(hop);
    let mut fallbacks = Vec::new();
    for (from, to) in stretches(out, start_s, end_s) {
        let span = to - from;
        let count = (span / spacing).floor() as usize;
        for m in 1..count {
            let t = from + span * m as f64 / count as f64;
            fallbacks.push(Candidate::at(t, Evidence::Fallback, 0.0));
        }
    }
    fallbacks
}

/// A fall into a valley that reaches halfway this much after its steepest point is a fade,
/// seconds (see `candidates`).
const FADE_S: f64 = 0.01;

/// A peak this much quieter than both its neighbours …
const RIPPLE_UNDER_DB: f64 = 6.0;
/// … that rises less than this above the lower of the valleys around it is a ripple inside
/// one valley (a stop's voice bar, a creak), not a nucleus, dB.
const RIPPLE_PROMINENCE_DB: f64 = 4.0;

/// The peaks of `values` that are nuclei: a small peak deep inside a valley (far under the
/// nuclei on both sides, barely over the valley around it) would split one consonant's
/// valley into two shallow ones, each too shallow to mark the boundary. Removed one at a
/// time, lowest first.
fn without_ripples(values: &[f64], mut peaks: Vec<usize>) -> Vec<usize> {
    let at = |k: usize| values.get(k).copied().unwrap_or(f64::NEG_INFINITY);
    let floor_between = |a: usize, b: usize| {
        values
            .get(a..=b)
            .unwrap_or_default()
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    };
    loop {
        let ripple = peaks
            .windows(3)
            .enumerate()
            .filter_map(|(i, w)| {
                let &[l, p, r] = w else { return None };
                let prominence = at(p) - floor_between(l, p).min(floor_between(p, r));
                let under = at(l).min(at(r)) - at(p);
                (under >= RIPPLE_UNDER_DB && prominence < RIPPLE_PROMINENCE_DB)
                    .then_some((i + 1, at(p)))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match ripple {
            Some((i, _)) => {
                peaks.remove(i);
            }
            None => return peaks,
        }
    }
}

/// The last frame in `from..to` (falling from the peak at `from` to the valley at `to`)
/// still above the level halfway (in dB) between them: where the vowel's energy ends and
/// the consonant begins.
fn halfway_down(values: &[f64], from: usize, to: usize) -> Option<usize> {
    let (&top, &bottom) = (values.get(from)?, values.get(to)?);
    let half = 0.5 * (top + bottom);
    (from..to)
        .rev()
        .find(|&k| values.get(k).is_some_and(|&v| v >= half))
        .map(|k| k + 1)
}
