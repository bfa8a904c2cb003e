//! A command that must saturate is reported saturated; a gentle one is not.

mod common;

use std::f64::consts::TAU;

use sim::config::SimConfig;
use sim::report::Limit;
use sim::run::simulate;

#[test]
fn jaw_open_close_at_8_hz_full_travel_saturates() {
    let model = common::head14();
    let trajectory = common::jaw_trajectory(3.0, |t| 0.5 - 0.5 * (TAU * 8.0 * t).cos());
    let run = simulate(&model, &trajectory, &SimConfig::default()).unwrap();
    let jaw = &run.report.actuators[model.jaw_actuator()];
    println!(
        "8 Hz: {:?} longest {:?}",
        jaw.fractions,
        jaw.longest[Limit::Torque]
    );
    assert!(jaw.fractions[Limit::Torque] > 0.3, "{:?}", jaw.fractions);
    assert!(jaw.saturated());
    assert!(!jaw.episodes[Limit::Torque].is_empty());
    // The mechanism cannot follow: after the first second the jaw swings through well under
    // half of the commanded 0.35 rad (the servo's current limit caps its acceleration far
    // below the (2π·8 Hz)²·0.175 rad ≈ 440 rad/s² this asks for).
    let swing = run
        .frames
        .iter()
        .filter(|f| f.time_s >= 1.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), f| {
            (lo.min(f.jaw_angle_rad), hi.max(f.jaw_angle_rad))
        });
    println!("jaw swing after 1 s: {:.3}–{:.3} rad", swing.0, swing.1);
    assert!(swing.1 - swing.0 < 0.5 * 0.35, "{swing:?}");
    assert!(
        run.frames
            .iter()
            .any(|f| f.actuators[model.jaw_actuator()].flags[Limit::Torque])
    );
    assert!(jaw.peaks.utilisation.value >= 1.0 - 1e-12);
}

#[test]
fn a_gentle_jaw_motion_is_not_saturated() {
    let model = common::head14();
    let trajectory = common::jaw_trajectory(4.0, |t| 0.15 + 0.1 * (TAU * 0.5 * t).sin());
    let run = simulate(&model, &trajectory, &SimConfig::default()).unwrap();
    for a in &run.report.actuators {
        assert!(!a.saturated(), "{}: {:?}", a.name, a.fractions);
        assert!(
            a.peaks.utilisation.value < 0.5,
            "{}: {:?}",
            a.name,
            a.peaks.utilisation
        );
    }
    for c in &run.report.cables {
        assert_eq!(c.fractions[Limit::CableSlack], 0.0, "{}", c.name);
        assert_eq!(c.fractions[Limit::CableOverTension], 0.0, "{}", c.name);
    }
    let jaw = &run.report.actuators[model.jaw_actuator()];
    // It tracks: small error, a lag of tens of milliseconds.
    assert!(
        jaw.tracking.rms_error_normalised < 0.05,
        "{:?}",
        jaw.tracking
    );
    let lag = jaw.tracking.lag_ms.unwrap();
    assert!((5.0..120.0).contains(&lag), "lag {lag} ms");
}
