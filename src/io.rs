//! File I/O for the command line: reading inputs with errors that name the file, and the one
//! atomic writer every output goes through.
//!
//! **Atomic writes.** [`replace`] writes a temporary sibling `.<name>.<pid>.<n>.tmp` (same
//! directory, so the final rename stays on one file system and is atomic on POSIX; the
//! per-process sequence number `n` keeps two threads writing the same file apart), syncs it and
//! renames it over the target. An interrupted or failed write never leaves a truncated file under
//! the final name, and an existing output is replaced only by a complete one; a failed write
//! removes its temporary.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::Context as _;

/// Reads a whole file, with an error naming it.
pub fn read_bytes(path: &Path) -> anyhow::Result<Vec<u8>> {
    fs::read(path).with_context(|| format!("cannot read {}", path.display()))
}

/// Reads a whole UTF-8 text file, with an error naming it.
pub fn read_text(path: &Path) -> anyhow::Result<String> {
    let bytes = read_bytes(path)?;
    String::from_utf8(bytes).map_err(|e| {
        anyhow::anyhow!(
            "{}: not UTF-8 text (invalid byte at offset {})",
            path.display(),
            e.utf8_error().valid_up_to()
        )
    })
}

/// A file-system operation on an output that failed: the file, what was being done, and the
/// operating system's error.
#[derive(Debug, thiserror::Error)]
#[error("{}: cannot {action}: {source}", path.display())]
pub struct FsError {
    /// The file or directory concerned.
    pub path: PathBuf,
    /// What was being done (`create directory`, `write`, `rename to recording.rrd`, …).
    pub action: String,
    /// The OS error.
    #[source]
    pub source: std::io::Error,
}

impl FsError {
    /// A closure turning an [`std::io::Error`] on `path` into an [`FsError`].
    pub fn on<'a>(path: &'a Path, action: &'a str) -> impl FnOnce(std::io::Error) -> FsError + 'a {
        move |source| FsError {
            path: path.to_path_buf(),
            action: action.to_string(),
            source,
        }
    }
}

/// Replaces `path` atomically with what `fill` writes: `fill` receives the temporary's path and
/// must leave a complete, closed file there; on success it is synced and renamed over `path`, on
/// failure (of `fill`, the sync or the rename) it is removed and `path` is untouched. The parent
/// directory is created if needed.
pub fn replace<E: From<FsError>>(
    path: &Path,
    fill: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::create_dir_all(parent).map_err(FsError::on(parent, "create directory"))?;
    }
    let tmp = temporary_sibling(path);
    let result = fill(&tmp).and_then(|()| {
        sync(&tmp)?;
        let action = format!("rename to {}", path.display());
        fs::rename(&tmp, path).map_err(FsError::on(&tmp, &action))?;
        Ok(())
    });
    if result.is_err() {
        // Best effort: the temporary may not exist (the failure came before it was created).
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Writes `contents` to `path` atomically (see [`replace`]).
pub fn write_atomic(path: &Path, contents: &[u8]) -> anyhow::Result<()> {
    replace(path, |tmp| {
        fs::write(tmp, contents).map_err(FsError::on(tmp, "write"))?;
        Ok(())
    })
}

fn sync(path: &Path) -> Result<(), FsError> {
    let file = fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(FsError::on(path, "open for sync"))?;
    file.sync_all().map_err(FsError::on(path, "sync"))
}

/// Refuses, naming the file, when writing any of `names` into `dir` would replace one of
/// `inputs` (compared after resolving links and relative paths), so a run never overwrites
/// what the user gave it.
pub fn refuse_to_overwrite(dir: &Path, names: &[&str], inputs: &[&Path]) -> anyhow::Result<()> {
    let inputs: Vec<PathBuf> = inputs
        .iter()
        .filter_map(|p| p.canonicalize().ok())
        .collect();
    for name in names {
        let Ok(target) = dir.join(name).canonicalize() else {
            continue; // does not exist yet, so it is no input
        };
        if inputs.contains(&target) {
            anyhow::bail!(
                "refusing to overwrite the input {} with an output; choose another output directory",
                target.display()
            );
        }
    }
    Ok(())
}

/// The temporary name used while writing `path`: `.<name>.<pid>.<n>.tmp` in the same
/// directory, `n` a per-process sequence number.
fn temporary_sibling(path: &Path) -> PathBuf {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".to_string());
    path.with_file_name(format!(".{name}.{}.{n}.tmp", std::process::id()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temporaries(dir: &Path) -> Vec<PathBuf> {
        fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "tmp"))
            .collect()
    }

    #[test]
    fn atomic_write_replaces_only_on_success() {
        let dir = std::env::temp_dir().join(format!("lipbench-io-{}", std::process::id()));
        let path = dir.join("out.txt");
        write_atomic(&path, b"first").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"first");
        let failed: anyhow::Result<()> = replace(&path, |tmp| {
            fs::write(tmp, b"partial")?;
            anyhow::bail!("interrupted")
        });
        assert!(failed.is_err());
        assert_eq!(fs::read(&path).unwrap(), b"first");
        assert!(temporaries(&dir).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_rename_names_the_file_and_removes_the_temporary() {
        let dir = std::env::temp_dir().join(format!("lipbench-io-rename-{}", std::process::id()));
        let obstacle = dir.join("out.txt");
        fs::create_dir_all(obstacle.join("inside")).unwrap();
        let error = write_atomic(&obstacle, b"x").unwrap_err();
        let message = format!("{error:#}");
        assert!(
            message.contains("rename to") && message.contains("out.txt"),
            "{message}"
        );
        assert!(temporaries(&dir).is_empty());
        assert!(obstacle.join("inside").is_dir());
        fs::remove_dir_all(&dir).unwrap();
    }
}
