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

/// The CSV files are lossless: every number of `actuators.csv`, `cables.csv` and
/// `commands.csv` reads back to the run's value, bit for bit (their numbers are written by
/// `lipcore::number`, not `Display`).
#[test]
fn csv_files_read_back_bit_for_bit() {
    let model = common::head14();
    let trajectory = sim::synthetic::utterance(1.0, 5);
    let run = simulate(&model, &trajectory, &SimConfig::default()).unwrap();
    let rows = |text: &str| -> Vec<Vec<String>> {
        text.lines()
            .skip(1)
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect()
    };
    let bits = |cell: &str| cell.parse::<f64>().unwrap().to_bits();
    let actuators = rows(&sim::csv::actuators_csv(&run));
    let k = model.actuators().len();
    assert_eq!(actuators.len(), run.frames.len() * k);
    for (row, cells) in actuators.iter().enumerate() {
        let (i, a) = (row / k, row % k);
        let frame = &run.frames[i];
        let s = &frame.actuators[a];
        let c = run.frame_command(i, a).unwrap();
        assert_eq!(bits(&cells[0]), frame.time_s.to_bits());
        for (cell, v) in cells[3..11].iter().zip([
            c.command,
            c.command_rad,
            s.delivered_command_rad,
            s.position_rad,
            s.velocity_rad_s,
            s.torque_nm,
            s.torque_limit_nm,
            s.utilisation,
        ]) {
            assert_eq!(
                bits(cell),
                v.to_bits(),
                "actuators.csv row {row}: {cell} vs {v}"
            );
        }
    }
    let cables = rows(&sim::csv::cables_csv(&run));
    let n = model.cables().len();
    assert_eq!(cables.len(), run.frames.len() * n);
    for (row, cells) in cables.iter().enumerate() {
        let c = &run.frames[row / n].cables[row % n];
        assert_eq!(
            bits(&cells[4]),
            c.tension_n.to_bits(),
            "cables.csv row {row}"
        );
        assert_eq!(
            bits(&cells[5]),
            c.free_length_m.to_bits(),
            "cables.csv row {row}"
        );
    }
    for (i, cells) in rows(&sim::csv::commands_csv(&run)).iter().enumerate() {
        for a in 0..k {
            let c = run.frame_command(i, a).unwrap();
            assert_eq!(bits(&cells[1 + 3 * a]), c.command.to_bits());
            assert_eq!(bits(&cells[2 + 3 * a]), c.command_rad.to_bits());
        }
    }
}
