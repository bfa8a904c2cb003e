//! One scenario's whole pipeline (issue 6), and the share of it the recordings take (issue 5):
//! the 47 s `passage` scenario — text and audio → timed syllables → method D → retargeting and
//! the 14-DOF twin at 1 kHz → metrics — then its files: reports and CSVs, and the three
//! recordings. Figures print as × real time (47.4 s of speech).

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group, criterion_main};
use lipbench::config::PipelineConfig;
use lipbench::job::{self, Job, OutputSet};
use lipbench::run_dir::{self, Manifest, OutputFile, RunDir};
use lipbench::run_record::Sources;
use lipbench::scenario::Scenario;

fn repo(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(relative)
}

fn bench(c: &mut Criterion) {
    let path = repo("scenarios/passage.toml");
    let scenario =
        Scenario::load(&path, &PipelineConfig::default()).unwrap_or_else(|e| panic!("{e:#}"));
    let library = lipcore::library::VisemeLibrary::embedded().unwrap_or_else(|e| panic!("{e}"));
    let model = sim::model::HeadModel::embedded_default().unwrap_or_else(|e| panic!("{e}"));
    let job = Job::of_scenario(&scenario, &library, &model, lipcore::generate::Method::D);
    let result = job::execute(&job).unwrap_or_else(|e| panic!("{e:#}"));
    let speech_s = result.front.utterance.duration_s;
    let dir = std::env::temp_dir().join(format!("lipbench-bench-scenario-{}", std::process::id()));
    let inputs: Vec<&Path> = Vec::new();
    eprintln!("passage: {speech_s:.1} s of speech; divide by the times below for × real time");

    let mut group = c.benchmark_group("passage scenario");
    group.sample_size(10);
    group.bench_function("pipeline (front end, D, twin, metrics)", |b| {
        b.iter(|| job::execute(black_box(&job)).unwrap_or_else(|e| panic!("{e:#}")))
    });
    group.bench_function("outputs without recordings", |b| {
        b.iter(|| {
            let out = RunDir::open(&dir, &inputs).unwrap_or_else(|e| panic!("{e:#}"));
            job::write_outputs(&out, "passage", &result, OutputSet { recordings: false })
                .unwrap_or_else(|e| panic!("{e:#}"));
            out.finish().unwrap_or_else(|e| panic!("{e:#}"))
        })
    });
    group.bench_function("recordings (rrd, mcap, ros2 mcap)", |b| {
        b.iter(|| {
            let sources = Sources::of_job(&result, "passage");
            run_dir::write_recordings(&dir, sources, &mut Manifest::default())
                .unwrap_or_else(|e| panic!("{e:#}"))
        })
    });
    group.finish();
    for file in [
        OutputFile::Recording,
        OutputFile::Mcap,
        OutputFile::Ros2Mcap,
    ] {
        let file = file.name();
        let bytes = std::fs::metadata(dir.join(file)).map_or(0, |m| m.len());
        eprintln!(
            "{file}: {:.2} MB, {:.2} MB per minute of speech",
            bytes as f64 / 1e6,
            bytes as f64 / 1e6 / (speech_s / 60.0)
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
