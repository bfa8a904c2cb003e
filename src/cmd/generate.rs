//! `lipbench generate --text T [--wav F] [--timing F] [--method A|B|C|D] [--visemes DIR]
//! [--capture F] [--simulate [--model F]] --out DIR`: text (and audio) to a lip trajectory,
//! written as `DIR/blendshapes.csv` (Live Link Face layout) and `DIR/blendshapes.json`, with the
//! recordings (`recording.rrd`, `run.mcap`, and with `--simulate` `run.ros2.mcap`) and, with
//! `--simulate`, the digital twin's outputs (`sim.json`, `commands.csv`, `actuators.csv`,
//! `cables.csv`, `achieved.csv`, `tracked.csv`).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use lipcore::generate::Method;

use super::ConfigArgs;
use crate::job::{self, Job, OutputSet};
use crate::pipeline::{self, Inputs};
use crate::run_dir::{self, OutputFile, RunDir};

/// Arguments of `lipbench generate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The text: Hanzi, or pinyin with tone digits, tone marks or no tones.
    #[arg(long)]
    pub text: String,
    /// The audio of the text (WAV): timing from it when there is no timing file, and the
    /// energy envelope of method D.
    #[arg(long)]
    pub wav: Option<PathBuf>,
    /// A timing file for the text (JSON or TextGrid).
    #[arg(long)]
    pub timing: Option<PathBuf>,
    /// Generation method: A (static targets), B (dynamic visemes), C (fusion), D (fusion +
    /// energy + EMA; needs --wav). Default: the configuration's (D), or C without audio.
    #[arg(long)]
    pub method: Option<Method>,
    /// Viseme library: a directory of V1_BPM.csv … V14_AI.csv (default: the built-in one).
    #[arg(long)]
    pub visemes: Option<PathBuf>,
    /// A Live Link Face capture to compare with (PCC, RMSE, MAJ) and to show in the recordings.
    #[arg(long)]
    pub capture: Option<PathBuf>,
    /// Execute the trajectory on the digital twin (the built-in head14, or --model).
    #[arg(long)]
    pub simulate: bool,
    /// Robot head model (TOML) for --simulate.
    #[arg(long, requires = "simulate")]
    pub model: Option<PathBuf>,
    /// Do not write the recordings (recording.rrd, run.mcap, run.ros2.mcap).
    #[arg(long)]
    pub no_record: bool,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Configuration file and overrides.
    #[command(flatten)]
    pub config: ConfigArgs,
}

/// Runs `lipbench generate`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let config = args.config.load()?;
    let inputs = Inputs {
        text: &args.text,
        wav: args.wav.as_deref(),
        timing: args.timing.as_deref(),
    };
    // The viseme library loads beside the front end (neither needs the other); its error, if
    // both fail, is the one reported, as when it loaded first.
    let (library, front) = std::thread::scope(|scope| {
        let library = scope.spawn(|| crate::load::library(args.visemes.as_deref()));
        let t = Instant::now();
        let front = pipeline::front_end(inputs, &config).map(|f| (f, t.elapsed().as_secs_f64()));
        let library = crate::io::joined(library, || {
            "cannot load the viseme library: its loader panicked".to_string()
        });
        (library, front)
    });
    let library = library?;
    for warning in library.warnings() {
        eprintln!("warning: {}", warning.message);
    }
    let model = match args.simulate {
        true => Some(crate::load::model(args.model.as_deref())?),
        false => None,
    };
    let (method, note) =
        pipeline::choose_method(args.method, config.generation.method, args.wav.is_some());
    if let Some(note) = note {
        eprintln!("note: {note}");
    }
    let (front, front_end_s) = front?;
    let job = Job {
        name: "generate",
        inputs,
        capture: args.capture.as_deref(),
        library: &library,
        model: model.as_ref(),
        method,
        config: &config,
    };
    let result = job::execute_from(&job, front, front_end_s)?;
    for d in &result.front.utterance.diagnostics {
        eprintln!("warning: {}", d.message);
    }
    for note in &result.generated.notes {
        eprintln!("note: {note}");
    }
    for warning in result.capture.iter().flat_map(|c| &c.warnings) {
        eprintln!("warning: {warning}");
    }
    let inputs: Vec<&std::path::Path> = [&args.wav, &args.timing, &args.capture, &args.model]
        .into_iter()
        .flatten()
        .map(PathBuf::as_path)
        .collect();
    let out = RunDir::open(&args.out, &inputs)?;
    let written = job::write_outputs(
        &out,
        job.name,
        &result,
        OutputSet {
            recordings: !args.no_record,
        },
    )?;
    out.finish()?;
    let utterance = &result.front.utterance;
    let trajectory = &result.generated.trajectory;
    println!(
        "method {method}: {} syllables, {} frames at {} Hz ({:.2} s), timed from the {}",
        utterance.syllables.len(),
        trajectory.len(),
        trajectory.frame_rate_hz,
        utterance.duration_s,
        result.front.timing_source,
    );
    if let Some(run) = &result.sim {
        print!("{}", super::sim_summary(run));
    }
    let m = &result.metrics;
    for (what, c) in [
        ("generated vs the capture", &m.generated_vs_capture),
        ("achieved vs the capture", &m.achieved_vs_capture),
    ] {
        if let Some(c) = c {
            println!("{}", crate::results::describe_comparison(what, c));
        }
    }
    let csv = OutputFile::BlendshapesCsv.name();
    println!("wrote {}", args.out.join(csv).display());
    if written.manifest.contains(OutputFile::Recording) {
        println!("{}", run_dir::how_to_open_recordings(&args.out));
    }
    Ok(ExitCode::SUCCESS)
}
