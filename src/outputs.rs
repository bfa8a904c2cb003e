//! The files a run writes, each written atomically (see [`crate::io`]).

use std::path::Path;

use lipcore::blendshape::Channel;
use lipcore::generate::Generated;
use lipcore::livelink;
use lipcore::syllable::Utterance;
use serde::Serialize;

/// The line every command prints after writing recordings into `dir`: how to open them.
pub fn how_to_open_recordings(dir: &Path) -> String {
    format!(
        "open a recording: rerun {}   (Foxglove: {})",
        dir.join(crate::record::RRD_FILE).display(),
        dir.join(crate::record::MCAP_FILE).display()
    )
}

/// Every file a run may write into its output directory: the trajectory's, the twin's
/// ([`crate::cmd::simulate::OUTPUT_FILES`]), the recordings, the report and its plots
/// ([`crate::report::PLOT_FILES`]).
pub fn files() -> Vec<&'static str> {
    ["blendshapes.csv", "blendshapes.json"]
        .into_iter()
        .chain(crate::cmd::simulate::OUTPUT_FILES)
        .chain([
            crate::record::RRD_FILE,
            crate::record::MCAP_FILE,
            crate::record::ROS2_MCAP_FILE,
            "report.json",
            "report.md",
        ])
        .chain(crate::report::PLOT_FILES)
        .collect()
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

/// Writes `dir/blendshapes.csv` (Live Link Face layout) and `dir/blendshapes.json`.
pub fn write_blendshapes(
    dir: &Path,
    generated: &Generated,
    utterance: &Utterance,
) -> anyhow::Result<()> {
    let csv = livelink::write(&generated.trajectory);
    crate::io::write_atomic(&dir.join("blendshapes.csv"), csv.as_bytes())?;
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
    let text = serde_json::to_string(&json)?;
    crate::io::write_atomic(&dir.join("blendshapes.json"), text.as_bytes())
}
