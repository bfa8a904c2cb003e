//! The robot head model: geometry, masses, skin, cables, actuators and the retargeting map,
//! read from TOML into a validated [`HeadModel`] (parse, don't validate: past
//! [`HeadModel::from_toml_str`] the model is known to be sound).
//!
//! # Frames and units
//! Everything is in the **skull frame**, metres, with the mouth at rest (jaw closed, every servo
//! at 0 rad): origin at the centre of the closed mouth (between the lips, on the midline);
//! **x to the robot's left, y up, z forward** (out of the face) — right-handed, the ARKit face
//! convention. Points that ride on the jaw (lower-lip anchors, jaw-mounted cable routing points,
//! the rod end on the jaw) are given with the jaw closed and move with it. Field names carry
//! their unit (`mass_kg`, `stall_torque_nm`, `no_load_speed_rad_s`, `pulley_radius_m`,
//! `stiffness_n_per_m`, …); a field with another unit is an error naming the expected field.
//!
//! See `models/README.md` for the default model and the file format, field by field.

mod error;
mod keys;
mod raw;

use std::collections::BTreeMap;

use lipcore::blendshape::{CHANNEL_COUNT, Channel};
use lipcore::retarget::{DEFAULT_INVERSE_RIDGE, Retargeting};

pub use error::ModelError;

use crate::fourbar::{FourBarKinematics, FourBarProblem, Vec3};

/// The default model's TOML text (`models/head14.toml`), embedded so the CLI works anywhere.
pub const EMBEDDED_DEFAULT_TOML: &str = include_str!("../../../models/head14.toml");

/// The source name used in errors about the embedded default model.
pub const EMBEDDED_DEFAULT_NAME: &str = "models/head14.toml (embedded)";

/// The format version this crate reads.
pub const FORMAT_VERSION: u32 = 1;

/// The physically sensible range of each scalar quantity of a model, by field name:
/// `(field, min, max, unit)`. A value outside is refused with the field's path and the range.
/// The ranges are wide — a robot mouth from a few grams of lip to a 10 kg jaw, hobby micro
/// servos to industrial gearmotors — and exist to stop numbers no mechanism has (a gear ratio
/// of 10¹², a jaw of 10³⁰⁰ kg) before they reach the physics, where they diverge or, worse,
/// report "within limits". The default model sits well inside every range.
pub const PHYSICAL_RANGES: &[(&str, f64, f64, &str)] = &[
    // Masses and inertias.
    ("mass_kg", 1e-5, 10.0, "kg"),
    ("horn_mass_kg", 1e-5, 1.0, "kg"),
    ("rod_mass_kg", 1e-5, 1.0, "kg"),
    ("inertia_kg_m2", 1e-10, 1.0, "kg·m²"),
    ("horn_inertia_kg_m2", 1e-12, 1e-2, "kg·m²"),
    ("rotor_inertia_kg_m2", 1e-12, 1e-3, "kg·m²"),
    // Servos.
    ("gear_ratio", 1.0, 1e4, ""),
    ("stall_torque_nm", 1e-4, 100.0, "N·m"),
    ("torque_limit_nm", 1e-4, 100.0, "N·m"),
    ("no_load_speed_rad_s", 0.1, 1e3, "rad/s"),
    ("kp_nm_per_rad", 1e-6, 1e4, "N·m/rad"),
    ("kd_nm_s_per_rad", 0.0, 100.0, "N·m·s/rad"),
    ("ki_nm_per_rad_s", 0.0, 1e4, "N·m/(rad·s)"),
    ("integral_limit_nm", 0.0, 100.0, "N·m"),
    ("command_rate_hz", 1.0, 1e4, "Hz"),
    ("latency_s", 0.0, 1.0, "s"),
    ("command_lead_s", 0.0, 1.0, "s"),
    ("deadband_rad", 0.0, 0.5, "rad"),
    ("backlash_rad", 0.0, 0.5, "rad"),
    ("viscous_friction_nm_s_per_rad", 0.0, 10.0, "N·m·s/rad"),
    ("hard_stop_stiffness_nm_per_rad", 1e-2, 1e5, "N·m/rad"),
    ("hard_stop_damping_nm_s_per_rad", 0.0, 100.0, "N·m·s/rad"),
    // Skin.
    ("rest_stiffness_n_per_m", 1e-3, 1e5, "N/m"),
    ("rest_damping_n_s_per_m", 0.0, 1e3, "N·s/m"),
    ("stiffness_n_per_m", 0.0, 1e5, "N/m"),
    ("damping_n_s_per_m", 0.0, 1e3, "N·s/m"),
    // Cables.
    ("pulley_radius_m", 1e-4, 0.1, "m"),
    ("max_tension_n", 1e-3, 1e4, "N"),
];

/// The smallest free cable length allowed anywhere in an actuator's travel, metres: a cable
/// wound shorter would pull its anchor into the sheath.
pub const MIN_FREE_CABLE_LENGTH_M: f64 = 0.5e-3;

/// The largest transmission deviation accepted over the jaw servo's travel (75°): beyond it the
/// linkage is close to a dead point and the jaw cannot be driven reliably.
pub const MAX_TRANSMISSION_DEVIATION_RAD: f64 = 75.0 * std::f64::consts::PI / 180.0;

/// The body a point is fixed to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BodyId {
    /// The skull (fixed, the world).
    Skull,
    /// The jaw (turns about the hinge).
    Jaw,
}

impl BodyId {
    fn parse(text: &str) -> Option<BodyId> {
        match text {
            "skull" => Some(BodyId::Skull),
            "jaw" => Some(BodyId::Jaw),
            _ => None,
        }
    }
}

/// A named static point of the skull, for drawing (nose tip, eyes, chin, …).
#[derive(Debug, Clone, PartialEq)]
pub struct Landmark {
    /// Name.
    pub name: String,
    /// Position, skull frame.
    pub position_m: Vec3,
}

/// The skull: fixed, with drawing geometry only.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Skull {
    /// A polyline of the face/skull profile for drawing.
    pub outline_m: Vec<Vec3>,
    /// Named reference points for drawing.
    pub landmarks: Vec<Landmark>,
}

/// The jaw: a rigid body on the temporomandibular hinge.
#[derive(Debug, Clone, PartialEq)]
pub struct Jaw {
    /// A point on the hinge axis.
    pub hinge_position_m: Vec3,
    /// Unit hinge axis; opening is a positive rotation about it (right-hand rule).
    pub hinge_axis: Vec3,
    /// Mass of the jaw with everything rigidly mounted on it.
    pub mass_kg: f64,
    /// Centre of mass with the jaw closed.
    pub center_of_mass_m: Vec3,
    /// Principal moments of inertia about the centre of mass, along skull x, y, z (jaw closed).
    pub inertia_kg_m2: Vec3,
    /// Lowest jaw angle the mechanism may reach (closing), rad.
    pub travel_min_rad: f64,
    /// Highest jaw angle (widest opening), rad.
    pub travel_max_rad: f64,
    /// A polyline of the jaw for drawing, jaw closed.
    pub outline_m: Vec<Vec3>,
}

/// The four-bar linkage from the jaw servo to the jaw.
#[derive(Debug, Clone, PartialEq)]
pub struct FourBar {
    /// Index of the jaw servo in [`HeadModel::actuators`].
    pub actuator: usize,
    /// Kinematics (rest points and derived lengths).
    pub kinematics: FourBarKinematics,
    /// Mass of the horn; its centre is halfway along the crank.
    pub horn_mass_kg: f64,
    /// Inertia of the horn (and output gear) about the shaft, excluding the motor's reflected
    /// rotor inertia (which the actuator model carries).
    pub horn_inertia_kg_m2: f64,
    /// Mass of the connecting rod (a thin uniform bar).
    pub rod_mass_kg: f64,
}

/// A lip anchor: a small mass embedded in the silicone skin, held by springs.
#[derive(Debug, Clone, PartialEq)]
pub struct Anchor {
    /// Name (`corner_left`, …).
    pub name: String,
    /// The body its rest point and rest spring are fixed to.
    pub body: BodyId,
    /// Rest position (jaw closed).
    pub rest_position_m: Vec3,
    /// Mass (anchor plus the skin that moves with it).
    pub mass_kg: f64,
    /// Stiffness of the skin spring to the rest point.
    pub rest_stiffness_n_per_m: f64,
    /// Damping of the skin spring to the rest point.
    pub rest_damping_n_s_per_m: f64,
}

/// A lip contour: anchors in order with the skin springs between neighbours.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Contour {
    /// Anchor indices, in order from the robot's right to its left.
    pub anchors: Vec<usize>,
    /// Stiffness of each neighbour spring.
    pub stiffness_n_per_m: f64,
    /// Damping of each neighbour spring (along the spring).
    pub damping_n_s_per_m: f64,
}

/// A cable from a servo pulley through a sheath to an anchor; tension only.
#[derive(Debug, Clone, PartialEq)]
pub struct Cable {
    /// Name.
    pub name: String,
    /// Index of the servo that winds it.
    pub actuator: usize,
    /// Index of the anchor it pulls.
    pub anchor: usize,
    /// The body the sheath exit (routing point) is fixed to.
    pub routing_body: BodyId,
    /// Sheath exit, jaw closed. The cable inside the sheath has constant length; the free
    /// segment runs from here to the anchor.
    pub routing_point_m: Vec3,
    /// Pulley radius: winding θ rad shortens the free segment by `r·θ`.
    pub pulley_radius_m: f64,
    /// Largest tension the cable and its anchorage tolerate.
    pub max_tension_n: f64,
    /// Slack at rest: positive leaves the cable slack by that much, negative pre-stretches it
    /// (pretension).
    pub rest_slack_m: f64,
    /// Free length with the servo at 0 rad: `|anchor − routing point| + rest_slack_m`.
    pub rest_free_length_m: f64,
}

/// A position-controlled servo (Dynamixel class): motor, gearbox, controller, link.
///
/// Its 22 fields are kept flat on purpose: each is one key of an `[[actuators]]` table of the
/// model file (`actuators[3].kp_nm_per_rad` in errors and in `models/README.md`), read and
/// validated one by one, and the servo model reads them across groups (the loop's gains with
/// the envelope, the stops with the travel); sub-structs would add a level to every path
/// without making any of them easier to find.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuator {
    /// Name.
    pub name: String,
    /// Gear ratio N (motor turns per output turn).
    pub gear_ratio: f64,
    /// Rotor inertia at the motor shaft; the output sees `J·N²`.
    pub rotor_inertia_kg_m2: f64,
    /// Stall torque at the output.
    pub stall_torque_nm: f64,
    /// The largest torque the driver lets the motor give, at the output (a current limit, as in
    /// Dynamixel's current-based position control): the envelope is capped at it. Equal to the
    /// stall torque when the model gives none.
    pub torque_limit_nm: f64,
    /// No-load speed at the output.
    pub no_load_speed_rad_s: f64,
    /// Mechanical hard stops (output angle), rad.
    pub travel_min_rad: f64,
    /// Upper hard stop.
    pub travel_max_rad: f64,
    /// Output angle commanded by a normalised command of 0.
    pub command_min_rad: f64,
    /// Output angle commanded by 1: `θ = θ_min + M·(θ_max − θ_min)`.
    pub command_max_rad: f64,
    /// Position-loop proportional gain.
    pub kp_nm_per_rad: f64,
    /// Position-loop derivative gain (on motor speed).
    pub kd_nm_s_per_rad: f64,
    /// Position-loop integral gain.
    pub ki_nm_per_rad_s: f64,
    /// Anti-windup bound on the integral term's torque.
    pub integral_limit_nm: f64,
    /// Rate at which the host sends commands (zero-order hold between them).
    pub command_rate_hz: f64,
    /// Delay from the host sampling a command to the servo acting on it.
    pub latency_s: f64,
    /// How far ahead the host plays the trajectory: at time `t` it sends the command of
    /// `t + command_lead_s`. A trajectory played to audio is known in advance, so the host can
    /// compensate the link's latency and hold and the position loop's delay, and the mouth
    /// moves in sync with the sound. 0 plays it as it is.
    pub command_lead_s: f64,
    /// Position errors below this produce no proportional torque.
    pub deadband_rad: f64,
    /// Total play between motor and output.
    pub backlash_rad: f64,
    /// Viscous friction of the gearbox at the output.
    pub viscous_friction_nm_s_per_rad: f64,
    /// Stiffness of the hard stops.
    pub hard_stop_stiffness_nm_per_rad: f64,
    /// Damping of the hard stops (while in contact).
    pub hard_stop_damping_nm_s_per_rad: f64,
}

impl Actuator {
    /// Motor inertia reflected to the output, `J_rotor·N²`.
    pub fn reflected_inertia_kg_m2(&self) -> f64 {
        self.rotor_inertia_kg_m2 * self.gear_ratio * self.gear_ratio
    }

    /// Output angle for a normalised command.
    pub fn command_to_rad(&self, normalised: f64) -> f64 {
        command_to_rad([self.command_min_rad, self.command_max_rad], normalised)
    }

    /// Normalised command for an output angle (not clamped).
    pub fn rad_to_command(&self, angle_rad: f64) -> f64 {
        (angle_rad - self.command_min_rad) / (self.command_max_rad - self.command_min_rad)
    }
}

/// The angle, rad, of a normalised command on an actuator whose commands 0 and 1 are
/// `range_rad` (what [`Actuator::command_to_rad`] computes, for a caller holding only the range).
pub fn command_to_rad(range_rad: [f64; 2], normalised: f64) -> f64 {
    let [min, max] = range_rad;
    min + normalised * (max - min)
}

/// A validated robot head model.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadModel {
    name: String,
    description: String,
    skull: Skull,
    jaw: Jaw,
    four_bar: FourBar,
    anchors: Vec<Anchor>,
    upper_contour: Contour,
    lower_contour: Contour,
    cables: Vec<Cable>,
    actuators: Vec<Actuator>,
    retargeting: Retargeting,
    retargeting_notes: Vec<String>,
}

impl HeadModel {
    /// Reads and validates a model. `source_name` (usually the file path) starts every error.
    pub fn from_toml_str(source_name: &str, text: &str) -> Result<HeadModel, ModelError> {
        let table: toml::Table = toml::from_str(text).map_err(|e| syntax(source_name, text, &e))?;
        keys::check_model(source_name, &table)?;
        let raw: raw::RawModel = serde_path_to_error::deserialize(toml::Value::Table(table))
            .map_err(|e| {
                let path = e.path().to_string();
                ModelError::Type {
                    source_name: source_name.to_string(),
                    path,
                    message: e.into_inner().message().to_string(),
                }
            })?;
        Validator {
            source: source_name,
        }
        .model(raw)
    }

    /// The default 14-DOF mouth (`models/head14.toml`, embedded). It is tested to load.
    pub fn embedded_default() -> Result<HeadModel, ModelError> {
        HeadModel::from_toml_str(EMBEDDED_DEFAULT_NAME, EMBEDDED_DEFAULT_TOML)
    }

    /// Model name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Free-text description.
    pub fn description(&self) -> &str {
        &self.description
    }

    /// Skull drawing geometry.
    pub fn skull(&self) -> &Skull {
        &self.skull
    }

    /// The jaw.
    pub fn jaw(&self) -> &Jaw {
        &self.jaw
    }

    /// The jaw's four-bar linkage.
    pub fn four_bar(&self) -> &FourBar {
        &self.four_bar
    }

    /// Lip anchors.
    pub fn anchors(&self) -> &[Anchor] {
        &self.anchors
    }

    /// The upper lip contour (may be empty).
    pub fn upper_contour(&self) -> &Contour {
        &self.upper_contour
    }

    /// The lower lip contour (may be empty).
    pub fn lower_contour(&self) -> &Contour {
        &self.lower_contour
    }

    /// Cables.
    pub fn cables(&self) -> &[Cable] {
        &self.cables
    }

    /// Actuators, in retargeting row order.
    pub fn actuators(&self) -> &[Actuator] {
        &self.actuators
    }

    /// The retargeting map (rows in actuator order).
    pub fn retargeting(&self) -> &Retargeting {
        &self.retargeting
    }

    /// The design note of each retargeting row (empty when none was given).
    pub fn retargeting_notes(&self) -> &[String] {
        &self.retargeting_notes
    }

    /// Index of the jaw servo.
    pub fn jaw_actuator(&self) -> usize {
        self.four_bar.actuator
    }

    /// Index of the actuator called `name`.
    pub fn actuator_index(&self, name: &str) -> Option<usize> {
        self.actuators.iter().position(|a| a.name == name)
    }

    /// Cables wound by actuator `index`.
    pub fn cables_of(&self, index: usize) -> impl Iterator<Item = (usize, &Cable)> + '_ {
        self.cables
            .iter()
            .enumerate()
            .filter(move |(_, c)| c.actuator == index)
    }

    /// The model with the rest slack of the cables for which `slack_m` gives a value replaced
    /// (free lengths recomputed): a design aid, so that some cables take no part in a
    /// measurement (see [`crate::design`]). A positive slack only lengthens a free segment, so
    /// the validated free-length bounds still hold.
    pub(crate) fn with_rest_slack(
        &self,
        slack_m: impl Fn(usize, &Cable) -> Option<f64>,
    ) -> HeadModel {
        let mut model = self.clone();
        for (i, cable) in model.cables.iter_mut().enumerate() {
            if let Some(slack) = slack_m(i, cable).filter(|s| *s >= cable.rest_slack_m) {
                cable.rest_free_length_m += slack - cable.rest_slack_m;
                cable.rest_slack_m = slack;
            }
        }
        model
    }

    /// The model with its retargeting map replaced (e.g. by a calibrated one). The new map must
    /// have the same actuators in the same order.
    pub fn with_retargeting(&self, retargeting: Retargeting) -> Result<HeadModel, ModelError> {
        let names: Vec<&str> = self.actuators.iter().map(|a| a.name.as_str()).collect();
        let given: Vec<&str> = retargeting
            .actuator_names()
            .iter()
            .map(String::as_str)
            .collect();
        if names != given {
            return Err(ModelError::Invalid {
                source_name: self.name.clone(),
                path: "retargeting".into(),
                message: format!(
                    "the map's actuators [{}] differ from the model's [{}]",
                    given.join(", "),
                    names.join(", ")
                ),
            });
        }
        let mut model = self.clone();
        model.retargeting = retargeting;
        Ok(model)
    }
}

fn syntax(source: &str, text: &str, e: &toml::de::Error) -> ModelError {
    let offset = e.span().map(|s| s.start).unwrap_or(0);
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    ModelError::Syntax {
        source_name: source.to_string(),
        line,
        column,
        message: e.message().trim().to_string(),
    }
}

/// A retargeting map as read: W by rows, the offsets and each row's note.
type RetargetingRows = (Vec<[f64; CHANNEL_COUNT]>, Vec<f64>, Vec<String>);

/// Turns a raw model into a [`HeadModel`], naming the field path of every problem.
struct Validator<'a> {
    source: &'a str,
}

type Result<T, E = ModelError> = std::result::Result<T, E>;

impl Validator<'_> {
    fn invalid(&self, path: impl Into<String>, message: impl Into<String>) -> ModelError {
        ModelError::Invalid {
            source_name: self.source.to_string(),
            path: path.into(),
            message: message.into(),
        }
    }

    fn finite(&self, path: &str, v: f64) -> Result<f64> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.invalid(path, format!("must be a finite number, got {v}")))
        }
    }

    fn positive(&self, path: &str, v: f64) -> Result<f64> {
        if self.finite(path, v)? > 0.0 {
            self.sensible(path, v)
        } else {
            Err(self.invalid(path, format!("must be > 0, got {v}")))
        }
    }

    fn non_negative(&self, path: &str, v: f64) -> Result<f64> {
        if self.finite(path, v)? >= 0.0 {
            self.sensible(path, v)
        } else {
            Err(self.invalid(path, format!("must be ≥ 0, got {v}")))
        }
    }

    /// `v` when it lies in the [`PHYSICAL_RANGES`] entry of `path`'s last field (if any).
    fn sensible(&self, path: &str, v: f64) -> Result<f64> {
        let last = path.rsplit('.').next().unwrap_or(path);
        let field = last.split('[').next().unwrap_or(last);
        match PHYSICAL_RANGES.iter().find(|(f, ..)| *f == field) {
            Some(&(_, min, max, unit)) if !(min..=max).contains(&v) => {
                let unit = if unit.is_empty() {
                    String::new()
                } else {
                    format!(" {unit}")
                };
                Err(self.invalid(
                    path,
                    format!(
                        "{v:e}{unit} is outside the physically sensible range \
                         [{min:e}, {max:e}]{unit} (sim::model::PHYSICAL_RANGES)"
                    ),
                ))
            }
            _ => Ok(v),
        }
    }

    fn vec3(&self, path: &str, v: raw::RawVec3) -> Result<Vec3> {
        for (i, c) in v.iter().enumerate() {
            if !c.is_finite() {
                return Err(self.invalid(
                    format!("{path}[{i}]"),
                    format!("must be a finite number, got {c}"),
                ));
            }
        }
        let [x, y, z] = v;
        Ok(Vec3::new(x, y, z))
    }

    fn range(
        &self,
        path: &str,
        min_field: &str,
        min: f64,
        max_field: &str,
        max: f64,
    ) -> Result<()> {
        self.finite(&format!("{path}.{min_field}"), min)?;
        self.finite(&format!("{path}.{max_field}"), max)?;
        if min < max {
            Ok(())
        } else {
            Err(self.invalid(
                format!("{path}.{min_field}"),
                format!("inverted range: {min_field} = {min} must be < {max_field} = {max}"),
            ))
        }
    }

    fn body(&self, path: &str, text: &str) -> Result<BodyId> {
        BodyId::parse(text).ok_or_else(|| {
            self.invalid(
                path,
                format!("`{text}` is not a body; use \"skull\" or \"jaw\""),
            )
        })
    }

    fn unique<'n>(&self, path: &str, names: impl Iterator<Item = &'n str>) -> Result<()> {
        let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
        for (i, name) in names.enumerate() {
            if name.trim().is_empty() {
                return Err(self.invalid(format!("{path}[{i}].name"), "must not be empty"));
            }
            if let Some(first) = seen.insert(name, i) {
                return Err(self.invalid(
                    format!("{path}[{i}].name"),
                    format!("`{name}` is already the name of {path}[{first}]"),
                ));
            }
        }
        Ok(())
    }

    fn model(&self, raw: raw::RawModel) -> Result<HeadModel> {
        if raw.format_version != FORMAT_VERSION {
            return Err(self.invalid(
                "format_version",
                format!(
                    "this program reads format version {FORMAT_VERSION}, the file is version {}",
                    raw.format_version
                ),
            ));
        }
        if raw.name.trim().is_empty() {
            return Err(self.invalid("name", "must not be empty"));
        }
        let skull = self.skull(&raw.skull)?;
        let actuators = self.actuators(&raw.actuators)?;
        let jaw = self.jaw(&raw.jaw)?;
        let four_bar_actuator = self.actuator_index(
            &actuators,
            "jaw.four_bar.actuator",
            &raw.jaw.four_bar.actuator,
        )?;
        let four_bar = self.four_bar(&raw.jaw.four_bar, &jaw, four_bar_actuator, &actuators)?;
        let anchors = self.anchors(&raw.anchors)?;
        let upper_contour = self.contour("upper", &raw.contours.upper, &anchors)?;
        let lower_contour = self.contour("lower", &raw.contours.lower, &anchors)?;

        self.unique("cables", raw.cables.iter().map(|c| c.name.as_str()))?;
        let cables = raw
            .cables
            .iter()
            .enumerate()
            .map(|(i, c)| self.cable(i, c, &actuators, four_bar_actuator, &anchors))
            .collect::<Result<Vec<_>>>()?;
        for (i, a) in actuators.iter().enumerate() {
            if i != four_bar_actuator && !cables.iter().any(|c| c.actuator == i) {
                return Err(self.invalid(
                    format!("actuators[{i}]"),
                    format!(
                        "`{}` drives neither the jaw's four-bar nor any cable",
                        a.name
                    ),
                ));
            }
        }
        let (retargeting, retargeting_notes) = self.retargeting(&raw.retargeting, &actuators)?;
        Ok(HeadModel {
            name: raw.name,
            description: raw.description,
            skull,
            jaw,
            four_bar,
            anchors,
            upper_contour,
            lower_contour,
            cables,
            actuators,
            retargeting,
            retargeting_notes,
        })
    }

    /// The index of the actuator named `name` (`path` is the field that names it).
    fn actuator_index(&self, actuators: &[Actuator], path: &str, name: &str) -> Result<usize> {
        actuators
            .iter()
            .position(|a| a.name == name)
            .ok_or_else(|| {
                let names: Vec<&str> = actuators.iter().map(|a| a.name.as_str()).collect();
                self.invalid(
                    path,
                    format!(
                        "no actuator named `{name}` (actuators are: {})",
                        names.join(", ")
                    ),
                )
            })
    }

    /// The index of the anchor named `name` (`path` is the field that names it).
    fn anchor_index(&self, anchors: &[Anchor], path: &str, name: &str) -> Result<usize> {
        anchors
            .iter()
            .position(|a| a.name == name)
            .ok_or_else(|| self.invalid(path, format!("no anchor named `{name}`")))
    }

    /// `contours.<name>`: at least two distinct anchors, no two neighbours at one point.
    fn contour(
        &self,
        name: &str,
        c: &Option<raw::RawContour>,
        anchors: &[Anchor],
    ) -> Result<Contour> {
        let Some(c) = c else {
            return Ok(Contour::default());
        };
        let path = format!("contours.{name}");
        if c.anchors.len() < 2 {
            return Err(self.invalid(
                format!("{path}.anchors"),
                format!(
                    "a contour needs at least 2 anchors, got {}",
                    c.anchors.len()
                ),
            ));
        }
        let mut indices = Vec::with_capacity(c.anchors.len());
        for (i, a) in c.anchors.iter().enumerate() {
            let index = self.anchor_index(anchors, &format!("{path}.anchors[{i}]"), a)?;
            if indices.contains(&index) {
                return Err(self.invalid(
                    format!("{path}.anchors[{i}]"),
                    format!("anchor `{a}` appears twice in the contour"),
                ));
            }
            indices.push(index);
        }
        for w in indices.windows(2) {
            if let (Some(a), Some(b)) = (
                w.first().and_then(|&i| anchors.get(i)),
                w.get(1).and_then(|&i| anchors.get(i)),
            ) && (a.rest_position_m - b.rest_position_m).norm() < 1e-4
            {
                return Err(self.invalid(
                    format!("{path}.anchors"),
                    format!("neighbours `{}` and `{}` coincide at rest", a.name, b.name),
                ));
            }
        }
        Ok(Contour {
            anchors: indices,
            stiffness_n_per_m: self
                .non_negative(&format!("{path}.stiffness_n_per_m"), c.stiffness_n_per_m)?,
            damping_n_s_per_m: self
                .non_negative(&format!("{path}.damping_n_s_per_m"), c.damping_n_s_per_m)?,
        })
    }

    /// `cables[i]`: its servo (not the jaw's), its anchor, a free segment of at least 1 mm at
    /// rest and at least [`MIN_FREE_CABLE_LENGTH_M`] over the servo's whole travel.
    fn cable(
        &self,
        i: usize,
        c: &raw::RawCable,
        actuators: &[Actuator],
        four_bar_actuator: usize,
        anchors: &[Anchor],
    ) -> Result<Cable> {
        let path = format!("cables[{i}]");
        let actuator = self.actuator_index(actuators, &format!("{path}.actuator"), &c.actuator)?;
        if actuator == four_bar_actuator {
            return Err(self.invalid(
                format!("{path}.actuator"),
                format!(
                    "`{}` drives the jaw's four-bar; it cannot also wind a cable",
                    c.actuator
                ),
            ));
        }
        let anchor = self.anchor_index(anchors, &format!("{path}.anchor"), &c.anchor)?;
        let routing_body = self.body(&format!("{path}.routing_body"), &c.routing_body)?;
        let routing_point_m = self.vec3(&format!("{path}.routing_point_m"), c.routing_point_m)?;
        let pulley_radius_m =
            self.positive(&format!("{path}.pulley_radius_m"), c.pulley_radius_m)?;
        let max_tension_n = self.positive(&format!("{path}.max_tension_n"), c.max_tension_n)?;
        let rest_slack_m = self.finite(&format!("{path}.rest_slack_m"), c.rest_slack_m)?;
        let Some(anchor_rest) = anchors.get(anchor).map(|a| a.rest_position_m) else {
            return Err(self.invalid(format!("{path}.anchor"), "no such anchor"));
        };
        let distance = (anchor_rest - routing_point_m).norm();
        if distance < 1e-3 {
            return Err(self.invalid(
                format!("{path}.routing_point_m"),
                format!(
                    "is {:.2} mm from anchor `{}`; a free cable segment needs ≥ 1 mm",
                    distance * 1e3,
                    c.anchor
                ),
            ));
        }
        let rest_free_length_m = distance + rest_slack_m;
        if rest_free_length_m < 1e-3 {
            return Err(self.invalid(
                format!("{path}.rest_slack_m"),
                format!(
                    "leaves a free length of {:.2} mm at rest; it must be ≥ 1 mm",
                    rest_free_length_m * 1e3
                ),
            ));
        }
        let Some(act) = actuators.get(actuator) else {
            return Err(self.invalid(format!("{path}.actuator"), "no such actuator"));
        };
        for (field, angle) in [
            ("travel_min_rad", act.travel_min_rad),
            ("travel_max_rad", act.travel_max_rad),
        ] {
            let free = rest_free_length_m - pulley_radius_m * angle;
            if free < MIN_FREE_CABLE_LENGTH_M {
                return Err(self.invalid(
                    format!("{path}.pulley_radius_m"),
                    format!(
                        "at actuators[{actuator}].{field} = {angle} rad the pulley (r = {pulley_radius_m} m) \
                         leaves a free length of {:.2} mm; it must stay ≥ {:.1} mm",
                        free * 1e3,
                        MIN_FREE_CABLE_LENGTH_M * 1e3
                    ),
                ));
            }
        }
        Ok(Cable {
            name: c.name.clone(),
            actuator,
            anchor,
            routing_body,
            routing_point_m,
            pulley_radius_m,
            max_tension_n,
            rest_slack_m,
            rest_free_length_m,
        })
    }

    fn skull(&self, raw: &raw::RawSkull) -> Result<Skull> {
        let outline_m = raw
            .outline_m
            .iter()
            .enumerate()
            .map(|(i, p)| self.vec3(&format!("skull.outline_m[{i}]"), *p))
            .collect::<Result<Vec<_>>>()?;
        let landmarks = raw
            .landmarks
            .iter()
            .enumerate()
            .map(|(i, l)| {
                Ok(Landmark {
                    name: l.name.clone(),
                    position_m: self
                        .vec3(&format!("skull.landmarks[{i}].position_m"), l.position_m)?,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Skull {
            outline_m,
            landmarks,
        })
    }

    fn jaw(&self, raw: &raw::RawJaw) -> Result<Jaw> {
        let axis = self.vec3("jaw.hinge_axis", raw.hinge_axis)?;
        if axis.norm() < 1e-9 {
            return Err(self.invalid("jaw.hinge_axis", "must be a non-zero direction"));
        }
        let inertia = self.vec3("jaw.inertia_kg_m2", raw.inertia_kg_m2)?;
        for (i, c) in inertia.iter().enumerate() {
            self.positive(&format!("jaw.inertia_kg_m2[{i}]"), *c)?;
        }
        if !(inertia.x + inertia.y >= inertia.z
            && inertia.y + inertia.z >= inertia.x
            && inertia.x + inertia.z >= inertia.y)
        {
            return Err(self.invalid(
                "jaw.inertia_kg_m2",
                "principal moments violate the triangle inequality (no rigid body has them)",
            ));
        }
        self.range(
            "jaw",
            "travel_min_rad",
            raw.travel_min_rad,
            "travel_max_rad",
            raw.travel_max_rad,
        )?;
        if !(raw.travel_min_rad <= 0.0 && raw.travel_max_rad >= 0.0) {
            return Err(self.invalid(
                "jaw.travel_min_rad",
                format!(
                    "the rest angle 0 must lie within [travel_min_rad, travel_max_rad] = [{}, {}]",
                    raw.travel_min_rad, raw.travel_max_rad
                ),
            ));
        }
        Ok(Jaw {
            hinge_position_m: self.vec3("jaw.hinge_position_m", raw.hinge_position_m)?,
            hinge_axis: axis.normalize(),
            mass_kg: self.positive("jaw.mass_kg", raw.mass_kg)?,
            center_of_mass_m: self.vec3("jaw.center_of_mass_m", raw.center_of_mass_m)?,
            inertia_kg_m2: inertia,
            travel_min_rad: raw.travel_min_rad,
            travel_max_rad: raw.travel_max_rad,
            outline_m: raw
                .outline_m
                .iter()
                .enumerate()
                .map(|(i, p)| self.vec3(&format!("jaw.outline_m[{i}]"), *p))
                .collect::<Result<Vec<_>>>()?,
        })
    }

    fn four_bar(
        &self,
        raw: &raw::RawFourBar,
        jaw: &Jaw,
        actuator: usize,
        actuators: &[Actuator],
    ) -> Result<FourBar> {
        let p = "jaw.four_bar";
        let servo = self.vec3(&format!("{p}.servo_position_m"), raw.servo_position_m)?;
        let horn = self.vec3(&format!("{p}.horn_attachment_m"), raw.horn_attachment_m)?;
        let jaw_attachment = self.vec3(&format!("{p}.jaw_attachment_m"), raw.jaw_attachment_m)?;
        let kinematics = FourBarKinematics::new(
            jaw.hinge_axis,
            jaw.hinge_position_m,
            servo,
            horn,
            jaw_attachment,
        )
        .map_err(|problem| match problem {
            FourBarProblem::HornOnAxis => self.invalid(
                format!("{p}.horn_attachment_m"),
                "lies on the servo axis: the horn has no length",
            ),
            FourBarProblem::JawAttachmentOnAxis => self.invalid(
                format!("{p}.jaw_attachment_m"),
                "lies on the hinge axis: the jaw lever has no length",
            ),
            FourBarProblem::RodTooShort => self.invalid(
                format!("{p}.jaw_attachment_m"),
                "the rod from the horn attachment has no length across the hinge axis",
            ),
        })?;
        let Some(act) = actuators.get(actuator) else {
            return Err(self.invalid(format!("{p}.actuator"), "no such actuator"));
        };
        // The linkage must close, stay away from dead points, be monotonic and keep the jaw in
        // its travel over the servo's whole travel (hard stop to hard stop).
        let samples = 400;
        let mut ratio_sign = 0.0;
        for i in 0..=samples {
            let s = act.travel_min_rad
                + (act.travel_max_rad - act.travel_min_rad) * i as f64 / samples as f64;
            let at = format!(
                "at servo angle {s:.3} rad (within actuators[{actuator}] `{}` travel [{}, {}] rad)",
                act.name, act.travel_min_rad, act.travel_max_rad
            );
            let Some(j) = kinematics.jaw_angle(s) else {
                return Err(self.invalid(p, format!("the linkage cannot close {at}")));
            };
            if j < jaw.travel_min_rad - 1e-9 || j > jaw.travel_max_rad + 1e-9 {
                return Err(self.invalid(
                    p,
                    format!(
                        "{at} the jaw would be at {j:.3} rad, outside jaw.travel [{}, {}] rad",
                        jaw.travel_min_rad, jaw.travel_max_rad
                    ),
                ));
            }
            let deviation = kinematics.transmission_deviation_rad(s, j);
            if deviation > MAX_TRANSMISSION_DEVIATION_RAD {
                return Err(self.invalid(
                    p,
                    format!(
                        "{at} the rod is {:.0}° from the jaw lever's normal (limit {:.0}°): too close to a dead point",
                        deviation.to_degrees(),
                        MAX_TRANSMISSION_DEVIATION_RAD.to_degrees()
                    ),
                ));
            }
            let r = kinematics.ratio(s, j);
            if ratio_sign == 0.0 {
                ratio_sign = r.signum();
            }
            if r.signum() != ratio_sign || r.abs() < 1e-3 {
                return Err(self.invalid(
                    p,
                    format!("{at} the jaw reverses direction (dθ_jaw/dθ_servo = {r:.4}): the horn passes a dead centre"),
                ));
            }
        }
        let horn_mass_kg = self.positive(&format!("{p}.horn_mass_kg"), raw.horn_mass_kg)?;
        let horn_inertia_kg_m2 =
            self.positive(&format!("{p}.horn_inertia_kg_m2"), raw.horn_inertia_kg_m2)?;
        let half = 0.5 * kinematics.horn_length_m;
        if horn_inertia_kg_m2 <= horn_mass_kg * half * half {
            return Err(self.invalid(
                format!("{p}.horn_inertia_kg_m2"),
                format!(
                    "{horn_inertia_kg_m2} kg·m² about the shaft is less than the horn's own mass \
                     at its centre gives (m·(L/2)² = {:.3e}); no body has it",
                    horn_mass_kg * half * half
                ),
            ));
        }
        Ok(FourBar {
            actuator,
            kinematics,
            horn_mass_kg,
            horn_inertia_kg_m2,
            rod_mass_kg: self.positive(&format!("{p}.rod_mass_kg"), raw.rod_mass_kg)?,
        })
    }

    fn anchors(&self, raw: &[raw::RawAnchor]) -> Result<Vec<Anchor>> {
        self.unique("anchors", raw.iter().map(|a| a.name.as_str()))?;
        raw.iter()
            .enumerate()
            .map(|(i, a)| {
                let p = format!("anchors[{i}]");
                Ok(Anchor {
                    name: a.name.clone(),
                    body: self.body(&format!("{p}.body"), &a.body)?,
                    rest_position_m: self
                        .vec3(&format!("{p}.rest_position_m"), a.rest_position_m)?,
                    mass_kg: self.positive(&format!("{p}.mass_kg"), a.mass_kg)?,
                    rest_stiffness_n_per_m: self.positive(
                        &format!("{p}.rest_stiffness_n_per_m"),
                        a.rest_stiffness_n_per_m,
                    )?,
                    rest_damping_n_s_per_m: self.non_negative(
                        &format!("{p}.rest_damping_n_s_per_m"),
                        a.rest_damping_n_s_per_m,
                    )?,
                })
            })
            .collect()
    }

    fn actuators(&self, raw: &[raw::RawActuator]) -> Result<Vec<Actuator>> {
        if raw.is_empty() {
            return Err(self.invalid("actuators", "a model needs at least the jaw servo"));
        }
        self.unique("actuators", raw.iter().map(|a| a.name.as_str()))?;
        raw.iter()
            .enumerate()
            .map(|(i, a)| {
                let p = format!("actuators[{i}]");
                let f = |field: &str| format!("{p}.{field}");
                self.range(&p, "travel_min_rad", a.travel_min_rad, "travel_max_rad", a.travel_max_rad)?;
                self.range(&p, "command_min_rad", a.command_min_rad, "command_max_rad", a.command_max_rad)?;
                for (field, v) in [("command_min_rad", a.command_min_rad), ("command_max_rad", a.command_max_rad)] {
                    if v < a.travel_min_rad || v > a.travel_max_rad {
                        return Err(self.invalid(
                            f(field),
                            format!(
                                "{v} rad lies outside the travel [travel_min_rad, travel_max_rad] = [{}, {}]",
                                a.travel_min_rad, a.travel_max_rad
                            ),
                        ));
                    }
                }
                if !(a.travel_min_rad <= 0.0 && a.travel_max_rad >= 0.0) {
                    return Err(self.invalid(
                        f("travel_min_rad"),
                        format!(
                            "the rest angle 0 must lie within the travel [{}, {}]",
                            a.travel_min_rad, a.travel_max_rad
                        ),
                    ));
                }
                let stall_torque_nm = self.positive(&f("stall_torque_nm"), a.stall_torque_nm)?;
                let torque_limit_nm = match a.torque_limit_nm {
                    None => stall_torque_nm,
                    Some(limit) => {
                        let limit = self.positive(&f("torque_limit_nm"), limit)?;
                        if limit > stall_torque_nm {
                            return Err(self.invalid(
                                f("torque_limit_nm"),
                                format!(
                                    "{limit} N·m is above the stall torque {stall_torque_nm} N·m: \
                                     a current limit cannot raise the motor's torque"
                                ),
                            ));
                        }
                        limit
                    }
                };
                Ok(Actuator {
                    name: a.name.clone(),
                    gear_ratio: self.positive(&f("gear_ratio"), a.gear_ratio)?,
                    rotor_inertia_kg_m2: self.positive(&f("rotor_inertia_kg_m2"), a.rotor_inertia_kg_m2)?,
                    stall_torque_nm,
                    torque_limit_nm,
                    no_load_speed_rad_s: self.positive(&f("no_load_speed_rad_s"), a.no_load_speed_rad_s)?,
                    travel_min_rad: a.travel_min_rad,
                    travel_max_rad: a.travel_max_rad,
                    command_min_rad: a.command_min_rad,
                    command_max_rad: a.command_max_rad,
                    kp_nm_per_rad: self.positive(&f("kp_nm_per_rad"), a.kp_nm_per_rad)?,
                    kd_nm_s_per_rad: self.non_negative(&f("kd_nm_s_per_rad"), a.kd_nm_s_per_rad)?,
                    ki_nm_per_rad_s: self.non_negative(&f("ki_nm_per_rad_s"), a.ki_nm_per_rad_s)?,
                    integral_limit_nm: self.non_negative(&f("integral_limit_nm"), a.integral_limit_nm)?,
                    command_rate_hz: self.positive(&f("command_rate_hz"), a.command_rate_hz)?,
                    latency_s: self.non_negative(&f("latency_s"), a.latency_s)?,
                    command_lead_s: self.non_negative(&f("command_lead_s"), a.command_lead_s)?,
                    deadband_rad: self.non_negative(&f("deadband_rad"), a.deadband_rad)?,
                    backlash_rad: self.non_negative(&f("backlash_rad"), a.backlash_rad)?,
                    viscous_friction_nm_s_per_rad: self.non_negative(&f("viscous_friction_nm_s_per_rad"), a.viscous_friction_nm_s_per_rad)?,
                    hard_stop_stiffness_nm_per_rad: self.positive(&f("hard_stop_stiffness_nm_per_rad"), a.hard_stop_stiffness_nm_per_rad)?,
                    hard_stop_damping_nm_s_per_rad: self.non_negative(&f("hard_stop_damping_nm_s_per_rad"), a.hard_stop_damping_nm_s_per_rad)?,
                })
            })
            .collect()
    }

    fn retargeting(
        &self,
        raw: &raw::RawRetargeting,
        actuators: &[Actuator],
    ) -> Result<(Retargeting, Vec<String>)> {
        let k = actuators.len();
        let names: Vec<String> = actuators.iter().map(|a| a.name.clone()).collect();
        let ridge = match raw.inverse_ridge {
            Some(r) => self.positive("retargeting.inverse_ridge", r)?,
            None => DEFAULT_INVERSE_RIDGE,
        };
        let (w, offset, notes) = match (&raw.w, raw.rows.is_empty()) {
            (Some(_), false) => {
                return Err(self.invalid(
                    "retargeting",
                    "give either `rows` or `w` (with `offset`), not both",
                ));
            }
            (None, true) => {
                return Err(self.invalid(
                    "retargeting",
                    "no map: give `[[retargeting.rows]]` (one per actuator) or `w`",
                ));
            }
            (Some(dense), true) => self.dense_map(dense, raw.offset.as_deref(), k)?,
            (None, false) => {
                if raw.offset.is_some() {
                    return Err(self.invalid(
                        "retargeting.offset",
                        "with `rows`, give each row's `offset` instead",
                    ));
                }
                self.row_map(&raw.rows, &names)?
            }
        };
        let mut w = w;
        for (i, c) in raw.corrections.iter().enumerate() {
            let path = format!("retargeting.corrections[{i}]");
            let Some(a) = names.iter().position(|n| *n == c.actuator) else {
                return Err(self.invalid(
                    format!("{path}.actuator"),
                    format!("the model has no actuator `{}`", c.actuator),
                ));
            };
            let Some(channel) = Channel::from_name(&c.channel) else {
                return Err(self.invalid(
                    format!("{path}.channel"),
                    format!("`{}` is not an ARKit lip blendshape", c.channel),
                ));
            };
            let add = self.finite(&format!("{path}.add"), c.add)?;
            if let Some(entry) = w.get_mut(a).and_then(|row| row.get_mut(channel.index())) {
                *entry += add;
            }
        }
        let map = Retargeting::with_inverse_ridge(names, w, offset, ridge)
            .map_err(|e| self.invalid("retargeting", e.to_string()))?;
        Ok((map, notes))
    }

    /// A dense `retargeting.w` (one row of [`CHANNEL_COUNT`] weights per actuator) and its
    /// `offset`.
    fn dense_map(
        &self,
        dense: &[Vec<f64>],
        offset: Option<&[f64]>,
        k: usize,
    ) -> Result<RetargetingRows> {
        if dense.len() != k {
            return Err(self.invalid(
                "retargeting.w",
                format!(
                    "has {} rows; expected {k}, one per actuator in [[actuators]] order",
                    dense.len()
                ),
            ));
        }
        let mut w = Vec::with_capacity(k);
        for (r, row) in dense.iter().enumerate() {
            if row.len() != CHANNEL_COUNT {
                return Err(self.invalid(
                    format!("retargeting.w[{r}]"),
                    format!(
                        "has {} columns; expected {CHANNEL_COUNT} (the ARKit lip channels from jawForward to mouthUpperUpRight)",
                        row.len()
                    ),
                ));
            }
            let mut out = [0.0; CHANNEL_COUNT];
            for (c, (o, v)) in out.iter_mut().zip(row).enumerate() {
                *o = self.finite(&format!("retargeting.w[{r}][{c}]"), *v)?;
            }
            w.push(out);
        }
        let offset = match offset {
            Some(o) if o.len() != k => {
                return Err(self.invalid(
                    "retargeting.offset",
                    format!("has {} entries; expected {k}, one per actuator", o.len()),
                ));
            }
            Some(o) => o
                .iter()
                .enumerate()
                .map(|(i, v)| self.finite(&format!("retargeting.offset[{i}]"), *v))
                .collect::<Result<Vec<_>>>()?,
            None => vec![0.0; k],
        };
        Ok((w, offset, vec![String::new(); k]))
    }

    /// `[[retargeting.rows]]`: one row per actuator, by name, with its weights by channel name.
    fn row_map(&self, rows_in: &[raw::RawRow], names: &[String]) -> Result<RetargetingRows> {
        let k = names.len();
        let mut w: Vec<Option<[f64; CHANNEL_COUNT]>> = vec![None; k];
        let mut offset = vec![0.0; k];
        let mut notes = vec![String::new(); k];
        for (r, row) in rows_in.iter().enumerate() {
            let p = format!("retargeting.rows[{r}]");
            let Some(index) = names.iter().position(|n| *n == row.actuator) else {
                return Err(self.invalid(
                    format!("{p}.actuator"),
                    format!(
                        "no actuator named `{}` (actuators are: {})",
                        row.actuator,
                        names.join(", ")
                    ),
                ));
            };
            let Some(slot) = w.get_mut(index) else {
                return Err(self.invalid(format!("{p}.actuator"), "no such actuator"));
            };
            if slot.is_some() {
                return Err(self.invalid(
                    format!("{p}.actuator"),
                    format!("actuator `{}` already has a row", row.actuator),
                ));
            }
            let mut out = [0.0; CHANNEL_COUNT];
            for (name, v) in &row.weights {
                let Some(channel) = Channel::from_name(name) else {
                    return Err(self.invalid(
                        format!("{p}.weights.{name}"),
                        format!("`{name}` is not an ARKit lip blendshape"),
                    ));
                };
                if let Some(o) = out.get_mut(channel.index()) {
                    *o = self.finite(&format!("{p}.weights.{name}"), *v)?;
                }
            }
            *slot = Some(out);
            if let Some(o) = offset.get_mut(index) {
                *o = self.finite(&format!("{p}.offset"), row.offset)?;
            }
            if let Some(n) = notes.get_mut(index) {
                n.clone_from(&row.note);
            }
        }
        let mut rows = Vec::with_capacity(k);
        for (i, (row, name)) in w.into_iter().zip(names).enumerate() {
            let Some(row) = row else {
                return Err(self.invalid(
                    "retargeting.rows",
                    format!(
                        "no row for actuator `{name}` (actuators[{i}]); every actuator needs one"
                    ),
                ));
            };
            rows.push(row);
        }
        Ok((rows, offset, notes))
    }
}

#[cfg(test)]
mod tests;
