//! What one run of the pipeline produced — the timed syllables, the generated trajectory, the
//! twin's run, the capture — and the paper's metrics on it. A leaf of the application: it
//! depends on the pipeline's types only, and everything that reports, records or checks a run
//! reads it from here.

use std::path::PathBuf;

use anyhow::Context as _;
use lipcore::blendshape::Channel;
use lipcore::generate::Generated;
use lipcore::metrics::{self, CompareOptions, Comparison};
use lipcore::trajectory::Trajectory;
use serde::Serialize;
use sim::run::SimRun;

use crate::pipeline::FrontEnd;

/// A capture, read and put on the generation frame grid (its timecodes relative to its first
/// row, so it starts at 0 s like the audio).
#[derive(Debug, Clone)]
pub struct CaptureTrack {
    /// The file it came from.
    pub source: PathBuf,
    /// The capture at the generation frame rate, from 0 s.
    pub trajectory: Trajectory,
    /// Per frame of `trajectory`: true where tracking was lost and the pose is held, not
    /// measured; the comparisons leave those frames out.
    pub skip: Vec<bool>,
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
                metrics::compare_skipping(candidate, &c.trajectory, &c.skip, &options).with_context(
                    || format!("cannot compare with the capture {}", c.source.display()),
                )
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
