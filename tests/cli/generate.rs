//! `lipbench generate`: every method on the paper's sentences, the Live Link Face layout of the
//! output, `--simulate` and `--capture`, and that a failed run leaves earlier outputs alone.

use lipcore::blendshape::{Channel, LIVE_LINK_COLUMNS};
use lipcore::livelink::{self, ParseOptions};

use super::common::{expect_exit, repo, s, scratch, stand_in_capture};

fn read_csv(path: &std::path::Path) -> livelink::Capture {
    let text = std::fs::read_to_string(path).unwrap();
    livelink::parse(s(path), &text, &ParseOptions::default()).unwrap()
}

#[test]
fn every_method_writes_a_live_link_face_csv_and_json() {
    let dir = scratch("generate-methods");
    let wav = repo("scenarios/audio/s1.wav");
    let mut jaw_peaks = Vec::new();
    for method in ["A", "B", "C", "D"] {
        let out = dir.join(method);
        let (stdout, _) = expect_exit(
            &[
                "generate",
                "--text",
                "一个大西瓜",
                "--wav",
                s(&wav),
                "--method",
                method,
                "--no-record",
                "--out",
                s(&out),
            ],
            0,
        );
        assert!(stdout.contains(&format!("method {method}")), "{stdout}");
        let csv = std::fs::read_to_string(out.join("blendshapes.csv")).unwrap();
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        assert_eq!(header.len(), 2 + LIVE_LINK_COLUMNS.len());
        assert_eq!(&header[..2], ["Timecode", "BlendshapeCount"]);
        let capture = read_csv(&out.join("blendshapes.csv"));
        // 1.764 s of audio at 60 FPS.
        assert_eq!(capture.poses.len(), 106, "{method}");
        jaw_peaks.push(
            capture
                .poses
                .iter()
                .map(|p| p.get(Channel::JawOpen))
                .fold(0.0, f64::max),
        );
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("blendshapes.json")).unwrap())
                .unwrap();
        assert_eq!(json["method"], method);
        assert_eq!(json["frames"].as_array().unwrap().len(), 106);
        assert_eq!(json["channels"].as_array().unwrap().len(), 27);
        assert_eq!(json["syllables"].as_array().unwrap().len(), 5);
    }
    // 大 and 瓜 open the jaw under every method.
    assert!(jaw_peaks.iter().all(|&p| p > 0.2), "{jaw_peaks:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn method_d_needs_audio_and_says_so() {
    let dir = scratch("generate-d");
    let (_, stderr) = expect_exit(
        &[
            "generate",
            "--text",
            "你好",
            "--method",
            "D",
            "--out",
            s(&dir),
        ],
        2,
    );
    assert!(
        stderr.contains("method D") && stderr.contains("audio"),
        "{stderr}"
    );
    // Without --method, no audio falls back to C with a note.
    let (stdout, stderr) = expect_exit(
        &[
            "generate",
            "--text",
            "你好",
            "--no-record",
            "--out",
            s(&dir),
        ],
        0,
    );
    assert!(
        stdout.contains("method C") && stderr.contains("falls back"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn simulate_and_capture_add_the_twin_outputs_recordings_and_metrics() {
    let dir = scratch("generate-sim");
    let wav = repo("scenarios/audio/s3.wav");
    let timing = repo("scenarios/audio/s3.json");
    // Method B of the same sentence stands in for a human capture.
    let capture = stand_in_capture(&dir, "s3", "爸爸买白菜");
    let out = dir.join("out");
    let (stdout, _) = expect_exit(
        &[
            "generate",
            "--text",
            "爸爸买白菜",
            "--wav",
            s(&wav),
            "--timing",
            s(&timing),
            "--capture",
            s(&capture),
            "--simulate",
            "--out",
            s(&out),
        ],
        0,
    );
    assert!(
        stdout.contains("generated vs the capture: mean PCC"),
        "{stdout}"
    );
    assert!(
        stdout.contains("achieved vs the capture: mean PCC"),
        "{stdout}"
    );
    assert!(
        stdout.contains("rerun ") && stdout.contains("recording.rrd"),
        "{stdout}"
    );
    for file in [
        "blendshapes.csv",
        "blendshapes.json",
        "sim.json",
        "commands.csv",
        "actuators.csv",
        "cables.csv",
        "achieved.csv",
        "recording.rrd",
        "run.mcap",
        "run.ros2.mcap",
    ] {
        let meta = std::fs::metadata(out.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(meta.len() > 0, "{file} is empty");
    }
    let achieved = read_csv(&out.join("achieved.csv"));
    assert_eq!(
        achieved.poses.len(),
        read_csv(&out.join("blendshapes.csv")).poses.len()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failed_run_leaves_earlier_outputs_untouched_and_never_overwrites_inputs() {
    let dir = scratch("generate-atomic");
    expect_exit(
        &[
            "generate",
            "--text",
            "你好",
            "--no-record",
            "--out",
            s(&dir),
        ],
        0,
    );
    let before = std::fs::read(dir.join("blendshapes.csv")).unwrap();
    let bad_wav = truncated_wav(&dir);
    let stderr = generate_from_wav("你好", &bad_wav, &dir);
    assert!(stderr.contains("bad.wav"), "{stderr}");
    assert_eq!(std::fs::read(dir.join("blendshapes.csv")).unwrap(), before);
    // The capture given is an output's name in --out: refused before anything is written.
    let capture = dir.join("blendshapes.csv");
    let (_, stderr) = expect_exit(
        &[
            "generate",
            "--text",
            "你好",
            "--capture",
            s(&capture),
            "--no-record",
            "--out",
            s(&dir),
        ],
        2,
    );
    assert!(stderr.contains("refusing to overwrite"), "{stderr}");
    assert_eq!(std::fs::read(dir.join("blendshapes.csv")).unwrap(), before);
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The viseme library loads beside the front end: when both fail, the library's error is the
/// one reported, as when it loaded first (the front end's alone: the test above).
#[test]
fn a_bad_viseme_library_is_reported_before_a_bad_wav() {
    let dir = scratch("generate-library-first");
    let bad_wav = truncated_wav(&dir);
    let missing = dir.join("no-such-visemes");
    let out = dir.join("out");
    let (_, stderr) = expect_exit(
        &[
            "generate",
            "--text",
            "你好",
            "--wav",
            s(&bad_wav),
            "--visemes",
            s(&missing),
            "--out",
            s(&out),
        ],
        2,
    );
    assert!(
        stderr.contains("no-such-visemes") && !stderr.contains("bad.wav"),
        "{stderr}"
    );
    assert!(!out.join("blendshapes.csv").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The WAV is read beside the text: when both are bad, the text's error is the one reported,
/// as when the text was read first.
#[test]
fn a_bad_text_is_reported_before_a_bad_wav() {
    let dir = scratch("generate-text-first");
    let bad_wav = truncated_wav(&dir);
    let out = dir.join("out");
    let stderr = generate_from_wav("。", &bad_wav, &out);
    assert!(
        stderr.contains("cannot read the text") && !stderr.contains("bad.wav"),
        "{stderr}"
    );
    // The WAV's own error is still reported when the text is good.
    let stderr = generate_from_wav("你好", &bad_wav, &out);
    assert!(
        stderr.contains("bad.wav: not a readable WAV file"),
        "{stderr}"
    );
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A WAV file cut off inside its header, `bad.wav` in `dir`.
fn truncated_wav(dir: &std::path::Path) -> std::path::PathBuf {
    let path = dir.join("bad.wav");
    std::fs::write(&path, b"RIFF\x10\x00\x00\x00WAVEfmt ").unwrap();
    path
}

/// `lipbench generate --text TEXT --wav WAV --out OUT`, expected to refuse its input (exit 2);
/// returns its stderr.
fn generate_from_wav(text: &str, wav: &std::path::Path, out: &std::path::Path) -> String {
    let args = ["generate", "--text", text, "--wav", s(wav), "--out", s(out)];
    expect_exit(&args, 2).1
}
