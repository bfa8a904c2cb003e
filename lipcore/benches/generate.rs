//! Method D on a 30 s passage with its audio: WAV decode + RMS envelope + generation, against
//! the target of ≥ 5,000× real time on one core (30 s of speech in ≤ 6 ms; issue 3 §7).
//!
//! **The material** (built in set-up, not measured): the first 30 s of the scenario passage
//! (`scenarios/audio/passage.wav`, espeak-ng, 22.05 kHz 16-bit mono, 47 s), cut where it is
//! silent: at the middle of the last pause of its timing file (`passage.json`) that starts
//! before 30 s — the comma pause after 一边聊天, at 29.43 s — and padded with digital silence
//! to exactly 30.0 s (661,500 samples), then encoded as a 16-bit mono WAV in memory. Its text
//! is the passage's Hanzi up to the last syllable before the cut (101 syllables, ending
//! …一边聊天), closed with `。`, read by `text::read`; its syllables are placed by
//! `timing::time` from the timing file's entries before the cut (the exact boundaries espeak-ng
//! reported), with the audio (so the utterance lasts the audio's 30 s and the tail is trailing
//! silence). The utterance is therefore what `lipbench generate --text T --wav F --timing J`
//! would generate from.
//!
//! **Measured:**
//! - `method D, 30 s passage: WAV decode + RMS + generation` — `audio::decode_wav` of the WAV
//!   bytes, `audio::rms_envelope` on the 60 FPS frame grid, and `generate::generate` by method
//!   D: the target's figure;
//! - `30 s passage: WAV decode + RMS only`;
//! - `method X, 30 s passage: generation only` for each method, with the envelope precomputed;
//! - `30 s passage: Live Link CSV of method D` — `livelink::write_to` of method D's trajectory
//!   (1,800 rows of 61 columns) into a `String`: `blendshapes.csv`'s text; the same `, buffered
//!   writer`, through a `BufWriter` as the application writes its CSVs.
//!
//! Run: `cargo bench -p lipcore --bench generate`. × real time = 30 s / the reported time.

mod support;

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use lipcore::audio::{Audio, decode_wav, rms_envelope};
use lipcore::generate::{GenerationConfig, Method, frame_count, generate};
use lipcore::library::VisemeLibrary;
use lipcore::syllable::Utterance;
use lipcore::text::{TextConfig, read};
use lipcore::timing::{SourceAudio, TimingConfig, TimingFile, TimingSource, time};
use lipcore_testkit::material;

/// Length of the benchmark passage, seconds.
const PASSAGE_S: f64 = 30.0;
/// The name errors would quote for the cut audio.
const WAV_NAME: &str = "passage_30s.wav";

/// The first 30 s of the scenario passage as WAV bytes, and its timed utterance.
fn passage() -> (Vec<u8>, Utterance) {
    let dir = material::scenario_dir();
    let clip = material::clips(&dir)
        .into_iter()
        .find(|c| c.id == "passage")
        .expect("scenarios/audio/index.tsv lists `passage`");
    let full = decode_wav(
        "passage.wav",
        &std::fs::read(dir.join("passage.wav")).unwrap(),
    )
    .unwrap();
    let json = std::fs::read(dir.join("passage.json")).unwrap();
    let file = TimingFile::parse("passage.json", &json, None).unwrap();

    // Cut in the middle of the last pause that starts before 30 s.
    let pause = file
        .entries
        .iter()
        .rfind(|e| e.is_silence() && e.start_s > 0.0 && e.start_s < PASSAGE_S)
        .expect("passage.json has a pause before 30 s");
    let cut_s = 0.5 * (pause.start_s + pause.end_s);
    let rate = f64::from(full.sample_rate_hz);
    let mut samples = full.samples[..(cut_s * rate).round() as usize].to_vec();
    samples.resize((PASSAGE_S * rate).round() as usize, 0.0);
    let audio = Audio {
        sample_rate_hz: full.sample_rate_hz,
        samples,
    };
    let wav = support::wav_pcm16(&audio);

    let cut_file = TimingFile {
        entries: file
            .entries
            .iter()
            .filter(|e| e.end_s <= cut_s)
            .cloned()
            .collect(),
        ..file.clone()
    };
    let spoken = cut_file.entries.iter().filter(|e| !e.is_silence()).count();
    // The passage's Hanzi through its `spoken`-th Han character.
    let mut text = String::new();
    let mut han = 0;
    for c in clip.hanzi.chars() {
        if han == spoken {
            break;
        }
        text.push(c);
        han += usize::from(support::is_han(c));
    }
    text.push('。');
    let transcript = read(&text, &TextConfig::default()).unwrap();
    assert_eq!(transcript.syllables().count(), spoken, "{text}");
    let decoded = decode_wav(WAV_NAME, &wav).unwrap();
    let source = TimingSource::File {
        file: &cut_file,
        audio: Some(SourceAudio {
            source_name: WAV_NAME,
            audio: &decoded,
        }),
    };
    let utterance = time(&transcript, source, &TimingConfig::default()).unwrap();
    assert!((utterance.duration_s - PASSAGE_S).abs() < 1e-9);
    println!(
        "generate passage: {:.1} s of audio at {} Hz (speech cut at {cut_s:.3} s), {} \
         syllables, {} pauses: {text}; × real time = {PASSAGE_S} s / time per iteration",
        utterance.duration_s,
        audio.sample_rate_hz,
        utterance.syllables.len(),
        utterance.pauses.len(),
    );
    (wav, utterance)
}

fn bench(c: &mut Criterion) {
    let library = VisemeLibrary::embedded().expect("the embedded library loads");
    let (wav, utterance) = passage();
    let d = GenerationConfig::default();
    assert_eq!(d.method, Method::D);

    c.bench_function(
        "method D, 30 s passage: WAV decode + RMS + generation",
        |b| {
            b.iter(|| {
                let audio = decode_wav(WAV_NAME, black_box(&wav)).unwrap();
                let n_frames = frame_count(utterance.duration_s, d.frame_rate_hz);
                let energy = rms_envelope(&audio, d.frame_rate_hz, d.energy.window_s, n_frames);
                generate(black_box(&utterance), &library, Some(&energy), &d).expect("generates")
            })
        },
    );
    c.bench_function("30 s passage: WAV decode + RMS only", |b| {
        b.iter(|| {
            let audio = decode_wav(WAV_NAME, black_box(&wav)).unwrap();
            let n_frames = frame_count(utterance.duration_s, d.frame_rate_hz);
            rms_envelope(&audio, d.frame_rate_hz, d.energy.window_s, n_frames)
        })
    });
    let audio = decode_wav(WAV_NAME, &wav).unwrap();
    let n_frames = frame_count(utterance.duration_s, d.frame_rate_hz);
    let energy = rms_envelope(&audio, d.frame_rate_hz, d.energy.window_s, n_frames);
    let trajectory = generate(&utterance, &library, Some(&energy), &d)
        .expect("generates")
        .trajectory;
    c.bench_function("30 s passage: Live Link CSV of method D", |b| {
        b.iter(|| {
            let mut text = String::with_capacity(1 << 21);
            lipcore::livelink::write_to(black_box(&trajectory), &mut text).expect("writes");
            text
        })
    });
    // The same through an `io::Write` buffer, as the application writes its files (one
    // `write_all` per `write_str`): what a piece-by-piece writer pays per call shows here.
    c.bench_function(
        "30 s passage: Live Link CSV of method D, buffered writer",
        |b| {
            b.iter(|| {
                let mut sink = IoText(std::io::BufWriter::with_capacity(1 << 16, std::io::sink()));
                lipcore::livelink::write_to(black_box(&trajectory), &mut sink).expect("writes");
                sink
            })
        },
    );
    for method in Method::ALL {
        let config = GenerationConfig {
            method,
            ..GenerationConfig::default()
        };
        c.bench_function(
            &format!("method {method}, 30 s passage: generation only"),
            |b| b.iter(|| generate(black_box(&utterance), &library, Some(&energy), &config)),
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

/// A [`std::fmt::Write`] over an [`std::io::Write`], one `write_all` per piece (the
/// application's `TextSink`).
struct IoText<W: std::io::Write>(W);

impl<W: std::io::Write> std::fmt::Write for IoText<W> {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        self.0.write_all(s.as_bytes()).map_err(|_| std::fmt::Error)
    }
}
