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

use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use lipcore::generate::Method;
use serde::Deserialize;

use crate::check::{CheckKind, CheckPattern, Checks, Expect, MOTIONS, Outcome, Subject};
use crate::config::PipelineConfig;

/// The `[expect]` table as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ExpectFile {
    #[serde(default)]
    outcome: Outcome,
    #[serde(default)]
    checks: Vec<String>,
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
    expect: ExpectFile,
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
            expect: Expect {
                outcome: file.expect.outcome,
                checks: Vec::new(),
            },
        };
        scenario.validate_thresholds()?;
        let expect = scenario.expectation(file.expect)?;
        Ok(Scenario { expect, ..scenario })
    }

    /// Every file the scenario reads, itself first: what its outputs must never replace.
    pub fn inputs(&self) -> Vec<&Path> {
        std::iter::once(self.path.as_path())
            .chain(
                [&self.audio, &self.timing, &self.capture, &self.model]
                    .into_iter()
                    .flatten()
                    .map(PathBuf::as_path),
            )
            .collect()
    }

    fn validate_thresholds(&self) -> anyhow::Result<()> {
        let shown = self.path.display();
        for (table, kind, value) in self.checks.entries() {
            if !kind.range().contains(value) {
                bail!(
                    "{shown}: `{table}{kind}` = {value}: must be {}",
                    kind.range().describe()
                );
            }
        }
        if let Some(kind) = self.checks.capture.keys().next()
            && self.capture.is_none()
        {
            bail!(
                "{shown}: `checks.capture.{}` needs a capture: set `capture = \"…csv\"`",
                CheckKind::Capture(*kind)
            );
        }
        Ok(())
    }

    /// The `[expect]` table, each named check parsed and known to be a check of this scenario.
    fn expectation(&self, file: ExpectFile) -> anyhow::Result<Expect> {
        let shown = self.path.display();
        match (file.outcome, file.checks.is_empty()) {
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
        let kinds = self.checks.kinds();
        let checks = file
            .checks
            .iter()
            .map(|text| match CheckPattern::parse(text) {
                Ok(p) if kinds.contains(&p.kind) => Ok(p),
                _ => bail!(
                    "{shown}: `expect.checks`: `{text}` is not a check of this scenario (its \
                     checks: {})",
                    if kinds.is_empty() {
                        "none".to_string()
                    } else {
                        kinds.iter().map(|k| k.key()).collect::<Vec<_>>().join(", ")
                    }
                ),
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(Expect {
            outcome: file.outcome,
            checks,
        })
    }

    /// Checks the names the scenario uses against the model's: every actuator under
    /// `[checks.actuators]`, and the subject of every `KEY:SUBJECT` under `expect.checks`
    /// (an actuator for actuator checks, a cable for cable checks, `generated` or `achieved`
    /// for `max_maj`).
    pub fn validate_subjects(&self, actuators: &[String], cables: &[String]) -> anyhow::Result<()> {
        let shown = self.path.display();
        for name in self.checks.per_actuator.keys() {
            if !actuators.iter().any(|n| n == name) {
                bail!(
                    "{shown}: `checks.actuators.{name}`: the model has no actuator `{name}` (it \
                     has: {})",
                    actuators.join(", ")
                );
            }
        }
        let motions = MOTIONS.map(str::to_string);
        for pattern in &self.expect.checks {
            let Some(subject) = &pattern.subject else {
                continue; // a bare key matches every subject
            };
            let key = pattern.kind.key();
            let names: &[String] = match pattern.kind.subject() {
                Subject::Actuator => actuators,
                Subject::Cable => cables,
                Subject::Motion => &motions,
                Subject::Capture => bail!(
                    "{shown}: `expect.checks`: `{pattern}`: `{key}` is checked once per run, \
                     without a subject; write `{key}`"
                ),
            };
            if !names.iter().any(|n| n == subject) {
                bail!(
                    "{shown}: `expect.checks`: `{pattern}`: no {} `{subject}` (there are: {})",
                    pattern.kind.subject().noun(),
                    names.join(", ")
                );
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::ActuatorCheck;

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
        assert!(s.checks.kinds().is_empty());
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
        assert_eq!(
            jaw.get(&ActuatorCheck::Fraction(sim::report::Limit::Torque)),
            Some(&0.3)
        );
        assert_eq!(jaw.get(&ActuatorCheck::LagMs), Some(&50.0));
        assert_eq!(
            s.checks
                .for_actuator("lip")
                .get(&ActuatorCheck::Fraction(sim::report::Limit::Torque)),
            Some(&0.01)
        );
        let (actuators, cables) = (vec!["jaw".to_string()], vec!["c1".to_string()]);
        assert!(s.validate_subjects(&actuators, &cables).is_ok());
        assert!(
            s.validate_subjects(&["mouth".to_string()], &cables)
                .is_err()
        );
    }
}
