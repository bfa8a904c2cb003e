//! The head model as an MJCF file for MuJoCo (≥ 3.2; checked on 4.1): [`to_mjcf`].
//!
//! # Frames and units
//! SI units throughout (metres, kilograms, seconds, radians, newtons). MuJoCo's world is z up;
//! the skull frame (x to the robot's left, y up, z forward) maps onto it by the cyclic rotation
//! `x_skull → y_world, y_skull → z_world, z_skull → x_world` (120° about (1, 1, 1), quaternion
//! `0.5 0.5 0.5 0.5`), so the world is x forward, y left, z up, MuJoCo's usual convention. That
//! rotation is the `skull` body's `quat`; everything inside the skull is written in skull-frame
//! coordinates, exactly as in the model file, with the mouth at rest (jaw closed, every servo at
//! 0 rad) as `qpos0`. Gravity is given in the skull frame ([`MjcfOptions::gravity_m_s2`]) and
//! written rotated into the world.
//!
//! # What maps to what
//! - **Skull**: the `skull` body, fixed (no joint); its landmarks as sites.
//! - **Jaw**: the `jaw` body on the hinge joint `jaw_hinge` (limited to the jaw's travel), with
//!   its mass, centre of mass and inertia plus half the rod's mass at the rod end (`fullinertia`
//!   about the combined centre of mass), as in the twin.
//! - **Jaw servo**: the body `<actuator>_servo` (the horn) on the hinge joint `<actuator>_servo`
//!   about the servo shaft, with the horn's inertia plus half the rod's mass at its tip; the
//!   motor's reflected inertia `J·N²` is the joint's `armature`, the gearbox's viscous friction
//!   its `damping`, the servo travel its `range` (the hard stops: a limit with `solreflimit` in
//!   MuJoCo's direct stiffness/damping form, normalised by the servo's own inertia).
//! - **Rod**: massless, the spatial tendon `<actuator>_rod` from the horn tip to the rod end on
//!   the jaw, held at its rest length by an equality constraint (`<equality><tendon>`): the
//!   loop's closure. Stiff: `solref` 2 steps, impedance 0.9999.
//! - **Lip anchors**: a body per anchor with three slide joints `<anchor>_x/_y/_z` (skull axes;
//!   rotations locked, as in the twin), a child of the skull or of the jaw (the body it rests
//!   on). The skin to rest is the joints' `stiffness` and `damping`; `springref` offsets the
//!   rest point by `m·g/k` so the anchor rests at its position under gravity, as in the twin.
//! - **Contours**: a spatial tendon `<contour>_lip_<a>__<b>` between each pair of neighbours
//!   with `stiffness`, `damping` and `springlength` = the rest distance.
//! - **Cables and lip servos**: each lip servo is a *reel*: the body `<actuator>_servo` with a
//!   slide joint `<actuator>_servo` along −z (into the head) behind its sheath exits, whose
//!   position is the cable wound, `r·θ`. Each cable is the spatial tendon `<cable>` from its
//!   anchor through its sheath exit (`<cable>_exit`, on the skull or the jaw) to its reel site
//!   (`<cable>_reel`, [`REEL_OFFSET_M`] behind the exit), limited above at the total length at
//!   rest plus the rest slack: it can only pull, and goes slack below it, with
//!   `L_free = |anchor − exit| ≤ L_rest + slack − r·θ` exactly. The reflected inertia is the
//!   slide's armature `J·N²/r²`, the friction its damping `c/r²`, the travel its range `r·θ`.
//! - **Actuators**: a `motor` per model actuator, named as in the model, with `gear` 1 on the
//!   jaw servo and `1/r` on a reel, so `ctrl` is the output torque in N·m and the actuator
//!   length the servo angle in rad; `ctrlrange` is the current limit.
//! - **The servo law** (command link, position loop with deadband and integral, torque–speed
//!   envelope, current limit) has no MJCF element: its parameters are exported as
//!   `<custom><numeric>` fields `<actuator>.<field>` (the model's field names and units), for a
//!   controller to read; the cables' `<cable>.rest_free_length_m`, `.pulley_radius_m`,
//!   `.rest_slack_m`, `.max_tension_n` likewise.
//!
//! # What differs by design
//! Servo backlash (`backlash_rad`) is exported as a parameter only: MJCF has no joint play, so
//! in MuJoCo motor and output are one (the twin's play is ±2.5 mrad on head14). MuJoCo's
//! constraints are soft (here: stiff, 2 ms time constant, impedance 0.9999) where rapier's rod
//! has its own 500 Hz softness; neither model has contact. The skull and jaw outlines are
//! drawing data and are not exported; the retargeting map W is not part of the mechanism.
//!
//! # What cannot be expressed
//! A lip servo whose cables have different pulley radii or sheath exits on different bodies
//! (one reel cannot wind them): [`MjcfError::Unsupported`] names the field.

use std::fmt::Write as _;

use nalgebra::Matrix3;

use crate::config::SimConfig;
use crate::fourbar::Vec3;
use crate::model::{Actuator, BodyId, HeadModel};

/// How far behind its sheath exit a cable's reel site sits at rest, m (along −z of the skull
/// frame). Any length works: only its change (the cable wound) matters.
pub const REEL_OFFSET_M: f64 = 0.02;

/// The reel bodies' own mass, kg: MuJoCo needs a moving body to have mass; the reflected
/// inertia (the joint's armature, ≈ 2–8 kg at the cable) dwarfs it.
const REEL_MASS_KG: f64 = 1e-6;

/// Rotational inertia given to the point masses (anchors, reels), kg·m², as in the twin.
const POINT_INERTIA_KG_M2: f64 = 1e-9;

/// Constraint time constant of the rod closure and the cable limits, in steps (MuJoCo's advice:
/// at least 2).
const STIFF_TIME_CONSTANT_STEPS: f64 = 2.0;

/// The impedance of the stiff constraints (MuJoCo's largest is 0.9999).
const STIFF_IMPEDANCE: &str = "0.9999 0.9999 0.001 0.5 2";

/// Settings of the export that are not part of the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MjcfOptions {
    /// `<option timestep>`, s: the twin's step.
    pub timestep_s: f64,
    /// Gravity in the skull frame, m/s² (written rotated into MuJoCo's world).
    pub gravity_m_s2: [f64; 3],
}

impl MjcfOptions {
    /// The step and gravity of a twin configuration.
    pub fn from_config(config: &SimConfig) -> Self {
        MjcfOptions {
            timestep_s: 1.0 / config.step_hz,
            gravity_m_s2: config.gravity_m_s2,
        }
    }
}

impl Default for MjcfOptions {
    fn default() -> Self {
        MjcfOptions::from_config(&SimConfig::default())
    }
}

/// Why a model cannot be written as MJCF.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MjcfError {
    /// A field has no MJCF counterpart in this mapping.
    #[error("{field}: cannot be expressed in MJCF: {reason}")]
    Unsupported {
        /// The field path, as in model-file errors (`cables[11].pulley_radius_m`).
        field: String,
        /// Why.
        reason: String,
    },
    /// An option is out of range.
    #[error("MJCF export option {field}: {reason}")]
    BadOption {
        /// The option.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
}

/// The skull-to-world rotation as a quaternion (w, x, y, z): see the module documentation.
pub const SKULL_QUAT_WXYZ: [f64; 4] = [0.5, 0.5, 0.5, 0.5];

/// Skull-frame vector to MuJoCo world: `(x, y, z)_skull → (z, x, y)_world`.
pub fn skull_to_world(v: [f64; 3]) -> [f64; 3] {
    [v[2], v[0], v[1]]
}

/// Escapes text for an XML attribute value (double-quoted).
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\n' => out.push_str("&#10;"),
            '\t' => out.push_str("&#9;"),
            c if (c as u32) < 0x20 => {}
            c => out.push(c),
        }
    }
    out
}

/// Escapes text for an XML comment (no `--`).
fn comment(text: &str) -> String {
    text.replace("--", "- -")
}

fn num(x: f64) -> String {
    // Shortest round-trip form; -0 written as 0.
    if x == 0.0 { "0".into() } else { format!("{x}") }
}

fn nums(xs: &[f64]) -> String {
    xs.iter().map(|x| num(*x)).collect::<Vec<_>>().join(" ")
}

fn v3(v: &Vec3) -> String {
    nums(&[v.x, v.y, v.z])
}

/// A small XML writer: elements with escaped attributes, indented.
struct Xml {
    out: String,
    depth: usize,
}

impl Xml {
    fn indent(&mut self) {
        for _ in 0..self.depth {
            self.out.push_str("  ");
        }
    }
    fn attrs(&mut self, attrs: &[(&str, String)]) {
        for (k, v) in attrs {
            let _ = write!(self.out, " {k}=\"{}\"", escape(v));
        }
    }
    fn open(&mut self, tag: &str, attrs: &[(&str, String)]) {
        self.indent();
        let _ = write!(self.out, "<{tag}");
        self.attrs(attrs);
        self.out.push_str(">\n");
        self.depth += 1;
    }
    fn close(&mut self, tag: &str) {
        self.depth = self.depth.saturating_sub(1);
        self.indent();
        let _ = writeln!(self.out, "</{tag}>");
    }
    fn empty(&mut self, tag: &str, attrs: &[(&str, String)]) {
        self.indent();
        let _ = write!(self.out, "<{tag}");
        self.attrs(attrs);
        self.out.push_str("/>\n");
    }
    fn comment(&mut self, text: &str) {
        self.indent();
        let _ = writeln!(self.out, "<!-- {} -->", comment(text));
    }
}

/// Mass, centre of mass and inertia about it (skull frame) of a set of parts.
#[derive(Debug, Clone, Copy)]
struct MassProps {
    mass: f64,
    com: Vec3,
    inertia: Matrix3<f64>,
}

impl MassProps {
    fn body(mass: f64, com: Vec3, inertia: Matrix3<f64>) -> Self {
        MassProps { mass, com, inertia }
    }
    fn point(mass: f64, at: Vec3) -> Self {
        MassProps::body(mass, at, Matrix3::zeros())
    }
    /// The two combined (parallel-axis theorem).
    fn add(self, other: MassProps) -> MassProps {
        let mass = self.mass + other.mass;
        let com = (self.com * self.mass + other.com * other.mass) / mass;
        let shift = |p: &MassProps| {
            let d = p.com - com;
            (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * p.mass
        };
        MassProps {
            mass,
            com,
            inertia: self.inertia + shift(&self) + other.inertia + shift(&other),
        }
    }
    fn inertial(&self, x: &mut Xml) {
        let i = &self.inertia;
        x.empty(
            "inertial",
            &[
                ("pos", v3(&self.com)),
                ("mass", num(self.mass)),
                (
                    "fullinertia",
                    nums(&[
                        i[(0, 0)],
                        i[(1, 1)],
                        i[(2, 2)],
                        i[(0, 1)],
                        i[(0, 2)],
                        i[(1, 2)],
                    ]),
                ),
            ],
        );
    }
}

/// The `solreflimit` of a servo's hard stops: MuJoCo's direct form `(−k/J, −c/J)`, the stop's
/// stiffness and damping per unit of the servo's own inertia `inertia` (at the joint).
fn stop_solref(a: &Actuator, inertia: f64) -> String {
    nums(&[
        -a.hard_stop_stiffness_nm_per_rad / inertia,
        -(a.hard_stop_damping_nm_s_per_rad.max(0.0)) / inertia,
    ])
}

/// The servo-law parameters exported as custom numerics: `(field, value)`.
fn servo_fields(a: &Actuator) -> [(&'static str, f64); 17] {
    [
        ("gear_ratio", a.gear_ratio),
        ("rotor_inertia_kg_m2", a.rotor_inertia_kg_m2),
        ("stall_torque_nm", a.stall_torque_nm),
        ("torque_limit_nm", a.torque_limit_nm),
        ("no_load_speed_rad_s", a.no_load_speed_rad_s),
        ("travel_min_rad", a.travel_min_rad),
        ("travel_max_rad", a.travel_max_rad),
        ("command_min_rad", a.command_min_rad),
        ("command_max_rad", a.command_max_rad),
        ("kp_nm_per_rad", a.kp_nm_per_rad),
        ("kd_nm_s_per_rad", a.kd_nm_s_per_rad),
        ("ki_nm_per_rad_s", a.ki_nm_per_rad_s),
        ("integral_limit_nm", a.integral_limit_nm),
        ("command_rate_hz", a.command_rate_hz),
        ("latency_s", a.latency_s),
        ("command_lead_s", a.command_lead_s),
        ("deadband_rad", a.deadband_rad),
    ]
}

/// Writes `model` as an MJCF document (see the module documentation for the mapping).
///
/// The phases, in document order: check the options, lay out one reel per lip servo (or name
/// the field that cannot be expressed), then write the header (compiler, options, defaults),
/// the body tree (skull, jaw servo horn, anchors, reels and sheath exits, jaw), the tendons
/// (rod, contours, cables), the rod's closure, the motors and the custom numerics.
pub fn to_mjcf(model: &HeadModel, options: &MjcfOptions) -> Result<String, MjcfError> {
    check_options(options)?;
    let export = Export::new(model, options, reels(model)?);
    let mut x = Xml {
        out: String::new(),
        depth: 0,
    };
    export.header(&mut x);
    export.worldbody(&mut x);
    export.tendons(&mut x);
    export.equality(&mut x);
    export.actuators(&mut x);
    export.custom(&mut x);
    x.close("mujoco");
    Ok(x.out)
}

/// The options' ranges: a positive finite step, finite gravity.
fn check_options(options: &MjcfOptions) -> Result<(), MjcfError> {
    if !(options.timestep_s.is_finite() && options.timestep_s > 0.0) {
        return Err(MjcfError::BadOption {
            field: "timestep_s",
            reason: format!("must be > 0, got {}", options.timestep_s),
        });
    }
    if !options.gravity_m_s2.iter().all(|g| g.is_finite()) {
        return Err(MjcfError::BadOption {
            field: "gravity_m_s2",
            reason: format!("must be finite, got {:?}", options.gravity_m_s2),
        });
    }
    Ok(())
}

/// One reel per lip servo, per actuator: its pulley radius (m) and the body its sheath exits
/// are on; `None` for an actuator without cables (the jaw servo). The cables of one servo must
/// share a pulley radius and a routing body, or the field that differs is the error.
fn reels(model: &HeadModel) -> Result<Vec<Option<(f64, BodyId)>>, MjcfError> {
    let mut reels: Vec<Option<(f64, BodyId)>> = vec![None; model.actuators().len()];
    for (i, c) in model.cables().iter().enumerate() {
        let Some(slot) = reels.get_mut(c.actuator) else {
            continue;
        };
        match *slot {
            None => *slot = Some((c.pulley_radius_m, c.routing_body)),
            Some((r, body)) => {
                if r != c.pulley_radius_m {
                    return Err(MjcfError::Unsupported {
                        field: format!("cables[{i}].pulley_radius_m"),
                        reason: format!(
                            "{} m, but another cable of the same servo is wound on {r} m; one \
                             MJCF reel winds every cable of a servo at one radius",
                            c.pulley_radius_m
                        ),
                    });
                }
                if body != c.routing_body {
                    return Err(MjcfError::Unsupported {
                        field: format!("cables[{i}].routing_body"),
                        reason: "another cable of the same servo has its sheath exit on the \
                                 other body; one MJCF reel rides on one body"
                            .into(),
                    });
                }
            }
        }
    }
    Ok(reels)
}

/// What every phase of the export reads: the model, its reels and the settings derived from
/// the options.
struct Export<'a> {
    model: &'a HeadModel,
    options: &'a MjcfOptions,
    /// Per actuator, see [`reels`].
    reels: Vec<Option<(f64, BodyId)>>,
    /// Gravity in the skull frame, m/s².
    gravity_m_s2: Vec3,
    /// `solref` of the rod closure and the cable limits: [`STIFF_TIME_CONSTANT_STEPS`] steps,
    /// critically damped.
    stiff_solref: String,
    /// The jaw servo's name (its horn body, joint, rod tendon and sites are named after it);
    /// `jaw` when the model's jaw actuator index names no actuator.
    jaw_servo_name: String,
}

impl<'a> Export<'a> {
    fn new(
        model: &'a HeadModel,
        options: &'a MjcfOptions,
        reels: Vec<Option<(f64, BodyId)>>,
    ) -> Self {
        Export {
            model,
            options,
            reels,
            gravity_m_s2: Vec3::from(options.gravity_m_s2),
            stiff_solref: nums(&[STIFF_TIME_CONSTANT_STEPS * options.timestep_s, 1.0]),
            jaw_servo_name: model
                .actuators()
                .get(model.jaw_actuator())
                .map_or_else(|| "jaw".to_string(), |a| a.name.clone()),
        }
    }

    /// The XML declaration, the frame comment, `<mujoco>` opened, the compiler settings, the
    /// options (step, gravity in the world, Euler), the model's description and the defaults.
    fn header(&self, x: &mut Xml) {
        let model = self.model;
        x.out
            .push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
        let _ = writeln!(
            x.out,
            "<!-- {} exported by lipbench (sim::mjcf). SI units. World: x forward, y left, z up; \
             skull frame (x left, y up, z forward) = the skull body, quat 0.5 0.5 0.5 0.5. -->",
            comment(model.name())
        );
        x.open("mujoco", &[("model", model.name().to_string())]);
        x.empty(
            "compiler",
            &[
                ("angle", "radian".into()),
                ("autolimits", "true".into()),
                ("inertiafromgeom", "false".into()),
            ],
        );
        x.empty(
            "option",
            &[
                ("timestep", num(self.options.timestep_s)),
                ("gravity", nums(&skull_to_world(self.options.gravity_m_s2))),
                ("integrator", "Euler".into()),
            ],
        );
        if !model.description().is_empty() {
            x.open("custom", &[]);
            x.empty(
                "text",
                &[
                    ("name", "description".into()),
                    ("data", model.description().to_string()),
                ],
            );
            x.close("custom");
        }
        x.open("default", &[]);
        x.empty(
            "geom",
            &[
                ("contype", "0".into()),
                ("conaffinity", "0".into()),
                ("group", "1".into()),
            ],
        );
        x.empty("site", &[("size", "0.0015".into())]);
        x.empty("tendon", &[("width", "0.0005".into())]);
        x.close("default");
    }

    /// The body tree: the skull (its landmarks, the jaw servo's horn, the anchors, reels and
    /// sheath exits that ride on it) and within it the jaw with its own.
    fn worldbody(&self, x: &mut Xml) {
        x.open("worldbody", &[]);
        x.open(
            "body",
            &[("name", "skull".into()), ("quat", nums(&SKULL_QUAT_WXYZ))],
        );
        for l in &self.model.skull().landmarks {
            x.empty(
                "site",
                &[("name", l.name.clone()), ("pos", v3(&l.position_m))],
            );
        }
        self.horn(x);
        self.anchors(x, BodyId::Skull);
        self.cable_ends(x, BodyId::Skull);
        self.jaw(x);
        x.close("body");
        x.close("worldbody");
    }

    /// The jaw servo's horn on its hinge about the servo shaft (nothing without a jaw servo).
    fn horn(&self, x: &mut Xml) {
        let Some(a) = self.model.actuators().get(self.model.jaw_actuator()) else {
            return;
        };
        let fb = self.model.four_bar();
        let kin = &fb.kinematics;
        let name = &self.jaw_servo_name;
        let shaft = kin.servo_m + kin.axis * (kin.horn_attachment_m - kin.servo_m).dot(&kin.axis);
        let horn_com = (shaft + kin.horn_attachment_m) * 0.5;
        let horn_own = fb.horn_inertia_kg_m2 - fb.horn_mass_kg * (0.5 * kin.horn_length_m).powi(2);
        let horn = MassProps::body(
            fb.horn_mass_kg,
            horn_com,
            Matrix3::identity() * horn_own.max(POINT_INERTIA_KG_M2),
        )
        .add(MassProps::point(
            0.5 * fb.rod_mass_kg,
            kin.horn_attachment_m,
        ));
        x.comment(&format!(
            "{}: the jaw servo's horn; armature = reflected rotor inertia J·N²",
            a.name
        ));
        x.open("body", &[("name", format!("{name}_servo"))]);
        horn.inertial(x);
        x.empty(
            "joint",
            &[
                ("name", format!("{name}_servo")),
                ("type", "hinge".into()),
                ("pos", v3(&shaft)),
                ("axis", v3(&kin.axis)),
                ("armature", num(a.reflected_inertia_kg_m2())),
                ("damping", num(a.viscous_friction_nm_s_per_rad)),
                ("limited", "true".into()),
                ("range", nums(&[a.travel_min_rad, a.travel_max_rad])),
                ("solreflimit", stop_solref(a, a.reflected_inertia_kg_m2())),
                ("solimplimit", STIFF_IMPEDANCE.into()),
            ],
        );
        x.empty(
            "geom",
            &[
                ("type", "capsule".into()),
                (
                    "fromto",
                    format!("{} {}", v3(&shaft), v3(&kin.horn_attachment_m)),
                ),
                ("size", "0.002".into()),
                ("rgba", "0.3 0.3 0.8 1".into()),
            ],
        );
        x.empty(
            "site",
            &[
                ("name", format!("{name}_horn_tip")),
                ("pos", v3(&kin.horn_attachment_m)),
            ],
        );
        x.close("body");
    }

    /// The jaw on its hinge, with half the rod's mass at the rod end, its outline, the rod-end
    /// site and the anchors, reels and sheath exits that ride on it.
    fn jaw(&self, x: &mut Xml) {
        let jaw = self.model.jaw();
        let kin = &self.model.four_bar().kinematics;
        let props = MassProps::body(
            jaw.mass_kg,
            jaw.center_of_mass_m,
            Matrix3::from_diagonal(&jaw.inertia_kg_m2),
        )
        .add(MassProps::point(
            0.5 * self.model.four_bar().rod_mass_kg,
            kin.jaw_attachment_m,
        ));
        x.open("body", &[("name", "jaw".into())]);
        props.inertial(x);
        x.empty(
            "joint",
            &[
                ("name", "jaw_hinge".into()),
                ("type", "hinge".into()),
                ("pos", v3(&jaw.hinge_position_m)),
                ("axis", v3(&jaw.hinge_axis)),
                ("limited", "true".into()),
                ("range", nums(&[jaw.travel_min_rad, jaw.travel_max_rad])),
            ],
        );
        if jaw.outline_m.len() >= 2 {
            for pair in jaw.outline_m.windows(2) {
                if let [p, q] = pair
                    && (p - q).norm() > 1e-6
                {
                    x.empty(
                        "geom",
                        &[
                            ("type", "capsule".into()),
                            ("fromto", format!("{} {}", v3(p), v3(q))),
                            ("size", "0.001".into()),
                            ("rgba", "0.8 0.8 0.7 1".into()),
                        ],
                    );
                }
            }
        }
        x.empty(
            "site",
            &[
                ("name", format!("{}_rod_end", self.jaw_servo_name)),
                ("pos", v3(&kin.jaw_attachment_m)),
            ],
        );
        self.anchors(x, BodyId::Jaw);
        self.cable_ends(x, BodyId::Jaw);
        x.close("body");
    }

    /// The lip anchors resting on body `on`: point masses on three slide joints whose
    /// stiffness and damping are the skin to rest (`springref` pre-loaded by `m·g/k`).
    fn anchors(&self, x: &mut Xml, on: BodyId) {
        let g = &self.gravity_m_s2;
        for a in self.model.anchors().iter().filter(|a| a.body == on) {
            x.open(
                "body",
                &[("name", a.name.clone()), ("pos", v3(&a.rest_position_m))],
            );
            x.empty(
                "inertial",
                &[
                    ("pos", "0 0 0".into()),
                    ("mass", num(a.mass_kg)),
                    ("diaginertia", nums(&[POINT_INERTIA_KG_M2; 3])),
                ],
            );
            for (axis, name, gi) in [
                ("1 0 0", "x", g.x),
                ("0 1 0", "y", g.y),
                ("0 0 1", "z", g.z),
            ] {
                x.empty(
                    "joint",
                    &[
                        ("name", format!("{}_{name}", a.name)),
                        ("type", "slide".into()),
                        ("axis", axis.into()),
                        ("stiffness", num(a.rest_stiffness_n_per_m)),
                        ("damping", num(a.rest_damping_n_s_per_m)),
                        ("springref", num(-gi * a.mass_kg / a.rest_stiffness_n_per_m)),
                    ],
                );
            }
            x.empty(
                "geom",
                &[
                    ("type", "sphere".into()),
                    ("size", "0.002".into()),
                    ("rgba", "0.9 0.4 0.4 1".into()),
                ],
            );
            x.empty("site", &[("name", a.name.clone())]);
            x.close("body");
        }
    }

    /// The reels of the lip servos whose sheath exits are on body `on`, then the exit sites of
    /// the cables routed on it.
    fn cable_ends(&self, x: &mut Xml, on: BodyId) {
        for (i, a) in self.model.actuators().iter().enumerate() {
            if let Some(Some((r, body))) = self.reels.get(i)
                && *body == on
            {
                self.reel(x, i, a, *r);
            }
        }
        for c in self.model.cables().iter().filter(|c| c.routing_body == on) {
            x.empty(
                "site",
                &[
                    ("name", format!("{}_exit", c.name)),
                    ("pos", v3(&c.routing_point_m)),
                ],
            );
        }
    }

    /// Lip servo `a` (actuator `i`) as a reel of pulley radius `r` m: a slide along −z,
    /// [`REEL_OFFSET_M`] behind its first cable's sheath exit, carrying each cable's reel site.
    fn reel(&self, x: &mut Xml, i: usize, a: &Actuator, r: f64) {
        let mut cables = self.model.cables_of(i).peekable();
        let Some((_, first)) = cables.peek() else {
            return;
        };
        let origin = first.routing_point_m - Vec3::z() * REEL_OFFSET_M;
        x.comment(&format!(
            "{}: reel of pulley radius {r} m; slide = cable wound r·θ (m)",
            a.name
        ));
        x.open(
            "body",
            &[("name", format!("{}_servo", a.name)), ("pos", v3(&origin))],
        );
        x.empty(
            "inertial",
            &[
                ("pos", "0 0 0".into()),
                ("mass", num(REEL_MASS_KG)),
                ("diaginertia", nums(&[POINT_INERTIA_KG_M2; 3])),
            ],
        );
        let armature = a.reflected_inertia_kg_m2() / (r * r);
        x.empty(
            "joint",
            &[
                ("name", format!("{}_servo", a.name)),
                ("type", "slide".into()),
                ("axis", "0 0 -1".into()),
                ("armature", num(armature)),
                ("damping", num(a.viscous_friction_nm_s_per_rad / (r * r))),
                ("limited", "true".into()),
                ("range", nums(&[r * a.travel_min_rad, r * a.travel_max_rad])),
                ("solreflimit", stop_solref(a, a.reflected_inertia_kg_m2())),
                ("solimplimit", STIFF_IMPEDANCE.into()),
            ],
        );
        for (_, c) in self.model.cables_of(i) {
            let exit = c.routing_point_m - origin;
            let reel = exit - Vec3::z() * REEL_OFFSET_M;
            x.empty(
                "site",
                &[("name", format!("{}_reel", c.name)), ("pos", v3(&reel))],
            );
        }
        x.close("body");
    }

    /// The rod (horn tip to rod end), the contour springs between neighbouring anchors, and
    /// each cable from its anchor through its sheath exit to its reel, limited above.
    fn tendons(&self, x: &mut Xml) {
        let model = self.model;
        let name = &self.jaw_servo_name;
        x.open("tendon", &[]);
        x.empty_with_sites(
            &[("name", format!("{name}_rod"))],
            &[format!("{name}_horn_tip"), format!("{name}_rod_end")],
        );
        for (label, contour) in [
            ("upper", model.upper_contour()),
            ("lower", model.lower_contour()),
        ] {
            for pair in contour.anchors.windows(2) {
                let (Some(a), Some(b)) = (
                    pair.first().and_then(|i| model.anchors().get(*i)),
                    pair.get(1).and_then(|i| model.anchors().get(*i)),
                ) else {
                    continue;
                };
                x.empty_with_sites(
                    &[
                        ("name", format!("{label}_lip_{}__{}", a.name, b.name)),
                        ("stiffness", num(contour.stiffness_n_per_m)),
                        ("damping", num(contour.damping_n_s_per_m)),
                        (
                            "springlength",
                            num((a.rest_position_m - b.rest_position_m).norm()),
                        ),
                    ],
                    &[a.name.clone(), b.name.clone()],
                );
            }
        }
        for c in model.cables() {
            let Some(anchor) = model.anchors().get(c.anchor) else {
                continue;
            };
            let total = c.rest_free_length_m + REEL_OFFSET_M;
            x.empty_with_sites(
                &[
                    ("name", c.name.clone()),
                    ("limited", "true".into()),
                    ("range", nums(&[0.0, total])),
                    ("solreflimit", self.stiff_solref.clone()),
                    ("solimplimit", STIFF_IMPEDANCE.into()),
                    ("rgba", "0.2 0.7 0.2 1".into()),
                ],
                &[
                    anchor.name.clone(),
                    format!("{}_exit", c.name),
                    format!("{}_reel", c.name),
                ],
            );
        }
        x.close("tendon");
    }

    /// The loop's closure: the rod tendon held at its rest length.
    fn equality(&self, x: &mut Xml) {
        let name = &self.jaw_servo_name;
        x.open("equality", &[]);
        x.empty(
            "tendon",
            &[
                ("name", format!("{name}_rod")),
                ("tendon1", format!("{name}_rod")),
                ("polycoef", "0 0 0 0 0".into()),
                ("solref", self.stiff_solref.clone()),
                ("solimp", STIFF_IMPEDANCE.into()),
            ],
        );
        x.close("equality");
    }

    /// A `motor` per actuator: gear 1 on the jaw servo's hinge, `1/r` on a reel, so `ctrl` is
    /// the output torque, N·m, limited to the current limit.
    fn actuators(&self, x: &mut Xml) {
        x.open("actuator", &[]);
        for (i, a) in self.model.actuators().iter().enumerate() {
            let gear = match self.reels.get(i) {
                Some(Some((r, _))) => 1.0 / r,
                _ => 1.0,
            };
            x.empty(
                "motor",
                &[
                    ("name", a.name.clone()),
                    ("joint", format!("{}_servo", a.name)),
                    ("gear", num(gear)),
                    ("ctrllimited", "true".into()),
                    ("ctrlrange", nums(&[-a.torque_limit_nm, a.torque_limit_nm])),
                ],
            );
        }
        x.close("actuator");
    }

    /// The parameters without an MJCF element, as `<numeric>` fields: the jaw actuator's
    /// index, each servo's law and backlash (`<actuator>.<field>`), each cable's geometry.
    fn custom(&self, x: &mut Xml) {
        let model = self.model;
        x.open("custom", &[]);
        x.empty(
            "numeric",
            &[
                ("name", "jaw_actuator".into()),
                ("data", num(model.jaw_actuator() as f64)),
            ],
        );
        for a in model.actuators() {
            for (field, value) in servo_fields(a) {
                x.empty(
                    "numeric",
                    &[
                        ("name", format!("{}.{field}", a.name)),
                        ("data", num(value)),
                    ],
                );
            }
            x.empty(
                "numeric",
                &[
                    ("name", format!("{}.backlash_rad", a.name)),
                    ("data", num(a.backlash_rad)),
                ],
            );
        }
        for c in model.cables() {
            for (field, value) in [
                ("pulley_radius_m", c.pulley_radius_m),
                ("max_tension_n", c.max_tension_n),
                ("rest_slack_m", c.rest_slack_m),
                ("rest_free_length_m", c.rest_free_length_m),
            ] {
                x.empty(
                    "numeric",
                    &[
                        ("name", format!("{}.{field}", c.name)),
                        ("data", num(value)),
                    ],
                );
            }
        }
        x.close("custom");
    }
}

impl Xml {
    /// A `<spatial>` tendon through `sites`.
    fn empty_with_sites(&mut self, attrs: &[(&str, String)], sites: &[String]) {
        self.open("spatial", attrs);
        for s in sites {
            self.empty("site", &[("site", s.clone())]);
        }
        self.close("spatial");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn head14() -> HeadModel {
        HeadModel::embedded_default().unwrap()
    }

    #[test]
    fn exports_every_named_part() {
        let xml = to_mjcf(&head14(), &MjcfOptions::default()).unwrap();
        let m = head14();
        for a in m.actuators() {
            assert!(
                xml.contains(&format!("<motor name=\"{}\"", a.name)),
                "{}",
                a.name
            );
        }
        for c in m.cables() {
            assert!(
                xml.contains(&format!("<spatial name=\"{}\"", c.name)),
                "{}",
                c.name
            );
        }
        for a in m.anchors() {
            assert!(
                xml.contains(&format!("<body name=\"{}\"", a.name)),
                "{}",
                a.name
            );
        }
        assert!(xml.contains("<joint name=\"jaw_hinge\""));
        assert!(xml.contains("<tendon name=\"jaw_rod\" tendon1=\"jaw_rod\""));
        assert!(xml.contains("timestep=\"0.001\""));
        // Gravity: skull −y is world −z.
        assert!(xml.contains("gravity=\"0 0 -9.81\""), "{xml}");
    }

    #[test]
    fn export_is_deterministic_and_balanced() {
        let a = to_mjcf(&head14(), &MjcfOptions::default()).unwrap();
        let b = to_mjcf(&head14(), &MjcfOptions::default()).unwrap();
        assert_eq!(a, b);
        let opens = a.matches("<body").count();
        let closes = a.matches("</body>").count();
        assert_eq!(opens, closes);
    }

    #[test]
    fn escapes_attribute_text() {
        assert_eq!(escape("a<b & \"c\"\n"), "a&lt;b &amp; &quot;c&quot;&#10;");
        assert_eq!(comment("a--b"), "a- -b");
    }

    #[test]
    fn mass_properties_combine_by_parallel_axes() {
        let p = MassProps::point(1.0, Vec3::new(1.0, 0.0, 0.0))
            .add(MassProps::point(1.0, Vec3::new(-1.0, 0.0, 0.0)));
        assert!((p.com).norm() < 1e-15);
        assert!((p.inertia[(1, 1)] - 2.0).abs() < 1e-12);
        assert!((p.inertia[(2, 2)] - 2.0).abs() < 1e-12);
        assert!(p.inertia[(0, 0)].abs() < 1e-12);
    }

    #[test]
    fn a_servo_winding_two_radii_is_an_error_naming_the_field() {
        let text = include_str!("../../models/head14.toml").replacen(
            "name = \"pucker_right\"\nactuator = \"lip_pucker\"\nanchor = \"corner_right\"\nrouting_body = \"skull\"\nrouting_point_m = [-0.008, 0.0, -0.009]\npulley_radius_m = 0.018",
            "name = \"pucker_right\"\nactuator = \"lip_pucker\"\nanchor = \"corner_right\"\nrouting_body = \"skull\"\nrouting_point_m = [-0.008, 0.0, -0.009]\npulley_radius_m = 0.017",
            1,
        );
        assert!(text.contains("0.017"));
        let model = HeadModel::from_toml_str("x.toml", &text).unwrap();
        let err = to_mjcf(&model, &MjcfOptions::default()).unwrap_err();
        assert!(
            err.to_string()
                .starts_with("cables[11].pulley_radius_m: cannot be expressed"),
            "{err}"
        );
    }

    #[test]
    fn bad_options_are_errors() {
        let o = MjcfOptions {
            timestep_s: 0.0,
            ..MjcfOptions::default()
        };
        assert!(to_mjcf(&head14(), &o).is_err());
    }
}
