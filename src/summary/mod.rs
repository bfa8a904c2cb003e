//! A suite's summary: one record per run (scenario × method) with every check's value,
//! threshold and outcome. Written as `summary.json` (for programs and `lipbench merge`; layout
//! in `scenarios/README.md`), `summary.md`, the JUnit XML ([`junit`]) and, for `--ablation`,
//! the ablation table. A shard's summary carries the whole suite's scenario list and which
//! shard it is, so [`merge`] can put shards back together into exactly the summary one
//! unsharded run writes, and refuse overlapping or missing shards by name.

pub mod junit;
mod merge;
mod tables;

use serde::{Deserialize, Serialize};

use crate::check::{CheckPattern, CheckResult, Expect, Outcome, SkippedCheck, Verdict};
use crate::suite::Shard;

pub use merge::{MergeError, merge};
pub use tables::{ablation_table, summary_table};

/// The files a suite writes into its output directory ([`ablation_table`]'s only with
/// `--ablation`); a merge also writes `junit.xml` there by default.
pub const FILES: [&str; 4] = ["summary.json", "summary.md", "ablation.md", "ablation.json"];

/// Version of the `summary.json` layout; it changes whenever a field changes meaning or goes.
pub const SUMMARY_VERSION: u32 = 2;

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// [`SUMMARY_VERSION`].
    pub version: u32,
    /// The suite and which part of it these runs are.
    pub suite: SuiteInfo,
    /// Every run, in suite order (scenario order, then method order with `--ablation`).
    pub runs: Vec<RunSummary>,
}

/// The suite a summary belongs to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SuiteInfo {
    /// Every scenario file of the whole suite, before sharding, in suite order (sorted), as
    /// named on the command line or found in its directories.
    pub scenarios: Vec<String>,
    /// Which shard of the suite the runs are (`K/N`); `1/1` for the whole suite, merged shards
    /// included.
    pub shard: String,
    /// Whether every method was run on each scenario (`--ablation`).
    pub ablation: bool,
    /// The method that overrode every scenario's (`--method`), if any.
    pub method: Option<String>,
    /// For a merged summary, the summaries merged, in shard order (empty otherwise).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub merged_from: Vec<String>,
}

impl SuiteInfo {
    /// The shard, parsed.
    pub fn shard(&self) -> Result<Shard, String> {
        self.shard.parse()
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Status {
    /// It ran and met the scenario's expectation.
    #[serde(rename = "as expected")]
    AsExpected,
    /// It ran and did not.
    #[serde(rename = "UNEXPECTED")]
    Unexpected,
    /// It could not run (bad input).
    #[serde(rename = "ERROR")]
    Error,
}

impl Status {
    /// The word in the summaries: `as expected`, `UNEXPECTED`, `ERROR`.
    pub const fn label(self) -> &'static str {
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

/// What became of one check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CheckOutcome {
    /// Within its threshold.
    Pass,
    /// Past its threshold, and the scenario did not expect it to be.
    Fail,
    /// Past its threshold, as the scenario's `[expect]` says it must be.
    ExpectedFail,
    /// Does not apply to this run (see the record's `reason`).
    Skipped,
}

/// One check of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckRecord {
    /// `KEY:SUBJECT` (`max_torque_saturation:jaw`) or `KEY`.
    pub id: String,
    /// The check's key.
    pub key: String,
    /// The value (`null`: undefined, or skipped).
    pub value: Option<f64>,
    /// `≤` or `≥` and the threshold, as the scenario sets it (`null` for a skipped check).
    pub direction: Option<String>,
    /// The threshold (`null` for a skipped check).
    pub threshold: Option<f64>,
    /// What became of it.
    pub outcome: CheckOutcome,
    /// Why it was skipped.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// One expected failure of a scenario (`[expect] checks`) and whether it happened.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExpectationRecord {
    /// The pattern, `KEY` or `KEY:SUBJECT`.
    pub pattern: String,
    /// Whether a check it names failed, as it must.
    pub met: bool,
}

/// One run of one scenario with one method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// The scenario's name.
    pub scenario: String,
    /// The scenario file, as in [`SuiteInfo::scenarios`].
    pub file: String,
    /// The scenario's position in [`SuiteInfo::scenarios`].
    pub suite_index: usize,
    /// Method A–D.
    pub method: String,
    /// Whether this run's outcome is judged (with `--ablation`, only the scenario's own
    /// method's run is).
    pub judged: bool,
    /// How it ended.
    pub status: Status,
    /// Why it did not meet its expectation, or why it could not run.
    pub problems: Vec<String>,
    /// It could not run because writing its outputs failed (not because of its input).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub io_failure: bool,
    /// Every check (evaluated and skipped), in evaluation order.
    pub checks: Vec<CheckRecord>,
    /// The scenario's expected failures.
    pub expectations: Vec<ExpectationRecord>,
    /// Syllables spoken.
    pub syllables: usize,
    /// Utterance length, s.
    pub duration_s: f64,
    /// The actuator with the largest fraction of time at its torque or speed limit.
    pub worst_saturation: Option<(String, f64)>,
    /// Mean PCC over the 9 most active channels against the capture (achieved motion, else
    /// generated).
    pub pcc_vs_capture: Option<f64>,
    /// Mean RMSE of the same.
    pub rmse_vs_capture: Option<f64>,
    /// Mean absolute jerk of the generated motion, 10³/s³.
    pub generated_maj_1e3: Option<f64>,
    /// Mean absolute jerk of the achieved motion, 10³/s³.
    pub achieved_maj_1e3: Option<f64>,
    /// Mean PCC of achieved motion (the virtual face capture of the twin) against generated
    /// motion.
    pub tracking_pcc: Option<f64>,
    /// The run's `report.md`.
    pub report: String,
    /// Wall time of the run, s.
    pub wall_s: f64,
    /// Of which writing the recordings, s.
    pub recordings_s: f64,
}

impl RunSummary {
    /// The record of a run that could not be carried out.
    pub fn error(scenario: &str, file: &str, suite_index: usize, method: String) -> RunSummary {
        RunSummary {
            scenario: scenario.to_string(),
            file: file.to_string(),
            suite_index,
            method,
            judged: true,
            status: Status::Error,
            problems: Vec::new(),
            io_failure: false,
            checks: Vec::new(),
            expectations: Vec::new(),
            syllables: 0,
            duration_s: 0.0,
            worst_saturation: None,
            pcc_vs_capture: None,
            rmse_vs_capture: None,
            generated_maj_1e3: None,
            achieved_maj_1e3: None,
            tracking_pcc: None,
            report: String::new(),
            wall_s: 0.0,
            recordings_s: 0.0,
        }
    }

    /// The suite name of this run: the scenario's, with the method when it is one of several
    /// (`fast/A`).
    pub fn title(&self, ablation: bool) -> String {
        if ablation {
            format!("{}/{}", self.scenario, self.method)
        } else {
            self.scenario.clone()
        }
    }
}

/// Every check of a run as records: the evaluated ones with their outcome under `expect`,
/// then the skipped ones; and each expected failure with whether it happened.
pub fn check_records(
    expect: &Expect,
    verdict: &Verdict,
    results: &[CheckResult],
    skipped: &[SkippedCheck],
) -> (Vec<CheckRecord>, Vec<ExpectationRecord>) {
    let expected = |r: &CheckResult| {
        expect.outcome == Outcome::Fail && expect.checks.iter().any(|p| p.matches(r))
    };
    let mut checks: Vec<CheckRecord> = results
        .iter()
        .map(|r| CheckRecord {
            id: r.id.clone(),
            key: r.kind.key().to_string(),
            value: r.value,
            direction: Some(r.kind.direction().symbol().to_string()),
            threshold: Some(r.threshold),
            outcome: match (r.passed, expected(r)) {
                (true, _) => CheckOutcome::Pass,
                (false, true) => CheckOutcome::ExpectedFail,
                (false, false) => CheckOutcome::Fail,
            },
            reason: None,
        })
        .collect();
    checks.extend(skipped.iter().map(|s| CheckRecord {
        id: s.id.clone(),
        key: s.kind.key().to_string(),
        value: None,
        direction: None,
        threshold: None,
        outcome: CheckOutcome::Skipped,
        reason: Some(s.reason.to_string()),
    }));
    let unmet: Vec<&CheckPattern> = verdict
        .problems
        .iter()
        .filter_map(|p| match p {
            crate::check::Problem::DidNotFail(pattern) => Some(pattern),
            crate::check::Problem::Failed { .. } => None,
        })
        .collect();
    let expectations = match expect.outcome {
        Outcome::Pass => Vec::new(),
        Outcome::Fail => (expect.checks.iter())
            .map(|p| ExpectationRecord {
                pattern: p.to_string(),
                met: !unmet.contains(&p),
            })
            .collect(),
    };
    (checks, expectations)
}

/// The exit status of a suite: 3 when a run could not write its outputs, 2 when a run could
/// not be carried out for its input, 1 when a judged run missed its expectation, else 0; with
/// the message to print.
pub fn exit_status(runs: &[RunSummary]) -> (u8, Option<String>) {
    let errors: Vec<&RunSummary> = runs.iter().filter(|s| s.status == Status::Error).collect();
    let io_failures = errors.iter().filter(|s| s.io_failure).count();
    let unexpected = (runs.iter())
        .filter(|s| s.judged && s.status == Status::Unexpected)
        .count();
    if io_failures > 0 {
        let input = errors.len() - io_failures;
        let also = if input > 0 {
            format!(", {input} more for bad input")
        } else {
            String::new()
        };
        (
            crate::io::EXIT_IO,
            Some(format!(
                "error: {io_failures} run(s) could not write their outputs{also} (see above)"
            )),
        )
    } else if !errors.is_empty() {
        (
            crate::io::EXIT_INPUT,
            Some(format!(
                "error: {} run(s) could not be carried out (bad input; see above)",
                errors.len()
            )),
        )
    } else if unexpected > 0 {
        (
            1,
            Some(format!(
                "{unexpected} scenario(s) did not meet their expected outcome"
            )),
        )
    } else {
        (0, None)
    }
}

/// The first line of `text`, at most 300 characters (for one-line messages).
pub fn one_line(text: &str) -> String {
    let line = text.lines().next().unwrap_or_default();
    if line.chars().count() > 300 {
        line.chars().take(299).chain(['…']).collect()
    } else {
        line.to_string()
    }
}
