//! Building a viseme library from raw captures (issue 12 §3): 14 visemes from 14 one-minute
//! synthetic captures, against the target of ≤ 1 s on one core.
//!
//! **The material** (made in set-up, not measured): for each of our 14 visemes (`visemes/`,
//! embedded) one 60 s capture made by `lipcore_testkit::synthetic` with fixed settings
//! — 60 Hz (the worst case: twice the rows of a 30 Hz export), cycles of 0.7–1.4 s with
//! amplitudes 0.8–1.2 and rest gaps of 0.3–1.0 s, tracking noise σ 0.008 and tremor 0.008,
//! 3 lost-tracking bursts a minute — written as Live Link Face CSV text (61 columns).
//!
//! **Measured:**
//! - `build 14 visemes from 14 × 60 s captures (parsed)`: `library::build::build_library` on
//!   the parsed captures — the target's figure;
//! - `parse + build …`: the same with `livelink::parse` of the 14 CSV texts included (what
//!   the command does besides writing files).
//!
//! Run: `cargo bench -p lipcore --bench library_build`.
//!
//! **Figures** (2026-12-22, a 2-core machine shared with other builds, so ±30 % with its
//! load): build 133–205 ms (the build before the issue-12 segmentation work: 241 ms), parse +
//! build 236–316 ms — within the target with room to spare. After the cycle-start changes of
//! the same day (first slowing, foot after the filter's spread, approach into a hold as one
//! movement), back to back with the build before them: 146–151 ms against 144–152 ms at a
//! load of 3.6–3.9 (parse + build 256–276 ms), 197–217 ms against 170–214 ms at 5–6: no
//! difference beyond the load's noise. 2026-12-24 (the 20 Hz low-pass capped by the capture's
//! rate, the mean without clamped values; `approach_regression` on), back to back with
//! the build before them at a load of 5.7–7.4: 211–227 ms against 192 ms (parse + build
//! 359–459 ms against 379 ms): about a tenth slower (the clamp-free mean's two passes over
//! every channel of every aligned cycle), well within the target.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use lipcore::library::VisemeLibrary;
use lipcore::library::build::{BuildConfig, Take, build_library};
use lipcore::livelink::{self, Capture, ParseOptions};
use lipcore::viseme::VisemeId;
use lipcore_testkit::synthetic;
use synthetic::{Rng, Settings};

fn material() -> Vec<(VisemeId, String, String)> {
    let library = VisemeLibrary::embedded().expect("embedded library");
    let mut rng = Rng(12);
    VisemeId::ALL
        .into_iter()
        .map(|id| {
            let settings = Settings {
                seconds: 60.0,
                rate_hz: 60,
                duration: (0.7, 1.4),
                amplitude: (0.8, 1.2),
                gap: (0.3, 1.0),
                transition: (0.0, 0.1),
                noise: 0.008,
                tremor: 0.008,
                tremor_hz: (3.0, 9.0),
                lost_per_min: 3.0,
                lost_frames: (1, 30),
                rest_jitter: 0.01,
                start_s: 3600.0,
                arkit_52: false,
                capital_s: true,
            };
            let text = synthetic::make_capture(
                library.viseme(id).frames(),
                &library.rest(),
                &settings,
                &mut rng,
            );
            (id, format!("{id}.csv"), text)
        })
        .collect()
}

fn parse_all(material: &[(VisemeId, String, String)]) -> Vec<Capture> {
    material
        .iter()
        .map(|(_, name, text)| {
            livelink::parse(name, text, &ParseOptions::default()).expect("parses")
        })
        .collect()
}

fn build(material: &[(VisemeId, String, String)], captures: &[Capture]) -> usize {
    let inputs: Vec<(VisemeId, Vec<Take<'_>>)> = material
        .iter()
        .zip(captures)
        .map(|((id, name, _), capture)| {
            (
                *id,
                vec![Take {
                    name,
                    capture,
                    range_s: None,
                }],
            )
        })
        .collect();
    let built = build_library(&inputs, None, &BuildConfig::default()).expect("builds");
    built.visemes.iter().map(|v| v.kept).sum()
}

fn bench(c: &mut Criterion) {
    let material = material();
    let captures = parse_all(&material);
    let kept = build(&material, &captures);
    eprintln!("{kept} cycles kept over the 14 visemes");
    let mut group = c.benchmark_group("library_build");
    group.sample_size(10);
    group.bench_function("build 14 visemes from 14 × 60 s captures (parsed)", |b| {
        b.iter(|| black_box(build(&material, &captures)))
    });
    group.bench_function("parse + build 14 visemes from 14 × 60 s captures", |b| {
        b.iter(|| {
            let captures = parse_all(&material);
            black_box(build(&material, &captures))
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
