//! Building a viseme library from raw captures (`lipcore::library::build`): recovery of known
//! cycles from synthetic captures made from the published library (when `../shared` is
//! present) and from ours, with random settings; error and warning paths.

use lipcore::blendshape::Channel;
use lipcore::generate::{GenerationConfig, generate};
use lipcore::library::build::{self, BuildConfig, BuildError, Take};
use lipcore::library::{LibraryOptions, VisemeLibrary};
use lipcore::livelink::{self, ParseOptions};
use lipcore::viseme::VisemeId;
use lipcore_testkit::material;
use lipcore_testkit::synthetic;
use synthetic::{Rng, Settings};

fn published() -> Option<VisemeLibrary> {
    let dir = material::shared_dir("the published library")?.join("reference/visemes-hust");
    let mut files = Vec::new();
    for id in VisemeId::ALL {
        let path = dir.join(id.file_name());
        match std::fs::read(&path) {
            Ok(bytes) => files.push((path.display().to_string(), bytes)),
            Err(_) => {
                eprintln!(
                    "skipping the published library: {} is not readable",
                    path.display()
                );
                return None;
            }
        }
    }
    let named: Vec<(&str, &[u8])> = files
        .iter()
        .map(|(n, b)| (n.as_str(), b.as_slice()))
        .collect();
    VisemeLibrary::load(
        &dir.display().to_string(),
        &named,
        &LibraryOptions::default(),
    )
    .ok()
}

/// What one recovery found: (PCC, RMSE) against the whole source cycle and against its
/// identifiable part (see `synthetic::identifiable`), over the source's nine most active
/// channels.
struct Recovery {
    whole: (f64, f64),
    identifiable: (f64, f64),
    lead_or_tail_at_rest: bool,
}

/// Builds one viseme from `takes` synthetic captures of `library`'s cycle.
fn recover(
    library: &VisemeLibrary,
    id: VisemeId,
    settings: &Settings,
    takes: usize,
    rng: &mut Rng,
) -> Result<Recovery, BuildError> {
    let source = library.viseme(id).frames();
    let captures: Vec<livelink::Capture> = (0..takes)
        .map(|k| {
            let text = synthetic::make_capture(source, &library.rest(), settings, rng);
            livelink::parse(&format!("{id}_{k}.csv"), &text, &ParseOptions::default()).unwrap()
        })
        .collect();
    let names: Vec<String> = (0..takes).map(|k| format!("{id}_{k}.csv")).collect();
    let takes: Vec<Take<'_>> = captures
        .iter()
        .zip(&names)
        .map(|(capture, name)| Take {
            name,
            capture,
            range_s: None,
        })
        .collect();
    let built = build::build_viseme(id, &takes, None, &BuildConfig::default())?;
    let channels = synthetic::most_active(source, 9);
    let part = synthetic::identifiable(source, &library.rest(), &channels, 0.03);
    Ok(Recovery {
        whole: synthetic::recovery(&built.frames, source, &channels),
        identifiable: synthetic::recovery(&built.frames, &part, &channels),
        lead_or_tail_at_rest: part.len() < source.len(),
    })
}

fn moving(library: &VisemeLibrary) -> Vec<VisemeId> {
    VisemeId::ALL
        .into_iter()
        .filter(|&id| {
            let v = library.viseme(id);
            lipcore::blendshape::Channel::ALL
                .into_iter()
                .any(|c| v.range(c) > 0.05)
        })
        .collect()
}

/// What a capture set must reach: the visemes that meet the bar (PCC ≥ 0.95, RMSE ≤
/// 0.03) in every set, how many meet it per set at least, and the mean PCC over visemes.
struct Bars<'a> {
    at_bar: &'a [VisemeId],
    min_at_bar: usize,
    min_mean_pcc: f64,
}

/// Recovers every moving viseme of `library` from captures with random settings (one per
/// seed). Prints, per viseme, mean PCC and RMSE over the source's nine most active channels
/// against the identifiable part of the source cycle and against the whole cycle (they differ
/// only where the cycle opens or closes with a stretch at the rest pose, which no capture with
/// rest gaps can delimit: our own library, never the published one), and whether the issue's
/// bar (PCC ≥ 0.95, RMSE ≤ 0.03) is met.
///
/// **The bar is not met for every viseme yet** (see the printed table and the accuracy section
/// of `lipcore::library::build`): the visemes in `bars.at_bar` must meet it in every set; for
/// the others the test guards what is reached (every moving viseme builds, the count at the
/// bar and the mean PCC per set), so that a regression fails. Published library, seeds 1–3:
/// 13, 11 and 12 of 13 at the bar, mean PCC 0.994, 0.989, 0.991 (before the 20 Hz low-pass
/// and the mean without clamped values: 12, 11, 11 and
/// 0.992, 0.988, 0.984; before only the first slowing of a move from rest was read as its
/// pause and the foot of a rise corrected for the low-pass's spread: 11, 10, 9; before the
/// cycle starts were read from what precedes the rise: 7, 5, 5 and 0.962, 0.919, 0.925).
/// Ours: 12, 11 and 9 of 14, mean PCC 0.956, 0.952, 0.927.
fn check_recovery(
    library: &VisemeLibrary,
    label: &str,
    seeds: std::ops::Range<u64>,
    seconds: f64,
    bars: &Bars<'_>,
) {
    let mut failures = Vec::new();
    for seed in seeds {
        let mut rng = Rng(seed);
        let settings = Settings::random(&mut rng, seconds);
        let (mut at_bar, mut pcc_sum, mut count) = (0, 0.0, 0);
        for id in moving(library) {
            match recover(library, id, &settings, 1, &mut rng) {
                Ok(r) => {
                    let (pcc, rmse) = r.identifiable;
                    let ok = pcc >= 0.95 && rmse <= 0.03;
                    at_bar += usize::from(ok);
                    pcc_sum += pcc;
                    count += 1;
                    println!(
                        "{label} seed {seed} {id:<7} identifiable PCC {pcc:.3} RMSE {rmse:.4} | whole PCC {:.3} RMSE {:.4} {}{}",
                        r.whole.0,
                        r.whole.1,
                        if ok { "bar met" } else { "bar missed" },
                        if r.lead_or_tail_at_rest {
                            " (rest lead/tail)"
                        } else {
                            ""
                        }
                    );
                    if !ok && bars.at_bar.contains(&id) {
                        failures.push(format!(
                            "seed {seed} {id}: PCC {pcc:.3} RMSE {rmse:.4}, the bar is PCC ≥ 0.95 and RMSE ≤ 0.03 ({settings:?})"
                        ));
                    }
                }
                Err(e) => failures.push(format!("seed {seed} {id}: {e} ({settings:?})")),
            }
        }
        let mean = pcc_sum / count.max(1) as f64;
        println!("{label} seed {seed}: {at_bar} of {count} at the bar, mean PCC {mean:.3}");
        if at_bar < bars.min_at_bar || mean < bars.min_mean_pcc {
            failures.push(format!(
                "seed {seed}: {at_bar} of {count} at the bar (guard {}), mean PCC {mean:.3} (guard {}) ({settings:?})",
                bars.min_at_bar, bars.min_mean_pcc
            ));
        }
    }
    assert!(failures.is_empty(), "{label}:\n{}", failures.join("\n"));
}

#[test]
fn recovers_the_published_visemes_from_synthetic_captures() {
    let Some(library) = published() else { return };
    use VisemeId::*;
    let bars = Bars {
        at_bar: &[
            V1Bpm, V3D, V4Gkh, V5Jqx, V6Zcs, V7Zh, V8A, V9O, V11I, V13V, V14Ai,
        ],
        min_at_bar: 11,
        min_mean_pcc: 0.985,
    };
    check_recovery(&library, "published", 1..4, 40.0, &bars);
}

/// The published V2_F has no lip motion (all zeros): its captures build as a still viseme,
/// with a warning naming it, never an error.
#[test]
fn the_published_v2_f_builds_as_a_still_viseme_with_a_warning() {
    let Some(library) = published() else { return };
    for seed in 1..4 {
        let mut rng = Rng(seed);
        let settings = Settings::random(&mut rng, 40.0);
        let source = library.viseme(VisemeId::V2F).frames();
        let text = synthetic::make_capture(source, &library.rest(), &settings, &mut rng);
        let capture = livelink::parse("V2_F.csv", &text, &ParseOptions::default()).unwrap();
        let take = Take {
            name: "V2_F.csv",
            capture: &capture,
            range_s: None,
        };
        let built = build::build_viseme(VisemeId::V2F, &[take], None, &BuildConfig::default())
            .unwrap_or_else(|e| panic!("seed {seed}: {e} ({settings:?})"));
        assert!(built.no_motion, "seed {seed}: {:?}", built.warnings);
        assert!(
            built.warnings.iter().any(|w| w.contains("V2_F")),
            "seed {seed}: {:?}",
            built.warnings
        );
    }
}

#[test]
fn recovers_our_visemes_from_synthetic_captures() {
    let library = VisemeLibrary::embedded().unwrap();
    let bars = Bars {
        at_bar: &[],
        min_at_bar: 9,
        min_mean_pcc: 0.92,
    };
    check_recovery(&library, "ours", 1..4, 40.0, &bars);
}

#[test]
fn a_still_viseme_is_a_warning_and_too_few_cycles_an_error_naming_it() {
    let library = VisemeLibrary::embedded().unwrap();
    let mut rng = Rng(7);
    let settings = Settings::random(&mut rng, 20.0);
    let still = vec![library.rest(); 60];
    let text = synthetic::make_capture(&still, &library.rest(), &settings, &mut rng);
    let capture = livelink::parse("still.csv", &text, &ParseOptions::default()).unwrap();
    let take = Take {
        name: "still.csv",
        capture: &capture,
        range_s: None,
    };
    let built = build::build_viseme(VisemeId::V2F, &[take], None, &BuildConfig::default()).unwrap();
    assert!(built.no_motion);
    assert!(
        built.warnings.iter().any(|w| w.contains("no motion")),
        "{:?}",
        built.warnings
    );
    assert_eq!(built.frames.len(), 60);

    // Two cycles only.
    let settings = Settings {
        seconds: 3.2,
        ..Settings::random(&mut Rng(3), 3.0)
    };
    let source = library.viseme(VisemeId::V8A).frames();
    let text = synthetic::make_capture(source, &library.rest(), &settings, &mut rng);
    let capture = livelink::parse("short.csv", &text, &ParseOptions::default()).unwrap();
    let take = Take {
        name: "short.csv",
        capture: &capture,
        range_s: None,
    };
    let err =
        build::build_viseme(VisemeId::V8A, &[take], None, &BuildConfig::default()).unwrap_err();
    assert!(err.to_string().contains("viseme V8_A"), "{err}");
}

/// Builds all 14 visemes of `library` from one synthetic capture each.
fn build_all(library: &VisemeLibrary, seed: u64) -> VisemeLibrary {
    let mut rng = Rng(seed);
    let settings = Settings::random(&mut rng, 40.0);
    let captures: Vec<(VisemeId, livelink::Capture)> = VisemeId::ALL
        .into_iter()
        .map(|id| {
            let text = synthetic::make_capture(
                library.viseme(id).frames(),
                &library.rest(),
                &settings,
                &mut rng,
            );
            (
                id,
                livelink::parse(&format!("{id}.csv"), &text, &ParseOptions::default()).unwrap(),
            )
        })
        .collect();
    let inputs: Vec<(VisemeId, Vec<Take<'_>>)> = captures
        .iter()
        .map(|(id, capture)| {
            (
                *id,
                vec![Take {
                    name: id.name(),
                    capture,
                    range_s: None,
                }],
            )
        })
        .collect();
    let built = build::build_library(&inputs, None, &BuildConfig::default()).unwrap();
    VisemeLibrary::from_frames("built", built.frames(), &LibraryOptions::default()).unwrap()
}

/// The round trip: S1–S4 generated (method D) with the built library and with its source,
/// compared on jawOpen, printed per sentence; the bar, PCC ≥ 0.95, asserted.
fn round_trip(source: &VisemeLibrary, label: &str) {
    let built = build_all(source, 11);
    let config = GenerationConfig::default();
    for (name, specs) in material::SENTENCES {
        let u = material::sentence(specs);
        let energy = material::envelope(&u, 60.0);
        let a = generate(&u, source, Some(&energy), &config)
            .unwrap()
            .trajectory;
        let b = generate(&u, &built, Some(&energy), &config)
            .unwrap()
            .trajectory;
        let pcc =
            lipcore::metrics::pearson(&a.channel(Channel::JawOpen), &b.channel(Channel::JawOpen))
                .unwrap();
        println!(
            "{label} {name}: jawOpen PCC {pcc:.3} ({})",
            if pcc >= 0.95 { "bar met" } else { "bar missed" }
        );
        assert!(
            pcc >= 0.95,
            "{label} {name}: jawOpen PCC {pcc:.3}, below 0.95"
        );
    }
}

#[test]
fn round_trip_through_a_built_library_keeps_s1_to_s4() {
    if let Some(library) = published() {
        round_trip(&library, "published");
    }
    round_trip(&VisemeLibrary::embedded().unwrap(), "ours");
}
