//! `lipbench visemes build`: a viseme library from raw Live Link Face captures of repeated
//! pronunciations (the processing is `lipcore::library::build`; this is the file glue).
//!
//! # Inputs
//! - Captures named for their viseme: a file whose name starts with a viseme name followed by
//!   anything but a letter or digit (`V1_BPM.csv`, `V1_BPM_take2.csv`, `v8_a-02.csv`). Any
//!   number of takes per viseme. A file whose name starts with `neutral` or `rest` is a
//!   capture of the neutral face: the rest pose is its median.
//! - Or a manifest (`--manifest F.toml`), paths relative to the manifest's directory:
//!
//!   ```toml
//!   neutral = ["neutral.csv"]          # optional
//!   [[take]]
//!   file = "session.csv"
//!   viseme = "V1_BPM"
//!   start_s = 0.0                      # optional: a time range of the file (its own seconds)
//!   end_s = 62.5
//!   ```
//!
//! # Outputs (in `--out DIR`, each written atomically; inputs are never overwritten)
//! `V1_BPM.csv` … `V14_AI.csv` (61-column Live Link Face, loadable by `--visemes DIR`),
//! `build.json` (the build report: configuration, per viseme its takes, every cycle found with
//! why it was rejected, the per-channel spread), `build.md` (the same for people) and one
//! `V*.svg` per viseme (the kept, aligned cycles over the fused mean).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context as _, bail};
use lipcore::blendshape::Channel;
use lipcore::library::build::{self, LibraryBuild, Take, VisemeBuild};
use lipcore::livelink::{self, Capture, ParseOptions};
use lipcore::trajectory::Trajectory;
use lipcore::viseme::VisemeId;
use serde::{Deserialize, Serialize};

use crate::cmd::ConfigArgs;
use crate::plot::{self, Figure, Panel, Series};

/// Arguments of `lipbench visemes build`.
#[derive(Debug, clap::Args)]
pub struct BuildArgs {
    /// Raw captures: `V1_BPM*.csv` … `V14_AI*.csv` (any number of takes each), and
    /// optionally `neutral*.csv` (the rest pose).
    pub captures: Vec<PathBuf>,
    /// Output directory (created if needed).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// A TOML manifest mapping files, or time ranges of them, to visemes.
    #[arg(long, value_name = "F.toml")]
    pub manifest: Option<PathBuf>,
    /// Frames per built viseme (overrides `library.frames`; default 60).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Configuration (`[library]` section; `--set library.lowpass_hz=10`).
    #[command(flatten)]
    pub config: ConfigArgs,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    #[serde(default)]
    neutral: Vec<PathBuf>,
    #[serde(default)]
    take: Vec<ManifestTake>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ManifestTake {
    file: PathBuf,
    viseme: VisemeId,
    start_s: Option<f64>,
    end_s: Option<f64>,
}

/// One take to read: which file, which viseme, which range.
#[derive(Debug, Clone)]
struct Planned {
    file: PathBuf,
    viseme: VisemeId,
    range_s: Option<(f64, f64)>,
}

/// The viseme a capture file is named for, if any: its name starts with the viseme's name
/// (any case) followed by the end of the stem or a character that is not a letter or digit.
pub fn viseme_of_file(path: &Path) -> Option<VisemeId> {
    let stem = path.file_stem()?.to_string_lossy().to_ascii_lowercase();
    VisemeId::ALL.into_iter().find(|id| {
        let name = id.name().to_ascii_lowercase();
        stem.strip_prefix(&name).is_some_and(|rest| {
            rest.chars()
                .next()
                .is_none_or(|c| !c.is_ascii_alphanumeric())
        })
    })
}

fn is_neutral(path: &Path) -> bool {
    path.file_stem()
        .map(|s| s.to_string_lossy().to_ascii_lowercase())
        .is_some_and(|s| s.starts_with("neutral") || s.starts_with("rest"))
}

fn plan(args: &BuildArgs) -> anyhow::Result<(Vec<Planned>, Vec<PathBuf>)> {
    let mut takes = Vec::new();
    let mut neutral = Vec::new();
    for path in &args.captures {
        if is_neutral(path) {
            neutral.push(path.clone());
        } else if let Some(viseme) = viseme_of_file(path) {
            takes.push(Planned {
                file: path.clone(),
                viseme,
                range_s: None,
            });
        } else {
            bail!(
                "{}: cannot tell which viseme this capture is: name it for its viseme \
                 (V1_BPM….csv … V14_AI….csv), neutral….csv for the rest pose, or map it in \
                 --manifest",
                path.display()
            );
        }
    }
    if let Some(manifest_path) = &args.manifest {
        let text = crate::io::read_text(manifest_path)?;
        let manifest: Manifest = toml::from_str(&text)
            .map_err(|e| anyhow::anyhow!("{}: {e}", manifest_path.display()))?;
        let base = manifest_path.parent().unwrap_or(Path::new("."));
        neutral.extend(manifest.neutral.iter().map(|p| base.join(p)));
        for (i, t) in manifest.take.iter().enumerate() {
            let range_s = match (t.start_s, t.end_s) {
                (None, None) => None,
                (a, b) => {
                    let (a, b) = (a.unwrap_or(0.0), b.unwrap_or(f64::INFINITY));
                    if !(a.is_finite() && a >= 0.0 && b > a) {
                        bail!(
                            "{}: take {} ({}): start_s {a} and end_s {b} are not a time range \
                             (0 ≤ start_s < end_s)",
                            manifest_path.display(),
                            i + 1,
                            t.file.display()
                        );
                    }
                    Some((a, b))
                }
            };
            takes.push(Planned {
                file: base.join(&t.file),
                viseme: t.viseme,
                range_s,
            });
        }
    }
    if takes.is_empty() {
        bail!("no captures given: pass V1_BPM….csv … V14_AI….csv files or --manifest F.toml");
    }
    Ok((takes, neutral))
}

fn read_capture(path: &Path, cache: &mut BTreeMap<PathBuf, Capture>) -> anyhow::Result<()> {
    if cache.contains_key(path) {
        return Ok(());
    }
    let text = crate::io::read_text(path)?;
    let capture = livelink::parse(&path.display().to_string(), &text, &ParseOptions::default())?;
    for warning in &capture.warnings {
        eprintln!("warning: {warning}");
    }
    cache.insert(path.to_path_buf(), capture);
    Ok(())
}

/// Runs `lipbench visemes build`.
pub fn run(args: BuildArgs) -> anyhow::Result<ExitCode> {
    let mut config = args.config.load()?.library;
    if let Some(frames) = args.frames {
        config.frames = frames;
    }
    config.validate().map_err(|e| anyhow::anyhow!("{e}"))?;
    let (planned, neutral_files) = plan(&args)?;
    let mut captures: BTreeMap<PathBuf, Capture> = BTreeMap::new();
    for p in planned.iter().map(|p| &p.file).chain(&neutral_files) {
        read_capture(p, &mut captures)?;
    }
    let neutral_captures: Vec<&Capture> = neutral_files
        .iter()
        .filter_map(|p| captures.get(p))
        .collect();
    let neutral =
        if neutral_captures.is_empty() {
            None
        } else {
            Some(build::neutral_rest(&neutral_captures, &config).context(
                "the neutral capture(s) hold no tracked frame to take the rest pose from",
            )?)
        };
    let names: Vec<String> = planned
        .iter()
        .map(|p| match p.range_s {
            Some((a, b)) if b.is_finite() => format!("{} [{a} s – {b} s]", p.file.display()),
            Some((a, _)) => format!("{} [{a} s –]", p.file.display()),
            None => p.file.display().to_string(),
        })
        .collect();
    let mut inputs: Vec<(VisemeId, Vec<Take<'_>>)> = Vec::new();
    for (p, name) in planned.iter().zip(&names) {
        let Some(capture) = captures.get(&p.file) else {
            continue;
        };
        let take = Take {
            name,
            capture,
            range_s: p.range_s,
        };
        match inputs.iter_mut().find(|(v, _)| *v == p.viseme) {
            Some((_, takes)) => takes.push(take),
            None => inputs.push((p.viseme, vec![take])),
        }
    }
    let built = build::build_library(&inputs, neutral, &config)?;
    for warning in built.warnings() {
        eprintln!("warning: {warning}");
    }
    write_outputs(&args.out, &built, &planned, &neutral_files)?;
    // The result must load as a library, exactly as `--visemes DIR` will load it.
    let library = crate::load::library(Some(&args.out))
        .with_context(|| format!("the built library {} does not load", args.out.display()))?;
    for warning in library.warnings() {
        eprintln!("warning: {warning}");
    }
    let kept: usize = built.visemes.iter().map(|v| v.kept).sum();
    let found: usize = built.visemes.iter().map(|v| v.cycles.len()).sum();
    eprintln!(
        "built 14 visemes from {} take(s): {kept} of {found} cycles kept; wrote {}",
        planned.len(),
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

#[derive(Serialize)]
struct Report<'a> {
    inputs: Vec<String>,
    neutral: Vec<String>,
    #[serde(flatten)]
    build: &'a LibraryBuild,
}

fn write_outputs(
    out: &Path,
    built: &LibraryBuild,
    planned: &[Planned],
    neutral: &[PathBuf],
) -> anyhow::Result<()> {
    let mut files: Vec<(String, String)> = Vec::new();
    for v in &built.visemes {
        let trajectory = Trajectory {
            frame_rate_hz: 60.0,
            start_s: 0.0,
            frames: v.frames.clone(),
        };
        files.push((v.viseme.file_name(), livelink::write(&trajectory)));
        files.push((
            format!("{}.svg", v.viseme.name()),
            plot::render(&viseme_figure(v)),
        ));
    }
    let report = Report {
        inputs: planned
            .iter()
            .map(|p| p.file.display().to_string())
            .collect(),
        neutral: neutral.iter().map(|p| p.display().to_string()).collect(),
        build: built,
    };
    files.push((
        "build.json".into(),
        serde_json::to_string_pretty(&report)? + "\n",
    ));
    files.push(("build.md".into(), markdown(built)));
    let names: Vec<&str> = files.iter().map(|(n, _)| n.as_str()).collect();
    let inputs: Vec<&Path> = planned
        .iter()
        .map(|p| p.file.as_path())
        .chain(neutral.iter().map(PathBuf::as_path))
        .collect();
    crate::io::refuse_to_overwrite(out, &names, &inputs)?;
    for (name, contents) in &files {
        crate::io::write_atomic(&out.join(name), contents.as_bytes())?;
    }
    Ok(())
}

/// One viseme's figure: a panel per active channel (up to 6), the kept aligned cycles in grey
/// under the fused mean.
pub fn viseme_figure(v: &VisemeBuild) -> Figure {
    let panels = v
        .active_channels
        .iter()
        .take(6)
        .map(|&c| {
            let mut series: Vec<Series> = v
                .aligned_cycles
                .iter()
                .map(|cycle| Series {
                    label: String::new(),
                    values: cycle.iter().map(|p| p.get(c)).collect(),
                    color: "#c8c8c8".into(),
                    dashed: false,
                })
                .collect();
            let (color, _) = plot::channel_style(c);
            series.push(Series {
                label: "fused mean".into(),
                values: v.frames.iter().map(|p| p.get(c)).collect(),
                color: color.to_string(),
                dashed: false,
            });
            let spread = v
                .spread
                .iter()
                .find(|s| s.channel == c)
                .map_or(0.0, |s| s.value);
            Panel {
                title: format!("{c} (spread {spread:.3})"),
                x_range: (0.0, 1.0),
                y_range: (0.0, 1.0),
                x_label: format!("τ ({} frames)", v.frames.len()),
                series,
                markers: Vec::new(),
            }
        })
        .collect();
    let rejected = v.cycles.len() - v.kept;
    Figure {
        title: format!("{}: {} kept cycles over the fused mean", v.viseme, v.kept),
        subtitle: format!(
            "{} take(s), {} cycle(s) found, {rejected} rejected; grey: kept cycles after DTW \
             alignment; colour: the fused mean{}",
            v.takes.len(),
            v.cycles.len(),
            if v.no_motion {
                " (no motion: rest pose held)"
            } else {
                ""
            }
        ),
        columns: 3,
        plot_width: plot::DEFAULT_PLOT_WIDTH,
        panels,
    }
}

fn markdown(built: &LibraryBuild) -> String {
    let mut md = String::from("# Viseme library build\n\n");
    let _ = writeln!(
        md,
        "Rest pose from {}. Each viseme: {} frames. Parameters: `build.json` → `config` (the \
         `[library]` section).\n",
        if built.neutral {
            "the neutral capture"
        } else {
            "each take's quiet stretches"
        },
        built.config.frames
    );
    md.push_str(
        "| viseme | takes | cycles found | kept | rejected | period (s) | largest spread |\n",
    );
    md.push_str("|---|---|---|---|---|---|---|\n");
    for v in &built.visemes {
        let periods: Vec<String> = v
            .takes
            .iter()
            .filter_map(|t| t.period_s.map(|p| format!("{p:.2}")))
            .collect();
        let top = v
            .spread
            .iter()
            .max_by(|a, b| a.value.total_cmp(&b.value))
            .map_or(String::from("–"), |s| {
                format!("{} {:.3}", s.channel, s.value)
            });
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} |",
            v.viseme,
            v.takes.len(),
            v.cycles.len(),
            v.kept,
            v.cycles.len() - v.kept,
            if periods.is_empty() {
                "–".into()
            } else {
                periods.join(", ")
            },
            if v.no_motion { "no motion".into() } else { top }
        );
    }
    for v in &built.visemes {
        let _ = writeln!(md, "\n## {}\n", v.viseme);
        for w in &v.warnings {
            let _ = writeln!(md, "- **warning:** {w}");
        }
        for (i, t) in v.takes.iter().enumerate() {
            let _ = writeln!(
                md,
                "- take {}: `{}`, {:.1} s, period {}, rest from {}, {} cycle(s){}{}",
                i + 1,
                t.name,
                t.duration_s,
                t.period_s.map_or("–".into(), |p| format!("{p:.2} s")),
                t.rest_from,
                t.cycles_found,
                if t.gap_s > 0.0 {
                    format!(", {:.2} s in tracking gaps", t.gap_s)
                } else {
                    String::new()
                },
                if t.still {
                    " — no motion, left out"
                } else {
                    ""
                }
            );
        }
        let rejected: Vec<_> = v.cycles.iter().filter(|c| !c.kept).collect();
        if !rejected.is_empty() {
            md.push_str("\nRejected cycles:\n\n");
            for c in rejected {
                let _ = writeln!(
                    md,
                    "- take {}, {:.2}–{:.2} s: {}",
                    c.take + 1,
                    c.start_s,
                    c.end_s,
                    c.rejected_because.as_deref().unwrap_or("")
                );
            }
        }
        if !v.no_motion {
            let active: Vec<String> = v.active_channels.iter().map(Channel::to_string).collect();
            let spread: Vec<String> = v
                .active_channels
                .iter()
                .filter_map(|c| v.spread.iter().find(|s| s.channel == *c))
                .map(|s| format!("{} {:.3}", s.channel, s.value))
                .collect();
            let _ = writeln!(md, "\nActive channels: {}.", active.join(", "));
            let _ = writeln!(md, "Spread (RMS around the mean): {}.", spread.join(", "));
        }
        let _ = writeln!(md, "\n![{}]({}.svg)", v.viseme, v.viseme.name());
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_names_map_to_visemes() {
        let v = |s: &str| viseme_of_file(Path::new(s));
        assert_eq!(v("V1_BPM.csv"), Some(VisemeId::V1Bpm));
        assert_eq!(v("dir/V1_BPM_take2.csv"), Some(VisemeId::V1Bpm));
        assert_eq!(v("v10_e-3.csv"), Some(VisemeId::V10E));
        assert_eq!(v("V14_AI.csv"), Some(VisemeId::V14Ai));
        assert_eq!(v("V1_BPMX.csv"), None);
        assert_eq!(v("session.csv"), None);
        assert!(is_neutral(Path::new("neutral_face.csv")));
    }
}
