//! The text front end on a natural passage of 1,156 Han characters
//! (`tests/data/passage.txt`), reported as characters per second and × real time at a speaking
//! rate of 4.5 syllables per second; and on the 186 lines of the normalisation development set
//! (`tests/data/normalisation.tsv`: times, dates, codes, units, English words and letters),
//! each read on its own as a robot's line is, reported as characters per second. The English
//! dictionary is decoded once, on first use, before measuring (its cost is printed).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use lipcore::text::polyphone::PhraseDictionary;
use lipcore::text::{TextConfig, read};

const PASSAGE: &str = include_str!("../tests/data/passage.txt");
/// Typical Mandarin speaking rate, syllables per second.
const SYLLABLES_PER_S: f64 = 4.5;

fn text(c: &mut Criterion) {
    let config = TextConfig::default();
    let transcript = read(PASSAGE, &config).expect("the passage reads");
    let syllables = transcript.syllables().count();
    let chars = PASSAGE.chars().count();
    let speech_s = syllables as f64 / SYLLABLES_PER_S;
    eprintln!(
        "passage: {chars} chars, {syllables} syllables = {speech_s:.1} s of speech at \
         {SYLLABLES_PER_S} syllables/s; × real time = {speech_s:.1} s / (time per iteration)"
    );

    let mut group = c.benchmark_group("text");
    group.throughput(Throughput::Elements(chars as u64));
    group.bench_function("read_passage", |b| {
        b.iter(|| read(black_box(PASSAGE), black_box(&config)))
    });
    group.finish();

    let lines: Vec<&str> = include_str!("../tests/data/normalisation.tsv")
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .filter_map(|l| l.split('\t').next())
        .collect();
    let line_chars: usize = lines.iter().map(|l| l.chars().count()).sum();
    let first = std::time::Instant::now();
    let _ = read("WiFi", &config);
    eprintln!(
        "normalisation set: {} lines, {line_chars} chars; first English read (dictionary \
         decode) took {:.1} ms",
        lines.len(),
        first.elapsed().as_secs_f64() * 1e3
    );
    let mut group = c.benchmark_group("text");
    group.throughput(Throughput::Elements(line_chars as u64));
    group.bench_function("read_normalisation_lines", |b| {
        b.iter(|| {
            for line in &lines {
                let _ = black_box(read(black_box(line), black_box(&config)));
            }
        })
    });
    group.finish();

    // Since the table is built at compile time (build.rs), this is what opening it costs.
    c.bench_function("text/parse_phrase_dictionary_once", |b| {
        b.iter(PhraseDictionary::parse_embedded)
    });
}

criterion_group!(benches, text);
criterion_main!(benches);
