//! A scenario's checks as data: every [`CheckKind`] carries its key, its direction, its valid
//! range, what it applies to and how its value is read off a run; thresholds, results,
//! expectations and the verdict are typed and rendered to strings only where a person or a
//! program reads them (`report.json`, `report.md`, the terminal).
//!
//! **Where to add a check:** a variant of [`ActuatorCheck`], [`CableCheck`] or [`CaptureCheck`]
//! (or of [`CheckKind`] for a new subject), its row in each `match` below (the compiler lists
//! them: its key, range, direction and how its value is read), and a line in
//! `scenarios/README.md`.

use std::collections::BTreeMap;
use std::fmt;

use serde::{Deserialize, Serialize};

use sim::report::{ActuatorReport, CableReport, Limit, Subject as LimitSubject};

use crate::results::{JobResult, RunMetrics};

/// A check made for every actuator (and overridable per actuator).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ActuatorCheck {
    /// Largest fraction of the run with an actuator limit flag set (one check per flag of
    /// `sim::report::Limit` for actuators: torque, speed, travel, command clamp).
    Fraction(Limit),
    /// Largest RMS tracking error, normalised command units.
    TrackingRmse,
    /// Largest lag of position behind command, ms (skipped where the command never moves).
    LagMs,
}

/// A check made for every cable (two per cable limit flag).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum CableCheck {
    /// Longest episode of a cable flag, ms.
    LongestMs(Limit),
    /// Largest fraction of the run with a cable flag set.
    Fraction(Limit),
}

/// A check made once per run against the capture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum CaptureCheck {
    /// Smallest mean PCC, achieved motion vs capture.
    Pcc,
    /// Largest mean RMSE, achieved motion vs capture.
    Rmse,
    /// Smallest mean PCC, generated motion vs capture.
    PccGenerated,
    /// Largest mean RMSE, generated motion vs capture.
    RmseGenerated,
}

/// Every kind of check; the derived order is the evaluation order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum CheckKind {
    /// Per actuator.
    Actuator(ActuatorCheck),
    /// Per cable.
    Cable(CableCheck),
    /// Largest mean absolute jerk of the generated and of the achieved motion, 10³/s³.
    Maj,
    /// Once per run, against the capture.
    Capture(CaptureCheck),
}

/// Which side of its threshold a value must be on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// `value ≤ threshold`.
    AtMost,
    /// `value ≥ threshold`.
    AtLeast,
}

impl Direction {
    /// `≤` or `≥`.
    pub const fn symbol(self) -> &'static str {
        match self {
            Direction::AtMost => "≤",
            Direction::AtLeast => "≥",
        }
    }
}

/// The values a threshold may take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValidRange {
    /// A fraction in [0, 1].
    Fraction,
    /// A correlation in [−1, 1].
    Correlation,
    /// A finite number ≥ 0.
    NonNegative,
}

impl ValidRange {
    /// Whether `value` is in the range.
    pub fn contains(self, value: f64) -> bool {
        value.is_finite()
            && match self {
                ValidRange::Fraction => (0.0..=1.0).contains(&value),
                ValidRange::Correlation => (-1.0..=1.0).contains(&value),
                ValidRange::NonNegative => value >= 0.0,
            }
    }

    /// The range in words.
    pub const fn describe(self) -> &'static str {
        match self {
            ValidRange::Fraction => "a fraction in [0, 1]",
            ValidRange::Correlation => "a correlation in [−1, 1]",
            ValidRange::NonNegative => "a finite number ≥ 0",
        }
    }
}

/// What a check is evaluated for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Subject {
    /// Each actuator (and overridable per actuator under `[checks.actuators.NAME]`).
    Actuator,
    /// Each cable.
    Cable,
    /// The generated and the achieved motion.
    Motion,
    /// Once per run, against the capture (under `[checks.capture]`).
    Capture,
}

impl Subject {
    /// The word for one subject in messages (`actuator`, `cable`, `motion`).
    pub const fn noun(self) -> &'static str {
        match self {
            Subject::Actuator => "actuator",
            Subject::Cable => "cable",
            Subject::Motion => "motion",
            Subject::Capture => "run",
        }
    }
}

/// The two motions [`Subject::Motion`] checks are evaluated for.
pub const MOTIONS: [&str; 2] = ["generated", "achieved"];

impl ActuatorCheck {
    /// Every actuator check, in evaluation order: one per actuator flag, then tracking.
    pub fn all() -> impl Iterator<Item = ActuatorCheck> {
        Limit::of(LimitSubject::Actuator)
            .map(ActuatorCheck::Fraction)
            .chain([ActuatorCheck::TrackingRmse, ActuatorCheck::LagMs])
    }

    /// Its value for actuator `a`; `None` where it does not apply (the lag of a command that
    /// never moves is undefined, so that check is skipped).
    pub fn value(self, a: &ActuatorReport) -> Option<f64> {
        match self {
            ActuatorCheck::Fraction(limit) => Some(a.fractions[limit]),
            ActuatorCheck::TrackingRmse => Some(a.tracking.rms_error_normalised),
            ActuatorCheck::LagMs => a.tracking.lag_ms,
        }
    }
}

impl CableCheck {
    /// Every cable check, in evaluation order: per cable flag its longest episode, then per
    /// flag its fraction.
    pub fn all() -> impl Iterator<Item = CableCheck> {
        let flags = Limit::of(LimitSubject::Cable);
        (flags.clone().map(CableCheck::LongestMs)).chain(flags.map(CableCheck::Fraction))
    }

    /// Its value for cable `c`.
    pub fn value(self, c: &CableReport) -> f64 {
        match self {
            CableCheck::LongestMs(limit) => c.longest[limit].map_or(0.0, |e| e.duration_s * 1000.0),
            CableCheck::Fraction(limit) => c.fractions[limit],
        }
    }
}

impl CaptureCheck {
    /// Every capture check, in evaluation order.
    pub const ALL: [CaptureCheck; 4] = [
        CaptureCheck::Pcc,
        CaptureCheck::Rmse,
        CaptureCheck::PccGenerated,
        CaptureCheck::RmseGenerated,
    ];

    /// Its value for a run's metrics; `None` where it is undefined (such a check fails).
    pub fn value(self, m: &RunMetrics) -> Option<f64> {
        let achieved = m.achieved_vs_capture.as_ref();
        let generated = m.generated_vs_capture.as_ref();
        match self {
            CaptureCheck::Pcc => achieved.and_then(|x| x.active.mean_pcc),
            CaptureCheck::Rmse => achieved.map(|x| x.active.mean_rmse),
            CaptureCheck::PccGenerated => generated.and_then(|x| x.active.mean_pcc),
            CaptureCheck::RmseGenerated => generated.map(|x| x.active.mean_rmse),
        }
    }
}

impl CheckKind {
    /// Every kind, in evaluation order.
    pub fn all() -> Vec<CheckKind> {
        ActuatorCheck::all()
            .map(CheckKind::Actuator)
            .chain(CableCheck::all().map(CheckKind::Cable))
            .chain([CheckKind::Maj])
            .chain(CaptureCheck::ALL.map(CheckKind::Capture))
            .collect()
    }

    /// The key in scenario files and reports.
    pub const fn key(self) -> &'static str {
        match self {
            CheckKind::Actuator(c) => match c {
                ActuatorCheck::Fraction(limit) => match limit {
                    Limit::Torque => "max_torque_saturation",
                    Limit::Speed => "max_speed_saturation",
                    Limit::Travel => "max_travel_limit",
                    Limit::CommandClamp => "max_command_clamp",
                    // Not actuator flags (`all` never makes these).
                    Limit::CableSlack => "max_slack",
                    Limit::CableOverTension => "max_over_tension",
                },
                ActuatorCheck::TrackingRmse => "max_tracking_rmse",
                ActuatorCheck::LagMs => "max_lag_ms",
            },
            CheckKind::Cable(c) => match c {
                CableCheck::LongestMs(Limit::CableSlack) => "max_cable_slack_ms",
                CableCheck::LongestMs(Limit::CableOverTension) => "max_cable_over_tension_ms",
                CableCheck::Fraction(Limit::CableSlack) => "max_cable_slack",
                CableCheck::Fraction(Limit::CableOverTension) => "max_cable_over_tension",
                // Not cable flags (`all` never makes these).
                CableCheck::LongestMs(_) => "max_cable_actuator_flag_ms",
                CableCheck::Fraction(_) => "max_cable_actuator_flag",
            },
            CheckKind::Maj => "max_maj",
            CheckKind::Capture(c) => match c {
                CaptureCheck::Pcc => "min_pcc",
                CaptureCheck::Rmse => "max_rmse",
                CaptureCheck::PccGenerated => "min_pcc_generated",
                CaptureCheck::RmseGenerated => "max_rmse_generated",
            },
        }
    }

    /// The kind with key `key`.
    pub fn from_key(key: &str) -> Option<CheckKind> {
        CheckKind::all().into_iter().find(|k| k.key() == key)
    }

    /// Which side of the threshold passes.
    pub const fn direction(self) -> Direction {
        match self {
            CheckKind::Capture(CaptureCheck::Pcc | CaptureCheck::PccGenerated) => {
                Direction::AtLeast
            }
            _ => Direction::AtMost,
        }
    }

    /// The values its threshold may take.
    pub const fn range(self) -> ValidRange {
        match self {
            CheckKind::Actuator(ActuatorCheck::Fraction(_))
            | CheckKind::Cable(CableCheck::Fraction(_)) => ValidRange::Fraction,
            CheckKind::Capture(CaptureCheck::Pcc | CaptureCheck::PccGenerated) => {
                ValidRange::Correlation
            }
            CheckKind::Actuator(ActuatorCheck::TrackingRmse | ActuatorCheck::LagMs)
            | CheckKind::Cable(CableCheck::LongestMs(_))
            | CheckKind::Maj
            | CheckKind::Capture(CaptureCheck::Rmse | CaptureCheck::RmseGenerated) => {
                ValidRange::NonNegative
            }
        }
    }

    /// What it is evaluated for.
    pub const fn subject(self) -> Subject {
        match self {
            CheckKind::Actuator(_) => Subject::Actuator,
            CheckKind::Cable(_) => Subject::Cable,
            CheckKind::Maj => Subject::Motion,
            CheckKind::Capture(_) => Subject::Capture,
        }
    }

    /// Whether `value` passes `threshold`. An undefined value fails.
    pub fn passes(self, value: Option<f64>, threshold: f64) -> bool {
        match (value, self.direction()) {
            (Some(v), Direction::AtMost) => v <= threshold,
            (Some(v), Direction::AtLeast) => v >= threshold,
            (None, _) => false,
        }
    }
}

impl fmt::Display for CheckKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.key())
    }
}

impl Serialize for CheckKind {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.key())
    }
}

/// The `[checks]` table of a scenario: thresholds by kind, per subject.
///
/// ```toml
/// [checks]                      # for every actuator, every cable, both motions
/// max_torque_saturation = 0.02
/// max_cable_slack_ms = 50
/// [checks.actuators.jaw]        # actuator checks: overrides for one actuator
/// max_torque_saturation = 0.2
/// [checks.capture]              # against the capture
/// min_pcc = 0.6
/// ```
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Checks {
    /// Actuator thresholds for every actuator.
    pub actuator: BTreeMap<ActuatorCheck, f64>,
    /// Per-actuator overrides, by actuator name.
    pub per_actuator: BTreeMap<String, BTreeMap<ActuatorCheck, f64>>,
    /// Cable thresholds for every cable.
    pub cable: BTreeMap<CableCheck, f64>,
    /// The MAJ threshold, for the generated and the achieved motion.
    pub maj: Option<f64>,
    /// Thresholds against the capture.
    pub capture: BTreeMap<CaptureCheck, f64>,
}

impl Checks {
    /// The actuator thresholds in force for actuator `name`.
    pub fn for_actuator(&self, name: &str) -> BTreeMap<ActuatorCheck, f64> {
        let mut out = self.actuator.clone();
        if let Some(specific) = self.per_actuator.get(name) {
            out.extend(specific);
        }
        out
    }

    /// Every `(table, kind, threshold)` set, `table` as the scenario file names it
    /// (`checks.`, `checks.actuators.jaw.`, `checks.capture.`).
    pub fn entries(&self) -> Vec<(String, CheckKind, f64)> {
        let top = "checks.".to_string();
        let mut out: Vec<(String, CheckKind, f64)> = Vec::new();
        out.extend((self.actuator.iter()).map(|(c, v)| (top.clone(), CheckKind::Actuator(*c), *v)));
        for (actuator, thresholds) in &self.per_actuator {
            let table = format!("checks.actuators.{actuator}.");
            out.extend(
                (thresholds.iter()).map(|(c, v)| (table.clone(), CheckKind::Actuator(*c), *v)),
            );
        }
        out.extend((self.cable.iter()).map(|(c, v)| (top.clone(), CheckKind::Cable(*c), *v)));
        out.extend(self.maj.map(|v| (top.clone(), CheckKind::Maj, v)));
        out.extend(
            (self.capture.iter())
                .map(|(c, v)| ("checks.capture.".to_string(), CheckKind::Capture(*c), *v)),
        );
        out
    }

    /// The kinds of every check set, in evaluation order.
    pub fn kinds(&self) -> Vec<CheckKind> {
        let mut kinds: Vec<CheckKind> = self.entries().into_iter().map(|(_, k, _)| k).collect();
        kinds.sort_unstable();
        kinds.dedup();
        kinds
    }

    fn from_table(table: &toml::Table) -> Result<Checks, String> {
        let mut checks = Checks::default();
        for (key, value) in table {
            match key.as_str() {
                "actuators" => {
                    let actuators = value
                        .as_table()
                        .ok_or("`checks.actuators` must be a table of actuator tables")?;
                    for (actuator, value) in actuators {
                        let table = format!("checks.actuators.{actuator}");
                        let thresholds = value
                            .as_table()
                            .ok_or_else(|| format!("`{table}` must be a table"))?;
                        let mut own = BTreeMap::new();
                        for (kind, v) in
                            thresholds_of(&table, thresholds, |k| k.subject() == Subject::Actuator)?
                        {
                            if let CheckKind::Actuator(c) = kind {
                                own.insert(c, v);
                            }
                        }
                        checks.per_actuator.insert(actuator.clone(), own);
                    }
                }
                "capture" => {
                    let capture = value.as_table().ok_or("`checks.capture` must be a table")?;
                    for (kind, v) in thresholds_of("checks.capture", capture, |k| {
                        k.subject() == Subject::Capture
                    })? {
                        checks.set(kind, v);
                    }
                }
                _ => {
                    let one = toml::Table::from_iter([(key.clone(), value.clone())]);
                    for (kind, v) in
                        thresholds_of("checks", &one, |k| k.subject() != Subject::Capture)?
                    {
                        checks.set(kind, v);
                    }
                }
            }
        }
        Ok(checks)
    }

    fn set(&mut self, kind: CheckKind, threshold: f64) {
        match kind {
            CheckKind::Actuator(c) => {
                self.actuator.insert(c, threshold);
            }
            CheckKind::Cable(c) => {
                self.cable.insert(c, threshold);
            }
            CheckKind::Maj => self.maj = Some(threshold),
            CheckKind::Capture(c) => {
                self.capture.insert(c, threshold);
            }
        }
    }
}

/// The thresholds of `table` (named `name` in messages), each key a kind `allowed` admits.
fn thresholds_of(
    name: &str,
    table: &toml::Table,
    allowed: impl Fn(CheckKind) -> bool,
) -> Result<Vec<(CheckKind, f64)>, String> {
    let mut out = Vec::new();
    for (key, value) in table {
        let kind = CheckKind::from_key(key)
            .filter(|k| allowed(*k))
            .ok_or_else(|| {
                let known: Vec<&str> = CheckKind::all()
                    .into_iter()
                    .filter(|k| allowed(*k))
                    .map(CheckKind::key)
                    .collect();
                format!(
                    "unknown check `{key}` in [{name}]; expected one of {}",
                    known.join(", ")
                )
            })?;
        let threshold = match value {
            toml::Value::Float(v) => *v,
            toml::Value::Integer(v) => *v as f64,
            other => {
                return Err(format!(
                    "`{name}.{key}` = {other}: must be a number ({})",
                    kind.range().describe()
                ));
            }
        };
        out.push((kind, threshold));
    }
    Ok(out)
}

impl<'de> Deserialize<'de> for Checks {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let table = toml::Table::deserialize(d)?;
        Checks::from_table(&table).map_err(serde::de::Error::custom)
    }
}

/// What a scenario is expected to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// Every check passes.
    #[default]
    Pass,
    /// The listed checks fail, every other passes.
    Fail,
}

/// A check named in `expect.checks`: `KEY` (any subject) or `KEY:SUBJECT`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CheckPattern {
    /// The kind.
    pub kind: CheckKind,
    /// The subject, when one is named.
    pub subject: Option<String>,
}

impl CheckPattern {
    /// Parses `KEY` or `KEY:SUBJECT`; `Err` says what is wrong.
    pub fn parse(text: &str) -> Result<CheckPattern, String> {
        let (key, subject) = match text.split_once(':') {
            Some((key, subject)) => (key, Some(subject.to_string())),
            None => (text, None),
        };
        let kind = CheckKind::from_key(key).ok_or_else(|| format!("no check `{key}`"))?;
        Ok(CheckPattern { kind, subject })
    }

    /// Whether `result` is one of the checks this pattern names.
    pub fn matches(&self, result: &CheckResult) -> bool {
        self.kind == result.kind
            && self
                .subject
                .as_ref()
                .is_none_or(|s| result.subject.as_ref() == Some(s))
    }
}

impl fmt::Display for CheckPattern {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.subject {
            Some(s) => write!(f, "{}:{s}", self.kind),
            None => write!(f, "{}", self.kind),
        }
    }
}

impl Serialize for CheckPattern {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// The `[expect]` table.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Expect {
    /// Pass or fail.
    pub outcome: Outcome,
    /// With `fail`: the checks that must fail.
    pub checks: Vec<CheckPattern>,
}

/// The result of one check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckResult {
    /// `KEY` or `KEY:SUBJECT`.
    pub id: String,
    /// The kind (its key in JSON).
    #[serde(rename = "key")]
    pub kind: CheckKind,
    /// Actuator, cable or motion name, if the check is per subject.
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
    /// Evaluates `value` against `threshold` in `kind`'s direction.
    pub fn new(kind: CheckKind, subject: Option<&str>, value: Option<f64>, threshold: f64) -> Self {
        CheckResult {
            id: check_id(kind, subject),
            kind,
            subject: subject.map(str::to_string),
            value,
            threshold,
            passed: kind.passes(value, threshold),
        }
    }

    /// How far the value is inside its threshold, in the check's unit: `threshold − value`
    /// for an upper bound, `value − threshold` for a lower one; negative past it, `None` for
    /// an undefined value.
    pub fn margin(&self) -> Option<f64> {
        let v = self.value?;
        Some(match self.kind.direction() {
            Direction::AtMost => self.threshold - v,
            Direction::AtLeast => v - self.threshold,
        })
    }

    /// For ranking checks of different units by nearness to their limit (smaller is nearer):
    /// the margin relative to the threshold's size. An undefined value ranks first (it
    /// fails), a check with a threshold of 0 that passes last (its margin has no scale).
    pub fn rank_key(&self) -> f64 {
        match self.margin() {
            None => f64::NEG_INFINITY,
            Some(m) if self.threshold == 0.0 => {
                if m < 0.0 {
                    m
                } else {
                    f64::MAX
                }
            }
            Some(m) => m / self.threshold.abs(),
        }
    }
}

/// A configured check that was not evaluated on a run, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct SkippedCheck {
    /// `KEY` or `KEY:SUBJECT`, as a [`CheckResult`]'s id would be.
    pub id: String,
    /// The kind.
    pub kind: CheckKind,
    /// Why it does not apply to this run.
    pub reason: &'static str,
}

impl SkippedCheck {
    fn new(kind: CheckKind, subject: Option<&str>, reason: &'static str) -> SkippedCheck {
        SkippedCheck {
            id: check_id(kind, subject),
            kind,
            reason,
        }
    }
}

/// `KEY:SUBJECT`, or `KEY` for a check without a subject.
fn check_id(kind: CheckKind, subject: Option<&str>) -> String {
    match subject {
        Some(s) => format!("{kind}:{s}"),
        None => kind.key().to_string(),
    }
}

/// Every check of a run: those evaluated, in evaluation order, and those that do not apply.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Evaluation {
    /// The evaluated checks ([`evaluate`]'s order).
    pub results: Vec<CheckResult>,
    /// The configured checks that do not apply to this run.
    pub skipped: Vec<SkippedCheck>,
}

const NO_SIMULATION: &str = "the run was not simulated";
const STILL_COMMAND: &str = "the command never moves, so its lag is undefined";

/// Evaluates every check on a run's results, in a fixed order: per actuator (model order) its
/// actuator checks, per cable its cable checks, then MAJ, then the capture checks. A lag check
/// is skipped for an actuator whose command never moves (its lag is undefined); actuator and
/// cable checks and the achieved motion's MAJ are skipped when the run was not simulated.
pub fn evaluate(checks: &Checks, result: &JobResult) -> Evaluation {
    let mut out = Evaluation::default();
    match &result.sim {
        Some(run) => {
            for a in &run.report.actuators {
                for (check, threshold) in checks.for_actuator(&a.name) {
                    let kind = CheckKind::Actuator(check);
                    match check.value(a) {
                        Some(value) => out.results.push(CheckResult::new(
                            kind,
                            Some(&a.name),
                            Some(value),
                            threshold,
                        )),
                        None => {
                            out.skipped
                                .push(SkippedCheck::new(kind, Some(&a.name), STILL_COMMAND))
                        }
                    }
                }
            }
            for cable in &run.report.cables {
                for (&check, &threshold) in &checks.cable {
                    let kind = CheckKind::Cable(check);
                    let value = Some(check.value(cable));
                    out.results
                        .push(CheckResult::new(kind, Some(&cable.name), value, threshold));
                }
            }
        }
        None => {
            let kinds = (checks.kinds().into_iter())
                .filter(|k| matches!(k.subject(), Subject::Actuator | Subject::Cable));
            out.skipped
                .extend(kinds.map(|k| SkippedCheck::new(k, None, NO_SIMULATION)));
        }
    }
    let m = &result.metrics;
    if let Some(threshold) = checks.maj {
        let [generated, achieved] = MOTIONS;
        let (kind, value) = (CheckKind::Maj, Some(m.generated_maj_1e3_per_s3));
        out.results
            .push(CheckResult::new(kind, Some(generated), value, threshold));
        match m.achieved_maj_1e3_per_s3 {
            Some(value) => out.results.push(CheckResult::new(
                kind,
                Some(achieved),
                Some(value),
                threshold,
            )),
            None => out
                .skipped
                .push(SkippedCheck::new(kind, Some(achieved), NO_SIMULATION)),
        }
    }
    for (&check, &threshold) in &checks.capture {
        let kind = CheckKind::Capture(check);
        out.results
            .push(CheckResult::new(kind, None, check.value(m), threshold));
    }
    out
}

/// One reason a run did not meet its expectation.
#[derive(Debug, Clone, PartialEq)]
pub enum Problem {
    /// A check failed that was not expected to.
    Failed {
        /// The check's id.
        id: String,
        /// Its value (`None`: undefined).
        value: Option<f64>,
        /// Its threshold.
        threshold: f64,
    },
    /// A check expected to fail passed (or does not exist in this run).
    DidNotFail(CheckPattern),
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Problem::Failed {
                id,
                value,
                threshold,
            } => {
                let value = value.map_or("undefined".to_string(), |v| format!("{v:.4}"));
                write!(f, "{id} failed: {value} against {threshold}")
            }
            Problem::DidNotFail(pattern) => write!(f, "{pattern} was expected to fail but passed"),
        }
    }
}

impl Serialize for Problem {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// Whether a run met its expectation: met when there is no problem.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Verdict {
    /// Why not, one entry per problem (empty when met).
    pub problems: Vec<Problem>,
}

impl Verdict {
    /// True when the run met its expectation.
    pub fn met(&self) -> bool {
        self.problems.is_empty()
    }
}

/// Judges check results against an expectation: for `pass`, every check passes; for `fail`,
/// every listed check fails and every other passes, so an expected failure cannot hide an
/// unexpected one.
pub fn judge(expect: &Expect, results: &[CheckResult]) -> Verdict {
    let mut problems = Vec::new();
    for r in results.iter().filter(|r| !r.passed) {
        let expected =
            expect.outcome == Outcome::Fail && expect.checks.iter().any(|p| p.matches(r));
        if !expected {
            problems.push(Problem::Failed {
                id: r.id.clone(),
                value: r.value,
                threshold: r.threshold,
            });
        }
    }
    if expect.outcome == Outcome::Fail {
        for pattern in &expect.checks {
            if !results.iter().any(|r| !r.passed && pattern.matches(r)) {
                problems.push(Problem::DidNotFail(pattern.clone()));
            }
        }
    }
    Verdict { problems }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_round_trips_through_its_key() {
        let all = CheckKind::all();
        for kind in &all {
            assert_eq!(CheckKind::from_key(kind.key()), Some(*kind));
            assert_eq!(
                kind.direction() == Direction::AtLeast,
                kind.key().starts_with("min_")
            );
        }
        let mut sorted = all.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted, all, "all() is in evaluation order, without repeats");
        assert_eq!(CheckKind::from_key("max_pcc"), None);
        // The scenario files' keys of the flag checks.
        for key in [
            "max_torque_saturation",
            "max_speed_saturation",
            "max_travel_limit",
            "max_command_clamp",
            "max_cable_slack_ms",
            "max_cable_over_tension",
        ] {
            assert!(CheckKind::from_key(key).is_some(), "{key}");
        }
    }

    fn pattern(text: &str) -> CheckPattern {
        CheckPattern::parse(text).unwrap()
    }

    #[test]
    fn judging_expected_outcomes() {
        let pass = CheckResult::new(
            CheckKind::Actuator(ActuatorCheck::LagMs),
            Some("jaw"),
            Some(10.0),
            50.0,
        );
        let fail = CheckResult::new(
            CheckKind::Actuator(ActuatorCheck::Fraction(Limit::Torque)),
            Some("jaw"),
            Some(0.2),
            0.05,
        );
        let other_fail = CheckResult::new(
            CheckKind::Actuator(ActuatorCheck::Fraction(Limit::Torque)),
            Some("lip"),
            Some(0.2),
            0.05,
        );
        assert!(pass.passed && !fail.passed);
        let expect_pass = Expect::default();
        assert!(judge(&expect_pass, std::slice::from_ref(&pass)).met());
        assert!(!judge(&expect_pass, &[pass.clone(), fail.clone()]).met());
        let expect_fail = Expect {
            outcome: Outcome::Fail,
            checks: vec![pattern("max_torque_saturation:jaw")],
        };
        assert!(judge(&expect_fail, &[pass.clone(), fail.clone()]).met());
        // The expected failure did not happen.
        let verdict = judge(&expect_fail, std::slice::from_ref(&pass));
        assert_eq!(
            verdict.problems,
            vec![Problem::DidNotFail(pattern("max_torque_saturation:jaw"))]
        );
        assert_eq!(
            verdict.problems[0].to_string(),
            "max_torque_saturation:jaw was expected to fail but passed"
        );
        // An unexpected failure beside the expected one.
        let verdict = judge(&expect_fail, &[fail.clone(), other_fail.clone()]);
        assert_eq!(verdict.problems.len(), 1);
        assert_eq!(
            verdict.problems[0].to_string(),
            "max_torque_saturation:lip failed: 0.2000 against 0.05"
        );
        // A bare key matches any subject.
        let expect_any = Expect {
            outcome: Outcome::Fail,
            checks: vec![pattern("max_torque_saturation")],
        };
        assert!(judge(&expect_any, &[fail, other_fail]).met());
        // min_* checks and undefined values.
        assert!(
            CheckResult::new(CheckKind::Capture(CaptureCheck::Pcc), None, Some(0.7), 0.6).passed
        );
        assert!(
            !CheckResult::new(CheckKind::Capture(CaptureCheck::Pcc), None, Some(0.5), 0.6).passed
        );
        assert!(!CheckResult::new(CheckKind::Capture(CaptureCheck::Pcc), None, None, 0.6).passed);
        let undefined = judge(
            &Expect::default(),
            &[CheckResult::new(
                CheckKind::Capture(CaptureCheck::Pcc),
                None,
                None,
                0.6,
            )],
        );
        assert_eq!(
            undefined.problems[0].to_string(),
            "min_pcc failed: undefined against 0.6"
        );
    }

    #[test]
    fn a_check_result_serialises_its_kind_as_its_key() {
        let r = CheckResult::new(
            CheckKind::Actuator(ActuatorCheck::LagMs),
            Some("jaw"),
            Some(10.0),
            50.0,
        );
        let json = serde_json::to_string(&r).unwrap();
        assert_eq!(
            json,
            r#"{"id":"max_lag_ms:jaw","key":"max_lag_ms","subject":"jaw","value":10.0,"threshold":50.0,"passed":true}"#
        );
    }
}
