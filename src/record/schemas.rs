//! The schemas of both MCAP files.
//!
//! * JSON Schemas (`jsonschema` encoding) for `run.mcap`: lipbench's own messages, and
//!   `foxglove.Log` / `foxglove.SceneUpdate` written after Foxglove's published schemas
//!   (<https://docs.foxglove.dev/docs/visualization/message-schemas>): the same field names,
//!   types, enums and `required` lists, inlined as Foxglove's are (no `$ref`), so Foxglove's JSON
//!   decoder and any JSON Schema validator read them. Foxglove's optional provenance fields
//!   (`message_id`, `lineage`) are left out: they are optional and lipbench has no lineage.
//! * The `ros2msg` definition of `sensor_msgs/msg/JointState` for `run.ros2.mcap`, concatenated
//!   with its dependencies the way rosbag2 records it.
//!
//! The JSON Schemas are built as `serde_json` values (whose maps sort their keys), so the bytes
//! are the same on every run.

use serde_json::{Map, Value, json};

/// `{sec, nsec}` as Foxglove's `time`.
fn time(description: &str) -> Value {
    json!({
        "type": "object",
        "title": "time",
        "description": description,
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
        },
        "required": ["sec", "nsec"]
    })
}

/// `{sec, nsec}` as Foxglove's `duration` (the seconds may be negative).
fn duration(description: &str) -> Value {
    json!({
        "type": "object",
        "title": "duration",
        "description": description,
        "properties": {
            "sec": {"type": "integer"},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
        },
        "required": ["sec", "nsec"]
    })
}

fn typed(ty: &str, description: &str) -> Value {
    json!({"type": ty, "description": description})
}

fn number(description: &str) -> Value {
    typed("number", description)
}

/// A number that is `null` where the value is not finite: JSON has no NaN or infinity.
fn measured(description: &str) -> Value {
    json!({"type": ["number", "null"], "description": description})
}

fn array(items: Value, description: &str) -> Value {
    json!({"type": "array", "items": items, "description": description})
}

/// An object whose properties are all required, as in Foxglove's schemas.
fn object(title: &str, description: &str, properties: Vec<(&str, Value)>) -> Value {
    let required: Vec<Value> = properties.iter().map(|(k, _)| json!(k)).collect();
    let properties: Map<String, Value> = properties
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
    json!({
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "required": required
    })
}

/// A Foxglove enum: `oneOf` constants with titles.
fn enumeration(title: &str, description: &str, values: &[(&str, u32, &str)]) -> Value {
    let one_of: Vec<Value> = values
        .iter()
        .map(|(name, value, doc)| json!({"title": name, "const": value, "description": doc}))
        .collect();
    json!({"title": title, "description": description, "oneOf": one_of})
}

fn xyz(title: &str, description: &str, what: &str) -> Value {
    object(
        title,
        description,
        vec![
            ("x", number(&format!("x coordinate {what}"))),
            ("y", number(&format!("y coordinate {what}"))),
            ("z", number(&format!("z coordinate {what}"))),
        ],
    )
}

fn vector3(description: &str) -> Value {
    xyz("foxglove.Vector3", description, "length")
}

fn point3(description: &str) -> Value {
    xyz("foxglove.Point3", description, "position")
}

fn quaternion(description: &str) -> Value {
    object(
        "foxglove.Quaternion",
        description,
        vec![
            ("x", number("x value")),
            ("y", number("y value")),
            ("z", number("z value")),
            ("w", number("w value")),
        ],
    )
}

fn pose(description: &str) -> Value {
    object(
        "foxglove.Pose",
        description,
        vec![
            ("position", vector3("Point denoting position in 3D space")),
            (
                "orientation",
                quaternion("Quaternion denoting orientation in 3D space"),
            ),
        ],
    )
}

fn color(description: &str) -> Value {
    object(
        "foxglove.Color",
        description,
        vec![
            ("r", number("Red value between 0 and 1")),
            ("g", number("Green value between 0 and 1")),
            ("b", number("Blue value between 0 and 1")),
            ("a", number("Alpha value between 0 and 1")),
        ],
    )
}

fn indices() -> Value {
    array(
        json!({"type": "integer", "minimum": 0}),
        "Indices into the `points` and `colors` attribute arrays; empty means 0, 1, …, N−1",
    )
}

fn with_comment(mut schema: Value, comment: &str) -> Value {
    if let Some(map) = schema.as_object_mut() {
        map.insert("$comment".to_string(), json!(comment));
    }
    schema
}

/// `foxglove.Log`.
pub(crate) fn foxglove_log() -> Value {
    with_comment(
        object(
            "foxglove.Log",
            "A log message",
            vec![
                ("timestamp", time("Timestamp of log message")),
                (
                    "level",
                    enumeration(
                        "foxglove.LogLevel",
                        "Log level",
                        &[
                            ("UNKNOWN", 0, "Unknown log level"),
                            ("DEBUG", 1, "Debug log level"),
                            ("INFO", 2, "Info log level"),
                            ("WARNING", 3, "Warning log level"),
                            ("ERROR", 4, "Error log level"),
                            ("FATAL", 5, "Fatal log level"),
                        ],
                    ),
                ),
                ("message", typed("string", "Log message")),
                ("name", typed("string", "Process or node name")),
                ("file", typed("string", "Filename")),
                (
                    "line",
                    json!({"type": "integer", "minimum": 0, "description": "Line number in the file"}),
                ),
            ],
        ),
        "Written by lipbench after Foxglove's published foxglove.Log schema",
    )
}

fn scene_entity() -> Value {
    object(
        "foxglove.SceneEntity",
        "A visual element in a 3D scene; its primitives share one frame of reference",
        vec![
            ("timestamp", time("Timestamp of the entity")),
            ("frame_id", typed("string", "Frame of reference")),
            (
                "id",
                typed(
                    "string",
                    "Identifier; an entity replaces any prior entity on the topic with the same id",
                ),
            ),
            (
                "lifetime",
                duration("Time after `timestamp` when the entity is removed; zero: until replaced"),
            ),
            (
                "frame_locked",
                typed(
                    "boolean",
                    "Whether the entity follows `frame_id` as it moves (true) or stays put (false)",
                ),
            ),
            (
                "metadata",
                array(
                    key_value_schema(),
                    "Additional user-provided metadata; keys must be unique",
                ),
            ),
            ("arrows", array(arrow_schema(), "Arrow primitives")),
            ("cubes", array(cube_schema(), "Cube primitives")),
            ("spheres", array(sphere_schema(), "Sphere primitives")),
            ("cylinders", array(cylinder_schema(), "Cylinder primitives")),
            ("lines", array(line_schema(), "Line primitives")),
            (
                "triangles",
                array(triangles_schema(), "Triangle list primitives"),
            ),
            ("texts", array(text_schema(), "Text primitives")),
            ("models", array(model_schema(), "Model primitives")),
        ],
    )
}

fn arrow_schema() -> Value {
    object(
        "foxglove.ArrowPrimitive",
        "A primitive representing an arrow",
        vec![
            (
                "pose",
                pose("Position of the arrow's tail and orientation of the arrow (+x)"),
            ),
            ("shaft_length", number("Length of the arrow shaft")),
            ("shaft_diameter", number("Diameter of the arrow shaft")),
            ("head_length", number("Length of the arrow head")),
            ("head_diameter", number("Diameter of the arrow head")),
            ("color", color("Color of the arrow")),
        ],
    )
}

fn cube_schema() -> Value {
    object(
        "foxglove.CubePrimitive",
        "A primitive representing a cube or rectangular prism",
        vec![
            (
                "pose",
                pose("Position of the center of the cube and orientation of the cube"),
            ),
            ("size", vector3("Size of the cube along each axis")),
            ("color", color("Color of the cube")),
        ],
    )
}

fn sphere_schema() -> Value {
    object(
        "foxglove.SpherePrimitive",
        "A primitive representing a sphere or ellipsoid",
        vec![
            (
                "pose",
                pose("Position of the center of the sphere and orientation of the sphere"),
            ),
            (
                "size",
                vector3("Size (diameter) of the sphere along each axis"),
            ),
            ("color", color("Color of the sphere")),
        ],
    )
}

fn cylinder_schema() -> Value {
    object(
        "foxglove.CylinderPrimitive",
        "A primitive representing a cylinder, elliptic cylinder, or truncated cone",
        vec![
            (
                "pose",
                pose("Position of the center of the cylinder and orientation (axis along z)"),
            ),
            ("size", vector3("Size of the cylinder's bounding box")),
            (
                "bottom_scale",
                number(
                    "0-1, ratio of the diameter of the cylinder's bottom face to the bounding box",
                ),
            ),
            (
                "top_scale",
                number("0-1, ratio of the diameter of the cylinder's top face to the bounding box"),
            ),
            ("color", color("Color of the cylinder")),
        ],
    )
}

fn line_schema() -> Value {
    object(
        "foxglove.LinePrimitive",
        "A primitive representing a series of points connected by lines",
        vec![
            (
                "type",
                enumeration(
                    "foxglove.LineType",
                    "Drawing primitive to use for lines",
                    &[
                        (
                            "LINE_STRIP",
                            0,
                            "Connected line segments: 0-1, 1-2, ..., (n-1)-n",
                        ),
                        (
                            "LINE_LOOP",
                            1,
                            "Closed polygon: 0-1, 1-2, ..., (n-1)-n, n-0",
                        ),
                        (
                            "LINE_LIST",
                            2,
                            "Individual line segments: 0-1, 2-3, 4-5, ...",
                        ),
                    ],
                ),
            ),
            ("pose", pose("Origin of lines relative to reference frame")),
            ("thickness", number("Line thickness")),
            (
                "scale_invariant",
                typed(
                    "boolean",
                    "Whether `thickness` is in screen pixels (true) or world units (false)",
                ),
            ),
            (
                "points",
                array(
                    point3("A point representing a position in 3D space"),
                    "Points along the line",
                ),
            ),
            (
                "color",
                color("Solid color for the whole line; ignored if `colors` is non-empty"),
            ),
            (
                "colors",
                array(
                    color("A color in RGBA format"),
                    "Per-point colors (if non-empty, as many as `points`)",
                ),
            ),
            ("indices", indices()),
        ],
    )
}

fn triangles_schema() -> Value {
    object(
        "foxglove.TriangleListPrimitive",
        "A primitive representing a set of triangles or a surface tiled by triangles",
        vec![
            (
                "pose",
                pose("Origin of triangles relative to reference frame"),
            ),
            (
                "points",
                array(
                    point3("A point representing a position in 3D space"),
                    "Vertices to use for triangles, interpreted as a list of triples",
                ),
            ),
            (
                "color",
                color("Solid color for the whole shape; ignored if `colors` is non-empty"),
            ),
            (
                "colors",
                array(
                    color("A color in RGBA format"),
                    "Per-vertex colors (if non-empty, as many as `points`)",
                ),
            ),
            ("indices", indices()),
        ],
    )
}

fn text_schema() -> Value {
    object(
        "foxglove.TextPrimitive",
        "A primitive representing a text label",
        vec![
            (
                "pose",
                pose("Position of the center of the text box and orientation of the text"),
            ),
            (
                "billboard",
                typed("boolean", "Whether the text always faces the camera"),
            ),
            (
                "font_size",
                number("Font size (height of one line of text)"),
            ),
            (
                "scale_invariant",
                typed(
                    "boolean",
                    "Whether `font_size` is in screen pixels (true) or world units (false)",
                ),
            ),
            ("color", color("Color of the text")),
            ("text", typed("string", "Text")),
        ],
    )
}

fn model_schema() -> Value {
    object(
        "foxglove.ModelPrimitive",
        "A primitive representing a 3D model file loaded from an external URL or embedded data",
        vec![
            ("pose", pose("Origin of model relative to reference frame")),
            (
                "scale",
                vector3("Scale factor to apply to the model along each axis"),
            ),
            (
                "color",
                color("Solid color to use for the whole model if `override_color` is true"),
            ),
            (
                "override_color",
                typed("boolean", "Whether to use the color specified in `color`"),
            ),
            (
                "url",
                typed(
                    "string",
                    "URL pointing to model file; either `url` or `data`",
                ),
            ),
            (
                "media_type",
                typed(
                    "string",
                    "Model format (`model/gltf-binary`, …); required with `data`",
                ),
            ),
            (
                "data",
                json!({
                    "type": "string",
                    "contentEncoding": "base64",
                    "description": "Embedded model; either `url` or `data`"
                }),
            ),
        ],
    )
}

fn key_value_schema() -> Value {
    object(
        "foxglove.KeyValuePair",
        "A key with its associated value",
        vec![
            ("key", typed("string", "Key")),
            ("value", typed("string", "Value")),
        ],
    )
}

/// `foxglove.SceneUpdate`.
pub(crate) fn foxglove_scene_update() -> Value {
    let deletion = object(
        "foxglove.SceneEntityDeletion",
        "Command to remove previously published entities",
        vec![
            (
                "timestamp",
                time("Only matching entities earlier than this timestamp are deleted"),
            ),
            (
                "type",
                enumeration(
                    "foxglove.SceneEntityDeletionType",
                    "Type of deletion action to perform",
                    &[
                        (
                            "MATCHING_ID",
                            0,
                            "Delete the existing entity on the topic with `id`",
                        ),
                        ("ALL", 1, "Delete all existing entities on the topic"),
                    ],
                ),
            ),
            (
                "id",
                typed(
                    "string",
                    "Identifier which must match if `type` is `MATCHING_ID`",
                ),
            ),
        ],
    );
    with_comment(
        object(
            "foxglove.SceneUpdate",
            "An update to the entities displayed in a 3D scene",
            vec![
                ("deletions", array(deletion, "Scene entities to delete")),
                (
                    "entities",
                    array(scene_entity(), "Scene entities to add or replace"),
                ),
            ],
        ),
        "Written by lipbench after Foxglove's published foxglove.SceneUpdate schema",
    )
}

/// `lipbench.Blendshapes`: one frame of the 27 ARKit lip channels, by name.
pub(crate) fn blendshapes(channel_names: &[&str]) -> Value {
    let mut props = vec![
        ("timestamp", time("Time on the utterance's timeline")),
        (
            "frame",
            json!({"type": "integer", "minimum": 0, "description": "Frame index (60 FPS unless stated)"}),
        ),
    ];
    for name in channel_names {
        props.push((name, measured("ARKit blendshape activation, 0…1")));
    }
    object(
        "lipbench.Blendshapes",
        "ARKit lip blendshapes (4 jaw* and 23 mouth*) at one frame",
        props,
    )
}

fn names() -> Value {
    array(
        typed("string", "Actuator name"),
        "Actuator names; the other arrays follow this order",
    )
}

/// `lipbench.ActuatorCommand`: the position commands of all actuators at one frame.
pub(crate) fn actuator_command() -> Value {
    object(
        "lipbench.ActuatorCommand",
        "Position commands sent to the actuators at one frame",
        vec![
            ("timestamp", time("Time on the utterance's timeline")),
            ("name", names()),
            (
                "command_rad",
                array(
                    measured("Position command after the retargeting clamp, rad"),
                    "Per actuator",
                ),
            ),
        ],
    )
}

/// `lipbench.ActuatorState`: the simulated state of all actuators at one frame.
pub(crate) fn actuator_state() -> Value {
    let per_actuator = |d: &str| array(measured(d), "Per actuator");
    object(
        "lipbench.ActuatorState",
        "Simulated actuator state at one frame",
        vec![
            ("timestamp", time("Time on the utterance's timeline")),
            ("name", names()),
            ("position_rad", per_actuator("Output shaft position, rad")),
            (
                "velocity_rad_s",
                per_actuator("Output shaft velocity, rad/s"),
            ),
            ("torque_nm", per_actuator("Applied torque, N·m")),
            (
                "torque_limit_nm",
                per_actuator("Torque available at this speed, τ_stall·(1 − |ω|/ω₀), N·m"),
            ),
            (
                "utilisation",
                per_actuator("|τ| / τ_max(ω); 1 is saturated"),
            ),
        ],
    )
}

/// `lipbench.AudioEnergy`: one sample of the audio's RMS envelope.
pub(crate) fn audio_energy() -> Value {
    object(
        "lipbench.AudioEnergy",
        "The audio's RMS envelope at one instant",
        vec![
            ("timestamp", time("Time on the utterance's timeline")),
            ("rms", measured("Linear RMS, full scale = 1")),
            (
                "rms_dbfs",
                measured("RMS in dB full scale, floored at −120"),
            ),
        ],
    )
}

fn scores() -> Value {
    object(
        "lipbench.Scores",
        "Scores of one channel against the capture",
        vec![
            ("pcc", measured("Pearson correlation coefficient")),
            ("rmse", measured("Root-mean-square error")),
            ("maj", measured("Mean absolute jerk of the motion, 1/s³")),
        ],
    )
}

fn metric_set(channel_names: &[String], description: &str) -> Value {
    let channels: Vec<(&str, Value)> = channel_names
        .iter()
        .map(|n| (n.as_str(), scores()))
        .collect();
    object(
        "lipbench.MetricSet",
        description,
        vec![
            ("mean", scores()),
            (
                "channels",
                object(
                    "lipbench.ChannelScores",
                    "Per channel, by ARKit name",
                    channels,
                ),
            ),
        ],
    )
}

/// `lipbench.CaptureMetrics`: PCC, RMSE and MAJ of generated (and achieved) motion against the
/// capture. `achieved` is `null` when the run was not simulated.
pub(crate) fn capture_metrics(channel_names: &[String]) -> Value {
    let achieved = {
        let mut set = metric_set(channel_names, "Achieved (simulated) motion vs capture");
        if let Some(map) = set.as_object_mut() {
            map.insert("type".to_string(), json!(["object", "null"]));
        }
        set
    };
    object(
        "lipbench.CaptureMetrics",
        "Generated and achieved lip motion against a human capture",
        vec![
            ("timestamp", time("Time of the run's first frame")),
            (
                "capture_source",
                typed("string", "Where the capture came from"),
            ),
            (
                "generated",
                metric_set(channel_names, "Generated motion vs capture"),
            ),
            ("achieved", achieved),
        ],
    )
}

/// The ROS 2 type of the joint topics.
pub(crate) const JOINT_STATE_TYPE: &str = "sensor_msgs/msg/JointState";

/// The definition of `sensor_msgs/msg/JointState` with its dependencies, in the `ros2msg`
/// encoding rosbag2 records: the type's `.msg` text, then for each dependency in first-use order
/// a line of 80 `=`, a line `MSG: <package>/<Type>` (the name as the field spells it), and its
/// text. The field lists are ROS 2's (Humble and later); the comments are ours.
pub(crate) const JOINT_STATE_DEFINITION: &str = "\
# The state of a set of joints: for each joint, in the order of `name`, its position (rad or m),
# velocity (rad/s or m/s) and effort (N·m or N). Arrays may be empty when not known.
std_msgs/Header header

string[] name
float64[] position
float64[] velocity
float64[] effort

================================================================================
MSG: std_msgs/Header
# Stamp and coordinate frame of the data.
builtin_interfaces/Time stamp

# The frame the data is associated with.
string frame_id

================================================================================
MSG: builtin_interfaces/Time
# A time: seconds plus nanoseconds.
int32 sec

# Nanoseconds, 0 to 999999999, added to sec.
uint32 nanosec
";

/// The QoS of the joint topics as rosbag2 records a publisher's (`offered_qos_profiles` channel
/// metadata), in the integer form every rosbag2 since Humble reads: history unknown (`3`, as the
/// recorder sees any live publisher; the player then keeps its own queue depth), reliable
/// (`reliability: 1`), volatile (`durability: 2`), automatic liveliness (`1`), and infinite
/// deadline, lifespan and lease. `ros2 bag play` offers the topics with it, which matches both
/// reliable and best-effort subscribers.
pub(crate) const RELIABLE_VOLATILE_QOS: &str = "\
- history: 3
  depth: 0
  reliability: 1
  durability: 2
  deadline:
    sec: 2147483647
    nsec: 4294967295
  lifespan:
    sec: 2147483647
    nsec: 4294967295
  liveliness: 1
  liveliness_lease_duration:
    sec: 2147483647
    nsec: 4294967295
  avoid_ros_namespace_conventions: false
";
