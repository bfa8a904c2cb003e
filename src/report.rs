//! A scenario run's report: `report.json` (for programs; layout documented in
//! `scenarios/README.md`, versioned), `report.md` (for people) and the SVG plots
//! (`jaw_open.svg`, `utilisation.svg`, `saturation.svg`).
//!
//! Everything here is a deterministic function of the run: no wall times, no absolute paths
//! beyond those the user gave.

use std::fmt::Write as _;
use std::path::Path;

use lipcore::blendshape::Channel;
use lipcore::syllable::Diagnostic;
use lipcore::trajectory::Trajectory;
use serde::Serialize;
use sim::report::SimReport;

use crate::check::{CheckPattern, CheckResult, Outcome, Problem, Verdict};
use crate::plot::{self, Figure, Panel, Series, Timeline, TimelineRow};
use crate::record::Limit;
use crate::results::{JobResult, RunMetrics};
use crate::run_dir::{self, Manifest, OutputFile};
use crate::run_record::episodes;
use crate::scenario::Scenario;
use sim::report::Subject;

/// Version of the `report.json` layout; it changes whenever a field changes meaning or goes.
pub const REPORT_VERSION: u32 = 1;

/// What the scenario was.
#[derive(Debug, Serialize)]
pub struct ScenarioInfo<'a> {
    /// Scenario name.
    pub name: &'a str,
    /// The scenario file, as named on the command line.
    pub file: String,
    /// One line on what it is for.
    pub description: &'a str,
    /// The text spoken.
    pub text: &'a str,
    /// Audio, timing, capture, model and viseme library paths (`null`: none, or built in).
    pub audio: Option<String>,
    /// Timing file.
    pub timing: Option<String>,
    /// Capture.
    pub capture: Option<String>,
    /// Robot model (`null`: the built-in head14).
    pub model: Option<String>,
    /// Viseme library (`null`: the built-in one).
    pub visemes: Option<String>,
    /// Generation method of this run.
    pub method: String,
}

/// Whether the run met its expectation.
#[derive(Debug, Serialize)]
pub struct OutcomeInfo<'a> {
    /// `pass` or `fail`.
    pub expected: Outcome,
    /// With `fail`: the checks that had to fail.
    pub expected_failures: &'a [CheckPattern],
    /// True when the run met its expectation.
    pub met: bool,
    /// Why not, one entry per problem (empty when met).
    pub problems: &'a [Problem],
}

/// The front end's result, in brief.
#[derive(Debug, Serialize)]
pub struct SyllableInfo<'a> {
    /// Number of syllables.
    pub count: usize,
    /// Utterance length, s.
    pub duration_s: f64,
    /// Syllables per second of the utterance, pauses included.
    pub rate_syl_per_s: f64,
    /// `timing file`, `audio` or `speaking rate`.
    pub timing_source: &'a str,
    /// Characters skipped or otherwise remarked on.
    pub diagnostics: &'a [Diagnostic],
}

/// The generation, in brief.
#[derive(Debug, Serialize)]
pub struct GenerationInfo<'a> {
    /// Method A–D.
    pub method: String,
    /// Hz.
    pub frame_rate_hz: f64,
    /// Frames generated.
    pub frames: usize,
    /// Non-fatal findings.
    pub notes: &'a [String],
}

/// `report.json`.
#[derive(Debug, Serialize)]
pub struct ScenarioReport<'a> {
    /// [`REPORT_VERSION`].
    pub version: u32,
    /// The scenario.
    pub scenario: ScenarioInfo<'a>,
    /// The verdict.
    pub outcome: OutcomeInfo<'a>,
    /// Every check, in evaluation order.
    pub checks: &'a [CheckResult],
    /// The front end.
    pub syllables: SyllableInfo<'a>,
    /// The generation.
    pub generation: GenerationInfo<'a>,
    /// The paper's metrics.
    pub metrics: &'a RunMetrics,
    /// The twin's report (the same as `sim.json`).
    pub simulation: Option<&'a SimReport>,
    /// The files written beside this report (and the report's own), by name.
    pub files: Vec<OutputFile>,
}

/// Builds the report of one run.
pub fn build<'a>(
    scenario: &'a Scenario,
    result: &'a JobResult,
    checks: &'a [CheckResult],
    verdict: &'a Verdict,
    files: Vec<OutputFile>,
) -> ScenarioReport<'a> {
    let shown = |p: &Option<std::path::PathBuf>| p.as_ref().map(|p| p.display().to_string());
    let utterance = &result.front.utterance;
    ScenarioReport {
        version: REPORT_VERSION,
        scenario: ScenarioInfo {
            name: &scenario.name,
            file: scenario.path.display().to_string(),
            description: &scenario.description,
            text: &scenario.text,
            audio: shown(&scenario.audio),
            timing: shown(&scenario.timing),
            capture: shown(&scenario.capture),
            model: shown(&scenario.model),
            visemes: shown(&scenario.visemes),
            method: result.generated.method.to_string(),
        },
        outcome: OutcomeInfo {
            expected: scenario.expect.outcome,
            expected_failures: &scenario.expect.checks,
            met: verdict.met(),
            problems: &verdict.problems,
        },
        checks,
        syllables: SyllableInfo {
            count: utterance.syllables.len(),
            duration_s: utterance.duration_s,
            rate_syl_per_s: if utterance.duration_s > 0.0 {
                utterance.syllables.len() as f64 / utterance.duration_s
            } else {
                0.0
            },
            timing_source: result.front.timing_source,
            diagnostics: &utterance.diagnostics,
        },
        generation: GenerationInfo {
            method: result.generated.method.to_string(),
            frame_rate_hz: result.generated.trajectory.frame_rate_hz,
            frames: result.generated.trajectory.len(),
            notes: &result.generated.notes,
        },
        metrics: &result.metrics,
        simulation: result.sim.as_ref().map(|s| &s.report),
        files,
    }
}

fn percent(fraction: f64) -> String {
    if fraction == 0.0 {
        "0".to_string()
    } else {
        format!("{:.1} %", 100.0 * fraction)
    }
}

fn opt(value: Option<f64>, decimals: usize) -> String {
    value.map_or("—".to_string(), |v| format!("{v:.decimals$}"))
}

/// `report.md`: first what a reader wants — the outcome and, per check kind, its worst
/// subject and margin (failed checks first, then those nearest their limit) — then what was
/// run, every check, the actuators and cables, the metrics and the files.
pub fn markdown(report: &ScenarioReport<'_>) -> String {
    let mut md = String::new();
    for section in [
        md_outcome,
        md_glance,
        md_run,
        md_checks,
        md_actuators,
        md_metrics,
        md_files,
    ] {
        section(&mut md, report);
    }
    md
}

/// The title and the outcome.
fn md_outcome(md: &mut String, report: &ScenarioReport<'_>) {
    let s = &report.scenario;
    let _ = writeln!(md, "# Scenario {}\n", s.name);
    if !s.description.is_empty() {
        let _ = writeln!(md, "{}\n", s.description);
    }
    let o = &report.outcome;
    let expected = match o.expected {
        Outcome::Pass => "pass".to_string(),
        Outcome::Fail => {
            let checks: Vec<String> = o.expected_failures.iter().map(|p| p.to_string()).collect();
            format!("fail on {}", checks.join(", "))
        }
    };
    if o.met {
        let _ = writeln!(md, "**Outcome: as expected** ({expected}).\n");
    } else {
        let _ = writeln!(md, "**Outcome: NOT as expected** (expected {expected}):\n");
        for p in o.problems {
            let _ = writeln!(md, "- {p}");
        }
        md.push('\n');
    }
}

/// One row per check kind: its worst subject, value, threshold and margin; failed checks
/// first, then by how near their limit they are.
fn md_glance(md: &mut String, report: &ScenarioReport<'_>) {
    let rows = glance(report.checks, report.outcome.expected_failures);
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "## At a glance\n\nPer check, the worst of its subjects; failed first, then nearest to \
         the limit. Margin: how far inside the threshold (negative: past it).\n"
    );
    let _ = writeln!(
        md,
        "| check | worst | value | threshold | margin | |\n|---|---|---:|---:|---:|---|"
    );
    for row in &rows {
        let c = row.worst;
        let verdict = match (c.passed, row.expected) {
            (true, _) => "pass".to_string(),
            (false, true) => "fail (expected)".to_string(),
            (false, false) => "**fail**".to_string(),
        };
        let of = if row.count > 1 {
            format!(" (of {})", row.count)
        } else {
            String::new()
        };
        let _ = writeln!(
            md,
            "| {} | {}{of} | {} | {} {} | {} | {verdict} |",
            c.kind,
            c.subject.as_deref().unwrap_or("—"),
            opt(c.value, 4),
            c.kind.direction().symbol(),
            c.threshold,
            opt(c.margin(), 4),
        );
    }
    let failed = report.checks.iter().filter(|c| !c.passed).count();
    let _ = writeln!(
        md,
        "\n{} checks in all, {failed} past their threshold; every one is under Checks below.\n",
        report.checks.len()
    );
}

/// A row of the at-a-glance table.
struct GlanceRow<'a> {
    /// The check of this kind nearest to (or furthest past) its limit.
    worst: &'a CheckResult,
    /// How many checks of this kind the run made.
    count: usize,
    /// Whether the worst one failing is what the scenario expects.
    expected: bool,
}

/// Per kind its worst check, sorted: unexpected failures, expected failures, then passes by
/// relative margin (those with a threshold of 0, which have no scale, after the others).
fn glance<'a>(checks: &'a [CheckResult], expected_failures: &[CheckPattern]) -> Vec<GlanceRow<'a>> {
    let mut rows: Vec<GlanceRow<'a>> = Vec::new();
    for c in checks {
        match rows.iter_mut().find(|r| r.worst.kind == c.kind) {
            Some(row) => {
                row.count += 1;
                if c.rank_key() < row.worst.rank_key() {
                    row.worst = c;
                }
            }
            None => rows.push(GlanceRow {
                worst: c,
                count: 1,
                expected: false,
            }),
        }
    }
    for row in &mut rows {
        row.expected = expected_failures.iter().any(|p| p.matches(row.worst));
    }
    let class = |r: &GlanceRow<'_>| match (r.worst.passed, r.expected) {
        (false, false) => 0,
        (false, true) => 1,
        (true, _) => 2,
    };
    rows.sort_by(|a, b| {
        class(a)
            .cmp(&class(b))
            .then(a.worst.rank_key().total_cmp(&b.worst.rank_key()))
    });
    rows
}

/// What was run: text, syllables, method, inputs; the front end's notes.
fn md_run(md: &mut String, report: &ScenarioReport<'_>) {
    let s = &report.scenario;
    let y = &report.syllables;
    let _ = writeln!(md, "## Run\n\n| | |\n|---|---|");
    let _ = writeln!(md, "| text | {} |", s.text);
    let _ = writeln!(
        md,
        "| syllables | {} in {:.2} s ({:.1} syl/s), timed from the {} |",
        y.count, y.duration_s, y.rate_syl_per_s, y.timing_source
    );
    let _ = writeln!(md, "| method | {} |", s.method);
    for (what, value) in [
        ("audio", &s.audio),
        ("capture", &s.capture),
        ("model", &s.model),
        ("visemes", &s.visemes),
    ] {
        let shown = value.clone().unwrap_or_else(|| match what {
            "model" => "built-in head14".to_string(),
            "visemes" => "built-in library".to_string(),
            _ => "—".to_string(),
        });
        let _ = writeln!(md, "| {what} | {shown} |");
    }
    md.push('\n');
    for d in y.diagnostics {
        let _ = writeln!(md, "- note: {}", d.message);
    }
}

/// Every check with its value and threshold.
fn md_checks(md: &mut String, report: &ScenarioReport<'_>) {
    if !report.checks.is_empty() {
        let _ = writeln!(
            md,
            "## Checks\n\nEvery check, in evaluation order.\n\n| check | value | threshold | |\n|---|---:|---:|---|"
        );
        for c in report.checks {
            let _ = writeln!(
                md,
                "| {} | {} | {} {} | {} |",
                c.id,
                opt(c.value, 4),
                c.kind.direction().symbol(),
                c.threshold,
                if c.passed { "pass" } else { "**fail**" }
            );
        }
        md.push('\n');
    }
}

/// The twin's flag fractions, tracking and peaks per actuator and cable; one column per limit
/// flag of `sim::limit::Limit`.
fn md_actuators(md: &mut String, report: &ScenarioReport<'_>) {
    let Some(sim) = report.simulation else {
        return;
    };
    let _ = writeln!(
        md,
        "## Actuators\n\nTime fractions at each limit, tracking and peaks ({} at {} Hz).\n",
        sim.model, sim.step_hz
    );
    let flags: Vec<Limit> = Limit::of(Subject::Actuator).collect();
    let names: String = flags.iter().map(|l| format!(" {} |", l.name())).collect();
    let _ = writeln!(
        md,
        "| actuator |{names} RMS error | lag ms | peak util. |\n|---|{}---:|---:|---:|",
        "---:|".repeat(flags.len())
    );
    for a in &sim.actuators {
        let cells: String = (flags.iter())
            .map(|l| format!(" {} |", percent(a.fractions[*l])))
            .collect();
        let _ = writeln!(
            md,
            "| {} |{cells} {:.3} | {} | {:.2} |",
            a.name,
            a.tracking.rms_error_normalised,
            opt(a.tracking.lag_ms, 0),
            a.peaks.utilisation.value
        );
    }
    let flags: Vec<Limit> = Limit::of(Subject::Cable).collect();
    let names: String = (flags.iter())
        .map(|l| format!(" {n} | longest {n} ms |", n = l.name()))
        .collect();
    let _ = writeln!(
        md,
        "\n| cable |{names} peak tension N |\n|---|{}---:|",
        "---:|---:|".repeat(flags.len())
    );
    for c in &sim.cables {
        let cells: String = (flags.iter())
            .map(|l| {
                let longest_ms = c.longest[*l].map_or(0.0, |e| e.duration_s * 1000.0);
                format!(" {} | {longest_ms:.0} |", percent(c.fractions[*l]))
            })
            .collect();
        let _ = writeln!(md, "| {} |{cells} {:.2} |", c.name, c.peak_tension.value);
    }
    md.push('\n');
}

/// MAJ and the comparisons.
fn md_metrics(md: &mut String, report: &ScenarioReport<'_>) {
    let m = report.metrics;
    let _ = writeln!(
        md,
        "## Metrics\n\nMean absolute jerk over the 9 most active channels ({}): generated {:.2}, \
         achieved {} (10³/s³).\n",
        m.maj_channels
            .iter()
            .map(|c| c.arkit_name())
            .collect::<Vec<_>>()
            .join(", "),
        m.generated_maj_1e3_per_s3,
        opt(m.achieved_maj_1e3_per_s3, 2)
    );
    let _ = writeln!(
        md,
        "| comparison | PCC jawOpen | PCC 9 most active | RMSE 9 most active | lag ms |\n|---|---:|---:|---:|---:|"
    );
    for (what, c) in [
        ("generated vs capture", &m.generated_vs_capture),
        ("achieved vs capture", &m.achieved_vs_capture),
        ("achieved vs generated", &m.achieved_vs_generated),
    ] {
        if let Some(c) = c {
            let _ = writeln!(
                md,
                "| {what} | {} | {} | {:.4} | {:.0} |",
                opt(c.jaw_open.pcc, 3),
                opt(c.active.mean_pcc, 3),
                c.active.mean_rmse,
                c.lag_ms
            );
        }
    }
    md.push('\n');
}

/// The files of the run.
fn md_files(md: &mut String, report: &ScenarioReport<'_>) {
    let _ = writeln!(md, "## Files\n");
    for f in &report.files {
        let name = f.name();
        let _ = match f.how_to_open() {
            "" => writeln!(md, "- [{name}]({name})"),
            how => writeln!(md, "- [{name}]({name}) — {how}"),
        };
    }
    if !report.files.contains(&OutputFile::Recording) {
        let _ = writeln!(md, "\n(Recordings were not written: --no-record.)");
    }
}

/// Values of `channel` of `trajectory` sampled on `grid`'s frame times.
fn on_grid(trajectory: &Trajectory, grid: &Trajectory, channel: Channel) -> Vec<f64> {
    (0..grid.len())
        .map(|i| {
            trajectory
                .sample(grid.time_s(i))
                .map_or(f64::NAN, |p| p.get(channel))
        })
        .collect()
}

/// `jaw_open.svg`: jawOpen generated vs achieved vs capture.
pub fn jaw_open_plot(name: &str, result: &JobResult) -> String {
    let grid = &result.generated.trajectory;
    let mut series = vec![Series {
        label: "generated".into(),
        values: grid.channel(Channel::JawOpen),
        color: "#1f77b4".into(),
        dashed: false,
    }];
    if let Some(run) = &result.sim {
        series.push(Series {
            label: "achieved".into(),
            values: on_grid(&run.achieved, grid, Channel::JawOpen),
            color: "#ff7f0e".into(),
            dashed: false,
        });
    }
    if let Some(capture) = &result.capture {
        series.push(Series {
            label: "capture".into(),
            values: on_grid(&capture.trajectory, grid, Channel::JawOpen),
            color: "#2ca02c".into(),
            dashed: true,
        });
    }
    let top = series
        .iter()
        .flat_map(|s| s.values.iter().copied())
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    plot::render(&Figure {
        title: format!("{name}: jawOpen"),
        subtitle: format!(
            "generated (method {}), achieved by the twin{}",
            result.generated.method,
            if result.capture.is_some() {
                ", and the capture"
            } else {
                ""
            }
        ),
        columns: 1,
        plot_width: 760.0,
        panels: vec![Panel {
            title: "jawOpen".into(),
            x_range: (grid.start_s, grid.start_s + grid.duration_s()),
            y_range: (0.0, (top * 1.1).clamp(0.1, 1.0)),
            x_label: "time, s".into(),
            series,
            markers: result
                .front
                .utterance
                .syllables
                .iter()
                .map(|s| s.start_s)
                .collect(),
        }],
    })
}

/// `utilisation.svg`: each actuator's |τ|/τ_max(ω) over time against the limit 1.
pub fn utilisation_plot(name: &str, result: &JobResult) -> Option<String> {
    let run = result.sim.as_ref()?;
    let x_range = (
        run.frames.first().map_or(0.0, |f| f.time_s),
        run.frames.last().map_or(0.0, |f| f.time_s),
    );
    let panels = run
        .report
        .actuators
        .iter()
        .enumerate()
        .map(|(k, a)| Panel {
            title: format!(
                "{}: peak {:.2}, torque-saturated {}",
                a.name,
                a.peaks.utilisation.value,
                percent(a.fractions[Limit::Torque])
            ),
            x_range,
            y_range: (0.0, 1.1),
            x_label: "time, s".into(),
            series: vec![
                Series {
                    label: "|τ|/τmax(ω)".into(),
                    values: run
                        .frames
                        .iter()
                        .map(|f| f.actuators.get(k).map_or(f64::NAN, |a| a.utilisation))
                        .collect(),
                    color: "#1f77b4".into(),
                    dashed: false,
                },
                Series {
                    label: "limit".into(),
                    values: vec![1.0, 1.0],
                    color: "#d62728".into(),
                    dashed: true,
                },
            ],
            markers: Vec::new(),
        })
        .collect();
    Some(plot::render(&Figure {
        title: format!("{name}: actuator utilisation"),
        subtitle: "torque used over the torque available at the current speed, τmax(ω) = \
                   τstall·(1 − |ω|/ω₀); 1 = saturated"
            .into(),
        columns: 2,
        plot_width: 330.0,
        panels,
    }))
}

fn limit_color(limit: Limit) -> &'static str {
    match limit {
        Limit::Torque => "#d62728",
        Limit::Speed => "#ff7f0e",
        Limit::Travel => "#9467bd",
        Limit::CommandClamp => "#1f77b4",
        Limit::CableSlack => "#7f7f7f",
        Limit::CableOverTension => "#8c564b",
    }
}

/// `saturation.svg`: when each actuator and cable was at a limit.
pub fn saturation_plot(name: &str, result: &JobResult) -> Option<String> {
    let run = result.sim.as_ref()?;
    let all = episodes(run);
    let subjects = run.report.actuators.iter().map(|a| a.name.clone()).chain(
        run.report
            .cables
            .iter()
            .map(|c| format!("cable {}", c.name)),
    );
    let names: Vec<&str> = run
        .report
        .actuators
        .iter()
        .map(|a| a.name.as_str())
        .chain(run.report.cables.iter().map(|c| c.name.as_str()))
        .collect();
    let rows = subjects
        .zip(names)
        .enumerate()
        .map(|(i, (label, subject))| {
            let is_cable = i >= run.report.actuators.len();
            TimelineRow {
                label,
                spans: all
                    .iter()
                    .filter(|e| {
                        e.subject == subject && (e.limit.subject() == Subject::Cable) == is_cable
                    })
                    .map(|e| (e.start_s, e.end_s, limit_color(e.limit).to_string()))
                    .collect(),
            }
        })
        .collect();
    Some(plot::render_timeline(&Timeline {
        title: format!("{name}: saturation timeline"),
        subtitle: format!(
            "{} episode(s); spans shorter than a pixel are drawn a pixel wide",
            all.len()
        ),
        x_range: (
            run.report.start_s,
            run.report.start_s + run.report.duration_s,
        ),
        x_label: "time, s".into(),
        rows,
        legend: Limit::ALL
            .iter()
            .map(|l| (l.label().to_string(), limit_color(*l).to_string()))
            .collect(),
    }))
}

/// The run's plots, rendered (`OutputFile::PLOTS`' order): `jaw_open.svg`, and with a
/// simulation `utilisation.svg` and `saturation.svg`. Rendering reads the result alone, so it
/// can run beside the writing of the run's other files.
#[derive(Debug, Clone)]
pub struct Plots([Option<String>; 3]);

impl Plots {
    /// Renders the plots of `result` for the scenario `name`.
    pub fn render(name: &str, result: &JobResult) -> Plots {
        Plots([
            Some(jaw_open_plot(name, result)),
            utilisation_plot(name, result),
            saturation_plot(name, result),
        ])
    }
}

/// Writes `plots`, `report.json` and `report.md` into `dir`, atomically, beside the run's
/// outputs listed in `outputs`. Returns every file of the run: the report's, the plots, then
/// `outputs` — the list `report.json` gives.
pub fn write(
    dir: &Path,
    scenario: &Scenario,
    result: &JobResult,
    checks: &[CheckResult],
    verdict: &Verdict,
    Plots(plots): &Plots,
    outputs: &Manifest,
) -> anyhow::Result<Manifest> {
    let mut plotted = Manifest::default();
    for (file, svg) in OutputFile::PLOTS.into_iter().zip(plots) {
        if let Some(svg) = svg {
            run_dir::write(dir, file, svg.as_bytes(), &mut plotted)?;
        }
    }
    let mut files = vec![OutputFile::ReportJson, OutputFile::ReportMd];
    files.extend(plotted.files());
    files.extend(outputs.files());
    let report = build(scenario, result, checks, verdict, files.clone());
    let json = serde_json::to_string_pretty(&report)? + "\n";
    let mut written = Manifest::default();
    run_dir::write(dir, OutputFile::ReportJson, json.as_bytes(), &mut written)?;
    let md = markdown(&report);
    run_dir::write(dir, OutputFile::ReportMd, md.as_bytes(), &mut written)?;
    written.extend(&plotted);
    written.extend(outputs);
    Ok(written)
}
