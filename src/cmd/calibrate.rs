//! `lipbench calibrate`: the paper's hybrid calibration of W as a loop a user runs on their own
//! head (the procedure: `lipcore::calibration`).
//!
//! - `calibrate plan --model M.toml [--visemes DIR] --out DIR`: the excitation plan for the
//!   model's map over the library's envelope, played on the twin: `plan.json` (holds and the
//!   commands held, for `fit`), `plan.md` (the timing sheet), `blendshapes.csv` (the requested
//!   poses), and the twin's files — `commands.csv` and `run.ros2.mcap` (JointState) to replay on
//!   the real head, and `achieved.csv`, the twin's own face as a camera sees it, so the loop
//!   runs without hardware.
//! - `calibrate fit --model M.toml --plan DIR --capture FACE.csv --out M2.toml`: the capture of
//!   the face (Live Link Face, or the twin's `achieved.csv`) aligned to the plan, the settled
//!   holds, the fit, and the model written with the new map (every other line kept), with
//!   `M2.calibration.md`, `.json` and `.svg` beside it.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context as _, bail};
use lipcore::blendshape::{Channel, Pose};
use lipcore::calibration::{self, AlignConfig, Calibration, FitConfig, Hold, Plan, PlanConfig};
use lipcore::livelink;
use serde::{Deserialize, Serialize};
use sim::design::Envelope;
use sim::model::{EMBEDDED_DEFAULT_TOML, HeadModel};

use crate::cmd::ConfigArgs;
use crate::io;
use crate::plot::{self, Figure, Panel, Series};
use crate::run_dir::{self, Manifest, OutputFile, RunDir};
use crate::run_record::Sources;

/// The `calibrate` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum Command {
    /// Writes the excitation plan for a model and plays it on the twin.
    Plan(PlanArgs),
    /// Fits the model's map to a capture of the face playing the plan.
    Fit(FitArgs),
}

/// Arguments of `lipbench calibrate plan`.
#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    /// Robot head model (TOML); the built-in head14 when absent.
    #[arg(long, value_name = "M.toml")]
    pub model: Option<PathBuf>,
    /// The viseme library whose envelope sets each channel's levels; the built-in one when
    /// absent.
    #[arg(long, value_name = "DIR")]
    pub visemes: Option<PathBuf>,
    /// Do not write the recordings (recording.rrd, run.mcap, run.ros2.mcap).
    #[arg(long)]
    pub no_record: bool,
    /// Output directory (created if needed).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Configuration file and overrides (`generation.energy.gain_max` scales the envelope, the
    /// `[simulation]` section the twin).
    #[command(flatten)]
    pub config: ConfigArgs,
}

/// Arguments of `lipbench calibrate fit`.
#[derive(Debug, clap::Args)]
pub struct FitArgs {
    /// The model the plan was played with (TOML); the built-in head14 when absent.
    #[arg(long, value_name = "M.toml")]
    pub model: Option<PathBuf>,
    /// The plan's directory (`calibrate plan --out`).
    #[arg(long, value_name = "DIR")]
    pub plan: PathBuf,
    /// The capture of the face while it played the plan (Live Link Face CSV).
    #[arg(long, value_name = "FACE.csv")]
    pub capture: PathBuf,
    /// The viseme library the head will play: the calibrated map keeps every frame of it (at
    /// the largest energy gain) inside the command ranges. The built-in one when absent.
    #[arg(long, value_name = "DIR")]
    pub visemes: Option<PathBuf>,
    /// The model to write (atomically; never one of the inputs), with `.calibration.md`,
    /// `.json` and `.svg` beside it.
    #[arg(long, value_name = "M2.toml")]
    pub out: PathBuf,
    /// Configuration file and overrides (`generation.energy.gain_max`).
    #[command(flatten)]
    pub config: ConfigArgs,
}

/// Runs `lipbench calibrate …`.
pub fn run(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Plan(args) => plan(args),
        Command::Fit(args) => fit(args),
    }
}

/// The format of `plan.json`.
const PLAN_FORMAT: &str = "lipbench-calibration-plan";
const PLAN_VERSION: u32 = 1;

/// `plan.json`: what `fit` needs of a plan.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanFile {
    format: String,
    version: u32,
    model: String,
    frame_rate_hz: f64,
    actuators: Vec<String>,
    holds: Vec<PlanHold>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanHold {
    label: String,
    start_s: f64,
    end_s: f64,
    /// The requested pose's non-zero channels.
    pose: BTreeMap<String, f64>,
    /// The normalised commands the model's map sends for it.
    commands: Vec<f64>,
}

/// The model's text (the file or the built-in one), its name for messages, and the model.
fn model_text(path: Option<&Path>) -> anyhow::Result<(String, String, HeadModel)> {
    let (name, text) = match path {
        Some(p) => (p.display().to_string(), io::read_text(p)?),
        None => (
            "the built-in model (models/head14.toml)".to_string(),
            EMBEDDED_DEFAULT_TOML.to_string(),
        ),
    };
    let model = HeadModel::from_toml_str(&name, &text)?;
    Ok((name, text, model))
}

fn plan(args: PlanArgs) -> anyhow::Result<ExitCode> {
    let config = args.config.load()?;
    config.simulation.validate()?;
    let (_, _, model) = model_text(args.model.as_deref())?;
    let library = crate::load::library(args.visemes.as_deref())?;
    let envelope = Envelope::of_library(&library, config.generation.energy.gain_max);
    let plan = calibration::plan(
        &envelope.upper,
        &model.retargeting().produced_channels(),
        &PlanConfig::default(),
    )?;
    let file = PlanFile {
        format: PLAN_FORMAT.into(),
        version: PLAN_VERSION,
        model: model.name().to_string(),
        frame_rate_hz: plan.requested.frame_rate_hz,
        actuators: model.retargeting().actuator_names().to_vec(),
        holds: plan
            .holds
            .iter()
            .map(|h| PlanHold {
                label: h.label.clone(),
                start_s: h.start_s,
                end_s: h.end_s,
                pose: Channel::ALL
                    .iter()
                    .filter(|c| h.pose.get(**c) != 0.0)
                    .map(|c| (c.arkit_name().to_string(), h.pose.get(*c)))
                    .collect(),
                commands: model.retargeting().apply(&h.pose).values,
            })
            .collect(),
    };
    let run = sim::run::simulate(&model, &plan.requested, &config.simulation)
        .with_context(|| format!("cannot play the plan on {}", model.name()))?;
    let inputs: Vec<&Path> = args.model.iter().map(PathBuf::as_path).collect();
    let out = RunDir::open(&args.out, &inputs)?;
    let dir = out.path();
    let mut manifest = Manifest::default();
    let json = serde_json::to_string_pretty(&file).context("cannot encode the plan")? + "\n";
    run_dir::write(dir, OutputFile::PlanJson, json.as_bytes(), &mut manifest)?;
    run_dir::write(
        dir,
        OutputFile::PlanMd,
        timing_sheet(&file, &plan).as_bytes(),
        &mut manifest,
    )?;
    run_dir::write_text(dir, OutputFile::BlendshapesCsv, &mut manifest, |out| {
        livelink::write_to(&plan.requested, out)
    })?;
    run_dir::write_sim(dir, &run, &mut manifest)?;
    if !args.no_record {
        let metrics = crate::results::run_metrics(&plan.requested, Some(&run.achieved), None)?;
        let sources = Sources {
            name: "calibration plan",
            generated: &plan.requested,
            syllables: &[],
            energy: None,
            sim: Some(&run),
            capture: None,
            metrics: &metrics,
        };
        run_dir::write_recordings(dir, sources, &mut manifest)?;
    }
    out.finish()?;
    print!("{}", super::sim_summary(&run));
    println!(
        "plan: {} holds over {:.1} s for {} ({} channels); wrote {} in {}",
        plan.holds.len(),
        plan.requested.duration_s(),
        model.name(),
        model.retargeting().produced_channels().len(),
        OutputFile::names(manifest.files()).join(", "),
        args.out.display()
    );
    println!(
        "next: film the face while the head replays {0}/run.ros2.mcap (or {0}/commands.csv), \
         or use the twin's own {0}/achieved.csv, then `lipbench calibrate fit --plan {0} \
         --capture FACE.csv --out M2.toml`",
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// `plan.md`: when each hold starts and ends, and what it holds.
fn timing_sheet(file: &PlanFile, plan: &Plan) -> String {
    let mut out = format!(
        "# Calibration plan for {}\n\n{} holds over {:.1} s at {} Hz. Each pose is reached by a \
         {:.2} s move from rest, held, and released to rest; the fit averages each hold after \
         its first {:.2} s.\n\n| # | from s | to s | holds |\n|---:|---:|---:|---|\n",
        file.model,
        plan.holds.len(),
        plan.requested.duration_s(),
        file.frame_rate_hz,
        PlanConfig::default().move_s,
        calibration::SETTLE_S,
    );
    for (i, h) in plan.holds.iter().enumerate() {
        let _ = writeln!(
            out,
            "| {} | {:.2} | {:.2} | {} |",
            i + 1,
            h.start_s,
            h.end_s,
            h.label
        );
    }
    out
}

/// The plan of `dir`: `plan.json` and the requested poses of `blendshapes.csv`.
fn read_plan(dir: &Path) -> anyhow::Result<(PlanFile, Plan)> {
    let json_path = dir.join(OutputFile::PlanJson.name());
    let file: PlanFile = serde_json::from_str(&io::read_text(&json_path)?)
        .with_context(|| format!("{}: not a calibration plan", json_path.display()))?;
    if file.format != PLAN_FORMAT || file.version != PLAN_VERSION {
        bail!(
            "{}: format `{}` version {}; this build reads `{PLAN_FORMAT}` version {PLAN_VERSION}",
            json_path.display(),
            file.format,
            file.version
        );
    }
    let csv_path = dir.join(OutputFile::BlendshapesCsv.name());
    let name = csv_path.display().to_string();
    let requested = livelink::parse(
        &name,
        &io::read_text(&csv_path)?,
        &livelink::ParseOptions::default(),
    )?
    .resample(file.frame_rate_hz);
    let mut holds = Vec::with_capacity(file.holds.len());
    for (i, h) in file.holds.iter().enumerate() {
        let mut pose = Pose::default();
        for (channel, value) in &h.pose {
            let Some(c) = Channel::from_name(channel) else {
                bail!(
                    "{}: holds[{i}]: `{channel}` is no ARKit lip channel",
                    json_path.display()
                );
            };
            if !(value.is_finite() && (0.0..=1.0).contains(value)) {
                bail!(
                    "{}: holds[{i}].{channel}: {value} is not in [0, 1]",
                    json_path.display()
                );
            }
            pose.set(c, *value);
        }
        if !(h.start_s.is_finite() && h.end_s.is_finite() && h.end_s > h.start_s) {
            bail!(
                "{}: holds[{i}]: the hold's times are not an interval",
                json_path.display()
            );
        }
        holds.push(Hold {
            label: h.label.clone(),
            pose,
            start_s: h.start_s,
            end_s: h.end_s,
        });
    }
    Ok((file, Plan { holds, requested }))
}

fn fit(args: FitArgs) -> anyhow::Result<ExitCode> {
    let mut inputs: Vec<&Path> = vec![args.capture.as_path()];
    inputs.extend(args.model.as_deref());
    let plan_json = args.plan.join(OutputFile::PlanJson.name());
    let plan_csv = args.plan.join(OutputFile::BlendshapesCsv.name());
    inputs.extend([plan_json.as_path(), plan_csv.as_path()]);
    let reports = report_paths(&args.out);
    for path in std::iter::once(&args.out).chain(reports.iter()) {
        io::refuse_to_overwrite_file(path, &inputs)?;
    }
    let (model_name, text, model) = model_text(args.model.as_deref())?;
    let (file, plan) = read_plan(&args.plan)?;
    // The plan's commands are what this model's map sends: otherwise it was made for another.
    let map = model.retargeting();
    if file.actuators != map.actuator_names() {
        bail!(
            "{}: the plan was made for the actuators {:?} of `{}`, {model_name} has {:?}",
            plan_json.display(),
            file.actuators,
            file.model,
            map.actuator_names()
        );
    }
    for (h, stored) in plan.holds.iter().zip(&file.holds) {
        let now = map.apply(&h.pose).values;
        if now.len() != stored.commands.len()
            || now
                .iter()
                .zip(&stored.commands)
                .any(|(a, b)| (a - b).abs() > 1e-6)
        {
            bail!(
                "{}: hold `{}`: {model_name}'s map sends other commands than the plan held: \
                 fit with the model the plan was played with",
                plan_json.display(),
                h.label
            );
        }
    }
    let capture = crate::load::capture(&args.capture, file.frame_rate_hz)?;
    for warning in &capture.warnings {
        eprintln!("warning: {warning}");
    }
    let shown = args.capture.display().to_string();
    let alignment = calibration::align(
        &plan,
        &capture.trajectory,
        &capture.skip,
        &AlignConfig::default(),
    )
    .with_context(|| format!("{shown} against the plan in {}", args.plan.display()))?;
    let commands: Vec<Vec<f64>> = file.holds.iter().map(|h| h.commands.clone()).collect();
    let samples = calibration::samples(
        &plan,
        &commands,
        &capture.trajectory,
        &capture.skip,
        &alignment,
        calibration::SETTLE_S,
    )?;
    let library = crate::load::library(args.visemes.as_deref())?;
    let gain = args.config.load()?.generation.energy.gain_max;
    let rest = library.rest();
    let in_range: Vec<Pose> = library
        .visemes()
        .iter()
        .flat_map(|v| {
            v.frames()
                .iter()
                .map(|f| sim::design::gained(&rest, f, gain))
        })
        .collect();
    let fitted = calibration::fit(
        map,
        &samples,
        &in_range,
        &FitConfig::default(),
        plan.holds.len(),
    )
    .with_context(|| format!("cannot fit {model_name} to {shown}"))?;
    let rows = sim::design::rows_of(&fitted.retargeting, model.retargeting_notes());
    let new_text = sim::design::replace_rows(&model_name, &text, &rows)?;
    let new_model = HeadModel::from_toml_str(&args.out.display().to_string(), &new_text)
        .context("the calibrated model is not valid")?;
    let [md, json, svg] = &reports;
    io::write_atomic(&args.out, new_text.as_bytes())?;
    io::write_atomic(
        json,
        (serde_json::to_string_pretty(&report_json(&fitted, &alignment, &samples))
            .context("cannot encode the calibration report")?
            + "\n")
            .as_bytes(),
    )?;
    io::write_atomic(
        md,
        report_md(&fitted, &alignment, &shown, &model_name).as_bytes(),
    )?;
    io::write_atomic(svg, figure(&fitted, &samples).as_bytes())?;
    println!(
        "aligned {shown} at {:+.2} s (activity PCC {:.2}, next best {:.2}); {} of {} holds; μ = \
         {}, response ridge {}",
        alignment.lag_s,
        alignment.score,
        alignment.runner_up,
        samples.len(),
        plan.holds.len(),
        fitted.prior_weight.0,
        fitted.response_ridge.0
    );
    if !fitted.unproducible.is_empty() {
        let names: Vec<&str> = fitted.unproducible.iter().map(|c| c.arkit_name()).collect();
        println!("this robot does not produce: {}", names.join(", "));
    }
    println!(
        "wrote {} ({} calibrated), {}, {}, {}",
        args.out.display(),
        new_model.name(),
        md.display(),
        json.display(),
        svg.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// `M2.calibration.md`, `.json`, `.svg` beside `out`.
fn report_paths(out: &Path) -> [PathBuf; 3] {
    let stem = out
        .file_stem()
        .map_or_else(|| "model".into(), |s| s.to_string_lossy().into_owned());
    ["md", "json", "svg"].map(|ext| out.with_file_name(format!("{stem}.calibration.{ext}")))
}

#[derive(Serialize)]
struct ReportJson<'a> {
    lag_s: f64,
    alignment_score: f64,
    alignment_runner_up: f64,
    holds: usize,
    prior_weight: f64,
    prior_weight_cv: &'a [(f64, f64)],
    response_ridge: f64,
    response_ridge_cv: &'a [(f64, f64)],
    condition: f64,
    unproducible: Vec<&'static str>,
    residuals: Vec<ResidualJson>,
    samples: Vec<SampleJson<'a>>,
}

#[derive(Serialize)]
struct ResidualJson {
    channel: &'static str,
    before: f64,
    after: f64,
}

#[derive(Serialize)]
struct SampleJson<'a> {
    label: &'a str,
    frames: usize,
    captured: BTreeMap<&'static str, f64>,
}

fn nonzero(p: &Pose) -> BTreeMap<&'static str, f64> {
    Channel::ALL
        .iter()
        .filter(|c| p.get(**c).abs() > 1e-4)
        .map(|c| (c.arkit_name(), p.get(*c)))
        .collect()
}

fn report_json<'a>(
    fitted: &'a Calibration,
    alignment: &calibration::Alignment,
    samples: &'a [calibration::HoldSample],
) -> ReportJson<'a> {
    ReportJson {
        lag_s: alignment.lag_s,
        alignment_score: alignment.score,
        alignment_runner_up: alignment.runner_up,
        holds: fitted.holds,
        prior_weight: fitted.prior_weight.0,
        prior_weight_cv: &fitted.prior_weight.1,
        response_ridge: fitted.response_ridge.0,
        response_ridge_cv: &fitted.response_ridge.1,
        condition: fitted.condition,
        unproducible: fitted.unproducible.iter().map(|c| c.arkit_name()).collect(),
        residuals: fitted
            .residuals
            .iter()
            .map(|r| ResidualJson {
                channel: r.channel.arkit_name(),
                before: r.before,
                after: r.after,
            })
            .collect(),
        samples: samples
            .iter()
            .map(|s| SampleJson {
                label: &s.label,
                frames: s.frames,
                captured: nonzero(&s.captured),
            })
            .collect(),
    }
}

fn report_md(
    fitted: &Calibration,
    alignment: &calibration::Alignment,
    capture: &str,
    model: &str,
) -> String {
    let mut out = format!(
        "# Calibration of {model}\n\nCapture `{capture}` aligned at {:+.2} s (activity PCC {:.3}; \
         the best lag half a hold or more away {:.3}). {} holds fitted.\n\n\
         - The face's response to the commands: ridge {} (cross-validated over the holds).\n\
         - The prior's weight μ = {} (the least error on held-out holds' requested poses, \
         cross-validated).\n\
         - Conditioning of the commands over the holds: {:.2e}.\n",
        alignment.lag_s,
        alignment.score,
        alignment.runner_up,
        fitted.holds,
        fitted.response_ridge.0,
        fitted.prior_weight.0,
        fitted.condition,
    );
    if fitted.unproducible.is_empty() {
        out.push_str("- Every channel the plan asked for was seen.\n");
    } else {
        let names: Vec<&str> = fitted.unproducible.iter().map(|c| c.arkit_name()).collect();
        let _ = writeln!(
            out,
            "- Channels this robot does not produce: {}.",
            names.join(", ")
        );
    }
    out.push_str(
        "\n## Residual per channel on held-out holds (RMS)\n\nBefore: the prior map's inverse of \
         the held commands against the captured face. After: the fitted response of the face to \
         the same commands.\n\n| channel | before | after |\n|---|---:|---:|\n",
    );
    for r in &fitted.residuals {
        let _ = writeln!(
            out,
            "| {} | {:.4} | {:.4} |",
            r.channel.arkit_name(),
            r.before,
            r.after
        );
    }
    out
}

/// Captured vs the fitted response, hold by hold, for the six channels that vary most.
fn figure(fitted: &Calibration, samples: &[calibration::HoldSample]) -> String {
    let mut channels: Vec<(Channel, f64)> = Channel::ALL
        .iter()
        .map(|c| {
            let values: Vec<f64> = samples.iter().map(|s| s.captured.get(*c)).collect();
            (*c, lipcore::metrics::variance(&values))
        })
        .collect();
    channels.sort_by(|a, b| b.1.total_cmp(&a.1));
    let n = samples.len().max(2) as f64;
    let panels = channels
        .iter()
        .take(6)
        .map(|(c, _)| {
            let (color, _) = plot::channel_style(*c);
            let captured: Vec<f64> = samples.iter().map(|s| s.captured.get(*c)).collect();
            let predicted: Vec<f64> = samples
                .iter()
                .map(|s| {
                    fitted
                        .response
                        .predict(&s.commands)
                        .get(c.index())
                        .copied()
                        .unwrap_or(0.0)
                })
                .collect();
            Panel {
                title: c.arkit_name().to_string(),
                x_range: (1.0, n),
                y_range: (0.0, 1.0),
                x_label: "hold".into(),
                series: vec![
                    Series {
                        label: "captured".into(),
                        values: captured,
                        color: color.to_string(),
                        dashed: false,
                    },
                    Series {
                        label: "fitted response".into(),
                        values: predicted,
                        color: "#444444".into(),
                        dashed: true,
                    },
                ],
                markers: Vec::new(),
            }
        })
        .collect();
    plot::render(&Figure {
        title: "Calibration: captured face vs the fitted response, hold by hold".into(),
        subtitle: "each hold's settled mean".into(),
        columns: 3,
        plot_width: plot::DEFAULT_PLOT_WIDTH,
        panels,
    })
}

#[cfg(test)]
mod tests {
    use lipcore::trajectory::Trajectory;

    use super::*;

    #[test]
    fn report_paths_sit_beside_the_model() {
        let [md, json, svg] = report_paths(Path::new("out/head14-cal.toml"));
        assert_eq!(md, Path::new("out/head14-cal.calibration.md"));
        assert_eq!(json, Path::new("out/head14-cal.calibration.json"));
        assert_eq!(svg, Path::new("out/head14-cal.calibration.svg"));
    }

    #[test]
    fn requested_poses_survive_the_csv() {
        let mut t = Trajectory::new(60.0);
        let mut p = Pose::default();
        p.set(Channel::JawOpen, 0.123_456_789);
        t.frames = vec![p; 5];
        let back = livelink::parse("x", &livelink::write(&t), &Default::default())
            .unwrap()
            .resample(60.0);
        assert_eq!(back.frames, t.frames);
    }
}
