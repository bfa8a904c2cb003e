//! The model file as written: serde mirrors of the TOML tables, before validation.
//!
//! Every struct denies unknown fields; [`super::keys`] checks the keys first so that a wrong
//! unit or a typo gets an error that names the field path and the expected field. Field names
//! carry their unit (`_m`, `_kg`, `_nm`, …); vectors are `[x, y, z]` in the skull frame (see
//! [`super`]).

use std::collections::BTreeMap;

use serde::Deserialize;

/// A point or direction `[x, y, z]`.
pub(crate) type RawVec3 = [f64; 3];

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawModel {
    /// Format version of the file; 1.
    pub format_version: u32,
    pub name: String,
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub skull: RawSkull,
    pub jaw: RawJaw,
    #[serde(default)]
    pub anchors: Vec<RawAnchor>,
    #[serde(default)]
    pub contours: RawContours,
    #[serde(default)]
    pub cables: Vec<RawCable>,
    pub actuators: Vec<RawActuator>,
    pub retargeting: RawRetargeting,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawSkull {
    #[serde(default)]
    pub outline_m: Vec<RawVec3>,
    #[serde(default)]
    pub landmarks: Vec<RawLandmark>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawLandmark {
    pub name: String,
    pub position_m: RawVec3,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawJaw {
    pub hinge_position_m: RawVec3,
    pub hinge_axis: RawVec3,
    pub mass_kg: f64,
    pub center_of_mass_m: RawVec3,
    pub inertia_kg_m2: RawVec3,
    pub travel_min_rad: f64,
    pub travel_max_rad: f64,
    #[serde(default)]
    pub outline_m: Vec<RawVec3>,
    pub four_bar: RawFourBar,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFourBar {
    pub actuator: String,
    pub servo_position_m: RawVec3,
    pub horn_attachment_m: RawVec3,
    pub jaw_attachment_m: RawVec3,
    pub horn_mass_kg: f64,
    pub horn_inertia_kg_m2: f64,
    pub rod_mass_kg: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawAnchor {
    pub name: String,
    pub body: String,
    pub rest_position_m: RawVec3,
    pub mass_kg: f64,
    pub rest_stiffness_n_per_m: f64,
    pub rest_damping_n_s_per_m: f64,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawContours {
    pub upper: Option<RawContour>,
    pub lower: Option<RawContour>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawContour {
    pub anchors: Vec<String>,
    pub stiffness_n_per_m: f64,
    pub damping_n_s_per_m: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCable {
    pub name: String,
    pub actuator: String,
    pub anchor: String,
    pub routing_body: String,
    pub routing_point_m: RawVec3,
    pub pulley_radius_m: f64,
    pub max_tension_n: f64,
    #[serde(default)]
    pub rest_slack_m: f64,
}

/// One `[[actuators]]` table as written. Flat, with one field per key of the file (22), because
/// the file's tables are flat (see [`crate::model::Actuator`]).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawActuator {
    pub name: String,
    pub gear_ratio: f64,
    pub rotor_inertia_kg_m2: f64,
    pub stall_torque_nm: f64,
    pub torque_limit_nm: Option<f64>,
    pub no_load_speed_rad_s: f64,
    pub travel_min_rad: f64,
    pub travel_max_rad: f64,
    pub command_min_rad: f64,
    pub command_max_rad: f64,
    pub kp_nm_per_rad: f64,
    pub kd_nm_s_per_rad: f64,
    #[serde(default)]
    pub ki_nm_per_rad_s: f64,
    #[serde(default)]
    pub integral_limit_nm: f64,
    pub command_rate_hz: f64,
    #[serde(default)]
    pub latency_s: f64,
    #[serde(default)]
    pub command_lead_s: f64,
    #[serde(default)]
    pub deadband_rad: f64,
    #[serde(default)]
    pub backlash_rad: f64,
    #[serde(default)]
    pub viscous_friction_nm_s_per_rad: f64,
    pub hard_stop_stiffness_nm_per_rad: f64,
    pub hard_stop_damping_nm_s_per_rad: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRetargeting {
    pub inverse_ridge: Option<f64>,
    #[serde(default)]
    pub rows: Vec<RawRow>,
    #[serde(default)]
    pub corrections: Vec<RawCorrection>,
    pub w: Option<Vec<Vec<f64>>>,
    pub offset: Option<Vec<f64>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCorrection {
    pub actuator: String,
    pub channel: String,
    pub add: f64,
    #[serde(default)]
    #[allow(dead_code)] // documentation in the file, not used by the map
    pub note: String,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRow {
    pub actuator: String,
    #[serde(default)]
    pub offset: f64,
    #[serde(default)]
    pub note: String,
    pub weights: BTreeMap<String, f64>,
}
