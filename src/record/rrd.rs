//! The Rerun recording, `recording.rrd`.
//!
//! # Entities
//! All temporal data is on the duration timeline [`TIMELINE`] (`time`, seconds).
//!
//! | entity                                   | archetype       | content                                  |
//! |------------------------------------------|-----------------|------------------------------------------|
//! | `/mouth`                                 | ViewCoordinates | static: FLU (x forward, y left, z up)    |
//! | `/mouth/skull`                           | LineStrips3D    | static skull outline                     |
//! | `/mouth/jaw`                             | LineStrips3D, Transform3D | static jaw outline in the jaw frame; the jaw's pose `world_from_jaw` in time |
//! | `/mouth/lips/upper`, `/mouth/lips/lower` | LineStrips3D    | lip contours through the anchors         |
//! | `/mouth/anchors`                         | Points3D        | lip anchors (labels static)              |
//! | `/mouth/cables`                          | LineStrips3D    | routing point → anchor, coloured by tension |
//! | `/mouth/four_bar`                        | LineStrips3D    | servo pivot → horn tip → rod's jaw end → jaw hinge |
//! | `/blendshapes/{generated,achieved,capture}/<channel>` | Scalars | ARKit channel (`jawOpen`, …)  |
//! | `/actuators/<name>/{command,position,torque,utilisation}` | Scalars | rad, rad, N·m, 1 |
//! | `/audio/rms`, `/audio/rms_dbfs`          | Scalars         | the audio's RMS envelope                 |
//! | `/events`                                | TextLog         | syllables (INFO), saturation episodes (WARN) |
//! | `/metrics`                               | TextDocument    | static markdown: PCC/RMSE/MAJ vs capture |
//!
//! In the jawOpen view generated is blue, achieved orange and capture green. The mouth has the
//! colours of the Foxglove scene in `run.mcap`: cables go from dark purple (no load) to yellow
//! (maximum tension) on viridis, pale grey when slack, red above the maximum. Colours, radii and
//! labels that never change are static; the cables' colours change with their tension and are
//! logged with their segments.
//!
//! Series go through `send_columns`: one Arrow chunk per entity and [`CHUNK_ROWS`] rows (about
//! two minutes), the fastest path through the SDK and nearly the most compact file, with
//! memory bounded on an hour-long run.
//!
//! # Rows: only those the viewer needs, exactly
//! Nothing is decimated or rounded; rows that show nothing new are left out:
//! - a scalar series keeps its [`kept_rows`]: every sample except those inside a stretch of
//!   equal values (bit for bit), whose first and last rows are kept. The time-series view draws
//!   straight lines between rows, so it draws the same line; the value at any sample's time is
//!   that sample's. A channel that never moves (`jawLeft` of most runs) is two rows;
//! - the 3D entities keep the first frame and each frame where they change (the 3D view shows
//!   the latest row at the time cursor, so a repeated frame would show nothing new);
//! - the jaw is rigid: its outline is static, in the jaw frame, and it moves by a `Transform3D`
//!   per frame (translation and quaternion, 28 bytes, where the outline's points were 84).
//!
//! A row of a series is then what is seen at that time, and the row count of an entity is the
//! number of changes plus the ends, not the number of frames: readers reconstruct a series at
//! any time as the latest row at or before it (the read-back tests do, against the input).
//!
//! # Size
//! Measured with `cargo run --example rrd_bytes -- recording.rrd` (bytes per entity as stored):
//! on the `passage` scenario (47.4 s of speech, no capture) 11.5 → 10.7 MB per minute of
//! speech; on the synthetic bench run (with a capture) 12.7 → 11.9 MB/min. The 5 MB/min aim is
//! out of reach of this layout without losing data, for this reason: a scalar row costs
//! 22.5 bytes on disk, of which the value is 8 (a moving `f64` does not compress) and 14.5 the
//! bookkeeping every row of an entity carries — a row id (16 bytes, 4 after LZ4), a time (8,
//! about 7) and a list offset (4, about 3.5). The passage run has 110 scalar series at 60 FPS
//! (27 + 27 blendshapes, 56 actuator series); after the rows above are left out 274 000 rows
//! remain (86 %): 6.2 MB, 7.8 MB/min before the mouth, whose 13 anchors, 15 lip points, 13
//! cables and pose move in every frame of a simulated run (2.6 MB/min). Neither lever the SDK
//! could offer exists in 0.36: its file sink always compresses with LZ4
//! (`EncodingOptions::PROTOBUF_COMPRESSED`; its one option is whether to write the footer), and
//! chunks from `send_columns` pass its batcher unchanged.
//!
//! What would reach the aim changes what is recorded, so it is left to a decision: logging each
//! source as one multi-instance entity (`/blendshapes/generated` with 27 scalars a row) divides
//! the bookkeeping by the instances (an estimate from the costs above: ≈ 6.7 MB/min for
//! passage, still over the aim with the mouth), at the price of the per-channel entity paths
//! that make single channels selectable in the viewer. Velocity and torque limit, which would
//! add 28 more series, stay in the MCAP only ([`ACTUATOR_FIELDS`]).
//!
//! # Blueprint
//! The layout travels in the same file, as a blueprint store plus the command that makes it the
//! active and default layout (`RecordingStreamBuilder::with_blueprint`), so `rerun
//! recording.rrd` opens on it: the 3D mouth on the left; on the right, jawOpen generated vs
//! achieved vs capture (coloured as above through blueprint overrides), actuator utilisation,
//! and a tab group of the events log and (with a capture) the metrics document. Views for parts
//! a run lacks (no mouth, no actuators, no capture) are left out.

use std::borrow::Cow;
use std::fs;
use std::io::{Read as _, Seek as _, SeekFrom};
use std::path::Path;

use lipcore::blendshape::Channel;
use lipcore::trajectory::Trajectory;
use rerun::blueprint::{
    Blueprint, ContainerLike, Horizontal, Spatial3DView, Tabs, TextDocumentView, TextLogView,
    TimeSeriesView, Vertical,
};
use rerun::external::re_log_encoding::{Decodable as _, StreamFooter};
use rerun::{
    LineStrips3D, MediaType, Points3D, Quaternion, RecordingStream, RecordingStreamBuilder,
    Scalars, SeriesLines, TextDocument, TextLog, TextLogLevel, TimeColumn, Transform3D,
    ViewCoordinates,
};

use super::colors::{self, Rgba};
use super::{
    CableInfo, MetricSet, MouthAnimation, MouthFrame, Point3, RecordError, RunRecord, frame_times,
};
use crate::io::FsError;

/// The Rerun application id of every lipbench recording.
pub const APPLICATION_ID: &str = "lipbench";
/// The timeline everything temporal is on: a duration, in seconds from the utterance's start.
pub const TIMELINE: &str = "time";

/// The actuator series in the `.rrd`, one entity each under `/actuators/<name>/`: command,
/// position and torque, and utilisation |τ|/τ_max(ω). Velocity and the torque limit are in the
/// MCAP (`/actuators/state`); here every per-frame series costs about 20 bytes a frame, so the
/// four that answer "did it follow, and how close to its limit" are kept.
pub const ACTUATOR_FIELDS: [&str; 4] = ["command", "position", "torque", "utilisation"];

/// Line radii, metres (scene units). Thin enough to see a 2 mm cable beside a 20 mm lip.
const SKULL_RADIUS_M: f32 = 0.0004;
const JAW_RADIUS_M: f32 = 0.0008;
const LIP_RADIUS_M: f32 = 0.0012;
const CABLE_RADIUS_M: f32 = 0.0003;
const LINKAGE_RADIUS_M: f32 = 0.0008;
const ANCHOR_RADIUS_M: f32 = 0.0015;

/// Writes `recording.rrd` for `run` at `path` (atomically), after [`super::validate`].
pub fn write(path: &Path, run: &RunRecord<'_>) -> Result<(), RecordError> {
    super::validate(run)?;
    write_unchecked(path, run)
}

/// [`write`] without validation, for callers that validated already.
pub(crate) fn write_unchecked(path: &Path, run: &RunRecord<'_>) -> Result<(), RecordError> {
    let rerun_error = |message: String| RecordError::Rerun {
        path: path.to_path_buf(),
        message,
    };
    crate::io::replace(path, |tmp| {
        let rec = RecordingStreamBuilder::new(APPLICATION_ID)
            .recording_name(run.name)
            // The caller asked for a file: the `RERUN` environment variable must not turn it off.
            .enabled(true)
            .with_blueprint(blueprint(run))
            .save(tmp)
            .map_err(|e| rerun_error(e.to_string()))?;
        log_run(&rec, run).map_err(|e| rerun_error(e.to_string()))?;
        // The file sink writes on its own thread and only logs its I/O errors; a blocking flush
        // is where they surface.
        rec.flush_blocking()
            .map_err(|e| rerun_error(format!("flush: {e}")))?;
        // The last handle: joins the batcher and file-writer threads, which write the footer.
        drop(rec);
        check_footer(tmp)
    })
}

/// Checks that the file ends with a complete Rerun stream footer whose checksum matches: the
/// footer is the last thing the SDK writes, so a file that has it was written to the end.
pub(crate) fn check_footer(path: &Path) -> Result<(), RecordError> {
    let incomplete = |problem: String| RecordError::Incomplete {
        path: path.to_path_buf(),
        problem,
    };
    let io_error = |source| RecordError::from(FsError::on(path, "read back")(source));
    let mut file = fs::File::open(path).map_err(io_error)?;
    let len = file.metadata().map_err(io_error)?.len();
    let footer_len = StreamFooter::ENCODED_SIZE_BYTES as u64;
    if len < footer_len {
        return Err(incomplete(format!(
            "{len} bytes, shorter than a stream footer"
        )));
    }
    let mut tail = vec![0u8; StreamFooter::ENCODED_SIZE_BYTES];
    file.seek(SeekFrom::Start(len - footer_len))
        .map_err(io_error)?;
    file.read_exact(&mut tail).map_err(io_error)?;
    let footer = StreamFooter::from_rrd_bytes(&tail)
        .map_err(|e| incomplete(format!("no stream footer: {e}")))?;
    let Some(entry) = footer.entries.first() else {
        return Err(incomplete("stream footer lists no footer".to_string()));
    };
    let span = entry.rrd_footer_byte_span_from_start_excluding_header;
    let end = span.start.saturating_add(span.len);
    if end > len - footer_len {
        return Err(incomplete(format!(
            "footer span {}..{end} runs past the data",
            span.start
        )));
    }
    let Ok(payload_len) = usize::try_from(span.len) else {
        return Err(incomplete(format!("footer of {} bytes", span.len)));
    };
    let mut payload = vec![0u8; payload_len];
    file.seek(SeekFrom::Start(span.start)).map_err(io_error)?;
    file.read_exact(&mut payload).map_err(io_error)?;
    let crc = StreamFooter::compute_crc(&payload);
    if crc != entry.crc_excluding_header {
        return Err(incomplete(format!(
            "footer checksum {crc:#010x}, expected {:#010x}",
            entry.crc_excluding_header
        )));
    }
    Ok(())
}

type SdkResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;

fn log_run(rec: &RecordingStream, run: &RunRecord<'_>) -> SdkResult {
    if let Some(mouth) = run.mouth {
        log_mouth(rec, mouth)?;
    }
    log_trajectory(rec, "generated", run.generated)?;
    if let Some(t) = run.achieved {
        log_trajectory(rec, "achieved", t)?;
    }
    if let Some(t) = run.capture {
        log_trajectory(rec, "capture", t)?;
    }
    log_actuators(rec, run)?;
    if let Some(energy) = run.energy {
        let dbfs: Vec<f64> = energy.values.iter().map(|&v| dbfs(v)).collect();
        log_scalars(rec, "/audio/rms", energy.times_s, energy.values)?;
        log_scalars(rec, "/audio/rms_dbfs", energy.times_s, &dbfs)?;
    }
    log_events(rec, run)?;
    if let Some(metrics) = run.metrics {
        rec.log_static(
            "/metrics",
            &TextDocument::new(metrics_markdown(metrics)).with_media_type(MediaType::markdown()),
        )?;
    }
    Ok(())
}

/// Level in dB relative to full scale, floored at −120 dBFS (silence has no logarithm); NaN
/// stays NaN.
pub(crate) fn dbfs(rms: f64) -> f64 {
    if rms.is_nan() {
        return f64::NAN;
    }
    20.0 * rms.max(1e-6).log10()
}

/// Rows of an entity per `send_columns` chunk: about two minutes at 60 FPS, a few hundred
/// kilobytes for a scalar series and a few megabytes for the cables, so the SDK's encoding
/// buffers stay bounded however long the run (one chunk for a whole hour held 125 MB of
/// cable segments). The viewer loads and compacts chunks of this order best.
const CHUNK_ROWS: usize = 8192;

fn time_column(times_s: impl IntoIterator<Item = f64>) -> TimeColumn {
    TimeColumn::new_duration_secs(TIMELINE, times_s)
}

/// The rows of a sampled series that draw it exactly: every row except those inside a stretch
/// of equal values, of which the first and the last are kept. The time-series view draws a
/// straight line between consecutive rows, so the kept rows draw the same line as all of them,
/// and the latest-at value at any sample time is the sample's own: the series is reconstructed
/// exactly (see the read-back tests). A constant series is two rows.
///
/// Equality is of the bits: `-0.0` differs from `0.0`, and a stretch of identical NaNs (drawn as
/// a gap) is a stretch like any other.
pub(crate) fn kept_rows(values: &[f64]) -> Vec<usize> {
    let same = |a: Option<&f64>, b: Option<&f64>| matches!((a, b), (Some(a), Some(b)) if a.to_bits() == b.to_bits());
    (0..values.len())
        .filter(|&i| {
            let value = values.get(i);
            let previous = i.checked_sub(1).and_then(|j| values.get(j));
            !(same(previous, value) && same(value, values.get(i + 1)))
        })
        .collect()
}

/// The first frame and every frame whose `key` differs from the one before: all a latest-at
/// view (the 3D view) needs, since a dropped frame would show what the frame before it shows.
fn changed_frames<K: PartialEq>(
    mouth: &MouthAnimation<'_>,
    key: impl Fn(&MouthFrame) -> K,
) -> Vec<usize> {
    let mut previous: Option<K> = None;
    let mut kept = Vec::new();
    for (i, frame) in mouth.each_frame().enumerate() {
        let k = key(&frame);
        if previous.as_ref() != Some(&k) {
            kept.push(i);
            previous = Some(k);
        }
    }
    kept
}

/// The bits of points, for exact comparison (`0.0` ≠ `-0.0`, a NaN equals itself).
fn point_bits<'a>(points: impl IntoIterator<Item = &'a Point3>) -> Vec<u32> {
    points
        .into_iter()
        .flat_map(|p| p.map(f32::to_bits))
        .collect()
}

/// One scalar series, reduced to its [`kept_rows`].
fn log_scalars(rec: &RecordingStream, path: &str, times_s: &[f64], values: &[f64]) -> SdkResult {
    for part in kept_rows(values).chunks(CHUNK_ROWS) {
        let times = part.iter().filter_map(|&i| times_s.get(i).copied());
        let values = part.iter().filter_map(|&i| values.get(i).copied());
        rec.send_columns(
            path,
            [time_column(times)],
            Scalars::new(values).columns_of_unit_batches()?,
        )?;
    }
    Ok(())
}

fn log_trajectory(rec: &RecordingStream, source: &str, t: &Trajectory) -> SdkResult {
    let times = frame_times(t);
    for channel in Channel::ALL {
        let path = format!("/blendshapes/{source}/{}", channel.arkit_name());
        let values: Vec<f64> = t.frames.iter().map(|p| p.get(channel)).collect();
        log_scalars(rec, &path, &times, &values)?;
    }
    Ok(())
}

fn log_actuators(rec: &RecordingStream, run: &RunRecord<'_>) -> SdkResult {
    let track = run.actuators;
    for a in track.series {
        for (field, values) in ACTUATOR_FIELDS.iter().zip([
            &a.command_rad,
            &a.position_rad,
            &a.torque_nm,
            &a.utilisation,
        ]) {
            log_scalars(
                rec,
                &format!("/actuators/{}/{field}", a.name),
                track.times_s,
                values,
            )?;
        }
    }
    Ok(())
}

fn log_events(rec: &RecordingStream, run: &RunRecord<'_>) -> SdkResult {
    let events = super::events(run);
    if events.is_empty() {
        return Ok(());
    }
    let times: Vec<f64> = events.iter().map(|e| e.time_s).collect();
    let levels = events.iter().map(|e| {
        if e.warning {
            TextLogLevel::WARN
        } else {
            TextLogLevel::INFO
        }
    });
    let texts = events.iter().map(|e| e.text.as_str());
    rec.send_columns(
        "/events",
        [time_column(times)],
        TextLog::update_fields()
            .with_many_text(texts)
            .with_many_level(levels)
            .columns_of_unit_batches()?,
    )?;
    Ok(())
}

fn log_mouth(rec: &RecordingStream, mouth: &MouthAnimation) -> SdkResult {
    rec.log_static("/mouth", &ViewCoordinates::FLU())?;
    if !mouth.skull_outline_m.is_empty() {
        rec.log_static(
            "/mouth/skull",
            &LineStrips3D::new([mouth.skull_outline_m.iter().copied()])
                .with_radii([SKULL_RADIUS_M])
                .with_colors([colors::SKULL]),
        )?;
    }
    if mouth.frame_count() == 0 {
        return Ok(());
    }
    let log = MouthLog { rec, mouth };
    if !mouth.jaw_outline_m.is_empty() {
        log.jaw(&mouth.jaw_outline_m)?;
    }
    log.strips(
        "/mouth/lips/upper",
        &|f| mouth.upper_lip(f),
        LIP_RADIUS_M,
        colors::LIPS,
    )?;
    log.strips(
        "/mouth/lips/lower",
        &|f| mouth.lower_lip(f),
        LIP_RADIUS_M,
        colors::LIPS,
    )?;
    if mouth.each_frame().any(|f| f.four_bar.is_some()) {
        log.strips(
            "/mouth/four_bar",
            &|f| {
                f.four_bar
                    .map(|l| vec![l.horn_pivot_m, l.horn_tip_m, l.rod_jaw_end_m, l.jaw_hinge_m])
                    .unwrap_or_default()
            },
            LINKAGE_RADIUS_M,
            colors::LINKAGE,
        )?;
    }
    if !mouth.anchor_names.is_empty() {
        log.anchors(&mouth.anchor_names)?;
    }
    if !mouth.cables.is_empty() {
        log.cables(&mouth.cables)?;
    }
    Ok(())
}

/// The mouth's frames and the recording they go to. Each entity (each component of the
/// cables) keeps only the frames where it changes.
struct MouthLog<'a> {
    rec: &'a RecordingStream,
    mouth: &'a MouthAnimation<'a>,
}

impl MouthLog<'_> {
    /// The times of the `kept` frames.
    fn times(&self, kept: &[MouthFrame]) -> TimeColumn {
        time_column(kept.iter().map(|f| f.time_s).collect::<Vec<f64>>())
    }

    /// The `kept` frames (made one chunk at a time when the frames are made on demand).
    fn kept(&self, kept: &[usize]) -> Vec<MouthFrame> {
        kept.iter()
            .filter_map(|&i| self.mouth.frame(i).map(Cow::into_owned))
            .collect()
    }

    /// The jaw: its outline once, in the jaw frame, and its pose in time.
    fn jaw(&self, outline_m: &[Point3]) -> SdkResult {
        self.rec.log_static(
            "/mouth/jaw",
            &LineStrips3D::new([outline_m.iter().copied()])
                .with_radii([JAW_RADIUS_M])
                .with_colors([colors::JAW]),
        )?;
        let kept = changed_frames(self.mouth, |f| {
            let pose = f.world_from_jaw;
            point_bits([&pose.translation_m])
                .into_iter()
                .chain(pose.rotation_xyzw.map(f32::to_bits))
                .collect::<Vec<u32>>()
        });
        for part in kept.chunks(CHUNK_ROWS) {
            let poses = self.kept(part);
            self.rec.send_columns(
                "/mouth/jaw",
                [self.times(&poses)],
                Transform3D::update_fields()
                    .with_many_translation(poses.iter().map(|f| f.world_from_jaw.translation_m))
                    .with_many_quaternion(
                        poses
                            .iter()
                            .map(|f| Quaternion::from_xyzw(f.world_from_jaw.rotation_xyzw)),
                    )
                    .columns_of_unit_batches()?,
            )?;
        }
        Ok(())
    }

    /// One line strip per frame at `path`, drawn with `radius` and `color`.
    fn strips(
        &self,
        path: &str,
        strip: &dyn Fn(&MouthFrame) -> Vec<Point3>,
        radius: f32,
        color: Rgba,
    ) -> SdkResult {
        let kept = changed_frames(self.mouth, |f| point_bits(&strip(f)));
        for part in kept.chunks(CHUNK_ROWS) {
            let frames = self.kept(part);
            self.rec.send_columns(
                path,
                [self.times(&frames)],
                LineStrips3D::new(frames.iter().map(strip)).columns_of_unit_batches()?,
            )?;
        }
        self.rec.log_static(
            path,
            &LineStrips3D::update_fields()
                .with_radii([radius])
                .with_colors([color]),
        )?;
        Ok(())
    }

    /// The lip anchors as labelled points.
    fn anchors(&self, names: &[String]) -> SdkResult {
        let kept = changed_frames(self.mouth, |f| point_bits(&f.anchors_m));
        for part in kept.chunks(CHUNK_ROWS) {
            let anchors = self.kept(part);
            self.rec.send_columns(
                "/mouth/anchors",
                [self.times(&anchors)],
                Points3D::new(anchors.iter().flat_map(|f| f.anchors_m.iter().copied()))
                    .columns(std::iter::repeat_n(names.len(), anchors.len()))?,
            )?;
        }
        self.rec.log_static(
            "/mouth/anchors",
            &Points3D::update_fields()
                .with_radii([ANCHOR_RADIUS_M])
                .with_colors([colors::ANCHOR])
                .with_labels(names.iter().map(String::as_str))
                .with_show_labels(false),
        )?;
        Ok(())
    }

    /// The cables as segments coloured by tension. Segments and colours go in one chunk, with
    /// the frames where either changes: colours alone would change nearly as often (measured:
    /// 81 % of the frames of the passage scenario), and two chunks cost more than the rows
    /// they save.
    fn cables(&self, cables: &[CableInfo]) -> SdkResult {
        let segments = |f: &MouthFrame| -> Vec<[Point3; 2]> {
            f.cables
                .iter()
                .zip(cables)
                .map(|(c, info)| [c.routing_m, self.mouth.cable_anchor(f, info)])
                .collect()
        };
        let cable_colors = |f: &MouthFrame| -> Vec<Rgba> {
            f.cables
                .iter()
                .zip(cables)
                .map(|(c, info)| colors::cable(c.tension_n, info.max_tension_n, c.slack))
                .collect()
        };
        let kept = changed_frames(self.mouth, |f| {
            (point_bits(segments(f).iter().flatten()), cable_colors(f))
        });
        for part in kept.chunks(CHUNK_ROWS) {
            let kept_frames = self.kept(part);
            self.rec.send_columns(
                "/mouth/cables",
                [self.times(&kept_frames)],
                LineStrips3D::new(kept_frames.iter().flat_map(&segments))
                    .with_colors(kept_frames.iter().flat_map(&cable_colors))
                    .columns(std::iter::repeat_n(cables.len(), kept_frames.len()))?,
            )?;
        }
        self.rec.log_static(
            "/mouth/cables",
            &LineStrips3D::update_fields()
                .with_radii([CABLE_RADIUS_M])
                .with_labels(cables.iter().map(|c| c.name.as_str()))
                .with_show_labels(false),
        )?;
        Ok(())
    }
}

/// The viewer layout for `run`; see the module docs.
fn blueprint(run: &RunRecord<'_>) -> Blueprint {
    let jaw = Channel::JawOpen.arkit_name();
    let sources = [
        ("generated", true, colors::GENERATED),
        ("achieved", run.achieved.is_some(), colors::ACHIEVED),
        ("capture", run.capture.is_some(), colors::CAPTURE),
    ];
    let jaw_paths: Vec<String> = sources
        .iter()
        .filter(|(_, present, _)| *present)
        .map(|(source, _, _)| format!("/blendshapes/{source}/{jaw}"))
        .collect();
    // Colours and legend names as blueprint overrides: one source, one colour, in both files.
    let mut jaw_view = TimeSeriesView::new(format!("{jaw}: generated vs achieved vs capture"))
        .with_origin("/blendshapes")
        .with_contents(jaw_paths);
    for (source, present, color) in sources {
        if present {
            jaw_view = jaw_view.with_override(
                format!("/blendshapes/{source}/{jaw}"),
                &SeriesLines::new()
                    .with_colors([color])
                    .with_names([format!("{jaw} {source}")]),
            );
        }
    }
    let mut right: Vec<ContainerLike> = vec![jaw_view.into()];
    if !run.actuators.series.is_empty() {
        right.push(
            TimeSeriesView::new("actuator utilisation |τ|/τmax(ω)")
                .with_origin("/actuators")
                .with_contents(
                    run.actuators
                        .series
                        .iter()
                        .map(|a| format!("/actuators/{}/utilisation", a.name)),
                )
                .into(),
        );
    }
    let mut tabs: Vec<ContainerLike> =
        vec![TextLogView::new("events").with_origin("/events").into()];
    if run.metrics.is_some() {
        tabs.push(
            TextDocumentView::new("metrics vs capture")
                .with_origin("/metrics")
                .into(),
        );
    }
    right.push(Tabs::new(tabs).into());
    let right: ContainerLike = Vertical::new(right).into();
    let root: ContainerLike = if run.mouth.is_some() {
        Horizontal::new([
            Spatial3DView::new("mouth (skull frame: x forward, y left, z up)")
                .with_origin("/mouth")
                .into(),
            right,
        ])
        .into()
    } else {
        right
    };
    Blueprint::new(root)
}

/// The metrics as a markdown document: the means, then one table row per channel.
pub(crate) fn metrics_markdown(m: &super::CaptureMetrics) -> String {
    let mut sets: Vec<(&str, &MetricSet)> = vec![("generated", &m.generated)];
    if let Some(a) = &m.achieved {
        sets.push(("achieved", a));
    }
    let mut md = format!(
        "# Metrics against the capture\n\nCapture: `{}`\n\n",
        m.capture_source
    );
    md.push_str("| motion | PCC | RMSE | MAJ |\n|---|---:|---:|---:|\n");
    for (name, set) in &sets {
        md.push_str(&format!(
            "| {name} (mean) | {:.3} | {:.4} | {:.3} |\n",
            set.mean.pcc, set.mean.rmse, set.mean.maj
        ));
    }
    for (name, set) in &sets {
        md.push_str(&format!(
            "\n## {name} vs capture, per channel\n\n| channel | PCC | RMSE | MAJ |\n|---|---:|---:|---:|\n"
        ));
        for (channel, s) in &set.channels {
            md.push_str(&format!(
                "| {channel} | {:.3} | {:.4} | {:.3} |\n",
                s.pcc, s.rmse, s.maj
            ));
        }
    }
    md
}
