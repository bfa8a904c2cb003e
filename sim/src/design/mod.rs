//! Design of a cable-driven mouth's retargeting map `M = clamp(W·V + b, 0, 1)` and of its
//! command scaling, measured on the twin itself.
//!
//! # The procedure
//! A designer names, for each actuator, the blendshapes it physically produces (its **prime
//! movers**, [`PrimeSpec`]: a share of its full pull per unit of each channel) and how far its
//! full pull goes (cable length, or the jaw servo's angle). Everything else is derived:
//!
//! 1. **Followers.** Cables only pull, and a servo holding its cable blocks any motion of the
//!    anchor away from the sheath exit with the stiffness of a position loop, so for every
//!    blendshape every other cable must pay out (or take in) the length change its free segment
//!    sees when the prime movers act alone. For each channel the twin is settled with the prime
//!    movers at [`DesignSpec::activation`] and every other cable slack
//!    ([`DesignSpec::measure_slack_m`]); each cable's routing-to-anchor distance change Δd
//!    against the same settle with no command (every cable slack: anchors where skin and
//!    gravity hold them) gives its winding `θ = −Δd / r`. **A servo winding several cables**
//!    (the pucker drawstring winds both corners) follows with the *mean* of their windings:
//!    exact for symmetric poses (a left channel's requirement on the left cable equals the
//!    right channel's on the right one, so the mean of both channels' follower terms adds up to
//!    one side's), off by half the left–right difference otherwise. Taking the largest payout
//!    instead — what this procedure once did — doubles the payout of every symmetric spread,
//!    slackening both cables. Followers superpose to first order.
//! 2. **Command scaling.** W's row of an actuator in radians per unit activation gives, over the
//!    box of poses the viseme library can ask for ([`Envelope`]: each channel from 0 to its
//!    library maximum with the largest energy gain), the range of angles
//!    `[Σ min(0, w·v̂), Σ max(0, w·v̂)]`; joined with the prime mover's own full pull and
//!    widened by [`DesignSpec::margin`] of its span on each side, it is the commanded travel
//!    `[command_min_rad, command_max_rad]`, so that no pose of the library is clamped. The hard
//!    stops sit [`DesignSpec::stop_clearance_rad`] beyond it. The offset follows: rest (0 rad)
//!    at `b = −θ_min / (θ_max − θ_min)`, and `W = W_rad / (θ_max − θ_min)`. The jaw servo keeps
//!    the command range of its four-bar design (jawOpen 0…1 spans the jaw's designed opening);
//!    the design checks the envelope fits it.
//! 3. **Command lead** ([`command_lead_s`]): the host plays each servo's commands ahead by the
//!    delay of its link and position loop.
//!
//! [`check_pose`] verifies a design: a pose held statically, every cable's tension and slack.
//! [`design_model`] runs the whole procedure on a model file's text and returns the model with
//! the derived numbers written in ([`Design::apply_to_toml`]: comments and every other line
//! kept) and the [`DesignReport`] (sizing per servo, the rows, clamped library frames, each
//! viseme's peak held). `lipbench model design models/head14.design.toml --out
//! models/head14.toml` re-derives the committed model; `tests/design.rs` fails when it has
//! drifted.

use std::collections::BTreeMap;

use lipcore::blendshape::{CHANNEL_COUNT, Channel, Pose};
use lipcore::library::VisemeLibrary;
use serde::Deserialize;

use crate::config::SimConfig;
use crate::model::ModelError;
use crate::model::{Actuator, HeadModel};
use crate::twin::{SimError, Twin};

mod report;

pub use report::{
    DesignReport, SIZING_WINDOW_S, SizingRow, VisemeHold, gained, library_frames, peaks, report,
};

/// The design-file format version this crate reads.
pub const DESIGN_FORMAT_VERSION: u32 = 1;

/// Why a design cannot be derived or applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// The design file is not valid TOML or has a field of the wrong type or an unknown field.
    #[error("{source_name}: {message}")]
    Parse {
        /// The design file.
        source_name: String,
        /// What the TOML reader found.
        message: String,
    },
    /// A field of the design file is out of range or names something the model lacks.
    #[error("{source_name}: {path}: {message}")]
    Invalid {
        /// The design file.
        source_name: String,
        /// The field (`primes[3].shares.mouthSmileLeft`).
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The twin could not run a measurement.
    #[error("measuring the followers: {0}")]
    Sim(#[from] SimError),
    /// The model with the design written in is not a valid model (or the input model is not).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The model file to rewrite lacks a line the design writes.
    #[error("{source_name}: cannot apply the design: {message}")]
    Apply {
        /// The model file.
        source_name: String,
        /// What is missing.
        message: String,
    },
}

fn default_activation() -> f64 {
    0.4
}
fn default_measure_slack_m() -> f64 {
    0.02
}
fn default_settle_s() -> f64 {
    1.5
}
fn default_ramp_s() -> f64 {
    0.3
}
fn default_margin() -> f64 {
    0.1
}
fn default_stop_clearance_rad() -> f64 {
    0.1
}

/// The design input of a model (`models/<name>.design.toml`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignSpec {
    /// [`DESIGN_FORMAT_VERSION`].
    pub format_version: u32,
    /// Activation of the prime movers while followers are measured: the point the first-order
    /// followers are exact at. Default 0.4, the typical peak activation of a viseme's defining
    /// channels (the embedded library's average is ≈ 0.4); measured at 0.5 the followers left
    /// the pucker cables ≈ 0.55 mm slack on sustained spread vowels.
    #[serde(default = "default_activation")]
    pub activation: f64,
    /// Slack given to the cables that are not measured's prime movers, m. Default 20 mm: far
    /// more than any anchor moves, so they take no part.
    #[serde(default = "default_measure_slack_m")]
    pub measure_slack_m: f64,
    /// How long each measurement settles, s. Default 1.5: over 50 time constants of the skin.
    #[serde(default = "default_settle_s")]
    pub settle_s: f64,
    /// The commands are ramped in over this long, s. Default 0.3: no saturation on the way.
    #[serde(default = "default_ramp_s")]
    pub ramp_s: f64,
    /// Widening of each derived command range beyond the envelope on each side, as a fraction
    /// of its span. Default 0.1: headroom for a library that reaches a little further.
    #[serde(default = "default_margin")]
    pub margin: f64,
    /// The hard stops sit this far beyond the command range, rad. Default 0.1 (≈ 6°).
    #[serde(default = "default_stop_clearance_rad")]
    pub stop_clearance_rad: f64,
    /// One entry per actuator.
    pub primes: Vec<PrimeSpec>,
}

/// What one actuator physically produces.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PrimeSpec {
    /// The actuator.
    pub actuator: String,
    /// The design rationale (written into the retargeting row's note).
    #[serde(default)]
    pub note: String,
    /// Cable wound at full activation (share 1 of a channel at 1), m. For cable servos.
    pub full_pull_m: Option<f64>,
    /// The servo angle at full activation, rad. For the jaw servo.
    pub full_angle_rad: Option<f64>,
    /// Share of the full pull per unit of each channel (ARKit names).
    #[serde(default)]
    pub shares: BTreeMap<String, f64>,
}

impl DesignSpec {
    /// Reads a design file. `source_name` starts every error.
    pub fn from_toml_str(source_name: &str, text: &str) -> Result<DesignSpec, DesignError> {
        let spec: DesignSpec = toml::from_str(text).map_err(|e| DesignError::Parse {
            source_name: source_name.to_string(),
            message: e.to_string().trim().to_string(),
        })?;
        let invalid = |path: String, message: String| DesignError::Invalid {
            source_name: source_name.to_string(),
            path,
            message,
        };
        if spec.format_version != DESIGN_FORMAT_VERSION {
            return Err(invalid(
                "format_version".into(),
                format!(
                    "{} is not supported; this build reads {DESIGN_FORMAT_VERSION}",
                    spec.format_version
                ),
            ));
        }
        for (field, v, ok) in [
            (
                "activation",
                spec.activation,
                spec.activation > 0.0 && spec.activation <= 1.0,
            ),
            (
                "measure_slack_m",
                spec.measure_slack_m,
                spec.measure_slack_m > 0.0,
            ),
            ("settle_s", spec.settle_s, spec.settle_s > 0.0),
            (
                "ramp_s",
                spec.ramp_s,
                spec.ramp_s > 0.0 && spec.ramp_s < spec.settle_s,
            ),
            ("margin", spec.margin, spec.margin >= 0.0),
            (
                "stop_clearance_rad",
                spec.stop_clearance_rad,
                spec.stop_clearance_rad >= 0.0,
            ),
        ] {
            if !(v.is_finite() && ok) {
                return Err(invalid(field.into(), format!("{v} is out of range")));
            }
        }
        for (i, p) in spec.primes.iter().enumerate() {
            match (p.full_pull_m, p.full_angle_rad) {
                (Some(v), None) | (None, Some(v)) if v.is_finite() && v > 0.0 => {}
                _ => {
                    return Err(invalid(
                        format!("primes[{i}]"),
                        format!(
                            "`{}`: give exactly one of full_pull_m (a cable servo) or \
                             full_angle_rad (the jaw servo), > 0",
                            p.actuator
                        ),
                    ));
                }
            }
            for (name, share) in &p.shares {
                if Channel::from_name(name).is_none() {
                    return Err(invalid(
                        format!("primes[{i}].shares.{name}"),
                        format!("`{name}` is not an ARKit lip blendshape"),
                    ));
                }
                if !share.is_finite() {
                    return Err(invalid(
                        format!("primes[{i}].shares.{name}"),
                        format!("{share} is not finite"),
                    ));
                }
            }
        }
        Ok(spec)
    }
}

/// The box of poses a viseme library can ask for: each channel from 0 to `upper`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Envelope {
    /// Per channel ([`Channel::index`]), the largest activation.
    pub upper: [f64; CHANNEL_COUNT],
}

impl Envelope {
    /// Each channel's largest value over every frame of `library`, with its deviation from the
    /// library's rest pose scaled by `gain_max` (method D's largest energy gain), at most 1.
    /// Generation blends and smooths frames (convex combinations) and scales deviations by at
    /// most `gain_max`, so it never leaves this box.
    pub fn of_library(library: &VisemeLibrary, gain_max: f64) -> Envelope {
        let rest = library.rest();
        let mut upper = [0.0; CHANNEL_COUNT];
        for (c, slot) in Channel::ALL.iter().zip(upper.iter_mut()) {
            let max = library
                .visemes()
                .iter()
                .flat_map(|v| v.frames().iter().map(|f| f.get(*c)))
                .fold(0.0, f64::max);
            let r = rest.get(*c);
            *slot = (r + gain_max * (max - r)).clamp(0.0, 1.0);
        }
        Envelope { upper }
    }
}

/// The derived design of one actuator.
#[derive(Debug, Clone, PartialEq)]
pub struct ActuatorDesign {
    /// Actuator name.
    pub name: String,
    /// The design rationale.
    pub note: String,
    /// W's row in radians per unit activation, by [`Channel::index`].
    pub weights_rad: [f64; CHANNEL_COUNT],
    /// The angles the envelope asks for, `[min, max]`, rad.
    pub envelope_rad: [f64; 2],
    /// Commanded by M = 0, rad.
    pub command_min_rad: f64,
    /// Commanded by M = 1, rad.
    pub command_max_rad: f64,
    /// Lower hard stop, rad.
    pub travel_min_rad: f64,
    /// Upper hard stop, rad.
    pub travel_max_rad: f64,
    /// The host's lead ([`command_lead_s`]), s.
    pub command_lead_s: f64,
    /// False for the jaw servo, whose ranges are its four-bar's and are not rewritten.
    pub derived_range: bool,
}

impl ActuatorDesign {
    fn span(&self) -> f64 {
        self.command_max_rad - self.command_min_rad
    }

    /// The offset b: rest (0 rad) in normalised units.
    pub fn offset(&self) -> f64 {
        -self.command_min_rad / self.span()
    }

    /// W's row in normalised units per unit activation.
    pub fn weights(&self) -> [f64; CHANNEL_COUNT] {
        let span = self.span();
        self.weights_rad.map(|w| w / span)
    }
}

/// A derived design: one entry per actuator, in model order.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// Per actuator.
    pub actuators: Vec<ActuatorDesign>,
}

/// Weights below this (normalised units) are left out of the written rows.
const WRITTEN_WEIGHT_FLOOR: f64 = 5e-4;

impl Design {
    /// The `[[retargeting.rows]]` tables of the design (4 decimals; weights below 5e-4 left
    /// out).
    pub fn rows_toml(&self) -> String {
        let rows: Vec<Row<'_>> = self
            .actuators
            .iter()
            .map(|a| Row {
                actuator: &a.name,
                offset: a.offset(),
                note: &a.note,
                weights: a.weights(),
            })
            .collect();
        rows_toml(&rows)
    }

    /// `text` (a model file) with the design's numbers written in: in every `[[actuators]]`
    /// table with a derived range, `travel_min_rad`, `travel_max_rad`, `command_min_rad` and
    /// `command_max_rad`; in every one, `command_lead_s` (added after `latency_s` when absent);
    /// and everything from the first `[[retargeting.rows]]` to the end replaced by
    /// [`Design::rows_toml`]. Other lines are kept as they are.
    pub fn apply_to_toml(&self, source_name: &str, text: &str) -> Result<String, DesignError> {
        let apply_err = |message: String| DesignError::Apply {
            source_name: source_name.to_string(),
            message,
        };
        let Some(rows_at) = text.find("[[retargeting.rows]]") else {
            return Err(apply_err(
                "no `[[retargeting.rows]]` table to replace".into(),
            ));
        };
        let head = text.get(..rows_at).unwrap_or(text);
        let mut out = String::with_capacity(text.len());
        let mut in_actuators = false;
        let mut current: Option<&ActuatorDesign> = None;
        let mut written: BTreeMap<String, Vec<String>> = BTreeMap::new();
        for line in head.lines() {
            let trimmed = line.trim_start();
            if trimmed.starts_with('[') {
                in_actuators = trimmed.starts_with("[[actuators]]");
                current = None;
            }
            let key = trimmed.split('=').next().unwrap_or("").trim();
            if in_actuators && key == "name" {
                let name = trimmed
                    .split_once('=')
                    .map(|(_, v)| v.split('#').next().unwrap_or("").trim().trim_matches('"'))
                    .unwrap_or("");
                current = self.actuators.iter().find(|a| a.name == name);
            }
            let Some(a) = current else {
                out.push_str(line);
                out.push('\n');
                continue;
            };
            let value = match key {
                "travel_min_rad" if a.derived_range => Some(format!("{:.3}", a.travel_min_rad)),
                "travel_max_rad" if a.derived_range => Some(format!("{:.3}", a.travel_max_rad)),
                "command_min_rad" if a.derived_range => Some(format!("{:.3}", a.command_min_rad)),
                "command_max_rad" if a.derived_range => Some(format!("{:.3}", a.command_max_rad)),
                "command_lead_s" => Some(format!("{:.4}", a.command_lead_s)),
                _ => None,
            };
            let done = written.entry(a.name.clone()).or_default();
            if let Some(value) = value {
                out.push_str(&format!("{key} = {value}\n"));
                done.push(key.to_string());
                continue;
            }
            out.push_str(line);
            out.push('\n');
            if key == "latency_s" && !text_has_lead(head, &a.name) {
                out.push_str(&format!("command_lead_s = {:.4}\n", a.command_lead_s));
                done.push("command_lead_s".into());
            }
        }
        for a in &self.actuators {
            let got = written.get(&a.name).cloned().unwrap_or_default();
            let mut needed = vec!["command_lead_s"];
            if a.derived_range {
                needed.extend([
                    "travel_min_rad",
                    "travel_max_rad",
                    "command_min_rad",
                    "command_max_rad",
                ]);
            }
            if let Some(missing) = needed.iter().find(|k| !got.iter().any(|g| g == *k)) {
                return Err(apply_err(format!(
                    "actuator `{}`: no `{missing}` line written (is its `[[actuators]]` table there?)",
                    a.name
                )));
            }
        }
        out.push_str(&self.rows_toml());
        out.push_str(&other_tables(text.get(rows_at..).unwrap_or("")));
        Ok(out.trim_end().to_string() + "\n")
    }
}

/// One `[[retargeting.rows]]` table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row<'a> {
    /// The actuator.
    pub actuator: &'a str,
    /// Its offset b.
    pub offset: f64,
    /// Its note (empty: none written).
    pub note: &'a str,
    /// Its weights by [`Channel::index`].
    pub weights: [f64; CHANNEL_COUNT],
}

/// `[[retargeting.rows]]` tables (4 decimals; offsets below 5e-5 and weights below 5e-4 left
/// out).
pub fn rows_toml(rows: &[Row<'_>]) -> String {
    let mut out = String::new();
    for a in rows {
        out.push_str("[[retargeting.rows]]\n");
        out.push_str(&format!("actuator = \"{}\"\n", a.actuator));
        if a.offset.abs() >= 5e-5 {
            out.push_str(&format!("offset = {:.4}\n", a.offset));
        }
        if !a.note.is_empty() {
            out.push_str(&format!("note = {}\n", toml_string(a.note)));
        }
        let weights: Vec<String> = Channel::ALL
            .iter()
            .zip(a.weights)
            .filter(|(_, w)| w.abs() >= WRITTEN_WEIGHT_FLOOR)
            .map(|(c, w)| format!("{} = {w:.4}", c.arkit_name()))
            .collect();
        out.push_str(&format!("weights = {{ {} }}\n\n", weights.join(", ")));
    }
    out
}

/// `text` (a model file) with its `[[retargeting.rows]]` tables replaced by `rows`, written
/// where the first one was; every other line is kept, the tables after the rows (such as
/// `[[retargeting.corrections]]`) after the new rows.
pub fn replace_rows(source_name: &str, text: &str, rows: &str) -> Result<String, DesignError> {
    let Some(at) = text.find("[[retargeting.rows]]") else {
        return Err(DesignError::Apply {
            source_name: source_name.to_string(),
            message: "no `[[retargeting.rows]]` table to replace".into(),
        });
    };
    let head = text.get(..at).unwrap_or(text);
    let rest = other_tables(text.get(at..).unwrap_or(""));
    Ok((head.to_string() + rows + &rest).trim_end().to_string() + "\n")
}

/// The lines of `text` outside its `[[retargeting.rows]]` tables (a table runs from its header
/// to the next header).
fn other_tables(text: &str) -> String {
    let mut out = String::new();
    let mut in_rows = false;
    for line in text.lines() {
        let trimmed = line.trim_start();
        if trimmed.starts_with('[') {
            in_rows = trimmed.starts_with("[[retargeting.rows]]");
        }
        if !in_rows {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

/// The rows of `map`, with `notes` (one per row; missing ones empty).
pub fn rows_of(map: &lipcore::retarget::Retargeting, notes: &[String]) -> String {
    let rows: Vec<Row<'_>> = map
        .actuator_names()
        .iter()
        .enumerate()
        .map(|(k, name)| Row {
            actuator: name,
            offset: map.offset().get(k).copied().unwrap_or(0.0),
            note: notes.get(k).map_or("", String::as_str),
            weights: map.w().get(k).copied().unwrap_or([0.0; CHANNEL_COUNT]),
        })
        .collect();
    rows_toml(&rows)
}

/// Whether the `[[actuators]]` table of `name` in `head` already has a `command_lead_s` line.
fn text_has_lead(head: &str, name: &str) -> bool {
    let mut inside = false;
    for line in head.lines() {
        let t = line.trim_start();
        if t.starts_with('[') {
            inside = false;
        }
        let key = t.split('=').next().unwrap_or("").trim();
        if key == "name" {
            inside = t.contains(&format!("\"{name}\""));
        }
        if inside && key == "command_lead_s" {
            return true;
        }
    }
    false
}

/// A TOML basic string.
fn toml_string(text: &str) -> String {
    let mut out = String::from("\"");
    for ch in text.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The lead with which the host plays a servo's commands, s: the link's latency, half its
/// sample period (the zero-order hold's mean delay) and the position loop's delay at low
/// frequencies, `kd / kp` (the closed loop `kp / (J s² + kd s + kp)` has group delay `kd/kp`
/// well below its natural frequency).
pub fn command_lead_s(actuator: &Actuator) -> f64 {
    actuator.latency_s
        + 0.5 / actuator.command_rate_hz
        + actuator.kd_nm_s_per_rad / actuator.kp_nm_per_rad
}

/// Settles `model`'s twin on constant commands (ramped in) and returns each cable's
/// routing-to-anchor distance, m.
fn settle(model: &HeadModel, commands: &[f64], spec: &DesignSpec) -> Result<Vec<f64>, SimError> {
    let config = SimConfig::default();
    let mut twin = Twin::new(model, &config)?;
    let steps = (spec.settle_s * config.step_hz).round() as usize;
    let ramp = spec.ramp_s * config.step_hz;
    let mut now = vec![0.0; commands.len()];
    for i in 0..steps {
        let w = (i as f64 / ramp).min(1.0);
        for (n, c) in now.iter_mut().zip(commands) {
            *n = w * c;
        }
        twin.step(&now)?;
    }
    Ok(twin.cable_states().iter().map(|c| c.distance_m).collect())
}

/// Derives the design of `model` from `spec` over `envelope` (see the module documentation).
/// `source_name` names the design file in errors.
pub fn derive(
    model: &HeadModel,
    spec: &DesignSpec,
    envelope: &Envelope,
    source_name: &str,
) -> Result<Design, DesignError> {
    let invalid = |path: String, message: String| DesignError::Invalid {
        source_name: source_name.to_string(),
        path,
        message,
    };
    let primes = prime_movers(model, spec, &invalid)?;
    // The reference: every cable slack, no command.
    let k = model.actuators().len();
    let all_slack = model.with_rest_slack(|_, _| Some(spec.measure_slack_m));
    let rest = settle(&all_slack, &vec![0.0; k], spec)?;
    let w_rad = weights_rad(model, spec, &primes, &rest)?;
    let actuators = model
        .actuators()
        .iter()
        .zip(&primes)
        .zip(&w_rad)
        .enumerate()
        .map(|(a, ((actuator, (prime, full)), row))| {
            actuator_design(
                model, spec, envelope, &invalid, a, actuator, prime, *full, row,
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Design { actuators })
}

/// Each actuator's prime entry and its full-activation angle, model order (every actuator has
/// exactly one).
fn prime_movers<'a>(
    model: &HeadModel,
    spec: &'a DesignSpec,
    invalid: &dyn Fn(String, String) -> DesignError,
) -> Result<Vec<(&'a PrimeSpec, f64)>, DesignError> {
    let actuators = model.actuators();
    let k = actuators.len();
    let jaw = model.jaw_actuator();
    // Each actuator's prime entry and its full-activation angle.
    let mut primes: Vec<Option<(&PrimeSpec, f64)>> = vec![None; k];
    for (i, p) in spec.primes.iter().enumerate() {
        let Some(a) = model.actuator_index(&p.actuator) else {
            return Err(invalid(
                format!("primes[{i}].actuator"),
                format!("the model has no actuator `{}`", p.actuator),
            ));
        };
        let full = match (p.full_pull_m, p.full_angle_rad, a == jaw) {
            (_, Some(angle), true) => angle,
            (Some(pull), _, false) => {
                let Some((_, cable)) = model.cables_of(a).next() else {
                    return Err(invalid(
                        format!("primes[{i}]"),
                        format!("`{}` winds no cable", p.actuator),
                    ));
                };
                pull / cable.pulley_radius_m
            }
            _ => {
                return Err(invalid(
                    format!("primes[{i}]"),
                    format!(
                        "`{}`: the jaw servo takes full_angle_rad, a cable servo full_pull_m",
                        p.actuator
                    ),
                ));
            }
        };
        let Some(slot) = primes.get_mut(a) else {
            debug_assert!(false, "actuator_index gave {a} of {k}");
            continue;
        };
        if slot.is_some() {
            return Err(invalid(
                format!("primes[{i}].actuator"),
                format!("`{}` already has an entry", p.actuator),
            ));
        }
        *slot = Some((p, full));
    }

    primes
        .into_iter()
        .zip(actuators)
        .map(|(p, a)| {
            p.ok_or_else(|| {
                invalid(
                    "primes".into(),
                    format!(
                        "no entry for actuator `{}`; every actuator needs one",
                        a.name
                    ),
                )
            })
        })
        .collect()
}

/// W in radians: for each channel, its prime movers at their share of full activation, and
/// every other cable servo following the distance its anchor moved (measured on the twin
/// against `rest`, the anchors with every cable slack).
fn weights_rad(
    model: &HeadModel,
    spec: &DesignSpec,
    primes: &[(&PrimeSpec, f64)],
    rest: &[f64],
) -> Result<Vec<[f64; CHANNEL_COUNT]>, DesignError> {
    let k = model.actuators().len();
    let mut w_rad = vec![[0.0f64; CHANNEL_COUNT]; k];
    for channel in Channel::ALL {
        // (actuator, share, full angle) of every prime mover of this channel.
        let movers: Vec<(usize, f64, f64)> = primes
            .iter()
            .enumerate()
            .filter_map(|(a, p)| {
                let (p, full) = p;
                let share = p
                    .shares
                    .iter()
                    .find(|(name, _)| Channel::from_name(name) == Some(channel))
                    .map(|(_, s)| *s)?;
                Some((a, share, *full))
            })
            .collect();
        if movers.is_empty() {
            continue;
        }
        let is_mover = |a: usize| movers.iter().any(|(m, _, _)| *m == a);
        let mut commands = vec![0.0; k];
        for &(a, share, full) in &movers {
            if let Some(c) = commands.get_mut(a) {
                *c = spec.activation * share * full;
            }
            if let Some(row) = w_rad.get_mut(a)
                && let Some(w) = row.get_mut(channel.index())
            {
                *w = share * full;
            }
        }
        let variant =
            model.with_rest_slack(|_, c| (!is_mover(c.actuator)).then_some(spec.measure_slack_m));
        let distance = settle(&variant, &commands, spec)?;
        let mut follow: BTreeMap<usize, (f64, usize)> = BTreeMap::new();
        for ((cable, d), d0) in model.cables().iter().zip(&distance).zip(rest) {
            if is_mover(cable.actuator) {
                continue;
            }
            let theta = -(d - d0) / cable.pulley_radius_m;
            let slot = follow.entry(cable.actuator).or_insert((0.0, 0));
            slot.0 += theta;
            slot.1 += 1;
        }
        for (a, (sum, n)) in follow {
            if let Some(row) = w_rad.get_mut(a)
                && let Some(w) = row.get_mut(channel.index())
            {
                *w = sum / n as f64 / spec.activation;
            }
        }
    }
    Ok(w_rad)
}

/// One actuator's design: its envelope over the library, and (for a cable servo) its command
/// range and stops derived from it; the jaw servo's range must already hold the envelope.
#[allow(clippy::too_many_arguments)]
fn actuator_design(
    model: &HeadModel,
    spec: &DesignSpec,
    envelope: &Envelope,
    invalid: &dyn Fn(String, String) -> DesignError,
    a: usize,
    actuator: &crate::model::Actuator,
    prime: &PrimeSpec,
    full: f64,
    row: &[f64; CHANNEL_COUNT],
) -> Result<ActuatorDesign, DesignError> {
    let jaw = model.jaw_actuator();
    let (mut lo, mut hi) = (0.0f64, 0.0f64);
    for (w, v) in row.iter().zip(envelope.upper) {
        let x = w * v;
        if x < 0.0 {
            lo += x;
        } else {
            hi += x;
        }
    }
    let design = if a == jaw {
        if lo < actuator.command_min_rad - 1e-9 || hi > actuator.command_max_rad + 1e-9 {
            return Err(invalid(
                format!("primes: `{}`", actuator.name),
                format!(
                    "the library asks the jaw servo for [{lo:.3}, {hi:.3}] rad, outside its \
                     command range [{}, {}] rad",
                    actuator.command_min_rad, actuator.command_max_rad
                ),
            ));
        }
        ActuatorDesign {
            name: actuator.name.clone(),
            note: prime.note.clone(),
            weights_rad: *row,
            envelope_rad: [lo, hi],
            command_min_rad: actuator.command_min_rad,
            command_max_rad: actuator.command_max_rad,
            travel_min_rad: actuator.travel_min_rad,
            travel_max_rad: actuator.travel_max_rad,
            command_lead_s: command_lead_s(actuator),
            derived_range: false,
        }
    } else {
        let top = hi.max(full);
        let span = top - lo;
        let command_min_rad = lo - spec.margin * span;
        let command_max_rad = top + spec.margin * span;
        ActuatorDesign {
            name: actuator.name.clone(),
            note: prime.note.clone(),
            weights_rad: *row,
            envelope_rad: [lo, hi],
            command_min_rad,
            command_max_rad,
            travel_min_rad: command_min_rad - spec.stop_clearance_rad,
            travel_max_rad: command_max_rad + spec.stop_clearance_rad,
            command_lead_s: command_lead_s(actuator),
            derived_range: true,
        }
    };
    Ok(design)
}

/// A model designed by [`design_model`].
#[derive(Debug, Clone)]
pub struct Designed {
    /// The model file's text with the derived numbers written in.
    pub toml: String,
    /// That text, parsed and validated.
    pub model: HeadModel,
    /// What the design asks of each servo and how the derived model holds the library.
    pub report: DesignReport,
}

/// Designs the model in `model_text` (named `model_name` in errors) from `spec` (named
/// `spec_name`) for `library` at method D's largest energy gain `gain_max`: derives the map
/// ([`derive`]), writes it into the text ([`Design::apply_to_toml`]), validates the result as a
/// model and reports on it ([`report`]).
pub fn design_model(
    model_name: &str,
    model_text: &str,
    spec_name: &str,
    spec: &DesignSpec,
    library: &VisemeLibrary,
    gain_max: f64,
) -> Result<Designed, DesignError> {
    let model = HeadModel::from_toml_str(model_name, model_text)?;
    let envelope = Envelope::of_library(library, gain_max);
    let design = derive(&model, spec, &envelope, spec_name)?;
    let toml = design.apply_to_toml(model_name, model_text)?;
    let derived = HeadModel::from_toml_str(model_name, &toml)?;
    let report = report(&model, &design, &derived, library, gain_max)?;
    Ok(Designed {
        toml,
        model: derived,
        report,
    })
}

/// A pose held statically on a model: the worst cable.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseCheck {
    /// The largest tension, N, and the cable.
    pub max_tension_n: (f64, String),
    /// The largest slack beyond each cable's design rest slack, m, and the cable (the report's
    /// slack flag is this beyond `SimConfig::slack_margin_m`).
    pub max_slack_m: (f64, String),
    /// The largest |torque| of a lip servo, N·m, and the servo.
    pub max_lip_torque_nm: (f64, String),
}

/// `pose` retargeted by the model's own map and held on the twin: ramped in from rest over
/// `ramp_s` and settled for `settle_s`; the twin as it then is.
pub fn hold(model: &HeadModel, pose: &Pose, settle_s: f64, ramp_s: f64) -> Result<Twin, SimError> {
    let config = SimConfig::default();
    let commands = model.retargeting().apply(pose);
    let target: Vec<f64> = commands
        .values
        .iter()
        .zip(model.actuators())
        .map(|(m, a)| a.command_to_rad(*m))
        .collect();
    let start: Vec<f64> = model
        .actuators()
        .iter()
        .zip(model.retargeting().offset())
        .map(|(a, b)| a.command_to_rad(b.clamp(0.0, 1.0)))
        .collect();
    let mut twin = Twin::new(model, &config)?;
    let steps = (settle_s * config.step_hz).round() as usize;
    let ramp = (ramp_s * config.step_hz).max(1.0);
    let mut now = start.clone();
    for i in 0..steps {
        let w = (i as f64 / ramp).min(1.0);
        for ((n, s), t) in now.iter_mut().zip(&start).zip(&target) {
            *n = s + w * (t - s);
        }
        twin.step(&now)?;
    }
    Ok(twin)
}

/// Holds `pose` ([`hold`]) and reports its worst cable and lip servo.
pub fn check_pose(
    model: &HeadModel,
    pose: &Pose,
    settle_s: f64,
    ramp_s: f64,
) -> Result<PoseCheck, SimError> {
    let twin = hold(model, pose, settle_s, ramp_s)?;
    let mut check = PoseCheck {
        max_tension_n: (0.0, String::new()),
        max_slack_m: (0.0, String::new()),
        max_lip_torque_nm: (0.0, String::new()),
    };
    for (cable, state) in model.cables().iter().zip(twin.cable_states()) {
        if state.tension_n > check.max_tension_n.0 {
            check.max_tension_n = (state.tension_n, cable.name.clone());
        }
        let slack = state.free_length_m - state.distance_m - cable.rest_slack_m.max(0.0);
        if slack > check.max_slack_m.0 {
            check.max_slack_m = (slack, cable.name.clone());
        }
    }
    for (i, (a, s)) in model
        .actuators()
        .iter()
        .zip(twin.actuator_samples())
        .enumerate()
    {
        if i != model.jaw_actuator() && s.torque_nm.abs() > check.max_lip_torque_nm.0 {
            check.max_lip_torque_nm = (s.torque_nm.abs(), a.name.clone());
        }
    }
    Ok(check)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str) -> Result<DesignSpec, DesignError> {
        DesignSpec::from_toml_str("d.toml", text)
    }

    #[test]
    fn spec_errors_name_the_field() {
        let err = spec("format_version = 1\nprimes = [{ actuator = \"a\" }]\n").unwrap_err();
        assert!(
            err.to_string().starts_with("d.toml: primes[0]: `a`"),
            "{err}"
        );
        let err = spec(
            "format_version = 1\nprimes = [{ actuator = \"a\", full_pull_m = 0.01, shares = { mouthSmil = 1.0 } }]\n",
        )
        .unwrap_err();
        assert!(
            err.to_string().contains("primes[0].shares.mouthSmil"),
            "{err}"
        );
        let err = spec("format_version = 2\nprimes = []\n").unwrap_err();
        assert!(err.to_string().contains("format_version"), "{err}");
        let err = spec("format_version = 1\nmargin = -1.0\nprimes = []\n").unwrap_err();
        assert!(err.to_string().contains("margin"), "{err}");
        let err = spec("format_version = 1\nprimes = []\nbogus = 1\n").unwrap_err();
        assert!(err.to_string().contains("bogus"), "{err}");
    }

    fn design() -> Design {
        let mut weights_rad = [0.0; CHANNEL_COUNT];
        weights_rad[Channel::MouthSmileLeft.index()] = 0.6;
        weights_rad[Channel::JawOpen.index()] = -0.2;
        Design {
            actuators: vec![ActuatorDesign {
                name: "pull".into(),
                note: "a \"note\"".into(),
                weights_rad,
                envelope_rad: [-0.1, 0.3],
                command_min_rad: -0.5,
                command_max_rad: 1.5,
                travel_min_rad: -0.6,
                travel_max_rad: 1.6,
                command_lead_s: 0.03,
                derived_range: true,
            }],
        }
    }

    #[test]
    fn rows_are_normalised_with_the_rest_offset() {
        let d = design();
        let a = &d.actuators[0];
        assert!((a.offset() - 0.25).abs() < 1e-12);
        assert!((a.weights()[Channel::MouthSmileLeft.index()] - 0.3).abs() < 1e-12);
        let rows = d.rows_toml();
        assert!(rows.contains("offset = 0.2500"), "{rows}");
        assert!(rows.contains("note = \"a \\\"note\\\"\""), "{rows}");
        assert!(
            rows.contains("weights = { jawOpen = -0.1000, mouthSmileLeft = 0.3000 }"),
            "{rows}"
        );
    }

    #[test]
    fn apply_rewrites_ranges_and_rows_and_keeps_the_rest() {
        let text = "# head\n[[actuators]]\nname = \"pull\"\ntravel_min_rad = -0.9  # old\n\
                    travel_max_rad = 1.3\ncommand_min_rad = -0.8\ncommand_max_rad = 1.2\n\
                    latency_s = 0.004\nkp_nm_per_rad = 2.0\n\n[retargeting]\ninverse_ridge = \
                    1.0e-4\n\n[[retargeting.rows]]\nactuator = \"pull\"\nweights = {}\n";
        let out = design().apply_to_toml("m.toml", text).unwrap();
        assert!(
            out.starts_with("# head\n[[actuators]]\nname = \"pull\"\ntravel_min_rad = -0.600\n")
        );
        assert!(
            out.contains("command_max_rad = 1.500\nlatency_s = 0.004\ncommand_lead_s = 0.0300\nkp")
        );
        assert!(out.contains("[retargeting]\ninverse_ridge = 1.0e-4\n\n[[retargeting.rows]]\nactuator = \"pull\"\noffset"));
        assert_eq!(out.matches("[[retargeting.rows]]").count(), 1);
        // A hand-corrections table after the rows is kept.
        let corrected = format!(
            "{text}\n[[retargeting.corrections]]\nactuator = \"pull\"\nchannel = \"jawOpen\"\nadd = 0.1\n"
        );
        let out2 = design().apply_to_toml("m.toml", &corrected).unwrap();
        assert!(out2.ends_with("[[retargeting.corrections]]\nactuator = \"pull\"\nchannel = \"jawOpen\"\nadd = 0.1\n"), "{out2}");
        assert_eq!(design().apply_to_toml("m.toml", &out2).unwrap(), out2);
        // Applying twice is a fixed point.
        assert_eq!(design().apply_to_toml("m.toml", &out).unwrap(), out);
        let err = design()
            .apply_to_toml(
                "m.toml",
                "[[actuators]]\nname = \"other\"\n[[retargeting.rows]]\n",
            )
            .unwrap_err();
        assert!(err.to_string().contains("actuator `pull`"), "{err}");
    }
}
