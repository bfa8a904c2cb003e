//! Hostile input and faults (issue 16), end to end on the `lipbench` binary: every case
//! asserts the exit code, the key words of the message, that nothing outside `--out` changed,
//! and, where memory is the danger, runs under an address-space limit (`ulimit -v`).
//!
//! Exit codes (src/main.rs): 2 bad input, 3 an I/O failure writing outputs, 4 internal error.
//! This binary uses nothing of the `lipbench` library, so it does not link the Rerun SDK again.

use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::SystemTime;

/// A path inside the repository.
fn repo(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(relative)
}

/// A fresh scratch directory for one case.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lipbench-hostile-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// Every file under `dir` (not following links) with its size and modification time.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, (u64, Option<SystemTime>)> {
    let mut out = BTreeMap::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return out;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let meta = std::fs::symlink_metadata(&path).unwrap();
        if meta.is_dir() {
            out.extend(snapshot(&path));
        } else {
            out.insert(path, (meta.len(), meta.modified().ok()));
        }
    }
    out
}

/// The result of one hostile run.
struct Outcome {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

/// Runs `lipbench args` in `dir` under an address-space limit of `memory_mb` (0: none), with
/// `env`.
fn lipbench_in(dir: &Path, args: &[&str], memory_mb: u64, env: &[(&str, &str)]) -> Outcome {
    lipbench_under(dir, &memory_limited(memory_mb), args, env)
}

/// The shell text for [`lipbench_under`] that runs under an address-space limit of
/// `memory_mb` (0: none).
fn memory_limited(memory_mb: u64) -> String {
    match memory_mb {
        0 => "exec".to_string(),
        mb => format!("ulimit -v {} && exec", mb * 1024),
    }
}

/// Runs `lipbench args` in `dir` through the shell text `shell` (which ends in `exec`, and may
/// set limits and a runner before it), with `env`.
fn lipbench_under(dir: &Path, shell: &str, args: &[&str], env: &[(&str, &str)]) -> Outcome {
    let script = format!("{shell} \"$0\" \"$@\"");
    let out = Command::new("bash")
        .arg("-c")
        .arg(script)
        .arg(env!("CARGO_BIN_EXE_lipbench"))
        .args(args)
        .current_dir(dir)
        .env_remove("GITHUB_ACTIONS")
        .envs(env.iter().copied())
        .output()
        .unwrap();
    Outcome {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Runs a case in `dir`: expects exit `code`, every key word of `words` in stderr, no panic,
/// and nothing in `dir` changed but under `out` (a path relative to `dir`).
fn case(dir: &Path, args: &[&str], code: i32, words: &[&str], out: Option<&str>) -> Outcome {
    case_under(dir, &memory_limited(4096), args, code, words, out)
}

/// [`case`], run through the shell text `shell` (see [`lipbench_under`]).
fn case_under(
    dir: &Path,
    shell: &str,
    args: &[&str],
    code: i32,
    words: &[&str],
    out: Option<&str>,
) -> Outcome {
    let before = snapshot(dir);
    let result = lipbench_under(dir, shell, args, &[]);
    let shown = format!(
        "lipbench {args:?}\nexit {:?}\nstdout:\n{}\nstderr:\n{}",
        result.code, result.stdout, result.stderr
    );
    assert_eq!(result.code, Some(code), "{shown}");
    for word in words {
        assert!(result.stderr.contains(word), "{word:?} missing: {shown}");
    }
    assert!(
        !result.stderr.contains("panicked") && !result.stderr.contains("internal error"),
        "{shown}"
    );
    let after = snapshot(dir);
    let outside = |m: &BTreeMap<PathBuf, _>| -> Vec<PathBuf> {
        m.keys()
            .filter(|p| out.is_none_or(|o| !p.starts_with(dir.join(o))))
            .cloned()
            .collect()
    };
    assert_eq!(
        outside(&before),
        outside(&after),
        "files outside --out: {shown}"
    );
    for (path, stamp) in &before {
        if out.is_none_or(|o| !path.starts_with(dir.join(o))) {
            assert_eq!(
                after.get(path),
                Some(stamp),
                "{} changed: {shown}",
                path.display()
            );
        }
    }
    result
}

/// A generated trajectory of S1 (`dir/g/blendshapes.csv`).
fn trajectory(dir: &Path) -> PathBuf {
    let wav = repo("scenarios/audio/s1.wav");
    let r = lipbench_in(
        dir,
        &[
            "generate",
            "--text",
            "一个大西瓜",
            "--wav",
            s(&wav),
            "--no-record",
            "--out",
            "g",
        ],
        0,
        &[],
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    dir.join("g/blendshapes.csv")
}

/// A scenario speaking S1 with `extra` TOML.
fn scenario(dir: &Path, name: &str, extra: &str) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(
        &path,
        format!(
            "name = \"{name}\"\ntext = \"一个大西瓜\"\naudio = \"{}\"\n{extra}",
            s(&repo("scenarios/audio/s1.wav"))
        ),
    )
    .unwrap();
    path
}

#[test]
fn numeric_options_have_ranges_checked_before_any_work() {
    let dir = scratch("ranges");
    let g = trajectory(&dir);
    let g = s(&g);
    for (args, words) in [
        (
            vec!["compare", g, g, "--fps", "1e9"],
            vec!["--fps", "1–1000 Hz"],
        ),
        (
            vec!["compare", g, g, "--fps", "NaN"],
            vec!["--fps", "out of range"],
        ),
        (
            vec!["compare", g, g, "--max-lag-ms", "1e12"],
            vec!["--max-lag-ms", "0–2000 ms"],
        ),
        (
            vec![
                "simulate",
                "--blendshapes",
                g,
                "--step-hz",
                "1e7",
                "--out",
                "o",
            ],
            vec!["--step-hz", "100000"],
        ),
        (
            vec!["simulate", "--blendshapes", g, "--fps", "1", "--out", "o"],
            vec!["blendshapes.csv", "at --fps 1", "at least 4"],
        ),
        (
            vec![
                "run",
                s(&repo("scenarios/s1.toml")),
                "-j",
                "0",
                "--out",
                "o",
            ],
            vec!["-j", "1 to 1024"],
        ),
        (
            vec![
                "run",
                s(&repo("scenarios/s1.toml")),
                "--set",
                "simulation.step_hz=1e12",
                "--out",
                "o",
            ],
            vec!["step_hz"],
        ),
        (
            vec!["syllables", "你好", "--set", "generation.ema.alpha=NaN"],
            vec!["generation.ema.alpha", "not a finite number"],
        ),
        (
            vec!["syllables", "你好", "--set", "generation.ema.alpha=inf"],
            vec!["generation.ema.alpha", "not a finite number"],
        ),
    ] {
        case(&dir, &args, 2, &words, Some("o"));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn inputs_are_bounded_by_kind_size_and_length() {
    let dir = scratch("bounds");
    let g = trajectory(&dir);
    // Special files are refused by kind, before reading (this ate 20 GB).
    case(
        &dir,
        &["compare", s(&g), "/dev/zero"],
        2,
        &["/dev/zero", "character device"],
        None,
    );
    case(
        &dir,
        &["compare", s(&g), s(&dir)],
        2,
        &["a directory"],
        None,
    );
    // 110 000 Hanzi without audio grew to 6 GB: refused up front, under a 1 GB ceiling.
    let long = scenario(&dir, "long", "");
    let text = "你好世界".repeat(27_500);
    std::fs::write(&long, format!("name = \"long\"\ntext = \"{text}\"\n")).unwrap();
    let r = lipbench_in(&dir, &["run", s(&long), "--out", "o"], 1024, &[]);
    assert_eq!(r.code, Some(2), "{}", r.stderr);
    assert!(
        r.stderr.contains("110000 characters") && r.stderr.contains("at most 50000"),
        "{}",
        r.stderr
    );
    // A WAV whose header claims 10 hours (a 44-byte file): refused on the header.
    let wav = dir.join("ten_hours.wav");
    let rate: u32 = 8000;
    let data_len: u32 = rate * 2 * 36_000;
    let mut header = Vec::new();
    header.extend_from_slice(b"RIFF");
    header.extend_from_slice(&(36 + data_len).to_le_bytes());
    header.extend_from_slice(b"WAVEfmt ");
    header.extend_from_slice(&16u32.to_le_bytes());
    header.extend_from_slice(&1u16.to_le_bytes()); // PCM
    header.extend_from_slice(&1u16.to_le_bytes()); // mono
    header.extend_from_slice(&rate.to_le_bytes());
    header.extend_from_slice(&(rate * 2).to_le_bytes());
    header.extend_from_slice(&2u16.to_le_bytes());
    header.extend_from_slice(&16u16.to_le_bytes());
    header.extend_from_slice(b"data");
    header.extend_from_slice(&data_len.to_le_bytes());
    std::fs::write(&wav, header).unwrap();
    case(
        &dir,
        &["syllables", "你好", "--wav", s(&wav)],
        2,
        &["ten_hours.wav", "10.00 h", "at most 2 h"],
        None,
    );
    // A capture whose rows span three hours (a million-row CSV grew to 8.2 GB): refused on
    // its rows, before resampling; a 2-row capture names the file.
    let csv = std::fs::read_to_string(&g).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    let row = lines.next().unwrap();
    let (_, rest) = row.split_once(',').unwrap();
    let long = dir.join("three_hours.csv");
    std::fs::write(
        &long,
        format!("{header}\n00:00:00:00,{rest}\n03:00:00:00,{rest}\n"),
    )
    .unwrap();
    case(
        &dir,
        &["simulate", "--blendshapes", s(&long), "--out", "o"],
        2,
        &[
            "three_hours.csv",
            "line 3",
            "10800 s after",
            "at most 7200 s",
        ],
        Some("o"),
    );
    // A timing file ending at 1e308 s gave "0 frames" and exit 0.
    let timing = dir.join("far.json");
    std::fs::write(
        &timing,
        r#"[{"text": "你", "start_s": 0.0, "end_s": 0.5}, {"text": "好", "start_s": 0.5, "end_s": 1e308}]"#,
    )
    .unwrap();
    let r = lipbench_in(
        &dir,
        &[
            "generate",
            "--text",
            "你好",
            "--timing",
            s(&timing),
            "--no-record",
            "--out",
            "o",
        ],
        0,
        &[],
    );
    assert_eq!(r.code, Some(2), "{}", r.stderr);
    assert!(
        !dir.join("o/blendshapes.csv").exists(),
        "no header-only output"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn suite_outputs_never_overwrite_an_input() {
    let dir = scratch("suite-clobber");
    std::fs::create_dir_all(dir.join("out")).unwrap();
    let precious = dir.join("out/summary.json");
    std::fs::write(&precious, br#"[{"text": "x", "start_s": 0, "end_s": 1}]"#).unwrap();
    let sc = scenario(&dir, "sum", "timing = \"out/summary.json\"\n");
    case(
        &dir,
        &["run", s(&sc), "--out", "out"],
        2,
        &["refusing to overwrite", "summary.json"],
        None,
    );
    let junit = dir.join("inputs.xml");
    std::fs::write(&junit, b"mine").unwrap();
    let sc = scenario(&dir, "ok", "capture = \"inputs.xml\"\n");
    case(
        &dir,
        &["run", s(&sc), "--out", "o2", "--junit", s(&junit)],
        2,
        &["refusing to overwrite", "inputs.xml"],
        None,
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn special_files_as_outputs_are_refused_not_replaced() {
    let dir = scratch("special-out");
    let target = dir.join("target.svg");
    std::fs::write(&target, b"keep").unwrap();
    let link = dir.join("link.svg");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    case(
        &dir,
        &["visemes", "plot", "--out", s(&link)],
        3,
        &["link.svg", "symbolic link", "only regular files"],
        None,
    );
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(std::fs::read(&target).unwrap(), b"keep");
    let fifo = dir.join("fifo.svg");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    case(
        &dir,
        &["visemes", "plot", "--out", s(&fifo)],
        3,
        &["fifo.svg", "FIFO"],
        None,
    );
    // An output directory that cannot be created (its parent is a file): an I/O failure, 3.
    std::fs::write(dir.join("file"), b"x").unwrap();
    case(
        &dir,
        &[
            "generate",
            "--text",
            "你好",
            "--no-record",
            "--out",
            "file/sub",
        ],
        3,
        &["file/sub", "cannot create directory"],
        None,
    );
    // In a suite, a run whose directory cannot be made (a file has its name) is an I/O
    // failure of that run, 3, not bad input; the file stays.
    let blocked = scenario(&dir, "blocked", "");
    std::fs::create_dir(dir.join("suite")).unwrap();
    std::fs::write(dir.join("suite/blocked"), b"x").unwrap();
    let blocked_run = case(
        &dir,
        &["run", s(&blocked), "--out", "suite"],
        3,
        &["suite/blocked", "could not write their outputs"],
        Some("suite"),
    );
    assert_eq!(std::fs::read(dir.join("suite/blocked")).unwrap(), b"x");
    // Nor does it point at a recording it never wrote.
    assert!(
        !blocked_run.stdout.contains("open a recording"),
        "{}",
        blocked_run.stdout
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Regression: a run into a full disk hung (the `.rrd` writer waited for ever once a write had
/// failed), or, when it did end, said the temporary was "incomplete" and exited 2. A file-size
/// limit stands in for the full disk (no root needed to mount a small file system): with
/// `SIGXFSZ` ignored, a write past the limit fails with `EFBIG` as it fails with `ENOSPC` on
/// a full disk. `timeout` ends a hang.
#[test]
fn a_full_disk_ends_the_run_at_once_with_an_io_error_and_no_temporaries() {
    let dir = scratch("full-disk");
    let limited = |kib: u32| format!("trap '' XFSZ; ulimit -f {kib} && exec timeout -s KILL 300");
    let temporaries = |out: &Path| -> Vec<String> {
        std::fs::read_dir(out)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|name| name.ends_with(".tmp"))
            .collect()
    };
    // `generate` of S1: the recording (about 80 kB) is the one output over 64 KiB.
    let wav = repo("scenarios/audio/s1.wav");
    let generate = [
        "generate",
        "--text",
        "一个大西瓜",
        "--wav",
        s(&wav),
        "--out",
        "g",
    ];
    let g = case_under(
        &dir,
        &limited(64),
        &generate,
        3,
        &["g/recording.rrd: cannot write: File too large"],
        Some("g"),
    );
    assert!(!g.stderr.contains(".tmp"), "{}", g.stderr);
    assert!(!dir.join("g/recording.rrd").exists());
    for file in ["blendshapes.csv", "blendshapes.json", "run.mcap"] {
        assert!(dir.join("g").join(file).is_file(), "{file}: {}", g.stderr);
    }
    assert_eq!(temporaries(&dir.join("g")), Vec::<String>::new());
    // `run` of S1, where it hung: the recording (290 kB), `run.mcap` (240 kB) and
    // `actuators.csv` (300 kB) are over 200 KiB; the first failure is reported.
    let s1 = repo("scenarios/s1.toml");
    let r = case_under(
        &dir,
        &limited(200),
        &["run", s(&s1), "--out", "o"],
        3,
        &[
            "cannot write: File too large",
            "could not write their outputs",
        ],
        Some("o"),
    );
    for file in ["recording.rrd", "run.mcap", "actuators.csv"] {
        assert!(
            !dir.join("o/S1").join(file).exists(),
            "{file}: {}",
            r.stderr
        );
    }
    assert_eq!(temporaries(&dir.join("o/S1")), Vec::<String>::new());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn run_directories_stay_consistent_across_kills_and_concurrent_runs() {
    let dir = scratch("run-dir");
    let sim = [
        "generate",
        "--text",
        "一个大西瓜",
        "--simulate",
        "--no-record",
        "--out",
        "o",
    ];
    assert_eq!(lipbench_in(&dir, &sim, 0, &[]).code, Some(0));
    assert!(dir.join("o/sim.json").is_file());
    // A killed run left a temporary (pid 4194304 is above Linux's pid_max) and its marker.
    let stale = dir.join("o/.blendshapes.json.4194304.3.tmp");
    std::fs::write(&stale, vec![0u8; 1000]).unwrap();
    std::fs::write(dir.join("o/.lipbench-incomplete"), b"4194304\n").unwrap();
    // The next run into it, without the twin: no sim.json of the old run stays beside it.
    let plain = ["generate", "--text", "你好", "--no-record", "--out", "o"];
    let r = lipbench_in(&dir, &plain, 0, &[]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(
        r.stderr.contains("removed 1 temporary file(s)"),
        "{}",
        r.stderr
    );
    assert!(
        r.stderr
            .contains("previous run into this directory was interrupted"),
        "{}",
        r.stderr
    );
    assert!(!stale.exists());
    assert!(
        !dir.join("o/sim.json").exists(),
        "a run directory holds one run's files"
    );
    assert!(!dir.join("o/.lipbench-incomplete").exists());
    assert!(dir.join("o/blendshapes.csv").is_file());
    // A second run while one holds the directory is refused, naming it.
    let lock = std::fs::OpenOptions::new()
        .write(true)
        .open(dir.join("o/.lipbench.lock"))
        .unwrap();
    lock.lock().unwrap();
    let r = lipbench_in(&dir, &plain, 0, &[]);
    assert_eq!(r.code, Some(2), "{}", r.stderr);
    assert!(
        r.stderr.contains("another lipbench run is writing"),
        "{}",
        r.stderr
    );
    drop(lock);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_closed_pipe_ends_quietly() {
    let dir = scratch("pipe");
    let text = "你好世界".repeat(500);
    let out = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "\"{}\" syllables \"{text}\" | head -n 1 >/dev/null; echo \"${{PIPESTATUS[0]}}\"",
            env!("CARGO_BIN_EXE_lipbench")
        ))
        .current_dir(&dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains("panicked") && !stderr.contains("internal error"),
        "{stderr}"
    );
    assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), "0", "{stderr}");
    let _ = std::io::stdout().flush();
    std::fs::remove_dir_all(&dir).unwrap();
}
