//! The command line's subcommands, one module each, and the pieces they share: the
//! configuration arguments and the terminal summary of a simulated run. Only `main.rs` uses
//! this module; nothing else in the crate imports `cmd`, and no subcommand imports another.

use std::fmt::Write as _;
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use sim::report::{Episode, LimitMap};
use sim::run::SimRun;

use crate::config::PipelineConfig;
use crate::summary::{self, CheckOutcome, Status, Summary, one_line};

pub mod calibrate;
pub mod compare;
pub mod generate;
pub mod merge;
pub mod model;
pub mod run;
pub mod simulate;
pub mod syllables;
pub mod visemes;

/// The configuration options every pipeline command takes.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ConfigArgs {
    /// A configuration file (TOML with [text], [timing], [generation], [simulation] sections).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Override one setting, e.g. `--set timing.speaking_rate_syl_per_s=5` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

impl ConfigArgs {
    /// The configuration these options describe.
    pub fn load(&self) -> anyhow::Result<PipelineConfig> {
        PipelineConfig::from_args(self.config.as_deref(), &self.sets)
    }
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
pub fn sim_summary(run: &SimRun) -> String {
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

/// A number option in `[lo, hi]`, for clap's `value_parser`: anything else (NaN, ±inf, out of
/// range, not a number) is refused with the option's range in words, before any work.
fn number_in(text: &str, lo: f64, hi: f64, unit: &str) -> Result<f64, String> {
    let value: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a number (expected {lo}–{hi} {unit})"))?;
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(value)
    } else {
        Err(format!("{text} is out of range: expected {lo}–{hi} {unit}"))
    }
}

/// Frame rate of a trajectory or capture, Hz: 1–1000 (Live Link Face records 60).
pub fn frame_rate_hz(text: &str) -> Result<f64, String> {
    number_in(text, 1.0, 1000.0, "Hz")
}

/// The largest lag a comparison searches, ms: 0–2000 (a lip-sync lag beyond two seconds is a
/// different recording, not a lag).
pub fn max_lag_ms(text: &str) -> Result<f64, String> {
    number_in(text, 0.0, 2000.0, "ms")
}

/// The twin's step rate, Hz: what `sim::config` accepts (100–100 000).
pub fn step_hz(text: &str) -> Result<f64, String> {
    let (lo, hi) = sim::config::STEP_HZ_RANGE;
    number_in(text, lo, hi, "Hz")
}

/// Worker threads: 1–1024.
pub fn workers(text: &str) -> Result<usize, String> {
    match text.trim().parse::<usize>() {
        Ok(n) if (1..=1024).contains(&n) => Ok(n),
        _ => Err(format!(
            "`{text}` is not a number of workers from 1 to 1024"
        )),
    }
}

/// What the terminal a suite command writes to can show.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Terminal {
    /// No progress bar and no colour, one line per run: in CI (`CI` set to anything but
    /// `false`/`0`) or when stderr is not a terminal.
    pub plain: bool,
    /// Print GitHub Actions annotations (`GITHUB_ACTIONS=true`).
    pub github: bool,
}

impl Terminal {
    /// From the environment and stderr.
    pub fn detect() -> Terminal {
        let set = |name: &str| {
            std::env::var(name).is_ok_and(|v| !v.is_empty() && v != "false" && v != "0")
        };
        Terminal {
            plain: set("CI") || !std::io::stderr().is_terminal(),
            github: std::env::var("GITHUB_ACTIONS").is_ok_and(|v| v == "true"),
        }
    }
}

/// Refuses, before a suite runs or a merge writes, when its files in `dir` (and the JUnit file
/// `junit`) would replace one of `inputs`; removes the temporaries a killed suite left in `dir`.
pub fn prepare_suite_output(
    dir: &Path,
    junit: Option<&Path>,
    inputs: &[&Path],
) -> anyhow::Result<()> {
    crate::io::refuse_to_overwrite(dir, &summary::FILES, inputs)?;
    if let Some(junit) = junit {
        let parent = junit.parent().unwrap_or(Path::new("."));
        let name = junit
            .file_name()
            .map(|n| n.to_string_lossy())
            .unwrap_or_default();
        crate::io::refuse_to_overwrite(parent, &[&name], inputs)?;
    }
    crate::io::sweep_stale_temporaries_loudly(dir);
    Ok(())
}

/// `DIR/summary.md`, `DIR/summary.json`, with `--ablation` `DIR/ablation.md` and `.json`, and
/// the JUnit XML at `junit` when asked for.
pub fn write_summary_files(
    dir: &Path,
    summary: &Summary,
    junit: Option<&Path>,
) -> anyhow::Result<()> {
    let [summary_json, summary_md, ablation_md, ablation_json] = summary::FILES;
    let table = summary::summary_table(&summary.runs);
    crate::io::write_atomic(&dir.join(summary_md), table.as_bytes())?;
    let json = serde_json::to_string_pretty(summary)? + "\n";
    crate::io::write_atomic(&dir.join(summary_json), json.as_bytes())?;
    if summary.suite.ablation {
        let (md, json) = summary::ablation_table(&summary.runs);
        crate::io::write_atomic(&dir.join(ablation_md), md.as_bytes())?;
        crate::io::write_atomic(&dir.join(ablation_json), json.as_bytes())?;
        println!("ablation table: {}", dir.join("ablation.md").display());
    }
    if let Some(path) = junit {
        let xml = summary::junit::render(summary)
            .map_err(|e| anyhow::anyhow!("cannot write the JUnit report: {e}"))?;
        crate::io::write_atomic(path, xml.as_bytes())?;
        println!("JUnit report: {}", path.display());
    }
    Ok(())
}

/// The exit code of `error`: [`crate::io::EXIT_IO`] when writing an output failed, else
/// [`crate::io::EXIT_INPUT`].
pub fn exit_code_of(error: &anyhow::Error) -> u8 {
    let writing = error.chain().any(|cause| {
        cause.downcast_ref::<crate::io::FsError>().is_some()
            || matches!(
                cause.downcast_ref::<crate::record::RecordError>(),
                Some(crate::record::RecordError::Io(_) | crate::record::RecordError::Rerun { .. })
            )
    });
    if writing {
        crate::io::EXIT_IO
    } else {
        crate::io::EXIT_INPUT
    }
}

/// Prints the annotations (GitHub Actions) and the closing message of a suite, and returns its
/// exit code: 2 when a run could not be carried out, 1 when a judged run missed its
/// expectation, else 0.
pub fn finish(summary: &Summary, terminal: Terminal) -> ExitCode {
    if terminal.github {
        for line in github_annotations(summary) {
            println!("{line}");
        }
    }
    let (code, message) = summary::exit_status(&summary.runs);
    if let Some(message) = message {
        eprintln!("{message}");
    }
    ExitCode::from(code)
}

/// One `::error file=…,line=…,title=…::message` per failed check, unmet expectation and run
/// that could not be carried out, of judged runs; the line is the scenario file's line that
/// sets the check (its key), when the file can be read and names it.
fn github_annotations(summary: &Summary) -> Vec<String> {
    let mut out = Vec::new();
    for run in summary.runs.iter().filter(|r| r.judged) {
        let text = std::fs::read_to_string(&run.file).unwrap_or_default();
        let title = format!("lipbench {}", run.title(summary.suite.ablation));
        let mut annotate = |key: Option<&str>, message: String| {
            let line = key.and_then(|k| line_of(&text, k));
            out.push(annotation(&run.file, line, &title, &message));
        };
        if run.status == Status::Error {
            for p in &run.problems {
                annotate(None, one_line(p));
            }
            continue;
        }
        for check in run
            .checks
            .iter()
            .filter(|c| c.outcome == CheckOutcome::Fail)
        {
            annotate(Some(&check.key), summary::junit::failure_message(check));
        }
        for e in run.expectations.iter().filter(|e| !e.met) {
            annotate(
                Some("[expect]"),
                format!("{} was expected to fail but passed", e.pattern),
            );
        }
    }
    out
}

/// The 1-based line of `text` that starts with `key` (a check key before `=`, or a table
/// header).
fn line_of(text: &str, key: &str) -> Option<usize> {
    text.lines()
        .position(|l| {
            let l = l.trim_start();
            l.strip_prefix(key)
                .is_some_and(|rest| key.starts_with('[') || rest.trim_start().starts_with('='))
        })
        .map(|i| i + 1)
}

/// A GitHub Actions workflow command, escaped as the runner expects.
fn annotation(file: &str, line: Option<usize>, title: &str, message: &str) -> String {
    let data = |s: &str| {
        s.replace('%', "%25")
            .replace('\r', "%0D")
            .replace('\n', "%0A")
    };
    let property = |s: &str| data(s).replace(':', "%3A").replace(',', "%2C");
    let mut props = format!("file={}", property(file));
    if let Some(line) = line {
        let _ = write!(props, ",line={line}");
    }
    let _ = write!(props, ",title={}", property(title));
    format!("::error {props}::{}", data(message))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn annotations_are_escaped_and_find_the_line_that_sets_the_check() {
        let text =
            "name = \"fast\"\n[checks]\nmax_torque_saturation = 0.02\nmax_lag_ms=80\n[expect]\n";
        assert_eq!(line_of(text, "max_torque_saturation"), Some(3));
        assert_eq!(line_of(text, "max_lag_ms"), Some(4));
        assert_eq!(line_of(text, "[expect]"), Some(5));
        assert_eq!(line_of(text, "max_travel_limit"), None);
        assert_eq!(
            line_of("max_torque_saturation_x = 1", "max_torque_saturation"),
            None
        );
        assert_eq!(
            annotation(
                "scenarios/a,b.toml",
                Some(3),
                "lipbench fast",
                "50% off:\nnow"
            ),
            "::error file=scenarios/a%2Cb.toml,line=3,title=lipbench fast::50%25 off:%0Anow"
        );
    }
}
