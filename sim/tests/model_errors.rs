//! Model files: every problem is an error naming the file, the field path and what is expected.

mod common;

use sim::model::{EMBEDDED_DEFAULT_TOML, HeadModel, ModelError};

/// Applies `edits` to the default model and checks the error message contains `expected`.
fn check(edits: &[(&str, &str)], expected: &str) {
    let text = common::edited(EMBEDDED_DEFAULT_TOML, edits);
    match HeadModel::from_toml_str("models/x.toml", &text) {
        Ok(_) => panic!("expected an error containing `{expected}`"),
        Err(e) => {
            let message = e.to_string();
            assert!(message.starts_with("models/x.toml: "), "{message}");
            assert!(
                message.contains(expected),
                "expected `{expected}` in: {message}"
            );
        }
    }
}

const FIRST_STALL: &str = "stall_torque_nm = 0.52";

#[test]
fn the_default_and_the_test_rig_load() {
    let m = HeadModel::embedded_default().unwrap();
    assert_eq!(m.actuators().len(), 14);
    assert_eq!(m.anchors().len(), 12);
    assert_eq!(m.cables().len(), 14);
    assert!((m.four_bar().kinematics.horn_length_m - 0.018).abs() < 1e-12);
    HeadModel::from_toml_str("jaw_only.toml", common::jaw_only_toml()).unwrap();
}

#[test]
fn out_of_range_values_name_the_field() {
    check(
        &[(FIRST_STALL, "stall_torque_nm = -0.5")],
        "models/x.toml: actuators[0].stall_torque_nm: must be > 0, got -0.5",
    );
    check(
        &[("mass_kg = 0.15", "mass_kg = nan")],
        "jaw.mass_kg: must be a finite number, got NaN",
    );
    check(
        &[(
            "hinge_position_m = [0.0, 0.025, -0.075]",
            "hinge_position_m = [0.0, inf, -0.075]",
        )],
        "jaw.hinge_position_m[1]: must be a finite number",
    );
    check(
        &[("pulley_radius_m = 0.016", "pulley_radius_m = 0.0")],
        "cables[0].pulley_radius_m: must be > 0, got 0",
    );
    check(
        &[("torque_limit_nm = 0.18", "torque_limit_nm = 0.6")],
        "actuators[0].torque_limit_nm: 0.6 N·m is above the stall torque 0.52 N·m",
    );
    check(
        &[("torque_limit_nm = 0.18", "torque_limit_nm = 0.0")],
        "actuators[0].torque_limit_nm: must be > 0, got 0",
    );
    check(
        &[("command_lead_s = 0.0293", "command_lead_s = -0.01")],
        "actuators[0].command_lead_s: must be ≥ 0, got -0.01",
    );
}

#[test]
fn wrong_units_name_the_expected_field() {
    check(
        &[(FIRST_STALL, "stall_torque_kgcm = 5.3")],
        "actuators[0].stall_torque_kgcm: wrong unit: this format has no field `stall_torque_kgcm`; give the value as `stall_torque_nm` (in N·m)",
    );
    check(
        &[("mass_kg = 0.15", "mass_g = 150")],
        "jaw.mass_g: wrong unit",
    );
    check(
        &[("no_load_speed_rad_s = 10.9", "no_load_speed_rpm = 104")],
        "give the value as `no_load_speed_rad_s` (in rad/s)",
    );
    check(
        &[("latency_s = 0.004", "latency_ms = 4")],
        "actuators[0].latency_ms: wrong unit",
    );
}

#[test]
fn typos_and_unknown_fields_are_errors() {
    check(
        &[(FIRST_STALL, "stall_torqe_nm = 0.52")],
        "actuators[0].stall_torqe_nm: unknown field `stall_torqe_nm`; did you mean `stall_torque_nm`?",
    );
    check(
        &[(
            "format_version = 1",
            "format_version = 1\ncolour = \"blue\"",
        )],
        "colour: unknown field",
    );
    check(
        &[(
            "weights = { jawOpen = 1.0000 }",
            "weights = { jawOpn = 1.0000 }",
        )],
        "retargeting.rows[0].weights.jawOpn: `jawOpn` is not an ARKit lip blendshape; did you mean `jawOpen`?",
    );
    check(
        &[("mass_kg = 0.15", "mass_kg = \"heavy\"")],
        "jaw.mass_kg: invalid type: string \"heavy\", expected f64",
    );
}

#[test]
fn missing_references_name_the_field() {
    check(
        &[(
            "actuator = \"corner_pull_left\"\nanchor",
            "actuator = \"corner_pul_left\"\nanchor",
        )],
        "cables[0].actuator: no actuator named `corner_pul_left`",
    );
    check(
        &[(
            "actuator = \"jaw\"\nservo_position_m",
            "actuator = \"mandible\"\nservo_position_m",
        )],
        "jaw.four_bar.actuator: no actuator named `mandible`",
    );
    check(
        &[("anchor = \"corner_left\"", "anchor = \"corner_lft\"")],
        "cables[0].anchor: no anchor named `corner_lft`",
    );
    check(
        &[(
            "[[retargeting.rows]]\nactuator = \"jaw\"",
            "[[retargeting.rows]]\nactuator = \"chin\"",
        )],
        "retargeting.rows[0].actuator: no actuator named `chin`",
    );
}

#[test]
fn an_inconsistent_retargeting_map_is_an_error() {
    // A row missing for one actuator.
    let text = EMBEDDED_DEFAULT_TOML;
    let start = text
        .find("[[retargeting.rows]]\nactuator = \"lower_raise\"")
        .unwrap();
    let truncated = &text[..start];
    let e = HeadModel::from_toml_str("models/x.toml", truncated).unwrap_err();
    assert_eq!(e.path(), "retargeting.rows");
    assert!(
        e.to_string()
            .contains("no row for actuator `lower_raise` (actuators[13])"),
        "{e}"
    );
    // A dense W with the wrong shape.
    let rows_start = text.find("[[retargeting.rows]]").unwrap();
    let dense = |rows: usize, cols: usize| {
        let row = format!("[{}]", vec!["0.0"; cols].join(", "));
        format!(
            "{}w = [{}]\n",
            &text[..rows_start],
            vec![row; rows].join(", ")
        )
    };
    let e = HeadModel::from_toml_str("models/x.toml", &dense(13, 27)).unwrap_err();
    assert!(
        e.to_string()
            .contains("retargeting.w: has 13 rows; expected 14"),
        "{e}"
    );
    let e = HeadModel::from_toml_str("models/x.toml", &dense(14, 26)).unwrap_err();
    assert!(
        e.to_string()
            .contains("retargeting.w[0]: has 26 columns; expected 27"),
        "{e}"
    );
    assert!(HeadModel::from_toml_str("models/x.toml", &dense(14, 27)).is_ok());
    // Both forms at once.
    let both = format!("{}w = []\n{}", &text[..rows_start], &text[rows_start..]);
    assert!(
        HeadModel::from_toml_str("models/x.toml", &both)
            .unwrap_err()
            .to_string()
            .contains("give either `rows` or `w`")
    );
    // Two rows for one actuator.
    check(
        &[(
            "[[retargeting.rows]]\nactuator = \"corner_pull_right\"",
            "[[retargeting.rows]]\nactuator = \"corner_pull_left\"",
        )],
        "retargeting.rows[2].actuator: actuator `corner_pull_left` already has a row",
    );
}

#[test]
fn inconsistent_mechanics_are_errors() {
    check(
        &[(
            "travel_min_rad = -0.08\ntravel_max_rad = 1.0",
            "travel_min_rad = 1.0\ntravel_max_rad = -0.08",
        )],
        "actuators[0].travel_min_rad: inverted range: travel_min_rad = 1 must be < travel_max_rad = -0.08",
    );
    check(
        &[("command_max_rad = 0.875", "command_max_rad = 1.5")],
        "actuators[0].command_max_rad: 1.5 rad lies outside the travel",
    );
    check(
        &[("travel_max_rad = 0.42", "travel_max_rad = 0.3")],
        "jaw.four_bar: at servo angle",
    );
    check(
        &[(
            "horn_attachment_m = [0.045, 0.015, -0.032]",
            "horn_attachment_m = [0.055, 0.015, -0.050]",
        )],
        "jaw.four_bar.horn_attachment_m: lies on the servo axis",
    );
    check(
        &[("name = \"upper_center\"", "name = \"corner_left\"")],
        "anchors[6].name: `corner_left` is already the name of anchors[3]",
    );
    check(
        &[("body = \"skull\"", "body = \"cheek\"")],
        "anchors[0].body: `cheek` is not a body; use \"skull\" or \"jaw\"",
    );
    // A pulley that would wind the anchor into the sheath at the end of travel.
    check(
        &[(
            "routing_point_m = [0.0, 0.001, -0.009]\npulley_radius_m = 0.008",
            "routing_point_m = [0.0, 0.001, -0.009]\npulley_radius_m = 0.016",
        )],
        "cables[12].pulley_radius_m: at actuators[12].travel_max_rad = 0.76 rad",
    );
    check(
        &[("format_version = 1", "format_version = 2")],
        "format_version: this program reads format version 1",
    );
}

#[test]
fn syntax_errors_give_line_and_column() {
    let text = common::edited(
        EMBEDDED_DEFAULT_TOML,
        &[("mass_kg = 0.15", "mass_kg = = 0.15")],
    );
    match HeadModel::from_toml_str("models/x.toml", &text) {
        Err(ModelError::Syntax { line, column, .. }) => {
            let expected = EMBEDDED_DEFAULT_TOML
                [..EMBEDDED_DEFAULT_TOML.find("mass_kg = 0.15").unwrap()]
                .matches('\n')
                .count()
                + 1;
            assert_eq!(line, expected);
            assert!(column > 1);
        }
        other => panic!("expected a syntax error, got {other:?}"),
    }
}

#[test]
fn retargeting_rows_drive_their_prime_movers() {
    use lipcore::blendshape::{Channel, Pose};
    let m = HeadModel::embedded_default().unwrap();
    let r = m.retargeting();
    let rest = r.apply(&Pose::ZERO);
    let check_up = |channel: Channel, actuator: &str| {
        let mut p = Pose::ZERO;
        p.set(channel, 0.5);
        let i = m.actuator_index(actuator).unwrap();
        let c = r.apply(&p);
        assert!(
            c.values[i] > rest.values[i] + 0.1,
            "{channel} should pull {actuator}"
        );
    };
    check_up(Channel::JawOpen, "jaw");
    check_up(Channel::MouthSmileLeft, "corner_pull_left");
    check_up(Channel::MouthPucker, "lip_pucker");
    check_up(Channel::MouthClose, "lower_raise");
    check_up(Channel::MouthRollUpper, "upper_curl");
    // At rest every lip servo sits at 0 rad (inside its command range, so followers can pay out).
    for (a, v) in m.actuators().iter().zip(&rest.values) {
        assert!(
            a.command_to_rad(*v).abs() < 1e-3,
            "{} rests at {} rad",
            a.name,
            a.command_to_rad(*v)
        );
    }
}

/// Issue 16: a jaw `gear_ratio = 1e12` "succeeded" with the jaw at ±6.2 rad, and a jaw of
/// `mass_kg = 1e300` or `1e-300` reported "within limits". Physical quantities have documented
/// ranges (`sim::model::PHYSICAL_RANGES`); the error names the field and the range.
#[test]
fn physical_quantities_outside_their_range_name_the_field_and_the_range() {
    check(
        &[("gear_ratio = 288.35", "gear_ratio = 1e12")],
        "actuators[0].gear_ratio: 1e12 is outside the physically sensible range [1e0, 1e4]",
    );
    check(
        &[("mass_kg = 0.15", "mass_kg = 1e300")],
        "jaw.mass_kg: 1e300 kg is outside the physically sensible range [1e-5, 1e1] kg",
    );
    check(
        &[("mass_kg = 0.15", "mass_kg = 1e-300")],
        "jaw.mass_kg: 1e-300 kg is outside the physically sensible range",
    );
    check(
        &[(
            "inertia_kg_m2 = [2.5e-4, 2.0e-4, 1.5e-4]",
            "inertia_kg_m2 = [2.5e4, 2.0e4, 1.5e4]",
        )],
        "jaw.inertia_kg_m2[0]: 2.5e4 kg·m² is outside",
    );
    check(
        &[("pulley_radius_m = 0.016", "pulley_radius_m = 3.0")],
        "cables[0].pulley_radius_m: 3e0 m is outside the physically sensible range [1e-4, 1e-1] m",
    );
    // Every range holds the default model (it loads) and is a real interval.
    for (field, min, max, _) in sim::model::PHYSICAL_RANGES {
        assert!(min < max && *min >= 0.0, "{field}");
    }
}

/// Hand corrections (the paper's expert refinement): `[[retargeting.corrections]]` entries add
/// to one weight of the map the rows give; a bad entry names its field; the design and the
/// calibration rewrite the rows and keep the corrections.
#[test]
fn hand_corrections_add_to_the_rows_and_survive_a_rewrite_of_them() {
    use lipcore::blendshape::Channel;
    let corrections = "\n[[retargeting.corrections]]\nactuator = \"corner_pull_left\"\nchannel = \"mouthSmileLeft\"\nadd = 0.05\nnote = \"a broader smile than the capture gives\"\n";
    let text = format!("{EMBEDDED_DEFAULT_TOML}{corrections}");
    let base = HeadModel::embedded_default().unwrap();
    let corrected = HeadModel::from_toml_str("c.toml", &text).unwrap();
    let a = base.actuator_index("corner_pull_left").unwrap();
    let c = Channel::MouthSmileLeft.index();
    let delta = corrected.retargeting().w()[a][c] - base.retargeting().w()[a][c];
    assert!((delta - 0.05).abs() < 1e-12, "{delta}");
    // Rewriting the rows (what `model design` and `calibrate fit` do) keeps the section.
    let rows = sim::design::rows_of(base.retargeting(), base.retargeting_notes());
    let rewritten = sim::design::replace_rows("c.toml", &text, &rows).unwrap();
    assert!(rewritten.contains(corrections.trim()), "{rewritten}");
    let again = HeadModel::from_toml_str("c.toml", &rewritten).unwrap();
    assert_eq!(again.retargeting().w(), corrected.retargeting().w());
    assert_eq!(
        sim::design::replace_rows("c.toml", &rewritten, &rows).unwrap(),
        rewritten
    );
    for (from, to, expected) in [
        (
            "actuator = \"corner_pull_left\"\nchannel",
            "actuator = \"corner_pul_left\"\nchannel",
            "retargeting.corrections[0].actuator",
        ),
        (
            "channel = \"mouthSmileLeft\"",
            "channel = \"mouthSmileLef\"",
            "retargeting.corrections[0].channel",
        ),
        ("add = 0.05", "add = nan", "retargeting.corrections[0].add"),
        ("add = 0.05", "ad = 0.05", "ad"),
    ] {
        let bad = text.replacen(from, to, 1);
        assert_ne!(bad, text);
        let err = HeadModel::from_toml_str("c.toml", &bad)
            .unwrap_err()
            .to_string();
        assert!(err.contains(expected), "{err}");
    }
}
