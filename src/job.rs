//! One run of the whole pipeline — text (+ audio, + timing) → timed syllables → trajectory →
//! retargeting and the digital twin → metrics — and the files it writes; and one scenario run,
//! which adds its checks, verdict and report. `lipbench generate`, `lipbench run` and the
//! benchmarks go through [`execute`] and [`write_outputs`], or [`run_scenario`].
//!
//! The orchestrating layer: it uses the pipeline, the loaders, the results, the output
//! directory, scenarios and reports, and nothing below it uses it.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use lipcore::generate::Method;
use lipcore::library::VisemeLibrary;
use sim::model::HeadModel;

use crate::check::{self, CheckResult, SkippedCheck, Verdict};
use crate::config::PipelineConfig;
use crate::pipeline::{self, Inputs};
use crate::report::Plots;
use crate::results::{self, JobResult, StageTimes};
use crate::run_dir::{self, Manifest, RunDir};
use crate::run_record::Sources;
use crate::scenario::Scenario;

/// What to run.
#[derive(Debug, Clone, Copy)]
pub struct Job<'a> {
    /// A name for the run (the scenario's), used in recordings.
    pub name: &'a str,
    /// Text, audio and timing file.
    pub inputs: Inputs<'a>,
    /// A Live Link Face capture to compare with.
    pub capture: Option<&'a Path>,
    /// The viseme library.
    pub library: &'a VisemeLibrary,
    /// The robot to simulate; `None` stops after generation.
    pub model: Option<&'a HeadModel>,
    /// The generation method.
    pub method: Method,
    /// Every stage's settings.
    pub config: &'a PipelineConfig,
}

impl<'a> Job<'a> {
    /// The job of `scenario` run with `method` on `library` and `model` (loaded from the
    /// scenario's `visemes` and `model`).
    pub fn of_scenario(
        scenario: &'a Scenario,
        library: &'a VisemeLibrary,
        model: &'a HeadModel,
        method: Method,
    ) -> Job<'a> {
        Job {
            name: &scenario.name,
            inputs: Inputs {
                text: &scenario.text,
                wav: scenario.audio.as_deref(),
                timing: scenario.timing.as_deref(),
            },
            capture: scenario.capture.as_deref(),
            library,
            model: Some(model),
            method,
            config: &scenario.config,
        }
    }
}

fn seconds(since: Instant) -> f64 {
    Duration::as_secs_f64(&since.elapsed())
}

/// Runs the pipeline.
pub fn execute(job: &Job<'_>) -> anyhow::Result<JobResult> {
    let t = Instant::now();
    let front = pipeline::front_end(job.inputs, job.config)?;
    execute_from(job, front, seconds(t))
}

/// Runs the pipeline on from `front`, the result of its front end on `job.inputs` (which took
/// `front_end_s` seconds): for a caller that ran the front end beside other work, as
/// `lipbench generate` does beside loading the viseme library.
pub fn execute_from(
    job: &Job<'_>,
    mut front: pipeline::FrontEnd,
    front_end_s: f64,
) -> anyhow::Result<JobResult> {
    let config = job.config;
    let mut times = StageTimes {
        front_end_s,
        ..StageTimes::default()
    };

    let t = Instant::now();
    // The samples are needed for the energy alone: dropped here, before the twin runs (an
    // hour of 48 kHz audio is 0.7 GB).
    let energy = front
        .audio
        .take()
        .map(|audio| pipeline::energy_envelope(&audio, &front.utterance, config));
    let generated = pipeline::generate(&front, job.library, job.method, energy.as_deref(), config)?;
    times.generate_s = seconds(t);

    let t = Instant::now();
    let sim = match job.model {
        Some(model) => Some(
            sim::run::simulate(model, &generated.trajectory, &config.simulation)
                .with_context(|| format!("cannot simulate the trajectory on {}", model.name()))?,
        ),
        None => None,
    };
    times.simulate_s = seconds(t);

    let t = Instant::now();
    let capture = job
        .capture
        .map(|path| crate::load::capture(path, generated.trajectory.frame_rate_hz))
        .transpose()?;
    let metrics = results::run_metrics(
        &generated.trajectory,
        sim.as_ref().map(|s| &s.achieved),
        capture.as_ref(),
    )?;
    times.metrics_s = seconds(t);

    Ok(JobResult {
        front,
        energy,
        generated,
        sim,
        capture,
        metrics,
        times,
    })
}

/// Which files [`write_outputs`] writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputSet {
    /// `recording.rrd`, `run.mcap`, `run.ros2.mcap`.
    pub recordings: bool,
}

/// What [`write_outputs`] wrote, and how long the recordings took.
#[derive(Debug, Clone)]
pub struct Written {
    /// The files, in writing order.
    pub manifest: Manifest,
    /// The recordings' wall time, seconds (0 without recordings).
    pub recordings_s: f64,
}

/// Writes a run's files into `out`, each atomically: `blendshapes.csv` and `.json`; with a
/// simulation the twin's files; and the recordings.
///
/// With recordings, the other files are written beside them on a scoped thread: neither reads
/// what the other writes. The manifest lists the files in the same order whichever finishes
/// first, and an error of the other files is reported before one of the recordings. The
/// recordings stay on this thread: they build their data in memory, and here they reuse what
/// the twin's step traces freed; the other files stream row by row and allocate little. With
/// the roles the other way round, the recordings' allocations went to a new thread's malloc
/// arena and 20 minutes of speech peaked at 469 instead of 401 MB.
pub fn write_outputs(
    out: &RunDir,
    name: &str,
    result: &JobResult,
    set: OutputSet,
) -> anyhow::Result<Written> {
    let dir = out.path();
    if !set.recordings {
        return Ok(Written {
            manifest: write_run_files(dir, result)?,
            recordings_s: 0.0,
        });
    }
    let (files, recordings) = std::thread::scope(|scope| {
        let files = scope.spawn(|| write_run_files(dir, result));
        let t = Instant::now();
        let mut written = Manifest::default();
        let recordings =
            run_dir::write_recordings(dir, Sources::of_job(result, name), &mut written)
                .map(|()| (written, seconds(t)));
        let files = crate::io::joined(files, || {
            format!(
                "cannot write the run's files in {}: their writer panicked",
                dir.display()
            )
        });
        (files, recordings)
    });
    let mut manifest = files?;
    let (written, recordings_s) = recordings?;
    manifest.extend(&written);
    Ok(Written {
        manifest,
        recordings_s,
    })
}

/// `blendshapes.csv` and `.json`, and with a simulation the twin's files.
fn write_run_files(dir: &Path, result: &JobResult) -> anyhow::Result<Manifest> {
    let mut manifest = Manifest::default();
    run_dir::write_blendshapes(
        dir,
        &result.generated,
        &result.front.utterance,
        &mut manifest,
    )?;
    if let Some(run) = &result.sim {
        run_dir::write_sim(dir, run, &mut manifest)?;
    }
    Ok(manifest)
}

/// A scenario run: the pipeline's result, the checks, the verdict, what was written.
#[derive(Debug, Clone)]
pub struct ScenarioRun {
    /// The pipeline's result.
    pub result: JobResult,
    /// Every check, in evaluation order.
    pub checks: Vec<CheckResult>,
    /// The configured checks that do not apply to this run.
    pub skipped: Vec<SkippedCheck>,
    /// Whether the run met the scenario's expectation.
    pub verdict: Verdict,
    /// The files written, the report's included.
    pub written: Written,
}

/// Runs `scenario` with `method` into `dir`: the pipeline, its outputs, the checks and the
/// verdict, and the report.
pub fn run_scenario(
    scenario: &Scenario,
    library: &VisemeLibrary,
    model: &HeadModel,
    method: Method,
    dir: &Path,
    set: OutputSet,
) -> anyhow::Result<ScenarioRun> {
    let job = Job::of_scenario(scenario, library, model, method);
    let result = execute(&job).with_context(|| scenario.path.display().to_string())?;
    let check::Evaluation {
        results: checks,
        skipped,
    } = check::evaluate(&scenario.checks, &result);
    let verdict = check::judge(&scenario.expect, &checks);
    let out = RunDir::open(dir, &scenario.inputs())?;
    // The plots render beside the outputs' writers: they read the result alone.
    let (written, plots) = std::thread::scope(|scope| {
        let plots = scope.spawn(|| Ok(Plots::render(&scenario.name, &result)));
        let written = write_outputs(&out, &scenario.name, &result, set);
        let plots = crate::io::joined(plots, || {
            format!(
                "cannot plot the run in {}: the plotting thread panicked",
                dir.display()
            )
        });
        (written, plots)
    });
    let (mut written, plots) = (written?, plots?);
    written.manifest = crate::report::write(
        dir,
        scenario,
        &result,
        &checks,
        &verdict,
        &plots,
        &written.manifest,
    )?;
    out.finish()?;
    Ok(ScenarioRun {
        result,
        checks,
        skipped,
        verdict,
        written,
    })
}
