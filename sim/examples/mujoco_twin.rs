//! The twin's side of the MuJoCo cross-check (`tools/mujoco-check/`): runs cases on the twin
//! and writes, per case, what the check compares MuJoCo with.
//!
//! ```text
//! cargo run -p sim --example mujoco_twin -- --out DIR [--model F.toml] CASE…
//! ```
//!
//! Cases: a clip id of `scenarios/audio/index.tsv` (`s1`, `fast`, …: method D with its exact
//! timing, as `speech_check`), `random<N>` (N seconds of seeded random commands: random
//! blendshape poses held 0.15–0.6 s with minimum-jerk moves between them, retargeted through W),
//! and `hold` (the jaw rig of `sim/tests/models/jaw_only.toml` held open at four commands, with
//! the virtual-work holding torque m·g·l of each).
//!
//! Each case writes `DIR/CASE/`: `model.xml` (the MJCF export of the model it ran on),
//! `commands.csv`, `actuators.csv`, `cables.csv` (as `lipbench simulate`), `sim.json` (the
//! report), `jaw.csv` (`time_s,jaw_angle_rad` per frame) and `twin.json` (step rate, settle
//! time, interpolation, slack margin, the wall time of the run and its simulated time).
//!
//! For convergence studies the environment overrides the twin's solver settings:
//! `TWIN_PGS_ITERATIONS`, `TWIN_SUBSTEPS` and `TWIN_STEP_HZ` (the exported model's timestep
//! follows the step, so MuJoCo runs at the same step).

use sim_testkit::speech;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use lipcore::blendshape::{Channel, Pose};
use lipcore::trajectory::Trajectory;
use sim::config::SimConfig;
use sim::fourbar::{LinkMass, Vec3, static_servo_torque_nm};
use sim::mjcf::{MjcfOptions, to_mjcf};
use sim::model::HeadModel;
use sim::run::{SimRun, simulate_commands};
use sim::synthetic::rand01;

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

fn main() -> Result<()> {
    let mut model_path = None;
    let mut out = None;
    let mut cases = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--model" => model_path = Some(args.next().ok_or("--model needs a file")?),
            "--out" => out = Some(PathBuf::from(args.next().ok_or("--out needs a directory")?)),
            _ => cases.push(arg),
        }
    }
    let out = out.ok_or("--out DIR is required")?;
    let model = match &model_path {
        Some(path) => HeadModel::from_toml_str(path, &std::fs::read_to_string(path)?)?,
        None => HeadModel::embedded_default()?,
    };
    let mut config = SimConfig::default();
    if let Ok(v) = std::env::var("TWIN_PGS_ITERATIONS") {
        config.pgs_iterations = v.parse()?;
    }
    if let Ok(v) = std::env::var("TWIN_SUBSTEPS") {
        config.solver_substeps = v.parse()?;
    }
    if let Ok(v) = std::env::var("TWIN_STEP_HZ") {
        config.step_hz = v.parse()?;
    }
    for case in &cases {
        let dir = out.join(case);
        std::fs::create_dir_all(&dir)?;
        if case == "hold" {
            hold(&dir, &config)?;
        } else if case == "fight" {
            fight(&dir, &model, &config)?;
        } else if let Some(seconds) = case.strip_prefix("random") {
            let seconds: f64 = seconds.parse().map_err(|e| format!("{case}: {e}"))?;
            let trajectory = random_poses(seconds, 14);
            run_case(&dir, &model, &trajectory, &config)?;
        } else {
            let audio = speech::audio_dir().ok_or("scenarios/audio/index.tsv not found")?;
            let clip = speech::clip(&audio, case)?;
            let trajectory = speech::generate_clip(&audio, &clip)?;
            run_case(&dir, &model, &trajectory, &config)?;
        }
        println!("twin: wrote {}", dir.display());
    }
    Ok(())
}

fn write(dir: &Path, name: &str, text: &str) -> Result<()> {
    let path = dir.join(name);
    let tmp = dir.join(format!(".{name}.tmp"));
    std::fs::write(&tmp, text)?;
    std::fs::rename(&tmp, &path)?;
    Ok(())
}

/// CPU time of this thread, s (Linux `/proc/thread-self/schedstat`; `None` elsewhere): run
/// times measured on a machine shared with other jobs.
fn cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// Times `f`: (its result, wall s, CPU s — the wall time where CPU time is unavailable).
fn timed<T>(f: impl FnOnce() -> T) -> (T, f64, f64) {
    let (cpu0, started) = (cpu_s(), Instant::now());
    let out = f();
    let wall = started.elapsed().as_secs_f64();
    let cpu = match (cpu0, cpu_s()) {
        (Some(a), Some(b)) => b - a,
        _ => wall,
    };
    (out, wall, cpu)
}

fn twin_json(
    config: &SimConfig,
    (wall_s, cpu_s): (f64, f64),
    simulated_s: f64,
    extra: &str,
) -> String {
    format!(
        "{{\"step_hz\": {}, \"settle_s\": {}, \"interpolate_frames\": {}, \"slack_margin_m\": {}, \
         \"slack_tension_n\": {}, \"speed_saturation_fraction\": {}, \"episode_merge_gap_s\": {}, \
         \"wall_s\": {wall_s}, \"cpu_s\": {cpu_s}, \"simulated_s\": {simulated_s}{extra}}}\n",
        config.step_hz,
        config.settle_s,
        config.interpolate_frames,
        config.slack_margin_m,
        config.slack_tension_n,
        config.speed_saturation_fraction,
        config.episode_merge_gap_s,
    )
}

fn run_case(
    dir: &Path,
    model: &HeadModel,
    trajectory: &Trajectory,
    config: &SimConfig,
) -> Result<()> {
    write(
        dir,
        "model.xml",
        &to_mjcf(model, &MjcfOptions::from_config(config))?,
    )?;
    let commands = model.retargeting().apply_trajectory(trajectory);
    let (run, wall_s, cpu_s) = timed(|| simulate_commands(model, &commands, config));
    let run = run?;
    let frames = commands.frames.len();
    let simulated_s = config.settle_s + (frames.saturating_sub(1)) as f64 / commands.frame_rate_hz;
    write_run(dir, model, &run)?;
    write(
        dir,
        "twin.json",
        &twin_json(config, (wall_s, cpu_s), simulated_s, ""),
    )?;
    Ok(())
}

fn write_run(dir: &Path, model: &HeadModel, run: &SimRun) -> Result<()> {
    write(dir, "commands.csv", &sim::csv::commands_csv(run))?;
    write(dir, "actuators.csv", &sim::csv::actuators_csv(run))?;
    write(dir, "cables.csv", &sim::csv::cables_csv(run))?;
    write(dir, "sim.json", &serde_json::to_string(&run.report)?)?;
    let mut jaw = String::from("time_s,jaw_angle_rad\n");
    for f in &run.frames {
        let _ = writeln!(jaw, "{},{}", f.time_s, f.jaw_angle_rad);
    }
    write(dir, "jaw.csv", &jaw)?;
    // Each cable's slack beyond its design slack per frame, m (the quantity the slack flag
    // thresholds), from the frame's geometry.
    let mut slack = String::from("time_s");
    for name in &run.static_geometry.cable_names {
        let _ = write!(slack, ",{name}");
    }
    slack.push('\n');
    let rest: Vec<f64> = model
        .cables()
        .iter()
        .map(|c| c.rest_slack_m.max(0.0))
        .collect();
    let anchors = &run.static_geometry.cable_anchors;
    for f in &run.frames {
        let _ = write!(slack, "{}", f.time_s);
        for (((c, g), r), a) in f
            .cables
            .iter()
            .zip(&f.geometry.cables)
            .zip(&rest)
            .zip(anchors)
        {
            let anchor = f
                .geometry
                .anchors_m
                .get(*a)
                .copied()
                .unwrap_or([f64::NAN; 3]);
            let d = Vec3::from(anchor) - Vec3::from(g.routing_point_m);
            let _ = write!(slack, ",{}", c.free_length_m - d.norm() - r);
        }
        slack.push('\n');
    }
    write(dir, "slack.csv", &slack)?;
    Ok(())
}

/// Random blendshape poses: every 0.15–0.6 s a new target (each channel active with
/// probability 0.3, at 0–0.8; jawOpen always, 0–0.8), reached by a minimum-jerk move over
/// 40–100 % of the hold. Deterministic in `seed`.
fn random_poses(seconds: f64, seed: u64) -> Trajectory {
    let fps = 60.0;
    let frames = (seconds * fps).round() as usize + 1;
    let mut state = seed;
    let mut t = Trajectory::new(fps);
    let mut from = Pose::ZERO;
    let mut to = Pose::ZERO;
    let (mut start, mut length, mut moving) = (0.0, 0.0, 1.0);
    for i in 0..frames {
        let time = i as f64 / fps;
        if time >= start + length {
            from = to;
            to = Pose::ZERO;
            for c in Channel::ALL {
                let active = c == Channel::JawOpen || rand01(&mut state) < 0.3;
                let v = 0.8 * rand01(&mut state);
                if active {
                    to.set(c, v);
                }
            }
            start = time;
            length = 0.15 + 0.45 * rand01(&mut state);
            moving = length * (0.4 + 0.6 * rand01(&mut state));
        }
        let s = ((time - start) / moving).clamp(0.0, 1.0);
        let w = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        let mut p = Pose::ZERO;
        for c in Channel::ALL {
            p.set(c, from.get(c) * (1.0 - w) + to.get(c) * w);
        }
        t.frames.push(p);
    }
    t
}

/// The jaw rig held at four commands, 4 s each from rest: writes one sub-case per command
/// (`hold/m0.4/…`) and `hold/expected.json` with the virtual-work torque at the servo angle the
/// twin held (averaged over the last 0.5 s).
fn hold(dir: &Path, config: &SimConfig) -> Result<()> {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/models/jaw_only.toml"),
    )?;
    let model = HeadModel::from_toml_str("sim/tests/models/jaw_only.toml", &text)?;
    let fb = model.four_bar();
    let kin = &fb.kinematics;
    let jaw = model.jaw();
    let shaft = kin.servo_m + kin.axis * (kin.horn_attachment_m - kin.servo_m).dot(&kin.axis);
    let masses = [
        LinkMass::Jaw {
            mass_kg: jaw.mass_kg,
            center_m: jaw.center_of_mass_m,
        },
        LinkMass::Horn {
            mass_kg: fb.horn_mass_kg,
            center_m: (shaft + kin.horn_attachment_m) * 0.5,
        },
        LinkMass::Rod {
            mass_kg: fb.rod_mass_kg,
        },
    ];
    let gravity = Vec3::from(config.gravity_m_s2);
    // sim::fourbar's closed-form jaw angle over the servo travel, for the kinematic check.
    let servo = &model.actuators()[model.jaw_actuator()];
    let mut table = String::from("servo_rad,jaw_rad\n");
    for i in 0..=1000 {
        let s = servo.travel_min_rad
            + (servo.travel_max_rad - servo.travel_min_rad) * i as f64 / 1000.0;
        if let Some(j) = kin.jaw_angle(s) {
            let _ = writeln!(table, "{s},{j}");
        }
    }
    write(dir, "fourbar.csv", &table)?;
    let mut cases = String::from("[");
    for (n, normalised) in [0.1, 0.4, 0.7, 1.0].into_iter().enumerate() {
        let name = format!("m{normalised}");
        let sub = dir.join(&name);
        std::fs::create_dir_all(&sub)?;
        write(
            &sub,
            "model.xml",
            &to_mjcf(&model, &MjcfOptions::from_config(config))?,
        )?;
        let mut commands = lipcore::retarget::CommandTrajectory {
            frame_rate_hz: 60.0,
            start_s: 0.0,
            frames: Vec::new(),
        };
        for _ in 0..=(4 * 60) {
            commands.frames.push(lipcore::retarget::Commands {
                values: vec![normalised],
                unclamped: vec![normalised],
                clamped: vec![false],
            });
        }
        let (run, wall_s, cpu_s) = timed(|| simulate_commands(&model, &commands, config));
        let run = run?;
        write_run(&sub, &model, &run)?;
        // The last 0.5 s: frames of the final 30.
        let tail: Vec<_> = run.frames.iter().rev().take(30).collect();
        let torque = tail.iter().map(|f| f.actuators[0].torque_nm).sum::<f64>() / tail.len() as f64;
        let servo = tail
            .iter()
            .map(|f| f.actuators[0].position_rad)
            .sum::<f64>()
            / tail.len() as f64;
        let expected = static_servo_torque_nm(kin, servo, gravity, &masses, 0.0)
            .ok_or("the linkage does not close at the held angle")?;
        let extra = format!(
            ", \"hold_torque_nm\": {torque}, \"hold_servo_rad\": {servo}, \"mgl_torque_nm\": {expected}"
        );
        write(
            &sub,
            "twin.json",
            &twin_json(config, (wall_s, cpu_s), config.settle_s + 4.0, &extra),
        )?;
        if n > 0 {
            cases.push_str(", ");
        }
        let _ = write!(cases, "\"{name}\"");
    }
    cases.push(']');
    write(dir, "cases.json", &cases)?;
    Ok(())
}

/// An antagonist pair held against each other: every servo at 0 rad except
/// `corner_stretch_left` winding 0.1 rad and `lip_pucker` 0.05 rad, 2 s. Prints the twin's mean
/// tension and the cable's stretch beyond its free length over the last 0.5 s.
fn fight(dir: &Path, model: &HeadModel, config: &SimConfig) -> Result<()> {
    write(
        dir,
        "model.xml",
        &to_mjcf(model, &MjcfOptions::from_config(config))?,
    )?;
    let target = |name: &str| match name {
        "corner_stretch_left" => 0.1,
        "lip_pucker" => 0.05,
        _ => 0.0,
    };
    let values: Vec<f64> = model
        .actuators()
        .iter()
        .map(|a| a.rad_to_command(target(&a.name)))
        .collect();
    let mut commands = lipcore::retarget::CommandTrajectory {
        frame_rate_hz: 60.0,
        start_s: 0.0,
        frames: Vec::new(),
    };
    for _ in 0..=120 {
        commands.frames.push(lipcore::retarget::Commands {
            values: values.clone(),
            unclamped: values.clone(),
            clamped: vec![false; values.len()],
        });
    }
    let (run, wall_s, cpu_s) = timed(|| simulate_commands(model, &commands, config));
    let run = run?;
    write_run(dir, model, &run)?;
    write(
        dir,
        "twin.json",
        &twin_json(config, (wall_s, cpu_s), config.settle_s + 2.0, ""),
    )?;
    // The twin's own view, step by step.
    let mut twin = sim::twin::Twin::new(model, config)?;
    let rad: Vec<f64> = model.actuators().iter().map(|a| target(&a.name)).collect();
    let n = (2.5 * config.step_hz) as usize;
    let mut sums = vec![(0.0, 0.0, 0.0); model.cables().len()];
    for step in 0..n {
        twin.step(&rad)?;
        if step >= n - 500 {
            for (s, c) in sums.iter_mut().zip(twin.cable_states()) {
                s.0 += c.tension_n / 500.0;
                s.1 += (c.distance_m - c.free_length_m) / 500.0;
                s.2 = f64::max(s.2, c.distance_m - c.free_length_m);
            }
        }
    }
    let mut angles = Vec::new();
    twin.output_angles_rad(&mut angles);
    for ((c, s), a) in model
        .cables()
        .iter()
        .zip(&sums)
        .zip(std::iter::repeat(&angles))
    {
        if s.0 > 0.01 {
            println!(
                "fight: {:<20} mean tension {:.3} N, stretch mean {:+.2e} max {:+.2e} m, servo {:+.4} rad",
                c.name, s.0, s.1, s.2, a[c.actuator]
            );
        }
    }
    Ok(())
}
