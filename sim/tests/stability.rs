//! Stability: 60 s of random (seeded) commands on every actuator gives no NaN and bounded
//! velocities; the geometry stays near the mouth.

mod common;

use lipcore::retarget::{CommandTrajectory, Commands};
use sim::config::SimConfig;
use sim::run::simulate_commands;
use sim::synthetic::rand01;

#[test]
fn sixty_seconds_of_random_commands_stay_finite_and_bounded() {
    let model = common::head14();
    let k = model.actuators().len();
    let mut state = 0x5EED;
    let fps = 60.0;
    let frames = 60 * 60 + 1;
    // Each actuator jumps to a random target at random intervals of 50–400 ms: harsher than
    // speech (steps, antagonists fighting, stops hit).
    let mut targets = vec![0.4; k];
    let mut next = vec![0usize; k];
    let mut out = Vec::with_capacity(frames);
    for i in 0..frames {
        for a in 0..k {
            if i >= next[a] {
                targets[a] = rand01(&mut state);
                next[a] = i + 3 + (rand01(&mut state) * 21.0) as usize;
            }
        }
        out.push(Commands {
            values: targets.clone(),
            unclamped: targets.clone(),
            clamped: vec![false; k],
        });
    }
    let commands = CommandTrajectory {
        frame_rate_hz: fps,
        start_s: 0.0,
        frames: out,
    };
    let run = simulate_commands(&model, &commands, &SimConfig::default()).unwrap();
    assert_eq!(run.frames.len(), frames);
    for (a, report) in model.actuators().iter().zip(&run.report.actuators) {
        // Speeds stay bounded. Random commands make antagonists fight, and a servo winding a
        // small pulley can backdrive one on a larger pulley past its no-load speed (it is braked
        // at stall torque, no more), so the bound is a few times ω₀, not ω₀.
        assert!(
            report.peaks.speed_rad_s.value < 3.0 * a.no_load_speed_rad_s,
            "{}: {:?}",
            a.name,
            report.peaks.speed_rad_s
        );
        assert!(report.peaks.torque_nm.value <= a.stall_torque_nm + 1e-9);
        assert!(report.tracking.rms_error_rad.is_finite());
    }
    for frame in &run.frames {
        for (p, rest) in frame.geometry.anchors_m.iter().zip(model.anchors()) {
            let d = ((p[0] - rest.rest_position_m.x).powi(2)
                + (p[1] - rest.rest_position_m.y).powi(2)
                + (p[2] - rest.rest_position_m.z).powi(2))
            .sqrt();
            assert!(
                d < 0.05,
                "anchor {} {d} m from rest at {} s",
                rest.name,
                frame.time_s
            );
        }
        for c in &frame.cables {
            assert!(c.tension_n.is_finite());
        }
        assert!(frame.jaw_angle_rad.is_finite());
    }
    assert!(
        run.achieved
            .frames
            .iter()
            .all(|p| p.0.iter().all(|v| v.is_finite()))
    );
}

/// What each frame asked of each actuator comes from the run's commands, in radians exactly as
/// the actuator converts it (the frames no longer repeat it), and nothing past the ends.
#[test]
fn frame_commands_are_the_commands_in_radians() {
    let model = common::head14();
    let k = model.actuators().len();
    let frames: Vec<Commands> = (0..30)
        .map(|i| {
            let values: Vec<f64> = (0..k).map(|a| ((i + a) % 7) as f64 / 7.0).collect();
            let unclamped = values.iter().map(|v| v * 1.5 - 0.2).collect();
            Commands {
                values,
                unclamped,
                clamped: vec![false; k],
            }
        })
        .collect();
    let commands = CommandTrajectory {
        frame_rate_hz: 60.0,
        start_s: 0.0,
        frames,
    };
    let run = simulate_commands(&model, &commands, &SimConfig::default()).unwrap();
    for (i, frame) in commands.frames.iter().enumerate() {
        for (a, actuator) in model.actuators().iter().enumerate() {
            let c = run.frame_command(i, a).unwrap();
            assert_eq!(c.command.to_bits(), frame.values[a].to_bits());
            assert_eq!(c.command_unclamped.to_bits(), frame.unclamped[a].to_bits());
            assert_eq!(
                c.command_rad.to_bits(),
                actuator.command_to_rad(frame.values[a]).to_bits()
            );
        }
    }
    assert_eq!(run.frame_command(commands.frames.len(), 0), None);
    assert_eq!(run.frame_command(0, k), None);
}
