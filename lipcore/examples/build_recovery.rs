//! Recovery of a library's visemes from synthetic captures, over seed sets, as
//! `lipcore/tests/library_build.rs` measures it (per seed, `Settings::random` and one capture
//! per moving viseme; against the identifiable part of the source cycle on its nine most
//! active channels; the bar PCC ≥ 0.95 and RMSE ≤ 0.03): the figures of the accuracy
//! section of `lipcore::library::build`. A miss marked `g` meets the bar once the fused
//! amplitude about rest is set to the source's (what the repetitions' random amplitudes
//! leave, not the segmentation).
//!
//! Run: `LIPBENCH_SHARED=../shared cargo run --release -p lipcore --example build_recovery --
//! 1-3:40 1-8:40 101-110:60 201-210:60` (each argument a seed range and the captures'
//! seconds). Options: `--ours` (our embedded library instead of the published one),
//! `--only=V13_V` (one viseme), `-v` (every viseme and the settings, the low-pass cut-off used, a miss's fitted gain), `-c` (every cycle found,
//! against the truth of where the repetition lies), `-d` (a missed viseme's built cycle beside
//! its source, and each aligned cycle's value at two thirds on its most active channel), `cfg={"lowpass_hz":15}` (configuration fields as JSON, the rest default).

use lipcore::blendshape::{Channel, Pose};
use lipcore::library::build::{self, BuildConfig, Take};
use lipcore::library::{LibraryOptions, VisemeLibrary};
use lipcore::livelink::{self, ParseOptions};
use lipcore::viseme::VisemeId;
use lipcore_testkit::{material, synthetic};
use synthetic::{Rng, Settings};

fn published() -> VisemeLibrary {
    let dir = material::shared_dir("the published library")
        .expect("set LIPBENCH_SHARED")
        .join("reference/visemes-hust");
    let files: Vec<(String, Vec<u8>)> = VisemeId::ALL
        .into_iter()
        .map(|id| {
            let path = dir.join(id.file_name());
            (path.display().to_string(), std::fs::read(&path).unwrap())
        })
        .collect();
    let named: Vec<(&str, &[u8])> = files
        .iter()
        .map(|(n, b)| (n.as_str(), b.as_slice()))
        .collect();
    VisemeLibrary::load("published", &named, &LibraryOptions::default()).unwrap()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let verbose = args.iter().any(|a| a == "-v");
    let cycles = args.iter().any(|a| a == "-c");
    let ours = args.iter().any(|a| a == "--ours");
    let dump = args.iter().any(|a| a == "-d");
    let only: Option<String> = args
        .iter()
        .find_map(|a| a.strip_prefix("--only=").map(str::to_string));
    let library = if ours {
        VisemeLibrary::embedded().unwrap()
    } else {
        published()
    };
    // `cfg={"approach_pause":0.7}`: the configuration's fields as JSON (the rest default).
    let config: BuildConfig = args
        .iter()
        .find_map(|a| a.strip_prefix("cfg="))
        .map_or_else(BuildConfig::default, |j| serde_json::from_str(j).unwrap());
    let moving: Vec<VisemeId> = VisemeId::ALL
        .into_iter()
        .filter(|&id| {
            let v = library.viseme(id);
            Channel::ALL.into_iter().any(|c| v.range(c) > 0.05)
        })
        .collect();
    for arg in args
        .iter()
        .filter(|a| !a.starts_with('-') && !a.starts_with("cfg="))
    {
        let (range, seconds) = arg.split_once(':').unwrap_or((arg, "40"));
        let (lo, hi) = range.split_once('-').unwrap_or((range, range));
        let (lo, hi): (u64, u64) = (lo.parse().unwrap(), hi.parse().unwrap());
        let seconds: f64 = seconds.parse().unwrap();
        let mut per_viseme = vec![0usize; moving.len()];
        let (mut total, mut met, mut pcc_sum) = (0usize, 0usize, 0.0);
        for seed in lo..=hi {
            let mut rng = Rng(seed);
            let settings = Settings::random(&mut rng, seconds);
            if verbose {
                println!("settings {settings:?}");
            }
            let mut line = String::new();
            for (vi, &id) in moving.iter().enumerate() {
                let source = library.viseme(id).frames();
                let (text, truth) =
                    synthetic::make_timed_capture(source, &library.rest(), &settings, &mut rng);
                let capture = livelink::parse("x.csv", &text, &ParseOptions::default()).unwrap();
                let take = Take {
                    name: "x.csv",
                    capture: &capture,
                    range_s: None,
                };
                let channels = synthetic::most_active(source, 9);
                let part = synthetic::identifiable(source, &library.rest(), &channels, 0.03);
                if only.as_ref().is_some_and(|o| o != id.name()) {
                    continue;
                }
                total += 1;
                match build::build_viseme(id, &[take], None, &config) {
                    Ok(b) => {
                        let (pcc, rmse) = synthetic::recovery(&b.frames, &part, &channels);
                        let ok = pcc >= 0.95 && rmse <= 0.03;
                        met += usize::from(ok);
                        per_viseme[vi] += usize::from(ok);
                        pcc_sum += pcc;
                        if !ok {
                            // With the fused amplitude about rest set to the source's (the
                            // least-squares gain): what the repetitions' random amplitudes
                            // leave (a `g` mark: the bar is met at the source's amplitude).
                            let rest = library.rest();
                            let n = b.frames.len();
                            let src = resampled(&part, n);
                            let (mut sxy, mut sxx) = (0.0, 0.0);
                            for (p, q) in b.frames.iter().zip(&src) {
                                for &c in &channels {
                                    let (x, y) = (p.get(c) - rest.get(c), q.get(c) - rest.get(c));
                                    sxy += x * y;
                                    sxx += x * x;
                                }
                            }
                            let g = if sxx > 0.0 { sxy / sxx } else { 1.0 };
                            let scaled: Vec<_> = b
                                .frames
                                .iter()
                                .map(|p| {
                                    let mut q = *p;
                                    for c in Channel::ALL {
                                        q.set(c, rest.get(c) + g * (p.get(c) - rest.get(c)));
                                    }
                                    q
                                })
                                .collect();
                            let (gp, gr) = synthetic::recovery(&scaled, &part, &channels);
                            let mark = if gp >= 0.95 && gr <= 0.03 { "g" } else { "" };
                            line.push_str(&format!(
                                " {id}({pcc:.3}/{rmse:.3}{mark}{})",
                                if verbose {
                                    format!(" gain {g:.3}")
                                } else {
                                    String::new()
                                }
                            ));
                        }
                        if verbose {
                            println!(
                                "seed {seed} {id:<7} PCC {pcc:.3} RMSE {rmse:.4} {} kept {}/{} low-pass {} Hz",
                                if ok { "ok" } else { "MISS" },
                                b.kept,
                                b.cycles.len(),
                                b.takes[0].lowpass_hz
                            );
                        }
                        if dump && !ok {
                            let mid: Vec<String> = b
                                .aligned_cycles
                                .iter()
                                .map(|w| format!("{:.2}", w[w.len() * 2 / 3].get(channels[0])))
                                .collect();
                            println!(
                                "  aligned cycles at 2/3 on {}: {}",
                                channels[0].arkit_name(),
                                mid.join(" ")
                            );
                            let n = b.frames.len();
                            let src = resampled(&part, n);
                            println!(
                                "  {id} built | source on {:?}",
                                &channels[..5]
                                    .iter()
                                    .map(|c| c.arkit_name())
                                    .collect::<Vec<_>>()
                            );
                            for i in (0..n).step_by(3) {
                                let row = |p: &lipcore::blendshape::Pose| {
                                    channels[..5]
                                        .iter()
                                        .map(|&c| format!("{:.3}", p.get(c)))
                                        .collect::<Vec<_>>()
                                        .join(" ")
                                };
                                println!("  {i:2} {} | {}", row(&b.frames[i]), row(&src[i]));
                            }
                        }
                        if cycles && (!ok || verbose) {
                            for c in &b.cycles {
                                // The truth span nearest this cycle.
                                let t = truth
                                    .iter()
                                    .min_by(|x, y| {
                                        (x.0 - c.start_s).abs().total_cmp(&(y.0 - c.start_s).abs())
                                    })
                                    .copied()
                                    .unwrap_or((0.0, 0.0));
                                println!(
                                    "    {:7.2}–{:7.2} truth {:7.2}–{:7.2} Δstart {:+.3} Δend {:+.3} {}",
                                    c.start_s,
                                    c.end_s,
                                    t.0,
                                    t.1,
                                    c.start_s - t.0,
                                    c.end_s - t.1,
                                    c.rejected_because.as_deref().unwrap_or("")
                                );
                            }
                        }
                    }
                    Err(e) => line.push_str(&format!(" {id}(ERR {e})")),
                }
            }
            println!("seed {seed}: missed{line}");
        }
        let names: Vec<String> = moving
            .iter()
            .zip(&per_viseme)
            .map(|(id, n)| format!("{id} {n}"))
            .collect();
        println!(
            "seeds {lo}–{hi} ({seconds} s): {met} of {total} at the bar, mean PCC {:.3}; per viseme: {}",
            pcc_sum / total.max(1) as f64,
            names.join(", ")
        );
    }
}

/// `part` resampled linearly to `n` frames, end to end (the source viseme on the built one's
/// frames).
fn resampled(part: &[Pose], n: usize) -> Vec<Pose> {
    (0..n)
        .map(|i| {
            let x = i as f64 * (part.len() - 1) as f64 / (n - 1) as f64;
            let k = (x.floor() as usize).min(part.len() - 1);
            let nx = part.get(k + 1).unwrap_or(&part[k]);
            part[k].lerp(nx, x - k as f64)
        })
        .collect()
}
