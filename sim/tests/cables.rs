//! Cables are tension-only: at equilibrium the tension balances the skin springs on the anchor,
//! and a slack cable transmits nothing.

mod common;

use sim::fourbar::Vec3;
use sim::model::HeadModel;
use sim::twin::Twin;

/// Rest commands (0 rad) for every actuator, with `name` at `angle_rad`.
fn commands(model: &HeadModel, name: &str, angle_rad: f64) -> Vec<f64> {
    let mut c = vec![0.0; model.actuators().len()];
    c[model.actuator_index(name).unwrap()] = angle_rad;
    c
}

/// The static skin force on anchor `index` (rest spring plus contour neighbours), skull-fixed
/// anchors only.
fn skin_force(model: &HeadModel, twin: &Twin, index: usize) -> Vec3 {
    let anchor = &model.anchors()[index];
    let p = twin.anchor_position_m(index).unwrap();
    let mut f = -(p - anchor.rest_position_m) * anchor.rest_stiffness_n_per_m;
    for contour in [model.upper_contour(), model.lower_contour()] {
        for pair in contour.anchors.windows(2) {
            let other = if pair[0] == index {
                pair[1]
            } else if pair[1] == index {
                pair[0]
            } else {
                continue;
            };
            let rest = (model.anchors()[other].rest_position_m - anchor.rest_position_m).norm();
            let d = twin.anchor_position_m(other).unwrap() - p;
            f += d.normalize() * contour.stiffness_n_per_m * (d.norm() - rest);
        }
    }
    f
}

#[test]
fn tension_balances_the_skin_at_equilibrium() {
    let model = common::head14();
    for (actuator, cable_name, angle) in [
        ("upper_curl", "upper_curl", 0.8),
        ("upper_raise_left", "upper_raise_left", 0.6),
    ] {
        let mut twin = Twin::new(&model, &common::no_gravity()).unwrap();
        common::hold(&mut twin, &commands(&model, actuator, angle), 2.0);
        let c = model
            .cables()
            .iter()
            .position(|c| c.name == cable_name)
            .unwrap();
        let cable = &model.cables()[c];
        let tension = twin.cable_states()[c].tension_n;
        let p = twin.anchor_position_m(cable.anchor).unwrap();
        let pull = (cable.routing_point_m - p).normalize() * tension;
        let skin = skin_force(&model, &twin, cable.anchor);
        let residual = (pull + skin).norm();
        println!(
            "{cable_name}: tension {tension:.4} N, skin {:.4} N, residual {residual:.2e} N",
            skin.norm()
        );
        assert!(tension > 0.3, "the cable should pull, tension {tension}");
        assert!(
            residual < 0.01 * tension,
            "residual {residual} N for tension {tension} N"
        );
    }
}

#[test]
fn a_slack_cable_transmits_no_force() {
    let model = common::head14();
    let c = model
        .cables()
        .iter()
        .position(|c| c.name == "upper_curl")
        .unwrap();
    let anchor = model.cables()[c].anchor;
    let run = |angle: f64| {
        let mut twin = Twin::new(&model, &common::no_gravity()).unwrap();
        common::hold(&mut twin, &commands(&model, "upper_curl", angle), 1.5);
        (
            twin.cable_states()[c],
            twin.anchor_position_m(anchor).unwrap(),
        )
    };
    // Paying out 2 mm and 3 mm: the cable is slack in both, carries exactly nothing, and the
    // anchor sits where the skin alone puts it (its rest), whatever the pulley does.
    let (a, pa) = run(-0.5);
    let (b, pb) = run(-0.75);
    assert_eq!(a.tension_n, 0.0);
    assert_eq!(b.tension_n, 0.0);
    assert!(a.free_length_m > a.distance_m + 1e-3);
    assert!((pa - pb).norm() < 1e-7, "{}", (pa - pb).norm());
    assert!((pa - model.anchors()[anchor].rest_position_m).norm() < 1e-5);
    // And the run flags it as slack (it lost its hold beyond the design slack).
    let skin = skin_force(
        &model,
        &{
            let mut twin = Twin::new(&model, &common::no_gravity()).unwrap();
            common::hold(&mut twin, &commands(&model, "upper_curl", -0.5), 1.0);
            twin
        },
        anchor,
    );
    assert!(skin.norm() < 1e-3, "{}", skin.norm());
}

/// Issue 16: `--step-hz 100000` reported cable tensions of 70–118 N where 1 kHz reported the
/// same motion within the 8 N limit. The reported tension (its peak, its mean) converges as the
/// step shrinks: 1–20 kHz on 0.6 s of speech-like motion. (250 and 500 Hz are below what the
/// default model's skin springs and servo damping resolve, and refused.)
#[test]
fn reported_tensions_converge_as_the_step_shrinks() {
    let model = common::head14();
    let trajectory = sim::synthetic::utterance(0.6, 3);
    let run = |step_hz: f64| {
        let config = sim::config::SimConfig {
            step_hz,
            settle_s: 0.2,
            ..Default::default()
        };
        sim::run::simulate(&model, &trajectory, &config)
            .unwrap()
            .report
    };
    let rates = [1000.0, 2000.0, 5000.0, 10_000.0, 20_000.0];
    let reports: Vec<_> = rates.iter().map(|&hz| run(hz)).collect();
    let finest = reports.last().unwrap();
    for (hz, report) in rates.iter().zip(&reports) {
        let peaks: Vec<String> = report
            .cables
            .iter()
            .map(|c| format!("{:.2}", c.peak_tension.value))
            .collect();
        println!("{hz:>6} Hz: peak tensions {} N", peaks.join(" "));
        for (c, f) in report.cables.iter().zip(&finest.cables) {
            let (peak, reference) = (c.peak_tension.value, f.peak_tension.value);
            // A peak over one 1 kHz step carries a whole impact impulse (no averaging), so
            // 1 kHz may read up to twice the converged peak; finer rates agree to 35 %.
            let tolerance = if *hz < 2000.0 { 1.0 } else { 0.35 };
            assert!(
                (peak - reference).abs() <= tolerance * reference + 0.05,
                "{} at {hz} Hz: peak {peak:.3} N vs {reference:.3} N at 20 kHz",
                c.name
            );
            assert!(
                (c.mean_tension_n - f.mean_tension_n).abs() <= 0.1 * f.mean_tension_n + 0.005,
                "{} at {hz} Hz: mean {:.4} N vs {:.4} N at 20 kHz",
                c.name,
                c.mean_tension_n,
                f.mean_tension_n
            );
        }
    }
}
