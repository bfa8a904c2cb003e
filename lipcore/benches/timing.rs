//! Timing-stage throughput, reported as × real time of the audio processed:
//! - `decode+segment/passage`: decode the 47 s scenario passage (22.05 kHz, 16-bit) and cut it
//!   into its 166 syllables from the audio alone — the whole audio path of `lipbench syllables`;
//! - `decode/passage` and `segment/passage` separately;
//! - `timing_file/passage`: the same utterance timed from its JSON timing file;
//! - `analyze/passage`: the segmenter's feature extraction alone (most of `segment`).
//!
//! `cargo bench -p lipcore --bench timing` prints the time per iteration; × real time is the
//! clip's duration divided by it (printed once at start-up).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use lipcore::audio::decode_wav;
use lipcore::timing::{SourceAudio, TimingConfig, TimingFile, TimingSource, time};
use lipcore_testkit::material;

fn bench(c: &mut Criterion) {
    let dir = material::scenario_dir();
    let clip = material::clips(&dir)
        .into_iter()
        .find(|c| c.id == "passage")
        .expect("scenarios/audio/index.tsv lists `passage`");
    let wav = std::fs::read(dir.join("passage.wav")).unwrap();
    let json = std::fs::read(dir.join("passage.json")).unwrap();
    let transcript = material::transcript(&clip.hanzi, &clip.pinyin);
    let config = TimingConfig::default();
    let audio = decode_wav("passage.wav", &wav).unwrap();
    let file = TimingFile::parse("passage.json", &json, None).unwrap();
    println!(
        "passage: {:.1} s of audio, {} syllables; × real time = {:.1} s / time per iteration",
        audio.duration_s(),
        clip.syllables,
        audio.duration_s()
    );

    let mut group = c.benchmark_group("timing");
    group.bench_function("decode+segment/passage", |b| {
        b.iter(|| {
            let audio = decode_wav("passage.wav", black_box(&wav)).unwrap();
            let source = TimingSource::Audio(SourceAudio {
                source_name: "passage.wav",
                audio: &audio,
            });
            black_box(time(&transcript, source, &config).unwrap())
        })
    });
    group.bench_function("decode/passage", |b| {
        b.iter(|| black_box(decode_wav("passage.wav", black_box(&wav)).unwrap()))
    });
    group.bench_function("segment/passage", |b| {
        b.iter(|| {
            let source = TimingSource::Audio(SourceAudio {
                source_name: "passage.wav",
                audio: &audio,
            });
            black_box(time(&transcript, source, &config).unwrap())
        })
    });
    group.bench_function("timing_file/passage", |b| {
        b.iter(|| {
            let file = TimingFile::parse("passage.json", black_box(&json), None).unwrap();
            let source = TimingSource::File {
                file: &file,
                audio: Some(SourceAudio {
                    source_name: "passage.wav",
                    audio: &audio,
                }),
            };
            black_box(time(&transcript, source, &config).unwrap())
        })
    });
    group.bench_function("analyze/passage", |b| {
        b.iter(|| {
            black_box(lipcore::timing::segment::analyze(
                &audio,
                &config.segmentation,
            ))
        })
    });
    let _ = file;
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
