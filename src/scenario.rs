//! Scenario files (`scenarios/*.toml`): what to run, how, and what must hold.
//!
//! ```toml
//! name = "S1"                         # required: a short name, also the output directory
//! description = "一个大西瓜, the paper's sentence S1"
//! text = "一个大西瓜"                  # required: Hanzi or pinyin
//! audio = "audio/s1.wav"              # optional; paths are relative to this file
//! timing = "audio/s1.json"            # optional: JSON or TextGrid syllable timing
//! capture = "captures/s1.csv"         # optional: a Live Link Face capture to compare against
//! model = "../models/head14.toml"     # optional: default the built-in head14
//! visemes = "../visemes"              # optional: default the built-in library
//! method = "D"                        # optional: A, B, C or D (default D with audio, else C)
//!
//! [config]                            # optional overrides of the pipeline configuration:
//! generation.ema.alpha = 0.5          #   [config.text], [config.timing], [config.generation],
//! simulation.step_hz = 1000           #   [config.simulation] — as in a --config file
//!
//! [checks]                            # thresholds for every actuator and cable
//! max_torque_saturation = 0.02        # fraction of the run, [0, 1]
//! max_speed_saturation = 0.05         # fraction of the run, [0, 1]
//! max_travel_limit = 0.0              # fraction of the run at a hard stop; 0 = no hits
//! max_command_clamp = 0.1             # fraction of frames whose command was clamped
//! max_cable_slack_ms = 50             # longest slack episode of any cable, ms
//! max_cable_over_tension = 0.0        # fraction of the run above a cable's maximum tension
//! max_tracking_rmse = 0.1             # RMS command − position, normalised command units
//! max_lag_ms = 80                     # position behind command at the cross-correlation peak
//! max_maj = 5.0                       # mean absolute jerk, 10³/s³ (see below), generated and
//!                                     #   achieved motion
//! [checks.actuators.jaw]              # per-actuator overrides of the actuator thresholds
//! max_torque_saturation = 0.2
//! [checks.capture]                    # against the capture (the scenario must have one)
//! min_pcc = 0.6                       # mean PCC of the 9 most active channels, achieved motion
//! max_rmse = 0.15                     # mean RMSE of the same channels, achieved motion
//! min_pcc_generated = 0.7             # the same for the generated motion
//! max_rmse_generated = 0.1
//!
//! [expect]                            # optional; default: every check passes
//! outcome = "fail"                    # "pass" or "fail"
//! checks = ["max_torque_saturation:jaw"]   # with "fail": the checks that must fail
//! ```
//!
//! **Checks and outcomes.** Every threshold becomes one check per subject (per actuator, per
//! cable, or once), identified as `KEY:SUBJECT` (`max_torque_saturation:jaw`) or `KEY` for
//! once-per-run checks (`min_pcc`). A scenario *meets its expectation* when, for `pass`, every
//! check passes, and for `fail`, every listed check fails — `KEY` alone matches any subject —
//! and every other check passes, so an expected failure cannot hide an unexpected one.
//!
//! **MAJ** is averaged over the nine most active channels of the reference: the capture when
//! there is one, else the generated trajectory (`lipcore::metrics`).
//!
//! Unknown keys, missing files and impossible thresholds (a fraction outside [0, 1], a negative
//! time, a PCC outside [−1, 1], capture checks without a capture, an expected failure that is
//! not a check of the scenario) are errors naming the file and the key.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use lipcore::generate::Method;
use serde::{Deserialize, Serialize};
use sim::report::Limit;

use crate::config::PipelineConfig;

/// Thresholds that apply to each actuator (all optional).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorChecks {
    /// Largest fraction of the run with the torque demand beyond the envelope.
    pub max_torque_saturation: Option<f64>,
    /// Largest fraction of the run at or beyond the speed-saturation threshold.
    pub max_speed_saturation: Option<f64>,
    /// Largest fraction of the run against a hard stop (0: no hits allowed).
    pub max_travel_limit: Option<f64>,
    /// Largest fraction of frames whose retargeted command was clamped to [0, 1].
    pub max_command_clamp: Option<f64>,
    /// Largest RMS tracking error, normalised command units.
    pub max_tracking_rmse: Option<f64>,
    /// Largest lag of position behind command, ms.
    pub max_lag_ms: Option<f64>,
}

impl ActuatorChecks {
    /// `self`, with each threshold `other` sets replacing it.
    fn overridden_by(&self, other: &ActuatorChecks) -> ActuatorChecks {
        ActuatorChecks {
            max_torque_saturation: other.max_torque_saturation.or(self.max_torque_saturation),
            max_speed_saturation: other.max_speed_saturation.or(self.max_speed_saturation),
            max_travel_limit: other.max_travel_limit.or(self.max_travel_limit),
            max_command_clamp: other.max_command_clamp.or(self.max_command_clamp),
            max_tracking_rmse: other.max_tracking_rmse.or(self.max_tracking_rmse),
            max_lag_ms: other.max_lag_ms.or(self.max_lag_ms),
        }
    }

    /// `(key, threshold)` of every threshold set.
    pub fn thresholds(&self) -> Vec<(&'static str, f64)> {
        [
            ("max_torque_saturation", self.max_torque_saturation),
            ("max_speed_saturation", self.max_speed_saturation),
            ("max_travel_limit", self.max_travel_limit),
            ("max_command_clamp", self.max_command_clamp),
            ("max_tracking_rmse", self.max_tracking_rmse),
            ("max_lag_ms", self.max_lag_ms),
        ]
        .into_iter()
        .filter_map(|(k, v)| v.map(|v| (k, v)))
        .collect()
    }
}

/// Thresholds against a capture (all optional).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaptureChecks {
    /// Smallest mean PCC, achieved motion vs capture.
    pub min_pcc: Option<f64>,
    /// Largest mean RMSE, achieved motion vs capture.
    pub max_rmse: Option<f64>,
    /// Smallest mean PCC, generated motion vs capture.
    pub min_pcc_generated: Option<f64>,
    /// Largest mean RMSE, generated motion vs capture.
    pub max_rmse_generated: Option<f64>,
}

impl CaptureChecks {
    /// `(key, threshold)` of every threshold set.
    pub fn thresholds(&self) -> Vec<(&'static str, f64)> {
        [
            ("min_pcc", self.min_pcc),
            ("max_rmse", self.max_rmse),
            ("min_pcc_generated", self.min_pcc_generated),
            ("max_rmse_generated", self.max_rmse_generated),
        ]
        .into_iter()
        .filter_map(|(k, v)| v.map(|v| (k, v)))
        .collect()
    }
}

/// The `[checks]` table.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checks {
    /// Actuator thresholds for every actuator.
    #[serde(flatten)]
    pub all: ActuatorChecks,
    /// Longest slack episode of any cable, ms.
    pub max_cable_slack_ms: Option<f64>,
    /// Largest fraction of the run any cable spends above its maximum tension.
    pub max_cable_over_tension: Option<f64>,
    /// Largest mean absolute jerk of the generated and of the achieved motion, 10³/s³.
    pub max_maj: Option<f64>,
    /// Per-actuator overrides, by actuator name.
    #[serde(default)]
    pub actuators: BTreeMap<String, ActuatorChecks>,
    /// Against the capture.
    #[serde(default)]
    pub capture: CaptureChecks,
}

impl Checks {
    /// The thresholds in force for actuator `name`.
    pub fn for_actuator(&self, name: &str) -> ActuatorChecks {
        match self.actuators.get(name) {
            Some(specific) => self.all.overridden_by(specific),
            None => self.all,
        }
    }
}

/// What the scenario is expected to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// Every check passes.
    #[default]
    Pass,
    /// The listed checks fail, every other passes.
    Fail,
}

/// The `[expect]` table.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expect {
    /// Pass or fail.
    #[serde(default)]
    pub outcome: Outcome,
    /// With `fail`: the checks that must fail (`KEY` or `KEY:SUBJECT`).
    #[serde(default)]
    pub checks: Vec<String>,
}

/// A scenario file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: String,
    #[serde(default)]
    description: String,
    text: String,
    audio: Option<PathBuf>,
    timing: Option<PathBuf>,
    capture: Option<PathBuf>,
    model: Option<PathBuf>,
    visemes: Option<PathBuf>,
    method: Option<Method>,
    #[serde(default)]
    config: toml::Table,
    #[serde(default)]
    checks: Checks,
    #[serde(default)]
    expect: Expect,
}

/// A validated scenario: every path resolved against the file's directory and known to exist,
/// every threshold in range.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The file it was read from.
    pub path: PathBuf,
    /// Short name (the output directory's name).
    pub name: String,
    /// One line on what it is for.
    pub description: String,
    /// The text to speak.
    pub text: String,
    /// Audio (WAV).
    pub audio: Option<PathBuf>,
    /// Timing file.
    pub timing: Option<PathBuf>,
    /// Capture (Live Link Face CSV).
    pub capture: Option<PathBuf>,
    /// Robot model (`None`: the built-in default).
    pub model: Option<PathBuf>,
    /// Viseme library directory (`None`: the built-in one).
    pub visemes: Option<PathBuf>,
    /// Method, if the scenario fixes one.
    pub method: Option<Method>,
    /// The pipeline configuration with the scenario's overrides applied.
    pub config: PipelineConfig,
    /// Thresholds.
    pub checks: Checks,
    /// Expected outcome.
    pub expect: Expect,
}

/// Keys that hold a fraction in [0, 1].
const FRACTION_KEYS: [&str; 5] = [
    "max_torque_saturation",
    "max_speed_saturation",
    "max_travel_limit",
    "max_command_clamp",
    "max_cable_over_tension",
];

impl Scenario {
    /// Reads and validates a scenario file, applying its `[config]` on top of `base`.
    pub fn load(path: &Path, base: &PipelineConfig) -> anyhow::Result<Scenario> {
        let text = crate::io::read_text(path)?;
        Scenario::parse(path, &text, base)
    }

    /// Parses and validates scenario text read from `path`.
    pub fn parse(path: &Path, text: &str, base: &PipelineConfig) -> anyhow::Result<Scenario> {
        let shown = path.display().to_string();
        let file: ScenarioFile =
            toml::from_str(text).map_err(|e| anyhow::anyhow!("{shown}: {e}"))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let resolve = |key: &str, p: &Option<PathBuf>| -> anyhow::Result<Option<PathBuf>> {
            let Some(p) = p else { return Ok(None) };
            let full = dir.join(p);
            if !full.exists() {
                bail!(
                    "{shown}: `{key}` = \"{}\": {} does not exist",
                    p.display(),
                    full.display()
                );
            }
            Ok(Some(full))
        };
        let name = file.name.trim().to_string();
        if name.is_empty()
            || name.contains(['/', '\\'])
            || name == "."
            || name == ".."
            || name.chars().any(char::is_control)
        {
            bail!(
                "{shown}: `name` = {:?}: must be a non-empty name usable as a directory (no slashes)",
                file.name
            );
        }
        if file.text.trim().is_empty() {
            bail!("{shown}: `text` is empty");
        }
        let config = base
            .overlay(&format!("{shown}: [config]"), &file.config)
            .context("invalid [config] table")?;
        let scenario = Scenario {
            path: path.to_path_buf(),
            name,
            description: file.description,
            text: file.text,
            audio: resolve("audio", &file.audio)?,
            timing: resolve("timing", &file.timing)?,
            capture: resolve("capture", &file.capture)?,
            model: resolve("model", &file.model)?,
            visemes: resolve("visemes", &file.visemes)?,
            method: file.method,
            config,
            checks: file.checks,
            expect: file.expect,
        };
        scenario.validate_thresholds()?;
        Ok(scenario)
    }

    fn validate_thresholds(&self) -> anyhow::Result<()> {
        let shown = self.path.display();
        let check_value = |table: &str, key: &str, value: f64| -> anyhow::Result<()> {
            let ok = if !value.is_finite() {
                false
            } else if FRACTION_KEYS.contains(&key) {
                (0.0..=1.0).contains(&value)
            } else if key.contains("pcc") {
                (-1.0..=1.0).contains(&value)
            } else {
                value >= 0.0
            };
            if ok {
                return Ok(());
            }
            let range = if FRACTION_KEYS.contains(&key) {
                "a fraction in [0, 1]"
            } else if key.contains("pcc") {
                "a correlation in [−1, 1]"
            } else {
                "a finite number ≥ 0"
            };
            bail!("{shown}: `{table}{key}` = {value}: must be {range}")
        };
        let c = &self.checks;
        for (key, value) in c.all.thresholds() {
            check_value("checks.", key, value)?;
        }
        for (key, value) in [
            ("max_cable_slack_ms", c.max_cable_slack_ms),
            ("max_cable_over_tension", c.max_cable_over_tension),
            ("max_maj", c.max_maj),
        ] {
            if let Some(value) = value {
                check_value("checks.", key, value)?;
            }
        }
        for (actuator, checks) in &c.actuators {
            for (key, value) in checks.thresholds() {
                check_value(&format!("checks.actuators.{actuator}."), key, value)?;
            }
        }
        let capture_checks = c.capture.thresholds();
        for &(key, value) in &capture_checks {
            check_value("checks.capture.", key, value)?;
        }
        if !capture_checks.is_empty() && self.capture.is_none() {
            bail!(
                "{shown}: `checks.capture.{}` needs a capture: set `capture = \"…csv\"`",
                capture_checks.first().map_or("", |(k, _)| *k)
            );
        }
        match (self.expect.outcome, self.expect.checks.is_empty()) {
            (Outcome::Fail, true) => bail!(
                "{shown}: `expect.outcome` = \"fail\" needs `expect.checks`: the checks that must \
                 fail, e.g. [\"max_torque_saturation:jaw\"]"
            ),
            (Outcome::Pass, false) => bail!(
                "{shown}: `expect.checks` lists checks that must fail, but `expect.outcome` is \
                 \"pass\""
            ),
            _ => {}
        }
        let keys = self.check_keys();
        for expected in &self.expect.checks {
            let key = expected.split(':').next().unwrap_or_default();
            if !keys.contains(&key) {
                bail!(
                    "{shown}: `expect.checks`: `{expected}` is not a check of this scenario \
                     (its checks: {})",
                    if keys.is_empty() {
                        "none".to_string()
                    } else {
                        keys.join(", ")
                    }
                );
            }
        }
        Ok(())
    }

    /// The keys of every check this scenario runs.
    pub fn check_keys(&self) -> Vec<&'static str> {
        let c = &self.checks;
        let mut keys: Vec<&'static str> = c.all.thresholds().into_iter().map(|(k, _)| k).collect();
        for checks in c.actuators.values() {
            keys.extend(checks.thresholds().into_iter().map(|(k, _)| k));
        }
        for (key, value) in [
            ("max_cable_slack_ms", c.max_cable_slack_ms),
            ("max_cable_over_tension", c.max_cable_over_tension),
            ("max_maj", c.max_maj),
        ] {
            if value.is_some() {
                keys.push(key);
            }
        }
        keys.extend(c.capture.thresholds().into_iter().map(|(k, _)| k));
        keys.sort_unstable();
        keys.dedup();
        keys
    }

    /// Checks the names the scenario uses against the model's: every actuator under
    /// `[checks.actuators]`, and the subject of every `KEY:SUBJECT` under `expect.checks`
    /// (an actuator for actuator checks, a cable for cable checks, `generated` or `achieved`
    /// for `max_maj`).
    pub fn validate_subjects(&self, actuators: &[String], cables: &[String]) -> anyhow::Result<()> {
        let shown = self.path.display();
        for name in self.checks.actuators.keys() {
            if !actuators.iter().any(|n| n == name) {
                bail!(
                    "{shown}: `checks.actuators.{name}`: the model has no actuator `{name}` (it \
                     has: {})",
                    actuators.join(", ")
                );
            }
        }
        let motions = ["generated".to_string(), "achieved".to_string()];
        for expected in &self.expect.checks {
            let Some((key, subject)) = expected.split_once(':') else {
                continue;
            };
            let (what, names): (&str, &[String]) = if key.starts_with("max_cable") {
                ("cable", cables)
            } else if key == "max_maj" {
                ("motion", &motions)
            } else if key.contains("pcc") || key.contains("rmse_generated") || key == "max_rmse" {
                ("", &[])
            } else {
                ("actuator", actuators)
            };
            if what.is_empty() {
                bail!(
                    "{shown}: `expect.checks`: `{expected}`: `{key}` is checked once per run, \
                       without a subject; write `{key}`"
                );
            }
            if !names.iter().any(|n| n == subject) {
                bail!(
                    "{shown}: `expect.checks`: `{expected}`: no {what} `{subject}` (there are: {})",
                    names.join(", ")
                );
            }
        }
        Ok(())
    }
}

/// The result of one check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckResult {
    /// `KEY` or `KEY:SUBJECT`.
    pub id: String,
    /// The key (`max_torque_saturation`).
    pub key: String,
    /// Actuator or cable name, if the check is per subject.
    pub subject: Option<String>,
    /// The measured value (`null` where it is undefined, e.g. a PCC of a constant channel:
    /// such a check fails).
    pub value: Option<f64>,
    /// The threshold.
    pub threshold: f64,
    /// Whether the value is within the threshold.
    pub passed: bool,
}

impl CheckResult {
    /// Evaluates `value` against `threshold`: `min_*` keys need `value ≥ threshold`, the others
    /// `value ≤ threshold`. An undefined value fails.
    pub fn new(key: &str, subject: Option<&str>, value: Option<f64>, threshold: f64) -> Self {
        let passed = match value {
            Some(v) if key.starts_with("min_") => v >= threshold,
            Some(v) => v <= threshold,
            None => false,
        };
        CheckResult {
            id: match subject {
                Some(s) => format!("{key}:{s}"),
                None => key.to_string(),
            },
            key: key.to_string(),
            subject: subject.map(str::to_string),
            value,
            threshold,
            passed,
        }
    }
}

/// Evaluates every check of `scenario` on a run's results, in a fixed order: per actuator (model
/// order) its actuator checks, per cable its cable checks, then MAJ, then the capture checks.
/// A lag check is skipped for an actuator whose command never moves (its lag is undefined).
pub fn evaluate(scenario: &Scenario, result: &crate::job::JobResult) -> Vec<CheckResult> {
    let mut out = Vec::new();
    let c = &scenario.checks;
    if let Some(run) = &result.sim {
        for a in &run.report.actuators {
            let checks = c.for_actuator(&a.name);
            for (key, threshold) in checks.thresholds() {
                let value = match key {
                    "max_torque_saturation" => Some(a.fractions[Limit::Torque]),
                    "max_speed_saturation" => Some(a.fractions[Limit::Speed]),
                    "max_travel_limit" => Some(a.fractions[Limit::Travel]),
                    "max_command_clamp" => Some(a.fractions[Limit::CommandClamp]),
                    "max_tracking_rmse" => Some(a.tracking.rms_error_normalised),
                    "max_lag_ms" => match a.tracking.lag_ms {
                        Some(lag) => Some(lag),
                        None => continue,
                    },
                    _ => None,
                };
                out.push(CheckResult::new(key, Some(&a.name), value, threshold));
            }
        }
        for cable in &run.report.cables {
            if let Some(threshold) = c.max_cable_slack_ms {
                let longest_ms =
                    cable.longest[Limit::CableSlack].map_or(0.0, |e| e.duration_s * 1000.0);
                out.push(CheckResult::new(
                    "max_cable_slack_ms",
                    Some(&cable.name),
                    Some(longest_ms),
                    threshold,
                ));
            }
            if let Some(threshold) = c.max_cable_over_tension {
                out.push(CheckResult::new(
                    "max_cable_over_tension",
                    Some(&cable.name),
                    Some(cable.fractions[Limit::CableOverTension]),
                    threshold,
                ));
            }
        }
    }
    let m = &result.metrics;
    if let Some(threshold) = c.max_maj {
        out.push(CheckResult::new(
            "max_maj",
            Some("generated"),
            Some(m.generated_maj_1e3_per_s3),
            threshold,
        ));
        if let Some(achieved) = m.achieved_maj_1e3_per_s3 {
            out.push(CheckResult::new(
                "max_maj",
                Some("achieved"),
                Some(achieved),
                threshold,
            ));
        }
    }
    let achieved = m.achieved_vs_capture.as_ref();
    let generated = m.generated_vs_capture.as_ref();
    for (key, threshold) in c.capture.thresholds() {
        let value = match key {
            "min_pcc" => achieved.and_then(|x| x.active.mean_pcc),
            "max_rmse" => achieved.map(|x| x.active.mean_rmse),
            "min_pcc_generated" => generated.and_then(|x| x.active.mean_pcc),
            "max_rmse_generated" => generated.map(|x| x.active.mean_rmse),
            _ => None,
        };
        out.push(CheckResult::new(key, None, value, threshold));
    }
    out
}

/// Whether a scenario's check results meet its expectation, and if not, why.
pub fn judge(expect: &Expect, results: &[CheckResult]) -> Result<(), String> {
    let matches = |pattern: &str, r: &CheckResult| pattern == r.id || pattern == r.key;
    let mut problems = Vec::new();
    for r in results.iter().filter(|r| !r.passed) {
        let expected = expect.outcome == Outcome::Fail
            && expect.checks.iter().any(|pattern| matches(pattern, r));
        if !expected {
            problems.push(format!(
                "{} failed: {} against {}",
                r.id,
                r.value
                    .map_or("undefined".to_string(), |v| format!("{v:.4}")),
                r.threshold
            ));
        }
    }
    if expect.outcome == Outcome::Fail {
        for pattern in &expect.checks {
            if !results.iter().any(|r| !r.passed && matches(pattern, r)) {
                problems.push(format!("{pattern} was expected to fail but passed"));
            }
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(problems.join("; "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> anyhow::Result<Scenario> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
        Scenario::parse(&dir.join("test.toml"), text, &PipelineConfig::default())
    }

    fn check_err(text: &str, expected: &str) {
        match parse(text) {
            Ok(_) => panic!("expected an error containing {expected:?}"),
            Err(e) => {
                let msg = format!("{e:#}");
                assert!(msg.contains(expected), "{msg:?} lacks {expected:?}");
                assert!(msg.contains("test.toml"), "{msg:?} does not name the file");
            }
        }
    }

    const MINIMAL: &str = "name = \"x\"\ntext = \"你好\"\n";

    #[test]
    fn a_minimal_scenario_loads_with_defaults() {
        let s = parse(MINIMAL).unwrap();
        assert_eq!(s.name, "x");
        assert_eq!(s.config, PipelineConfig::default());
        assert_eq!(s.expect.outcome, Outcome::Pass);
        assert!(s.check_keys().is_empty());
    }

    #[test]
    fn bad_scenarios_are_errors_naming_file_and_key() {
        check_err(&format!("{MINIMAL}colour = 1\n"), "colour");
        check_err("text = \"你好\"\n", "name");
        check_err(&format!("{MINIMAL}audio = \"nope.wav\"\n"), "`audio`");
        check_err(
            &format!("{MINIMAL}[checks]\nmax_torque_saturation = 1.5\n"),
            "`checks.max_torque_saturation` = 1.5",
        );
        check_err(
            &format!("{MINIMAL}[checks]\nmax_lag_ms = -1\n"),
            "`checks.max_lag_ms`",
        );
        check_err(
            &format!("{MINIMAL}[checks.actuators.jaw]\nmax_speed_saturation = 2\n"),
            "`checks.actuators.jaw.max_speed_saturation`",
        );
        check_err(
            &format!("{MINIMAL}[checks.capture]\nmin_pcc = 0.5\n"),
            "needs a capture",
        );
        check_err(&format!("{MINIMAL}[checks]\nmax_pcc = 0.5\n"), "max_pcc");
        check_err(
            &format!("{MINIMAL}[expect]\noutcome = \"fail\"\n"),
            "expect.checks",
        );
        check_err(
            &format!(
                "{MINIMAL}[checks]\nmax_lag_ms = 50\n[expect]\noutcome = \"fail\"\nchecks = [\"max_travel_limit\"]\n"
            ),
            "not a check of this scenario",
        );
        check_err(
            &format!("{MINIMAL}[config.generation]\nwhatever = 1\n"),
            "whatever",
        );
        check_err("name = \"a/b\"\ntext = \"你好\"\n", "`name`");
        check_err("name = \"x\"\ntext = \"  \"\n", "`text` is empty");
    }

    #[test]
    fn per_actuator_thresholds_override_the_common_ones() {
        let s = parse(&format!(
            "{MINIMAL}[checks]\nmax_torque_saturation = 0.01\nmax_lag_ms = 50\n\
             [checks.actuators.jaw]\nmax_torque_saturation = 0.3\n"
        ))
        .unwrap();
        let jaw = s.checks.for_actuator("jaw");
        assert_eq!(jaw.max_torque_saturation, Some(0.3));
        assert_eq!(jaw.max_lag_ms, Some(50.0));
        assert_eq!(
            s.checks.for_actuator("lip").max_torque_saturation,
            Some(0.01)
        );
        let (actuators, cables) = (vec!["jaw".to_string()], vec!["c1".to_string()]);
        assert!(s.validate_subjects(&actuators, &cables).is_ok());
        assert!(
            s.validate_subjects(&["mouth".to_string()], &cables)
                .is_err()
        );
    }

    #[test]
    fn judging_expected_outcomes() {
        let pass = CheckResult::new("max_lag_ms", Some("jaw"), Some(10.0), 50.0);
        let fail = CheckResult::new("max_torque_saturation", Some("jaw"), Some(0.2), 0.05);
        let other_fail = CheckResult::new("max_torque_saturation", Some("lip"), Some(0.2), 0.05);
        assert!(pass.passed && !fail.passed);
        let expect_pass = Expect::default();
        assert!(judge(&expect_pass, std::slice::from_ref(&pass)).is_ok());
        assert!(judge(&expect_pass, &[pass.clone(), fail.clone()]).is_err());
        let expect_fail = Expect {
            outcome: Outcome::Fail,
            checks: vec!["max_torque_saturation:jaw".into()],
        };
        assert!(judge(&expect_fail, &[pass.clone(), fail.clone()]).is_ok());
        // The expected failure did not happen.
        assert!(judge(&expect_fail, std::slice::from_ref(&pass)).is_err());
        // An unexpected failure beside the expected one.
        let err = judge(&expect_fail, &[fail.clone(), other_fail.clone()]).unwrap_err();
        assert!(err.contains("max_torque_saturation:lip"), "{err}");
        // A bare key matches any subject.
        let expect_any = Expect {
            outcome: Outcome::Fail,
            checks: vec!["max_torque_saturation".into()],
        };
        assert!(judge(&expect_any, &[fail, other_fail]).is_ok());
        // min_* checks and undefined values.
        assert!(CheckResult::new("min_pcc", None, Some(0.7), 0.6).passed);
        assert!(!CheckResult::new("min_pcc", None, Some(0.5), 0.6).passed);
        assert!(!CheckResult::new("min_pcc", None, None, 0.6).passed);
    }
}
