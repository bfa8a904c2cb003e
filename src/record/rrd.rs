//! The Rerun recording, `recording.rrd`.
//!
//! # Entities
//! All temporal data is on the duration timeline [`TIMELINE`] (`time`, seconds). A source of
//! series is one entity whose channels are the instances of one `Scalars` batch, named by its
//! static `SeriesLines` names: one plot per source, whose lines the legend toggles.
//!
//! | entity                                   | archetype       | content                                  |
//! |------------------------------------------|-----------------|------------------------------------------|
//! | `/mouth`                                 | ViewCoordinates | static: FLU (x forward, y left, z up)    |
//! | `/mouth/skull`                           | LineStrips3D    | static skull outline                     |
//! | `/mouth/jaw`                             | LineStrips3D, Transform3D | static jaw outline in the jaw frame; the jaw's pose `world_from_jaw` in time |
//! | `/mouth/lips`                            | LineStrips3D    | two strips, upper and lower lip, corner to corner through the anchors |
//! | `/mouth/cables`                          | Arrows3D        | skull-routed cables: static origins (routing points), vectors to the anchors and colours (tension) in time |
//! | `/mouth/jaw/cables`                      | Arrows3D        | jaw-routed cables, the same in the jaw frame |
//! | `/mouth/four_bar`                        | LineStrips3D    | servo pivot → horn tip → rod's jaw end → jaw hinge |
//! | `/mouth/anchors`                         | Points3D        | only anchors on no lip contour (none on head14), labelled |
//! | `/blendshapes/{generated,achieved,capture}` | Scalars      | 27 instances: the ARKit channels in `Channel::ALL` order, named `jawOpen`, … |
//! | `/actuators/{command,position,torque,utilisation}` | Scalars | one instance per actuator, named after it: rad, rad, N·m, 1 |
//! | `/audio/rms`, `/audio/rms_dbfs`          | Scalars         | the audio's RMS envelope                 |
//! | `/events`                                | TextLog         | syllables (INFO), saturation episodes (WARN) |
//! | `/metrics`                               | TextDocument    | static markdown: PCC/RMSE/MAJ vs capture |
//!
//! The mouth holds each moving point once where it can: the lips' vertices are the anchors (so
//! an anchor on a lip is not drawn again as a point), and a cable is an arrow from its routing
//! point, static in the frame of the body it is fixed to, to its anchor (the arrow's tip marks
//! the anchor). What a frame's data determine is recoverable from the file exactly: the
//! anchors are the lip vertices bit for bit, the routing points the static origins (placed by
//! the jaw's pose for jaw-routed cables); the arrows' tips reach the anchors within `f32`
//! rounding (< 1 µm).
//!
//! In the jawOpen view generated is blue, achieved orange and capture green. The mouth has the
//! colours of the Foxglove scene in `run.mcap`: cables go from dark purple (no load) to yellow
//! (maximum tension) on viridis, pale grey when slack, red above the maximum. Colours, radii and
//! labels that never change are static; the cables' colours change with their tension and are
//! logged with their vectors.
//!
//! Series go through `send_columns`: one Arrow chunk per entity and [`CHUNK_ROWS`] rows (about
//! two minutes), the fastest path through the SDK and nearly the most compact file, with
//! memory bounded on an hour-long run.
//!
//! # Rows: only those the viewer needs, exactly
//! Nothing is decimated or rounded; rows that show nothing new are left out:
//! - a source keeps its [`kept_rows`]: every sample except those inside a stretch where every
//!   channel of the source keeps its value (bit for bit), whose first and last rows are kept.
//!   The time-series view draws straight lines between rows, so it draws the same lines; the
//!   values at any sample's time are that sample's;
//! - the 3D entities keep the first frame and each frame where they change (the 3D view shows
//!   the latest row at the time cursor, so a repeated frame would show nothing new);
//! - the jaw is rigid: its outline is static, in the jaw frame, and it moves by a `Transform3D`
//!   per frame (translation and quaternion, 28 bytes, where the outline's points were 84).
//!
//! A row of an entity is then what is seen at that time: readers reconstruct a series at any
//! time as the latest row at or before it (the read-back tests do, against the input).
//!
//! # Size
//! Measured with `cargo run --example rrd_bytes -- recording.rrd` (bytes per entity as stored),
//! on the `passage` scenario (47.4 s of speech, no capture): **4.94 MB per minute of speech**
//! (10.2 MB/min with one entity per channel and the anchors, lips and cables each holding the
//! anchors). Where the bytes go, per minute: the actuators 1.81 MB (56 series), the blendshapes
//! 1.16 MB (54), the mouth 1.64 MB (lips 0.62, cables 0.76, linkage 0.14, jaw pose 0.12), the
//! audio envelope 0.14 MB, and the footer, blueprint and static data 0.2 MB, which longer runs
//! share out. A moving `f64` does not compress (its 8 bytes are about 8.8 on disk with the
//! row's share of the bookkeeping); what the layout saves is the bookkeeping every row of an
//! entity carries — a row id (16 bytes, 4 after LZ4), a time (8, about 7) and a list offset
//! (4, about 3.5) — which a source's channels now share, and the anchors' positions, which
//! were written three times. The file is written through `record::rrd_sink` with the SDK's
//! encoder and its file sink's options (`EncodingOptions::PROTOBUF_COMPRESSED`: LZ4), and
//! chunks from `send_columns` pass its batcher unchanged. Velocity and torque limit stay in the
//! MCAP only ([`ACTUATOR_FIELDS`]).
//!
//! # Blueprint
//! The layout travels in the same file, as a blueprint store plus the command that makes it the
//! active and default layout (`RecordingStreamBuilder::with_blueprint`), so `rerun
//! recording.rrd` opens on it: the 3D mouth on the left; on the right, jawOpen generated vs
//! achieved vs capture (each source's entity with only its jawOpen line visible, coloured as
//! above, through blueprint overrides), actuator utilisation, and a tab group of the events
//! log, (with a capture) the metrics document, a plot per blendshape source and one per
//! actuator field (command, position, torque). Views for parts a run lacks (no mouth, no
//! actuators, no capture) are left out.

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
use rerun::external::re_log_encoding::{Decodable as _, EncodeError, StreamFooter};
use rerun::sink::LogSink;
use rerun::{
    Arrows3D, LineStrips3D, MediaType, Points3D, Quaternion, RecordingStream,
    RecordingStreamBuilder, Scalars, SeriesLines, TextDocument, TextLog, TextLogLevel, TimeColumn,
    Transform3D, ViewCoordinates,
};

use super::colors::{self, Rgba};
use super::rrd_sink::rrd_sink;
use super::{
    ActuatorSeries, CableInfo, MetricSet, MouthAnimation, MouthFrame, Point3, RecordError,
    RigidTransform, RoutingBody, RunRecord, frame_times,
};
use crate::io::FsError;

/// The Rerun application id of every lipbench recording.
pub const APPLICATION_ID: &str = "lipbench";
/// The timeline everything temporal is on: a duration, in seconds from the utterance's start.
pub const TIMELINE: &str = "time";

/// The actuator series in the `.rrd`, one entity each, `/actuators/<field>`, with an instance
/// per actuator: command, position and torque, and utilisation |τ|/τ_max(ω). Velocity and the
/// torque limit are in the MCAP (`/actuators/state`); here every series costs about 9 bytes a
/// frame, so the four that answer "did it follow, and how close to its limit" are kept.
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
    crate::io::replace(path, |tmp| {
        let file = fs::File::create(tmp).map_err(FsError::on(path, "create"))?;
        encode(path, file, run)?;
        check_footer(tmp)
    })
}

/// Encodes `run` as an `.rrd` stream into `writer` (for the output `path`, which errors name)
/// and returns the writer, flushed. An error of `writer` is [`RecordError::Io`], as any other
/// output's.
pub(crate) fn encode<W: std::io::Write + Send + 'static>(
    path: &Path,
    writer: W,
    run: &RunRecord<'_>,
) -> Result<W, RecordError> {
    let rerun_error = |message: String| RecordError::Rerun {
        path: path.to_path_buf(),
        message,
    };
    let encode_error = |e: EncodeError| match e {
        EncodeError::Write(reason) => RecordError::from(FsError::on(path, "write")(reason)),
        other => rerun_error(other.to_string()),
    };
    let (sink, output) = rrd_sink(writer).map_err(encode_error)?;
    let rec = RecordingStreamBuilder::new(APPLICATION_ID)
        .recording_name(run.name)
        // The caller asked for a file: the `RERUN` environment variable must not turn it off.
        .enabled(true)
        .with_blueprint(blueprint(run))
        .set_sinks(vec![Box::new(sink) as Box<dyn LogSink>])
        .map_err(|e| rerun_error(e.to_string()))?;
    let logged = log_run(&rec, run).map_err(|e| rerun_error(e.to_string()));
    let flushed = rec
        .flush_blocking()
        .map_err(|e| rerun_error(format!("flush: {e}")));
    // The last handle: joins the SDK's threads, so every message has reached the sink.
    drop(rec);
    // The sink's own error first: it is the I/O error a failed flush only reports as text.
    let writer = output.finish().map_err(encode_error)?;
    logged?;
    flushed?;
    Ok(writer)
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
        let at = |values: &[f64], i: usize| values.get(i).copied().unwrap_or(f64::NAN);
        log_series(rec, "/audio/rms", energy.times_s, &["rms"], |i, _| {
            at(energy.values, i)
        })?;
        log_series(
            rec,
            "/audio/rms_dbfs",
            energy.times_s,
            &["rms dBFS"],
            |i, _| dbfs(at(energy.values, i)),
        )?;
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
/// of equal rows, of which the first and the last are kept; `same(i, j)` says whether rows `i`
/// and `j` of the `len` rows are equal (for a multi-instance series: every instance). The
/// time-series view draws a straight line between consecutive rows, so the kept rows draw the
/// same lines as all of them, and the latest-at value at any sample time is the sample's own:
/// the series is reconstructed exactly (see the read-back tests). A constant series is two rows.
///
/// Equality is of the bits: `-0.0` differs from `0.0`, and a stretch of identical NaNs (drawn as
/// a gap) is a stretch like any other.
pub(crate) fn kept_rows(len: usize, same: impl Fn(usize, usize) -> bool) -> Vec<usize> {
    (0..len)
        .filter(|&i| !(i > 0 && i + 1 < len && same(i - 1, i) && same(i, i + 1)))
        .collect()
}

/// Whether two lists of points are the same bit for bit (`0.0` ≠ `-0.0`, a NaN equals itself).
fn same_points(a: &[Point3], b: &[Point3]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(p, q)| p.map(f32::to_bits) == q.map(f32::to_bits))
}

/// [`same_points`] for lists of line strips.
fn same_strips(a: &[Vec<Point3>], b: &[Vec<Point3>]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| same_points(p, q))
}

/// The series of one source as one entity at `path`: instance `k` of every row is series `k`,
/// named `names[k]` (static `SeriesLines` names: the legend of the source's plot, whose lines a
/// user toggles), and `value(i, k)` is its value at `times_s[i]`. The rows are the
/// [`kept_rows`] of all instances together; one row carries a time, a row id and the values, so
/// the bookkeeping of a row is shared by every series of the source.
fn log_series(
    rec: &RecordingStream,
    path: &str,
    times_s: &[f64],
    names: &[&str],
    value: impl Fn(usize, usize) -> f64,
) -> SdkResult {
    let width = names.len();
    rec.log_static(path, &SeriesLines::new().with_names(names.iter().copied()))?;
    let same =
        |i: usize, j: usize| (0..width).all(|k| value(i, k).to_bits() == value(j, k).to_bits());
    for part in kept_rows(times_s.len(), same).chunks(CHUNK_ROWS) {
        let times = part.iter().filter_map(|&i| times_s.get(i).copied());
        let values: Vec<f64> = part
            .iter()
            .flat_map(|&i| (0..width).map(move |k| (i, k)))
            .map(|(i, k)| value(i, k))
            .collect();
        rec.send_columns(
            path,
            [time_column(times)],
            Scalars::new(values).columns(std::iter::repeat_n(width, part.len()))?,
        )?;
    }
    Ok(())
}

/// The ARKit names of the channels, in [`Channel::ALL`] order: the instances of a blendshape
/// entity.
fn channel_names() -> Vec<&'static str> {
    Channel::ALL.iter().map(|c| c.arkit_name()).collect()
}

fn log_trajectory(rec: &RecordingStream, source: &str, t: &Trajectory) -> SdkResult {
    let times = frame_times(t);
    log_series(
        rec,
        &format!("/blendshapes/{source}"),
        &times,
        &channel_names(),
        |i, k| {
            t.frames
                .get(i)
                .zip(Channel::ALL.get(k))
                .map_or(f64::NAN, |(pose, &c)| pose.get(c))
        },
    )
}

/// The actuator series of one field of every actuator (command, position, …).
fn actuator_field(a: &ActuatorSeries, field: usize) -> &[f64] {
    match field {
        0 => &a.command_rad,
        1 => &a.position_rad,
        2 => &a.torque_nm,
        _ => &a.utilisation,
    }
}

fn log_actuators(rec: &RecordingStream, run: &RunRecord<'_>) -> SdkResult {
    let track = run.actuators;
    if track.series.is_empty() {
        return Ok(());
    }
    let names: Vec<&str> = track.series.iter().map(|a| a.name.as_str()).collect();
    for (field, name) in ACTUATOR_FIELDS.iter().enumerate() {
        log_series(
            rec,
            &format!("/actuators/{name}"),
            track.times_s,
            &names,
            |i, k| {
                track
                    .series
                    .get(k)
                    .and_then(|a| actuator_field(a, field).get(i))
                    .copied()
                    .unwrap_or(f64::NAN)
            },
        )?;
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
    let Some(first) = mouth.frame(0) else {
        return Ok(());
    };
    let log = MouthLog::new(rec, mouth, first.four_bar.is_some());
    log.statics()?;
    // Each frame is made once, a chunk at a time, and every entity takes its rows from it.
    let mut previous = Previous::default();
    let count = mouth.frame_count();
    for start in (0..count).step_by(CHUNK_ROWS) {
        let chunk: Vec<Cow<'_, MouthFrame>> = (start..count.min(start + CHUNK_ROWS))
            .filter_map(|i| mouth.frame(i))
            .collect();
        log.chunk(&chunk, &mut previous)?;
    }
    Ok(())
}

/// What each mouth entity showed in its last row, carried across chunks.
#[derive(Default)]
struct Previous {
    jaw: Option<RigidTransform>,
    lips: Option<Vec<Vec<Point3>>>,
    four_bar: Option<Vec<Vec<Point3>>>,
    anchors: Option<Vec<Point3>>,
    cables: [Option<(Vec<Point3>, Vec<Rgba>)>; 2],
}

/// The frames of `chunk` an entity keeps, each with what it shows (`shown(frame)`): the first
/// of the run and each that `same` tells apart from the kept frame before it (`previous`: what
/// the last kept frame showed, across chunks). All a latest-at view (the 3D view) needs, since
/// a dropped frame would show what the frame before it shows. What a frame shows is made once:
/// the rows are sent from it.
pub(crate) fn changed<'f, V: Clone>(
    chunk: &'f [Cow<'_, MouthFrame>],
    previous: &mut Option<V>,
    shown: impl Fn(&MouthFrame) -> V,
    same: impl Fn(&V, &V) -> bool,
) -> Vec<(&'f MouthFrame, V)> {
    let mut kept: Vec<(&'f MouthFrame, V)> = Vec::new();
    for frame in chunk {
        let v = shown(frame);
        let last = kept.last().map(|(_, v)| v).or(previous.as_ref());
        if !last.is_some_and(|l| same(l, &v)) {
            kept.push((frame.as_ref(), v));
        }
    }
    if let Some((_, v)) = kept.last() {
        *previous = Some(v.clone());
    }
    kept
}

/// The time column of the kept frames.
fn times<V>(kept: &[(&MouthFrame, V)]) -> TimeColumn {
    time_column(kept.iter().map(|(f, _)| f.time_s))
}

/// The mouth's entities and the recording they go to (see the module docs).
struct MouthLog<'a> {
    rec: &'a RecordingStream,
    mouth: &'a MouthAnimation<'a>,
    four_bar: bool,
    /// The anchors on no lip contour (drawn as points; those on a contour are the lips'
    /// vertices).
    loose_anchors: Vec<usize>,
    /// The cables routed on the skull and on the jaw, with their entity paths: indices into
    /// [`MouthAnimation::cables`].
    cable_groups: [(RoutingBody, &'static str, Vec<usize>); 2],
}

impl<'a> MouthLog<'a> {
    fn new(rec: &'a RecordingStream, mouth: &'a MouthAnimation<'a>, four_bar: bool) -> Self {
        let on = |body: RoutingBody| -> Vec<usize> {
            (0..mouth.cables.len())
                .filter(|&i| mouth.cables.get(i).is_some_and(|c| c.routing_body == body))
                .collect()
        };
        MouthLog {
            rec,
            mouth,
            four_bar,
            loose_anchors: (0..mouth.anchor_names.len())
                .filter(|i| !mouth.upper_contour.contains(i) && !mouth.lower_contour.contains(i))
                .collect(),
            cable_groups: [
                (RoutingBody::Skull, "/mouth/cables", on(RoutingBody::Skull)),
                (RoutingBody::Jaw, "/mouth/jaw/cables", on(RoutingBody::Jaw)),
            ],
        }
    }

    /// What never changes: the jaw's outline (in the jaw frame), and the radii, colours and
    /// labels of the lips, the linkage, the loose anchors and the cables (with the cables'
    /// origins, their routing points in their body's frame).
    fn statics(&self) -> SdkResult {
        let (rec, mouth) = (self.rec, self.mouth);
        if !mouth.jaw_outline_m.is_empty() {
            rec.log_static(
                "/mouth/jaw",
                &LineStrips3D::new([mouth.jaw_outline_m.iter().copied()])
                    .with_radii([JAW_RADIUS_M])
                    .with_colors([colors::JAW]),
            )?;
        }
        let strips = |labels: &[&str], radius: f32, color: Rgba| {
            LineStrips3D::update_fields()
                .with_radii([radius])
                .with_colors([color])
                .with_labels(labels.iter().copied())
                .with_show_labels(false)
        };
        rec.log_static(
            "/mouth/lips",
            &strips(&["upper lip", "lower lip"], LIP_RADIUS_M, colors::LIPS),
        )?;
        if self.four_bar {
            rec.log_static(
                "/mouth/four_bar",
                &strips(
                    &["four-bar: servo horn, rod, jaw lever"],
                    LINKAGE_RADIUS_M,
                    colors::LINKAGE,
                ),
            )?;
        }
        if !self.loose_anchors.is_empty() {
            rec.log_static(
                "/mouth/anchors",
                &Points3D::update_fields()
                    .with_radii([ANCHOR_RADIUS_M])
                    .with_colors([colors::ANCHOR])
                    .with_labels(
                        self.loose_anchors
                            .iter()
                            .filter_map(|&i| mouth.anchor_names.get(i))
                            .map(String::as_str),
                    )
                    .with_show_labels(false),
            )?;
        }
        for (_, path, cables) in self.cable_groups.iter().filter(|g| !g.2.is_empty()) {
            let infos = cables.iter().filter_map(|&i| mouth.cables.get(i));
            rec.log_static(
                *path,
                &Arrows3D::update_fields()
                    .with_origins(infos.clone().map(|c| c.routing_point_m))
                    .with_radii([CABLE_RADIUS_M])
                    .with_labels(infos.map(|c| c.name.as_str()))
                    .with_show_labels(false),
            )?;
        }
        Ok(())
    }

    /// The rows of every entity from one chunk of frames.
    fn chunk(&self, chunk: &[Cow<'_, MouthFrame>], previous: &mut Previous) -> SdkResult {
        let mouth = self.mouth;
        if !mouth.jaw_outline_m.is_empty() {
            // The jaw is rigid: its pose places the static outline.
            let kept = changed(
                chunk,
                &mut previous.jaw,
                |f| f.world_from_jaw,
                |a, b| {
                    same_points(&[a.translation_m], &[b.translation_m])
                        && a.rotation_xyzw.map(f32::to_bits) == b.rotation_xyzw.map(f32::to_bits)
                },
            );
            // A chunk where it holds still adds no row: its last row shows on.
            if !kept.is_empty() {
                self.rec.send_columns(
                    "/mouth/jaw",
                    [times(&kept)],
                    Transform3D::update_fields()
                        .with_many_translation(kept.iter().map(|(_, pose)| pose.translation_m))
                        .with_many_quaternion(
                            kept.iter()
                                .map(|(_, pose)| Quaternion::from_xyzw(pose.rotation_xyzw)),
                        )
                        .columns_of_unit_batches()?,
                )?;
            }
        }
        self.strips("/mouth/lips", chunk, &mut previous.lips, &|f| {
            vec![mouth.upper_lip(f), mouth.lower_lip(f)]
        })?;
        if self.four_bar {
            self.strips("/mouth/four_bar", chunk, &mut previous.four_bar, &|f| {
                f.four_bar
                    .map(|l| {
                        vec![vec![
                            l.horn_pivot_m,
                            l.horn_tip_m,
                            l.rod_jaw_end_m,
                            l.jaw_hinge_m,
                        ]]
                    })
                    .unwrap_or_default()
            })?;
        }
        if !self.loose_anchors.is_empty() {
            let points = |f: &MouthFrame| -> Vec<Point3> {
                self.loose_anchors
                    .iter()
                    .filter_map(|&i| f.anchors_m.get(i).copied())
                    .collect()
            };
            let kept = changed(chunk, &mut previous.anchors, points, |a, b| {
                same_points(a, b)
            });
            if !kept.is_empty() {
                self.rec.send_columns(
                    "/mouth/anchors",
                    [times(&kept)],
                    Points3D::new(kept.iter().flat_map(|(_, p)| p.iter().copied()))
                        .columns(std::iter::repeat_n(self.loose_anchors.len(), kept.len()))?,
                )?;
            }
        }
        for ((body, path, cables), previous) in self.cable_groups.iter().zip(&mut previous.cables) {
            if !cables.is_empty() {
                self.cables(path, *body, cables, chunk, previous)?;
            }
        }
        Ok(())
    }

    /// The line strips `strips(frame)` at `path`, from the frames of `chunk` where they change.
    fn strips(
        &self,
        path: &str,
        chunk: &[Cow<'_, MouthFrame>],
        previous: &mut Option<Vec<Vec<Point3>>>,
        strips: &dyn Fn(&MouthFrame) -> Vec<Vec<Point3>>,
    ) -> SdkResult {
        let kept = changed(chunk, previous, strips, |a, b| same_strips(a, b));
        if kept.is_empty() {
            return Ok(());
        }
        self.rec.send_columns(
            path,
            [times(&kept)],
            LineStrips3D::new(kept.iter().flat_map(|(_, s)| s).map(|s| s.iter().copied()))
                .columns(kept.iter().map(|(_, s)| s.len()))?,
        )?;
        Ok(())
    }

    /// The cables routed on `body` (indices into [`MouthAnimation::cables`]), at `path` (a child
    /// of the body's entity, so in its frame), as arrows from their static origins to their
    /// anchors: the vectors and the tension colours change in time. Vectors and colours go in
    /// one chunk, with the frames where either changes: colours alone would change nearly as
    /// often (measured: 81 % of the frames of the passage scenario), and two chunks cost more
    /// than the rows they save.
    fn cables(
        &self,
        path: &str,
        body: RoutingBody,
        cables: &[usize],
        chunk: &[Cow<'_, MouthFrame>],
        previous: &mut Option<(Vec<Point3>, Vec<Rgba>)>,
    ) -> SdkResult {
        let infos: Vec<(usize, &CableInfo)> = cables
            .iter()
            .filter_map(|&i| self.mouth.cables.get(i).map(|c| (i, c)))
            .collect();
        let vectors = |f: &MouthFrame| -> Vec<Point3> {
            infos
                .iter()
                .map(|(_, info)| {
                    let anchor = self.mouth.cable_anchor(f, info);
                    let anchor = match body {
                        RoutingBody::Skull => anchor,
                        RoutingBody::Jaw => f.world_from_jaw.apply_inverse(anchor),
                    };
                    let origin = info.routing_point_m;
                    [0, 1, 2].map(|k| anchor[k] - origin[k])
                })
                .collect()
        };
        let cable_colors = |f: &MouthFrame| -> Vec<Rgba> {
            infos
                .iter()
                .filter_map(|&(i, info)| {
                    let c = f.cables.get(i)?;
                    Some(colors::cable(c.tension_n, info.max_tension_n, c.slack))
                })
                .collect()
        };
        let kept = changed(
            chunk,
            previous,
            |f| (vectors(f), cable_colors(f)),
            |a, b| same_points(&a.0, &b.0) && a.1 == b.1,
        );
        if kept.is_empty() {
            return Ok(());
        }
        self.rec.send_columns(
            path,
            [times(&kept)],
            Arrows3D::update_fields()
                .with_vectors(kept.iter().flat_map(|(_, (v, _))| v.iter().copied()))
                .with_colors(kept.iter().flat_map(|(_, (_, c))| c.iter().copied()))
                .columns(std::iter::repeat_n(infos.len(), kept.len()))?,
        )?;
        Ok(())
    }
}

/// The viewer layout for `run`; see the module docs.
fn blueprint(run: &RunRecord<'_>) -> Blueprint {
    let jaw = Channel::JawOpen;
    let sources: Vec<(&str, Rgba)> = [
        ("generated", true, colors::GENERATED),
        ("achieved", run.achieved.is_some(), colors::ACHIEVED),
        ("capture", run.capture.is_some(), colors::CAPTURE),
    ]
    .into_iter()
    .filter(|(_, present, _)| *present)
    .map(|(source, _, color)| (source, color))
    .collect();
    // jawOpen of every source in one plot: each source's entity with only its jawOpen line
    // visible, in the source's colour (the colours of both files) and named after the source.
    let mut jaw_view = TimeSeriesView::new(format!(
        "{}: generated vs achieved vs capture",
        jaw.arkit_name()
    ))
    .with_origin("/blendshapes")
    .with_contents(
        sources
            .iter()
            .map(|(source, _)| format!("/blendshapes/{source}")),
    );
    for (source, color) in &sources {
        jaw_view = jaw_view.with_override(
            format!("/blendshapes/{source}"),
            &SeriesLines::new()
                .with_colors(Channel::ALL.map(|_| *color))
                .with_names(Channel::ALL.map(|c| format!("{} {source}", c.arkit_name())))
                .with_visible_series(Channel::ALL.map(|c| c == jaw)),
        );
    }
    let mut right: Vec<ContainerLike> = vec![jaw_view.into()];
    let simulated = !run.actuators.series.is_empty();
    if simulated {
        right.push(
            TimeSeriesView::new("actuator utilisation |τ|/τmax(ω)")
                .with_origin("/actuators/utilisation")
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
    // A plot per source, every channel a line the legend toggles.
    for (source, _) in &sources {
        tabs.push(
            TimeSeriesView::new(format!("blendshapes {source}"))
                .with_origin(format!("/blendshapes/{source}"))
                .into(),
        );
    }
    if simulated {
        // Utilisation has its own view above.
        for (field, unit) in ACTUATOR_FIELDS.iter().zip(["rad", "rad", "N·m"]) {
            tabs.push(
                TimeSeriesView::new(format!("actuator {field} ({unit})"))
                    .with_origin(format!("/actuators/{field}"))
                    .into(),
            );
        }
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
