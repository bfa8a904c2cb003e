//! Recordings of a run: a Rerun `.rrd` and two MCAP files, written side by side after a run.
//!
//! | file              | for                         | content                                           |
//! |-------------------|-----------------------------|---------------------------------------------------|
//! | `recording.rrd`   | the Rerun viewer            | 3D mouth, blendshapes, actuators, events, audio RMS, metrics, and a blueprint (layout) |
//! | `run.mcap`        | Foxglove, MCAP tooling      | JSON messages with `jsonschema` schemas; `/events` as `foxglove.Log`, `/mouth` and `/mouth/skull` as `foxglove.SceneUpdate` |
//! | `run.ros2.mcap`   | `ros2 bag play`, ROS 2 tools | `sensor_msgs/msg/JointState` in CDR, commanded and simulated |
//!
//! The caller (a command or the scenario runner) fills one [`RunRecord`] from its own data and
//! calls [`write_all`], or one writer: [`rrd::write`], [`mcap_json::write`], [`ros2::write`].
//!
//! **Architecture invariant:** this module knows nothing of how a run was produced. Its input is
//! plain data (slices of numbers and points); it never reads the simulator's or the generator's
//! internals, so either can change without touching the recordings.
//!
//! Every file is written atomically: to a temporary sibling (see [`crate::io::replace`]),
//! completed and synced, then renamed over the final name. A failed writer removes its temporary
//! and leaves an existing file untouched.
//!
//! # Time
//! All times are seconds on the utterance's timeline (0 = start of the audio). In the `.rrd` they
//! are the duration timeline `time`; in MCAP, log time = publish time = the same instant in
//! nanoseconds, and message `timestamp`s / ROS `header.stamp`s carry it as sec + nsec. Times must
//! be finite and non-negative.
//!
//! # Skull frame
//! Every point of the mouth is in the skull frame, in metres, with the ROS REP 103 convention:
//! **x forward** (out of the face), **y to the head's left**, **z up**; right-handed. The head is
//! fixed, so the skull frame is also the simulator's world frame. The `.rrd` declares it with
//! `ViewCoordinates::FLU` and the MCAP scene uses `frame_id` [`SKULL_FRAME_ID`]; Foxglove's 3D
//! panel is z-up by default, so both viewers show the face upright without configuration.
//!
//! # Cost
//! Measured by `cargo bench --bench record` on a synthetic 30 s run of the full size (60 FPS,
//! 27 channels × generated/achieved/capture, 14 actuators, 13 anchors and cables, 135
//! syllables), release build, on the shared 2-core machine: [`write_all`] ≈ 0.19–0.22 s
//! (≈ 140× real time; the three files are written on three threads, and `run.mcap`, the JSON
//! one, is the longest at ≈ 0.16 s); `recording.rrd` ≈ 11.9 MB per minute of speech,
//! `run.mcap` ≈ 7.6 MB/min, `run.ros2.mcap` ≈ 2 MB/min. The `.rrd` is over the 5 MB/min aim:
//! see [`rrd`] for why one entity per channel costs what it does and what the alternative
//! would be. In a real run (`lipbench run scenarios/passage.toml`, 47 s of speech, release)
//! the recordings take 19–22 % of the run's wall time.

use std::borrow::Cow;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use lipcore::syllable::TimedSyllable;
use lipcore::trajectory::Trajectory;

mod colors;
pub mod mcap_json;
pub mod ros2;
pub mod rrd;
mod rrd_sink;
mod schemas;

#[doc(hidden)] // test and benchmark data, not part of the API
pub mod synthetic;
#[cfg(test)]
mod tests;

/// File name of the Rerun recording in a run's output directory.
pub const RRD_FILE: &str = "recording.rrd";
/// File name of the JSON MCAP (Foxglove) in a run's output directory.
pub const MCAP_FILE: &str = "run.mcap";
/// File name of the ROS 2 MCAP in a run's output directory.
pub const ROS2_MCAP_FILE: &str = "run.ros2.mcap";
/// The `frame_id` of the skull frame in MCAP messages (see the module docs for its axes).
pub const SKULL_FRAME_ID: &str = "skull";

/// Everything a run recording shows. Plain data, borrowed from the caller.
///
/// Optional parts are simply left out of the recordings when absent (`None` or empty).
#[derive(Debug, Clone, Copy)]
pub struct RunRecord<'a> {
    /// Scenario or run name: the Rerun recording name and the `name` of MCAP log entries.
    pub name: &'a str,
    /// The generated lip trajectory (27 ARKit channels).
    pub generated: &'a Trajectory,
    /// The achieved-blendshape estimate from the simulator, when the run was simulated.
    pub achieved: Option<&'a Trajectory>,
    /// A human capture, already aligned to the run's timeline.
    pub capture: Option<&'a Trajectory>,
    /// The timed syllables (each becomes an event at its start).
    pub syllables: &'a [TimedSyllable],
    /// The audio's RMS envelope (linear RMS, full scale = 1).
    pub energy: Option<Series<'a>>,
    /// The actuators' time series; empty when the run was not simulated.
    pub actuators: ActuatorTrack<'a>,
    /// Saturation episodes found by the simulator (each becomes an event at its start).
    pub episodes: &'a [Episode],
    /// The simulated mouth's geometry over time, for the 3D views.
    pub mouth: Option<&'a MouthAnimation<'a>>,
    /// Metrics of generated and achieved motion against the capture.
    pub metrics: Option<&'a CaptureMetrics>,
}

/// A sampled signal: `values[i]` at `times_s[i]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Series<'a> {
    /// Sample times, seconds.
    pub times_s: &'a [f64],
    /// Sample values (same length as `times_s`).
    pub values: &'a [f64],
}

/// All actuators sampled on one shared time base (the simulator's frame times), so that every
/// frame is one `JointState` with every actuator in it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActuatorTrack<'a> {
    /// Frame times, seconds.
    pub times_s: &'a [f64],
    /// One series per actuator; every array has `times_s.len()` values.
    pub series: &'a [ActuatorSeries],
}

/// One actuator over a run. Angles are of the actuator's output shaft (after the gearbox).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ActuatorSeries {
    /// Actuator name as in the robot model (`jaw`, `upper_lip_raise_left`, …); also the ROS joint
    /// name and the Rerun entity name, so it must be ASCII letters, digits, `_` or `-`.
    pub name: String,
    /// Position command the actuator received (after the retargeting clamp), rad.
    pub command_rad: Vec<f64>,
    /// Simulated position, rad.
    pub position_rad: Vec<f64>,
    /// Simulated velocity, rad/s.
    pub velocity_rad_s: Vec<f64>,
    /// Torque the actuator applied, N·m.
    pub torque_nm: Vec<f64>,
    /// Torque available at the current speed, τ_max(ω) = τ_stall·(1 − |ω|/ω₀), N·m.
    pub torque_limit_nm: Vec<f64>,
    /// |τ| / τ_max(ω): 1 means saturated.
    pub utilisation: Vec<f64>,
}

/// Which limit a saturation episode hit: the simulator's limit flags, defined once there (with
/// their words, [`Limit::label`], and the unit of an episode's peak, [`Limit::peak_unit`]).
pub use sim::report::Limit;

/// A span of time during which one actuator or cable was at a limit.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    /// Start, seconds.
    pub start_s: f64,
    /// End, seconds.
    pub end_s: f64,
    /// The actuator or cable name.
    pub subject: String,
    /// The limit hit.
    pub limit: Limit,
    /// The peak value during the episode, in [`Limit::peak_unit`].
    pub peak: f64,
}

impl Episode {
    /// The event text: `jaw: torque limit 1.200–1.350 s (0.150 s), peak 0.512 N·m`.
    pub fn describe(&self) -> String {
        format!(
            "{}: {} limit {:.3}–{:.3} s ({:.3} s), peak {:.3} {}",
            self.subject,
            self.limit,
            self.start_s,
            self.end_s,
            self.end_s - self.start_s,
            self.peak,
            self.limit.peak_unit()
        )
    }
}

/// A point in the skull frame, metres (x forward, y left, z up).
pub type Point3 = [f32; 3];

/// A rigid transform `parent_from_child`: `p_parent = R·p_child + t`, with `R` the rotation of
/// the unit quaternion `rotation_xyzw` and `t` = `translation_m`. Named for its frames where it
/// is used (`world_from_jaw`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RigidTransform {
    /// Translation `t`, metres: where the child frame's origin is in the parent frame.
    pub translation_m: Point3,
    /// Rotation `R` as a unit quaternion `[x, y, z, w]` (the Rerun and ROS order).
    pub rotation_xyzw: [f32; 4],
}

impl RigidTransform {
    /// The identity.
    pub const IDENTITY: RigidTransform = RigidTransform {
        translation_m: [0.0; 3],
        rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
    };

    /// `R·p + t`: the point `p` of the child frame in the parent frame. The rotation is
    /// `q·p·q⁻¹`, evaluated as `p + 2w(u×p) + 2u×(u×p)` (`u` the quaternion's vector part),
    /// as the viewers do, in `f32`.
    pub fn apply(&self, p: Point3) -> Point3 {
        let [ux, uy, uz, w] = self.rotation_xyzw;
        let cross = |a: Point3, b: Point3| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let u = [ux, uy, uz];
        let t = cross(u, p).map(|c| 2.0 * c);
        let ut = cross(u, t);
        let [tx, ty, tz] = self.translation_m;
        [
            p[0] + w * t[0] + ut[0] + tx,
            p[1] + w * t[1] + ut[1] + ty,
            p[2] + w * t[2] + ut[2] + tz,
        ]
    }

    /// `Rᵀ·(p − t)`: the point `p` of the parent frame in the child frame (the inverse of
    /// [`RigidTransform::apply`]).
    pub fn apply_inverse(&self, p: Point3) -> Point3 {
        let [x, y, z, w] = self.rotation_xyzw;
        let [tx, ty, tz] = self.translation_m;
        RigidTransform {
            translation_m: [0.0; 3],
            rotation_xyzw: [-x, -y, -z, w],
        }
        .apply([p[0] - tx, p[1] - ty, p[2] - tz])
    }
}

/// Makes mouth frame `i` on demand (see [`MouthAnimation::made`]).
pub type MakeFrame<'a> = Arc<dyn Fn(usize) -> MouthFrame + Send + Sync + 'a>;

/// The simulated mouth's geometry: what does not move (the skull, the jaw's shape, names) and
/// one [`MouthFrame`] per simulator frame.
///
/// The jaw is rigid, so it is its outline in its own frame, once, and a pose per frame
/// ([`MouthFrame::world_from_jaw`]): both viewers place the outline with the pose, which costs a
/// quarter of the bytes of the outline's points in every frame.
///
/// The frames are either held ([`MouthAnimation::frames`]) or made when a recorder reads them
/// ([`MouthAnimation::made`]: a run's frames are converted from the simulator's as they are
/// written, not copied: an hour's would be 130 MB); the recorders read them through
/// [`MouthAnimation::frame`] and [`MouthAnimation::each_frame`] only.
#[derive(Clone, Default)]
pub struct MouthAnimation<'a> {
    /// The skull's outline (a polyline through the skull's profile, or several joined), static.
    pub skull_outline_m: Vec<Point3>,
    /// The jaw's outline (a polyline) in the jaw frame; [`MouthFrame::world_from_jaw`] places it.
    pub jaw_outline_m: Vec<Point3>,
    /// Anchor names in the order of [`MouthFrame::anchors_m`].
    pub anchor_names: Vec<String>,
    /// The upper lip contour, corner to corner through the upper anchors: indices into each
    /// frame's [`MouthFrame::anchors_m`] (the lips are drawn through the anchors, so a frame
    /// does not repeat their points; see [`MouthAnimation::upper_lip`]).
    pub upper_contour: Vec<usize>,
    /// The lower lip contour, likewise.
    pub lower_contour: Vec<usize>,
    /// Cables in the order of [`MouthFrame::cables`].
    pub cables: Vec<CableInfo>,
    /// One frame per simulator output frame, in time order (when [`MouthAnimation::made`] is
    /// `None`).
    pub frames: Vec<MouthFrame>,
    /// Instead of `frames`: how many there are, and how to make each.
    pub made: Option<(usize, MakeFrame<'a>)>,
}

impl std::fmt::Debug for MouthAnimation<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MouthAnimation")
            .field("anchor_names", &self.anchor_names)
            .field("cables", &self.cables)
            .field("frames", &self.frame_count())
            .finish_non_exhaustive()
    }
}

impl MouthAnimation<'_> {
    /// The number of frames.
    pub fn frame_count(&self) -> usize {
        match &self.made {
            Some((count, _)) => *count,
            None => self.frames.len(),
        }
    }

    /// Frame `i`, held or made.
    pub fn frame(&self, i: usize) -> Option<Cow<'_, MouthFrame>> {
        match &self.made {
            Some((count, make)) => (i < *count).then(|| Cow::Owned(make(i))),
            None => self.frames.get(i).map(Cow::Borrowed),
        }
    }

    /// Every frame in order, held or made one at a time.
    pub fn each_frame(&self) -> impl Iterator<Item = Cow<'_, MouthFrame>> + '_ {
        (0..self.frame_count()).filter_map(|i| self.frame(i))
    }

    /// The upper lip of `frame`, corner to corner.
    pub fn upper_lip(&self, frame: &MouthFrame) -> Vec<Point3> {
        contour(frame, &self.upper_contour)
    }

    /// The lower lip of `frame`, corner to corner.
    pub fn lower_lip(&self, frame: &MouthFrame) -> Vec<Point3> {
        contour(frame, &self.lower_contour)
    }

    /// Cable `cable`'s anchor end in `frame`: its anchor's position.
    pub fn cable_anchor(&self, frame: &MouthFrame, cable: &CableInfo) -> Point3 {
        anchor_of(frame, cable.anchor)
    }
}

/// Anchor `i` of `frame` (validation checked every index; NaN, drawn as a gap, otherwise).
fn anchor_of(frame: &MouthFrame, i: usize) -> Point3 {
    frame.anchors_m.get(i).copied().unwrap_or([f32::NAN; 3])
}

/// The points of `frame`'s anchors at `indices`.
fn contour(frame: &MouthFrame, indices: &[usize]) -> Vec<Point3> {
    indices.iter().map(|&i| anchor_of(frame, i)).collect()
}

/// The static description of a cable.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CableInfo {
    /// Cable name as in the robot model.
    pub name: String,
    /// Maximum allowed tension, N (the colour scale's top; above it the cable is drawn red).
    pub max_tension_n: f32,
    /// The anchor it pulls: an index into each frame's [`MouthFrame::anchors_m`].
    pub anchor: usize,
    /// The body its routing point (sheath exit) is fixed to.
    pub routing_body: RoutingBody,
    /// The routing point in that body's frame (the skull frame, or the jaw frame of
    /// [`MouthFrame::world_from_jaw`]). Every frame's [`CableState::routing_m`] is this point
    /// placed by its body ([`validate`] checks it), so the `.rrd` draws the cable from a
    /// static point in its body's frame.
    pub routing_point_m: Point3,
}

/// The body a cable's routing point is fixed to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RoutingBody {
    /// The skull: the point does not move.
    #[default]
    Skull,
    /// The jaw: the point moves with [`MouthFrame::world_from_jaw`].
    Jaw,
}

/// How far a frame's routing point may lie from its cable's static routing point placed by its
/// body, metres: the `f32` rounding of the two placements, with a margin.
pub const ROUTING_TOLERANCE_M: f32 = 1e-6;

/// The mouth at one instant.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MouthFrame {
    /// Time, seconds.
    pub time_s: f64,
    /// The jaw's pose: jaw frame → skull frame, for [`MouthAnimation::jaw_outline_m`].
    pub world_from_jaw: RigidTransform,
    /// Lip anchor positions, in the order of [`MouthAnimation::anchor_names`].
    pub anchors_m: Vec<Point3>,
    /// Cable states, in the order of [`MouthAnimation::cables`].
    pub cables: Vec<CableState>,
    /// The jaw servo's four-bar linkage, when the model has one.
    pub four_bar: Option<FourBar>,
}

/// A cable at one instant: a straight segment from its routing point to its anchor
/// ([`MouthAnimation::cable_anchor`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CableState {
    /// Where the cable leaves its routing point (pulley or guide) toward the anchor.
    pub routing_m: Point3,
    /// Tension, N (0 when slack).
    pub tension_n: f32,
    /// True when the cable is slack.
    pub slack: bool,
}

/// The jaw servo's four-bar linkage at one instant: servo horn and coupler rod.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FourBar {
    /// The servo horn's pivot (the servo shaft).
    pub horn_pivot_m: Point3,
    /// The horn's tip, where the rod is attached.
    pub horn_tip_m: Point3,
    /// The rod's jaw end (its attachment on the jaw).
    pub rod_jaw_end_m: Point3,
    /// The jaw's hinge (temporomandibular axis) point, closing the linkage.
    pub jaw_hinge_m: Point3,
}

/// Pearson correlation, RMSE and mean absolute jerk of one channel against the capture.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Scores {
    /// Pearson correlation coefficient (−1…1; NaN when either signal is constant).
    pub pcc: f64,
    /// Root-mean-square error, in blendshape units.
    pub rmse: f64,
    /// Mean absolute jerk of the motion itself, units/s³.
    pub maj: f64,
}

/// The scores of one trajectory against the capture: per channel and their mean.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MetricSet {
    /// Per channel, by ARKit name (`jawOpen`), in channel order.
    pub channels: Vec<(String, Scores)>,
    /// The mean over channels.
    pub mean: Scores,
}

/// Generated and achieved motion against a human capture.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CaptureMetrics {
    /// Where the capture came from (a file name), for the record.
    pub capture_source: String,
    /// Generated motion vs capture.
    pub generated: MetricSet,
    /// Achieved (simulated) motion vs capture, when the run was simulated.
    pub achieved: Option<MetricSet>,
}

/// What can go wrong while recording. Every message names the file (or topic) concerned.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The input is not recordable: a bad time or mismatched lengths.
    #[error("{source_name}: {problem}")]
    Input {
        /// The input series concerned (`actuators/jaw/torque_nm`, `mouth frame 12`, …).
        source_name: String,
        /// What is wrong.
        problem: String,
    },
    /// A file-system operation failed.
    #[error(transparent)]
    Io(#[from] crate::io::FsError),
    /// The Rerun SDK reported an error.
    #[error("{}: rerun: {message}", path.display())]
    Rerun {
        /// The file concerned.
        path: PathBuf,
        /// The SDK's message.
        message: String,
    },
    /// The MCAP writer reported an error.
    #[error("{}: mcap: {source}", path.display())]
    Mcap {
        /// The file concerned.
        path: PathBuf,
        /// The writer's error.
        source: mcap::McapError,
    },
    /// A message could not be encoded.
    #[error("{}: topic {topic}: cannot encode message {index}: {message}", path.display())]
    Encode {
        /// The file concerned.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The message's index on its topic.
        index: usize,
        /// The encoder's message.
        message: String,
    },
    /// A writer thread of [`write_all`] panicked (a bug, in lipbench or a dependency); its
    /// temporary may be left behind, its final file is untouched.
    #[error("{}: the writer panicked", path.display())]
    Panicked {
        /// The file it was writing.
        path: PathBuf,
    },
    /// A file was written but is not complete (its end marker is missing or corrupt).
    #[error("{}: written file is incomplete: {problem}", path.display())]
    Incomplete {
        /// The file concerned.
        path: PathBuf,
        /// What is missing.
        problem: String,
    },
}

/// The paths [`write_all`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Written {
    /// `DIR/recording.rrd`.
    pub rrd: PathBuf,
    /// `DIR/run.mcap`.
    pub mcap: PathBuf,
    /// `DIR/run.ros2.mcap`, when the run has actuators (there is nothing to replay otherwise).
    pub ros2_mcap: Option<PathBuf>,
}

/// Writes all recordings of `run` into `dir` (created if needed): [`RRD_FILE`], [`MCAP_FILE`]
/// and, when the run has actuators, [`ROS2_MCAP_FILE`].
///
/// The input is checked once, before anything is written. The writers run on scoped threads
/// (the JSON MCAP takes the longest; the `.rrd` spends much of its time in the SDK's own
/// threads). Each file is atomic on its own: when one writer fails, the others still complete
/// their files, and the error returned is the first failure in the order above, naming its
/// file.
pub fn write_all(dir: &Path, run: &RunRecord<'_>) -> Result<Written, RecordError> {
    validate(run)?;
    let rrd = dir.join(RRD_FILE);
    let mcap = dir.join(MCAP_FILE);
    let ros2_mcap = (!run.actuators.series.is_empty()).then(|| dir.join(ROS2_MCAP_FILE));
    let (rrd_result, mcap_result, ros2_result) = std::thread::scope(|scope| {
        let mcap_thread = scope.spawn(|| mcap_json::write_unchecked(&mcap, run));
        let ros2_thread = ros2_mcap
            .as_deref()
            .map(|path| (path, scope.spawn(move || ros2::write_unchecked(path, run))));
        let rrd_result = rrd::write_unchecked(&rrd, run);
        let mcap_result = joined(mcap_thread, &mcap);
        let ros2_result = match ros2_thread {
            Some((path, thread)) => joined(thread, path),
            None => Ok(()),
        };
        (rrd_result, mcap_result, ros2_result)
    });
    rrd_result?;
    mcap_result?;
    ros2_result?;
    Ok(Written {
        rrd,
        mcap,
        ros2_mcap,
    })
}

/// The result of a scoped thread writing (or encoding for) the file at `path`, or, if it
/// panicked, [`RecordError::Panicked`] naming the file.
fn joined<T>(
    worker: std::thread::ScopedJoinHandle<'_, Result<T, RecordError>>,
    path: &Path,
) -> Result<T, RecordError> {
    worker.join().unwrap_or_else(|_| {
        Err(RecordError::Panicked {
            path: path.to_path_buf(),
        })
    })
}

/// Checks that `run` can be recorded: every time finite and non-negative, every array as long
/// as its time base, every mouth frame with the declared numbers of anchors and cables.
///
/// Values (blendshape activations, torques, points) are recorded as they are, NaN included: a
/// recording is where one looks for the NaN. JSON has no NaN, so the MCAP writes `null` there.
pub fn validate(run: &RunRecord<'_>) -> Result<(), RecordError> {
    check_trajectory("generated", run.generated)?;
    if let Some(t) = run.achieved {
        check_trajectory("achieved", t)?;
    }
    if let Some(t) = run.capture {
        check_trajectory("capture", t)?;
    }
    for (i, s) in run.syllables.iter().enumerate() {
        check_time(&format!("syllable {i} ({})", s.syllable.text), 0, s.start_s)?;
    }
    for (i, e) in run.episodes.iter().enumerate() {
        check_time(&format!("episode {i} ({})", e.subject), 0, e.start_s)?;
    }
    if let Some(energy) = run.energy {
        check_times("energy", energy.times_s)?;
        check_len("energy values", energy.times_s.len(), energy.values.len())?;
    }
    let track = run.actuators;
    check_times("actuator times", track.times_s)?;
    let n = track.times_s.len();
    for a in track.series {
        for (field, values) in [
            ("command_rad", &a.command_rad),
            ("position_rad", &a.position_rad),
            ("velocity_rad_s", &a.velocity_rad_s),
            ("torque_nm", &a.torque_nm),
            ("torque_limit_nm", &a.torque_limit_nm),
            ("utilisation", &a.utilisation),
        ] {
            check_len(&format!("actuators/{}/{field}", a.name), n, values.len())?;
        }
        check_name(&format!("actuator {:?}", a.name), &a.name)?;
    }
    if let Some(mouth) = run.mouth {
        let anchors = mouth.anchor_names.len();
        let indices = [
            ("upper lip contour", &mouth.upper_contour),
            ("lower lip contour", &mouth.lower_contour),
        ];
        for (name, contour) in indices {
            if let Some(&i) = contour.iter().find(|&&i| i >= anchors) {
                return Err(input(name, format!("anchor {i} of {anchors}")));
            }
        }
        if let Some(c) = mouth.cables.iter().find(|c| c.anchor >= anchors) {
            return Err(input(
                &format!("cable {:?}", c.name),
                format!("anchor {} of {anchors}", c.anchor),
            ));
        }
        let mut previous = f64::NEG_INFINITY;
        for (i, frame) in mouth.each_frame().enumerate() {
            let name = format!("mouth frame {i}");
            check_time(&name, i, frame.time_s)?;
            if frame.time_s < previous {
                return Err(input(
                    &name,
                    format!("time {} s goes backwards", frame.time_s),
                ));
            }
            previous = frame.time_s;
            check_len(
                &format!("{name} anchors"),
                mouth.anchor_names.len(),
                frame.anchors_m.len(),
            )?;
            check_len(
                &format!("{name} cables"),
                mouth.cables.len(),
                frame.cables.len(),
            )?;
            for (info, state) in mouth.cables.iter().zip(&frame.cables) {
                let placed = match info.routing_body {
                    RoutingBody::Skull => info.routing_point_m,
                    RoutingBody::Jaw => frame.world_from_jaw.apply(info.routing_point_m),
                };
                let within = placed
                    .iter()
                    .zip(&state.routing_m)
                    .all(|(a, b)| (a - b).abs() <= ROUTING_TOLERANCE_M);
                // A NaN is not within either.
                if !within {
                    let off = placed
                        .iter()
                        .zip(&state.routing_m)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0f32, |m, d| if d > m || d.is_nan() { d } else { m });
                    return Err(input(
                        &format!("{name} cable {:?}", info.name),
                        format!(
                            "routing point {:?} is {off:e} m from its static routing point \
                             placed by the {}",
                            state.routing_m,
                            match info.routing_body {
                                RoutingBody::Skull => "skull",
                                RoutingBody::Jaw => "jaw",
                            }
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

fn input(source_name: &str, problem: String) -> RecordError {
    RecordError::Input {
        source_name: source_name.to_string(),
        problem,
    }
}

fn check_trajectory(name: &str, t: &Trajectory) -> Result<(), RecordError> {
    if !(t.frame_rate_hz.is_finite() && t.frame_rate_hz > 0.0) {
        return Err(input(
            name,
            format!("frame rate {} Hz is not a positive number", t.frame_rate_hz),
        ));
    }
    check_time(name, 0, t.start_s)?;
    if let Some(last) = t.len().checked_sub(1) {
        check_time(name, last, t.time_s(last))?;
    }
    Ok(())
}

fn check_times(name: &str, times_s: &[f64]) -> Result<(), RecordError> {
    let mut previous = f64::NEG_INFINITY;
    for (i, &t) in times_s.iter().enumerate() {
        check_time(name, i, t)?;
        if t < previous {
            return Err(input(
                name,
                format!("time {t} s at index {i} is before the previous one ({previous} s)"),
            ));
        }
        previous = t;
    }
    Ok(())
}

fn check_time(name: &str, index: usize, t: f64) -> Result<(), RecordError> {
    // u64 nanoseconds reach 584 years; anything past a day is a unit mistake, not speech.
    const MAX_S: f64 = 86_400.0;
    if t.is_finite() && (0.0..=MAX_S).contains(&t) {
        Ok(())
    } else {
        Err(input(
            name,
            format!("time {t} s at index {index} is not within 0…{MAX_S} s"),
        ))
    }
}

fn check_len(name: &str, expected: usize, got: usize) -> Result<(), RecordError> {
    if expected == got {
        Ok(())
    } else {
        Err(input(
            name,
            format!("{got} values where {expected} were expected"),
        ))
    }
}

fn check_name(what: &str, name: &str) -> Result<(), RecordError> {
    let ok = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if ok {
        Ok(())
    } else {
        Err(input(
            what,
            "names must be non-empty ASCII letters, digits, '_' or '-' (they become entity paths and ROS joint names)".to_string(),
        ))
    }
}

/// Nanoseconds of a validated time (finite, in 0…86 400 s).
pub(crate) fn nanos(t_s: f64) -> u64 {
    // Validated input: the cast cannot saturate. Rounded, not truncated, so 1/60 s steps land on
    // the nearest nanosecond.
    (t_s * 1e9).round() as u64
}

/// A validated time as ROS/Foxglove `sec` + `nsec`.
pub(crate) fn sec_nsec(t_s: f64) -> (u32, u32) {
    let ns = nanos(t_s);
    ((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

/// The frame times of a validated trajectory.
pub(crate) fn frame_times(t: &Trajectory) -> Vec<f64> {
    (0..t.len()).map(|i| t.time_s(i)).collect()
}

/// One entry of the events log, shared by the `.rrd` (`/events`) and the MCAP (`/events`).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Event {
    /// When, seconds.
    pub time_s: f64,
    /// The text shown.
    pub text: String,
    /// A saturation episode (shown as a warning) rather than a syllable (info).
    pub warning: bool,
}

/// The events of a run, in time order (syllables before episodes at equal times): each syllable
/// with its pinyin and visemes at its start, each saturation episode at its start.
pub(crate) fn events(run: &RunRecord<'_>) -> Vec<Event> {
    let syllables = run.syllables.iter().map(|s| {
        let visemes: Vec<&str> = s.syllable.visemes.iter().map(|v| v.name()).collect();
        Event {
            time_s: s.start_s,
            text: format!(
                "{} {} [{}] {:.3}–{:.3} s",
                s.syllable.text,
                s.syllable.pinyin,
                visemes.join(" "),
                s.start_s,
                s.end_s
            ),
            warning: false,
        }
    });
    let episodes = run.episodes.iter().map(|e| Event {
        time_s: e.start_s,
        text: format!("saturation: {}", e.describe()),
        warning: true,
    });
    let mut all: Vec<Event> = syllables.chain(episodes).collect();
    // Stable: at equal times syllables stay before episodes and inputs keep their order.
    all.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    all
}
