//! Live Link Face CSV: the format of Apple-ARKit face captures made with Epic's Live Link Face
//! app, of the paper's published viseme library, and of lipbench's own blendshape outputs.
//!
//! A file starts with a header `Timecode,BlendshapeCount,<value columns…>`. The value columns are
//! the 52 ARKit blendshapes, optionally followed by 9 head and eye rotations (61 in all). Columns
//! are found by header name, never by position; unknown columns are ignored; only the 27 lip
//! channels are kept. Timecodes are `HH:MM:SS:FF` with an optional fractional frame `.fff`.
//!
//! # Real exports
//! What the iPhone app and the tools around it actually write, all read alike:
//! - the count column spelled `BlendShapeCount` or `BlendshapeCount` (or absent);
//! - 61 value columns, or the 52 ARKit blendshapes alone (no head and eye rotations);
//! - 60 Hz recordings, and 30 Hz ones on a 60 FPS timecode (the frame field steps by 2): times
//!   come from the timecodes, never from row numbers;
//! - timecodes that cross midnight (`23:59:59:59` then `00:00:00:00`): a timecode more than 12
//!   hours before the previous one starts the next day;
//! - **tracking gaps**: rows such as `16:48:52:29.134,0` (count 0, no values: the face was lost)
//!   or rows whose count is 0 whatever follows. They are not errors. Each run of them is a
//!   [`Gap`] from the last tracked row before it to the first tracked row after it, reported in
//!   one warning that names the spans and how they are bridged by [`Capture::resample`]:
//!   linearly up to [`ParseOptions::max_bridge_s`], held at the last tracked pose beyond, and
//!   marked in [`Capture::gap_mask`] so that consumers that can skip frames (the viseme builder)
//!   skip them. Gap rows before the first or after the last tracked row are dropped (the
//!   capture keeps its first row's timecode as time 0, so the timeline stays the file's).
//!
//! # Value policy
//! Lip values must be finite. Values slightly outside `[0, 1]` (by at most
//! [`ParseOptions::clamp_tolerance`], the overshoot ARKit's solver produces) are clamped and
//! reported as one warning per column; values further out are rejected, since they mean a wrong
//! column or unit rather than noise.

use std::fmt::Write as _;

use crate::blendshape::{CHANNEL_COUNT, Channel, LIVE_LINK_COLUMNS, Pose};
use crate::trajectory::Trajectory;

/// The longest capture [`parse`] accepts, in seconds from the first row's timecode to the last
/// tracked row's: two hours, as much speech as the application takes at a time. A take is
/// minutes long; the bound stops a short file whose
/// timecodes jump (hours apart, or past midnight again and again: each jump back of more than 12
/// hours starts a new day) from making [`Capture::resample`] and [`Capture::gap_mask`] allocate
/// gigabytes (found while writing the `livelink_csv` fuzz target, which confirmed it: 3.6 GB
/// from an 81-row file). Two hours at 60 Hz are 432,000 poses (93 MB).
pub const MAX_CAPTURE_S: f64 = 7200.0;

/// How a Live Link Face CSV is read.
#[derive(Debug, Clone, PartialEq)]
pub struct ParseOptions {
    /// Frame rate of the `FF` field of the timecodes, in Hz (Live Link Face records at 60).
    pub timecode_fps: f64,
    /// Values within this distance outside `[0, 1]` are clamped (with a warning); further out they
    /// are an error.
    pub clamp_tolerance: f64,
    /// Tracking gaps up to this long (seconds, between the tracked rows around them) are
    /// bridged linearly; longer ones hold the last tracked pose and are marked as gaps.
    /// Default 0.25 s: a blink or a turned head, shorter than a syllable.
    pub max_bridge_s: f64,
}

impl Default for ParseOptions {
    fn default() -> Self {
        ParseOptions {
            timecode_fps: 60.0,
            clamp_tolerance: 0.05,
            max_bridge_s: 0.25,
        }
    }
}

/// A run of rows where tracking was lost (count 0), between two tracked rows.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Gap {
    /// Time of the last tracked row before the gap (capture seconds).
    pub start_s: f64,
    /// Time of the first tracked row after the gap.
    pub end_s: f64,
    /// Number of lost rows.
    pub rows: usize,
    /// File line of the first lost row.
    pub first_line: usize,
    /// The timecodes of the first and last lost rows, as written.
    pub timecodes: (String, String),
    /// True when the gap is longer than [`ParseOptions::max_bridge_s`] (held, not bridged).
    pub held: bool,
}

impl Gap {
    /// Length of the gap in seconds.
    pub fn duration_s(&self) -> f64 {
        self.end_s - self.start_s
    }
}

/// What went wrong reading a Live Link Face CSV. Rows are 1-based file lines (the header is
/// line 1); columns are header names.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[allow(missing_docs)] // fields are named for what they hold
pub enum LiveLinkError {
    #[error("{source_name}: the file is empty (no header line)")]
    Empty { source_name: String },
    #[error("{source_name}: line 1: the header has no `{column}` column")]
    MissingColumn { source_name: String, column: String },
    #[error("{source_name}: line 1: column `{column}` appears twice")]
    DuplicateColumn { source_name: String, column: String },
    #[error("{source_name}: line {row}: expected {expected} fields like the header, found {found}")]
    FieldCount {
        source_name: String,
        row: usize,
        expected: usize,
        found: usize,
    },
    #[error("{source_name}: line {row}: timecode `{text}` is not HH:MM:SS:FF[.fff]")]
    BadTimecode {
        source_name: String,
        row: usize,
        text: String,
    },
    #[error(
        "{source_name}: line {row}: timecode {text} goes backwards (previous line is {previous})"
    )]
    TimecodeBackwards {
        source_name: String,
        row: usize,
        text: String,
        previous: String,
    },
    #[error("{source_name}: line {row}, column {column}: `{text}` is not a number")]
    NotANumber {
        source_name: String,
        row: usize,
        column: String,
        text: String,
    },
    #[error("{source_name}: line {row}, column {column}: value {value} is not finite")]
    NotFinite {
        source_name: String,
        row: usize,
        column: String,
        value: f64,
    },
    #[error(
        "{source_name}: line {row}, column {column}: value {value} is outside [0, 1] by more than \
         the tolerance {tolerance}"
    )]
    OutOfRange {
        source_name: String,
        row: usize,
        column: String,
        value: f64,
        tolerance: f64,
    },
    #[error(
        "{source_name}: line {row}: timecode {text} is {seconds_from_start:.0} s after the first \
         row's; a capture may span at most {max_s:.0} s"
    )]
    TooLong {
        source_name: String,
        row: usize,
        text: String,
        seconds_from_start: f64,
        max_s: f64,
    },
    #[error("{source_name}: {found} data row(s); at least 2 are needed")]
    TooFewFrames { source_name: String, found: usize },
}

/// A parsed Live Link Face capture: the lip channels with their timestamps.
#[derive(Debug, Clone, PartialEq)]
pub struct Capture {
    /// Seconds of each row relative to the first row's timecode (so `times_s[0] == 0`).
    pub times_s: Vec<f64>,
    /// Lip poses, one per row.
    pub poses: Vec<Pose>,
    /// Tracking gaps between tracked rows, in time order.
    pub gaps: Vec<Gap>,
    /// Non-fatal findings (clamped values, repeated timecodes, tracking gaps), for the user.
    pub warnings: Vec<String>,
}

impl Capture {
    /// Resamples the capture to a uniform `frame_rate_hz` by linear interpolation in time,
    /// from its first to its last timestamp. Rows with a repeated timecode are collapsed to the
    /// later row.
    pub fn resample(&self, frame_rate_hz: f64) -> Trajectory {
        let mut times = Vec::with_capacity(self.times_s.len());
        let mut poses: Vec<Pose> = Vec::with_capacity(self.poses.len());
        for (&t, p) in self.times_s.iter().zip(&self.poses) {
            if times.last() == Some(&t) {
                if let Some(last) = poses.last_mut() {
                    *last = *p;
                }
            } else {
                times.push(t);
                poses.push(*p);
            }
        }
        let mut out = Trajectory::new(frame_rate_hz);
        let (Some(&last_t), Some(first_pose)) = (times.last(), poses.first()) else {
            return out;
        };
        let n = (last_t * frame_rate_hz + 1e-9).floor() as usize + 1;
        let mut k = 0usize;
        for i in 0..n {
            let t = i as f64 / frame_rate_hz;
            while k + 1 < times.len() && times.get(k + 1).is_some_and(|&tk| tk <= t) {
                k += 1;
            }
            let pose = match (
                times.get(k),
                times.get(k + 1),
                poses.get(k),
                poses.get(k + 1),
            ) {
                (Some(&t0), Some(&t1), Some(p0), Some(p1)) => {
                    if self.is_held(t0, t1) {
                        *p0
                    } else {
                        p0.lerp(p1, ((t - t0) / (t1 - t0)).clamp(0.0, 1.0))
                    }
                }
                (_, _, Some(p0), _) => *p0,
                _ => *first_pose,
            };
            out.frames.push(pose);
        }
        out
    }

    /// Whether the interval between tracked rows at `t0` and `t1` is a held (long) gap.
    fn is_held(&self, t0: f64, t1: f64) -> bool {
        self.gaps
            .iter()
            .any(|g| g.held && g.start_s <= t0 && g.end_s >= t1)
    }

    /// For each frame of [`Capture::resample`] at `frame_rate_hz`: true when the frame falls
    /// inside a held (long) tracking gap, or before the first tracked row, so that its value is
    /// not a measurement.
    pub fn gap_mask(&self, frame_rate_hz: f64) -> Vec<bool> {
        let (Some(&first_t), Some(&last_t)) = (self.times_s.first(), self.times_s.last()) else {
            return Vec::new();
        };
        let n = (last_t * frame_rate_hz + 1e-9).floor() as usize + 1;
        (0..n)
            .map(|i| {
                let t = i as f64 / frame_rate_hz;
                t < first_t - 1e-9
                    || self
                        .gaps
                        .iter()
                        .any(|g| g.held && t > g.start_s + 1e-9 && t < g.end_s - 1e-9)
            })
            .collect()
    }
}

/// Reads a Live Link Face CSV. `source_name` (usually the file path) is put into every error and
/// warning.
pub fn parse(
    source_name: &str,
    text: &str,
    options: &ParseOptions,
) -> Result<Capture, LiveLinkError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(LiveLinkError::Empty {
            source_name: source_name.to_string(),
        });
    };
    let header = Header::parse(source_name, header)?;
    let mut reader = Reader::new(source_name, &header, options);
    for (row, line) in lines {
        reader.row(row, line)?;
    }
    reader.finish()
}

/// The header line: where each column the reader needs is.
struct Header<'a> {
    /// The column names, trimmed.
    columns: Vec<&'a str>,
    /// The `Timecode` column.
    timecode: usize,
    /// The column of each lip channel, by [`Channel::index`].
    channels: [usize; CHANNEL_COUNT],
    /// The `BlendShapeCount` column (any capitalisation), if there is one.
    count: Option<usize>,
}

impl<'a> Header<'a> {
    fn parse(source_name: &str, line: &'a str) -> Result<Header<'a>, LiveLinkError> {
        let name = || source_name.to_string();
        let columns: Vec<&str> = line
            .trim_start_matches('\u{feff}')
            .split(',')
            .map(str::trim)
            .collect();
        for (i, column) in columns.iter().enumerate() {
            if columns.iter().skip(i + 1).any(|other| other == column) && !column.is_empty() {
                return Err(LiveLinkError::DuplicateColumn {
                    source_name: name(),
                    column: column.to_string(),
                });
            }
        }
        let timecode = columns
            .iter()
            .position(|h| *h == "Timecode")
            .ok_or_else(|| LiveLinkError::MissingColumn {
                source_name: name(),
                column: "Timecode".to_string(),
            })?;
        let mut channels = [0usize; CHANNEL_COUNT];
        for channel in Channel::ALL {
            channels[channel.index()] = columns
                .iter()
                .position(|h| Channel::from_name(h) == Some(channel))
                .ok_or_else(|| LiveLinkError::MissingColumn {
                    source_name: name(),
                    column: channel.live_link_name(),
                })?;
        }
        let count = columns
            .iter()
            .position(|h| h.eq_ignore_ascii_case("BlendShapeCount"));
        Ok(Header {
            columns,
            timecode,
            channels,
            count,
        })
    }

    fn len(&self) -> usize {
        self.columns.len()
    }

    /// Whether a row's `fields` say tracking was lost: a count of 0, or a bare
    /// `timecode[,0]` row shorter than the header.
    fn is_lost(&self, fields: &[&str]) -> bool {
        let count_is_zero = self
            .count
            .and_then(|c| fields.get(c))
            .is_some_and(|f| f.parse::<f64>().ok() == Some(0.0));
        let bare = fields.len() <= 2
            && fields.len() < self.len()
            && fields
                .get(1)
                .is_none_or(|f| f.parse::<f64>().ok() == Some(0.0));
        count_is_zero || bare
    }
}

/// A run of lost rows not yet closed by a tracked row.
struct PendingGap {
    /// Time of the last tracked row before it (capture seconds).
    start_s: f64,
    /// Lost rows so far.
    rows: usize,
    /// File line of the first lost row.
    first_line: usize,
    /// The first and the latest lost row's timecodes, as written.
    first: String,
    last: String,
}

/// The timeline of the rows read so far: midnight, backward steps, repeats, the origin.
#[derive(Default)]
struct Clock {
    /// The first row's absolute seconds: capture time 0.
    origin: Option<f64>,
    /// The previous row's absolute seconds and timecode text.
    previous: Option<(f64, String)>,
    /// 86 400 s per midnight crossed.
    day_offset: f64,
    /// Tracked rows that repeat the previous row's timecode.
    repeated: usize,
}

impl Clock {
    /// The capture time of the row `row` with timecode `text` (`lost` for a lost row).
    fn advance(
        &mut self,
        source_name: &str,
        row: usize,
        text: &str,
        lost: bool,
        fps: f64,
    ) -> Result<f64, LiveLinkError> {
        let mut seconds = parse_timecode(text, fps).ok_or_else(|| LiveLinkError::BadTimecode {
            source_name: source_name.to_string(),
            row,
            text: text.to_string(),
        })? + self.day_offset;
        if let Some((prev_s, prev_text)) = &self.previous {
            if seconds < *prev_s && *prev_s - seconds > 12.0 * 3600.0 {
                // Past midnight: the clock starts again at 00:00:00:00.
                self.day_offset += 86_400.0;
                seconds += 86_400.0;
            }
            if seconds < *prev_s {
                return Err(LiveLinkError::TimecodeBackwards {
                    source_name: source_name.to_string(),
                    row,
                    text: text.to_string(),
                    previous: prev_text.clone(),
                });
            }
            if seconds == *prev_s && !lost {
                self.repeated += 1;
            }
        }
        self.previous = Some((seconds, text.to_string()));
        let origin = *self.origin.get_or_insert(seconds);
        Ok(seconds - origin)
    }
}

/// Values clamped into `[0, 1]`, per channel: how many, and the first line.
struct Clamps {
    count: [usize; CHANNEL_COUNT],
    first_row: [usize; CHANNEL_COUNT],
}

impl Clamps {
    fn record(&mut self, channel: Channel, row: usize) {
        if self.count[channel.index()] == 0 {
            self.first_row[channel.index()] = row;
        }
        self.count[channel.index()] += 1;
    }

    /// One warning per channel with clamped values.
    fn warnings<'s>(&'s self, source_name: &'s str) -> impl Iterator<Item = String> + 's {
        Channel::ALL.into_iter().filter_map(move |channel| {
            let n = self.count[channel.index()];
            (n > 0).then(|| {
                format!(
                    "{source_name}: column {}: {n} value(s) slightly outside [0, 1] clamped \
                     (first at line {})",
                    channel.live_link_name(),
                    self.first_row[channel.index()]
                )
            })
        })
    }
}

/// The rows read so far.
struct Reader<'h, 'a> {
    source_name: &'a str,
    header: &'h Header<'a>,
    options: &'a ParseOptions,
    times_s: Vec<f64>,
    poses: Vec<Pose>,
    gaps: Vec<Gap>,
    pending: Option<PendingGap>,
    dropped_leading: usize,
    clamps: Clamps,
    clock: Clock,
}

impl<'h, 'a> Reader<'h, 'a> {
    fn new(source_name: &'a str, header: &'h Header<'a>, options: &'a ParseOptions) -> Self {
        Reader {
            source_name,
            header,
            options,
            times_s: Vec::new(),
            poses: Vec::new(),
            gaps: Vec::new(),
            pending: None,
            dropped_leading: 0,
            clamps: Clamps {
                count: [0; CHANNEL_COUNT],
                first_row: [0; CHANNEL_COUNT],
            },
            clock: Clock::default(),
        }
    }

    /// Reads data line `row`: a tracked row, or a lost one (a gap, or dropped at the start).
    fn row(&mut self, row: usize, line: &str) -> Result<(), LiveLinkError> {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let lost = self.header.is_lost(&fields);
        if fields.len() != self.header.len() && !lost {
            return Err(LiveLinkError::FieldCount {
                source_name: self.source_name.to_string(),
                row,
                expected: self.header.len(),
                found: fields.len(),
            });
        }
        // A bare lost row has its timecode first; `split` always gives a field 0.
        let tc_col = if fields.len() == self.header.len() {
            self.header.timecode
        } else {
            0
        };
        let tc_text = fields.get(tc_col).copied().unwrap_or_default();
        let time_s = self.clock.advance(
            self.source_name,
            row,
            tc_text,
            lost,
            self.options.timecode_fps,
        )?;
        if time_s > MAX_CAPTURE_S {
            return Err(LiveLinkError::TooLong {
                source_name: self.source_name.to_string(),
                row,
                text: tc_text.to_string(),
                seconds_from_start: time_s,
                max_s: MAX_CAPTURE_S,
            });
        }
        if lost {
            self.lost(row, tc_text);
            return Ok(());
        }
        if let Some(p) = self.pending.take() {
            self.gaps.push(Gap {
                start_s: p.start_s,
                end_s: time_s,
                rows: p.rows,
                first_line: p.first_line,
                timecodes: (p.first, p.last),
                held: time_s - p.start_s > self.options.max_bridge_s,
            });
        }
        self.times_s.push(time_s);
        let pose = self.pose(row, &fields)?;
        self.poses.push(pose);
        Ok(())
    }

    /// A lost row: dropped before the first tracked row, else part of a gap.
    fn lost(&mut self, row: usize, tc_text: &str) {
        let Some(&start_s) = self.times_s.last() else {
            self.dropped_leading += 1;
            return;
        };
        match &mut self.pending {
            Some(p) => {
                p.rows += 1;
                p.last = tc_text.to_string();
            }
            None => {
                self.pending = Some(PendingGap {
                    start_s,
                    rows: 1,
                    first_line: row,
                    first: tc_text.to_string(),
                    last: tc_text.to_string(),
                })
            }
        }
    }

    /// The lip pose of a tracked row (as many fields as the header), values checked and
    /// clamped.
    fn pose(&mut self, row: usize, fields: &[&str]) -> Result<Pose, LiveLinkError> {
        let (source_name, header, options) = (self.source_name, self.header, self.options);
        let mut pose = Pose::ZERO;
        for channel in Channel::ALL {
            let col = header.channels[channel.index()];
            let column = || {
                header
                    .columns
                    .get(col)
                    .copied()
                    .unwrap_or_default()
                    .to_string()
            };
            let text = fields.get(col).copied().unwrap_or_default();
            let value: f64 = text.parse().map_err(|_| LiveLinkError::NotANumber {
                source_name: source_name.to_string(),
                row,
                column: column(),
                text: text.to_string(),
            })?;
            if !value.is_finite() {
                return Err(LiveLinkError::NotFinite {
                    source_name: source_name.to_string(),
                    row,
                    column: column(),
                    value,
                });
            }
            if !(0.0..=1.0).contains(&value) {
                if value < -options.clamp_tolerance || value > 1.0 + options.clamp_tolerance {
                    return Err(LiveLinkError::OutOfRange {
                        source_name: source_name.to_string(),
                        row,
                        column: column(),
                        value,
                        tolerance: options.clamp_tolerance,
                    });
                }
                self.clamps.record(channel, row);
            }
            pose.set(channel, value.clamp(0.0, 1.0));
        }
        Ok(pose)
    }

    /// The capture, with its warnings; at least two tracked rows are needed.
    fn finish(self) -> Result<Capture, LiveLinkError> {
        let source_name = self.source_name;
        if self.poses.len() < 2 {
            return Err(LiveLinkError::TooFewFrames {
                source_name: source_name.to_string(),
                found: self.poses.len(),
            });
        }
        let mut warnings: Vec<String> = self.clamps.warnings(source_name).collect();
        let repeated = self.clock.repeated;
        if repeated > 0 {
            warnings.push(format!(
                "{source_name}: {repeated} row(s) repeat the previous row's timecode; the later \
                 row is used"
            ));
        }
        let trailing = self.pending.map_or(0, |p| p.rows);
        if let Some(w) = gap_warning(
            source_name,
            &self.gaps,
            self.dropped_leading,
            trailing,
            self.options,
        ) {
            warnings.push(w);
        }
        Ok(Capture {
            times_s: self.times_s,
            poses: self.poses,
            gaps: self.gaps,
            warnings,
        })
    }
}

/// The one warning about tracking gaps: every span (the first 8, then a count), how it is
/// bridged, and the lost rows at the ends that were dropped.
fn gap_warning(
    source_name: &str,
    gaps: &[Gap],
    leading: usize,
    trailing: usize,
    options: &ParseOptions,
) -> Option<String> {
    if gaps.is_empty() && leading == 0 && trailing == 0 {
        return None;
    }
    let rows: usize = gaps.iter().map(|g| g.rows).sum::<usize>() + leading + trailing;
    let mut out = format!(
        "{source_name}: tracking lost (BlendShapeCount 0) on {rows} row(s) in {} gap(s)",
        gaps.len()
    );
    const SHOWN: usize = 8;
    for (i, g) in gaps.iter().take(SHOWN).enumerate() {
        let _ = write!(
            out,
            "{} {}–{} (line {}, {} row(s), {:.3} s: {})",
            if i == 0 { ":" } else { ";" },
            g.timecodes.0,
            g.timecodes.1,
            g.first_line,
            g.rows,
            g.duration_s(),
            if g.held {
                "held at the last tracked pose, skipped as a gap"
            } else {
                "bridged linearly"
            }
        );
    }
    if gaps.len() > SHOWN {
        let _ = write!(out, "; and {} more", gaps.len() - SHOWN);
    }
    if leading > 0 {
        let _ = write!(
            out,
            "; {leading} lost row(s) before the first tracked row dropped"
        );
    }
    if trailing > 0 {
        let _ = write!(
            out,
            "; {trailing} lost row(s) after the last tracked row dropped"
        );
    }
    let _ = write!(
        out,
        " (gaps up to {} s are bridged linearly, longer ones held)",
        options.max_bridge_s
    );
    Some(out)
}

/// Parses `HH:MM:SS:FF` or `HH:MM:SS:FF.fff` into seconds, with `FF.fff` counted in frames of
/// `fps`. `None` for anything else (wrong field count, minutes or seconds ≥ 60, a frame number
/// not below `fps`).
pub fn parse_timecode(text: &str, fps: f64) -> Option<f64> {
    let mut parts = text.split(':');
    let (h, m, s, f) = (parts.next()?, parts.next()?, parts.next()?, parts.next()?);
    if parts.next().is_some() {
        return None;
    }
    let int = |p: &str| -> Option<u64> {
        if p.is_empty() || !p.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        p.parse().ok()
    };
    let (h, m, s) = (int(h)?, int(m)?, int(s)?);
    let (frame_whole, frame_frac) = match f.split_once('.') {
        Some((whole, frac)) => {
            int(frac)?;
            (int(whole)?, format!("0.{frac}").parse::<f64>().ok()?)
        }
        None => (int(f)?, 0.0),
    };
    if m >= 60 || s >= 60 || frame_whole as f64 >= fps {
        return None;
    }
    // Checked: an hours field of 17 digits or more overflowed u64 (issue 16, fuzzing).
    let whole_s = h.checked_mul(3600)?.checked_add(m * 60 + s)?;
    Some(whole_s as f64 + (frame_whole as f64 + frame_frac) / fps)
}

/// Formats `seconds` (≥ 0) as a timecode `HH:MM:SS:FF` at a whole-number `fps`, or with a
/// fractional frame `HH:MM:SS:FF.fff` when the time falls between frames.
pub fn format_timecode(seconds: f64, fps: f64) -> String {
    let seconds = seconds.max(0.0);
    // Work in thousandths of a frame so that formatting and parsing round-trip exactly.
    let total_milliframes = (seconds * fps * 1000.0).round() as u64;
    let fps_whole = fps.round().max(1.0) as u64;
    let milliframes_per_second = fps_whole * 1000;
    let whole_seconds = total_milliframes / milliframes_per_second;
    let rest = total_milliframes % milliframes_per_second;
    let (frame, frac) = (rest / 1000, rest % 1000);
    let (h, m, s) = (
        whole_seconds / 3600,
        (whole_seconds / 60) % 60,
        whole_seconds % 60,
    );
    if frac == 0 {
        format!("{h:02}:{m:02}:{s:02}:{frame:02}")
    } else {
        format!("{h:02}:{m:02}:{s:02}:{frame:02}.{frac:03}")
    }
}

/// Writes a trajectory as a Live Link Face CSV with the app's full 61-column header. The lip
/// channels carry the trajectory; every other column is 0. Frame times are relative to the
/// trajectory's `start_s` (at the trajectory's own frame rate, which must be a whole number for
/// frames to fall on timecode frames).
pub fn write(trajectory: &Trajectory) -> String {
    let mut out = String::with_capacity(64 + trajectory.len() * (LIVE_LINK_COLUMNS.len() * 4 + 16));
    // Writing into a `String` cannot fail.
    let _ = write_to(trajectory, &mut out);
    out
}

/// [`write`] into `out` row by row (an hour's CSV is over 100 MB: a caller writing a file
/// passes a writer instead of holding the text). Fails only when `out` does.
pub fn write_to(trajectory: &Trajectory, out: &mut impl std::fmt::Write) -> std::fmt::Result {
    write_poses_to(
        trajectory.frame_rate_hz,
        trajectory.frames.iter().map(|p| Ok(*p)),
        out,
    )
}

/// Poses at `frame_rate_hz` from 0 s into `out` in the layout [`write`] writes, one row per
/// pose as the iterator yields it (so a caller can compute each row on the fly). Fails when
/// `out` does or a pose is an `Err` (the rows before it are written).
pub fn write_poses_to(
    frame_rate_hz: f64,
    poses: impl IntoIterator<Item = Result<Pose, std::fmt::Error>>,
    out: &mut impl std::fmt::Write,
) -> std::fmt::Result {
    out.write_str("Timecode,BlendshapeCount")?;
    for column in LIVE_LINK_COLUMNS {
        out.write_char(',')?;
        out.write_str(column)?;
    }
    out.write_char('\n')?;
    let lip_at: Vec<Option<Channel>> = LIVE_LINK_COLUMNS
        .iter()
        .map(|c| Channel::from_name(c))
        .collect();
    let count = format!(",{}", LIVE_LINK_COLUMNS.len());
    for (i, pose) in poses.into_iter().enumerate() {
        let pose = pose?;
        let t = i as f64 / frame_rate_hz;
        // Always a 60 FPS timecode, as Live Link Face writes and [`parse`] reads by default: a
        // 30 Hz trajectory once wrote `FF` at 30 FPS and read back at half its duration.
        out.write_str(&format_timecode(t, ParseOptions::default().timecode_fps))?;
        out.write_str(&count)?;
        for channel in &lip_at {
            match channel {
                Some(c) => {
                    out.write_char(',')?;
                    crate::number::write_f64(out, pose.get(*c))?;
                }
                None => out.write_str(",0")?,
            }
        }
        out.write_char('\n')?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header() -> String {
        let mut h = String::from("Timecode,BlendshapeCount");
        for c in LIVE_LINK_COLUMNS {
            h.push(',');
            h.push_str(c);
        }
        h
    }

    fn row(timecode: &str, jaw_open: &str) -> String {
        let mut r = format!("{timecode},61");
        for c in LIVE_LINK_COLUMNS {
            r.push(',');
            r.push_str(if c == "JawOpen" { jaw_open } else { "0.1" });
        }
        r
    }

    fn csv(rows: &[(&str, &str)]) -> String {
        let mut s = header();
        for (tc, v) in rows {
            s.push('\n');
            s.push_str(&row(tc, v));
        }
        s
    }

    fn check_err(text: &str, expected: &str) {
        match parse("f.csv", text, &ParseOptions::default()) {
            Ok(_) => panic!("expected an error containing {expected:?}"),
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains(expected), "{msg:?} lacks {expected:?}");
                assert!(msg.starts_with("f.csv"), "{msg:?} does not name the file");
            }
        }
    }

    #[test]
    fn reads_values_by_header_name() {
        let text = csv(&[("00:00:00:00", "0.5"), ("00:00:00:01", "0.25")]);
        let cap = parse("f.csv", &text, &ParseOptions::default()).unwrap();
        assert_eq!(cap.poses.len(), 2);
        assert_eq!(cap.poses[0].get(Channel::JawOpen), 0.5);
        assert_eq!(cap.poses[1].get(Channel::JawOpen), 0.25);
        assert_eq!(cap.poses[1].get(Channel::MouthClose), 0.1);
        assert!((cap.times_s[1] - 1.0 / 60.0).abs() < 1e-12);
        assert!(cap.warnings.is_empty());
    }

    #[test]
    fn columns_in_any_order_and_unknown_columns_are_ignored() {
        let mut names: Vec<String> = Channel::ALL.iter().map(|c| c.arkit_name().into()).collect();
        names.reverse();
        let mut text = format!("Mystery,{},Timecode\n", names.join(","));
        for tc in ["00:00:01:00.500", "00:00:01:02"] {
            let values: Vec<String> = names
                .iter()
                .map(|n| {
                    if n == "jawOpen" {
                        "0.7".into()
                    } else {
                        "0".into()
                    }
                })
                .collect();
            text.push_str(&format!("x,{},{tc}\n", values.join(",")));
        }
        let cap = parse("f.csv", &text, &ParseOptions::default()).unwrap();
        assert_eq!(cap.poses[0].get(Channel::JawOpen), 0.7);
        assert!((cap.times_s[1] - 1.5 / 60.0).abs() < 1e-12);
    }

    #[test]
    fn errors_name_file_row_and_column() {
        check_err("", "empty");
        check_err(
            &csv(&[("00:00:00:00", "nan"), ("00:00:00:01", "0")]),
            "line 2, column JawOpen",
        );
        check_err(
            &csv(&[("00:00:00:00", "abc")]),
            "line 2, column JawOpen: `abc`",
        );
        check_err(
            &csv(&[("00:00:00:00", "0"), ("00:00:00:01", "1.5")]),
            "line 3, column JawOpen: value 1.5",
        );
        check_err(
            &csv(&[("00:00:00:05", "0"), ("00:00:00:04", "0")]),
            "line 3: timecode 00:00:00:04 goes backwards",
        );
        check_err(&csv(&[("00:00:00:00", "0")]), "1 data row(s)");
        check_err(
            &csv(&[("0:0:0", "0"), ("00:00:00:01", "0")]),
            "line 2: timecode",
        );
        check_err(&header().replace(",JawOpen", ""), "no `JawOpen` column");
        check_err(
            &header().replace(",JawOpen", ",JawOpen,JawOpen"),
            "appears twice",
        );
        let mut short = csv(&[("00:00:00:00", "0"), ("00:00:00:01", "0")]);
        short.push_str("\n00:00:00:02,61,0.1");
        check_err(&short, "line 4: expected 63 fields");
    }

    #[test]
    fn slight_overshoot_is_clamped_with_a_warning() {
        let text = csv(&[("00:00:00:00", "1.02"), ("00:00:00:01", "-0.01")]);
        let cap = parse("f.csv", &text, &ParseOptions::default()).unwrap();
        assert_eq!(cap.poses[0].get(Channel::JawOpen), 1.0);
        assert_eq!(cap.poses[1].get(Channel::JawOpen), 0.0);
        assert_eq!(cap.warnings.len(), 1);
        assert!(
            cap.warnings[0].contains("JawOpen: 2 value(s)"),
            "{:?}",
            cap.warnings
        );
    }

    #[test]
    fn timecodes_parse_and_round_trip() {
        assert_eq!(parse_timecode("00:00:01:30", 60.0), Some(1.5));
        assert_eq!(parse_timecode("01:02:03:00", 60.0), Some(3723.0));
        assert_eq!(parse_timecode("00:00:00:60", 60.0), None);
        assert_eq!(parse_timecode("00:61:00:00", 60.0), None);
        assert_eq!(parse_timecode("00:00:00:0x", 60.0), None);
        assert_eq!(parse_timecode("00:00:00:01.", 60.0), None);
        assert_eq!(parse_timecode("-1:00:00:01", 60.0), None);
        for i in 0..500u32 {
            let t = i as f64 / 60.0;
            let tc = format_timecode(t, 60.0);
            let back = parse_timecode(&tc, 60.0).unwrap();
            assert!((back - t).abs() < 1e-9, "{tc}");
        }
        assert_eq!(format_timecode(61.0 + 1.0 / 60.0, 60.0), "00:01:01:01");
        assert_eq!(format_timecode(0.5 / 60.0, 60.0), "00:00:00:00.500");
    }

    #[test]
    fn write_then_parse_round_trips() {
        let mut t = Trajectory::new(60.0);
        for i in 0..90 {
            let mut p = Pose::ZERO;
            for c in Channel::ALL {
                p.set(c, ((i * 7 + c.index() * 3) % 100) as f64 / 99.0);
            }
            t.frames.push(p);
        }
        let text = write(&t);
        assert!(text.starts_with("Timecode,BlendshapeCount,EyeBlinkLeft,"));
        assert_eq!(text.lines().next().unwrap().split(',').count(), 63);
        let cap = parse("f.csv", &text, &ParseOptions::default()).unwrap();
        assert_eq!(cap.poses, t.frames);
        let back = cap.resample(60.0);
        assert_eq!(back.len(), t.len());
        for (a, b) in back.frames.iter().zip(&t.frames) {
            for (x, y) in a.0.iter().zip(b.0.iter()) {
                assert!((x - y).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn trajectories_at_any_rate_read_back_at_their_times() {
        // Regression: the writer wrote `FF` at the trajectory's own rate (0..29 at 30 Hz) and
        // the reader took it at 60 FPS, so 30 Hz files read back at half their length.
        for fps in [24.0, 25.0, 30.0, 50.0, 60.0, 120.0] {
            let mut t = Trajectory::new(fps);
            t.frames = (0..(3.0 * fps) as usize)
                .map(|i| {
                    let mut p = Pose::default();
                    p.set(Channel::JawOpen, (i as f64 / 200.0).min(1.0));
                    p
                })
                .collect();
            let back = parse("t.csv", &write(&t), &ParseOptions::default()).unwrap();
            for (i, s) in back.times_s.iter().enumerate() {
                assert!((s - i as f64 / fps).abs() < 1e-9, "{fps} Hz row {i}: {s}");
            }
        }
    }

    #[test]
    fn resample_interpolates_in_time() {
        let text = csv(&[("00:00:00:00", "0"), ("00:00:00:30", "1")]);
        let cap = parse("f.csv", &text, &ParseOptions::default()).unwrap();
        let t = cap.resample(60.0);
        assert_eq!(t.len(), 31);
        assert!((t.frames[15].get(Channel::JawOpen) - 0.5).abs() < 1e-12);
    }
}
