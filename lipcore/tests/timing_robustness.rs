//! Audio-only syllable timing on the espeak-ng test set (`tests/data/speech`, development and
//! held-out sets together) degraded the way real recordings are, generated here from the
//! committed WAVs with a seeded PRNG (the same bytes every run; no audio is committed):
//!
//! - additive white, pink and babble-like noise (five other clips of the set, resampled,
//!   shifted and summed) at 20, 10 and 5 dB SNR (speech power over the syllables' spans);
//! - a synthetic room impulse response (direct path plus a dense exponentially decaying tail),
//!   RT60 0.3, 0.5 and 0.8 s;
//! - telephone band: 300–3,400 Hz and resampled to 8 kHz;
//! - a breath (band-passed noise, 350 ms, −12 dB under the speech) or three clicks (keyboard
//!   or mouse: 3 ms ringing bursts at the speech's peak level) in 0.6 s of lead-in before the
//!   first syllable;
//! - a level ramp (−18 dB rising to 0 dB over the clip), mains hum (50 Hz and harmonics, −25 dB
//!   under the speech) with a DC offset, a −40 dBFS peak level re-quantised to 16 bits, and
//!   +12 dB hard clipping;
//! - the clip cut to its speech (20 ms before the first syllable and after the last), as a
//!   voice activity detector or an editor leaves it: hardly any non-speech to learn the
//!   noise from.
//!
//! The test prints one row per condition (median and 90th percentile of the absolute onset
//! error, worst error, and how many syllables start in the leading or end in the trailing
//! non-speech) and asserts: issue 10's clean bar (median ≤ 6 ms, p90 ≤ 12 ms), also with a
//! breath or clicks before the speech (and no syllable placed in them); its 10 dB SNR
//! bar (median ≤ 20 ms, p90 ≤ 50 ms) for white, pink and babble noise at 20 and 10 dB;
//! median ≤ 8 ms and p90 ≤ 30 ms for the telephone band, the level ramp, −40 dBFS,
//! clipping and the clip cut to its speech; and guards at the figures reached for rooms of
//! RT60 0.3 and 0.5 s, which miss the bar (see the accuracy note in
//! `lipcore/src/timing/segment/mod.rs`).
//! Not asserted: 5 dB SNR and RT60 0.8 s.

use lipcore::audio::{Audio, decode_wav};
use lipcore::timing::{SourceAudio, TimingConfig, TimingSource, time};
use lipcore_testkit::material;
use lipcore_testkit::noise::{self, mean_square};
use lipcore_testkit::rng::Rng;

/// A clip of the set, decoded, with its truth.
struct Clip {
    id: String,
    transcript: lipcore::syllable::Transcript,
    audio: Audio,
    onsets_s: Vec<f64>,
    first_s: f64,
    last_end_s: f64,
}

fn load() -> Vec<Clip> {
    let dir = material::speech_dir();
    material::clips(&dir)
        .into_iter()
        .map(|c| {
            let name = format!("{}.wav", c.id);
            let audio = decode_wav(&name, &std::fs::read(dir.join(&name)).unwrap()).unwrap();
            let truth = material::truth(&dir, &c.id);
            Clip {
                transcript: material::transcript(&c.hanzi, &c.pinyin),
                onsets_s: truth.iter().map(|t| t.start_s).collect(),
                first_s: truth.first().unwrap().start_s,
                last_end_s: truth.last().unwrap().end_s,
                id: c.id,
                audio,
            }
        })
        .collect()
}

/// Speech power: mean square over the syllables' span.
fn speech_power(clip: &Clip, x: &[f64]) -> f64 {
    let rate = f64::from(clip.audio.sample_rate_hz);
    let a = ((clip.first_s * rate) as usize).min(x.len());
    let b = ((clip.last_end_s * rate) as usize).clamp(a, x.len());
    mean_square(&x[a..b])
}

/// RBJ biquad, for the test's own filters.
struct Biquad([f64; 5], [f64; 2]);

impl Biquad {
    fn new(rate: f64, f: f64, q: f64, kind: u8) -> Biquad {
        let w = 2.0 * std::f64::consts::PI * f / rate;
        let (s, c) = w.sin_cos();
        let alpha = s / (2.0 * q);
        let a0 = 1.0 + alpha;
        let b = match kind {
            0 => [(1.0 - c) / 2.0, 1.0 - c, (1.0 - c) / 2.0], // low-pass
            1 => [(1.0 + c) / 2.0, -(1.0 + c), (1.0 + c) / 2.0], // high-pass
            _ => [alpha, 0.0, -alpha],                        // band-pass
        };
        Biquad(
            [
                b[0] / a0,
                b[1] / a0,
                b[2] / a0,
                -2.0 * c / a0,
                (1.0 - alpha) / a0,
            ],
            [0.0; 2],
        )
    }
    fn run(&mut self, x: &mut [f64]) {
        let [b0, b1, b2, a1, a2] = self.0;
        for v in x.iter_mut() {
            let y = b0 * *v + self.1[0];
            self.1[0] = b1 * *v - a1 * y + self.1[1];
            self.1[1] = b2 * *v - a2 * y;
            *v = y;
        }
    }
}

/// Linear-interpolation resampling (good enough for noise and for band-limited speech).
fn resample(x: &[f64], from: f64, to: f64) -> Vec<f64> {
    let n = (x.len() as f64 * to / from) as usize;
    (0..n)
        .map(|k| {
            let t = k as f64 * from / to;
            let i = t as usize;
            let f = t - i as f64;
            let a = x.get(i).copied().unwrap_or(0.0);
            let b = x.get(i + 1).copied().unwrap_or(a);
            a + f * (b - a)
        })
        .collect()
}

#[derive(Debug, Clone, Copy)]
enum Noise {
    White,
    Pink,
    Babble,
}

fn make_noise(kind: Noise, n: usize, rate: f64, rng: &mut Rng, others: &[&Clip]) -> Vec<f64> {
    match kind {
        Noise::White => noise::white(n, rng),
        Noise::Pink => noise::pink(n, rng),
        Noise::Babble => {
            let mut out = vec![0.0; n];
            for other in others {
                let x: Vec<f64> = other.audio.samples.iter().map(|&s| f64::from(s)).collect();
                let x = resample(&x, f64::from(other.audio.sample_rate_hz), rate);
                let p = mean_square(&x).max(1e-12).sqrt();
                let shift = (rng.unit() * x.len() as f64) as usize;
                for (k, o) in out.iter_mut().enumerate() {
                    *o += x[(k + shift) % x.len()] / p;
                }
            }
            out
        }
    }
}

/// Adds `kind` noise at `snr_db` under the clip's speech power.
fn add_noise(clip: &Clip, x: &mut [f64], kind: Noise, snr_db: f64, rng: &mut Rng, all: &[Clip]) {
    let rate = f64::from(clip.audio.sample_rate_hz);
    let others: Vec<&Clip> = (0..5)
        .map(|k| &all[(rng.next_u64() as usize + k) % all.len()])
        .filter(|c| c.id != clip.id)
        .collect();
    let nz = make_noise(kind, x.len(), rate, rng, &others);
    noise::add_at_snr(x, &nz, speech_power(clip, x), snr_db);
}

/// Convolves with a synthetic room impulse response of the given RT60: the direct path and a
/// tail of Gaussian taps every 0.5 ms, decaying by 60 dB over `rt60_s`, whose energy equals
/// the direct path's (a 0 dB direct-to-reverberant ratio: a speaker about a metre away).
fn reverberate(x: &[f64], rate: f64, rt60_s: f64, rng: &mut Rng) -> Vec<f64> {
    let step = (0.0005 * rate).max(1.0) as usize;
    let taps: Vec<(usize, f64)> = (1..)
        .map(|k| {
            let d = k * step + (rng.unit() * step as f64) as usize;
            let t = d as f64 / rate;
            (d, rng.normal() * 10f64.powf(-3.0 * t / rt60_s))
        })
        .take_while(|&(d, _)| (d as f64) < rt60_s * rate)
        .collect();
    let energy: f64 = taps.iter().map(|(_, a)| a * a).sum();
    let norm = energy.max(1e-30).sqrt();
    let mut y = x.to_vec();
    for &(d, a) in &taps {
        let a = a / norm;
        for k in d..x.len() {
            y[k] += a * x[k - d];
        }
    }
    y
}

/// One degraded version of a clip: the audio and the shift of its timeline.
struct Degraded {
    audio: Audio,
    shift_s: f64,
}

#[derive(Debug, Clone, Copy)]
enum Condition {
    Clean,
    Noise(Noise, f64),
    Room(f64),
    Telephone,
    Breath,
    Clicks,
    Ramp,
    HumDc,
    Quiet,
    Clipped,
    Trimmed,
}

impl Condition {
    fn name(self) -> String {
        match self {
            Condition::Clean => "clean".into(),
            Condition::Noise(k, snr) => format!("{k:?} {snr} dB").to_lowercase(),
            Condition::Room(rt) => format!("room RT60 {rt} s"),
            Condition::Telephone => "telephone 8 kHz".into(),
            Condition::Breath => "breath before".into(),
            Condition::Clicks => "clicks before".into(),
            Condition::Ramp => "level ramp −18→0 dB".into(),
            Condition::HumDc => "hum 50 Hz + DC".into(),
            Condition::Quiet => "−40 dBFS peak".into(),
            Condition::Clipped => "clipped +12 dB".into(),
            Condition::Trimmed => "trimmed to the speech".into(),
        }
    }
}

fn degrade(clip: &Clip, cond: Condition, all: &[Clip], seed: u64) -> Degraded {
    let mut rng = Rng(seed);
    let rate = f64::from(clip.audio.sample_rate_hz);
    let mut x: Vec<f64> = clip.audio.samples.iter().map(|&s| f64::from(s)).collect();
    let mut shift_s = 0.0;
    let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    match cond {
        Condition::Clean => {}
        Condition::Noise(kind, snr) => add_noise(clip, &mut x, kind, snr, &mut rng, all),
        Condition::Room(rt60) => x = reverberate(&x, rate, rt60, &mut rng),
        Condition::Telephone => {
            for (f, kind) in [(3400.0f64, 0), (3400.0, 0), (300.0, 1)] {
                Biquad::new(
                    rate,
                    f.min(0.45 * rate),
                    std::f64::consts::FRAC_1_SQRT_2,
                    kind,
                )
                .run(&mut x);
            }
            x = resample(&x, rate, 8000.0);
            let mut y = x.clone();
            add_noise(clip, &mut y, Noise::White, 35.0, &mut rng, all);
            return Degraded {
                audio: to_audio(8000, &y),
                shift_s,
            };
        }
        Condition::Breath | Condition::Clicks => {
            // 0.6 s more lead-in, of the clip's own room tone (its first 0.2 s, looped).
            let lead = (0.6 * rate) as usize;
            let tone = &x[..((0.2 * rate) as usize)
                .min((clip.first_s * rate) as usize)
                .max(1)];
            let mut y: Vec<f64> = (0..lead).map(|k| tone[k % tone.len()]).collect();
            y.extend_from_slice(&x);
            shift_s = 0.6;
            let speech_rms = speech_power(clip, &x).sqrt();
            if matches!(cond, Condition::Breath) {
                // 350 ms of band-passed noise with a raised-cosine envelope, ending 150 ms
                // before the clip's own start.
                let len = (0.35 * rate) as usize;
                let at = lead.saturating_sub(len + (0.15 * rate) as usize);
                let mut b: Vec<f64> = (0..len).map(|_| rng.normal()).collect();
                Biquad::new(rate, 1200.0, 0.7, 2).run(&mut b);
                let rms = mean_square(&b).sqrt().max(1e-30);
                let g = speech_rms * 10f64.powf(-12.0 / 20.0) / rms;
                for (k, v) in b.iter().enumerate() {
                    let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / len as f64).cos();
                    y[at + k] += g * w * v;
                }
            } else {
                for c in 0..3 {
                    let at = ((0.1 + 0.15 * c as f64) * rate) as usize;
                    let f = 1500.0 + 1000.0 * rng.unit();
                    for k in 0..(0.003 * rate) as usize {
                        let t = k as f64 / rate;
                        y[at + k] +=
                            peak * (-t / 0.0007).exp() * (2.0 * std::f64::consts::PI * f * t).sin();
                    }
                }
            }
            x = y;
        }
        Condition::Ramp => {
            let n = x.len() as f64;
            for (k, v) in x.iter_mut().enumerate() {
                *v *= 10f64.powf((-18.0 + 18.0 * k as f64 / n) / 20.0);
            }
        }
        Condition::HumDc => {
            let g = speech_power(clip, &x).sqrt() * 10f64.powf(-25.0 / 20.0);
            for (k, v) in x.iter_mut().enumerate() {
                let t = k as f64 / rate;
                let w = 2.0 * std::f64::consts::PI * 50.0 * t;
                *v += 0.05 + g * (w.sin() + 0.5 * (3.0 * w).sin() + 0.3 * (5.0 * w).sin());
            }
        }
        Condition::Quiet => {
            let g = 0.01 / peak.max(1e-30);
            for v in x.iter_mut() {
                *v = (*v * g * 32768.0).round() / 32768.0;
            }
        }
        Condition::Clipped => {
            for v in x.iter_mut() {
                *v = (*v * 4.0).clamp(-1.0, 1.0);
            }
        }
        Condition::Trimmed => {
            // Cut 20 ms before the first syllable and 20 ms after the last, as a voice
            // activity detector or an editor leaves a clip: hardly any non-speech.
            let from = ((clip.first_s - 0.02).max(0.0) * rate) as usize;
            let to = (((clip.last_end_s + 0.02) * rate) as usize).min(x.len());
            x = x[from..to].to_vec();
            shift_s = -(from as f64 / rate);
        }
    }
    Degraded {
        audio: to_audio(clip.audio.sample_rate_hz, &x),
        shift_s,
    }
}

fn to_audio(rate: u32, x: &[f64]) -> Audio {
    Audio {
        sample_rate_hz: rate,
        samples: x.iter().map(|&v| v as f32).collect(),
    }
}

/// Onset errors (ms) and the count of syllables in leading or trailing non-speech.
fn measure(clip: &Clip, d: &Degraded, config: &TimingConfig) -> (Vec<f64>, usize) {
    let source = SourceAudio {
        source_name: &clip.id,
        audio: &d.audio,
    };
    let u = time(&clip.transcript, TimingSource::Audio(source), config).unwrap();
    assert_eq!(u.syllables.len(), clip.onsets_s.len(), "{}", clip.id);
    if std::env::var("LIPBENCH_SEG_DETAIL").is_ok_and(|v| v == clip.id) {
        for (s, t) in u.syllables.iter().zip(&clip.onsets_s) {
            println!(
                "      {:<7} true {:7.3} got {:7.3}–{:7.3} confidence {:.2}",
                s.syllable.pinyin,
                t + d.shift_s,
                s.start_s,
                s.end_s,
                s.confidence
            );
        }
        for p in &u.pauses {
            println!("      pause {:.3}–{:.3}", p.start_s, p.end_s);
        }
    }
    let errors = u
        .syllables
        .iter()
        .zip(&clip.onsets_s)
        .map(|(s, t)| (s.start_s - t - d.shift_s).abs() * 1000.0)
        .collect();
    // 50 ms of slack: the boundary files' own tolerance at the edges.
    let outside = u
        .syllables
        .iter()
        .filter(|s| {
            s.end_s <= clip.first_s + d.shift_s - 0.05
                || s.start_s >= clip.last_end_s + d.shift_s + 0.05
        })
        .count()
        + usize::from(
            u.syllables
                .first()
                .is_some_and(|s| s.start_s < clip.first_s + d.shift_s - 0.1),
        );
    (errors, outside)
}

#[test]
fn snr_sweep_and_degradations_table() {
    let clips = load();
    let config = TimingConfig::default();
    let mut conditions = vec![Condition::Clean];
    for kind in [Noise::White, Noise::Pink, Noise::Babble] {
        for snr in [20.0, 10.0, 5.0] {
            conditions.push(Condition::Noise(kind, snr));
        }
    }
    conditions.extend([
        Condition::Room(0.3),
        Condition::Room(0.5),
        Condition::Room(0.8),
        Condition::Telephone,
        Condition::Breath,
        Condition::Clicks,
        Condition::Ramp,
        Condition::HumDc,
        Condition::Quiet,
        Condition::Clipped,
        Condition::Trimmed,
    ]);
    let only = std::env::var("LIPBENCH_SWEEP").ok();
    println!(
        "{:<22} {:>5} {:>9} {:>9} {:>9} {:>8}",
        "condition", "syl", "median", "p90", "worst", "outside"
    );
    let mut failures = Vec::new();
    for (ci, &cond) in conditions.iter().enumerate() {
        if only
            .as_ref()
            .is_some_and(|o| !cond.name().contains(o.as_str()))
        {
            continue;
        }
        let mut errors = Vec::new();
        let mut outside = 0;
        for (k, clip) in clips.iter().enumerate() {
            let d = degrade(clip, cond, &clips, 0x5EED ^ ((ci as u64) << 32) ^ k as u64);
            let (e, o) = measure(clip, &d, &config);
            if std::env::var_os("LIPBENCH_SEG_DETAIL").is_some() {
                let (m, p) = material::median_p90(&e);
                println!("    {} median {m:5.1} p90 {p:5.1} outside {o}", clip.id);
            }
            errors.extend(e);
            outside += o;
        }
        let (median, p90) = material::median_p90(&errors);
        let worst = errors.iter().copied().fold(0.0, f64::max);
        println!(
            "{:<22} {:>5} {:>6.1} ms {:>6.1} ms {:>6.0} ms {:>8}",
            cond.name(),
            errors.len(),
            median,
            p90,
            worst,
            outside
        );
        // Asserted: issue 10's clean bar, and its 10 dB SNR bar (median ≤ 20 ms, p90 ≤ 50 ms)
        // for white, pink and babble noise at 20 and 10 dB. Guards at the figures reached
        // (not issue 10's bar, which they miss): rooms of RT60 0.3 s (19 / 62 ms) and 0.5 s
        // (23 / 78 ms). Not asserted: 5 dB and RT60 0.8 s.
        let bar = match cond {
            Condition::Clean => Some((6.0, 12.0)),
            Condition::Noise(_, snr) if snr >= 10.0 => Some((20.0, 50.0)),
            Condition::Room(rt60) if rt60 <= 0.3 => Some((25.0, 70.0)),
            Condition::Room(rt60) if rt60 <= 0.5 => Some((30.0, 90.0)),
            Condition::Telephone
            | Condition::Quiet
            | Condition::Clipped
            | Condition::Ramp
            | Condition::Trimmed => Some((8.0, 30.0)),
            Condition::Breath | Condition::Clicks => Some((6.0, 12.0)),
            _ => None,
        };
        if let Some((m, p)) = bar
            && (median > m || p90 > p)
        {
            failures.push(format!(
                "{}: median {median:.1} / p90 {p90:.1} ms",
                cond.name()
            ));
        }
        if matches!(cond, Condition::Breath | Condition::Clicks) && outside > 0 {
            failures.push(format!(
                "{}: {outside} syllables in non-speech",
                cond.name()
            ));
        }
    }
    assert!(failures.is_empty(), "bars missed: {failures:#?}");
}

/// Bad input gets a clear error or a diagnostic naming the time, never a panic: silence,
/// noise only, a click only, and speech far shorter or longer than the text.
#[test]
fn bad_input_gets_a_diagnostic_not_a_panic() {
    let clips = load();
    let config = TimingConfig::default();
    let clip = clips.iter().find(|c| c.id == "dev05").unwrap();
    let rate = clip.audio.sample_rate_hz;
    let mut rng = Rng(1);
    let run = |audio: &Audio, transcript: &lipcore::syllable::Transcript| {
        let source = SourceAudio {
            source_name: "bad.wav",
            audio,
        };
        time(transcript, TimingSource::Audio(source), &config)
    };
    let silence = to_audio(rate, &vec![0.0; rate as usize]);
    let err = run(&silence, &clip.transcript).unwrap_err().to_string();
    assert!(err.contains("bad.wav") && err.contains("silent"), "{err}");
    let noise: Vec<f64> = (0..rate as usize * 2)
        .map(|_| 0.05 * rng.normal())
        .collect();
    let err = run(&to_audio(rate, &noise), &clip.transcript)
        .unwrap_err()
        .to_string();
    assert!(err.contains("no voiced sound"), "{err}");
    let mut click = vec![0.0; rate as usize];
    click[100] = 0.9;
    assert!(run(&to_audio(rate, &click), &clip.transcript).is_err());
    // A 13-syllable clip timed against a 54-syllable text: far too little speech.
    let long_text = material::transcript(
        &"我们今天去公园散步。".repeat(6),
        &"wo3 men5 jin1 tian1 qu4 gong1 yuan2 san4 bu4。".repeat(6),
    );
    let u = run(&clip.audio, &long_text).unwrap();
    assert_eq!(u.syllables.len(), 54);
    assert!(
        !u.diagnostics.is_empty(),
        "a diagnostic for speech far shorter than the text"
    );
    for d in &u.diagnostics {
        println!("short speech: {}", d.message);
    }
    // The same clip against a 2-syllable text: speech the text does not explain.
    let short_text = material::transcript("一个", "yi2 ge4");
    let u = run(&clip.audio, &short_text).unwrap();
    assert!(
        u.diagnostics.iter().any(|d| d.message.contains(" s")),
        "a diagnostic naming the time: {:?}",
        u.diagnostics
    );
    for d in &u.diagnostics {
        println!("long speech: {}", d.message);
    }
}
