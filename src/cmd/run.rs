//! `lipbench run PATH… [--out DIR] [--ablation] [--shard K/N] [--method M]`: runs a suite of
//! scenario files headless — generate → retarget → simulate → metrics → checks → reports and
//! recordings — in parallel, and exits 0 when every scenario meets its expected outcome, 1 when
//! one does not, 2 for bad input (a scenario, model, library, audio or capture that cannot be
//! read; the message names the file and the reason).
//!
//! Per scenario, `DIR/<name>/` (with `--ablation`, `DIR/<name>/<method>/`) holds `report.json`,
//! `report.md`, the plots, `blendshapes.csv`, the twin's CSVs and `sim.json`, and the recordings.
//! `DIR/summary.md` lists every run; with `--ablation`, `DIR/ablation.md` and `.json` hold the
//! paper-shaped table.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{Context as _, bail};
use lipcore::generate::Method;
use lipcore::library::VisemeLibrary;
use serde::Serialize;
use sim::model::HeadModel;
use sim::report::Limit;

use super::ConfigArgs;
use crate::config::PipelineConfig;
use crate::job::{self, OutputSet, ScenarioRun};
use crate::scenario::Scenario;
use crate::suite::{self, Shard};

/// Arguments of `lipbench run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario files, or directories searched recursively for `*.toml`.
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Output directory: one subdirectory per scenario.
    #[arg(long, default_value = "target/lipbench")]
    pub out: PathBuf,
    /// Run every method (A–D; D needs audio) on each scenario and write the ablation table.
    /// Expected outcomes are judged on the scenario's own method.
    #[arg(long)]
    pub ablation: bool,
    /// Run only shard K of N (1-based) of the sorted suite, for CI matrices and job arrays.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
    /// Override every scenario's method.
    #[arg(long)]
    pub method: Option<Method>,
    /// Scenarios run at once (default: the machine's cores).
    #[arg(long, short = 'j', value_name = "N")]
    pub jobs: Option<usize>,
    /// Do not write the recordings (recording.rrd, run.mcap, run.ros2.mcap).
    #[arg(long)]
    pub no_record: bool,
    /// Base configuration under every scenario's own [config] overrides.
    #[command(flatten)]
    pub config: ConfigArgs,
}

/// One run of one scenario with one method.
#[derive(Debug, Clone)]
struct Task<'a> {
    scenario: &'a Scenario,
    method: Method,
    /// Whether this run's outcome is judged (with --ablation only the scenario's own method).
    judged: bool,
    dir: PathBuf,
}

/// How a task ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Status {
    /// It ran and met the scenario's expectation.
    AsExpected,
    /// It ran and did not.
    Unexpected,
    /// It could not run (bad input).
    Error,
}

impl Status {
    /// The word in the summaries: `as expected`, `UNEXPECTED`, `ERROR`.
    const fn label(self) -> &'static str {
        match self {
            Status::AsExpected => "as expected",
            Status::Unexpected => "UNEXPECTED",
            Status::Error => "ERROR",
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
    }
}

impl Serialize for Status {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.label())
    }
}

/// What a task produced, for the summary.
#[derive(Debug, Clone, Serialize)]
struct TaskSummary {
    scenario: String,
    method: String,
    judged: bool,
    status: Status,
    problems: Vec<String>,
    syllables: usize,
    duration_s: f64,
    worst_saturation: Option<(String, f64)>,
    pcc_vs_capture: Option<f64>,
    rmse_vs_capture: Option<f64>,
    generated_maj_1e3: Option<f64>,
    achieved_maj_1e3: Option<f64>,
    tracking_pcc: Option<f64>,
    report: String,
    #[serde(skip)]
    wall_s: f64,
    #[serde(skip)]
    recordings_s: f64,
}

/// Loaded shared inputs, so ten scenarios on one model parse it once.
struct Resources {
    models: BTreeMap<Option<PathBuf>, HeadModel>,
    libraries: BTreeMap<Option<PathBuf>, VisemeLibrary>,
}

impl Resources {
    fn load(scenarios: &[Scenario]) -> anyhow::Result<Resources> {
        let mut models = BTreeMap::new();
        let mut libraries = BTreeMap::new();
        for s in scenarios {
            if !models.contains_key(&s.model) {
                let model = crate::load::model(s.model.as_deref())
                    .with_context(|| format!("{}: `model`", s.path.display()))?;
                models.insert(s.model.clone(), model);
            }
            if !libraries.contains_key(&s.visemes) {
                let library = crate::load::library(s.visemes.as_deref())
                    .with_context(|| format!("{}: `visemes`", s.path.display()))?;
                for w in library.warnings() {
                    eprintln!("warning: {}", w.message);
                }
                libraries.insert(s.visemes.clone(), library);
            }
            if let Some(model) = models.get(&s.model) {
                let actuators: Vec<String> =
                    model.actuators().iter().map(|a| a.name.clone()).collect();
                let cables: Vec<String> = model.cables().iter().map(|c| c.name.clone()).collect();
                s.validate_subjects(&actuators, &cables)?;
            }
        }
        Ok(Resources { models, libraries })
    }
}

/// Runs `lipbench run`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let base = args.config.load()?;
    let files = suite::discover(&args.paths)?;
    let shard = args.shard.unwrap_or(Shard::ALL);
    let total = files.len();
    let files = shard.select(files);
    if files.is_empty() {
        println!("shard {shard} of {total} scenario(s) is empty: nothing to run");
        return Ok(ExitCode::SUCCESS);
    }
    let scenarios = load_scenarios(&files, &base)?;
    let resources = Resources::load(&scenarios)?;
    let tasks = plan(&args, &scenarios);
    let workers = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, tasks.len().max(1));
    let started = Instant::now();
    let record = !args.no_record;
    let summaries = run_tasks(&tasks, &resources, record, workers);

    let table = summary_table(&summaries);
    print!("{table}");
    let wall_s = started.elapsed().as_secs_f64();
    let record_s: f64 = summaries.iter().map(|s| s.recordings_s).sum();
    let busy_s: f64 = summaries.iter().map(|s| s.wall_s).sum();
    println!(
        "{} run(s) of {} scenario(s) (shard {shard} of {total}) in {wall_s:.2} s on {workers} \
         worker(s); recordings took {:.0} % of the runs' time",
        summaries.len(),
        scenarios.len(),
        if busy_s > 0.0 {
            100.0 * record_s / busy_s
        } else {
            0.0
        }
    );
    write_suite_files(&args, &scenarios, &summaries, &table)?;
    if let Some(first) = summaries.iter().find(|s| s.judged) {
        let dir = Path::new(&first.report)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        if record {
            println!("{}", crate::run_dir::how_to_open_recordings(&dir));
        }
    }
    Ok(exit_code(&summaries))
}

/// Loads every scenario file, refusing two scenarios of one name (they name the output
/// directories).
fn load_scenarios(files: &[PathBuf], base: &PipelineConfig) -> anyhow::Result<Vec<Scenario>> {
    let scenarios = files
        .iter()
        .map(|f| Scenario::load(f, base))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut seen: BTreeMap<&str, &Path> = BTreeMap::new();
    for s in &scenarios {
        if let Some(other) = seen.insert(&s.name, &s.path) {
            bail!(
                "{}: `name` = \"{}\" is also the name of {}; names must be unique (they name the \
                 output directories)",
                s.path.display(),
                s.name,
                other.display()
            );
        }
    }
    Ok(scenarios)
}

/// The runs to make: each scenario with its own method, or with `--ablation` with every method
/// (D only with audio), judged on its own.
fn plan<'a>(args: &Args, scenarios: &'a [Scenario]) -> Vec<Task<'a>> {
    let mut tasks = Vec::new();
    for s in scenarios {
        let (own, _) = crate::pipeline::choose_method(
            args.method.or(s.method),
            s.config.generation.method,
            s.audio.is_some(),
        );
        if args.ablation {
            for m in Method::ALL {
                if m == Method::D && s.audio.is_none() {
                    continue;
                }
                tasks.push(Task {
                    scenario: s,
                    method: m,
                    judged: m == own,
                    dir: args.out.join(&s.name).join(m.name()),
                });
            }
        } else {
            tasks.push(Task {
                scenario: s,
                method: own,
                judged: true,
                dir: args.out.join(&s.name),
            });
        }
    }
    tasks
}

/// Runs `tasks` on `workers` threads, each taking the next task; the summaries come back in
/// task order.
fn run_tasks(
    tasks: &[Task<'_>],
    resources: &Resources,
    record: bool,
    workers: usize,
) -> Vec<TaskSummary> {
    let progress = Progress::new(tasks.len());
    let next = AtomicUsize::new(0);
    let mut done: Vec<(usize, TaskSummary)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let k = next.fetch_add(1, Ordering::Relaxed);
                        let Some(task) = tasks.get(k) else { break };
                        let summary = run_task(task, resources, record);
                        progress.done(&summary);
                        mine.push((k, summary));
                    }
                    mine
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    });
    progress.finish();
    done.sort_by_key(|(k, _)| *k);
    done.into_iter().map(|(_, s)| s).collect()
}

/// `summary.md`, `summary.json` and, with `--ablation`, `ablation.md` and `ablation.json`.
fn write_suite_files(
    args: &Args,
    scenarios: &[Scenario],
    summaries: &[TaskSummary],
    table: &str,
) -> anyhow::Result<()> {
    crate::io::write_atomic(&args.out.join("summary.md"), table.as_bytes())?;
    let json = serde_json::to_string_pretty(summaries)? + "\n";
    crate::io::write_atomic(&args.out.join("summary.json"), json.as_bytes())?;
    if args.ablation {
        let (md, json) = ablation_table(scenarios, summaries);
        crate::io::write_atomic(&args.out.join("ablation.md"), md.as_bytes())?;
        crate::io::write_atomic(&args.out.join("ablation.json"), json.as_bytes())?;
        println!("ablation table: {}", args.out.join("ablation.md").display());
    }
    Ok(())
}

/// 2 when a run could not be carried out, 1 when a judged run missed its expectation, else 0.
fn exit_code(summaries: &[TaskSummary]) -> ExitCode {
    let errors = summaries
        .iter()
        .filter(|s| s.status == Status::Error)
        .count();
    let unexpected = summaries
        .iter()
        .filter(|s| s.judged && s.status == Status::Unexpected)
        .count();
    if errors > 0 {
        eprintln!("error: {errors} run(s) could not be carried out (bad input; see above)");
        ExitCode::from(2)
    } else if unexpected > 0 {
        eprintln!("{unexpected} scenario(s) did not meet their expected outcome");
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

fn run_task(task: &Task<'_>, resources: &Resources, record: bool) -> TaskSummary {
    let s = task.scenario;
    let started = Instant::now();
    let mut summary = TaskSummary {
        scenario: s.name.clone(),
        method: task.method.to_string(),
        judged: task.judged,
        status: Status::Error,
        problems: Vec::new(),
        syllables: 0,
        duration_s: 0.0,
        worst_saturation: None,
        pcc_vs_capture: None,
        rmse_vs_capture: None,
        generated_maj_1e3: None,
        achieved_maj_1e3: None,
        tracking_pcc: None,
        report: task.dir.join("report.md").display().to_string(),
        wall_s: 0.0,
        recordings_s: 0.0,
    };
    match execute_task(task, resources, record) {
        Ok(ScenarioRun {
            result,
            verdict,
            written,
            ..
        }) => {
            summary.status = if verdict.met() {
                Status::AsExpected
            } else {
                Status::Unexpected
            };
            summary.problems = verdict.problems.iter().map(|p| p.to_string()).collect();
            summary.syllables = result.front.utterance.syllables.len();
            summary.duration_s = result.front.utterance.duration_s;
            summary.worst_saturation = result.sim.as_ref().and_then(|run| {
                run.report
                    .actuators
                    .iter()
                    .map(|a| {
                        let f = &a.fractions;
                        (a.name.clone(), f[Limit::Torque].max(f[Limit::Speed]))
                    })
                    .max_by(|a, b| a.1.total_cmp(&b.1))
            });
            let m = &result.metrics;
            let vs = m
                .achieved_vs_capture
                .as_ref()
                .or(m.generated_vs_capture.as_ref());
            summary.pcc_vs_capture = vs.and_then(|c| c.active.mean_pcc);
            summary.rmse_vs_capture = vs.map(|c| c.active.mean_rmse);
            summary.generated_maj_1e3 = Some(m.generated_maj_1e3_per_s3);
            summary.achieved_maj_1e3 = m.achieved_maj_1e3_per_s3;
            summary.tracking_pcc = m
                .achieved_vs_generated
                .as_ref()
                .and_then(|c| c.active.mean_pcc);
            summary.recordings_s = written.recordings_s;
        }
        Err(e) => summary.problems = vec![format!("{e:#}")],
    }
    summary.wall_s = started.elapsed().as_secs_f64();
    summary
}

fn execute_task(
    task: &Task<'_>,
    resources: &Resources,
    record: bool,
) -> anyhow::Result<ScenarioRun> {
    let s = task.scenario;
    let (Some(model), Some(library)) = (
        resources.models.get(&s.model),
        resources.libraries.get(&s.visemes),
    ) else {
        bail!("{}: model or viseme library not loaded", s.path.display());
    };
    let set = OutputSet { recordings: record };
    job::run_scenario(s, library, model, task.method, &task.dir, set)
}

/// A progress bar on a terminal, plain lines otherwise.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    total: usize,
    done: AtomicUsize,
}

impl Progress {
    fn new(total: usize) -> Progress {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = indicatif::ProgressBar::new(total as u64);
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} {msg}",
            ) {
                bar.set_style(style);
            }
            bar
        });
        Progress {
            bar,
            total,
            done: AtomicUsize::new(0),
        }
    }

    fn done(&self, s: &TaskSummary) {
        let n = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        let mut line = format!(
            "[{n}/{}] {} (method {}): {} in {:.2} s",
            self.total, s.scenario, s.method, s.status, s.wall_s
        );
        for p in &s.problems {
            let _ = write!(line, "\n    {p}");
        }
        match &self.bar {
            Some(bar) => {
                bar.println(line);
                bar.set_message(s.scenario.clone());
                bar.inc(1);
            }
            None => eprintln!("{line}"),
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

fn opt(value: Option<f64>, decimals: usize) -> String {
    value.map_or("—".to_string(), |v| format!("{v:.decimals$}"))
}

fn summary_table(summaries: &[TaskSummary]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "| scenario | method | syllables | s | result | worst saturation | PCC vs capture | \
         MAJ gen./ach. | tracking PCC |"
    );
    let _ = writeln!(out, "|---|---|---:|---:|---|---|---:|---:|---:|");
    for s in summaries {
        let status = if s.judged {
            s.status.to_string()
        } else {
            format!("({})", s.status)
        };
        let worst = s
            .worst_saturation
            .as_ref()
            .map_or("—".to_string(), |(name, f)| {
                format!("{name} {:.1} %", 100.0 * f)
            });
        let _ = writeln!(
            out,
            "| {} | {} | {} | {:.1} | {} | {} | {} | {}/{} | {} |",
            s.scenario,
            s.method,
            s.syllables,
            s.duration_s,
            status,
            worst,
            opt(s.pcc_vs_capture, 3),
            opt(s.generated_maj_1e3, 2),
            opt(s.achieved_maj_1e3, 2),
            opt(s.tracking_pcc, 3),
        );
    }
    out
}

/// One cell of the ablation table.
#[derive(Debug, Serialize)]
struct AblationCell {
    scenario: String,
    method: String,
    pcc_vs_capture: Option<f64>,
    rmse_vs_capture: Option<f64>,
    generated_maj_1e3: Option<f64>,
    achieved_maj_1e3: Option<f64>,
    tracking_pcc: Option<f64>,
    worst_saturation: Option<(String, f64)>,
}

/// The ablation table in the paper's shape — a row per method, per sentence its PCC, RMSE
/// and MAJ — plus the saturation and tracking of each method, as Markdown and JSON.
fn ablation_table(scenarios: &[Scenario], summaries: &[TaskSummary]) -> (String, String) {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Ablation: methods A–D\n\nPCC and RMSE: mean over the 9 most active channels of the \
         capture, achieved motion against the capture (— where a scenario has no capture). \
         MAJ: mean absolute jerk of the generated / achieved motion, 10³/s³. Tracking: PCC of \
         achieved against generated motion. Saturation: the actuator with the largest fraction \
         of time at its torque or speed limit.\n"
    );
    let names: Vec<&str> = scenarios.iter().map(|s| s.name.as_str()).collect();
    let cell = |scenario: &str, method: Method| {
        summaries
            .iter()
            .find(|s| s.scenario == scenario && s.method == method.name())
    };
    for (title, f) in [
        (
            "PCC ↑",
            &(|s: &TaskSummary| opt(s.pcc_vs_capture, 3)) as &dyn Fn(&TaskSummary) -> String,
        ),
        ("RMSE ↓", &|s: &TaskSummary| opt(s.rmse_vs_capture, 4)),
        ("MAJ generated / achieved ↓", &|s: &TaskSummary| {
            format!(
                "{} / {}",
                opt(s.generated_maj_1e3, 2),
                opt(s.achieved_maj_1e3, 2)
            )
        }),
        ("tracking PCC ↑", &|s: &TaskSummary| {
            opt(s.tracking_pcc, 3)
        }),
        ("worst saturation ↓", &|s: &TaskSummary| {
            s.worst_saturation
                .as_ref()
                .map_or("—".to_string(), |(n, f)| {
                    format!("{n} {:.1} %", 100.0 * f)
                })
        }),
    ] {
        let _ = writeln!(md, "## {title}\n");
        let _ = writeln!(md, "| method | {} |", names.join(" | "));
        let _ = writeln!(md, "|---|{}", "---:|".repeat(names.len()));
        for m in Method::ALL {
            let cells: Vec<String> = names
                .iter()
                .map(|n| cell(n, m).map_or("—".to_string(), f))
                .collect();
            let _ = writeln!(md, "| {} | {} |", m.name(), cells.join(" | "));
        }
        md.push('\n');
    }
    let cells: Vec<AblationCell> = summaries
        .iter()
        .map(|s| AblationCell {
            scenario: s.scenario.clone(),
            method: s.method.clone(),
            pcc_vs_capture: s.pcc_vs_capture,
            rmse_vs_capture: s.rmse_vs_capture,
            generated_maj_1e3: s.generated_maj_1e3,
            achieved_maj_1e3: s.achieved_maj_1e3,
            tracking_pcc: s.tracking_pcc,
            worst_saturation: s.worst_saturation.clone(),
        })
        .collect();
    let json = serde_json::to_string_pretty(&cells).unwrap_or_else(|_| "[]".to_string()) + "\n";
    (md, json)
}
