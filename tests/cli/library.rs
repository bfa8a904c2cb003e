//! End to end: `lipbench visemes plot|check` and `lipbench compare`, as a user runs them.

use super::common::{lipbench, scratch, text};
use std::path::{Path, PathBuf};

use lipcore::blendshape::{Channel, Pose};
use lipcore::livelink;
use lipcore::trajectory::Trajectory;

fn ours() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("visemes")
}

#[test]
fn visemes_plot_writes_an_svg_of_the_built_in_or_a_given_library() {
    let dir = scratch("plot");
    let out = dir.join("sub/ours.svg");
    let run = lipbench(&["visemes", "plot", "--out", out.to_str().unwrap()]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("V14_AI") && svg.contains("jawOpen"));
    let out2 = dir.join("dir.svg");
    let run = lipbench(&[
        "visemes",
        "plot",
        ours().to_str().unwrap(),
        "--out",
        out2.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    assert!(std::fs::read_to_string(&out2).unwrap().contains("V8_A"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn visemes_check_reports_findings_with_exit_1_and_errors_with_exit_2() {
    let run = lipbench(&["visemes", "check"]);
    assert_eq!(run.status.code(), Some(0), "{}", text(&run.stderr));
    assert!(text(&run.stdout).contains("no warnings"));

    // Our CSVs plus a stray one: loads, with a warning naming it.
    let dir = scratch("check");
    for entry in std::fs::read_dir(ours()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "csv") {
            std::fs::copy(&path, dir.join(path.file_name().unwrap())).unwrap();
        }
    }
    std::fs::write(dir.join("V8_A copy.csv"), "x").unwrap();
    let run = lipbench(&["visemes", "check", dir.to_str().unwrap()]);
    assert_eq!(run.status.code(), Some(1));
    let stdout = text(&run.stdout);
    assert!(
        stdout.contains("V8_A copy.csv: not a viseme file name"),
        "{stdout}"
    );

    // A missing viseme: exit 2, naming it and the directory.
    std::fs::remove_file(dir.join("V5_JQX.csv")).unwrap();
    let run = lipbench(&["visemes", "check", dir.to_str().unwrap()]);
    assert_eq!(run.status.code(), Some(2));
    let stderr = text(&run.stderr);
    assert!(stderr.contains("missing V5_JQX.csv") && stderr.contains(dir.to_str().unwrap()));
    std::fs::remove_dir_all(&dir).unwrap();
}

fn wave(n: usize, delay_frames: f64) -> Trajectory {
    let mut t = Trajectory::new(60.0);
    for i in 0..n {
        let x = (i as f64 - delay_frames) / 60.0;
        let mut p = Pose::ZERO;
        p.set(Channel::JawOpen, 0.4 + 0.3 * (7.0 * x).sin());
        p.set(Channel::MouthFunnel, 0.3 + 0.2 * (3.1 * x).cos());
        p.set(Channel::MouthSmileLeft, 0.3 + 0.1 * (11.0 * x).sin());
        t.frames.push(p);
    }
    t
}

#[test]
fn compare_prints_a_table_or_json_and_finds_the_lag() {
    let dir = scratch("compare");
    let (generated, capture) = (dir.join("gen.csv"), dir.join("cap.csv"));
    std::fs::write(&generated, livelink::write(&wave(240, 0.0))).unwrap();
    std::fs::write(&capture, livelink::write(&wave(240, 6.0))).unwrap();
    let (g, c) = (generated.to_str().unwrap(), capture.to_str().unwrap());

    let run = lipbench(&["compare", g, c]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    let table = text(&run.stdout);
    assert!(
        table.contains("lag +100.0 ms (the capture moves later)"),
        "{table}"
    );
    assert!(table.contains("* jawOpen"));

    let run = lipbench(&["compare", g, c, "--json", "--max-lag-ms", "0"]);
    assert!(run.status.success());
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(json["lag_ms"], 0.0);
    assert_eq!(json["generated"], g);
    assert!(json["jaw_open"]["pcc"].as_f64().unwrap() < 0.99);
    assert!(
        json["channels"][0]["pcc"].is_null(),
        "jawForward never moves"
    );

    // A bad file: exit 2, named.
    std::fs::write(dir.join("bad.csv"), "Timecode,JawOpen\n00:00:00:00,nan\n").unwrap();
    let bad = dir.join("bad.csv");
    let run = lipbench(&["compare", bad.to_str().unwrap(), c]);
    assert_eq!(run.status.code(), Some(2));
    assert!(
        text(&run.stderr).contains("bad.csv"),
        "{}",
        text(&run.stderr)
    );
    let run = lipbench(&["compare", g, dir.join("absent.csv").to_str().unwrap()]);
    assert_eq!(run.status.code(), Some(2));
    assert!(text(&run.stderr).contains("absent.csv"));
    std::fs::remove_dir_all(&dir).unwrap();
}

use lipcore_testkit::synthetic;

/// Writes one synthetic raw capture per viseme of our library into `dir` (fixed, moderate
/// settings) and returns their paths.
fn raw_captures(dir: &Path, seconds: f64) -> Vec<PathBuf> {
    std::fs::create_dir_all(dir).unwrap();
    let library = lipcore::library::VisemeLibrary::embedded().unwrap();
    let mut rng = synthetic::Rng(5);
    let settings = synthetic::Settings {
        seconds,
        rate_hz: 30,
        duration: (0.8, 1.3),
        amplitude: (0.85, 1.15),
        gap: (0.4, 0.9),
        transition: (0.0, 0.05),
        noise: 0.006,
        tremor: 0.004,
        tremor_hz: (3.0, 9.0),
        lost_per_min: 3.0,
        lost_frames: (1, 12),
        rest_jitter: 0.005,
        start_s: 86_400.0 - 5.0,
        arkit_52: false,
        capital_s: true,
    };
    lipcore::viseme::VisemeId::ALL
        .into_iter()
        .map(|id| {
            let path = dir.join(format!("{}_take1.csv", id.name()));
            let text = synthetic::make_capture(
                library.viseme(id).frames(),
                &library.rest(),
                &settings,
                &mut rng,
            );
            std::fs::write(&path, text).unwrap();
            path
        })
        .collect()
}

#[test]
fn visemes_build_makes_a_library_that_loads_with_its_report_and_plots() {
    let dir = scratch("build");
    let captures = raw_captures(&dir.join("raw"), 25.0);
    let out = dir.join("lib");
    let mut args = vec!["visemes", "build"];
    args.extend(captures.iter().map(|p| p.to_str().unwrap()));
    args.extend([
        "--out",
        out.to_str().unwrap(),
        "--set",
        "library.lowpass_hz=10",
    ]);
    let run = lipbench(&args);
    let stderr = text(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(
        stderr.contains("tracking lost"),
        "gap warnings are shown: {stderr}"
    );
    for id in lipcore::viseme::VisemeId::ALL {
        let csv = std::fs::read_to_string(out.join(id.file_name())).unwrap();
        assert_eq!(csv.lines().count(), 61, "{id}: header + 60 frames");
        assert_eq!(csv.lines().next().unwrap().split(',').count(), 63);
        let svg = std::fs::read_to_string(out.join(format!("{}.svg", id.name()))).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("fused mean"));
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("build.json")).unwrap()).unwrap();
    assert_eq!(json["config"]["lowpass_hz"], 10.0);
    assert_eq!(json["visemes"].as_array().unwrap().len(), 14);
    let v8 = &json["visemes"][7];
    assert_eq!(v8["viseme"], "V8_A");
    assert!(v8["kept"].as_u64().unwrap() >= 5, "{v8}");
    assert!(v8["spread"].as_array().unwrap().len() == 27);
    let md = std::fs::read_to_string(out.join("build.md")).unwrap();
    assert!(md.contains("| V8_A |") && md.contains("![V8_A](V8_A.svg)"));

    // `visemes check` passes on the result, and generation loads it with --visemes.
    let run = lipbench(&["visemes", "check", out.to_str().unwrap()]);
    assert_eq!(run.status.code(), Some(0), "{}", text(&run.stdout));

    // --frames, and a manifest mapping a time range of one file.
    let manifest = dir.join("raw/manifest.toml");
    let mut toml = String::new();
    for (id, path) in lipcore::viseme::VisemeId::ALL.into_iter().zip(&captures) {
        toml.push_str(&format!(
            "[[take]]\nfile = \"{}\"\nviseme = \"{}\"\nstart_s = 0.0\nend_s = 20.0\n",
            path.file_name().unwrap().to_str().unwrap(),
            id.name()
        ));
    }
    std::fs::write(&manifest, toml).unwrap();
    let out2 = dir.join("lib30");
    let run = lipbench(&[
        "visemes",
        "build",
        "--manifest",
        manifest.to_str().unwrap(),
        "--out",
        out2.to_str().unwrap(),
        "--frames",
        "30",
    ]);
    assert!(run.status.success(), "{}", text(&run.stderr));
    let csv = std::fs::read_to_string(out2.join("V8_A.csv")).unwrap();
    assert_eq!(csv.lines().count(), 31);
    let report = std::fs::read_to_string(out2.join("build.json")).unwrap();
    assert!(
        report.contains("[0 s – 20 s]"),
        "ranges are named in the report"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn visemes_build_errors_name_the_file_or_the_viseme() {
    let dir = scratch("build-errors");
    let captures = raw_captures(&dir, 4.0);
    let out = dir.join("lib");
    let mut args = vec!["visemes", "build"];
    args.extend(captures.iter().map(|p| p.to_str().unwrap()));
    args.extend(["--out", out.to_str().unwrap()]);
    // 4 s holds about two cycles: too few for the default min_cycles = 3.
    let run = lipbench(&args);
    assert_eq!(run.status.code(), Some(2));
    let stderr = text(&run.stderr);
    assert!(
        stderr.contains("viseme V1_BPM") && stderr.contains("at least 3"),
        "{stderr}"
    );
    assert!(!out.join("V1_BPM.csv").exists(), "nothing written on error");

    // A capture named for no viseme.
    let stray = dir.join("session.csv");
    std::fs::copy(&captures[0], &stray).unwrap();
    let run = lipbench(&[
        "visemes",
        "build",
        stray.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.status.code(), Some(2));
    assert!(text(&run.stderr).contains("session.csv: cannot tell which viseme"));

    // Too few visemes.
    let run = lipbench(&[
        "visemes",
        "build",
        captures[0].to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--set",
        "library.min_cycles=1",
    ]);
    assert_eq!(run.status.code(), Some(2));
    assert!(
        text(&run.stderr).contains("no captures for V2_F"),
        "{}",
        text(&run.stderr)
    );

    // A bad parameter names the field.
    let run = lipbench(&[
        "visemes",
        "build",
        captures[0].to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--set",
        "library.dtw_band=3",
    ]);
    assert_eq!(run.status.code(), Some(2));
    assert!(
        text(&run.stderr).contains("dtw_band"),
        "{}",
        text(&run.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
