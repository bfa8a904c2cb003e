//! The ROS 2 recording, `run.ros2.mcap`: a bag `ros2 bag play` replays.
//!
//! Profile `ros2`; both topics are `sensor_msgs/msg/JointState` with the `ros2msg` definition
//! rosbag2 records and `cdr` messages (little-endian CDR behind the 4-byte encapsulation header
//! `00 01 00 00`, as rmw implementations put on the wire). One message per actuator frame:
//!
//! | topic                       | `position`            | `velocity`                  | `effort`    |
//! |-----------------------------|-----------------------|-----------------------------|-------------|
//! | [`COMMANDS_TOPIC`]          | command, rad          | command rate (finite difference), rad/s | empty |
//! | [`STATES_TOPIC`]            | simulated position    | simulated velocity          | simulated torque, N·m |
//!
//! `name` holds the actuator names as joint names. `header.stamp` is the simulation time (from
//! 0 at the utterance's start) and equals the log time; `ros2 bag play` paces messages by log
//! time, so a robot receives the commands at the rate and spacing the twin executed them. The
//! JointState-on-`joint_commands` pair is the convention of topic-based ros2_control hardware
//! interfaces (`topic_based_ros2_control`) and of many servo drivers; remap the topics at play
//! time for others (`--remap /lipbench/joint_commands:=/my_robot/joint_commands`).
//!
//! Commands carry no effort: the servos are position-controlled, and an empty array is
//! JointState's way to say "not given". `header.frame_id` is empty, as for joint states.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::mcap_json::{Topic, write_mcap};
use super::{RecordError, RunRecord, schemas, sec_nsec};

/// Commanded actuator positions and rates.
pub const COMMANDS_TOPIC: &str = "/lipbench/joint_commands";
/// Simulated actuator positions, velocities and torques.
pub const STATES_TOPIC: &str = "/lipbench/joint_states";

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, 0…999 999 999.
    pub nanosec: u32,
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Time of the data.
    pub stamp: Time,
    /// Coordinate frame (empty for joint states).
    pub frame_id: String,
}

/// `sensor_msgs/msg/JointState`, field for field in CDR order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Stamp and frame.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions, rad.
    pub position: Vec<f64>,
    /// Velocities, rad/s.
    pub velocity: Vec<f64>,
    /// Efforts, N·m.
    pub effort: Vec<f64>,
}

/// Writes `run.ros2.mcap` for `run` at `path` (atomically), after [`super::validate`].
pub fn write(path: &Path, run: &RunRecord<'_>) -> Result<(), RecordError> {
    super::validate(run)?;
    write_unchecked(path, run)
}

/// Encodes one message as rmw does: CDR, little-endian, with its encapsulation header.
pub fn encode(msg: &JointState) -> Result<Vec<u8>, cdr::Error> {
    cdr::serialize::<_, _, cdr::CdrLe>(msg, cdr::Infinite)
}

/// Decodes one CDR message (either byte order, as the encapsulation header says).
pub fn decode(bytes: &[u8]) -> Result<JointState, cdr::Error> {
    cdr::deserialize(bytes)
}

/// [`write`] without validation, for callers that validated already.
pub(crate) fn write_unchecked(path: &Path, run: &RunRecord<'_>) -> Result<(), RecordError> {
    write_mcap(path, "ros2", |w| {
        let schema = (
            schemas::JOINT_STATE_TYPE,
            "ros2msg",
            schemas::JOINT_STATE_DEFINITION.as_bytes(),
        );
        let metadata = BTreeMap::from([(
            "offered_qos_profiles".to_string(),
            schemas::RELIABLE_VOLATILE_QOS.to_string(),
        )]);
        let commands = Topic::add(w, path, COMMANDS_TOPIC, schema, "cdr", &metadata)?;
        let states = Topic::add(w, path, STATES_TOPIC, schema, "cdr", &metadata)?;

        let track = run.actuators;
        let names: Vec<String> = track.series.iter().map(|a| a.name.clone()).collect();
        let rates: Vec<Vec<f64>> = track
            .series
            .iter()
            .map(|a| rate(track.times_s, &a.command_rad))
            .collect();
        // One value per actuator; validated input has every value, NaN marks a gap otherwise.
        let column = |value: &dyn Fn(usize) -> Option<f64>| -> Vec<f64> {
            (0..track.series.len())
                .map(|k| value(k).unwrap_or(f64::NAN))
                .collect()
        };
        let mut msg = JointState {
            header: Header {
                stamp: Time { sec: 0, nanosec: 0 },
                frame_id: String::new(),
            },
            name: names,
            position: Vec::new(),
            velocity: Vec::new(),
            effort: Vec::new(),
        };
        let mut buf = Vec::with_capacity(1024);
        for (i, &time_s) in track.times_s.iter().enumerate() {
            let (sec, nanosec) = sec_nsec(time_s);
            // Validated times are below a day, so the seconds fit an i32.
            msg.header.stamp = Time {
                sec: sec as i32,
                nanosec,
            };
            let series = track.series;
            for (topic, is_command) in [(&commands, true), (&states, false)] {
                if is_command {
                    msg.position = column(&|k| series.get(k)?.command_rad.get(i).copied());
                    msg.velocity = column(&|k| rates.get(k)?.get(i).copied());
                    msg.effort = Vec::new();
                } else {
                    msg.position = column(&|k| series.get(k)?.position_rad.get(i).copied());
                    msg.velocity = column(&|k| series.get(k)?.velocity_rad_s.get(i).copied());
                    msg.effort = column(&|k| series.get(k)?.torque_nm.get(i).copied());
                }
                buf.clear();
                cdr::serialize_into::<_, _, _, cdr::CdrLe>(&mut buf, &msg, cdr::Infinite).map_err(
                    |e| RecordError::Encode {
                        path: path.to_path_buf(),
                        topic: topic.name.to_string(),
                        index: i,
                        message: e.to_string(),
                    },
                )?;
                topic.write(w, path, time_s, &buf)?;
            }
        }
        Ok(())
    })
}

/// The rate of a sampled signal: central differences inside, one-sided at the ends, 0 for a
/// single sample or a zero time step.
pub(crate) fn rate(times_s: &[f64], values: &[f64]) -> Vec<f64> {
    let n = times_s.len().min(values.len());
    (0..n)
        .map(|i| {
            let lo = i.saturating_sub(1);
            let hi = (i + 1).min(n - 1);
            let (Some(&t0), Some(&t1), Some(&v0), Some(&v1)) = (
                times_s.get(lo),
                times_s.get(hi),
                values.get(lo),
                values.get(hi),
            ) else {
                return 0.0;
            };
            let dt = t1 - t0;
            if dt > 0.0 { (v1 - v0) / dt } else { 0.0 }
        })
        .collect()
}
