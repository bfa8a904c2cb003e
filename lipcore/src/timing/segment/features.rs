//! Frame features: band energies, voicing and the adaptive noise floor.

use super::SegmentationConfig;
use crate::audio::Audio;

/// Frame features of a clip (see the module documentation), one value per hop.
#[derive(Debug, Clone, PartialEq)]
pub struct Features {
    /// Hop between frames, seconds; frame `k` covers `[k·hop_s, (k+1)·hop_s)`.
    pub hop_s: f64,
    /// The level of each frame that the speech map reads, dBFS: its mean-square energy; or,
    /// where the noise is steady ([`Features::steady_noise`]) and the local speech level
    /// ([`Features::peak_db`]) lies within 30 dB (`BAND_LEVEL_RANGE_DB`) of the floor, the
    /// floor plus the low band's SNR over its own noise when that is more. Noise over the
    /// whole band hides what the low band still shows clearly: white noise puts 7/8 of its
    /// power above 1 kHz, where a vowel has little, so at 10 dB SNR a weak vowel lies 2–8 dB
    /// over the whole signal's floor and 10–15 dB over the low band's.
    pub level_db: Vec<f64>,
    /// Low-band energy, smoothed over [`SegmentationConfig::valley_window_s`], dBFS.
    pub low_db: Vec<f64>,
    /// High-band energy, smoothed like `low_db`, dBFS. Under steady noise
    /// ([`Features::steady_noise`]) the band's own noise power is subtracted from it,
    /// floored at a tenth of that power (`HIGH_SUBTRACTION_FLOOR`): white and pink noise fill
    /// the high band of a vowel at the SNRs of real recordings (15 dB over the whole band
    /// leaves 0 dB or less above 2.5 kHz), and the upper formants' fall into a nasal or liquid
    /// (the sonorant-fall candidates) and a nasal coda's rise out of its valley would drown in
    /// it.
    pub high_db: Vec<f64>,
    /// Periodicity (0–1) of the low band: near 1 in voiced speech, low in noise, breaths,
    /// clicks and voiceless consonants.
    pub voicing: Vec<f64>,
    /// The local noise floor of the whole signal's energy (the quietest 20 ms within
    /// [`SegmentationConfig::floor_window_s`]), dBFS.
    pub floor_db: Vec<f64>,
    /// The high band's energy over 15 ms against its own noise floor (its mean over the
    /// frames at the floor of the whole signal, see `band_noise`), dB: frication shows there
    /// where the whole signal's energy does not rise above its floor (noise under 2.5 kHz, a
    /// weak fricative).
    pub high_snr_db: Vec<f64>,
    /// The local speech level: the loudest 20 ms within
    /// [`SegmentationConfig::level_window_s`] (centred, or wholly inside the clip near its
    /// start and end), dBFS.
    pub peak_db: Vec<f64>,
    /// Whether the recording's noise is steady: its typical level (the quietest tenth of its
    /// 100 ms stretches) within 3 dB of its quietest 20 ms, and audible (not
    /// digital silence). Hiss, hum, a fan, white or pink noise are steady; babble, other
    /// talkers and an old record's crackle are not, and neither is a quiet room, where the
    /// quietest tenth holds breaths and the room's own sounds.
    pub steady_noise: bool,
}

impl Features {
    /// A duration in frames, rounded, at least one.
    pub(super) fn frames(&self, seconds: f64) -> usize {
        ((seconds / self.hop_s).round() as usize).max(1)
    }
}

/// The energy floor of the dB features (digital silence), dBFS.
pub(super) const FLOOR_DB: f64 = -120.0;

/// What is left of the high band at least, as a fraction of its noise power, where that power
/// is subtracted ([`Features::high_db`]): 10 dB under the noise, the usual floor of power
/// subtraction (a 25 ms window of the band holds a few hundred degrees of freedom, so its
/// noise power is known to about 10 %). Measured with noise added to the real read passages
/// (SPPAS, phrase starts more than 100 ms off, white and pink noise at 15 and 10 dB SNR):
/// 22 of 132 without the subtraction, 13 with it at 0.1 and at 0.03, 16 at 0.3 (too high a
/// floor). Only the high band: the low band subtracted too gave 15, and the espeak-ng sweep's
/// pink noise at 10 dB worse (p90 25.9 → 30.6 ms).
const HIGH_SUBTRACTION_FLOOR: f64 = 0.1;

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

pub(super) fn to_db(mean_square: f64) -> f64 {
    if mean_square > 0.0 {
        (10.0 * mean_square.log10()).max(FLOOR_DB)
    } else {
        FLOOR_DB
    }
}

/// Centred moving average over `width` frames (odd), shrinking at the ends.
pub(super) fn smooth(values: &[f64], width: usize) -> Vec<f64> {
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
    // side rather than in series so the filters' latencies overlap. The total energy is each
    // frame's variance: a DC offset is not speech (and a filter for it would ring into the
    // silence after the speech).
    let low = Biquad::new(rate, config.low_band_hz, false);
    let rumble = OnePole::new(rate, 60.0);
    let high = Biquad::new(rate, config.high_band_hz, true);
    // The low band, decimated by block means to about 2 kHz, for the F0 track.
    let factor = ((rate / VOICING_RATE_HZ).floor() as usize).max(1);
    let bands = band_pass(&audio.samples, hop, factor, Filters { low, rumble, high });
    let (total_ms, low_ms, high_ms, mut decimated) =
        (bands.total_ms, bands.low_ms, bands.high_ms, bands.decimated);
    let width = ((config.valley_window_s / hop_s).round() as usize).max(1) | 1;
    let (floor_db, peak_db, steady_noise) = adaptive_levels(&total_ms, hop_s, config);
    // Voicing only matters where there is sound above the floor, judged over the F0 track's
    // window: in a low voice the frames between two glottal pulses are quiet.
    let pitch_width = ((VOICING_WINDOW_S / hop_s).round() as usize).max(1) | 1;
    let audible: Vec<bool> = smooth(&total_ms, pitch_width)
        .into_iter()
        .zip(&floor_db)
        .map(|(e, f)| to_db(e) > f + config.edge_margin_db)
        .collect();
    // The F0 track's input: the decimated low band under 600 Hz (F0 and its first harmonics;
    // the first formant above would pull the correlation at the pitch period down), filtered
    // at the decimated rate.
    let mut pitch_band = Biquad::new(rate / factor as f64, 600.0, false);
    for v in decimated.iter_mut() {
        *v = pitch_band.step(*v);
        pitch_band.flush();
    }
    let quiet = noise_frames(&total_ms, &floor_db, hop_s);
    let pitch_ms = frame_energies(&decimated, hop as f64 / factor as f64, n_frames);
    let track = Decimated {
        noise: band_noise(&pitch_ms, &quiet, hop_s, config),
        samples: &decimated,
        rate_hz: rate / factor as f64,
        hop: hop as f64 / factor as f64,
    };
    let voicing = voicing(&track, &audible);
    let high_short = smooth(&high_ms, 3);
    let high_noise = band_noise(&high_short, &quiet, hop_s, config);
    let high_snr_db = high_noise
        .iter()
        .zip(&high_short)
        .map(|(&noise, e)| {
            if noise > 0.0 {
                to_db(*e) - to_db(noise)
            } else {
                0.0
            }
        })
        .collect();
    let high_db = smooth(&high_ms, width)
        .into_iter()
        .zip(&high_noise)
        .map(|(e, &noise)| {
            if steady_noise && noise > 0.0 {
                to_db((e - noise).max(HIGH_SUBTRACTION_FLOOR * noise))
            } else {
                to_db(e)
            }
        })
        .collect();
    let level_db = band_level(
        &total_ms,
        &low_ms,
        Levels {
            floor_db: &floor_db,
            peak_db: &peak_db,
            quiet: &quiet,
            steady_noise,
        },
        hop_s,
        config,
    );
    Features {
        hop_s,
        level_db,
        low_db: smooth(&low_ms, width).into_iter().map(to_db).collect(),
        high_db,
        voicing,
        floor_db,
        high_snr_db,
        peak_db,
        steady_noise,
    }
}

/// Where the noise floor lies at most this far under the local speech level, the low band's
/// SNR can stand for the frame's level ([`Features::level_db`]), dB: the regime where noise
/// masks sound. Further under, the whole signal's energy shows every sound already, and the
/// low band's SNR only reaches further into the decay of each vowel (the espeak-ng sweep,
/// median onset error without this limit and with it: clean 5.0 and 4.5 ms, 4.4 before;
/// pink noise at 20 dB SNR 5.2 and 3.0, 2.7 before; the telephone band 6.9 and 5.0, 5.0
/// before). At 25 dB the real read passages at 15 dB SNR, whose speech lies 25–30 dB over
/// the floor, lost most of the gain (SPPAS phrase starts more than 100 ms off, white and
/// pink noise: 2, 2 → 3, 4 of 33); 30 and 35 dB give them alike.
const BAND_LEVEL_RANGE_DB: f64 = 30.0;

/// The frame levels around which [`band_level`] works.
struct Levels<'a> {
    floor_db: &'a [f64],
    peak_db: &'a [f64],
    quiet: &'a [bool],
    steady_noise: bool,
}

/// [`Features::level_db`] from the frames' mean squares of the whole signal and of the low
/// band. The low band's SNR is over 15 ms (as `high_snr_db`) against its noise
/// (`band_noise`).
fn band_level(
    total_ms: &[f64],
    low_ms: &[f64],
    levels: Levels<'_>,
    hop_s: f64,
    config: &SegmentationConfig,
) -> Vec<f64> {
    let total_db = total_ms.iter().map(|&v| to_db(v));
    if !levels.steady_noise {
        return total_db.collect();
    }
    let low_short = smooth(low_ms, 3);
    let low_noise = band_noise(&low_short, levels.quiet, hop_s, config);
    total_db
        .zip(levels.floor_db.iter().zip(levels.peak_db))
        .zip(low_short.iter().zip(&low_noise))
        .map(|((e, (&f, &p)), (&low, &noise))| {
            if noise > 0.0 && p - f < BAND_LEVEL_RANGE_DB {
                e.max(f + to_db(low) - to_db(noise))
            } else {
                e
            }
        })
        .collect()
}

/// What the per-sample pass gives: per frame, the mean squares of the whole signal (its
/// variance), the low band and the high band; and the low band decimated by block means.
struct Bands {
    total_ms: Vec<f64>,
    low_ms: Vec<f64>,
    high_ms: Vec<f64>,
    decimated: Vec<f64>,
}

/// Samples per block of [`band_pass`] (the size of its buffer of block means).
const BLOCK: usize = 256;

/// The three filters of the per-sample pass.
struct Filters {
    low: Biquad,
    rumble: OnePole,
    high: Biquad,
}

/// The running sums of one frame, and the block mean being summed for the F0 track.
#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    /// Σ x².
    squares: f64,
    /// Σ x.
    sum: f64,
    /// Σ of the low band squared.
    low: f64,
    /// Σ of the high band squared.
    high: f64,
    /// Σ of the low band over the current block mean's samples so far …
    mean_acc: f64,
    /// … and how many those are.
    mean_filled: usize,
}

/// The per-sample pass over `samples`: the low band (`filters.low` less the `rumble`
/// one-pole), the high band, each frame's (`hop` samples) energies and the low band's block
/// means over `factor` samples.
///
/// The per-sample work is [`block_pass`]'s, over each block of up to [`BLOCK`] samples of a
/// frame: the same operations on the same values in the same order as when it was a loop
/// inside `analyze`; there the compiler kept the filters' states and the sums on the stack,
/// which lengthened every recursion by a store and a load, and the pass ran at about half the
/// speed. The states are flushed at the end of every frame, as before.
fn band_pass(samples: &[f32], hop: usize, factor: usize, mut filters: Filters) -> Bands {
    let n_frames = samples.len().div_ceil(hop);
    let mut out = Bands {
        total_ms: Vec::with_capacity(n_frames),
        low_ms: Vec::with_capacity(n_frames),
        high_ms: Vec::with_capacity(n_frames),
        decimated: Vec::with_capacity(samples.len() / factor + 1),
    };
    let mut block_means = [0.0f64; BLOCK];
    let mut sums = Sums::default();
    for chunk in samples.chunks(hop) {
        (sums.squares, sums.sum, sums.low, sums.high) = (0.0, 0.0, 0.0, 0.0);
        for block in chunk.chunks(BLOCK) {
            let means = block_pass(block, &mut filters, factor, &mut sums, &mut block_means);
            out.decimated
                .extend_from_slice(block_means.get(..means).unwrap_or_default());
        }
        filters.low.flush();
        filters.rumble.flush();
        filters.high.flush();
        let n = chunk.len() as f64;
        let (t, sum) = (sums.squares, sums.sum);
        out.total_ms.push((t / n - (sum / n) * (sum / n)).max(0.0));
        out.low_ms.push(sums.low / n);
        out.high_ms.push(sums.high / n);
    }
    out
}

/// Runs the filters over `block`, adds it and its two bands to the frame's `sums` and writes
/// the block means of the low band (over `factor` samples) completed in it to `means`;
/// returns how many. Not inlined, so that the states and sums live in registers: the three
/// filters' recursions (four dependent operations per sample for a biquad) are the whole
/// pass's critical path, and the rest fits in their shadow. The block means go to `means`, a
/// buffer on the stack, rather than straight into a vector: a possible reallocation in the
/// loop would spill the sums to memory.
#[inline(never)]
fn block_pass(
    block: &[f32],
    filters: &mut Filters,
    factor: usize,
    sums: &mut Sums,
    means: &mut [f64],
) -> usize {
    let (mut low, mut rumble, mut high) = (filters.low, filters.rumble, filters.high);
    let Sums {
        squares: mut t,
        mut sum,
        low: mut l,
        high: mut h,
        mean_acc: mut acc,
        mean_filled: mut filled,
    } = *sums;
    let scale = factor as f64;
    let mut done = 0;
    for &s in block {
        let x = f64::from(s);
        let y = low.step(x) - rumble.step(x);
        let z = high.step(x);
        t += x * x;
        sum += x;
        l += y * y;
        h += z * z;
        acc += y;
        filled += 1;
        if filled == factor {
            if let Some(m) = means.get_mut(done) {
                *m = acc / scale;
            }
            done += 1;
            (acc, filled) = (0.0, 0);
        }
    }
    (filters.low, filters.rumble, filters.high) = (low, rumble, high);
    *sums = Sums {
        squares: t,
        sum,
        low: l,
        high: h,
        mean_acc: acc,
        mean_filled: filled,
    };
    done
}

/// The window of the long noise floor, seconds (see `adaptive_levels`).
const LONG_FLOOR_S: f64 = 0.1;
/// The quantile of the 100 ms energies taken as the clip's background (see
/// `adaptive_levels`).
const BACKGROUND_QUANTILE: f64 = 0.1;
/// The background bounds the floor only where it lies more than this over the 20 ms
/// minimum, dB: under white or pink noise it is within a dB or two of it, and raising the
/// floor by that much loses weak initials at 5 dB SNR.
const BACKGROUND_GATE_DB: f64 = 2.0;
/// … and only where it lies less than this over it, dB: in a clip cut to its speech the
/// quietest tenth of its 100 ms stretches is speech, 20 dB and more over its closures.
const BACKGROUND_CEILING_DB: f64 = 12.0;
/// The long noise floor lies at most this far over the 20 ms one, dB.
const LONG_FLOOR_CAP_DB: f64 = 4.0;
/// … and raises it only where it lies more than this over it, dB: a steady noise's quietest
/// 100 ms lies within a dB or two of its quietest 20 ms (white noise 1–1.5 dB), a
/// fluctuating one's (babble, a record's crackle) further; raising the floor under white or
/// pink noise by that dB or so loses the weakest initials at 5 dB SNR (as
/// [`BACKGROUND_GATE_DB`] says of the background).
const LONG_FLOOR_GATE_DB: f64 = 2.0;

/// A recording's noise is steady when its typical level lies within this of its quietest
/// 20 ms ([`Features::steady_noise`]), dB. The typical level minus the quietest 20 ms, over
/// the clips of `tests/timing_robustness.rs`: white noise 0.4–1.4 dB, pink 1.0–2.6, hum
/// 0–1 (one clip 7.6); babble 3.1–35 (11 at the median); the `chao1922` phonograph
/// recordings 4.1–4.6; quiet real recordings 6–14 (breaths and the room's own sounds).
const STEADY_NOISE_DB: f64 = 3.0;

/// Frames this quiet are digital silence, dBFS (16-bit dither is about −100 dBFS).
const DIGITAL_SILENCE_DB: f64 = -110.0;

/// The rate the F0 track works at, Hz (F0 up to 420 Hz, the first formant's low part).
const VOICING_RATE_HZ: f64 = 2000.0;
/// F0 search range, Hz: a low male voice to a child's.
const F0_MIN_HZ: f64 = 50.0;
const F0_MAX_HZ: f64 = 420.0;
/// Analysis window of the F0 track, seconds (1.25 periods of the lowest F0: a longer one
/// blurs where voicing stops, which places the boundary before a voiceless initial).
const VOICING_WINDOW_S: f64 = 0.025;

/// The pitch band, decimated.
struct Decimated<'a> {
    samples: &'a [f64],
    /// The pitch band's noise floor at each feature frame (mean square per sample).
    noise: Vec<f64>,
    rate_hz: f64,
    /// The feature hop, in decimated samples.
    hop: f64,
}

/// Periodicity of each frame, 0–1: the peak of the normalised autocorrelation of the low band
/// over lags from the first zero crossing (past the main lobe, so low-pass noise does not
/// pass for a pitch) to the longest F0 period. Computed every second frame (10 ms), and only
/// where a frame is `audible` (0 elsewhere).
fn voicing(track: &Decimated<'_>, audible: &[bool]) -> Vec<f64> {
    let (x, rate, hop) = (track.samples, track.rate_hz, track.hop);
    let n_frames = audible.len();
    let window = (VOICING_WINDOW_S * rate).round() as usize;
    let min_lag = ((rate / F0_MAX_HZ).floor() as usize).max(1);
    let max_lag = ((rate / F0_MIN_HZ).ceil() as usize).max(min_lag + 1);
    let mut out = vec![0.0; n_frames];
    let mut scratch = Scratch::new(window + max_lag);
    let mut k = 0;
    while k < n_frames {
        if !audible.get(k..k + 2).unwrap_or_default().contains(&true)
            && audible.get(k) != Some(&true)
        {
            k += 2;
            continue;
        }
        let centre = ((k as f64 + 1.0) * hop) as usize;
        let from = centre.saturating_sub(window / 2);
        let noise = track.noise.get(k).copied().unwrap_or(0.0) * window as f64;
        let lags = Lags {
            window,
            min_lag,
            max_lag,
            noise,
        };
        let value = x
            .get(from..from + window + max_lag)
            .map_or(0.0, |seg| periodicity(seg, &lags, &mut scratch));
        for v in out.iter_mut().skip(k).take(2) {
            *v = value;
        }
        k += 2;
    }
    out
}

/// The autocorrelation search of one frame.
struct Lags {
    window: usize,
    min_lag: usize,
    max_lag: usize,
    /// The noise floor's energy over one window.
    noise: f64,
}

/// The normalised autocorrelation peak of `seg[..window]` against `seg[lag..lag + window]`,
/// with the noise floor's energy taken out of both windows' energies.
///
/// Additive noise uncorrelated with the voice (and with itself past the first zero crossing)
/// leaves the cross product alone but adds its energy to both norms, pulling the correlation
/// of a vowel at `s` dB local SNR down by `s / (1 + s)`: a clean vowel's 0.95 reads 0.5 at
/// 0 dB. Subtracting the floor (as spectral subtraction does) restores it. Where a window is
/// not at least twice the floor (under 0 dB local SNR) nothing is subtracted: the floor is
/// the minimum of the noise, an under-estimate, so the correction never more than doubles a
/// noise-only frame's chance correlation, and noise stays unvoiced.
fn periodicity(seg: &[f64], lags: &Lags, scratch: &mut Scratch) -> f64 {
    let &Lags {
        window,
        min_lag,
        max_lag,
        noise,
    } = lags;
    let mean = seg.iter().sum::<f64>() / seg.len().max(1) as f64;
    let (centred, prefix) = scratch.centre(seg, mean);
    let energy = |from: usize| match (prefix.get(from), prefix.get(from + window)) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    };
    let e0 = energy(0);
    let Some(head) = centred.get(..window) else {
        return 0.0;
    };
    if e0 <= 1e-20 {
        return 0.0;
    }
    let denoised = |e: f64| if e >= 2.0 * noise { e - noise } else { e };
    let e0 = denoised(e0);
    let correlation = |lag: usize, dot: f64| dot / (e0 * denoised(energy(lag))).sqrt().max(1e-30);
    let mut best = 0.0f64;
    let mut past_zero = false;
    let mut take = |lag: usize, r: f64| {
        if r < 0.0 {
            past_zero = true;
        }
        if past_zero && lag >= min_lag {
            best = best.max(r);
        }
    };
    // Four lags at a time (the same products and sums for each lag as one at a time, so the
    // same correlations; the four dot products' chains overlap), then the last few alone.
    let last = max_lag.min(centred.len().saturating_sub(window));
    let tail_at = |lag: usize| centred.get(lag..lag + window);
    let mut lag = 1;
    while lag + 3 <= last {
        let (Some(a), Some(b), Some(c), Some(d)) = (
            tail_at(lag),
            tail_at(lag + 1),
            tail_at(lag + 2),
            tail_at(lag + 3),
        ) else {
            break;
        };
        for (k, dot) in dot4(head, [a, b, c, d]).into_iter().enumerate() {
            take(lag + k, correlation(lag + k, dot));
        }
        lag += 4;
    }
    while lag <= last {
        let Some(tail) = tail_at(lag) else { break };
        take(lag, correlation(lag, dot(head, tail)));
        lag += 1;
    }
    best.min(1.0)
}

/// The buffers of [`periodicity`], allocated once per clip rather than once per frame.
struct Scratch {
    /// The segment less its mean.
    centred: Vec<f64>,
    /// Prefix sums of `centred`'s squares (one longer).
    prefix: Vec<f64>,
}

impl Scratch {
    fn new(len: usize) -> Scratch {
        Scratch {
            centred: Vec::with_capacity(len),
            prefix: Vec::with_capacity(len + 1),
        }
    }

    /// `seg` less `mean`, and the prefix sums of its squares (energies of every window
    /// position).
    fn centre(&mut self, seg: &[f64], mean: f64) -> (&[f64], &[f64]) {
        self.centred.clear();
        self.centred.extend(seg.iter().map(|v| v - mean));
        self.prefix.clear();
        self.prefix.resize(self.centred.len() + 1, 0.0);
        let mut acc = 0.0;
        for (p, v) in self.prefix.iter_mut().skip(1).zip(&self.centred) {
            acc += v * v;
            *p = acc;
        }
        (&self.centred, &self.prefix)
    }
}

/// A frame is noise when its 20 ms energy is within this of the adaptive floor, dB.
const NOISE_GATE_DB: f64 = 3.0;

/// The frames that hold only the noise floor: those whose 20 ms energy is within
/// [`NOISE_GATE_DB`] of the adaptive floor (its minimum statistics).
fn noise_frames(total_ms: &[f64], floor_db: &[f64], hop_s: f64) -> Vec<bool> {
    let width = ((0.02 / hop_s).round() as usize).max(1) | 1;
    smooth(total_ms, width)
        .into_iter()
        .zip(floor_db)
        .map(|(e, f)| to_db(e) <= f + NOISE_GATE_DB)
        .collect()
}

/// The mean square per sample of `x` over each feature frame (`hop` samples of `x` each).
fn frame_energies(x: &[f64], hop: f64, n_frames: usize) -> Vec<f64> {
    (0..n_frames)
        .map(|k| {
            let from = (k as f64 * hop) as usize;
            let to = (((k + 1) as f64 * hop) as usize).max(from + 1);
            let seg = x.get(from..to.min(x.len())).unwrap_or_default();
            seg.iter().map(|v| v * v).sum::<f64>() / seg.len().max(1) as f64
        })
        .collect()
}

/// The noise floor of one band at each frame (mean square): its mean over the noise frames
/// (`quiet`) within [`SegmentationConfig::floor_window_s`]. A band's own minimum would read
/// several dB under its typical level (the fewer the degrees of freedom, the deeper a
/// minimum falls); gating on the whole signal's floor does not, and it follows the floor as
/// it drifts. Where the window holds no noise frame, 0.
fn band_noise(ms: &[f64], quiet: &[bool], hop_s: f64, config: &SegmentationConfig) -> Vec<f64> {
    let half = ((config.floor_window_s / 2.0 / hop_s).round() as usize).max(1);
    let mut sum = Vec::with_capacity(ms.len() + 1);
    let mut count = Vec::with_capacity(ms.len() + 1);
    let (mut s, mut c) = (0.0f64, 0usize);
    sum.push(s);
    count.push(c);
    for (v, &q) in ms.iter().zip(quiet) {
        if q {
            s += v;
            c += 1;
        }
        sum.push(s);
        count.push(c);
    }
    (0..ms.len())
        .map(|k| {
            let lo = k.saturating_sub(half);
            let hi = (k + half + 1).min(ms.len());
            match (sum.get(lo), sum.get(hi), count.get(lo), count.get(hi)) {
                (Some(a), Some(b), Some(m), Some(n)) if n > m => (b - a) / (n - m) as f64,
                _ => 0.0,
            }
        })
        .collect()
}

/// A dot product in four independent lanes (so the compiler can vectorise it).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut lanes = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for ((lane, p), q) in lanes.iter_mut().zip(x).zip(y) {
            *lane += p * q;
        }
    }
    lanes.iter().sum::<f64>() + tail
}

/// [`dot`] of `head` with each of `tails` at once: for each, the same products in the same
/// lanes, summed in the same order, as `dot` does (so the same bits); the four chains of sums
/// are independent and overlap.
fn dot4(head: &[f64], tails: [&[f64]; 4]) -> [f64; 4] {
    let mut lanes = [[0.0f64; 4]; 4];
    let chunks = tails.map(|t| t.chunks_exact(4));
    let [c0, c1, c2, c3] = chunks.clone();
    let heads = head.chunks_exact(4);
    let head_tail = heads.remainder();
    for ((((h, x0), x1), x2), x3) in heads.zip(c0).zip(c1).zip(c2).zip(c3) {
        for (lane, x) in lanes.iter_mut().zip([x0, x1, x2, x3]) {
            for ((l, p), q) in lane.iter_mut().zip(h).zip(x) {
                *l += p * q;
            }
        }
    }
    let mut out = [0.0f64; 4];
    for ((o, lane), c) in out.iter_mut().zip(&lanes).zip(chunks) {
        let tail: f64 = head_tail
            .iter()
            .zip(c.remainder())
            .map(|(x, y)| x * y)
            .sum();
        *o = lane.iter().sum::<f64>() + tail;
    }
    out
}

/// The noise floor at each frame, dBFS: the quietest 20 ms of the surrounding
/// [`SegmentationConfig::floor_window_s`] (minimum statistics, so the floor follows hum, hiss
/// and level drift; the window is long enough to hold a pause or stop closure).
///
/// Also the local speech level (the loudest 20 ms within
/// [`SegmentationConfig::level_window_s`]), so that the level of speech is judged against its
/// own surroundings, not a distant loud passage or another speaker.
fn adaptive_levels(
    mean_square: &[f64],
    hop_s: f64,
    config: &SegmentationConfig,
) -> (Vec<f64>, Vec<f64>, bool) {
    let width = ((0.02 / hop_s).round() as usize).max(1) | 1;
    let smoothed: Vec<f64> = smooth(mean_square, width).into_iter().map(to_db).collect();
    let half = ((config.floor_window_s / 2.0 / hop_s).round() as usize).max(1);
    // Digital silence (an edit, a muted input) says nothing of the room's noise: it is left
    // out of the minimum, unless the whole window is digital silence.
    let audible: Vec<f64> = smoothed
        .iter()
        .map(|&v| {
            if v <= DIGITAL_SILENCE_DB {
                f64::INFINITY
            } else {
                v
            }
        })
        .collect();
    // The minimum of a noise lies under its typical level: the bias brings it back up.
    // A fluctuating noise (babble, the crackle of an old record) dips far under its typical
    // level over 20 ms but hardly over 100 ms: the floor is also at least the quietest 100 ms
    // within twice the window (twice the window holds a pause or the lead-in) where that
    // lies more than [`LONG_FLOOR_GATE_DB`] over the 20 ms one (a steady noise's minimum is
    // about the same either way), but no more than [`LONG_FLOOR_CAP_DB`] over it (where
    // speech runs on for seconds without a 100 ms pause, that minimum is speech).
    let long_width = ((LONG_FLOOR_S / hop_s).round() as usize).max(1) | 1;
    let long: Vec<f64> = smooth(mean_square, long_width)
        .into_iter()
        .map(|v| {
            let db = to_db(v);
            if db <= DIGITAL_SILENCE_DB {
                f64::INFINITY
            } else {
                db
            }
        })
        .collect();
    // The clip's background: the quietest tenth of its 100 ms stretches (digital silence
    // counted as silence). In a clip with a little lead-in and tail that is its non-speech,
    // whatever the noise: under babble or an old record's crackle the noise's typical level,
    // which neither minimum reaches. A lower bound of the floor wherever it lies between
    // [`BACKGROUND_GATE_DB`] and [`BACKGROUND_CEILING_DB`] over the 20 ms minimum.
    let all_long: Vec<f64> = long
        .iter()
        .map(|&v| if v.is_finite() { v } else { FLOOR_DB })
        .collect();
    let background = percentile(&all_long, BACKGROUND_QUANTILE);
    let quietest = audible
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f64::INFINITY, f64::min);
    let steady = background > DIGITAL_SILENCE_DB
        && quietest.is_finite()
        && background - quietest <= STEADY_NOISE_DB;
    let floor = sliding_min(&audible, half)
        .into_iter()
        .zip(sliding_min(&long, 2 * half))
        .map(|(v, l)| {
            if v.is_finite() {
                let long = if l.is_finite() && l > v + LONG_FLOOR_GATE_DB {
                    l.min(v + LONG_FLOOR_CAP_DB)
                } else {
                    v
                };
                // The background only where it stands over the minimum, but not far over
                // it: a steady noise's quiet tenth is its minimum, near enough, a fluctuating
                // one's a few dB over it; far more is speech over the silence of its
                // closures (a clip cut to its speech, with hardly any non-speech).
                let background = if background > v + BACKGROUND_GATE_DB
                    && background < v + BACKGROUND_CEILING_DB
                {
                    background
                } else {
                    v
                };
                (v + config.floor_bias_db).max(long).max(background)
            } else {
                FLOOR_DB
            }
        })
        .collect();
    let negated: Vec<f64> = smoothed.iter().map(|v| -v).collect();
    let peak_half = ((config.level_window_s / 2.0 / hop_s).round() as usize).max(1);
    let mut peak: Vec<f64> = sliding_min(&negated, peak_half)
        .into_iter()
        .map(|v| -v)
        .collect();
    // Within half a window of the clip's start or end the centred window is cut short: it
    // holds half as much of the speech, and there the speaker's first (last) syllables alone
    // would set the level, so other talkers before (after) the speech would look as loud as
    // it. There the level is the full window's at the edge ([0, 2·half], and at the end
    // likewise); in a clip shorter than the window, the whole clip's.
    let n = peak.len();
    let first = peak.get(peak_half.min(n.saturating_sub(1))).copied();
    let last = peak.get(n.saturating_sub(1 + peak_half)).copied();
    if let (Some(first), Some(last)) = (first, last) {
        let head = peak_half.min(n);
        for v in peak.iter_mut().take(head) {
            *v = first;
        }
        for v in peak.iter_mut().skip(n.saturating_sub(peak_half)) {
            *v = last;
        }
    }
    (floor, peak, steady)
}

/// The minimum of `values[k − half ..= k + half]` for every `k` (a monotonic deque: linear).
fn sliding_min(values: &[f64], half: usize) -> Vec<f64> {
    let n = values.len();
    let mut out = Vec::with_capacity(n);
    let mut deque: std::collections::VecDeque<usize> = std::collections::VecDeque::new();
    let mut next = 0;
    for k in 0..n {
        let hi = (k + half).min(n - 1);
        while next <= hi {
            let v = values.get(next).copied().unwrap_or(f64::INFINITY);
            while deque
                .back()
                .is_some_and(|&b| values.get(b).copied().unwrap_or(f64::INFINITY) >= v)
            {
                deque.pop_back();
            }
            deque.push_back(next);
            next += 1;
        }
        while deque.front().is_some_and(|&f| f + half < k) {
            deque.pop_front();
        }
        out.push(
            deque
                .front()
                .and_then(|&f| values.get(f).copied())
                .unwrap_or(FLOOR_DB),
        );
    }
    out
}

/// The `q`-quantile of `values` (nearest rank), or [`FLOOR_DB`] when empty.
pub(super) fn percentile(values: &[f64], q: f64) -> f64 {
    let mut scratch: Vec<f64> = values.to_vec();
    if scratch.is_empty() {
        return FLOOR_DB;
    }
    let rank = ((scratch.len() as f64 - 1.0) * q.clamp(0.0, 1.0)).round() as usize;
    let rank = rank.min(scratch.len() - 1);
    let (_, value, _) = scratch.select_nth_unstable_by(rank, f64::total_cmp);
    *value
}

/// Deterministic noise for the segmentation's unit tests (a small LCG; `lipcore` cannot use
/// `lipcore-testkit`, which depends on it).
#[cfg(test)]
pub(super) struct TestNoise(u64);

#[cfg(test)]
impl Default for TestNoise {
    fn default() -> TestNoise {
        TestNoise(0x2545_F491_4F6C_DD1D)
    }
}

#[cfg(test)]
impl TestNoise {
    /// Sum of 12 uniforms − 6: close enough to a unit normal for a test.
    pub(super) fn normal(&mut self) -> f64 {
        let mut g = -6.0;
        for _ in 0..12 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            g += (self.0 >> 11) as f64 / (1u64 << 53) as f64;
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2 kHz pitch-band signal: a 125 Hz voice (three harmonics) plus seeded white noise of
    /// `noise_rms` (a small LCG, so the test is deterministic).
    fn voice_in_noise(n: usize, voice: f64, noise_rms: f64) -> Vec<f64> {
        let mut noise = TestNoise::default();
        (0..n)
            .map(|k| {
                let t = k as f64 / 2000.0;
                let w = 2.0 * std::f64::consts::PI * 125.0 * t;
                let g = noise.normal();
                voice * (w.sin() + 0.5 * (2.0 * w).sin() + 0.3 * (3.0 * w).sin()) + noise_rms * g
            })
            .collect()
    }

    #[test]
    fn the_noise_floor_is_taken_out_of_the_periodicity_and_noise_stays_unvoiced() {
        let window = (VOICING_WINDOW_S * 2000.0) as usize;
        let lags = |noise: f64| Lags {
            window,
            min_lag: (2000.0 / F0_MAX_HZ) as usize,
            max_lag: (2000.0 / F0_MIN_HZ).ceil() as usize,
            noise,
        };
        let len = window + lags(0.0).max_lag;
        // The voice's power is 0.67; noise of half that power: 3 dB local SNR.
        let noisy = voice_in_noise(len, 1.0, 0.335f64.sqrt());
        let floor = 0.335 * window as f64;
        let mut scratch = Scratch::new(len);
        let raw = periodicity(&noisy, &lags(0.0), &mut scratch);
        let denoised = periodicity(&noisy, &lags(floor), &mut scratch);
        assert!(raw < 0.8, "noise pulls the correlation down: {raw}");
        assert!(
            denoised > 0.85,
            "and the floor's energy gives it back: {denoised}"
        );
        // Noise alone, at its own floor: nothing is subtracted, it stays unvoiced.
        let noise = voice_in_noise(len, 0.0, 1.0);
        let alone = periodicity(&noise, &lags(window as f64), &mut scratch);
        assert!(alone < 0.6, "noise alone reads unvoiced: {alone}");
    }

    /// A vowel whose upper formant (3 kHz) is as strong as the white noise above 2.5 kHz
    /// turns into a nasal (its low harmonic alone, as loud in the low band): the high band
    /// against the low band must fall by a sonorant fall's depth, as it does in quiet. The
    /// noise alone holds the high band within 3 dB of the vowel's.
    #[test]
    fn under_steady_noise_the_high_band_falls_out_of_a_vowel_as_in_quiet() {
        let rate = 16_000.0;
        let (vowel, nasal) = ((1.0, 1.3), (1.3, 1.5));
        let noise_rms: f64 = 0.01;
        // White noise's power above 2.5 kHz, of 8 kHz: 0.69 of it; a sine of amplitude A has
        // power A²/2.
        let formant = (2.0 * 0.69 * noise_rms * noise_rms).sqrt();
        let mut noise = TestNoise::default();
        let samples: Vec<f32> = (0..(2.5 * rate) as usize)
            .map(|k| {
                let t = k as f64 / rate;
                let w = 2.0 * std::f64::consts::PI * t;
                let speech = if t >= vowel.0 && t < vowel.1 {
                    0.2 * (250.0 * w).sin() + formant * (3000.0 * w).sin()
                } else if t >= nasal.0 && t < nasal.1 {
                    0.2 * (250.0 * w).sin()
                } else {
                    0.0
                };
                (speech + noise_rms * noise.normal()) as f32
            })
            .collect();
        let config = SegmentationConfig::default();
        let features = analyze(
            &Audio {
                sample_rate_hz: rate as u32,
                samples,
            },
            &config,
        );
        assert!(features.steady_noise, "white noise is steady");
        let ratio = |t: f64| {
            let k = (t / features.hop_s) as usize;
            features.high_db[k] - features.low_db[k]
        };
        let fall = ratio(0.5 * (vowel.0 + vowel.1)) - ratio(0.5 * (nasal.0 + nasal.1));
        assert!(
            fall >= config.sonorant_fall_db,
            "the high band falls {fall:.1} dB against the low band"
        );
    }
}
