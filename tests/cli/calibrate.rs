//! End-to-end: `lipbench calibrate plan` and `calibrate fit` on the twin, with the twin's own
//! virtual capture as the camera, and a capture or a model that does not belong to the plan.

use super::common::{expect_exit, repo, s, scratch, stand_in_capture};

#[test]
fn the_loop_runs_on_the_twin_and_refuses_what_does_not_belong_to_the_plan() {
    let dir = scratch("calibrate");
    let plan = dir.join("plan");
    let (stdout, _) = expect_exit(&["calibrate", "plan", "--no-record", "--out", s(&plan)], 0);
    assert!(stdout.contains("plan: 67 holds"), "{stdout}");
    for file in [
        "plan.json",
        "plan.md",
        "blendshapes.csv",
        "commands.csv",
        "achieved.csv",
    ] {
        assert!(plan.join(file).is_file(), "{file} missing: {stdout}");
    }
    // The twin's own face as the capture: the fit writes a valid model and its reports, and
    // leaves every other line of the model as it was.
    let out = dir.join("head14-cal.toml");
    let (stdout, _) = expect_exit(
        &[
            "calibrate",
            "fit",
            "--plan",
            s(&plan),
            "--capture",
            s(&plan.join("achieved.csv")),
            "--out",
            s(&out),
        ],
        0,
    );
    assert!(stdout.contains("aligned"), "{stdout}");
    assert!(stdout.contains("67 of 67 holds"), "{stdout}");
    let written = std::fs::read_to_string(&out).unwrap();
    let model = sim::model::HeadModel::from_toml_str("cal", &written).unwrap();
    let committed = std::fs::read_to_string(repo("models/head14.toml")).unwrap();
    let head = |t: &str| t[..t.find("[[retargeting.rows]]").unwrap()].to_string();
    assert_eq!(head(&written), head(&committed));
    assert_ne!(
        model.retargeting().w(),
        sim::model::HeadModel::embedded_default()
            .unwrap()
            .retargeting()
            .w()
    );
    for ext in ["md", "json", "svg"] {
        let report = dir.join(format!("head14-cal.calibration.{ext}"));
        assert!(report.is_file(), "{}", report.display());
    }
    let md = std::fs::read_to_string(dir.join("head14-cal.calibration.md")).unwrap();
    assert!(md.contains("| jawOpen |"), "{md}");
    // Regression: a calibrated map once put the jaw's rest command below its range, a clamp at
    // every pause. The calibrated head speaks S1 with no clamped command.
    let scenario = super::common::scenario(
        &dir,
        "s1-calibrated",
        &format!(
            "model = \"{}\"\n[checks]\nmax_command_clamp = 0.0\n",
            s(&out)
        ),
    );
    let (stdout, _) = expect_exit(
        &[
            "run",
            s(&scenario),
            "--no-record",
            "--out",
            s(&dir.join("runs")),
        ],
        0,
    );
    assert!(stdout.contains("as expected"), "{stdout}");

    // A capture of something else: refused, nothing written.
    let other = stand_in_capture(&dir, "s1", "一个大西瓜");
    let refused = dir.join("refused.toml");
    let (_, stderr) = expect_exit(
        &[
            "calibrate",
            "fit",
            "--plan",
            s(&plan),
            "--capture",
            s(&other),
            "--out",
            s(&refused),
        ],
        2,
    );
    assert!(stderr.contains("does not match the plan"), "{stderr}");
    assert!(!refused.exists());

    // Another model than the plan was played with: refused, naming the hold.
    let (_, stderr) = expect_exit(
        &[
            "calibrate",
            "fit",
            "--model",
            s(&out),
            "--plan",
            s(&plan),
            "--capture",
            s(&plan.join("achieved.csv")),
            "--out",
            s(&refused),
        ],
        2,
    );
    assert!(
        stderr.contains("sends other commands than the plan held"),
        "{stderr}"
    );
    assert!(!refused.exists());

    // The output may not replace an input.
    let (_, stderr) = expect_exit(
        &[
            "calibrate",
            "fit",
            "--plan",
            s(&plan),
            "--capture",
            s(&plan.join("achieved.csv")),
            "--out",
            s(&plan.join("achieved.csv")),
        ],
        2,
    );
    assert!(stderr.contains("refusing to overwrite"), "{stderr}");
    // A plan directory without a plan.
    let (_, stderr) = expect_exit(
        &[
            "calibrate",
            "fit",
            "--plan",
            s(&dir),
            "--capture",
            s(&other),
            "--out",
            s(&refused),
        ],
        2,
    );
    assert!(stderr.contains("plan.json"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}
