//! The Foxglove recording, `run.mcap`: JSON messages with `jsonschema` schemas.
//!
//! | topic               | schema                     | one message per                      |
//! |---------------------|----------------------------|--------------------------------------|
//! | `/lip/generated`    | `lipbench.Blendshapes`     | generated frame: 27 channels by name |
//! | `/lip/achieved`     | `lipbench.Blendshapes`     | achieved frame (simulated runs)      |
//! | `/lip/capture`      | `lipbench.Blendshapes`     | capture frame (with a capture)       |
//! | `/actuators/command`| `lipbench.ActuatorCommand` | actuator frame: names + commands     |
//! | `/actuators/state`  | `lipbench.ActuatorState`   | actuator frame: names + position, velocity, torque, limit, utilisation |
//! | `/audio/rms`        | `lipbench.AudioEnergy`     | RMS envelope sample                  |
//! | `/events`           | `foxglove.Log`             | syllable (INFO) or saturation episode (WARNING) |
//! | `/mouth`            | `foxglove.SceneUpdate`     | mouth frame: entity `mouth` with jaw (its outline placed by the line's pose), lips, cables, four-bar, anchors |
//! | `/mouth/skull`      | `foxglove.SceneUpdate`     | run: the static skull, at the first mouth frame |
//! | `/metrics`          | `lipbench.CaptureMetrics`  | run (with a capture), at its first frame |
//!
//! Log time = publish time = simulation time in nanoseconds; every message also carries it as
//! `timestamp: {sec, nsec}`. Messages are written in log-time order (ties: in the table's
//! order), in zstd-compressed chunks with message and chunk indexes and statistics, so Foxglove
//! seeks without scanning. The bytes depend on the input alone (single-threaded zstd, no clock),
//! so the same run gives the same file.
//!
//! Plot paths in Foxglove: `/lip/generated.jawOpen`, `/actuators/state.utilisation[0]`,
//! `/metrics.generated.mean.pcc`.
//!
//! Non-finite numbers are written as JSON `null` (JSON has no NaN); lipbench's schemas allow
//! it. Foxglove's do not, so a NaN coordinate in the mouth makes that primitive fail to draw,
//! which is the visible symptom one wants.

use std::borrow::Cow;
use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap};
use std::fs::File;
use std::io::{BufWriter, Read as _, Seek as _, SeekFrom, Write as _};
use std::path::Path;
use std::sync::atomic::{AtomicU32, Ordering};

use lipcore::blendshape::{Channel, Pose};
use lipcore::trajectory::Trajectory;
use serde::Serialize;
use serde::ser::SerializeMap as _;

use super::colors::{self, Rgba};
use super::{
    CaptureMetrics, MetricSet, MouthAnimation, MouthFrame, Point3, RecordError, RigidTransform,
    RunRecord, SKULL_FRAME_ID, nanos, schemas, sec_nsec,
};
use crate::io::FsError;

mod scene;

/// Line thicknesses in the Foxglove scene, metres (world units).
const SKULL_THICKNESS_M: f64 = 0.0008;
const JAW_THICKNESS_M: f64 = 0.0015;
const LIP_THICKNESS_M: f64 = 0.0025;
const CABLE_THICKNESS_M: f64 = 0.0006;
const LINKAGE_THICKNESS_M: f64 = 0.0015;
const ANCHOR_DIAMETER_M: f64 = 0.003;

/// Writes `run.mcap` for `run` at `path` (atomically), after [`super::validate`].
pub fn write(path: &Path, run: &RunRecord<'_>) -> Result<(), RecordError> {
    super::validate(run)?;
    write_unchecked(path, run)
}

/// [`write`] without validation, for callers that validated already.
pub(crate) fn write_unchecked(path: &Path, run: &RunRecord<'_>) -> Result<(), RecordError> {
    write_mcap(path, "", |w| write_messages(w, path, run))
}

/// The library string of both MCAP files.
pub(crate) fn library() -> String {
    format!("lipbench {}", env!("CARGO_PKG_VERSION"))
}

/// The MCAP writer both files use: chunked, zstd-compressed, indexed, straight into the
/// file's temporary (an hour's MCAP is hundreds of megabytes: it is never held in memory); the
/// summary is fixed up in the file before it replaces the output.
pub(crate) type McapWriter = mcap::Writer<BufWriter<File>>;

/// Creates an MCAP file atomically at `path` with `profile`, lets `fill` write its records and
/// finishes it (summary, footer), puts the summary in a canonical order and renames the file
/// into place.
pub(crate) fn write_mcap(
    path: &Path,
    profile: &str,
    fill: impl FnOnce(&mut McapWriter) -> Result<(), RecordError>,
) -> Result<(), RecordError> {
    let mcap_error = |source| RecordError::Mcap {
        path: path.to_path_buf(),
        source,
    };
    crate::io::replace(path, |tmp| {
        // Read as well as written: the summary is read back and fixed up in place.
        let file = File::options()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(tmp)
            .map_err(FsError::on(path, "create"))?;
        let mut writer = mcap::WriteOptions::new()
            .profile(profile)
            .library(library())
            .compression(Some(mcap::Compression::Zstd))
            // zstd level 1 (the library's default is 3): measured on a 30 s run, 30 % less time
            // and a 7 % smaller file, JSON of this shape being mostly long repeated keys.
            .compression_level(1)
            // In-thread compression: no worker threads to start for a few megabytes, and output
            // that does not depend on the machine's core count.
            .compression_threads(0)
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(mcap_error)?;
        fill(&mut writer)?;
        writer.finish().map_err(mcap_error)?;
        let mut file = writer
            .into_inner()
            .into_inner()
            .map_err(|e| FsError::on(path, "write")(e.into_error()))?;
        canonical_summary_in_file(&mut file, tmp)
    })
}

/// [`canonical_summary_at`] on the file being written: reads its summary section (from the
/// footer's `summary_start` to the end, a few kilobytes), puts it in order and writes it back
/// in place.
fn canonical_summary_in_file(file: &mut File, path: &Path) -> Result<(), RecordError> {
    let io = |action: &'static str| FsError::on(path, action);
    let len = file.seek(SeekFrom::End(0)).map_err(io("seek"))?;
    let tail_len = (FOOTER_LEN + MAGIC_LEN) as u64;
    let footer_at = len
        .checked_sub(tail_len)
        .ok_or_else(|| RecordError::Incomplete {
            path: path.to_path_buf(),
            problem: "file shorter than a footer".to_string(),
        })?;
    let mut footer = [0u8; FOOTER_LEN + MAGIC_LEN];
    file.seek(SeekFrom::Start(footer_at)).map_err(io("seek"))?;
    file.read_exact(&mut footer).map_err(io("read back"))?;
    let summary_start = footer
        .get(9..17)
        .and_then(|b| b.try_into().ok())
        .map_or(0, u64::from_le_bytes);
    // The section read: the summary through the end (everything before it is left alone).
    let from = if summary_start == 0 || summary_start > footer_at {
        footer_at
    } else {
        summary_start
    };
    let mut section = vec![0u8; usize::try_from(len - from).unwrap_or(0)];
    file.seek(SeekFrom::Start(from)).map_err(io("seek"))?;
    file.read_exact(&mut section).map_err(io("read back"))?;
    canonical_summary_at(&mut section, from).map_err(|problem| RecordError::Incomplete {
        path: path.to_path_buf(),
        problem,
    })?;
    file.seek(SeekFrom::Start(from)).map_err(io("seek"))?;
    file.write_all(&section).map_err(io("write"))?;
    file.flush().map_err(io("write"))?;
    Ok(())
}

/// MCAP record opcodes used below.
const OP_FOOTER: u8 = 0x02;
const OP_SCHEMA: u8 = 0x03;
const OP_CHANNEL: u8 = 0x04;
/// Footer record: opcode, length, `summary_start`, `summary_offset_start`, `summary_crc`.
const FOOTER_LEN: usize = 1 + 8 + 8 + 8 + 4;
const MAGIC_LEN: usize = 8;

/// Sorts the summary section's Schema and Channel records by id and updates the summary CRC.
///
/// The `mcap` crate (0.25) collects them in a `HashMap` before writing, so their order, and the
/// file's bytes, change from run to run. Each group is permuted within its own byte range, so
/// every offset (summary offsets, footer) stays valid; only the CRC over the summary changes.
/// `bytes` is the end of the file, from offset `base` (at or before the summary section)
/// through the closing magic.
fn canonical_summary_at(bytes: &mut [u8], base: u64) -> Result<(), String> {
    let u64_at = |b: &[u8], at: usize| -> Option<u64> {
        Some(u64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?))
    };
    let footer_at = bytes
        .len()
        .checked_sub(FOOTER_LEN + MAGIC_LEN)
        .ok_or("file shorter than a footer")?;
    if bytes.get(footer_at) != Some(&OP_FOOTER) {
        return Err("no footer record before the closing magic".to_string());
    }
    let field = |i: usize| u64_at(bytes, footer_at + 9 + 8 * i).ok_or("footer cut short");
    let relative = |offset: u64| -> Result<usize, String> {
        let at = offset
            .checked_sub(base)
            .ok_or("summary section before the part read")?;
        usize::try_from(at).map_err(|e| e.to_string())
    };
    let (summary_start, summary_offset_start) = (field(0)?, field(1)?);
    if summary_start == 0 {
        return Ok(()); // No summary section: nothing to order.
    }
    let summary_start = relative(summary_start)?;
    let summary_offset_start = if summary_offset_start == 0 {
        0
    } else {
        relative(summary_offset_start)?
    };
    let summary_end = if summary_offset_start == 0 {
        footer_at
    } else {
        summary_offset_start
    };
    let summary = bytes
        .get(summary_start..summary_end)
        .ok_or("summary section outside the file")?;

    // Split the summary into records: (opcode, id for schemas and channels, bytes).
    let mut records: Vec<(u8, u16, &[u8])> = Vec::new();
    let mut rest = summary;
    while let Some((&opcode, after)) = rest.split_first() {
        let len = u64_at(after, 0)
            .and_then(|len| usize::try_from(len).ok())
            .ok_or("record length cut short")?;
        let Some((record, tail)) = 9usize
            .checked_add(len)
            .and_then(|total| rest.split_at_checked(total))
        else {
            return Err("record runs past the summary".to_string());
        };
        let id = match record.get(9..11) {
            Some(&[lo, hi]) => u16::from_le_bytes([lo, hi]),
            _ => 0,
        };
        records.push((opcode, id, record));
        rest = tail;
    }
    let mut reordered = Vec::with_capacity(summary.len());
    for run in records.chunk_by(|a, b| a.0 == b.0) {
        let mut run = run.to_vec();
        if run
            .first()
            .is_some_and(|(op, _, _)| *op == OP_SCHEMA || *op == OP_CHANNEL)
        {
            run.sort_by_key(|(_, id, _)| *id);
        }
        for (_, _, record) in run {
            reordered.extend_from_slice(record);
        }
    }
    bytes
        .get_mut(summary_start..summary_end)
        .ok_or("summary section outside the file")?
        .copy_from_slice(&reordered);

    // The CRC covers the summary start through the footer's `summary_offset_start`; zero means
    // the writer did not compute one.
    let crc_at = footer_at + 1 + 8 + 8 + 8;
    let covered = bytes.get(summary_start..crc_at).ok_or("footer cut short")?;
    let crc = crc32fast::hash(covered);
    let old_crc = bytes
        .get_mut(crc_at..crc_at + 4)
        .ok_or("footer cut short")?;
    if old_crc != [0, 0, 0, 0] {
        old_crc.copy_from_slice(&crc.to_le_bytes());
    }
    Ok(())
}

/// One channel of an MCAP file being written: its id and next sequence number (an atomic, so
/// the messages scheduled for a topic can share it while the file is written, also from the
/// thread that encodes them; only the writing thread counts it up).
pub(crate) struct Topic {
    pub(crate) name: &'static str,
    id: u16,
    sequence: AtomicU32,
}

impl Topic {
    /// Adds a schema and a channel for `name`.
    pub(crate) fn add(
        w: &mut McapWriter,
        path: &Path,
        name: &'static str,
        schema: (&str, &str, &[u8]),
        message_encoding: &str,
        metadata: &BTreeMap<String, String>,
    ) -> Result<Topic, RecordError> {
        let mcap_error = |source| RecordError::Mcap {
            path: path.to_path_buf(),
            source,
        };
        let (schema_name, schema_encoding, schema_data) = schema;
        let schema_id = w
            .add_schema(schema_name, schema_encoding, schema_data)
            .map_err(mcap_error)?;
        let id = w
            .add_channel(schema_id, name, message_encoding, metadata)
            .map_err(mcap_error)?;
        Ok(Topic {
            name,
            id,
            sequence: AtomicU32::new(0),
        })
    }

    /// Adds a JSON channel for `name` with its `jsonschema` schema (name, JSON bytes) and no
    /// channel metadata: every topic of `run.mcap`.
    fn json(
        w: &mut McapWriter,
        path: &Path,
        name: &'static str,
        (schema_name, schema): (&str, &[u8]),
    ) -> Result<Topic, RecordError> {
        Topic::add(
            w,
            path,
            name,
            (schema_name, "jsonschema", schema),
            "json",
            &BTreeMap::new(),
        )
    }

    /// Writes one message at `time_s` (log time = publish time).
    pub(crate) fn write(
        &self,
        w: &mut McapWriter,
        path: &Path,
        time_s: f64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let time_ns = nanos(time_s);
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: self.id,
                sequence: self.sequence.load(Ordering::Relaxed),
                log_time: time_ns,
                publish_time: time_ns,
            },
            data,
        )
        .map_err(|source| RecordError::Mcap {
            path: path.to_path_buf(),
            source,
        })?;
        self.sequence.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }
}

/// What one message of `run.mcap` carries, borrowed from the record.
#[derive(Clone)]
enum Payload<'r> {
    /// One frame of a lip trajectory.
    Lip { frame: usize, pose: &'r Pose },
    /// Every actuator's command at one frame.
    Command { frame: usize },
    /// Every actuator's state at one frame.
    State { frame: usize },
    /// The audio's RMS at one frame.
    Energy { rms: f64 },
    /// A syllable or a saturation episode.
    Event(&'r super::Event),
    /// The mouth at one instant.
    Mouth(&'r MouthAnimation<'r>, Cow<'r, MouthFrame>),
    /// The skull, once.
    Skull(&'r MouthAnimation<'r>),
    /// The capture metrics, once.
    Metrics(&'r CaptureMetrics),
}

/// A message scheduled for writing: its topic, its time, its place among messages of the same
/// time, and its payload.
struct Message<'r, 't> {
    topic: &'t Topic,
    time_s: f64,
    /// The file's order.
    order: Order,
    /// The message's index on its topic (for errors).
    index: usize,
    payload: Payload<'r>,
}

/// Every topic of `run.mcap`; `None` where the record has nothing for it.
struct Topics {
    lips: Vec<(Topic, &'static str)>,
    actuators: Option<(Topic, Topic)>,
    energy: Option<Topic>,
    events: Option<Topic>,
    mouth: Option<Topic>,
    skull: Option<Topic>,
    metrics: Option<Topic>,
}

fn json_schema(value: &serde_json::Value) -> Vec<u8> {
    // A `Value` always serialises.
    serde_json::to_vec_pretty(value).unwrap_or_default()
}

/// The lip trajectories of `run` with their topic names, in a fixed order.
fn lip_sources<'r>(run: &RunRecord<'r>) -> Vec<(&'static str, &'r Trajectory)> {
    [
        Some(("/lip/generated", run.generated)),
        run.achieved.map(|t| ("/lip/achieved", t)),
        run.capture.map(|t| ("/lip/capture", t)),
    ]
    .into_iter()
    .flatten()
    .collect()
}

/// Encoded messages of at most about this many bytes go to the writing thread at once.
const ENCODED_BATCH_BYTES: usize = 256 * 1024;

/// Encoded messages on their way to the writer: their topic, time and bytes in `bytes`.
#[derive(Default)]
struct Encoded<'t> {
    bytes: Vec<u8>,
    messages: Vec<(&'t Topic, f64, std::ops::Range<usize>)>,
}

/// Writes every message of `run` in the file's order. A second thread encodes them (JSON) while
/// this one writes them (compression, indexes); the messages reach the file in the same order,
/// so its bytes do not depend on the threads. The first error in the file's order is returned:
/// a write error stops the encoder, an encoding error ends the messages written before it.
fn write_messages(w: &mut McapWriter, path: &Path, run: &RunRecord<'_>) -> Result<(), RecordError> {
    write_run_metadata(w, path, run)?;
    let events = super::events(run);
    let topics = Topics::open(w, path, run, !events.is_empty())?;
    let names: Vec<&str> = run
        .actuators
        .series
        .iter()
        .map(|a| a.name.as_str())
        .collect();
    let (topics, events, names) = (&topics, &events, &names);
    std::thread::scope(|scope| {
        // Two batches in flight at most: the encoder runs ahead of the writer by that much.
        let (to_writer, batches) = std::sync::mpsc::sync_channel::<Encoded<'_>>(2);
        let encoder = scope.spawn(move || -> Result<(), RecordError> {
            let mut batch = Encoded::default();
            for message in schedule(run, topics, events) {
                let start = batch.bytes.len();
                encode_message(run, names, &message, &mut batch.bytes).map_err(|e| {
                    RecordError::Encode {
                        path: path.to_path_buf(),
                        topic: message.topic.name.to_string(),
                        index: message.index,
                        message: e.to_string(),
                    }
                })?;
                let end = batch.bytes.len();
                batch
                    .messages
                    .push((message.topic, message.time_s, start..end));
                if end >= ENCODED_BATCH_BYTES && to_writer.send(std::mem::take(&mut batch)).is_err()
                {
                    // The writer stopped on an error, which it reports.
                    return Ok(());
                }
            }
            if !batch.messages.is_empty() {
                let _ = to_writer.send(batch);
            }
            Ok(())
        });
        let written = batches.into_iter().try_for_each(|batch| {
            batch
                .messages
                .iter()
                .try_for_each(|(topic, time_s, range)| {
                    let data = batch.bytes.get(range.clone()).unwrap_or_default();
                    topic.write(w, path, *time_s, data)
                })
        });
        let encoded = super::joined(encoder, path);
        written.and(encoded)
    })
}

/// The file's metadata record: the run's name, lipbench's version, the skull frame.
fn write_run_metadata(
    w: &mut McapWriter,
    path: &Path,
    run: &RunRecord<'_>,
) -> Result<(), RecordError> {
    w.write_metadata(&mcap::records::Metadata {
        name: "lipbench".to_string(),
        metadata: BTreeMap::from([
            ("run".to_string(), run.name.to_string()),
            ("version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
            (
                "skull_frame".to_string(),
                format!("{SKULL_FRAME_ID}: x forward, y left, z up (ROS REP 103), metres"),
            ),
        ]),
    })
    .map_err(|source| RecordError::Mcap {
        path: path.to_path_buf(),
        source,
    })
}

impl Topics {
    /// Adds the schema and channel of every topic `run` has data for, in a fixed order (so
    /// channel ids are deterministic too).
    fn open(
        w: &mut McapWriter,
        path: &Path,
        run: &RunRecord<'_>,
        has_events: bool,
    ) -> Result<Topics, RecordError> {
        let channel_names: Vec<&str> = Channel::ALL.iter().map(|c| c.arkit_name()).collect();
        let blendshape_schema = json_schema(&schemas::blendshapes(&channel_names));
        let blendshapes = ("lipbench.Blendshapes", &blendshape_schema[..]);
        let mut lips = Vec::new();
        for (name, _) in lip_sources(run) {
            lips.push((Topic::json(w, path, name, blendshapes)?, name));
        }
        let actuators = if run.actuators.series.is_empty() {
            None
        } else {
            let command = json_schema(&schemas::actuator_command());
            let state = json_schema(&schemas::actuator_state());
            Some((
                Topic::json(
                    w,
                    path,
                    "/actuators/command",
                    ("lipbench.ActuatorCommand", &command),
                )?,
                Topic::json(
                    w,
                    path,
                    "/actuators/state",
                    ("lipbench.ActuatorState", &state),
                )?,
            ))
        };
        let energy = run
            .energy
            .map(|_| {
                let schema = json_schema(&schemas::audio_energy());
                Topic::json(w, path, "/audio/rms", ("lipbench.AudioEnergy", &schema))
            })
            .transpose()?;
        let events = has_events
            .then(|| {
                let schema = json_schema(&schemas::foxglove_log());
                Topic::json(w, path, "/events", ("foxglove.Log", &schema))
            })
            .transpose()?;
        let mouth = run.mouth.filter(|m| m.frame_count() > 0);
        let scene_schema = mouth.map(|_| json_schema(&schemas::foxglove_scene_update()));
        let scene = scene_schema.as_deref().map(|s| ("foxglove.SceneUpdate", s));
        let mouth_topic = scene
            .map(|scene| Topic::json(w, path, "/mouth", scene))
            .transpose()?;
        let skull = scene
            .filter(|_| mouth.is_some_and(|m| !m.skull_outline_m.is_empty()))
            .map(|scene| Topic::json(w, path, "/mouth/skull", scene))
            .transpose()?;
        let metrics = run
            .metrics
            .map(|m| {
                let names: Vec<String> = m
                    .generated
                    .channels
                    .iter()
                    .map(|(n, _)| n.clone())
                    .collect();
                let schema = json_schema(&schemas::capture_metrics(&names));
                Topic::json(w, path, "/metrics", ("lipbench.CaptureMetrics", &schema))
            })
            .transpose()?;
        Ok(Topics {
            lips,
            actuators,
            energy,
            events,
            mouth: mouth_topic,
            skull,
            metrics,
        })
    }
}

/// `(time in ns, kind, source, index)`: the file's order. At equal times kinds follow the
/// module's table (lips by source, commands, states, energy, events, mouth, skull, metrics),
/// then sources (the lip trajectories), then indices.
type Order = (u64, u8, usize, usize);

/// One source of messages (a topic's messages of one kind and source), in time order.
type Stream<'r, 't> = Box<dyn Iterator<Item = Message<'r, 't>> + 'r>;

/// Every message of the file with its topic and payload, in the file's order: the messages of
/// each source, merged by [`Message::order`] as they are encoded (the order a sort of all of
/// them would give, without holding them all: an hour's run has about 1.5 million).
fn schedule<'r, 't: 'r>(
    run: &RunRecord<'r>,
    topics: &'t Topics,
    events: &'r [super::Event],
) -> Merge<'r, 't> {
    let message =
        |topic: &'t Topic, time_s: f64, kind: u8, source: usize, index: usize, payload| Message {
            topic,
            time_s,
            order: (nanos(time_s), kind, source, index),
            index,
            payload,
        };
    let mut streams: Vec<Stream<'r, 't>> = Vec::new();
    for (source, ((topic, _), (_, t))) in topics.lips.iter().zip(lip_sources(run)).enumerate() {
        streams.push(Box::new(t.frames.iter().enumerate().map(
            move |(frame, pose)| {
                let payload = Payload::Lip { frame, pose };
                message(topic, t.time_s(frame), 0, source, frame, payload)
            },
        )));
    }
    if let Some((command, state)) = &topics.actuators {
        let times = run.actuators.times_s.iter().enumerate();
        streams.push(Box::new(times.clone().map(move |(frame, &time_s)| {
            message(command, time_s, 1, 0, frame, Payload::Command { frame })
        })));
        streams.push(Box::new(times.map(move |(frame, &time_s)| {
            message(state, time_s, 2, 0, frame, Payload::State { frame })
        })));
    }
    if let (Some(topic), Some(energy)) = (&topics.energy, run.energy) {
        let samples = energy.times_s.iter().zip(energy.values).enumerate();
        streams.push(Box::new(samples.map(move |(i, (&time_s, &rms))| {
            message(topic, time_s, 3, 0, i, Payload::Energy { rms })
        })));
    }
    if let Some(topic) = &topics.events {
        // `super::events` sorts them by time.
        streams.push(Box::new(events.iter().enumerate().map(
            move |(i, event)| message(topic, event.time_s, 4, 0, i, Payload::Event(event)),
        )));
    }
    if let Some(m) = run.mouth.filter(|m| m.frame_count() > 0) {
        if let Some(topic) = &topics.mouth {
            // Made (or borrowed) one at a time, as the merge reaches them.
            streams.push(Box::new(m.each_frame().enumerate().map(
                move |(i, frame)| message(topic, frame.time_s, 5, 0, i, Payload::Mouth(m, frame)),
            )));
        }
        if let (Some(topic), Some(first)) = (&topics.skull, m.frame(0)) {
            let skull = message(topic, first.time_s, 6, 0, 0, Payload::Skull(m));
            streams.push(Box::new(std::iter::once(skull)));
        }
    }
    if let (Some(topic), Some(metrics)) = (&topics.metrics, run.metrics) {
        let start_s = run.generated.start_s;
        let metrics = message(topic, start_s, 7, 0, 0, Payload::Metrics(metrics));
        streams.push(Box::new(std::iter::once(metrics)));
    }
    Merge::new(streams)
}

/// The k-way merge of [`schedule`]'s streams by [`Message::order`]. Each stream's messages
/// are in time order by construction (frame grids, events sorted by time); an out-of-order
/// message would still be written, only out of place.
struct Merge<'r, 't> {
    streams: Vec<Stream<'r, 't>>,
    /// The next message of each stream not yet taken, by stream.
    heads: Vec<Option<Message<'r, 't>>>,
    /// `(order, stream)` of every head, smallest first.
    queue: BinaryHeap<Reverse<(Order, usize)>>,
}

impl<'r, 't> Merge<'r, 't> {
    fn new(mut streams: Vec<Stream<'r, 't>>) -> Self {
        let heads: Vec<Option<Message<'r, 't>>> = streams.iter_mut().map(Iterator::next).collect();
        let queue = heads
            .iter()
            .enumerate()
            .filter_map(|(i, h)| h.as_ref().map(|m| Reverse((m.order, i))))
            .collect();
        Merge {
            streams,
            heads,
            queue,
        }
    }
}

impl<'r, 't> Iterator for Merge<'r, 't> {
    type Item = Message<'r, 't>;

    fn next(&mut self) -> Option<Message<'r, 't>> {
        let Reverse((_, i)) = self.queue.pop()?;
        let next = self.streams.get_mut(i).and_then(Iterator::next);
        if let Some(m) = &next {
            self.queue.push(Reverse((m.order, i)));
        }
        let head = self.heads.get_mut(i)?;
        let taken = std::mem::replace(head, next);
        debug_assert!(
            taken
                .as_ref()
                .zip(head.as_ref())
                .is_none_or(|(a, b)| a.order < b.order),
            "a stream out of time order"
        );
        taken
    }
}

/// Encodes `message` as JSON into `buf`.
fn encode_message(
    run: &RunRecord<'_>,
    names: &[&str],
    message: &Message<'_, '_>,
    buf: &mut Vec<u8>,
) -> serde_json::Result<()> {
    let timestamp = Stamp::at(message.time_s);
    let track = run.actuators;
    // Validation checked every series against the time base: a missing value is a bug, drawn
    // as NaN (null) rather than hidden as a number.
    let at = |frame: usize, values: fn(&super::ActuatorSeries) -> &Vec<f64>| -> Vec<f64> {
        track
            .series
            .iter()
            .map(|a| {
                let value = values(a).get(frame).copied();
                debug_assert!(value.is_some(), "{}: no value at frame {frame}", a.name);
                value.unwrap_or(f64::NAN)
            })
            .collect()
    };
    match &message.payload {
        &Payload::Lip { frame, pose } => serde_json::to_writer(
            buf,
            &BlendshapeMsg {
                timestamp,
                frame,
                pose,
            },
        ),
        &Payload::Command { frame } => serde_json::to_writer(
            buf,
            &CommandMsg {
                timestamp,
                name: names,
                command_rad: at(frame, |a| &a.command_rad),
            },
        ),
        &Payload::State { frame } => serde_json::to_writer(
            buf,
            &StateMsg {
                timestamp,
                name: names,
                position_rad: at(frame, |a| &a.position_rad),
                velocity_rad_s: at(frame, |a| &a.velocity_rad_s),
                torque_nm: at(frame, |a| &a.torque_nm),
                torque_limit_nm: at(frame, |a| &a.torque_limit_nm),
                utilisation: at(frame, |a| &a.utilisation),
            },
        ),
        &Payload::Energy { rms } => serde_json::to_writer(
            buf,
            &EnergyMsg {
                timestamp,
                rms,
                rms_dbfs: super::rrd::dbfs(rms),
            },
        ),
        &Payload::Event(event) => serde_json::to_writer(
            buf,
            &LogMsg {
                timestamp,
                level: if event.warning { LOG_WARNING } else { LOG_INFO },
                message: &event.text,
                name: run.name,
                file: "",
                line: 0,
            },
        ),
        Payload::Mouth(m, frame) => {
            scene::encode(m, frame, buf);
            Ok(())
        }
        &Payload::Skull(m) => {
            let mut skull = Entity::new(timestamp, "skull");
            skull.lines.push(Line::strip(
                &m.skull_outline_m,
                SKULL_THICKNESS_M,
                colors::SKULL,
            ));
            let msg = SceneUpdate {
                deletions: [],
                entities: vec![skull],
            };
            serde_json::to_writer(buf, &msg)
        }
        &Payload::Metrics(m) => serde_json::to_writer(
            buf,
            &MetricsMsg {
                timestamp,
                capture_source: &m.capture_source,
                generated: SetMsg(&m.generated),
                achieved: m.achieved.as_ref().map(SetMsg),
            },
        ),
    }
}

/// Foxglove's `time`.
#[derive(Debug, Clone, Copy, Serialize)]
struct Stamp {
    sec: u32,
    nsec: u32,
}

impl Stamp {
    fn at(time_s: f64) -> Stamp {
        let (sec, nsec) = sec_nsec(time_s);
        Stamp { sec, nsec }
    }
}

/// `lipbench.Blendshapes`: the timestamp, the frame index, then the channels by ARKit name.
struct BlendshapeMsg<'a> {
    timestamp: Stamp,
    frame: usize,
    pose: &'a Pose,
}

impl Serialize for BlendshapeMsg<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(2 + Channel::ALL.len()))?;
        map.serialize_entry("timestamp", &self.timestamp)?;
        map.serialize_entry("frame", &self.frame)?;
        for channel in Channel::ALL {
            map.serialize_entry(channel.arkit_name(), &self.pose.get(channel))?;
        }
        map.end()
    }
}

#[derive(Serialize)]
struct CommandMsg<'a> {
    timestamp: Stamp,
    name: &'a [&'a str],
    command_rad: Vec<f64>,
}

#[derive(Serialize)]
struct StateMsg<'a> {
    timestamp: Stamp,
    name: &'a [&'a str],
    position_rad: Vec<f64>,
    velocity_rad_s: Vec<f64>,
    torque_nm: Vec<f64>,
    torque_limit_nm: Vec<f64>,
    utilisation: Vec<f64>,
}

#[derive(Serialize)]
struct EnergyMsg {
    timestamp: Stamp,
    rms: f64,
    rms_dbfs: f64,
}

/// `foxglove.LogLevel` values.
const LOG_INFO: u8 = 2;
const LOG_WARNING: u8 = 3;

#[derive(Serialize)]
struct LogMsg<'a> {
    timestamp: Stamp,
    level: u8,
    message: &'a str,
    name: &'a str,
    file: &'a str,
    line: u32,
}

#[derive(Serialize)]
struct MetricsMsg<'a> {
    timestamp: Stamp,
    capture_source: &'a str,
    generated: SetMsg<'a>,
    achieved: Option<SetMsg<'a>>,
}

struct SetMsg<'a>(&'a MetricSet);

#[derive(Serialize)]
struct ScoresMsg {
    pcc: f64,
    rmse: f64,
    maj: f64,
}

impl From<super::Scores> for ScoresMsg {
    fn from(s: super::Scores) -> Self {
        ScoresMsg {
            pcc: s.pcc,
            rmse: s.rmse,
            maj: s.maj,
        }
    }
}

impl Serialize for SetMsg<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        struct Channels<'a>(&'a [(String, super::Scores)]);
        impl Serialize for Channels<'_> {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                let mut map = s.serialize_map(Some(self.0.len()))?;
                for (name, scores) in self.0 {
                    map.serialize_entry(name, &ScoresMsg::from(*scores))?;
                }
                map.end()
            }
        }
        let mut map = s.serialize_map(Some(2))?;
        map.serialize_entry("mean", &ScoresMsg::from(self.0.mean))?;
        map.serialize_entry("channels", &Channels(&self.0.channels))?;
        map.end()
    }
}

// --- foxglove.SceneUpdate -----------------------------------------------------------------

/// Scene coordinates are rounded to 10 µm ([`SCENE_STEPS_PER_M`]): a fiftieth of the thinnest
/// line drawn, invisible in the viewer, and a decimal that short prints in about half the
/// characters of a full `f32`, which nearly halves the cost of the largest topic. (The data
/// topics keep every digit.)
const SCENE_STEPS_PER_M: f64 = 1e5;

/// A point of the scene: the nearest 10 µm, as the `f64` closest to that decimal (so JSON
/// prints `-0.0608`, not `-0.060799997`).
#[derive(Serialize, Clone, Copy)]
struct Vec3 {
    x: f64,
    y: f64,
    z: f64,
}

fn scene_coordinate(v: f32) -> f64 {
    (f64::from(v) * SCENE_STEPS_PER_M).round() / SCENE_STEPS_PER_M
}

impl From<Point3> for Vec3 {
    fn from([x, y, z]: Point3) -> Self {
        Vec3 {
            x: scene_coordinate(x),
            y: scene_coordinate(y),
            z: scene_coordinate(z),
        }
    }
}

#[derive(Serialize, Clone, Copy)]
struct Quaternion {
    x: f32,
    y: f32,
    z: f32,
    w: f32,
}

#[derive(Serialize, Clone, Copy)]
struct FoxPose {
    position: Vec3,
    orientation: Quaternion,
}

impl FoxPose {
    const IDENTITY: FoxPose = FoxPose {
        position: Vec3 {
            x: 0.0,
            y: 0.0,
            z: 0.0,
        },
        orientation: Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        },
    };

    fn at(p: Point3) -> FoxPose {
        FoxPose {
            position: p.into(),
            ..FoxPose::IDENTITY
        }
    }

    fn of(t: RigidTransform) -> FoxPose {
        let [x, y, z, w] = t.rotation_xyzw;
        FoxPose {
            position: t.translation_m.into(),
            orientation: Quaternion { x, y, z, w },
        }
    }
}

/// A colour in 0…1, rounded to 3 decimals: 8-bit channels are 1/255 ≈ 0.004 apart, so every
/// colour stays distinct and prints in 5 characters.
#[derive(Serialize, Clone, Copy)]
struct Color {
    r: f64,
    g: f64,
    b: f64,
    a: f64,
}

impl From<Rgba> for Color {
    fn from(c: Rgba) -> Self {
        let [r, g, b, a] = colors::unit(c).map(|v| (f64::from(v) * 1e3).round() / 1e3);
        Color { r, g, b, a }
    }
}

/// `foxglove.LineType`.
const LINE_STRIP: u8 = 0;
const LINE_LIST: u8 = 2;

#[derive(Serialize)]
struct Line {
    #[serde(rename = "type")]
    kind: u8,
    pose: FoxPose,
    thickness: f64,
    scale_invariant: bool,
    points: Vec<Vec3>,
    color: Color,
    colors: Vec<Color>,
    indices: [u32; 0],
}

impl Line {
    fn strip(points: &[Point3], thickness: f64, color: Rgba) -> Line {
        Line {
            kind: LINE_STRIP,
            pose: FoxPose::IDENTITY,
            thickness,
            scale_invariant: false,
            points: points.iter().copied().map(Vec3::from).collect(),
            color: color.into(),
            colors: Vec::new(),
            indices: [],
        }
    }
}

#[derive(Serialize)]
struct Sphere {
    pose: FoxPose,
    size: Vec3,
    color: Color,
}

/// A `foxglove.SceneEntity` with lines and spheres (the other primitive lists stay empty).
#[derive(Serialize)]
struct Entity<'a> {
    timestamp: Stamp,
    frame_id: &'a str,
    id: &'a str,
    lifetime: Stamp,
    frame_locked: bool,
    metadata: [(); 0],
    arrows: [(); 0],
    cubes: [(); 0],
    spheres: Vec<Sphere>,
    cylinders: [(); 0],
    lines: Vec<Line>,
    triangles: [(); 0],
    texts: [(); 0],
    models: [(); 0],
}

impl<'a> Entity<'a> {
    fn new(timestamp: Stamp, id: &'a str) -> Entity<'a> {
        Entity {
            timestamp,
            frame_id: SKULL_FRAME_ID,
            id,
            // Zero: shown until the next frame replaces it.
            lifetime: Stamp { sec: 0, nsec: 0 },
            frame_locked: true,
            metadata: [],
            arrows: [],
            cubes: [],
            spheres: Vec::new(),
            cylinders: [],
            lines: Vec::new(),
            triangles: [],
            texts: [],
            models: [],
        }
    }
}

#[derive(Serialize)]
struct SceneUpdate<'a> {
    deletions: [(); 0],
    entities: Vec<Entity<'a>>,
}

/// One frame of the moving mouth as a scene (`scene::encode` writes its JSON directly; this is
/// its reference): lines for the jaw, the upper and lower lips, the
/// cables (a LINE_LIST coloured per cable by tension) and the four-bar linkage (when the frame
/// has one), and a sphere per anchor. The static skull is on its own topic, once: after a seek
/// Foxglove replays the latest message of every topic, so it stays visible.
#[cfg(test)]
fn scene_update<'a>(mouth: &'a MouthAnimation<'_>, frame: &'a MouthFrame) -> SceneUpdate<'a> {
    // One entity for the whole moving mouth: the primitives share frame and time, and each
    // entity costs ~300 bytes of fixed fields per frame.
    let mut entity = Entity::new(Stamp::at(frame.time_s), "mouth");
    // The jaw's outline in the jaw frame, placed by the line's pose (a primitive's pose is
    // relative to the entity's frame, the skull).
    entity.lines.push(Line {
        pose: FoxPose::of(frame.world_from_jaw),
        ..Line::strip(&mouth.jaw_outline_m, JAW_THICKNESS_M, colors::JAW)
    });
    entity.lines.push(Line::strip(
        &mouth.upper_lip(frame),
        LIP_THICKNESS_M,
        colors::LIPS,
    ));
    entity.lines.push(Line::strip(
        &mouth.lower_lip(frame),
        LIP_THICKNESS_M,
        colors::LIPS,
    ));

    let mut points = Vec::with_capacity(2 * frame.cables.len());
    let mut cable_colors = Vec::with_capacity(2 * frame.cables.len());
    for (c, info) in frame.cables.iter().zip(&mouth.cables) {
        let color: Color = colors::cable(c.tension_n, info.max_tension_n, c.slack).into();
        points.push(c.routing_m.into());
        points.push(mouth.cable_anchor(frame, info).into());
        cable_colors.push(color);
        cable_colors.push(color);
    }
    entity.lines.push(Line {
        kind: LINE_LIST,
        pose: FoxPose::IDENTITY,
        thickness: CABLE_THICKNESS_M,
        scale_invariant: false,
        points,
        color: colors::CABLE_SLACK.into(),
        colors: cable_colors,
        indices: [],
    });
    if let Some(l) = frame.four_bar {
        entity.lines.push(Line::strip(
            &[l.horn_pivot_m, l.horn_tip_m, l.rod_jaw_end_m, l.jaw_hinge_m],
            LINKAGE_THICKNESS_M,
            colors::LINKAGE,
        ));
    }

    let d = ANCHOR_DIAMETER_M;
    entity.spheres = frame
        .anchors_m
        .iter()
        .map(|&p| Sphere {
            pose: FoxPose::at(p),
            size: Vec3 { x: d, y: d, z: d },
            color: colors::ANCHOR.into(),
        })
        .collect();
    SceneUpdate {
        deletions: [],
        entities: vec![entity],
    }
}
