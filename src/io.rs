//! File I/O for the command line: reading inputs with errors that name the file, and the one
//! atomic writer every output goes through.
//!
//! **Atomic writes.** [`replace`] writes a temporary sibling `.<name>.<pid>.<n>.tmp` (same
//! directory, so the final rename stays on one file system and is atomic on POSIX; the
//! per-process sequence number `n` keeps two threads writing the same file apart), syncs it and
//! renames it over the target. An interrupted or failed write never leaves a truncated file under
//! the final name, and an existing output is replaced only by a complete one; a failed write
//! removes its temporary; a temporary left by a killed process is removed by the next run into
//! its directory ([`sweep_stale_temporaries`]). Only regular files are ever replaced: a symbolic
//! link, FIFO, device, socket or directory under an output's name is refused by kind.
//!
//! **Inputs** are read only from regular files (or links to them) of at most
//! [`MAX_INPUT_BYTES`]; `/dev/zero`, a FIFO or a directory is refused by kind before reading.

use std::fs;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::Context as _;

/// The largest input file lipbench reads, bytes (1 GiB: an hour of 48 kHz stereo 16-bit WAV
/// is 0.69 GB; a longer or wider recording is better converted first, e.g. with
/// `sox in.wav -r 16000 -c 1 out.wav`).
pub const MAX_INPUT_BYTES: u64 = 1 << 30;

/// The result of a scoped worker (a writer, a loader run beside other work), or, if it
/// panicked (a bug, in lipbench or a dependency), an error with `message`.
pub fn joined<T>(
    worker: std::thread::ScopedJoinHandle<'_, anyhow::Result<T>>,
    message: impl FnOnce() -> String,
) -> anyhow::Result<T> {
    worker
        .join()
        .unwrap_or_else(|_| Err(anyhow::anyhow!(message())))
}

/// What kind of file system object `meta` describes, in words.
fn kind_of(meta: &fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt as _;
    let t = meta.file_type();
    if t.is_dir() {
        "a directory"
    } else if t.is_symlink() {
        "a symbolic link"
    } else if t.is_fifo() {
        "a FIFO (named pipe)"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else if t.is_file() {
        "a regular file"
    } else {
        "not a regular file"
    }
}

/// Reads a whole file, with an error naming it: only a regular file (or a link to one) of at
/// most [`MAX_INPUT_BYTES`], checked before reading.
pub fn read_bytes(path: &Path) -> anyhow::Result<Vec<u8>> {
    let meta = fs::metadata(path).with_context(|| format!("cannot read {}", path.display()))?;
    if !meta.is_file() {
        anyhow::bail!(
            "{}: is {}, not a regular file; lipbench reads its inputs from regular files",
            path.display(),
            kind_of(&meta)
        );
    }
    if meta.len() > MAX_INPUT_BYTES {
        anyhow::bail!(
            "{}: {:.2} GB is larger than the {:.2} GB lipbench reads (for audio, convert it \
             first: sox IN.wav -r 16000 -c 1 OUT.wav)",
            path.display(),
            meta.len() as f64 / 1e9,
            MAX_INPUT_BYTES as f64 / 1e9
        );
    }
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
/// operating system's error. The error is part of the message and not a `source` as well, so a
/// chain printed whole (`{:#}`) says it once.
#[derive(Debug, thiserror::Error)]
#[error("{}: cannot {action}: {reason}", path.display())]
pub struct FsError {
    /// The file or directory concerned: the output, not the temporary it is written through.
    pub path: PathBuf,
    /// What was being done (`create directory`, `write`, `rename to recording.rrd`, …).
    pub action: String,
    /// The OS error.
    pub reason: std::io::Error,
}

impl FsError {
    /// A closure turning an [`std::io::Error`] on `path` into an [`FsError`].
    pub fn on<'a>(path: &'a Path, action: &'a str) -> impl FnOnce(std::io::Error) -> FsError + 'a {
        move |reason| FsError {
            path: path.to_path_buf(),
            action: action.to_string(),
            reason,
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
    refuse_special(path)?;
    let tmp = temporary_sibling(path);
    let result = fill(&tmp).and_then(|()| {
        sync(&tmp, path)?;
        let action = format!("move its temporary {} into place", tmp.display());
        fs::rename(&tmp, path).map_err(FsError::on(path, &action))?;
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
        fs::write(tmp, contents).map_err(FsError::on(path, "write"))?;
        Ok(())
    })
}

/// Exit code of bad input (a file, option or setting the user gave).
pub const EXIT_INPUT: u8 = 2;
/// Exit code of an I/O failure writing outputs (disk full, permission, a special file where an
/// output goes).
pub const EXIT_IO: u8 = 3;
/// Exit code of an internal error (a panic).
pub const EXIT_INTERNAL: u8 = 4;

/// Writes `path` atomically (see [`replace`]) with what `fill` writes into a buffered writer
/// over the temporary, so a large output (an hour's `actuators.csv` is over 600 MB) is never
/// held whole in memory.
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<fs::File>) -> std::io::Result<()>,
) -> anyhow::Result<()> {
    replace(path, |tmp| -> Result<(), FsError> {
        let file = fs::File::create(tmp).map_err(FsError::on(path, "create"))?;
        let mut out = BufWriter::with_capacity(1 << 16, file);
        fill(&mut out).map_err(FsError::on(path, "write"))?;
        out.flush().map_err(FsError::on(path, "write"))
    })?;
    Ok(())
}

/// [`write_atomic_with`] for text rendered through [`std::fmt::Write`] (the CSV writers).
pub fn write_text_atomic(
    path: &Path,
    fill: impl FnOnce(&mut TextSink<'_>) -> std::fmt::Result,
) -> anyhow::Result<()> {
    write_atomic_with(path, |out| {
        let mut sink = TextSink { out, error: None };
        match fill(&mut sink) {
            Ok(()) => Ok(()),
            // A formatting error without an I/O one is a renderer's bug, reported as such.
            Err(std::fmt::Error) => Err(sink
                .error
                .unwrap_or_else(|| std::io::Error::other("the text could not be formatted"))),
        }
    })
}

/// A [`std::fmt::Write`] into a file being written, keeping the I/O error that stopped it.
#[derive(Debug)]
pub struct TextSink<'a> {
    out: &'a mut BufWriter<fs::File>,
    error: Option<std::io::Error>,
}

impl std::fmt::Write for TextSink<'_> {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        self.out.write_all(s.as_bytes()).map_err(|e| {
            self.error = Some(e);
            std::fmt::Error
        })
    }
}

/// Refuses to replace anything at `path` that is not a regular file.
fn refuse_special(path: &Path) -> Result<(), FsError> {
    match fs::symlink_metadata(path) {
        Ok(meta) if !meta.file_type().is_file() => Err(FsError {
            path: path.to_path_buf(),
            action: format!(
                "replace it: it is {}, and lipbench replaces only regular files (remove it or \
                 choose another output path)",
                kind_of(&meta)
            ),
            reason: std::io::Error::from(std::io::ErrorKind::AlreadyExists),
        }),
        _ => Ok(()),
    }
}

/// Removes the temporaries ([`replace`]'s `.<name>.<pid>.<n>.tmp`) that a process which no
/// longer runs left in `dir` (killed mid-write), and returns their names so the caller can say
/// so. A temporary of a live process, or any other file, is left alone. Liveness is read from
/// `/proc`; where there is none nothing is removed.
pub fn sweep_stale_temporaries(dir: &Path) -> Vec<String> {
    let proc = Path::new("/proc/self");
    let Ok(entries) = fs::read_dir(dir) else {
        return Vec::new();
    };
    if !proc.exists() {
        return Vec::new();
    }
    let mut removed = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(pid) = temporary_pid(&name) else {
            continue;
        };
        let alive = pid == std::process::id() || Path::new(&format!("/proc/{pid}")).exists();
        let regular = entry.file_type().is_ok_and(|t| t.is_file());
        if !alive && regular && fs::remove_file(entry.path()).is_ok() {
            removed.push(name);
        }
    }
    removed.sort();
    removed
}

/// [`sweep_stale_temporaries`], saying on stderr what was removed.
pub fn sweep_stale_temporaries_loudly(dir: &Path) {
    let swept = sweep_stale_temporaries(dir);
    if !swept.is_empty() {
        eprintln!(
            "warning: {}: removed {} temporary file(s) an interrupted run left: {}",
            dir.display(),
            swept.len(),
            swept.join(", ")
        );
    }
}

/// The writer's pid of a temporary's name `.<name>.<pid>.<n>.tmp`.
fn temporary_pid(name: &str) -> Option<u32> {
    let inner = name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let mut parts = inner.rsplitn(3, '.');
    let n = parts.next()?;
    let pid = parts.next()?;
    let base = parts.next()?;
    (!base.is_empty() && n.bytes().all(|b| b.is_ascii_digit()) && !n.is_empty())
        .then(|| pid.parse().ok())
        .flatten()
}

/// Syncs the temporary `tmp` of the output `path` (errors name the output).
fn sync(tmp: &Path, path: &Path) -> Result<(), FsError> {
    let file = fs::OpenOptions::new()
        .write(true)
        .open(tmp)
        .map_err(FsError::on(path, "open for sync"))?;
    file.sync_all().map_err(FsError::on(path, "sync"))
}

/// Refuses, naming the file, when writing the file `out` would replace one of `inputs` (see
/// [`refuse_to_overwrite`]).
pub fn refuse_to_overwrite_file(out: &Path, inputs: &[&Path]) -> anyhow::Result<()> {
    let Some(name) = out.file_name() else {
        return Ok(());
    };
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    refuse_to_overwrite(dir, &[&name.to_string_lossy()], inputs)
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

    /// Regression: a failed write named the temporary (`.out.csv.<pid>.<n>.tmp`) and printed the
    /// OS error twice in the whole chain (`{:#}`): once in the message, once as its source.
    #[test]
    fn a_failed_write_names_the_output_and_says_why_once() {
        let dir = std::env::temp_dir().join(format!("lipbench-io-fail-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("out.csv");
        let err = write_atomic_with(&path, |_| Err(std::io::Error::other("the disk is full")))
            .unwrap_err();
        let message = format!("{err:#}");
        assert!(
            message.starts_with(&format!("{}: cannot write", path.display())),
            "{message}"
        );
        assert_eq!(message.matches("the disk is full").count(), 1, "{message}");
        assert!(!message.contains(".tmp"), "{message}");
        assert!(!path.exists() && temporaries(&dir).is_empty());
        fs::remove_dir_all(&dir).unwrap();
    }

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
    fn special_files_are_neither_read_nor_replaced() {
        let dir = std::env::temp_dir().join(format!("lipbench-io-special-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let target = dir.join("target.txt");
        fs::write(&target, b"keep").unwrap();
        let link = dir.join("link.svg");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let message = format!("{:#}", write_atomic(&link, b"x").unwrap_err());
        assert!(
            message.contains("symbolic link") && message.contains("link.svg"),
            "{message}"
        );
        assert!(
            fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(fs::read(&target).unwrap(), b"keep");
        let message = format!("{:#}", read_bytes(Path::new("/dev/zero")).unwrap_err());
        assert!(message.contains("character device"), "{message}");
        let message = format!("{:#}", read_bytes(&dir).unwrap_err());
        assert!(message.contains("a directory"), "{message}");
        assert_eq!(
            read_bytes(&link).unwrap(),
            b"keep",
            "a link to a regular file is read"
        );
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn stale_temporaries_of_dead_processes_are_swept() {
        let dir = std::env::temp_dir().join(format!("lipbench-io-sweep-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        // pid 4194304 is above Linux's pid_max limit, so never alive.
        let dead = ".recording.rrd.4194304.6.tmp";
        let mine = format!(".report.json.{}.0.tmp", std::process::id());
        for name in [dead, mine.as_str(), "notes.tmp", ".a.b.tmp"] {
            fs::write(dir.join(name), b"x").unwrap();
        }
        assert_eq!(sweep_stale_temporaries(&dir), [dead]);
        assert!(!dir.join(dead).exists());
        for kept in [mine.as_str(), "notes.tmp", ".a.b.tmp"] {
            assert!(dir.join(kept).exists(), "{kept}");
        }
        assert_eq!(temporary_pid(".blendshapes.json.123.4.tmp"), Some(123));
        assert_eq!(temporary_pid(".x.tmp"), None);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_output_in_the_way_names_the_file_and_removes_the_temporary() {
        let dir = std::env::temp_dir().join(format!("lipbench-io-rename-{}", std::process::id()));
        let obstacle = dir.join("out.txt");
        fs::create_dir_all(obstacle.join("inside")).unwrap();
        let error = write_atomic(&obstacle, b"x").unwrap_err();
        let message = format!("{error:#}");
        // A directory in the way is refused by kind before anything is written.
        assert!(
            message.contains("it is a directory") && message.contains("out.txt"),
            "{message}"
        );
        assert!(temporaries(&dir).is_empty());
        assert!(obstacle.join("inside").is_dir());
        fs::remove_dir_all(&dir).unwrap();
    }
}
