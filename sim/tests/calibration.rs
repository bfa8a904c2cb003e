//! The calibration loop on the twin, with the virtual face capture as the camera: plan → play
//! the plan through a deliberately wrong W → capture → fit; then the suite's sentences played
//! through the design W, the wrong W and the fitted W, each compared (requested vs captured).

mod common;

use lipcore::blendshape::CHANNEL_COUNT;
use lipcore::calibration::{self, AlignConfig, FitConfig, Plan, PlanConfig};
use lipcore::generate::GenerationConfig;
use lipcore::library::VisemeLibrary;
use lipcore::metrics::{CompareOptions, compare};
use lipcore::retarget::Retargeting;
use lipcore::trajectory::Trajectory;
use sim::config::SimConfig;
use sim::design::Envelope;
use sim::model::HeadModel;
use sim::run::simulate_commands;

/// Rows scaled 0.6–1.4, different for each actuator.
const MIXED: [f64; 14] = [
    1.4, 0.6, 1.3, 0.7, 1.2, 0.8, 1.35, 0.65, 1.25, 0.75, 1.15, 0.85, 1.4, 0.6,
];
/// Every row scaled 0.7.
const UNIFORM: [f64; 14] = [0.7; 14];

/// W with its rows scaled by `scales` and its small (follower) terms dropped.
fn wrong(design: &Retargeting, scales: &[f64]) -> Retargeting {
    let w: Vec<[f64; CHANNEL_COUNT]> = design
        .w()
        .iter()
        .enumerate()
        .map(|(k, row)| {
            let s = scales[k % scales.len()];
            row.map(|v| if v.abs() < 0.15 { 0.0 } else { s * v })
        })
        .collect();
    Retargeting::with_inverse_ridge(
        design.actuator_names().to_vec(),
        w,
        design.offset().to_vec(),
        design.inverse_ridge(),
    )
    .unwrap()
}

/// Every frame of the library at the largest energy gain: what the calibrated head must play
/// without a clamp.
fn library_frames() -> Vec<lipcore::blendshape::Pose> {
    let gain = GenerationConfig::default().energy.gain_max;
    sim::design::library_frames(&VisemeLibrary::embedded().unwrap(), gain)
}

fn the_plan(model: &HeadModel) -> Plan {
    let library = VisemeLibrary::embedded().unwrap();
    let upper = Envelope::of_library(&library, GenerationConfig::default().energy.gain_max).upper;
    let produced = model.retargeting().produced_channels();
    calibration::plan(&upper, &produced, &PlanConfig::default()).unwrap()
}

/// The virtual capture of `map` playing `requested` on `model`.
fn played(model: &HeadModel, map: &Retargeting, requested: &Trajectory) -> Trajectory {
    let commands = map.apply_trajectory(requested);
    simulate_commands(model, &commands, &SimConfig::default())
        .unwrap()
        .achieved
}

/// Requested vs captured on the suite's sentences: mean PCC and RMSE over the active channels.
fn suite_score(model: &HeadModel, map: &Retargeting, sentences: &[Trajectory]) -> (f64, f64) {
    let options = CompareOptions {
        max_lag_s: 0.0,
        ..CompareOptions::default()
    };
    let (mut pcc, mut rmse) = (0.0, 0.0);
    for s in sentences {
        let c = compare(&played(model, map, s), s, &options).unwrap();
        pcc += c.active.mean_pcc.unwrap();
        rmse += c.active.mean_rmse;
    }
    let n = sentences.len() as f64;
    (pcc / n, rmse / n)
}

fn sentences() -> Vec<Trajectory> {
    let dir = sim_testkit::speech::audio_dir().expect("scenarios/audio");
    ["s1", "s2", "s3", "s4", "bilabial", "fast"]
        .iter()
        .map(|id| {
            let clip = sim_testkit::speech::clip(&dir, id).unwrap();
            sim_testkit::speech::generate_clip(&dir, &clip).unwrap()
        })
        .collect()
}

/// What a phone makes of the twin's face: the capture starting `lead_s` before the plan, noise
/// of σ `noise` on every channel, recorded at 30 Hz, with a 0.5 s tracking gap every 20 s
/// (count-0 rows, as real exports have), read back as `lipbench calibrate fit` reads a file.
fn as_a_phone_records_it(
    capture: &Trajectory,
    lead_s: f64,
    noise: f64,
    seed: u64,
) -> (Trajectory, Vec<bool>) {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut gauss = || {
        // Sum of 12 uniforms − 6: unit variance.
        let mut s = 0.0;
        for _ in 0..12 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            s += (state >> 11) as f64 / (1u64 << 53) as f64;
        }
        s - 6.0
    };
    let lead = (lead_s * 30.0).round() as usize;
    let mut phone = Trajectory::new(30.0);
    let first = capture.frames[0];
    phone.frames.extend(std::iter::repeat_n(first, lead));
    phone
        .frames
        .extend(capture.frames.iter().step_by(2).copied());
    for p in &mut phone.frames {
        for v in p.0.iter_mut() {
            *v = (*v + noise * gauss()).clamp(0.0, 1.0);
        }
    }
    let text = lipcore::livelink::write(&phone);
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for (i, line) in lines.iter_mut().enumerate().skip(1) {
        let t = (i - 1) as f64 / 30.0;
        if t % 20.0 >= 10.0 && t % 20.0 < 10.5 {
            let timecode = line.split(',').next().unwrap().to_string();
            *line = format!("{timecode},0");
        }
    }
    let parsed =
        lipcore::livelink::parse("phone.csv", &(lines.join("\n") + "\n"), &Default::default())
            .unwrap();
    (parsed.resample(60.0), parsed.gap_mask(60.0))
}

/// Plan, play through the wrong W, capture (transformed by `phone`), fit; the suite's
/// requested-vs-captured PCC recovered, as a fraction of what the wrong W lost.
fn recovery(
    scales: &[f64],
    phone: impl Fn(&Trajectory) -> (Trajectory, Vec<bool>),
    expected_lag_s: f64,
) -> f64 {
    let model = common::head14();
    let design = model.retargeting().clone();
    let bad = wrong(&design, scales);
    let plan = the_plan(&model);
    println!(
        "plan: {} holds, {:.1} s",
        plan.holds.len(),
        plan.requested.duration_s()
    );
    let (capture, skip) = phone(&played(&model, &bad, &plan.requested));
    let alignment = calibration::align(&plan, &capture, &skip, &AlignConfig::default()).unwrap();
    println!("alignment: {alignment:?}");
    assert!(
        (alignment.lag_s - expected_lag_s).abs() <= 0.05,
        "{alignment:?}"
    );
    let commands: Vec<Vec<f64>> = plan
        .holds
        .iter()
        .map(|h| bad.apply(&h.pose).values)
        .collect();
    let samples = calibration::samples(
        &plan,
        &commands,
        &capture,
        &skip,
        &alignment,
        calibration::SETTLE_S,
    )
    .unwrap();
    let fitted = calibration::fit(
        &bad,
        &samples,
        &library_frames(),
        &FitConfig::default(),
        plan.holds.len(),
    )
    .unwrap();
    println!(
        "{} holds; response ridge {:?}, prior weight {:?}, condition {:.1e}, unproducible {:?}",
        samples.len(),
        fitted.response_ridge,
        fitted.prior_weight,
        fitted.condition,
        fitted.unproducible
    );
    let sentences = sentences();
    let d = suite_score(&model, &design, &sentences);
    let w = suite_score(&model, &bad, &sentences);
    let f = suite_score(&model, &fitted.retargeting, &sentences);
    let recovered = (f.0 - w.0) / (d.0 - w.0);
    println!(
        "requested vs captured on s1–s4, bilabial, fast (PCC, RMSE): design {d:.4?}, wrong {w:.4?}, fitted {f:.4?}: {:.0} % of the lost PCC recovered",
        100.0 * recovered
    );
    assert!(
        f.1 <= d.1,
        "the fitted map's RMSE {} is worse than the design map's {}",
        f.1,
        d.1
    );
    recovered
}

/// The bar is 80 % of the lost PCC: from rows scaled differently (0.6–1.4) 91 %, from
/// every row scaled 0.7 85 % (printed), both asserted. The fitted map's RMSE is no worse than
/// the design map's.
#[test]
fn calibration_from_a_wrong_w_recovers_the_lost_pcc() {
    let recovered = recovery(&MIXED, |c| (c.clone(), Vec::new()), 0.0);
    assert!(recovered >= 0.8, "recovered {recovered}");
    let uniform = recovery(&UNIFORM, |c| (c.clone(), Vec::new()), 0.0);
    println!(
        "rows all ×0.7: {:.0} % of the lost PCC recovered (bar 80 %)",
        100.0 * uniform
    );
    assert!(uniform >= 0.8, "recovered {uniform}");
}

/// The same through what a phone records: σ = 0.02 noise, 30 Hz, tracking gaps, the capture
/// starting 2.3 s early, with four noise seeds. The alignment finds the 2.3 s; the PCC
/// recovered was 85, 86, 94 and 93 % (printed) against the 60 %, asserted for each.
#[test]
fn calibration_from_a_noisy_30_hz_capture_with_gaps_and_a_lead() {
    for seed in [1, 2, 3, 7] {
        let recovered = recovery(&MIXED, |c| as_a_phone_records_it(c, 2.3, 0.02, seed), 2.3);
        println!(
            "noisy capture, seed {seed}: {:.0} % of the lost PCC recovered (bar 60 %: {})",
            100.0 * recovered,
            if recovered >= 0.6 { "met" } else { "not met" }
        );
        assert!(recovered >= 0.6, "seed {seed}: recovered {recovered}");
    }
}

#[test]
fn a_capture_that_is_not_of_the_plan_is_refused() {
    let model = common::head14();
    let plan = the_plan(&model);
    // The robot speaking instead of playing the plan, and the plan's capture played backwards.
    let speech = played(&model, model.retargeting(), &sentences()[4]);
    let mut backwards = played(&model, model.retargeting(), &plan.requested);
    backwards.frames.reverse();
    for capture in [speech, backwards] {
        let err = calibration::align(&plan, &capture, &[], &AlignConfig::default()).unwrap_err();
        println!("{err}");
        assert!(err.to_string().contains("does not match the plan"), "{err}");
    }
}
