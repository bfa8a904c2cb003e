//! Loading what a run is made from: the robot model, the viseme library and a capture, each
//! with errors that name the file. The built-in model and library when no path is given.

use std::path::Path;

use anyhow::Context as _;
use lipcore::library::{LibraryOptions, VisemeLibrary};
use lipcore::livelink::{self, ParseOptions};
use sim::model::HeadModel;

use crate::results::CaptureTrack;

/// Reads a Live Link Face capture and resamples it to `frame_rate_hz` from 0 s.
pub fn capture(path: &Path, frame_rate_hz: f64) -> anyhow::Result<CaptureTrack> {
    let text = crate::io::read_text(path)?;
    let capture = livelink::parse(&path.display().to_string(), &text, &ParseOptions::default())?;
    Ok(CaptureTrack {
        source: path.to_path_buf(),
        trajectory: capture.resample(frame_rate_hz),
        skip: capture.gap_mask(frame_rate_hz),
        warnings: capture.warnings,
    })
}

/// The model at `path`, or the embedded default.
pub fn model(path: Option<&Path>) -> anyhow::Result<HeadModel> {
    match path {
        Some(p) => {
            let text = crate::io::read_text(p)?;
            Ok(HeadModel::from_toml_str(&p.display().to_string(), &text)?)
        }
        None => Ok(HeadModel::embedded_default()?),
    }
}

/// Loads a library from a directory: every `*.csv` in it (not recursively) is passed to the
/// loader, which ignores — with a warning — names that are not viseme files. `None` gives the
/// built-in library.
pub fn library(dir: Option<&Path>) -> anyhow::Result<VisemeLibrary> {
    let Some(dir) = dir else {
        return Ok(VisemeLibrary::embedded()?);
    };
    let entries = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read viseme directory {}", dir.display()))?;
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    for entry in entries {
        let entry = entry.with_context(|| format!("cannot read directory {}", dir.display()))?;
        let path = entry.path();
        let is_csv = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
        if is_csv && path.is_file() {
            let bytes = crate::io::read_bytes(&path)?;
            files.push((path.display().to_string(), bytes));
        }
    }
    files.sort();
    let named: Vec<(&str, &[u8])> = files
        .iter()
        .map(|(n, b)| (n.as_str(), b.as_slice()))
        .collect();
    Ok(VisemeLibrary::load(
        &dir.display().to_string(),
        &named,
        &LibraryOptions::default(),
    )?)
}
