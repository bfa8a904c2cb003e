//! End-to-end: `lipbench model export --mjcf` and its bad-input behaviour.

use super::common::{expect_exit, repo, s, scratch};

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
}
