//! The dynamic viseme library: for each of the 14 visemes, a recorded (or authored) trajectory of
//! the 27 lip channels over one normalised articulation cycle τ ∈ [0, 1].
//!
//! # Sources
//! - [`VisemeLibrary::load`] reads a set of named Live Link Face CSVs (`V1_BPM.csv` …
//!   `V14_AI.csv`), as the command line finds them in a directory. Each file goes through
//!   [`livelink::parse`], so bad values, timecodes and columns are errors that name the file, the
//!   line and the column.
//! - [`VisemeLibrary::embedded`] is the project's own library (`visemes/` at the repository
//!   root), compiled into the crate so that lipbench runs from any directory.
//! - [`VisemeLibrary::from_frames`] builds a library from poses in memory (tests, tools).
//!
//! # Normalised time
//! A viseme's `n` frames are spaced uniformly in τ: frame `i` is at `τ = i / (n − 1)`. When the
//! file's timecodes step by exactly one frame (the usual case) the rows *are* the frames, value
//! for value. Otherwise (dropped or repeated frames) the capture is first resampled uniformly in
//! time at the timecode rate by [`livelink::Capture::resample`].
//!
//! # Rest pose
//! The rest (neutral) pose is the **per-channel median of the first frames** of the visemes that
//! move. A recorded cycle starts from the speaker's relaxed posture, but where it ends depends on
//! the recording: the published HUST library mostly ends at or near the articulatory peak (its
//! `V8_A` ends with jawOpen 0.95), so last frames are not evidence of rest. The median is robust
//! to a viseme or two recorded from an unusual start; visemes flagged
//! [`LibraryWarningKind::NoLipMotion`] are left out (the published `V2_F` is all zeros). Our
//! own library starts and ends every viseme at its authored rest pose, so there the rule returns
//! that pose exactly.
//!
//! # Peak
//! A viseme's peak frame is the frame of maximum deviation from the rest pose, measured as the
//! Euclidean (L2) norm over the 27 lip channels; ties go to the earliest frame. Method A uses
//! the peak pose as the viseme's static target.
//!
//! # Defect policy
//! Problems that make a file unusable are errors ([`LibraryError`]). Problems a user must know
//! about but that do not stop generation are returned as [`LibraryWarning`]s, never printed:
//! values slightly outside `[0, 1]` that were clamped, a CSV in the set that is not one of the 14
//! viseme files (ignored), and a viseme whose lip channels never move (peak-to-peak below
//! [`LibraryOptions::static_threshold`] on every one of the 27 channels). Such a viseme is kept as
//! recorded — generation then holds that pose during its slots — because substituting something
//! else silently would hide the defect.

pub mod build;

use std::fmt;

use serde::Serialize;

use crate::blendshape::{Channel, Pose};
use crate::livelink::{self, LiveLinkError, ParseOptions};
use crate::viseme::{VISEME_COUNT, VisemeId};

/// How a viseme library is read and validated.
#[derive(Debug, Clone, PartialEq)]
pub struct LibraryOptions {
    /// How each Live Link Face CSV is parsed (timecode rate, clamping tolerance).
    pub parse: ParseOptions,
    /// A viseme whose every lip channel has a peak-to-peak range below this is flagged
    /// [`LibraryWarningKind::NoLipMotion`]. Default 0.01 (1 % of a channel's full range): above
    /// the jitter of ARKit's solver on a still face and the rounding of the published files,
    /// and far below any deliberate articulation (the smallest largest-channel range among the
    /// published visemes that move is about 0.47, `V12_U`'s mouthClose).
    pub static_threshold: f64,
}

impl Default for LibraryOptions {
    fn default() -> Self {
        LibraryOptions {
            parse: ParseOptions::default(),
            static_threshold: 0.01,
        }
    }
}

/// What a [`LibraryWarning`] is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LibraryWarningKind {
    /// The CSV parser clamped values slightly outside `[0, 1]` or collapsed repeated timecodes.
    Parse,
    /// A CSV in the set is not one of the 14 viseme files; it was ignored.
    IgnoredFile,
    /// None of the 27 lip channels moves: the recording is probably of the wrong channels.
    NoLipMotion,
}

/// A non-fatal finding about a library, for the user to see.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LibraryWarning {
    /// The file (or source) the warning is about, as it was named to the loader.
    pub source_name: String,
    /// The viseme it concerns, when it concerns one.
    pub viseme: Option<VisemeId>,
    /// What kind of problem.
    pub kind: LibraryWarningKind,
    /// A sentence for the user, naming the file.
    pub message: String,
}

impl fmt::Display for LibraryWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

/// Why a viseme library could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[allow(missing_docs)] // fields are named for what they hold
pub enum LibraryError {
    /// One of the files is not a valid Live Link Face CSV (the inner error names file, line
    /// and column).
    #[error(transparent)]
    Csv(#[from] LiveLinkError),
    #[error("{source_name}: not UTF-8 text (invalid byte at offset {offset})")]
    NotUtf8 { source_name: String, offset: usize },
    #[error(
        "{library}: missing {} (a library needs all 14: V1_BPM.csv … V14_AI.csv)",
        missing_list(.missing)
    )]
    MissingVisemes {
        library: String,
        missing: Vec<VisemeId>,
    },
    #[error("{library}: {file_name} is given twice")]
    DuplicateFile { library: String, file_name: String },
    #[error("{source_name}: all rows have the same timecode; a viseme needs a duration")]
    NoDuration { source_name: String },
    #[error("{source_name}: a viseme needs at least 2 frames, found {found}")]
    TooFewFrames { source_name: String, found: usize },
    #[error("{source_name}: frame {frame}, channel {channel}: value {value} is not in [0, 1]")]
    BadValue {
        source_name: String,
        frame: usize,
        channel: Channel,
        value: f64,
    },
}

fn missing_list(missing: &[VisemeId]) -> String {
    missing
        .iter()
        .map(|v| v.file_name())
        .collect::<Vec<_>>()
        .join(", ")
}

/// One viseme: its poses over one articulation cycle, uniformly spaced in τ ∈ [0, 1].
///
/// **Invariant:** at least 2 frames, every value finite and in `[0, 1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Viseme {
    id: VisemeId,
    frames: Vec<Pose>,
    peak_index: usize,
}

impl Viseme {
    /// Which viseme this is.
    pub fn id(&self) -> VisemeId {
        self.id
    }

    /// The frames, frame `i` at `τ = i / (len − 1)`.
    pub fn frames(&self) -> &[Pose] {
        &self.frames
    }

    /// Number of frames (at least 2).
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Always false: a viseme has at least 2 frames.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The pose at normalised time `tau`, linearly interpolated between frames. `tau` outside
    /// `[0, 1]` is clamped (the cycle's first or last frame is held); NaN reads as 0.
    pub fn sample(&self, tau: f64) -> Pose {
        let last = self.frames.len().saturating_sub(1);
        let tau = if tau.is_nan() {
            0.0
        } else {
            tau.clamp(0.0, 1.0)
        };
        let x = tau * last as f64;
        let i = (x.floor() as usize).min(last);
        let frac = x - i as f64;
        match (self.frames.get(i), self.frames.get(i + 1)) {
            (Some(a), Some(b)) if frac > 0.0 => a.lerp(b, frac),
            (Some(a), _) => *a,
            // Unreachable by the invariant (≥ 2 frames); a neutral answer rather than a panic.
            (None, _) => Pose::ZERO,
        }
    }

    /// The index of the peak frame: maximum L2 deviation from the library's rest pose over the
    /// 27 lip channels, earliest on ties.
    pub fn peak_index(&self) -> usize {
        self.peak_index
    }

    /// τ of the peak frame.
    pub fn peak_tau(&self) -> f64 {
        self.peak_index as f64 / self.frames.len().saturating_sub(1).max(1) as f64
    }

    /// The peak pose (method A's static target).
    pub fn peak(&self) -> Pose {
        self.frames
            .get(self.peak_index)
            .copied()
            .unwrap_or_default()
    }

    /// Peak-to-peak range (max − min over the cycle) of one channel.
    pub fn range(&self, channel: Channel) -> f64 {
        let (lo, hi) = self
            .frames
            .iter()
            .map(|p| p.get(channel))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        if hi >= lo { hi - lo } else { 0.0 }
    }

    /// The largest value one channel reaches over the cycle.
    pub fn max(&self, channel: Channel) -> f64 {
        self.frames
            .iter()
            .map(|p| p.get(channel))
            .fold(0.0, f64::max)
    }
}

/// The 14 visemes with their rest pose and the warnings found while building them.
///
/// **Invariant:** exactly one [`Viseme`] per [`VisemeId`], each sound (see [`Viseme`]).
#[derive(Debug, Clone, PartialEq)]
pub struct VisemeLibrary {
    name: String,
    visemes: [Viseme; VISEME_COUNT],
    rest: Pose,
    warnings: Vec<LibraryWarning>,
}

/// The CSVs of the project's own library (`visemes/` at the repository root), compiled in.
const EMBEDDED: [(VisemeId, &str); VISEME_COUNT] = [
    (VisemeId::V1Bpm, include_str!("../../../visemes/V1_BPM.csv")),
    (VisemeId::V2F, include_str!("../../../visemes/V2_F.csv")),
    (VisemeId::V3D, include_str!("../../../visemes/V3_D.csv")),
    (VisemeId::V4Gkh, include_str!("../../../visemes/V4_GKH.csv")),
    (VisemeId::V5Jqx, include_str!("../../../visemes/V5_JQX.csv")),
    (VisemeId::V6Zcs, include_str!("../../../visemes/V6_ZCS.csv")),
    (VisemeId::V7Zh, include_str!("../../../visemes/V7_ZH.csv")),
    (VisemeId::V8A, include_str!("../../../visemes/V8_A.csv")),
    (VisemeId::V9O, include_str!("../../../visemes/V9_O.csv")),
    (VisemeId::V10E, include_str!("../../../visemes/V10_E.csv")),
    (VisemeId::V11I, include_str!("../../../visemes/V11_I.csv")),
    (VisemeId::V12U, include_str!("../../../visemes/V12_U.csv")),
    (VisemeId::V13V, include_str!("../../../visemes/V13_V.csv")),
    (VisemeId::V14Ai, include_str!("../../../visemes/V14_AI.csv")),
];

/// The name the embedded library goes by in messages.
pub const EMBEDDED_NAME: &str = "lipbench built-in visemes";

impl VisemeLibrary {
    /// The project's own library (`visemes/`), compiled into the crate: the default.
    ///
    /// Fails only if the embedded files were corrupted, which the crate's tests rule out.
    pub fn embedded() -> Result<VisemeLibrary, LibraryError> {
        let files: Vec<(String, &[u8])> = EMBEDDED
            .iter()
            .map(|(id, text)| {
                (
                    format!("{EMBEDDED_NAME}/{}", id.file_name()),
                    text.as_bytes(),
                )
            })
            .collect();
        let files: Vec<(&str, &[u8])> = files.iter().map(|(n, b)| (n.as_str(), *b)).collect();
        VisemeLibrary::load(EMBEDDED_NAME, &files, &LibraryOptions::default())
    }

    /// Reads a library from named byte buffers, as found in a directory: `files` holds
    /// `(name, contents)` pairs. A name's last path component (after `/` or `\`) must be a
    /// viseme file name, `V1_BPM.csv` … `V14_AI.csv`, spelled exactly; the name as given is
    /// used in every message. Other `.csv` names are ignored with a
    /// [`LibraryWarningKind::IgnoredFile`] warning; names not ending in `.csv` are ignored
    /// silently (a README or an authoring source beside the CSVs). `library` names the whole
    /// set (usually the directory) in errors such as a missing viseme.
    pub fn load(
        library: &str,
        files: &[(&str, &[u8])],
        options: &LibraryOptions,
    ) -> Result<VisemeLibrary, LibraryError> {
        let mut found: [Option<(&str, &[u8])>; VISEME_COUNT] = [None; VISEME_COUNT];
        let mut warnings = Vec::new();
        for &(name, bytes) in files {
            let file_name = name.rsplit(['/', '\\']).next().unwrap_or(name);
            let slot = VisemeId::ALL
                .iter()
                .zip(found.iter_mut())
                .find(|(v, _)| v.file_name() == file_name)
                .map(|(_, slot)| slot);
            match slot {
                Some(slot) => {
                    if slot.is_some() {
                        return Err(LibraryError::DuplicateFile {
                            library: library.to_string(),
                            file_name: file_name.to_string(),
                        });
                    }
                    *slot = Some((name, bytes));
                }
                None if file_name.to_ascii_lowercase().ends_with(".csv") => {
                    warnings.push(LibraryWarning {
                        source_name: name.to_string(),
                        viseme: None,
                        kind: LibraryWarningKind::IgnoredFile,
                        message: format!(
                            "{name}: not a viseme file name (expected V1_BPM.csv … V14_AI.csv, \
                             spelled exactly); ignored"
                        ),
                    });
                }
                None => {}
            }
        }
        let (mut present, mut missing) = (Vec::with_capacity(VISEME_COUNT), Vec::new());
        for (id, entry) in VisemeId::ALL.into_iter().zip(found) {
            match entry {
                Some(entry) => present.push((id, entry)),
                None => missing.push(id),
            }
        }
        if !missing.is_empty() {
            return Err(LibraryError::MissingVisemes {
                library: library.to_string(),
                missing,
            });
        }
        let mut named_frames = Vec::with_capacity(VISEME_COUNT);
        for (id, (name, bytes)) in present {
            let text = std::str::from_utf8(bytes).map_err(|e| LibraryError::NotUtf8 {
                source_name: name.to_string(),
                offset: e.valid_up_to(),
            })?;
            let frames = read_viseme(name, text, options, &mut warnings)?;
            named_frames.push((id, name.to_string(), frames));
        }
        VisemeLibrary::build(library, named_frames, warnings, options)
    }

    /// Builds a library from poses in memory: `frames[i]` is viseme `VisemeId::ALL[i]`'s cycle.
    /// Values must be finite and in `[0, 1]`; each viseme needs at least 2 frames. Messages
    /// name a viseme as `<library>/<id>`.
    pub fn from_frames(
        library: &str,
        frames: [Vec<Pose>; VISEME_COUNT],
        options: &LibraryOptions,
    ) -> Result<VisemeLibrary, LibraryError> {
        let mut named = Vec::with_capacity(VISEME_COUNT);
        for (id, frames) in VisemeId::ALL.into_iter().zip(frames) {
            let source_name = format!("{library}/{id}");
            if frames.len() < 2 {
                return Err(LibraryError::TooFewFrames {
                    source_name,
                    found: frames.len(),
                });
            }
            for (frame, pose) in frames.iter().enumerate() {
                if let Some((channel, value)) = pose
                    .iter()
                    .find(|(_, v)| !(v.is_finite() && (0.0..=1.0).contains(v)))
                {
                    return Err(LibraryError::BadValue {
                        source_name,
                        frame,
                        channel,
                        value,
                    });
                }
            }
            named.push((id, source_name, frames));
        }
        VisemeLibrary::build(library, named, Vec::new(), options)
    }

    fn build(
        library: &str,
        named_frames: Vec<(VisemeId, String, Vec<Pose>)>,
        mut warnings: Vec<LibraryWarning>,
        options: &LibraryOptions,
    ) -> Result<VisemeLibrary, LibraryError> {
        let mut moving_firsts: Vec<Pose> = Vec::new();
        let mut all_firsts: Vec<Pose> = Vec::new();
        for (id, name, frames) in &named_frames {
            // Both constructors refuse a viseme of fewer than 2 frames.
            debug_assert!(frames.len() >= 2, "{name}: {} frame(s)", frames.len());
            let Some(first) = frames.first() else {
                continue;
            };
            all_firsts.push(*first);
            let max_range = Channel::ALL
                .into_iter()
                .map(|c| channel_range(frames, c))
                .fold(0.0, f64::max);
            if max_range < options.static_threshold {
                warnings.push(LibraryWarning {
                    source_name: name.clone(),
                    viseme: Some(*id),
                    kind: LibraryWarningKind::NoLipMotion,
                    message: format!(
                        "{name}: viseme {id} has no lip motion (every one of the 27 lip channels \
                         varies by less than {} over the cycle; the largest range is {:.4}): \
                         the recording probably captured the wrong channels; it is used as \
                         recorded, a still mouth",
                        options.static_threshold, max_range
                    ),
                });
            } else {
                moving_firsts.push(*first);
            }
        }
        // With every viseme static there is nothing better than their own first frames.
        let rest = median_pose(if moving_firsts.is_empty() {
            &all_firsts
        } else {
            &moving_firsts
        });
        let mut visemes = Vec::with_capacity(VISEME_COUNT);
        for (id, _, frames) in named_frames {
            let peak_index = peak_index(&frames, &rest);
            visemes.push(Viseme {
                id,
                frames,
                peak_index,
            });
        }
        // Both callers pass the 14 visemes in `VisemeId::ALL` order; check rather than trust.
        let in_order = visemes.len() == VISEME_COUNT
            && visemes.iter().zip(VisemeId::ALL).all(|(v, id)| v.id == id);
        let visemes: [Viseme; VISEME_COUNT] = match visemes.try_into() {
            Ok(array) if in_order => array,
            Ok(array) => {
                let array: [Viseme; VISEME_COUNT] = array;
                return Err(LibraryError::MissingVisemes {
                    library: library.to_string(),
                    missing: VisemeId::ALL
                        .into_iter()
                        .filter(|id| !array.iter().any(|v| v.id == *id))
                        .collect(),
                });
            }
            Err(partial) => {
                let partial: Vec<Viseme> = partial;
                return Err(LibraryError::MissingVisemes {
                    library: library.to_string(),
                    missing: VisemeId::ALL
                        .into_iter()
                        .filter(|id| !partial.iter().any(|v| v.id == *id))
                        .collect(),
                });
            }
        };
        Ok(VisemeLibrary {
            name: library.to_string(),
            visemes,
            rest,
            warnings,
        })
    }

    /// The name the library was loaded under (a directory, or [`EMBEDDED_NAME`]).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// One viseme.
    pub fn viseme(&self, id: VisemeId) -> &Viseme {
        // The invariant puts viseme `id` at index `id.index()` (< 14), so `get` always
        // succeeds; the fallback only spares an indexing panic path.
        let [first, ..] = &self.visemes;
        self.visemes.get(id.index()).unwrap_or(first)
    }

    /// All 14 visemes in [`VisemeId::ALL`] order.
    pub fn visemes(&self) -> &[Viseme] {
        &self.visemes
    }

    /// The rest (neutral) pose: see the module documentation for the rule.
    pub fn rest(&self) -> Pose {
        self.rest
    }

    /// What was found while loading, in file order (empty for a clean library).
    pub fn warnings(&self) -> &[LibraryWarning] {
        &self.warnings
    }
}

/// Parses one viseme file into frames uniform in τ.
fn read_viseme(
    name: &str,
    text: &str,
    options: &LibraryOptions,
    warnings: &mut Vec<LibraryWarning>,
) -> Result<Vec<Pose>, LibraryError> {
    let capture = livelink::parse(name, text, &options.parse)?;
    for message in &capture.warnings {
        warnings.push(LibraryWarning {
            source_name: name.to_string(),
            viseme: None,
            kind: LibraryWarningKind::Parse,
            message: message.clone(),
        });
    }
    let frame_s = 1.0 / options.parse.timecode_fps;
    let uniform = capture
        .times_s
        .windows(2)
        .all(|w| matches!(w, [a, b] if ((b - a) - frame_s).abs() < 1e-6));
    let rows = capture.times_s.len();
    let frames = if uniform {
        capture.poses
    } else {
        capture.resample(options.parse.timecode_fps).frames
    };
    match frames.len() {
        0 | 1 if rows >= 2 => Err(LibraryError::NoDuration {
            source_name: name.to_string(),
        }),
        n if n < 2 => Err(LibraryError::TooFewFrames {
            source_name: name.to_string(),
            found: n,
        }),
        _ => Ok(frames),
    }
}

fn channel_range(frames: &[Pose], channel: Channel) -> f64 {
    let (lo, hi) = frames
        .iter()
        .map(|p| p.get(channel))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if hi >= lo { hi - lo } else { 0.0 }
}

/// Per-channel median (the mean of the two middle values for an even count).
fn median_pose(poses: &[Pose]) -> Pose {
    let mut out = Pose::ZERO;
    let mut values = Vec::with_capacity(poses.len());
    for channel in Channel::ALL {
        values.clear();
        values.extend(poses.iter().map(|p| p.get(channel)));
        values.sort_by(f64::total_cmp);
        let n = values.len();
        let median = match (values.get(n.wrapping_sub(1) / 2), values.get(n / 2)) {
            (Some(a), Some(b)) => 0.5 * (a + b),
            _ => 0.0,
        };
        out.set(channel, median);
    }
    out
}

fn deviation_sq(pose: &Pose, rest: &Pose) -> f64 {
    pose.0
        .iter()
        .zip(&rest.0)
        .map(|(p, r)| {
            let d = p - r;
            d * d
        })
        .sum()
}

/// The frame of maximum L2 deviation from `rest`, earliest on ties.
fn peak_index(frames: &[Pose], rest: &Pose) -> usize {
    let mut best = (0usize, f64::NEG_INFINITY);
    for (i, pose) in frames.iter().enumerate() {
        let d = deviation_sq(pose, rest);
        if d > best.1 {
            best = (i, d);
        }
    }
    best.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(jaw: f64) -> Pose {
        let mut p = Pose::ZERO;
        p.set(Channel::JawOpen, jaw);
        p
    }

    #[test]
    fn sample_interpolates_in_tau_and_clamps() {
        let v = Viseme {
            id: VisemeId::V8A,
            frames: vec![pose(0.0), pose(0.5), pose(1.0)],
            peak_index: 2,
        };
        let jaw = |tau: f64| v.sample(tau).get(Channel::JawOpen);
        assert_eq!(jaw(0.0), 0.0);
        assert_eq!(jaw(0.5), 0.5);
        assert_eq!(jaw(1.0), 1.0);
        assert!((jaw(0.25) - 0.25).abs() < 1e-12);
        assert_eq!(jaw(-3.0), 0.0);
        assert_eq!(jaw(7.0), 1.0);
        assert_eq!(jaw(f64::NAN), 0.0);
        assert_eq!(v.peak_tau(), 1.0);
    }

    #[test]
    fn median_and_peak_rules() {
        let m = median_pose(&[pose(0.1), pose(0.9), pose(0.2), pose(0.3)]);
        assert!((m.get(Channel::JawOpen) - 0.25).abs() < 1e-12);
        let m = median_pose(&[pose(0.1), pose(0.9), pose(0.2)]);
        assert_eq!(m.get(Channel::JawOpen), 0.2);
        assert_eq!(
            peak_index(&[pose(0.1), pose(0.6), pose(0.6), pose(0.2)], &pose(0.1)),
            1
        );
    }
}
