//! `lipbench simulate`: executes a blendshape trajectory on the digital twin.
//!
//! Reads a Live Link Face CSV, retargets it to actuator commands with the model's W, runs the
//! twin and writes `sim.json` (the report, see `sim/REPORT.md`), `commands.csv`,
//! `actuators.csv`, `cables.csv` and `achieved.csv` (the achieved-blendshape estimate in Live
//! Link Face layout) into the output directory, atomically. Never overwrites an input.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use lipcore::livelink;
use sim::model::HeadModel;
use sim::report::{Episode, LimitMap};
use sim::run::SimRun;

use crate::cmd::syllables::ConfigArgs;
use crate::io;

/// Arguments of `lipbench simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Blendshape trajectory to execute (Live Link Face CSV, as `lipbench generate` writes).
    #[arg(long, value_name = "F.csv")]
    pub blendshapes: PathBuf,
    /// Robot head model (TOML); the built-in head14 when absent.
    #[arg(long, value_name = "F.toml")]
    pub model: Option<PathBuf>,
    /// Physics rate, Hz (default: the configuration's, 1000).
    #[arg(long, value_name = "N")]
    pub step_hz: Option<f64>,
    /// Frame rate the trajectory is resampled to, Hz.
    #[arg(long, value_name = "N", default_value_t = 60.0)]
    pub fps: f64,
    /// A Live Link Face capture to compare the achieved motion with and show in the recordings.
    #[arg(long, value_name = "F.csv")]
    pub capture: Option<PathBuf>,
    /// Do not write the recordings (recording.rrd, run.mcap, run.ros2.mcap).
    #[arg(long)]
    pub no_record: bool,
    /// Output directory (created if needed).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Configuration file and overrides (the `[simulation]` section applies; `--step-hz`
    /// overrides it).
    #[command(flatten)]
    pub config: ConfigArgs,
}

/// The files [`write_run`] writes into its directory.
pub const OUTPUT_FILES: [&str; 5] = [
    "sim.json",
    "commands.csv",
    "actuators.csv",
    "cables.csv",
    "achieved.csv",
];

/// Runs `lipbench simulate`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    if !(args.fps.is_finite() && args.fps > 0.0) {
        anyhow::bail!("--fps must be a positive number, got {}", args.fps);
    }
    let model = load_model(args.model.as_deref())?;
    let source = args.blendshapes.display().to_string();
    let text = io::read_text(&args.blendshapes)?;
    let capture = livelink::parse(&source, &text, &livelink::ParseOptions::default())?;
    for warning in &capture.warnings {
        eprintln!("warning: {warning}");
    }
    let trajectory = capture.resample(args.fps);
    let mut config = args.config.load()?.simulation;
    if let Some(step_hz) = args.step_hz {
        config.step_hz = step_hz;
    }
    let run = sim::run::simulate(&model, &trajectory, &config)
        .with_context(|| format!("cannot simulate {source} on {}", model.name()))?;
    let reference = args
        .capture
        .as_deref()
        .map(|p| crate::job::read_capture(p, args.fps))
        .transpose()?;
    for warning in reference.iter().flat_map(|c| &c.warnings) {
        eprintln!("warning: {warning}");
    }
    let metrics = crate::job::run_metrics(&trajectory, Some(&run.achieved), reference.as_ref())?;
    let inputs: Vec<&Path> = [
        Some(&args.blendshapes),
        args.model.as_ref(),
        args.capture.as_ref(),
    ]
    .into_iter()
    .flatten()
    .map(PathBuf::as_path)
    .collect();
    io::refuse_to_overwrite(&args.out, &crate::outputs::files(), &inputs)?;
    write_run(&args.out, &run, &inputs)?;
    if !args.no_record {
        let sources = crate::recording::Sources {
            name: "simulate",
            generated: &trajectory,
            syllables: &[],
            energy: None,
            sim: Some(&run),
            capture: reference.as_ref(),
            metrics: &metrics,
        };
        let data = crate::recording::RecordData::of(sources);
        crate::record::write_all(&args.out, &data.record())
            .with_context(|| format!("cannot write the recordings in {}", args.out.display()))?;
    }
    print!("{}", summary(&run));
    if let Some(c) = &metrics.achieved_vs_capture {
        println!(
            "{}",
            crate::job::describe_comparison("achieved vs the capture", c)
        );
    }
    println!(
        "wrote {} in {}",
        OUTPUT_FILES.join(", "),
        args.out.display()
    );
    if !args.no_record {
        println!("{}", crate::outputs::how_to_open_recordings(&args.out));
    }
    Ok(ExitCode::SUCCESS)
}

/// The model at `path`, or the embedded default.
pub fn load_model(path: Option<&Path>) -> anyhow::Result<HeadModel> {
    match path {
        Some(p) => {
            let text = io::read_text(p)?;
            Ok(HeadModel::from_toml_str(&p.display().to_string(), &text)?)
        }
        None => Ok(HeadModel::embedded_default()?),
    }
}

/// Writes a run's outputs ([`OUTPUT_FILES`]) into `dir`, each atomically. Refuses (before
/// writing anything) when an output would replace one of `inputs`.
pub fn write_run(dir: &Path, run: &SimRun, inputs: &[&Path]) -> anyhow::Result<()> {
    io::refuse_to_overwrite(dir, &OUTPUT_FILES, inputs)?;
    let targets: Vec<PathBuf> = OUTPUT_FILES.iter().map(|f| dir.join(f)).collect();
    let json = serde_json::to_string_pretty(&run.report).context("cannot encode the report")?;
    let contents = [
        json + "\n",
        sim::csv::commands_csv(run),
        sim::csv::actuators_csv(run),
        sim::csv::cables_csv(run),
        livelink::write(&run.achieved),
    ];
    for (target, text) in targets.iter().zip(contents) {
        io::write_atomic(target, text.as_bytes())?;
    }
    Ok(())
}

/// `torque 3.2 % (longest 0.120 s at 1.000–1.120 s)` for each flag that was ever set.
fn flagged(fractions: &LimitMap<f64>, longest: &LimitMap<Option<Episode>>) -> Vec<String> {
    fractions
        .iter()
        .filter(|(_, fraction)| **fraction > 0.0)
        .map(|(limit, fraction)| {
            format!(
                "{} {:.1} % ({})",
                limit.name(),
                100.0 * fraction,
                episode(&longest[limit])
            )
        })
        .collect()
}

fn episode(e: &Option<Episode>) -> String {
    match e {
        Some(e) => format!(
            "longest {:.3} s at {:.3}–{:.3} s",
            e.duration_s, e.start_s, e.end_s
        ),
        None => String::new(),
    }
}

/// A short human summary: which actuators and cables hit a limit, and for how long.
pub fn summary(run: &SimRun) -> String {
    let r = &run.report;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "simulated {:.2} s ({} frames) on {} at {} Hz; jaw {:.3}..{:.3} rad",
        r.duration_s, r.frames, r.model, r.step_hz, r.jaw.min_angle_rad, r.jaw.max_angle_rad
    );
    let mut clean = Vec::new();
    for a in &r.actuators {
        if !a.saturated() {
            clean.push(a.name.as_str());
            continue;
        }
        let _ = writeln!(
            out,
            "  {}: {}; peak utilisation {:.2}",
            a.name,
            flagged(&a.fractions, &a.longest).join(", "),
            a.peaks.utilisation.value
        );
    }
    for c in &r.cables {
        let parts = flagged(&c.fractions, &c.longest);
        if !parts.is_empty() {
            let _ = writeln!(
                out,
                "  cable {}: {}; peak tension {:.2} N",
                c.name,
                parts.join(", "),
                c.peak_tension.value
            );
        }
    }
    if clean.is_empty() {
        let _ = writeln!(out, "  every actuator reached a limit");
    } else {
        let _ = writeln!(out, "  within limits: {}", clean.join(", "));
    }
    out
}
