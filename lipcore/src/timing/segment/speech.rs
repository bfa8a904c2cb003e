//! Where the speech is: the utterance's extent and the silent gaps inside it.

use super::SegmentationConfig;
use super::features::{Features, percentile, smooth, to_db};

/// Where the speech is: its first and last frames (inclusive-exclusive) and the silent gaps
/// inside, as frame ranges; also the stretches of sound rejected as non-speech.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct SpeechMap {
    pub start: usize,
    pub end: usize,
    pub gaps: Vec<(usize, usize)>,
    /// Sound above the floor that is not speech (no voicing, not next to any): breaths,
    /// clicks, keyboard and mouse noise, as frame ranges.
    pub rejected: Vec<(usize, usize)>,
}

/// Stretches of frames above the edge threshold (from a 3-frame smoothed energy, so
/// pitch-period ripple and noise flicker do not cut them), tightened to their own frames
/// above it, kept when somewhere above the core threshold.
fn loud_regions(features: &Features, config: &SegmentationConfig) -> Vec<(usize, usize)> {
    let energy = &features.level_db;
    let peak = percentile(energy, config.peak_percentile);
    let floor = |k: usize| features.floor_db.get(k).copied().unwrap_or(peak);
    let edge = |k: usize| floor(k) + config.edge_margin_db;
    let core = |k: usize| {
        let f = floor(k);
        (f + config
            .speech_margin_db
            .max(config.speech_fraction * (peak - f)))
        .max(features.peak_db.get(k).copied().unwrap_or(peak) - config.background_db)
    };
    let mean_square: Vec<f64> = energy.iter().map(|&db| 10f64.powf(db / 10.0)).collect();
    let smoothed: Vec<f64> = smooth(&mean_square, 3).into_iter().map(to_db).collect();
    let fricative = sustained_frication(features, config);
    let mut regions: Vec<(usize, usize)> = Vec::new();
    let mut open: Option<usize> = None;
    for (k, &e) in smoothed.iter().enumerate() {
        match (e > edge(k) || fricative.get(k) == Some(&true), open) {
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
    // A flicker under the edge shorter than `min_gap` does not cut a stretch: a weak
    // fricative under noise hangs on to the vowel after it before the core test.
    let min_gap = features.frames(config.min_gap_s);
    let mut joined: Vec<(usize, usize)> = Vec::with_capacity(regions.len());
    for r in regions {
        match joined.last_mut() {
            Some(last) if r.0.saturating_sub(last.1) < min_gap => last.1 = r.1,
            _ => joined.push(r),
        }
    }
    let above = |k: usize, level: f64| energy.get(k).is_some_and(|&v| v > level);
    let strong: Vec<bool> = joined
        .iter()
        .map(|&(s, e)| (s..e).any(|k| above(k, core(k))))
        .collect();
    // A voiced stretch clearly out of the noise: its nucleus within `INSIDE_UNDER_PEAK_DB` of
    // the local speech level and `weak_nucleus_over_floor_db` over the floor (babble and
    // breaths, which the strong test keeps out, do not reach that far over it); under steady
    // noise, which holds no other voice, `INSIDE_OVER_STEADY_FLOOR_DB` over it.
    let min_voiced = features.frames(config.min_voiced_s);
    let over_floor = if features.steady_noise {
        INSIDE_OVER_STEADY_FLOOR_DB
    } else {
        config.weak_nucleus_over_floor_db
    };
    let nucleus = |k: usize| {
        let p = features.peak_db.get(k).copied().unwrap_or(peak);
        above(k, (p - INSIDE_UNDER_PEAK_DB).max(floor(k) + over_floor))
    };
    let clear_voiced = |s: usize, e: usize| {
        let v = features.voicing.get(s..e).unwrap_or_default();
        v.iter().filter(|&&x| x >= config.voicing_threshold).count() >= min_voiced
            && (s..e).any(nucleus)
    };
    let pause = features.frames(config.pause_min_s);
    let keep = inside_phrases(&joined, &strong, clear_voiced, pause);
    let tight = joined
        .into_iter()
        .zip(keep)
        .filter(|&(_, keep)| keep)
        .filter_map(|((s, e), _)| {
            let first = (s..e).find(|&k| above(k, edge(k)))?;
            let last = (s..e).rev().find(|&k| above(k, edge(k)))?;
            Some((first, last + 1))
        })
        .collect::<Vec<_>>();
    with_frication(tight, features, config)
}

/// How far under the local speech level a weak stretch inside a phrase may peak and still be
/// kept as speech ([`inside_phrases`]), dB: 咔哒's `ka` (see there) peaks 19 dB under it, a
/// breath between two phrases 40–45 dB; 20, 30 and 40 dB gave the same figures on the
/// development clips but for 40, which let breaths of the telephone-band SPPAS passages in.
const INSIDE_UNDER_PEAK_DB: f64 = 30.0;
/// Under steady noise, how far over the floor such a stretch must peak, dB: a telephone-band
/// sentence with noise at 15 dB SNR (FlexAligner's `SP01_001`, the noise added before the
/// band) lost its weak `yi` and `li`, 7 dB over the floor and 24 dB under the speech, and
/// two pauses took their place (white 23.5 / 224 → 11.5 / 39 ms, pink 26.5 / 219 →
/// 13.5 / 49 ms); 4 dB (the edge margin) gave the same, 8 dB kept the white noise's loss.
const INSIDE_OVER_STEADY_FLOOR_DB: f64 = 6.0;

/// Which stretches are kept: the `strong` ones, and a `clear_voiced` one between two strong
/// ones with gaps shorter than a pause (`pause` frames) on both sides. Such a stretch lies
/// inside a phrase, between two stop closures, and leaving it out would join the gaps around
/// it into one that reads as a pause: an unstressed syllable between two closures (咔哒's
/// `ka` in the SPPAS passage `p8`, telephone band, 19 dB under the speech level where the
/// strong test asks for 18) moved the comma's pause, and every syllable between, by a
/// phrase.
fn inside_phrases(
    regions: &[(usize, usize)],
    strong: &[bool],
    clear_voiced: impl Fn(usize, usize) -> bool,
    pause: usize,
) -> Vec<bool> {
    let strong_at = |i: usize| strong.get(i) == Some(&true);
    let tied = |i: usize| {
        let before = i
            .checked_sub(1)
            .and_then(|j| regions.get(j).map(|r| (j, r)));
        match (before, regions.get(i), regions.get(i + 1)) {
            (Some((j, a)), Some(r), Some(b)) => {
                strong_at(j)
                    && strong_at(i + 1)
                    && r.0.saturating_sub(a.1) < pause
                    && b.0.saturating_sub(r.1) < pause
                    && clear_voiced(r.0, r.1)
            }
            _ => false,
        }
    };
    (0..regions.len())
        .map(|i| strong_at(i) || tied(i))
        .collect()
}

/// Extends each stretch, before and after, over the frames where the high band stands above
/// its own floor by the edge margin (frication: a fricative or an aspirated release that
/// noise under 2.5 kHz hides from the whole signal's energy), up to its neighbours. Frication
/// extends speech but never starts it: a click or crackle is high-band sound too.
fn with_frication(
    regions: Vec<(usize, usize)>,
    features: &Features,
    config: &SegmentationConfig,
) -> Vec<(usize, usize)> {
    let sustained = sustained_frication(features, config);
    let frication = |k: usize| sustained.get(k) == Some(&true);
    let mut out: Vec<(usize, usize)> = Vec::with_capacity(regions.len());
    for &(mut s, e) in &regions {
        let floor = out.last().map_or(0, |p| p.1);
        while s > floor && frication(s - 1) {
            s -= 1;
        }
        out.push((s, e));
    }
    out
}

/// The frames of sustained frication: the high band at least the edge margin above its own
/// floor for [`SegmentationConfig::min_speech_s`] or longer (a fricative lasts 50–150 ms; a
/// click or a crackle of an old record is shorter).
fn sustained_frication(features: &Features, config: &SegmentationConfig) -> Vec<bool> {
    let min_run = features.frames(config.min_speech_s);
    let mut sustained = vec![false; features.high_snr_db.len()];
    let mut run_start = 0;
    for (k, &snr) in features
        .high_snr_db
        .iter()
        .chain([&f64::NEG_INFINITY])
        .enumerate()
    {
        // Only where the floor can hide a consonant from the whole signal's energy: with
        // more range than `masking_range_db` that energy shows it already.
        let masked = match (features.peak_db.get(k), features.floor_db.get(k)) {
            (Some(p), Some(f)) => p - f < config.masking_range_db,
            _ => false,
        };
        if snr > FRICATION_MARGIN_DB && masked {
            continue;
        }
        if k - run_start >= min_run
            && let Some(run) = sustained.get_mut(run_start..k)
        {
            run.fill(true);
        }
        run_start = k + 1;
    }
    sustained
}

/// A stretch's tail this far under the local speech level is not speech, dB (see
/// [`without_quiet_tails`]): 30 and 40 dB gave the same figures as 35 on the development
/// clips but for phrase ends 10 ms earlier at 30.
const QUIET_TAIL_UNDER_PEAK_DB: f64 = 35.0;
/// The shortest tail [`without_quiet_tails`] cuts, seconds: at 50 ms it cut into the quiet
/// ends of the SPPAS passages' vowels (phrase starts p90 75 → 88 ms), at 200 ms it cut as
/// much as at 100.
const QUIET_TAIL_MIN_S: f64 = 0.1;

/// Cuts each stretch after its last frame within [`QUIET_TAIL_UNDER_PEAK_DB`] of the local
/// speech level when what follows lasts [`QUIET_TAIL_MIN_S`] or more. In a quiet recording a
/// breath taken after a phrase stands 10–20 dB over the floor and joins the vowel's decay
/// into one stretch, and the phrase's last syllable ran on through it (the SPPAS passages,
/// telephone band, phrase ends p90 285 → 110 ms); so does a room's reverberant tail (RT60
/// 0.8 s, onsets p90 112 → 105 ms). A vowel's own decay falls that far in under 100 ms.
/// Under noise within 35 dB of the speech nothing is cut.
fn without_quiet_tails(stretches: &mut [(usize, usize)], features: &Features) {
    let min_tail = features.frames(QUIET_TAIL_MIN_S);
    let loud = |k: usize| match (features.level_db.get(k), features.peak_db.get(k)) {
        (Some(e), Some(p)) => *e > p - QUIET_TAIL_UNDER_PEAK_DB,
        _ => false,
    };
    for stretch in stretches.iter_mut() {
        if let Some(last) = (stretch.0..stretch.1).rev().find(|&k| loud(k))
            && stretch.1 - (last + 1) >= min_tail
        {
            stretch.1 = last + 1;
        }
    }
}

/// A voiced run holds above this fraction of [`SegmentationConfig::voicing_threshold`].
const HOLD: f64 = 0.75;

pub(super) fn speech_map(features: &Features, config: &SegmentationConfig) -> Option<SpeechMap> {
    let min_speech = features.frames(config.min_speech_s);
    let min_gap = features.frames(config.min_gap_s);
    let min_voiced = features.frames(config.min_voiced_s);
    let attach = features.frames(config.attach_s);
    let pause = features.frames(config.pause_min_s);
    // A dip under the edge that stays voiced is a weak stretch of speech (a nasal, a glide,
    // a vowel under noise), not silence: silence and stop closures are voiceless.
    let voiced_dip = |a: usize, b: usize| {
        let v = features.voicing.get(a..b).unwrap_or_default();
        let voiced = v.iter().filter(|&&x| x >= config.voicing_threshold).count();
        b - a < pause && 2 * voiced >= v.len().max(1)
    };
    let mut merged: Vec<(usize, usize)> = Vec::new();
    for run in loud_regions(features, config) {
        match merged.last_mut() {
            Some(last) if run.0.saturating_sub(last.1) < min_gap || voiced_dip(last.1, run.0) => {
                last.1 = run.1;
            }
            _ => merged.push(run),
        }
    }
    merged.retain(|&(s, e)| e - s >= min_speech);
    without_quiet_tails(&mut merged, features);
    // Speech holds voicing: a Mandarin syllable's nucleus is voiced. A stretch without is
    // speech only next to one with (a voiceless initial cut off by a closure, a devoiced
    // syllable); otherwise it is a breath, a click or noise.
    // A voiced run: `min_voiced` frames at the voicing threshold or, with `hold` under 1,
    // reaching the threshold and holding above `hold` of it (hysteresis: a rough or creaky
    // vowel, or a vowel under noise, flickers around the threshold).
    let voiced = |&(s, e): &(usize, usize), hold: f64| {
        let (mut run, mut reached) = (0, false);
        features.voicing.get(s..e).is_some_and(|v| {
            v.iter().any(|&x| {
                if x >= hold * config.voicing_threshold {
                    run += 1;
                    reached |= x >= config.voicing_threshold;
                } else {
                    (run, reached) = (0, false);
                }
                reached && run >= min_voiced
            })
        })
    };
    // Outside the voiced speech (before the first voiced stretch, after the last) sound must
    // be clearly voiced to be speech: that is where breaths and clicks are. Between two
    // voiced stretches a loud stretch that is voiced with hysteresis is speech too: there,
    // rejecting a vowel would make a pause of it and shift every boundary around it.
    let strict: Vec<bool> = merged.iter().map(|r| voiced(r, 1.0)).collect();
    let first = strict.iter().position(|&v| v);
    let last = strict.iter().rposition(|&v| v);
    let is_voiced: Vec<bool> = merged
        .iter()
        .enumerate()
        .map(|(i, r)| {
            strict.get(i) == Some(&true)
                || (first.is_some_and(|f| f < i) && last.is_some_and(|l| i < l) && voiced(r, HOLD))
        })
        .collect();
    let near_voiced = |i: usize| {
        let Some(&(s, e)) = merged.get(i) else {
            return false;
        };
        let before = i.checked_sub(1).is_some_and(|j| {
            is_voiced.get(j) == Some(&true) && merged.get(j).is_some_and(|p| s - p.1 <= attach)
        });
        let after = is_voiced.get(i + 1) == Some(&true)
            && merged.get(i + 1).is_some_and(|n| n.0 - e <= attach);
        before || after
    };
    let mut speech = Vec::with_capacity(merged.len());
    let mut voiced_speech = Vec::with_capacity(merged.len());
    let mut rejected = Vec::new();
    for (i, &run) in merged.iter().enumerate() {
        let v = is_voiced.get(i) == Some(&true);
        if v || near_voiced(i) {
            speech.push(run);
            voiced_speech.push(v);
        } else {
            rejected.push(run);
        }
    }
    let (start, end) = outer_edges(features, config, &speech, &voiced_speech)?;
    // Stretches wholly outside the utterance's edges are non-speech; one cut by an edge
    // begins or ends there.
    let speech: Vec<(usize, usize)> = speech
        .into_iter()
        .filter(|&(s, e)| e > start && s < end)
        .map(|(s, e)| (s.max(start), e.min(end)))
        .collect();
    let gaps = speech.windows(2).filter_map(|w| match w {
        [a, b] => Some((a.1, b.0)),
        _ => None,
    });
    Some(SpeechMap {
        start,
        end,
        gaps: gaps.collect(),
        rejected,
    })
}

/// The high band is frication when this far above its own floor, dB.
const FRICATION_MARGIN_DB: f64 = 3.0;

/// The utterance's first and last frames: the first speech stretch's start and the last's
/// end, but no further than [`OUTER_SLACK_S`] out from the first and last *strong* frames of
/// the whole speech: those [`OUTER_MARGIN_FACTOR`] times the edge margin over the floor and
/// within [`OUTER_UNDER_PEAK_DB`] of the local speech level, inside [`OUTER_NUCLEUS_S`] of
/// sound within [`OUTER_SUSTAINED_UNDER_PEAK_DB`] of it. Before and after the speech,
/// noise that fluctuates (babble) and a room's reverberant tail keep rising over the edge
/// margin and would join the speech; a weak initial, or a vowel's decay, outlasts its strong
/// part by less than that. Stretches before the slack (or after it) are left out whole: a
/// stretch of babble with no strong frame of its own, separated from the speech by a dip, is
/// not the utterance's start. `None` when there is no speech.
fn outer_edges(
    features: &Features,
    config: &SegmentationConfig,
    speech: &[(usize, usize)],
    voiced: &[bool],
) -> Option<(usize, usize)> {
    let speech = without_background_ends(features, speech, voiced);
    let (&first, &last) = speech.first().zip(speech.last())?;
    let slack = features.frames(OUTER_SLACK_S);
    let strong = |k: usize| match (
        features.level_db.get(k),
        features.floor_db.get(k),
        features.peak_db.get(k),
    ) {
        (Some(e), Some(f), Some(p)) => {
            *e > (f + OUTER_MARGIN_FACTOR * config.edge_margin_db).max(p - OUTER_UNDER_PEAK_DB)
                // Only for the few frames that pass the first condition.
                && sustained_db(features, k) > p - OUTER_SUSTAINED_UNDER_PEAK_DB
        }
        _ => false,
    };
    let frames = || speech.iter().flat_map(|&(s, e)| s..e);
    let Some(first_strong) = frames().find(|&k| strong(k)) else {
        return Some((first.0, last.1.max(first.0 + 1)));
    };
    let last_strong = frames().rev().find(|&k| strong(k)).unwrap_or(first_strong);
    let (first_strong, last_strong) =
        with_weak_nuclei(features, config, speech, first_strong, last_strong);
    // The utterance starts with the speech stretch that reaches into the slack before its
    // first strong frame (at the slack's start, or at the stretch's own start when later);
    // it ends likewise.
    let from = first_strong.saturating_sub(slack);
    let start = speech
        .iter()
        .find(|&&(_, e)| e > from)
        .map_or(first.0, |&(s, _)| s.max(from));
    let to = last_strong + 1 + slack;
    let end = speech
        .iter()
        .rev()
        .find(|&&(s, _)| s < to)
        .map_or(last.1, |&(_, e)| e.min(to));
    Some((start, end.max(start + 1)))
}

/// The first and last strong frames (see `outer_edges`) moved out over weak syllables beyond
/// them. A frame is a weak nucleus when it is voiced, at least
/// [`SegmentationConfig::weak_nucleus_over_floor_db`] over the noise floor, no more than
/// [`SegmentationConfig::weak_nucleus_under_peak_db`] under the local speech level, inside the
/// speech, and rises [`SegmentationConfig::weak_nucleus_rise_db`] or more out of the dip
/// between it and the frames already taken (a new nucleus after its consonant: the decay of
/// the last vowel and a room's reverberant tail only fall); the voiced frames right after it
/// (before it, at the start) go with it, and each must lie within [`OUTER_REFERENCE_S`] of the
/// last taken. A speaker's last syllable is often far weaker than the phrase's strong ones (a
/// low, creaky third tone 13–15 dB under the speech level, the phrase's declination), and
/// the strong frames, made to keep out other talkers and a noise's fluctuation, cut it off;
/// in a quiet recording it still lies 40 dB and more over the floor, where babble, which is
/// what sets the floor under it, does not reach. Where the noise is steady
/// ([`Features::steady_noise`]: hiss, hum, a fan; no other voices) a weak nucleus need only
/// stand as far over the floor as a strong frame must: under noise 10–15 dB under the
/// speech, nothing is 30 dB over the floor, and the weak last syllables were cut (FlexAligner's
/// `SP01_001` in pink noise at 15 dB SNR: 96 / 192 ms → 18 / 58 ms with the next rule too).
fn with_weak_nuclei(
    features: &Features,
    config: &SegmentationConfig,
    speech: &[(usize, usize)],
    first_strong: usize,
    last_strong: usize,
) -> (usize, usize) {
    let reach = features.frames(OUTER_REFERENCE_S);
    let flicker = features.frames(WEAK_FLICKER_S);
    let in_speech = |k: usize| speech.iter().any(|&(s, e)| s <= k && k < e);
    let over_floor = if features.steady_noise {
        OUTER_MARGIN_FACTOR * config.edge_margin_db
    } else {
        config.weak_nucleus_over_floor_db
    };
    let weak = |k: usize| match (
        features.level_db.get(k),
        features.floor_db.get(k),
        features.voicing.get(k),
        features.peak_db.get(k),
    ) {
        (Some(e), Some(f), Some(v), Some(p)) => {
            *v >= config.voicing_threshold
                && *e >= f + over_floor
                && *e >= p - config.weak_nucleus_under_peak_db
                && in_speech(k)
        }
        _ => false,
    };
    let db = |k: usize| {
        features
            .level_db
            .get(k)
            .copied()
            .unwrap_or(f64::NEG_INFINITY)
    };
    let extend = |from: usize, frames: &mut dyn Iterator<Item = usize>| {
        let (mut taken, mut dip) = (from, f64::INFINITY);
        for k in frames {
            if k.abs_diff(taken) > reach {
                break;
            }
            let continuing = k.abs_diff(taken) <= flicker && taken != from;
            if weak(k) && (continuing || db(k) >= dip + config.weak_nucleus_rise_db) {
                taken = k;
                dip = f64::INFINITY;
            } else {
                dip = dip.min(db(k));
            }
        }
        taken
    };
    let n = features.level_db.len();
    let last = extend(last_strong, &mut (last_strong + 1..n));
    let first = extend(first_strong, &mut (0..first_strong).rev());
    (first, last)
}

/// A weak nucleus goes on over a frame or two that fall out of it (its voicing or level
/// flickering under noise), seconds: within this of the last frame taken. Without it, a weak
/// last syllable in steady noise was taken only up to its first flicker (a synthetic one,
/// `a_weak_last_syllable_in_steady_noise_stays_in_the_utterance`: its last 80 ms cut).
/// 20 ms lets babble at 20 dB in a little (p90 29.0 → 29.6 ms); 10 ms changes nothing in
/// the degraded espeak-ng sweep, `chao1922` or the real read clips, and the telephone chunks
/// move by 1 ms (137.2 / 406.2 → 136.2 / 401.5).
const WEAK_FLICKER_S: f64 = 0.01;

/// The energy over the nucleus window ([`OUTER_NUCLEUS_S`]) centred on frame `k`, shrinking
/// at the clip's ends, dBFS: how loud the sound is over a vowel's length.
fn sustained_db(features: &Features, k: usize) -> f64 {
    let half = features.frames(OUTER_NUCLEUS_S) / 2;
    let lo = k.saturating_sub(half);
    let hi = (k + half + 1).min(features.level_db.len());
    let window = features.level_db.get(lo..hi).unwrap_or_default();
    let sum: f64 = window.iter().map(|&db| 10f64.powf(db / 10.0)).sum();
    to_db(sum / window.len().max(1) as f64)
}

/// The speech stretches without those at either end that are background: a voiced first
/// (or last) stretch whose loudest [`OUTER_NUCLEUS_S`] lies more than
/// [`OUTER_STRETCH_UNDER_DB`] under the loudest of the voiced speech within
/// [`OUTER_REFERENCE_S`] after (before) it, and that never holds [`OUTER_CLEAR_VOICED_S`] of
/// clear voicing ([`OUTER_CLEAR_VOICING`]), dropped one at a time while another remains.
/// Other talkers before or after the speech (babble at 10 dB SNR) lie 9–16 dB under the
/// speaker's first or last nucleus over a vowel's length, and a mixture of voices is clearly
/// periodic only for a few tens of ms; the speaker's own first and last syllables, cut from
/// the rest by a closure or a pause, lie within 6 dB of the syllables next to them on the
/// espeak-ng set, clean, in noise, band-limited or under a level ramp (and a weak one that is
/// clearly voiced for a vowel's length is kept). Compared with the speech next to it, not the
/// clip's loudest moment, so that a level ramp or a drift does not count; voiceless stretches
/// (an initial cut from its vowel) are never dropped. Nothing is dropped where the noise is
/// steady ([`Features::steady_noise`]): there is no other talker, and a weak last syllable
/// under noise lies as far under the speech next to it (10–12 dB) as babble does, and is no
/// more clearly voiced than babble's loudest moments.
fn without_background_ends<'a>(
    features: &Features,
    speech: &'a [(usize, usize)],
    voiced: &[bool],
) -> &'a [(usize, usize)] {
    let n = features.level_db.len();
    let loudest = |from: usize, to: usize| {
        (from..to.min(n))
            .map(|k| sustained_db(features, k))
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let reach = features.frames(OUTER_REFERENCE_S);
    let is_voiced = |i: usize| voiced.get(i) == Some(&true);
    // Whether stretch `i` is background against the voiced speech within `reach` of it,
    // after it (`after`) or before.
    let background = |i: usize, others: std::ops::Range<usize>, after: bool| {
        let Some(&(s, e)) = speech.get(i).filter(|_| is_voiced(i)) else {
            return false;
        };
        let (from, to) = if after {
            (e, e + reach)
        } else {
            (s.saturating_sub(reach), s)
        };
        let reference = others
            .filter(|&j| is_voiced(j))
            .filter_map(|j| speech.get(j))
            .filter(|r| r.0 < to && r.1 > from)
            .map(|r| loudest(r.0.max(from), r.1.min(to)))
            .fold(f64::NEG_INFINITY, f64::max);
        let clear = features.frames(OUTER_CLEAR_VOICED_S);
        let mut run = 0;
        let clearly_voiced = features.voicing.get(s..e).is_some_and(|v| {
            v.iter().any(|&x| {
                run = if x >= OUTER_CLEAR_VOICING { run + 1 } else { 0 };
                run >= clear
            })
        });
        !clearly_voiced && loudest(s, e) < reference - OUTER_STRETCH_UNDER_DB
    };
    if features.steady_noise {
        return speech;
    }
    let (mut lo, mut hi) = (0, speech.len());
    while lo + 1 < hi && background(lo, lo + 1..hi, true) {
        lo += 1;
    }
    while lo + 1 < hi && background(hi - 1, lo..hi - 1, false) {
        hi -= 1;
    }
    speech.get(lo..hi).unwrap_or(speech)
}

/// See `without_background_ends`: how far under the speech near it an end stretch is
/// background, dB …
const OUTER_STRETCH_UNDER_DB: f64 = 8.0;
/// … and how far from it that speech may be, seconds. An end stretch holding
/// [`OUTER_CLEAR_VOICED_S`] of voicing at [`OUTER_CLEAR_VOICING`] or more is the speaker's,
/// however weak (a mixture of other voices is that periodic only for a few tens of ms) …
const OUTER_REFERENCE_S: f64 = 0.4;
/// … seconds …
const OUTER_CLEAR_VOICED_S: f64 = 0.08;
/// … periodicity (0–1).
const OUTER_CLEAR_VOICING: f64 = 0.8;

/// See `outer_edges`: the margin over the floor of a strong frame, as a multiple of the edge
/// margin …
const OUTER_MARGIN_FACTOR: f64 = 2.0;
/// … how far under the local speech level it may be, dB …
const OUTER_UNDER_PEAK_DB: f64 = 15.0;
/// … and how far the utterance may reach out of its first and last strong frames, seconds.
const OUTER_SLACK_S: f64 = 0.1;
/// A strong frame is also inside a nucleus: its energy over this window (a vowel's length)
/// within [`OUTER_SUSTAINED_UNDER_PEAK_DB`] of the local speech level, seconds …
const OUTER_NUCLEUS_S: f64 = 0.1;
/// … dB. Other talkers 10 dB under the speech (in power over its syllables) lie some 14–16 dB
/// under its loudest 20 ms over a vowel's length, and reach within 15 dB of it only for a
/// moment; the speaker's own first and last nuclei lie a few dB under it over 100 ms. Set
/// from that, then checked on the degraded espeak-ng clips (`tests/timing_robustness.rs`):
/// babble at 10 dB SNR wants it low, the −18 → 0 dB level ramp high. While the local speech
/// level near the clip's edges came from a window the edge cut short, 13.5 dB was the only
/// value both would take (when it was set: babble p90 211 ms at 14 dB, 92 at 13.5; at 13 dB
/// the ramp lost one clip's first four syllables: p90 45 ms). With the full window there
/// (`adaptive_levels`), 12.5–13 dB give the same figures (babble at 10 dB 6.0 / 46 ms, the
/// ramp 4.7 / 12 ms), 13.25 and 13.5 dB let babble in again (p90 60 ms), 12 dB cuts the ramp
/// (14 ms): 13 dB.
const OUTER_SUSTAINED_UNDER_PEAK_DB: f64 = 13.0;
