//! The whole front end — text + audio → timed viseme sequences — on a passage of more than
//! 1,000 Han characters with real audio, against the target of ≥ 1,000× real time on one core
//! (issue 2 §5).
//!
//! **The material** (built in set-up, not measured): every committed clip at 22.05 kHz — the
//! ten scenario clips (`scenarios/audio/`, among them the 47 s passage) and the five espeak-ng
//! test clips at that rate (`tests/data/speech/`: dev06, dev18, dev30, held02, held12) — in
//! index order, repeated until the text holds at least 1,000 Han characters. Each clip is
//! decoded with `audio::decode_wav` (held02 is 32-bit float; the rest 16-bit), the decoded
//! samples are concatenated with 0.3 s of silence between clips (on top of each clip's own
//! leading and trailing silence), and the whole is encoded once as a 16-bit mono WAV in memory,
//! so the measured path starts from WAV bytes. lipcore has no resampler, hence one rate; 22.05
//! kHz is the rate of the scenario audio and, with the most samples per second of the two
//! common rates, the more demanding choice. The clips' texts are joined with `。` (appended to
//! a clip whose text does not already end in `。！？`), so the text's sentence pauses fall on
//! the silences between clips.
//!
//! **Measured** (one core, one iteration = the whole passage):
//! - `front_end/decode+text+timing` — `audio::decode_wav` of the WAV bytes, `text::read` of
//!   the passage, and `timing::time` with `TimingSource::Audio`: segmentation of the audio into
//!   the text's syllables and pauses, and the viseme slots of every syllable. This is what
//!   `lipbench syllables TEXT --wav F` does between reading the files and printing, and the
//!   figure the target applies to;
//! - `front_end/text` — `text::read` alone;
//! - `front_end/timing` — `timing::time` alone, on the decoded audio and the read transcript;
//! - `front_end/decode` — `audio::decode_wav` alone.
//!
//! × real time = the audio's duration (printed at start-up) / the time per iteration.
//! Set-up also checks that the text and the audio agree (same syllable count) and prints the
//! segmentation's onset error against the clips' exact boundary files, so the figure is known
//! to be for work that is right, not only fast.
//!
//! **Figures** (314.9 s of audio; a shared 2-core AMD EPYC at load 1.9–3.5; the two builds
//! run back to back, `--save-baseline before` then `--baseline before`, twice):
//!
//! | | d26f182 | after branch h18 |
//! |---|---|---|
//! | `decode+text+timing` | 200–203 ms (1,550–1,570× real time) | 101–110 ms (2,860–3,130×) |
//! | `timing` | 190–200 ms | 95–101 ms |
//!
//! h18 changed no bit of the results (`tests/front_end_bits.rs`): the per-sample band pass
//! keeps its filter states in registers (`features::block_pass`), the F0 track allocates
//! nothing per frame and takes four lags per dot product, the programme skips unreachable
//! predecessors, and the check for non-finite samples is vectorised. In a profile of
//! `timing` after it, the per-sample pass (`block_pass`) is a third, about 4 ns a sample,
//! near the latency of its biquad recursion (four dependent operations a sample); the rest
//! of `analyze` (the F0 track, mostly) a quarter; the programme (`Problem::solve`) a sixth.
//!
//! Run: `cargo bench -p lipcore --bench front_end` (`LIPBENCH_BENCH_DETAIL=1` also prints every
//! syllable's onset error in set-up).

mod support;

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use lipcore::audio::{Audio, decode_wav};
use lipcore::text::{TextConfig, read};
use lipcore::timing::{SourceAudio, TimingConfig, TimingSource, time};
use lipcore_testkit::material;

/// The sample rate of every clip used.
const SAMPLE_RATE_HZ: u32 = 22_050;
/// The passage holds at least this many Han characters.
const MIN_HAN_CHARS: usize = 1_000;
/// Silence inserted between consecutive clips, seconds.
const GAP_S: f64 = 0.3;
/// The name errors would quote for the concatenated audio.
const WAV_NAME: &str = "front_end_passage.wav";

/// The concatenated material.
struct Passage {
    /// The text, Hanzi with punctuation.
    text: String,
    /// A 16-bit mono WAV of the audio.
    wav: Vec<u8>,
    /// Clips used, counting repeats.
    clips: usize,
    /// Syllables, by the clips' index files.
    syllables: usize,
    /// Exact onsets of every syllable on the passage's timeline, seconds (from the clips'
    /// boundary files, shifted by each clip's offset).
    true_onsets_s: Vec<f64>,
}

/// One clip, decoded, with its text and exact syllable onsets.
struct Clip {
    hanzi: String,
    syllables: usize,
    audio: Audio,
    onsets_s: Vec<f64>,
}

fn load_clips() -> Vec<Clip> {
    let dirs: [PathBuf; 2] = [material::scenario_dir(), material::speech_dir()];
    let mut clips = Vec::new();
    for dir in &dirs {
        for clip in material::clips(dir) {
            if clip.sample_rate_hz != SAMPLE_RATE_HZ {
                continue;
            }
            let name = format!("{}.wav", clip.id);
            let bytes = std::fs::read(dir.join(&name)).unwrap();
            let audio = decode_wav(&name, &bytes).unwrap();
            assert_eq!(audio.sample_rate_hz, SAMPLE_RATE_HZ, "{name}");
            let onsets_s: Vec<f64> = material::truth(dir, &clip.id)
                .iter()
                .map(|t| t.start_s)
                .collect();
            assert_eq!(onsets_s.len(), clip.syllables, "{name}: boundary file");
            clips.push(Clip {
                hanzi: clip.hanzi,
                syllables: clip.syllables,
                audio,
                onsets_s,
            });
        }
    }
    assert_eq!(clips.len(), 15, "the 22.05 kHz clips of both index files");
    clips
}

fn passage() -> Passage {
    let clips = load_clips();
    let gap = vec![0.0f32; (GAP_S * f64::from(SAMPLE_RATE_HZ)).round() as usize];
    let mut samples: Vec<f32> = Vec::new();
    let mut text = String::new();
    let mut han = 0;
    let mut used = 0;
    let mut syllables = 0;
    let mut true_onsets_s = Vec::new();
    for clip in clips.iter().cycle() {
        if han >= MIN_HAN_CHARS {
            break;
        }
        if !samples.is_empty() {
            samples.extend_from_slice(&gap);
        }
        let offset_s = samples.len() as f64 / f64::from(SAMPLE_RATE_HZ);
        true_onsets_s.extend(clip.onsets_s.iter().map(|t| t + offset_s));
        samples.extend_from_slice(&clip.audio.samples);
        text.push_str(&clip.hanzi);
        if !clip.hanzi.ends_with(['。', '！', '？']) {
            text.push('。');
        }
        han += clip.hanzi.chars().filter(|&c| support::is_han(c)).count();
        syllables += clip.syllables;
        used += 1;
    }
    let audio = Audio {
        sample_rate_hz: SAMPLE_RATE_HZ,
        samples,
    };
    Passage {
        text,
        wav: support::wav_pcm16(&audio),
        clips: used,
        syllables,
        true_onsets_s,
    }
}

fn bench(c: &mut Criterion) {
    let p = passage();
    let text_config = TextConfig::default();
    let timing_config = TimingConfig::default();

    // The inputs of the partial benchmarks, and the checks that the work is right.
    let audio = decode_wav(WAV_NAME, &p.wav).unwrap();
    let transcript = read(&p.text, &text_config).unwrap();
    assert_eq!(
        transcript.syllables().count(),
        p.syllables,
        "the text reads as many syllables as the audio holds"
    );
    let source = SourceAudio {
        source_name: WAV_NAME,
        audio: &audio,
    };
    let utterance = time(&transcript, TimingSource::Audio(source), &timing_config).unwrap();
    assert_eq!(utterance.syllables.len(), p.syllables);
    assert!(utterance.syllables.iter().all(|s| !s.slots.is_empty()));
    let errors_s: Vec<f64> = utterance
        .syllables
        .iter()
        .zip(&p.true_onsets_s)
        .map(|(s, t)| (s.start_s - t).abs())
        .collect();
    let (median_s, p90_s) = material::median_p90(&errors_s);
    if std::env::var_os("LIPBENCH_BENCH_DETAIL").is_some() {
        for (k, (s, t)) in utterance.syllables.iter().zip(&p.true_onsets_s).enumerate() {
            println!(
                "{k:4} {:<7} true {t:8.3} got {:8.3} err {:+7.0} ms",
                s.syllable.pinyin,
                s.start_s,
                (s.start_s - t) * 1e3
            );
        }
    }
    let slots: usize = utterance.syllables.iter().map(|s| s.slots.len()).sum();
    println!(
        "front-end passage: {} clips at {} Hz, {} characters ({} Han), {} syllables, {} viseme \
         slots, {} pauses; {:.1} s of audio ({} bytes of WAV); onset error vs. the boundary \
         files: median {:.1} ms, p90 {:.1} ms; × real time = {:.1} s / time per iteration",
        p.clips,
        SAMPLE_RATE_HZ,
        p.text.chars().count(),
        p.text.chars().filter(|&c| support::is_han(c)).count(),
        p.syllables,
        slots,
        utterance.pauses.len(),
        audio.duration_s(),
        p.wav.len(),
        median_s * 1e3,
        p90_s * 1e3,
        audio.duration_s(),
    );

    let mut group = c.benchmark_group("front_end");
    // 50 samples of the ~0.1 s whole-front-end iteration fit criterion's default 5 s.
    group.sample_size(50);
    group.bench_function("decode+text+timing", |b| {
        b.iter(|| {
            let transcript = read(black_box(&p.text), &text_config).unwrap();
            let audio = decode_wav(WAV_NAME, black_box(&p.wav)).unwrap();
            let source = SourceAudio {
                source_name: WAV_NAME,
                audio: &audio,
            };
            time(&transcript, TimingSource::Audio(source), &timing_config).unwrap()
        })
    });
    group.bench_function("text", |b| {
        b.iter(|| read(black_box(&p.text), &text_config).unwrap())
    });
    group.bench_function("timing", |b| {
        b.iter(|| {
            let source = SourceAudio {
                source_name: WAV_NAME,
                audio: black_box(&audio),
            };
            time(
                black_box(&transcript),
                TimingSource::Audio(source),
                &timing_config,
            )
            .unwrap()
        })
    });
    group.bench_function("decode", |b| {
        b.iter(|| decode_wav(WAV_NAME, black_box(&p.wav)).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
