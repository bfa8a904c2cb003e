//! `lipbench run PATH… [--out DIR] [--ablation] [--shard K/N] [--method M]`: runs a suite of
//! scenario files headless — generate → retarget → simulate → metrics → checks → reports and
//! recordings — in parallel, and exits 0 when every scenario meets its expected outcome, 1 when
//! one does not, 2 for bad input (a scenario, model, library, audio or capture that cannot be
//! read; the message names the file and the reason).
//!
//! Per scenario, `DIR/<name>/` (with `--ablation`, `DIR/<name>/<method>/`) holds `report.json`,
//! `report.md`, the plots, `blendshapes.csv`, the twin's CSVs and `sim.json`, and the recordings.
//! `DIR/summary.md` lists every run and `DIR/summary.json` holds every run's checks (what
//! `lipbench merge` puts back together from shards); `--junit FILE` writes them as JUnit XML;
//! with `--ablation`, `DIR/ablation.md` and `.json` hold the paper-shaped table.
//!
//! On a terminal a progress bar; with `CI` set (or no terminal) one plain line per run, and
//! with `GITHUB_ACTIONS=true` an `::error file=…` annotation for every failed check, on the
//! line of the scenario file that sets it.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{Context as _, bail};
use lipcore::generate::Method;
use lipcore::library::VisemeLibrary;
use sim::model::HeadModel;
use sim::report::Limit;

use super::{ConfigArgs, Terminal};
use crate::config::PipelineConfig;
use crate::job::{self, OutputSet, ScenarioRun};
use crate::scenario::Scenario;
use crate::suite::{self, Shard};
use crate::summary::{self, RunSummary, Status, SuiteInfo, Summary};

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
    #[arg(long, short = 'j', value_name = "N", value_parser = super::workers)]
    pub jobs: Option<usize>,
    /// Do not write the recordings (recording.rrd, run.mcap, run.ros2.mcap).
    #[arg(long)]
    pub no_record: bool,
    /// Also write every check of every run as JUnit XML to FILE, for CI test reports.
    #[arg(long, value_name = "FILE")]
    pub junit: Option<PathBuf>,
    /// Base configuration under every scenario's own [config] overrides.
    #[command(flatten)]
    pub config: ConfigArgs,
}

/// One run of one scenario with one method.
#[derive(Debug, Clone)]
struct Task<'a> {
    scenario: &'a Scenario,
    /// The scenario's position in the whole (unsharded) suite.
    suite_index: usize,
    method: Method,
    /// Whether this run's outcome is judged (with --ablation only the scenario's own method).
    judged: bool,
    dir: PathBuf,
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
    let suite = SuiteInfo {
        scenarios: files.iter().map(|f| f.display().to_string()).collect(),
        shard: shard.to_string(),
        ablation: args.ablation,
        method: args.method.map(|m| m.to_string()),
        merged_from: Vec::new(),
    };
    let (indices, files): (Vec<usize>, Vec<PathBuf>) = shard
        .select(files.into_iter().enumerate().collect())
        .into_iter()
        .unzip();
    let terminal = Terminal::detect();
    let scenarios = load_scenarios(&files, &base)?;
    let inputs: Vec<&Path> = scenarios.iter().flat_map(Scenario::inputs).collect();
    super::prepare_suite_output(&args.out, args.junit.as_deref(), &inputs)?;
    let resources = Resources::load(&scenarios)?;
    let tasks = plan(&args, &scenarios, &indices);
    let workers = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, tasks.len().max(1));
    let started = Instant::now();
    let record = !args.no_record;
    let runs = run_tasks(&tasks, &resources, record, workers, terminal);
    let summary = Summary {
        version: summary::SUMMARY_VERSION,
        suite,
        runs,
    };

    if summary.runs.is_empty() {
        println!("shard {shard} of {total} scenario(s) is empty: nothing to run");
    } else {
        print!("{}", summary::summary_table(&summary.runs));
    }
    let wall_s = started.elapsed().as_secs_f64();
    let record_s: f64 = summary.runs.iter().map(|s| s.recordings_s).sum();
    let busy_s: f64 = summary.runs.iter().map(|s| s.wall_s).sum();
    if !summary.runs.is_empty() {
        println!(
            "{} run(s) of {} scenario(s) (shard {shard} of {total}) in {wall_s:.2} s on {workers} \
             worker(s); recordings took {:.0} % of the runs' time",
            summary.runs.len(),
            scenarios.len(),
            if busy_s > 0.0 {
                100.0 * record_s / busy_s
            } else {
                0.0
            }
        );
    }
    super::write_summary_files(&args.out, &summary, args.junit.as_deref())?;
    if let Some(first) = summary
        .runs
        .iter()
        // A run that could not be carried out has no recording to open.
        .find(|s| s.judged && s.status != Status::Error && !s.report.is_empty())
    {
        let dir = Path::new(&first.report)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        if record {
            println!("{}", crate::run_dir::how_to_open_recordings(&dir));
        }
    }
    Ok(super::finish(&summary, terminal))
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
fn plan<'a>(args: &Args, scenarios: &'a [Scenario], indices: &[usize]) -> Vec<Task<'a>> {
    let mut tasks = Vec::new();
    for (s, &suite_index) in scenarios.iter().zip(indices) {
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
                    suite_index,
                    method: m,
                    judged: m == own,
                    dir: args.out.join(&s.name).join(m.name()),
                });
            }
        } else {
            tasks.push(Task {
                scenario: s,
                suite_index,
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
    terminal: Terminal,
) -> Vec<RunSummary> {
    let progress = Progress::new(tasks.len(), terminal);
    let next = AtomicUsize::new(0);
    let mut done: Vec<(usize, RunSummary)> = std::thread::scope(|scope| {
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

fn run_task(task: &Task<'_>, resources: &Resources, record: bool) -> RunSummary {
    let s = task.scenario;
    let started = Instant::now();
    let mut summary = RunSummary::error(
        &s.name,
        &s.path.display().to_string(),
        task.suite_index,
        task.method.to_string(),
    );
    summary.judged = task.judged;
    summary.report = task.dir.join("report.md").display().to_string();
    match execute_task(task, resources, record) {
        Ok(run) => fill(&mut summary, s, &run),
        Err(e) => {
            summary.io_failure = super::exit_code_of(&e) == crate::io::EXIT_IO;
            summary.problems = vec![format!("{e:#}")];
        }
    }
    summary.wall_s = started.elapsed().as_secs_f64();
    summary
}

/// The summary of a run that was carried out.
fn fill(summary: &mut RunSummary, s: &Scenario, run: &ScenarioRun) {
    let ScenarioRun {
        result,
        checks,
        skipped,
        verdict,
        written,
    } = run;
    summary.status = if verdict.met() {
        Status::AsExpected
    } else {
        Status::Unexpected
    };
    summary.problems = verdict.problems.iter().map(|p| p.to_string()).collect();
    (summary.checks, summary.expectations) =
        summary::check_records(&s.expect, verdict, checks, skipped);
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

/// A progress bar on an interactive terminal; one plain line per run in CI or without one.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    total: usize,
    done: AtomicUsize,
}

impl Progress {
    fn new(total: usize, terminal: Terminal) -> Progress {
        let bar = (!terminal.plain).then(|| {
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

    fn done(&self, s: &RunSummary) {
        let n = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        let mut line = format!(
            "[{n}/{}] {} (method {}): {} in {:.2} s",
            self.total, s.scenario, s.method, s.status, s.wall_s
        );
        match &self.bar {
            Some(bar) => {
                for p in &s.problems {
                    let _ = write!(line, "\n    {p}");
                }
                bar.println(line);
                bar.set_message(s.scenario.clone());
                bar.inc(1);
            }
            None => {
                if !s.problems.is_empty() {
                    let problems: Vec<String> =
                        s.problems.iter().map(|p| summary::one_line(p)).collect();
                    let _ = write!(line, ": {}", problems.join("; "));
                }
                eprintln!("{line}");
            }
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
