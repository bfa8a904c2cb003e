//! Helpers shared by the end-to-end tests.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `lipbench` binary with `args`.
pub fn lipbench(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lipbench"))
        .args(args)
        .output()
        .expect("lipbench runs")
}

/// A fresh, empty scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lipbench-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Output bytes as text.
pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// A path inside the repository.
pub fn repo(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(relative)
}

/// `path` as a `&str` (the tests' paths are UTF-8).
pub fn s(path: &Path) -> &str {
    path.to_str().expect("UTF-8 path")
}

/// Runs `lipbench args`, expects exit code `code`, and returns (stdout, stderr).
pub fn expect_exit(args: &[&str], code: i32) -> (String, String) {
    let out = lipbench(args);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(
        out.status.code(),
        Some(code),
        "lipbench {args:?}\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    (stdout, stderr)
}

/// A stand-in for a human capture of the scenario clip `id` (`scenarios/audio/ID.wav`): method B
/// of the same text, written into `dir/capture/`. Returns the CSV's path.
pub fn stand_in_capture(dir: &Path, id: &str, text: &str) -> PathBuf {
    let out = dir.join("capture");
    let wav = repo(&format!("scenarios/audio/{id}.wav"));
    let timing = repo(&format!("scenarios/audio/{id}.json"));
    expect_exit(
        &[
            "generate",
            "--text",
            text,
            "--wav",
            s(&wav),
            "--timing",
            s(&timing),
            "--method",
            "B",
            "--no-record",
            "--out",
            s(&out),
        ],
        0,
    );
    out.join("blendshapes.csv")
}

/// Writes a scenario file speaking S1 from the committed audio, with `extra` TOML appended.
pub fn scenario(dir: &Path, name: &str, extra: &str) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    let audio = repo("scenarios/audio/s1.wav");
    let timing = repo("scenarios/audio/s1.json");
    std::fs::write(
        &path,
        format!(
            "name = \"{name}\"\ntext = \"一个大西瓜\"\naudio = \"{}\"\ntiming = \"{}\"\n{extra}",
            s(&audio),
            s(&timing)
        ),
    )
    .unwrap();
    path
}

/// Checks every scenario must pass, and a MAJ bound no motion meets.
pub const PASSING: &str = "[checks]\nmax_lag_ms = 10000\nmax_travel_limit = 1.0\n";
pub const FAILING_MAJ: &str = "[checks]\nmax_maj = 0.0\n";
