//! Writes lipbench's own viseme library: reads `visemes/authoring.toml` and writes the 14 Live
//! Link Face CSVs beside it, deterministically.
//!
//! ```text
//! cargo run -p lipcore --example author_visemes [-- VISEMES_DIR]
//! ```
//!
//! `VISEMES_DIR` defaults to the repository's `visemes/`. Files are written atomically (a
//! temporary sibling, then a rename). The library tests fail if the committed CSVs differ from
//! this program's output, so rerun it after editing the authoring file and commit both.

use lipcore_testkit::authoring;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

fn run() -> Result<(), String> {
    let dir = std::env::args_os()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../visemes"));
    let source = dir.join("authoring.toml");
    let text = std::fs::read_to_string(&source)
        .map_err(|e| format!("cannot read {}: {e}", source.display()))?;
    let spec: authoring::Spec =
        toml::from_str(&text).map_err(|e| format!("{}: {e}", source.display()))?;
    let files = authoring::author(&spec).map_err(|e| format!("{}: {e}", source.display()))?;
    for (id, csv) in files {
        let path = dir.join(id.file_name());
        let tmp = dir.join(format!(".{}.tmp", id.file_name()));
        std::fs::write(&tmp, csv).map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
        std::fs::rename(&tmp, &path)
            .map_err(|e| format!("cannot rename {} to {}: {e}", tmp.display(), path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
