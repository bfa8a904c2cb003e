//! End-to-end: `lipbench model design`, `lipbench model export --mjcf` and their bad-input
//! behaviour.

use super::common::{expect_exit, lipbench, repo, s, scratch};

#[test]
fn design_rederives_the_committed_head14_byte_for_byte() {
    // head14.toml is what its design file derives for the built-in library: the command
    // reproduces it, comments and all.
    let dir = scratch("design");
    let out = dir.join("head14.toml");
    let design = repo("models/head14.design.toml");
    let (stdout, _) = expect_exit(&["model", "design", s(&design), "--out", s(&out)], 0);
    assert!(
        stdout.contains("0 of 840 library frames clamped"),
        "{stdout}"
    );
    assert!(stdout.contains("V12_U    max tension"), "{stdout}");
    assert!(
        stdout.contains("lip_pucker             [-0.340, +0.541]"),
        "{stdout}"
    );
    let written = std::fs::read_to_string(&out).unwrap();
    let committed = std::fs::read_to_string(repo("models/head14.toml")).unwrap();
    assert!(
        written == committed,
        "models/head14.toml has drifted from its design: run `lipbench model design \
         models/head14.design.toml --out models/head14.toml` and commit it"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn design_refuses_to_overwrite_its_inputs_and_names_a_bad_field() {
    let dir = scratch("design-bad");
    let model = dir.join("m.toml");
    let design = dir.join("d.toml");
    std::fs::copy(repo("models/head14.toml"), &model).unwrap();
    std::fs::copy(repo("models/head14.design.toml"), &design).unwrap();
    let before = std::fs::read(&model).unwrap();
    for target in [&model, &design] {
        let (_, stderr) = expect_exit(
            &[
                "model",
                "design",
                s(&design),
                "--model",
                s(&model),
                "--out",
                s(target),
            ],
            2,
        );
        assert!(stderr.contains("refusing to overwrite"), "{stderr}");
    }
    assert_eq!(std::fs::read(&model).unwrap(), before);
    // A design naming an actuator the model lacks, and a channel ARKit lacks.
    let text = std::fs::read_to_string(&design).unwrap();
    let out = dir.join("out.toml");
    for (from, to, expected) in [
        (
            "actuator = \"upper_curl\"",
            "actuator = \"upper_kurl\"",
            "primes[12].actuator: the model has no actuator `upper_kurl`",
        ),
        (
            "mouthRollUpper = 1.0",
            "mouthRollUpperLip = 1.0",
            "primes[12].shares.mouthRollUpperLip",
        ),
    ] {
        std::fs::write(&design, text.replacen(from, to, 1)).unwrap();
        let (_, stderr) = expect_exit(
            &[
                "model",
                "design",
                s(&design),
                "--model",
                s(&model),
                "--out",
                s(&out),
            ],
            2,
        );
        assert!(stderr.contains(s(&design)), "{stderr}");
        assert!(stderr.contains(expected), "{stderr}");
        assert!(!out.exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The published library (`../shared/reference/visemes-hust`) reaches further than ours: the
/// design for it widens the lip servos' ranges so no frame of it is clamped, and S1–S4 then
/// play without a clamped command. Their saturation is printed against the bar (≤ 2 %):
/// it is **not** met and not asserted — the published library asks the jaw for 0.3 rad swings
/// every 100 ms on S3 (12.6 % at the jaw's 0.18 N·m current limit) and the 8 mm pulleys of the
/// lip-raise servos for 108 % of their no-load speed (the design report's sizing column), which
/// no range or offset can give; only the hardware (pulleys, torque limit) can.
#[test]
fn design_for_the_published_library_plays_s1_to_s4_without_a_clamp() {
    let published = repo("../shared/reference/visemes-hust");
    if !published.is_dir() {
        println!("skipped: {} is absent", published.display());
        return;
    }
    let dir = scratch("design-published");
    let model = dir.join("head14-hust.toml");
    let design = repo("models/head14.design.toml");
    let (stdout, _) = expect_exit(
        &[
            "model",
            "design",
            s(&design),
            "--visemes",
            s(&published),
            "--out",
            s(&model),
        ],
        0,
    );
    assert!(
        stdout.contains("0 of 840 library frames clamped"),
        "{stdout}"
    );
    let suite = dir.join("suite");
    std::fs::create_dir_all(&suite).unwrap();
    for n in 1..=4 {
        let text = std::fs::read_to_string(repo(&format!("scenarios/s{n}.toml"))).unwrap();
        let text = text
            .replace("\"audio/", &format!("\"{}/", s(&repo("scenarios/audio"))))
            .replacen(
                "\n[checks]",
                &format!(
                    "\nmodel = \"{}\"\nvisemes = \"{}\"\n\n[checks]",
                    s(&model),
                    s(&published)
                ),
                1,
            );
        std::fs::write(suite.join(format!("s{n}.toml")), text).unwrap();
    }
    let out = dir.join("runs");
    let output = lipbench(&["run", s(&suite), "--no-record", "--out", s(&out)]);
    assert!(output.status.code().is_some(), "{output:?}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let runs = summary["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4);
    for run in runs {
        let name = run["scenario"].as_str().unwrap();
        let checks = run["checks"].as_array().unwrap();
        let clamp = checks
            .iter()
            .filter(|c| c["key"] == "max_command_clamp")
            .map(|c| c["value"].as_f64().unwrap())
            .fold(0.0, f64::max);
        let worst = &run["worst_saturation"];
        let fraction = worst[1].as_f64().unwrap_or(0.0);
        println!(
            "{name}: clamped {clamp:.4}, worst saturation {} {:.1} % ({})",
            worst[0],
            100.0 * fraction,
            if fraction <= 0.02 {
                "bar met"
            } else {
                "bar missed"
            }
        );
        assert_eq!(clamp, 0.0, "{name}: a command was clamped");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn export_writes_the_mjcf_of_the_built_in_model() {
    let dir = scratch("mjcf");
    let out = dir.join("head14.xml");
    let (stdout, _) = expect_exit(&["model", "export", "--mjcf", "--out", s(&out)], 0);
    assert!(stdout.contains("head14"), "{stdout}");
    let xml = std::fs::read_to_string(&out).unwrap();
    let model = sim::model::HeadModel::embedded_default().unwrap();
    let expected = sim::mjcf::to_mjcf(&model, &sim::mjcf::MjcfOptions::default()).unwrap();
    assert_eq!(xml, expected);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn export_refuses_to_overwrite_its_model_and_names_an_unexpressible_field() {
    let dir = scratch("mjcf-bad");
    let model = dir.join("m.toml");
    std::fs::copy(repo("models/head14.toml"), &model).unwrap();
    let (_, stderr) = expect_exit(
        &[
            "model",
            "export",
            "--mjcf",
            "--model",
            s(&model),
            "--out",
            s(&model),
        ],
        2,
    );
    assert!(stderr.contains("refusing to overwrite"), "{stderr}");
    let text = std::fs::read_to_string(&model).unwrap();
    let edited = text.replacen(
        "routing_point_m = [-0.008, 0.0, -0.009]\npulley_radius_m = 0.018",
        "routing_point_m = [-0.008, 0.0, -0.009]\npulley_radius_m = 0.017",
        1,
    );
    assert_ne!(edited, text);
    std::fs::write(&model, edited).unwrap();
    let (_, stderr) = expect_exit(
        &[
            "model",
            "export",
            "--mjcf",
            "--model",
            s(&model),
            "--out",
            s(&dir.join("m.xml")),
        ],
        2,
    );
    assert!(stderr.contains("cables[11].pulley_radius_m"), "{stderr}");
    assert!(!dir.join("m.xml").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
