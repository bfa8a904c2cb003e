//! A run's output directory: the name of every file lipbench writes into it, the writer of each,
//! and the [`Manifest`] of what one run actually wrote (which `report.json` lists, so no other
//! module restates which files exist under which conditions).
//!
//! Every file is written atomically through [`crate::io`]. A run writes through a [`RunDir`],
//! which first refuses ([`refuse_to_overwrite`]) when one of its outputs would replace an input,
//! and keeps the directory consistent: it holds a lock for the whole run (a second run into the
//! same directory is refused, naming it), removes the temporaries a killed run left, removes
//! the previous run's files before writing any (so a directory never mixes two runs: a report
//! of method D beside blendshapes of method A), and marks the directory incomplete
//! (`.lipbench-incomplete`) until the run's last file is written — an interrupted run is
//! reported by the next.

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use lipcore::blendshape::Channel;
use lipcore::generate::Generated;
use lipcore::livelink;
use lipcore::syllable::Utterance;
use serde::Serialize;
use sim::run::SimRun;

use crate::record;
use crate::run_record::{RecordData, Sources};

/// A file of a run's output directory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum OutputFile {
    /// The generated trajectory, Live Link Face CSV layout.
    BlendshapesCsv,
    /// The generated trajectory with its timing, for programs ([`write_blendshapes`]).
    BlendshapesJson,
    /// The twin's report (`sim/REPORT.md`).
    SimJson,
    /// The actuator commands the twin received.
    CommandsCsv,
    /// The actuators' simulated state.
    ActuatorsCsv,
    /// The cables' simulated state.
    CablesCsv,
    /// The achieved blendshapes (the virtual face capture of the twin), Live Link Face CSV
    /// layout.
    AchievedCsv,
    /// How well the servos tracked: W⁺ of their positions, Live Link Face CSV layout.
    TrackedCsv,
    /// The Rerun recording.
    Recording,
    /// The Foxglove MCAP.
    Mcap,
    /// The ROS 2 MCAP (only with actuators: there is nothing to replay otherwise).
    Ros2Mcap,
    /// A scenario's report for programs.
    ReportJson,
    /// A scenario's report for people.
    ReportMd,
    /// jawOpen generated vs achieved vs capture.
    JawOpenSvg,
    /// Actuator utilisation against the torque limit.
    UtilisationSvg,
    /// A calibration plan's holds and commands, for `lipbench calibrate fit`.
    PlanJson,
    /// A calibration plan's timing sheet.
    PlanMd,
    /// When each actuator and cable was at a limit.
    SaturationSvg,
}

impl OutputFile {
    /// Every file a run may write.
    pub const ALL: [OutputFile; 18] = [
        OutputFile::BlendshapesCsv,
        OutputFile::BlendshapesJson,
        OutputFile::SimJson,
        OutputFile::CommandsCsv,
        OutputFile::ActuatorsCsv,
        OutputFile::CablesCsv,
        OutputFile::AchievedCsv,
        OutputFile::TrackedCsv,
        OutputFile::Recording,
        OutputFile::Mcap,
        OutputFile::Ros2Mcap,
        OutputFile::ReportJson,
        OutputFile::ReportMd,
        OutputFile::JawOpenSvg,
        OutputFile::UtilisationSvg,
        OutputFile::SaturationSvg,
        OutputFile::PlanJson,
        OutputFile::PlanMd,
    ];

    /// The twin's files ([`write_sim`]).
    pub const SIM: [OutputFile; 6] = [
        OutputFile::SimJson,
        OutputFile::CommandsCsv,
        OutputFile::ActuatorsCsv,
        OutputFile::CablesCsv,
        OutputFile::AchievedCsv,
        OutputFile::TrackedCsv,
    ];

    /// A scenario report's plots, in the order the report lists them.
    pub const PLOTS: [OutputFile; 3] = [
        OutputFile::JawOpenSvg,
        OutputFile::UtilisationSvg,
        OutputFile::SaturationSvg,
    ];

    /// The file's name in the output directory.
    pub const fn name(self) -> &'static str {
        match self {
            OutputFile::BlendshapesCsv => "blendshapes.csv",
            OutputFile::BlendshapesJson => "blendshapes.json",
            OutputFile::SimJson => "sim.json",
            OutputFile::CommandsCsv => "commands.csv",
            OutputFile::ActuatorsCsv => "actuators.csv",
            OutputFile::CablesCsv => "cables.csv",
            OutputFile::AchievedCsv => "achieved.csv",
            OutputFile::TrackedCsv => "tracked.csv",
            OutputFile::Recording => record::RRD_FILE,
            OutputFile::Mcap => record::MCAP_FILE,
            OutputFile::Ros2Mcap => record::ROS2_MCAP_FILE,
            OutputFile::ReportJson => "report.json",
            OutputFile::ReportMd => "report.md",
            OutputFile::JawOpenSvg => "jaw_open.svg",
            OutputFile::UtilisationSvg => "utilisation.svg",
            OutputFile::SaturationSvg => "saturation.svg",
            OutputFile::PlanJson => "plan.json",
            OutputFile::PlanMd => "plan.md",
        }
    }

    /// How to open it or what it shows, for `report.md`'s file list (empty where the name says
    /// enough).
    pub const fn how_to_open(self) -> &'static str {
        match self {
            OutputFile::Recording => "`rerun recording.rrd` (Rerun viewer 0.36)",
            OutputFile::Mcap => "open in Foxglove",
            OutputFile::Ros2Mcap => "`ros2 bag play run.ros2.mcap`",
            OutputFile::JawOpenSvg => "jawOpen generated vs achieved vs capture",
            OutputFile::AchievedCsv => "the twin's face as a camera sees it (virtual capture)",
            OutputFile::TrackedCsv => "W⁺ of the servo positions: how well the servos tracked",
            OutputFile::UtilisationSvg => "actuator utilisation against the torque limit",
            OutputFile::SaturationSvg => "when each actuator and cable was at a limit",
            _ => "",
        }
    }

    /// The names of `files`.
    ///
    /// (An [`OutputFile`] serialises as its name.)
    pub fn names(files: &[OutputFile]) -> Vec<&'static str> {
        files.iter().map(|f| f.name()).collect()
    }
}

impl Serialize for OutputFile {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// The files one run wrote, in the order it wrote them.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Manifest(Vec<OutputFile>);

impl Manifest {
    /// The files, in writing order.
    pub fn files(&self) -> &[OutputFile] {
        &self.0
    }

    /// Whether `file` was written.
    pub fn contains(&self, file: OutputFile) -> bool {
        self.0.contains(&file)
    }

    /// Adds the files of `other` after this manifest's.
    pub fn extend(&mut self, other: &Manifest) {
        self.0.extend_from_slice(&other.0);
    }
}

/// Writes `bytes` as `file` in `dir`, atomically, and records it in `manifest`.
pub fn write(
    dir: &Path,
    file: OutputFile,
    bytes: &[u8],
    manifest: &mut Manifest,
) -> anyhow::Result<()> {
    write_as(dir, file, manifest, |path| {
        crate::io::write_atomic(path, bytes)
    })
}

/// Writes `file` in `dir` atomically with the text `fill` renders into it, streamed, and
/// records it in `manifest`.
pub fn write_text(
    dir: &Path,
    file: OutputFile,
    manifest: &mut Manifest,
    fill: impl FnOnce(&mut crate::io::TextSink<'_>) -> std::fmt::Result,
) -> anyhow::Result<()> {
    write_as(dir, file, manifest, |path| {
        crate::io::write_text_atomic(path, fill)
    })
}

/// Writes `file` in `dir` with `write` (given its path) and, once written, records it in
/// `manifest`: the one place the writers above name a file and list it.
fn write_as(
    dir: &Path,
    file: OutputFile,
    manifest: &mut Manifest,
    write: impl FnOnce(&Path) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    write(&dir.join(file.name()))?;
    manifest.0.push(file);
    Ok(())
}

/// Refuses, before anything is written, when any file a run may write into `dir` would replace
/// one of `inputs`.
pub fn refuse_to_overwrite(dir: &Path, inputs: &[&Path]) -> anyhow::Result<()> {
    crate::io::refuse_to_overwrite(dir, &OutputFile::names(&OutputFile::ALL), inputs)
}

/// The lock file of a run directory (empty; held with an advisory lock while a run writes).
pub const LOCK_FILE: &str = ".lipbench.lock";
/// Present while a run is writing the directory, and after one was interrupted.
pub const INCOMPLETE_MARKER: &str = ".lipbench-incomplete";

/// A run's output directory, open for one run's writing (see the module documentation).
#[derive(Debug)]
pub struct RunDir {
    dir: PathBuf,
    _lock: fs::File,
}

impl RunDir {
    /// Opens `dir` (created if need be) for one run that reads `inputs`: refuses when an output
    /// would replace an input or another run holds the directory; sweeps stale temporaries;
    /// removes the previous run's files; marks the directory incomplete. Warnings (an
    /// interrupted previous run, swept temporaries) go to stderr.
    pub fn open(dir: &Path, inputs: &[&Path]) -> anyhow::Result<RunDir> {
        refuse_to_overwrite(dir, inputs)?;
        fs::create_dir_all(dir).map_err(crate::io::FsError::on(dir, "create directory"))?;
        let lock_path = dir.join(LOCK_FILE);
        let lock = fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(crate::io::FsError::on(&lock_path, "open the lock file"))?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => bail!(
                "{}: another lipbench run is writing this directory; wait for it or choose \
                 another output directory",
                dir.display()
            ),
            Err(fs::TryLockError::Error(e)) => {
                return Err(crate::io::FsError::on(&lock_path, "lock")(e).into());
            }
        }
        crate::io::sweep_stale_temporaries_loudly(dir);
        let marker = dir.join(INCOMPLETE_MARKER);
        if marker.exists() {
            eprintln!(
                "warning: {}: the previous run into this directory was interrupted; its files \
                 are replaced by this run's",
                dir.display()
            );
        }
        crate::io::write_atomic(&marker, format!("{}\n", std::process::id()).as_bytes())?;
        for file in OutputFile::ALL {
            let path = dir.join(file.name());
            if fs::symlink_metadata(&path).is_ok_and(|m| m.file_type().is_file()) {
                fs::remove_file(&path).map_err(crate::io::FsError::on(
                    &path,
                    "remove the previous run's file",
                ))?;
            }
        }
        Ok(RunDir {
            dir: dir.to_path_buf(),
            _lock: lock,
        })
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// Marks the run complete (removes the incomplete marker) and releases the directory.
    pub fn finish(self) -> anyhow::Result<()> {
        let marker = self.dir.join(INCOMPLETE_MARKER);
        fs::remove_file(&marker).map_err(crate::io::FsError::on(&marker, "remove"))?;
        Ok(())
    }
}

/// The line every command prints after writing recordings into `dir`: how to open them.
pub fn how_to_open_recordings(dir: &Path) -> String {
    format!(
        "open a recording: rerun {}   (Foxglove: {})",
        dir.join(OutputFile::Recording.name()).display(),
        dir.join(OutputFile::Mcap.name()).display()
    )
}

/// `blendshapes.json`: the generated trajectory with its timing, for programs (version 1).
///
/// ```json
/// {"version": 1, "method": "D", "frame_rate_hz": 60.0,
///  "channels": ["jawForward", …27 ARKit names],
///  "frames": [[…27 values…], …], "gain": [1.0, …],
///  "syllables": [{"text": "一", "pinyin": "yi2", "visemes": […], "start_s": …, …}, …],
///  "pauses": [{"start_s": …, "end_s": …}], "duration_s": …}
/// ```
/// Frame `i` is at `i / frame_rate_hz` seconds.
#[derive(Debug, Serialize)]
struct BlendshapesJson<'a> {
    version: u32,
    method: String,
    frame_rate_hz: f64,
    channels: Vec<&'static str>,
    frames: Vec<&'a [f64; 27]>,
    gain: Vec<f64>,
    syllables: &'a [lipcore::syllable::TimedSyllable],
    pauses: &'a [lipcore::syllable::Pause],
    duration_s: f64,
}

/// Writes `blendshapes.csv` (Live Link Face layout) and `blendshapes.json` into `dir`.
pub fn write_blendshapes(
    dir: &Path,
    generated: &Generated,
    utterance: &Utterance,
    manifest: &mut Manifest,
) -> anyhow::Result<()> {
    // The two files are written side by side (neither reads the other), listed in this order
    // whichever finishes first; the CSV's error is reported before the JSON's.
    let (csv, json) = std::thread::scope(|scope| {
        let json = scope.spawn(|| {
            let mut listed = Manifest::default();
            write_blendshapes_json(dir, generated, utterance, &mut listed).map(|()| listed)
        });
        let mut listed = Manifest::default();
        let csv = write_text(dir, OutputFile::BlendshapesCsv, &mut listed, |out| {
            livelink::write_to(&generated.trajectory, out)
        })
        .map(|()| listed);
        let json = crate::io::joined(json, || {
            format!(
                "cannot write {} in {}: its writer panicked",
                OutputFile::BlendshapesJson.name(),
                dir.display()
            )
        });
        (csv, json)
    });
    manifest.extend(&csv?);
    manifest.extend(&json?);
    Ok(())
}

/// `blendshapes.json`: the trajectory with its syllables and pauses.
fn write_blendshapes_json(
    dir: &Path,
    generated: &Generated,
    utterance: &Utterance,
    manifest: &mut Manifest,
) -> anyhow::Result<()> {
    let json = BlendshapesJson {
        version: 1,
        method: generated.method.to_string(),
        frame_rate_hz: generated.trajectory.frame_rate_hz,
        channels: Channel::ALL.iter().map(|c| c.arkit_name()).collect(),
        frames: generated.trajectory.frames.iter().map(|p| &p.0).collect(),
        gain: generated.frame_info.iter().map(|f| f.gain).collect(),
        syllables: &utterance.syllables,
        pauses: &utterance.pauses,
        duration_s: utterance.duration_s,
    };
    write_as(dir, OutputFile::BlendshapesJson, manifest, |path| {
        crate::io::write_atomic_with(path, |out| {
            serde_json::to_writer(out, &json).map_err(std::io::Error::from)
        })
    })
}

/// Writes the twin's files ([`OutputFile::SIM`]) into `dir`: `sim.json` (the report, see
/// `sim/REPORT.md`), `commands.csv`, `actuators.csv`, `cables.csv`, `achieved.csv` (the virtual
/// face capture) and `tracked.csv` (W⁺ of the servo positions).
pub fn write_sim(dir: &Path, run: &SimRun, manifest: &mut Manifest) -> anyhow::Result<()> {
    // Streamed into each file row by row: an hour's CSVs are hundreds of MB each.
    for file in OutputFile::SIM {
        match file {
            OutputFile::SimJson => {
                let text = serde_json::to_string_pretty(&run.report)
                    .context("cannot encode the report")?
                    + "\n";
                write(dir, file, text.as_bytes(), manifest)?;
            }
            OutputFile::CommandsCsv => write_text(dir, file, manifest, |out| {
                sim::csv::write_commands_csv(run, out)
            })?,
            OutputFile::ActuatorsCsv => write_text(dir, file, manifest, |out| {
                sim::csv::write_actuators_csv(run, out)
            })?,
            OutputFile::CablesCsv => write_text(dir, file, manifest, |out| {
                sim::csv::write_cables_csv(run, out)
            })?,
            OutputFile::AchievedCsv => write_text(dir, file, manifest, |out| {
                livelink::write_to(&run.achieved, out)
            })?,
            OutputFile::TrackedCsv => {
                // Row by row, so an hour's run does not hold a second trajectory; every frame's
                // estimate fails alike (a command count), so the first one says whether any can.
                run.tracked_pose(0)
                    .context("cannot estimate the tracked blendshapes")?;
                let poses =
                    (0..run.frames.len()).map(|i| run.tracked_pose(i).map_err(|_| std::fmt::Error));
                write_text(dir, file, manifest, |out| {
                    livelink::write_poses_to(run.achieved.frame_rate_hz, poses, out)
                })?;
            }
            other => bail!("{}: not one of the twin's files", other.name()),
        }
    }
    Ok(())
}

/// Writes the recordings of `sources` into `dir`: `recording.rrd`, `run.mcap` and, with
/// actuators, `run.ros2.mcap`.
pub fn write_recordings(
    dir: &Path,
    sources: Sources<'_>,
    manifest: &mut Manifest,
) -> anyhow::Result<()> {
    let data = RecordData::of(sources);
    let written = record::write_all(dir, &data.record())
        .with_context(|| format!("cannot write the recordings in {}", dir.display()))?;
    manifest.0.extend([OutputFile::Recording, OutputFile::Mcap]);
    if written.ros2_mcap.is_some() {
        manifest.0.push(OutputFile::Ros2Mcap);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_output_has_its_own_name() {
        let mut names = OutputFile::names(&OutputFile::ALL);
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), OutputFile::ALL.len());
        for group in [&OutputFile::SIM[..], &OutputFile::PLOTS[..]] {
            assert!(group.iter().all(|f| OutputFile::ALL.contains(f)));
        }
    }
}
