//! Mouth geometry for drawing (the recorder's 3D view), in the skull frame, metres.
//!
//! The skull is fixed, so the skull frame is the world frame: `world_from_jaw` maps a point
//! given in the jaw frame — which is the skull frame with the jaw closed, the frame every
//! jaw-mounted point of the model is written in — to where it is now.

use serde::Serialize;

use crate::model::{BodyId, HeadModel};

/// A rigid transform: `p_world = rotation · p_local + translation`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Isometry {
    /// Translation, m.
    pub translation_m: [f64; 3],
    /// Unit quaternion `[x, y, z, w]`.
    pub rotation_xyzw: [f64; 4],
}

impl Isometry {
    /// The identity.
    pub const IDENTITY: Isometry = Isometry {
        translation_m: [0.0; 3],
        rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
    };
}

/// Where a cable leaves its sheath at one instant (a cable routed on the jaw moves with it).
/// The free segment runs from here to its anchor, `anchors_m[cable_anchors[j]]` of the same
/// [`MouthGeometry`] (see [`StaticGeometry::cable_anchors`]); its tension is the cable's state
/// at the same instant. Neither is repeated here: a run keeps one geometry per frame, and an
/// hour holds 216,000 of them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CableGeometry {
    /// Sheath exit, world.
    pub routing_point_m: [f64; 3],
}

/// The moving geometry at one instant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MouthGeometry {
    /// Pose of the jaw.
    pub world_from_jaw: Isometry,
    /// Jaw angle about the hinge, rad (0 closed, positive open).
    pub jaw_angle_rad: f64,
    /// The jaw servo's shaft centre (fixed), for drawing the horn.
    pub servo_position_m: [f64; 3],
    /// Rod end on the horn.
    pub horn_tip_m: [f64; 3],
    /// Rod end on the jaw.
    pub rod_jaw_end_m: [f64; 3],
    /// Every anchor, in model order (see [`StaticGeometry::upper_contour`] for the lip lines).
    pub anchors_m: Vec<[f64; 3]>,
    /// Every cable, in model order.
    pub cables: Vec<CableGeometry>,
}

/// A named fixed point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NamedPoint {
    /// Name.
    pub name: String,
    /// Position, skull frame.
    pub position_m: [f64; 3],
}

/// What does not move, and the names and topology the moving geometry refers to.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StaticGeometry {
    /// The frame convention, in words.
    pub frame: String,
    /// Skull profile polyline.
    pub skull_outline_m: Vec<[f64; 3]>,
    /// Skull landmarks.
    pub landmarks: Vec<NamedPoint>,
    /// Jaw polyline in the jaw frame (apply `world_from_jaw`).
    pub jaw_outline_m: Vec<[f64; 3]>,
    /// A point on the hinge axis.
    pub hinge_position_m: [f64; 3],
    /// Unit hinge axis.
    pub hinge_axis: [f64; 3],
    /// Anchor names, model order.
    pub anchor_names: Vec<String>,
    /// Body each anchor rests on (`skull` or `jaw`).
    pub anchor_bodies: Vec<BodyId>,
    /// Upper-lip contour: anchor indices from the robot's right corner to its left.
    pub upper_contour: Vec<usize>,
    /// Lower-lip contour: anchor indices from the robot's right corner to its left.
    pub lower_contour: Vec<usize>,
    /// Cable names, model order.
    pub cable_names: Vec<String>,
    /// Index of the actuator winding each cable.
    pub cable_actuators: Vec<usize>,
    /// Index of the anchor each cable pulls.
    pub cable_anchors: Vec<usize>,
    /// Maximum tension of each cable, N (for colour scales).
    pub cable_max_tension_n: Vec<f64>,
    /// Body each cable's routing point (sheath exit) is fixed to.
    pub cable_routing_bodies: Vec<BodyId>,
    /// Each cable's routing point in its body's frame (the skull frame, or the jaw frame, which
    /// is the skull frame with the jaw closed): [`CableGeometry::routing_point_m`] is this point
    /// placed by the body.
    pub cable_routing_points_m: Vec<[f64; 3]>,
    /// Actuator names, model order.
    pub actuator_names: Vec<String>,
}

pub(crate) fn arr(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

impl StaticGeometry {
    /// The static geometry of `model`.
    pub fn of(model: &HeadModel) -> StaticGeometry {
        StaticGeometry {
            frame:
                "skull frame = world, metres: origin at the centre of the closed mouth, x to the \
                    robot's left, y up, z forward (out of the face); right-handed (ARKit face \
                    convention)"
                    .to_string(),
            skull_outline_m: model.skull().outline_m.iter().map(arr).collect(),
            landmarks: model
                .skull()
                .landmarks
                .iter()
                .map(|l| NamedPoint {
                    name: l.name.clone(),
                    position_m: arr(&l.position_m),
                })
                .collect(),
            jaw_outline_m: model.jaw().outline_m.iter().map(arr).collect(),
            hinge_position_m: arr(&model.jaw().hinge_position_m),
            hinge_axis: arr(&model.jaw().hinge_axis),
            anchor_names: model.anchors().iter().map(|a| a.name.clone()).collect(),
            anchor_bodies: model.anchors().iter().map(|a| a.body).collect(),
            upper_contour: model.upper_contour().anchors.clone(),
            lower_contour: model.lower_contour().anchors.clone(),
            cable_names: model.cables().iter().map(|c| c.name.clone()).collect(),
            cable_actuators: model.cables().iter().map(|c| c.actuator).collect(),
            cable_anchors: model.cables().iter().map(|c| c.anchor).collect(),
            cable_max_tension_n: model.cables().iter().map(|c| c.max_tension_n).collect(),
            cable_routing_bodies: model.cables().iter().map(|c| c.routing_body).collect(),
            cable_routing_points_m: model
                .cables()
                .iter()
                .map(|c| arr(&c.routing_point_m))
                .collect(),
            actuator_names: model.actuators().iter().map(|a| a.name.clone()).collect(),
        }
    }
}
