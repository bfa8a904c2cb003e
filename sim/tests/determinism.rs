//! Determinism: the same input gives bit-identical output (every number of every frame hashed
//! by its bits).

mod common;

use std::hash::{DefaultHasher, Hash, Hasher};

use sim::config::SimConfig;
use sim::run::{SimRun, simulate};

fn fingerprint(run: &SimRun) -> u64 {
    let mut h = DefaultHasher::new();
    let mut put = |v: f64| v.to_bits().hash(&mut h);
    for (i, f) in run.frames.iter().enumerate() {
        put(f.time_s);
        put(f.jaw_angle_rad);
        for (k, a) in f.actuators.iter().enumerate() {
            let c = run.frame_command(i, k).unwrap();
            for v in [
                c.command,
                c.command_rad,
                a.delivered_command_rad,
                a.position_rad,
                a.velocity_rad_s,
                a.torque_nm,
                a.torque_limit_nm,
                a.utilisation,
            ] {
                put(v);
            }
        }
        for c in &f.cables {
            put(c.tension_n);
            put(c.free_length_m);
        }
        for p in &f.geometry.anchors_m {
            p.iter().copied().for_each(&mut put);
        }
        f.geometry
            .world_from_jaw
            .rotation_xyzw
            .iter()
            .copied()
            .for_each(&mut put);
    }
    for p in &run.achieved.frames {
        p.0.iter().copied().for_each(&mut put);
    }
    let json = serde_json::to_string(&run.report).unwrap();
    json.hash(&mut h);
    h.finish()
}

#[test]
fn two_runs_hash_the_same() {
    let model = common::head14();
    let trajectory = sim::synthetic::utterance(4.0, 11);
    let a = simulate(&model, &trajectory, &SimConfig::default()).unwrap();
    let b = simulate(&model, &trajectory, &SimConfig::default()).unwrap();
    assert_eq!(fingerprint(&a), fingerprint(&b));
    // A different input changes it (the hash sees the data).
    let c = simulate(
        &model,
        &sim::synthetic::utterance(4.0, 12),
        &SimConfig::default(),
    )
    .unwrap();
    assert_ne!(fingerprint(&a), fingerprint(&c));
}
