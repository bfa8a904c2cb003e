//! One run of the whole pipeline — text (+ audio, + timing) → timed syllables → trajectory →
//! retargeting and the digital twin → metrics — and the files it writes. `lipbench generate`
//! and every scenario of `lipbench run` go through [`execute`] and [`write_outputs`].

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use lipcore::blendshape::Channel;
use lipcore::generate::{Generated, Method};
use lipcore::library::VisemeLibrary;
use lipcore::livelink::{self, ParseOptions};
use lipcore::metrics::{self, CompareOptions, Comparison};
use lipcore::trajectory::Trajectory;
use serde::Serialize;
use sim::model::HeadModel;
use sim::run::SimRun;

use crate::config::PipelineConfig;
use crate::pipeline::{self, FrontEnd, Inputs};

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

/// A capture, read and put on the generation frame grid (its timecodes relative to its first
/// row, so it starts at 0 s like the audio).
#[derive(Debug, Clone)]
pub struct CaptureTrack {
    /// The file it came from.
    pub source: PathBuf,
    /// The capture at the generation frame rate, from 0 s.
    pub trajectory: Trajectory,
    /// What reading it found (clamped values, repeated timecodes).
    pub warnings: Vec<String>,
}

/// The paper's metrics of a run.
///
/// **MAJ rule:** the mean absolute jerk of a trajectory is averaged over the nine most active
/// channels of the reference — the capture when there is one, else the generated trajectory —
/// so generated and achieved motion are measured on the same channels.
#[derive(Debug, Clone, Serialize)]
pub struct RunMetrics {
    /// The channels MAJ is averaged over.
    pub maj_channels: Vec<Channel>,
    /// Mean absolute jerk of the generated motion over `maj_channels`, 10³/s³.
    pub generated_maj_1e3_per_s3: f64,
    /// The same for the achieved (simulated) motion.
    pub achieved_maj_1e3_per_s3: Option<f64>,
    /// Generated motion against the capture.
    pub generated_vs_capture: Option<Comparison>,
    /// Achieved motion against the capture.
    pub achieved_vs_capture: Option<Comparison>,
    /// Achieved motion against the generated (how faithfully the robot plays it; no lag
    /// search).
    pub achieved_vs_generated: Option<Comparison>,
}

/// Wall time of each stage.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct StageTimes {
    /// Text and timing, seconds.
    pub front_end_s: f64,
    /// Trajectory generation, seconds.
    pub generate_s: f64,
    /// Retargeting and physics, seconds.
    pub simulate_s: f64,
    /// Metrics, seconds.
    pub metrics_s: f64,
    /// Writing every output file, recordings included, seconds.
    pub outputs_s: f64,
    /// Of which the three recordings, seconds.
    pub recordings_s: f64,
}

/// Everything a run produced.
#[derive(Debug, Clone)]
pub struct JobResult {
    /// Timed syllables (and the decoded audio).
    pub front: FrontEnd,
    /// The audio's RMS envelope on the generation frame grid, when there is audio.
    pub energy: Option<Vec<f64>>,
    /// The generated trajectory.
    pub generated: Generated,
    /// The twin's run, when a model was given.
    pub sim: Option<SimRun>,
    /// The capture, when one was given.
    pub capture: Option<CaptureTrack>,
    /// Metrics.
    pub metrics: RunMetrics,
    /// Stage timings (not part of any deterministic output).
    pub times: StageTimes,
}

fn seconds(since: Instant) -> f64 {
    Duration::as_secs_f64(&since.elapsed())
}

/// Reads a Live Link Face capture and resamples it to `frame_rate_hz` from 0 s.
pub fn read_capture(path: &Path, frame_rate_hz: f64) -> anyhow::Result<CaptureTrack> {
    let text = crate::io::read_text(path)?;
    let capture = livelink::parse(&path.display().to_string(), &text, &ParseOptions::default())?;
    Ok(CaptureTrack {
        source: path.to_path_buf(),
        trajectory: capture.resample(frame_rate_hz),
        warnings: capture.warnings,
    })
}

/// Mean absolute jerk of `trajectory` over `channels`, 10³/s³.
fn mean_maj_1e3(trajectory: &Trajectory, channels: &[Channel]) -> f64 {
    let values: Vec<f64> = channels
        .iter()
        .filter_map(|&c| metrics::mean_abs_jerk(&trajectory.channel(c), trajectory.frame_rate_hz))
        .collect();
    if values.is_empty() {
        0.0
    } else {
        metrics::per_s3_to_1e3(values.iter().sum::<f64>() / values.len() as f64)
    }
}

/// The metrics of a run: MAJ of generated and achieved motion, both against the capture, and
/// achieved against generated.
pub fn run_metrics(
    generated: &Trajectory,
    achieved: Option<&Trajectory>,
    capture: Option<&CaptureTrack>,
) -> anyhow::Result<RunMetrics> {
    let options = CompareOptions::default();
    let against_capture = |candidate: &Trajectory| -> anyhow::Result<Option<Comparison>> {
        capture
            .map(|c| {
                metrics::compare(candidate, &c.trajectory, &options).with_context(|| {
                    format!("cannot compare with the capture {}", c.source.display())
                })
            })
            .transpose()
    };
    let reference = capture.map_or(generated, |c| &c.trajectory);
    let maj_channels = metrics::most_active_channels(reference, options.active_channels);
    Ok(RunMetrics {
        generated_maj_1e3_per_s3: mean_maj_1e3(generated, &maj_channels),
        achieved_maj_1e3_per_s3: achieved.map(|a| mean_maj_1e3(a, &maj_channels)),
        generated_vs_capture: against_capture(generated)?,
        achieved_vs_capture: achieved.map(against_capture).transpose()?.flatten(),
        achieved_vs_generated: achieved
            .map(|a| {
                let exact = CompareOptions {
                    max_lag_s: 0.0,
                    ..options
                };
                metrics::compare(a, generated, &exact)
                    .context("cannot compare the achieved with the generated motion")
            })
            .transpose()?,
        maj_channels,
    })
}

/// One line on a comparison: `WHAT: mean PCC 0.812 and RMSE 0.0412 over the 9 most active
/// channels (lag 17 ms)`.
pub fn describe_comparison(what: &str, c: &Comparison) -> String {
    format!(
        "{what}: mean PCC {} and RMSE {:.4} over the {} most active channels (lag {:.0} ms)",
        c.active
            .mean_pcc
            .map_or("undefined".to_string(), |p| format!("{p:.3}")),
        c.active.mean_rmse,
        c.active.channels.len(),
        c.lag_ms
    )
}

/// Runs the pipeline.
pub fn execute(job: &Job<'_>) -> anyhow::Result<JobResult> {
    let config = job.config;
    let mut times = StageTimes::default();

    let t = Instant::now();
    let front = pipeline::front_end(job.inputs, config)?;
    times.front_end_s = seconds(t);

    let t = Instant::now();
    let energy = front
        .audio
        .as_ref()
        .map(|audio| pipeline::energy_envelope(audio, &front.utterance, config));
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
        .map(|path| read_capture(path, generated.trajectory.frame_rate_hz))
        .transpose()?;
    let metrics = run_metrics(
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

/// Writes a run's files into `dir`, each atomically: `blendshapes.csv` and `.json`; with a
/// simulation `sim.json`, `commands.csv`, `actuators.csv`, `cables.csv`, `achieved.csv`; and the
/// recordings. Refuses, before writing anything, to replace one of `inputs`. Returns the
/// recordings' wall time, seconds.
pub fn write_outputs(
    dir: &Path,
    name: &str,
    result: &JobResult,
    inputs: &[&Path],
    set: OutputSet,
) -> anyhow::Result<f64> {
    crate::io::refuse_to_overwrite(dir, &crate::outputs::files(), inputs)?;
    crate::outputs::write_blendshapes(dir, &result.generated, &result.front.utterance)?;
    if let Some(run) = &result.sim {
        crate::cmd::simulate::write_run(dir, run, inputs)?;
    }
    let mut recordings_s = 0.0;
    if set.recordings {
        let t = Instant::now();
        let data = crate::recording::RecordData::of(result.sources(name));
        crate::record::write_all(dir, &data.record())
            .with_context(|| format!("cannot write the recordings in {}", dir.display()))?;
        recordings_s = seconds(t);
    }
    Ok(recordings_s)
}
