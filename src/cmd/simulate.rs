//! `lipbench simulate`: executes a blendshape trajectory on the digital twin.
//!
//! Reads a Live Link Face CSV, retargets it to actuator commands with the model's W, runs the
//! twin and writes `sim.json` (the report, see `sim/REPORT.md`), `commands.csv`,
//! `actuators.csv`, `cables.csv`, `achieved.csv` (the virtual face capture of the twin, Live
//! Link Face layout) and `tracked.csv` (W⁺ of the servo positions) into the output directory,
//! atomically. Never overwrites an input.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use lipcore::livelink;

use super::ConfigArgs;
use crate::io;
use crate::run_dir::{self, Manifest, OutputFile, RunDir};
use crate::run_record::Sources;

/// Arguments of `lipbench simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Blendshape trajectory to execute (Live Link Face CSV, as `lipbench generate` writes).
    #[arg(long, value_name = "F.csv")]
    pub blendshapes: PathBuf,
    /// Robot head model (TOML); the built-in head14 when absent.
    #[arg(long, value_name = "F.toml")]
    pub model: Option<PathBuf>,
    /// Physics rate, Hz (100–100 000; default: the configuration's, 1000).
    #[arg(long, value_name = "N", value_parser = super::step_hz)]
    pub step_hz: Option<f64>,
    /// Frame rate the trajectory is resampled to, Hz (1–1000).
    #[arg(long, value_name = "N", default_value_t = 60.0, value_parser = super::frame_rate_hz)]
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

/// The fewest frames a trajectory must have to be simulated and compared with what the twin
/// achieved (the comparison's lag search needs four).
const MIN_FRAMES: usize = 4;

/// Runs `lipbench simulate`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let model = crate::load::model(args.model.as_deref())?;
    let source = args.blendshapes.display().to_string();
    let text = io::read_text(&args.blendshapes)?;
    let capture = livelink::parse(&source, &text, &livelink::ParseOptions::default())?;
    for warning in &capture.warnings {
        eprintln!("warning: {warning}");
    }
    // Its length is bounded by the parser (`livelink::MAX_CAPTURE_S`, the same 2 hours as
    // `pipeline::MAX_SPEECH_S`), before resampling allocates for it.
    let trajectory = capture.resample(args.fps);
    if trajectory.len() < MIN_FRAMES {
        anyhow::bail!(
            "{source}: at --fps {} the trajectory has {} frame(s) ({:.3} s); simulating and \
             comparing it needs at least {MIN_FRAMES}",
            args.fps,
            trajectory.len(),
            trajectory.duration_s()
        );
    }
    let mut config = args.config.load()?.simulation;
    if let Some(step_hz) = args.step_hz {
        config.step_hz = step_hz;
    }
    let run = sim::run::simulate(&model, &trajectory, &config)
        .with_context(|| format!("cannot simulate {source} on {}", model.name()))?;
    let reference = args
        .capture
        .as_deref()
        .map(|p| crate::load::capture(p, args.fps))
        .transpose()?;
    for warning in reference.iter().flat_map(|c| &c.warnings) {
        eprintln!("warning: {warning}");
    }
    let metrics =
        crate::results::run_metrics(&trajectory, Some(&run.achieved), reference.as_ref())?;
    let inputs: Vec<&Path> = [
        Some(&args.blendshapes),
        args.model.as_ref(),
        args.capture.as_ref(),
    ]
    .into_iter()
    .flatten()
    .map(PathBuf::as_path)
    .collect();
    let out = RunDir::open(&args.out, &inputs)?;
    let mut manifest = Manifest::default();
    run_dir::write_sim(&args.out, &run, &mut manifest)?;
    if !args.no_record {
        let sources = Sources {
            name: "simulate",
            generated: &trajectory,
            syllables: &[],
            energy: None,
            sim: Some(&run),
            capture: reference.as_ref(),
            metrics: &metrics,
        };
        run_dir::write_recordings(&args.out, sources, &mut manifest)?;
    }
    out.finish()?;
    print!("{}", super::sim_summary(&run));
    if let Some(c) = &metrics.achieved_vs_capture {
        println!(
            "{}",
            crate::results::describe_comparison("achieved vs the capture", c)
        );
    }
    println!(
        "wrote {} in {}",
        OutputFile::names(&OutputFile::SIM).join(", "),
        args.out.display()
    );
    if manifest.contains(OutputFile::Recording) {
        println!("{}", run_dir::how_to_open_recordings(&args.out));
    }
    Ok(ExitCode::SUCCESS)
}
