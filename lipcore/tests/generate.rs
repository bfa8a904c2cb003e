//! Generation by methods A–D: the fusion math, the paper's four sentences, transitions to and
//! from rest, method differences, energy modulation, errors and determinism.

use lipcore::blendshape::{Channel, Pose};
use lipcore::generate::fusion::{dual, fuse, triple, weight};
use lipcore::generate::{GenerateError, Generated, GenerationConfig, Method, generate};
use lipcore::library::{LibraryOptions, Viseme, VisemeLibrary};
use lipcore::metrics::mean_abs_jerk;
use lipcore::syllable::{Pause, Utterance};
use lipcore::viseme::VisemeId::{self, *};
use lipcore_testkit::material;
use proptest::prelude::*;

fn ours() -> VisemeLibrary {
    VisemeLibrary::embedded().unwrap()
}

/// The published library, when `../shared` is there.
fn hust(test: &str) -> Option<VisemeLibrary> {
    let dir = material::shared_dir(test)?.join("reference/visemes-hust");
    let files = material::read_dir(&dir);
    let named: Vec<(&str, &[u8])> = files
        .iter()
        .map(|(n, b)| (n.as_str(), b.as_slice()))
        .collect();
    Some(VisemeLibrary::load("hust", &named, &LibraryOptions::default()).unwrap())
}

fn config(method: Method) -> GenerationConfig {
    GenerationConfig {
        method,
        ..GenerationConfig::default()
    }
}

/// Generates `utterance` by `method` (D gets the synthetic envelope).
fn run(utterance: &Utterance, library: &VisemeLibrary, method: Method) -> Generated {
    let energy = material::envelope(utterance, 60.0);
    generate(utterance, library, Some(&energy), &config(method)).unwrap()
}

/// Mean of one channel over the frames of the syllables whose last viseme is `final_`.
fn mean_during(g: &Generated, u: &Utterance, final_: VisemeId, channel: Channel) -> f64 {
    let values: Vec<f64> = g
        .frame_info
        .iter()
        .zip(&g.trajectory.frames)
        .filter(|(info, _)| {
            info.syllable
                .is_some_and(|k| u.syllables[k].syllable.visemes.last() == Some(&final_))
        })
        .map(|(_, p)| p.get(channel))
        .collect();
    assert!(!values.is_empty(), "no frames for {final_}");
    values.iter().sum::<f64>() / values.len() as f64
}

/// The largest change of any channel from one frame to the next.
fn max_step(frames: &[Pose]) -> f64 {
    frames
        .windows(2)
        .map(|w| {
            w[0].0
                .iter()
                .zip(w[1].0.iter())
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max)
}

/// Mean absolute jerk over all 27 channels, 1/s³.
fn maj(g: &Generated) -> f64 {
    Channel::ALL
        .iter()
        .map(|&c| mean_abs_jerk(&g.trajectory.channel(c), 60.0).unwrap())
        .sum::<f64>()
        / 27.0
}

// ---- fusion ----

fn arb_viseme(id: VisemeId) -> impl Strategy<Value = Viseme> {
    proptest::collection::vec(proptest::array::uniform27(0.0f64..=1.0), 2..40).prop_map(
        move |frames| {
            let poses: Vec<Pose> = frames.into_iter().map(Pose).collect();
            let all: [Vec<Pose>; 14] = std::array::from_fn(|_| poses.clone());
            VisemeLibrary::from_frames("p", all, &LibraryOptions::default())
                .unwrap()
                .viseme(id)
                .clone()
        },
    )
}

proptest! {
    #[test]
    fn weight_runs_from_0_to_1_monotonically(a in 0.05f64..5.0, t1 in 0.0f64..=1.0, t2 in 0.0f64..=1.0) {
        prop_assert_eq!(weight(0.0, a), 0.0);
        prop_assert_eq!(weight(1.0, a), 1.0);
        let (lo, hi) = if t1 <= t2 { (t1, t2) } else { (t2, t1) };
        prop_assert!(weight(lo, a) <= weight(hi, a));
        prop_assert!((0.0..=1.0).contains(&weight(t1, a)));
    }

    #[test]
    fn dual_fusion_runs_from_v1_start_to_v2_end(v1 in arb_viseme(V3D), v2 in arb_viseme(V8A), a in 0.1f64..3.0) {
        prop_assert_eq!(dual(&v1, &v2, 0.0, a), v1.frames()[0]);
        prop_assert_eq!(dual(&v1, &v2, 1.0, a), *v2.frames().last().unwrap());
    }

    #[test]
    fn three_stage_fusion_is_continuous_at_lambda(
        v1 in arb_viseme(V4Gkh), v2 in arb_viseme(V12U), v3 in arb_viseme(V8A),
        a in 0.5f64..3.0, lambda in 0.05f64..0.95,
    ) {
        let at = triple(&v1, &v2, &v3, lambda, a, lambda);
        let expected = v2.sample(lambda);
        for c in Channel::ALL {
            prop_assert!((at.get(c) - expected.get(c)).abs() < 1e-12);
        }
        // (For a < 1/2 the weight's slope at 0 is infinite, so continuity is checked for a ≥ 1/2,
        // where it is Lipschitz; the exact value at λ holds for every a.)
        let eps = 1e-12;
        let (before, after) = (
            triple(&v1, &v2, &v3, lambda - eps, a, lambda),
            triple(&v1, &v2, &v3, lambda + eps, a, lambda),
        );
        for c in Channel::ALL {
            prop_assert!((before.get(c) - after.get(c)).abs() < 1e-6);
        }
        prop_assert_eq!(triple(&v1, &v2, &v3, 0.0, a, lambda), v1.frames()[0]);
        prop_assert_eq!(triple(&v1, &v2, &v3, 1.0, a, lambda), *v3.frames().last().unwrap());
    }

    #[test]
    fn three_stage_fusion_plays_the_outer_visemes_on_their_stage_clocks(
        v1 in arb_viseme(V4Gkh), v2 in arb_viseme(V12U), v3 in arb_viseme(V8A),
        x in 0.0f64..=1.0, lambda in 0.05f64..0.95,
    ) {
        let a = 0.7;
        let first = triple(&v1, &v2, &v3, x * lambda, a, lambda);
        let expected = v1.sample(x).lerp(&v2.sample(x * lambda), weight(x, a));
        prop_assert!(first.0.iter().zip(expected.0.iter()).all(|(p, q)| (p - q).abs() < 1e-12));
        let tau = lambda + x * (1.0 - lambda);
        let second = triple(&v1, &v2, &v3, tau, a, lambda);
        let expected = v2.sample(tau).lerp(&v3.sample(x), weight(x, a));
        prop_assert!(second.0.iter().zip(expected.0.iter()).all(|(p, q)| (p - q).abs() < 1e-9));
    }

    #[test]
    fn fused_values_stay_in_range(v1 in arb_viseme(V1Bpm), v2 in arb_viseme(V8A), tau in -0.5f64..1.5) {
        let p = fuse(&[&v1, &v2], tau, 0.7, 0.4).unwrap();
        prop_assert!(p.0.iter().all(|v| (0.0..=1.0).contains(v)));
    }
}

#[test]
fn fuse_handles_one_to_three_visemes() {
    let lib = ours();
    let v = |id| lib.viseme(id);
    assert_eq!(fuse(&[v(V8A)], 0.3, 0.7, 0.4), Some(v(V8A).sample(0.3)));
    assert!(fuse(&[], 0.3, 0.7, 0.4).is_none());
    assert!(fuse(&[v(V8A); 4], 0.3, 0.7, 0.4).is_none());
    // w(0.5) with the paper's a = 0.7.
    assert!((weight(0.5, 0.7) - 0.5f64.powf(0.7)).abs() < 1e-15);
}

// ---- the paper's sentences ----

/// Shape checks on one generated sentence.
fn check_sentence(name: &str, u: &Utterance, lib: &VisemeLibrary, g: &Generated) {
    let expected_len = (u.duration_s * 60.0 + 1e-9).floor() as usize + 1;
    let m = g.method;
    assert_eq!(g.trajectory.len(), expected_len, "{name} {m}");
    assert_eq!(g.frame_info.len(), expected_len);
    assert_eq!(g.trajectory.frame_rate_hz, 60.0);
    for p in &g.trajectory.frames {
        assert!(p.0.iter().all(|v| (0.0..=1.0).contains(v)), "{name} {m}");
    }
    // Silence before and after: the first and last frames are at rest.
    // (D's zero-phase EMA lets the first ramp leak back a little, by 0.35^k over k frames.)
    let rest = lib.rest();
    let tolerance = if m == Method::D { 1e-3 } else { 1e-9 };
    for p in [g.trajectory.frames.first(), g.trajectory.frames.last()] {
        for c in Channel::ALL {
            let d = (p.unwrap().get(c) - rest.get(c)).abs();
            assert!(d < tolerance, "{name} {m} {c}: {d} from rest");
        }
    }
}

#[test]
fn every_method_generates_the_four_sentences() {
    let mut libraries = vec![("ours", ours())];
    if let Some(h) = hust("every_method_generates_the_four_sentences") {
        libraries.push(("hust", h));
    }
    for (lib_name, lib) in &libraries {
        for (name, specs) in material::SENTENCES {
            let u = material::sentence(specs);
            for method in Method::ALL {
                let g = run(&u, lib, method);
                check_sentence(&format!("{lib_name} {name}"), &u, lib, &g);
            }
        }
    }
}

#[test]
fn the_jaw_opens_more_for_a_than_for_i() {
    let mut libraries = vec![("ours", ours())];
    if let Some(h) = hust("the_jaw_opens_more_for_a_than_for_i") {
        libraries.push(("hust", h));
    }
    // S1 has da, gua (a) and yi, xi (i); S4 has zao, can (a) and zi, ji (i).
    for (lib_name, lib) in &libraries {
        for specs in [material::S1, material::S4] {
            let u = material::sentence(specs);
            for method in Method::ALL {
                let g = run(&u, lib, method);
                let a = mean_during(&g, &u, V8A, Channel::JawOpen);
                let i = mean_during(&g, &u, V11I, Channel::JawOpen);
                assert!(
                    a > i + 0.1,
                    "{lib_name} {method}: jaw {a} during a, {i} during i"
                );
            }
        }
    }
}

#[test]
fn the_final_of_a_three_viseme_syllable_opens_like_a_two_viseme_one() {
    // gua (V4 V12 V8) against da (V3 V8) in S1: the a of gua is not lost to the glide.
    let lib = ours();
    let u = material::sentence(material::S1);
    let g = run(&u, &lib, Method::C);
    let (da, gua) = (
        peak_of(&g, &u, 2, Channel::JawOpen),
        peak_of(&g, &u, 4, Channel::JawOpen),
    );
    assert!(gua > 0.8 * da, "jaw peak: gua {gua}, da {da}");
    assert!(
        peak_of(&g, &u, 4, Channel::MouthPucker) > 0.4,
        "the u glide rounds"
    );
}

#[test]
fn methods_differ_as_the_paper_says_b_jumps_c_less_d_smoothest() {
    let mut libraries = vec![("ours", ours())];
    if let Some(h) = hust("methods_differ_as_the_paper_says_b_jumps_c_less_d_smoothest") {
        libraries.push(("hust", h));
    }
    for (lib_name, lib) in &libraries {
        for (name, specs) in material::SENTENCES {
            let u = material::sentence(specs);
            let [_, b, c, d] = Method::ALL.map(|m| run(&u, lib, m));
            let (sb, sc, sd) = (
                max_step(&b.trajectory.frames),
                max_step(&c.trajectory.frames),
                max_step(&d.trajectory.frames),
            );
            assert!(
                sb > sc && sc > sd,
                "{lib_name} {name}: max steps B {sb} C {sc} D {sd}"
            );
            let (jb, jc, jd) = (maj(&b), maj(&c), maj(&d));
            assert!(
                jb > jc && jc > jd,
                "{lib_name} {name}: MAJ B {jb} C {jc} D {jd}"
            );
        }
    }
}

#[test]
fn b_cuts_hard_at_phoneme_boundaries_c_does_not() {
    // A library whose visemes all start at 0.1 and end at 0.7 on jawOpen: B must jump from 0.7
    // to 0.1 at every slot boundary inside speech; C crosses each syllable boundary with a blend.
    let cycle: Vec<Pose> = (0..30)
        .map(|i| {
            let mut p = Pose::ZERO;
            p.set(Channel::JawOpen, 0.1 + 0.6 * i as f64 / 29.0);
            p
        })
        .collect();
    let lib = VisemeLibrary::from_frames(
        "ramp",
        std::array::from_fn(|_| cycle.clone()),
        &LibraryOptions::default(),
    )
    .unwrap();
    let u = material::timed(material::S3, &[0.25], 0.5, 0.5);
    let b = generate(&u, &lib, None, &config(Method::B)).unwrap();
    let c = generate(&u, &lib, None, &config(Method::C)).unwrap();
    let jaw_b = b.trajectory.channel(Channel::JawOpen);
    let jaw_c = c.trajectory.channel(Channel::JawOpen);
    let jumps = |jaw: &[f64]| jaw.windows(2).filter(|w| w[0] - w[1] > 0.3).count();
    // S3: 5 two-viseme syllables, 10 slots, 9 boundaries inside speech.
    assert_eq!(jumps(&jaw_b), 9);
    assert_eq!(jumps(&jaw_c), 0);
    assert!(max_step(&c.trajectory.frames) < 0.25);
}

// ---- one-viseme syllables ----

#[test]
fn a_one_viseme_syllable_in_c_plays_the_recorded_cycle_unchanged() {
    for lib in [Some(ours()), hust("a_one_viseme_syllable_in_c")]
        .into_iter()
        .flatten()
    {
        // `a` alone, lasting exactly the recorded 59 frame intervals, starting on a frame.
        let specs: &[material::Spec] = &[("啊", "a1", &[V8A])];
        let u = material::timed(specs, &[59.0 / 60.0], 1.0, 1.0);
        let g = generate(&u, &lib, None, &config(Method::C)).unwrap();
        let recorded = lib.viseme(V8A).frames();
        let h_frames = 2; // boundary_blend_s = 0.03 s, under 2 frames
        for (j, expected) in recorded
            .iter()
            .enumerate()
            .skip(h_frames)
            .take(60 - 2 * h_frames)
        {
            let got = g.trajectory.frames[60 + j];
            for c in Channel::ALL {
                assert!(
                    (got.get(c) - expected.get(c)).abs() < 1e-12,
                    "frame {j} {c}"
                );
            }
        }
    }
}

// ---- transitions ----

/// A library whose V8 is a jaw ramp from `start` to `end`, the other visemes small cycles
/// from and back to 0, so that the rest pose (the median of first frames) is 0.
fn far_from_rest_library(start: f64, end: f64) -> VisemeLibrary {
    let small: Vec<Pose> = (0..30)
        .map(|i| {
            let mut p = Pose::ZERO;
            p.set(
                Channel::JawOpen,
                0.05 * (std::f64::consts::PI * i as f64 / 29.0).sin(),
            );
            p
        })
        .collect();
    let ramp: Vec<Pose> = (0..30)
        .map(|i| {
            let mut p = Pose::ZERO;
            p.set(Channel::JawOpen, start + (end - start) * i as f64 / 29.0);
            p.set(Channel::MouthFunnel, 0.2);
            p
        })
        .collect();
    let frames = std::array::from_fn(|i| {
        if i == V8A.index() {
            ramp.clone()
        } else {
            small.clone()
        }
    });
    VisemeLibrary::from_frames("far", frames, &LibraryOptions::default()).unwrap()
}

#[test]
fn every_method_moves_smoothly_out_of_and_back_to_silence() {
    let lib = far_from_rest_library(0.6, 0.9);
    assert_eq!(lib.rest(), Pose::ZERO);
    // `a` then, after a 0.6 s pause, `a` again: each syllable starts at jaw 0.6 and ends at 0.9.
    let specs: &[material::Spec] = &[("啊", "a1", &[V8A]), ("啊", "a1", &[V8A])];
    let mut u = material::timed(specs, &[0.3], 0.5, 0.5);
    let (first, second) = (u.syllables[0].clone(), u.syllables[1].clone());
    let shift = 0.6;
    u.syllables[1].start_s += shift;
    u.syllables[1].end_s += shift;
    for s in &mut u.syllables[1].slots {
        s.start_s += shift;
        s.end_s += shift;
    }
    u.duration_s += shift;
    u.pauses.push(Pause {
        start_s: first.end_s,
        end_s: second.start_s + shift,
    });
    let energy = vec![0.1; (u.duration_s * 60.0 + 1e-9) as usize + 1];
    for method in Method::ALL {
        let g = generate(&u, &lib, Some(&energy), &config(method)).unwrap();
        let jaw = g.trajectory.channel(Channel::JawOpen);
        // No jump: the largest step is what a 0.15–0.2 s smootherstep ramp of 0.6–0.9 needs.
        let step = jaw
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f64::max);
        let allowed = if method == Method::A { 0.2 } else { 0.16 };
        assert!(step < allowed, "{method}: step {step}");
        // At rest in the middle of the pause, and at both ends.
        // (D's zero-phase EMA leaks the ramps a little into the rest stretch.)
        let tolerance = if method == Method::D { 1e-3 } else { 1e-9 };
        let mid = ((first.end_s + second.start_s + shift) / 2.0 * 60.0).round() as usize;
        assert!(
            jaw[mid].abs() < tolerance,
            "{method}: jaw {} mid-pause",
            jaw[mid]
        );
        assert!(
            jaw[0].abs() < tolerance && jaw.last().unwrap().abs() < tolerance,
            "{method}"
        );
        // And really speaking in between.
        let in_first = ((first.start_s + first.end_s) / 2.0 * 60.0) as usize;
        assert!(jaw[in_first] > 0.4, "{method}: jaw {}", jaw[in_first]);
    }
}

#[test]
fn a_short_gap_without_a_pause_is_bridged_not_a_return_to_rest() {
    let lib = far_from_rest_library(0.6, 0.9);
    let specs: &[material::Spec] = &[("啊", "a1", &[V8A]), ("啊", "a1", &[V8A])];
    let mut u = material::timed(specs, &[0.3], 0.5, 0.5);
    let gap = 0.1;
    u.syllables[1].start_s += gap;
    u.syllables[1].end_s += gap;
    for s in &mut u.syllables[1].slots {
        s.start_s += gap;
        s.end_s += gap;
    }
    u.duration_s += gap;
    for method in [Method::B, Method::C] {
        let g = generate(&u, &lib, None, &config(method)).unwrap();
        let jaw = g.trajectory.channel(Channel::JawOpen);
        let lo = (u.syllables[0].end_s * 60.0) as usize;
        let hi = (u.syllables[1].start_s * 60.0) as usize;
        let min = jaw[lo..=hi].iter().copied().fold(1.0, f64::min);
        assert!(
            min >= 0.6 - 1e-9,
            "{method}: the jaw drops to {min} in a 0.1 s gap"
        );
    }
    // The same gap holding a pause from punctuation does go to rest.
    u.pauses.push(Pause {
        start_s: u.syllables[0].end_s,
        end_s: u.syllables[1].start_s,
    });
    let g = generate(&u, &lib, None, &config(Method::C)).unwrap();
    let jaw = g.trajectory.channel(Channel::JawOpen);
    let mid = ((u.syllables[0].end_s + u.syllables[1].start_s) / 2.0 * 60.0).round() as usize;
    assert!(jaw[mid] < 0.05, "jaw {} in a 0.1 s pause", jaw[mid]);
}

// ---- method D ----

#[test]
fn d_is_smoother_than_c_on_every_sentence() {
    let mut libraries = vec![ours()];
    libraries.extend(hust("d_is_smoother_than_c_on_every_sentence"));
    for lib in &libraries {
        for (name, specs) in material::SENTENCES {
            let u = material::sentence(specs);
            let (c, d) = (run(&u, lib, Method::C), run(&u, lib, Method::D));
            let (jc, jd) = (maj(&c), maj(&d));
            assert!(jd < 0.8 * jc, "{name}: MAJ C {jc} D {jd}");
            // ... on jawOpen alone too.
            let jaw = |g: &Generated| {
                mean_abs_jerk(&g.trajectory.channel(Channel::JawOpen), 60.0).unwrap()
            };
            assert!(
                jaw(&d) < jaw(&c),
                "{name}: jawOpen MAJ C {} D {}",
                jaw(&c),
                jaw(&d)
            );
        }
    }
}

#[test]
fn d_opens_the_mouth_with_the_energy() {
    let lib = ours();
    // Ten identical `ba` syllables, the first five loud, the last five 20 dB quieter.
    let specs: Vec<material::Spec> = vec![("爸", "ba4", &[V1Bpm, V8A]); 10];
    let u = material::timed(&specs, &[0.2], 0.3, 0.3);
    let n = (u.duration_s * 60.0 + 1e-9) as usize + 1;
    let energy: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 / 60.0;
            let k = u
                .syllables
                .iter()
                .position(|s| t >= s.start_s && t < s.end_s);
            match k {
                Some(k) if k < 5 => 0.3,
                Some(_) => 0.03,
                None => 1e-4,
            }
        })
        .collect();
    let g = generate(&u, &lib, Some(&energy), &config(Method::D)).unwrap();
    let c = generate(&u, &lib, None, &config(Method::C)).unwrap();
    let peak = |g: &Generated, k: usize| {
        let s = &u.syllables[k];
        let (lo, hi) = ((s.start_s * 60.0) as usize, (s.end_s * 60.0) as usize);
        g.trajectory.frames[lo..hi]
            .iter()
            .map(|p| p.get(Channel::JawOpen))
            .fold(0.0, f64::max)
    };
    let rest_jaw = lib.rest().get(Channel::JawOpen);
    let (loud, quiet) = (peak(&g, 2) - rest_jaw, peak(&g, 7) - rest_jaw);
    assert!(quiet < 0.85 * loud, "quiet {quiet} vs loud {loud}");
    // Loud syllables (at the speech level: gain_max = 1.1) open more than C's, within the EMA.
    assert!(loud > peak(&c, 2) - rest_jaw - 0.05);
    // Gains are reported and lie in [gain_min, gain_max].
    let cfg = GenerationConfig::default();
    for f in &g.frame_info {
        assert!((cfg.energy.gain_min..=cfg.energy.gain_max).contains(&f.gain));
    }
    assert_eq!(g.frame_info[60].gain, 1.1, "speech level → gain_max");
    // A channel not listed for modulation (mouthPress, the closure) is not scaled: its
    // deviation from rest follows C's up to the EMA.
    let press_d = peak_of(&g, &u, 7, Channel::MouthPressLeft);
    let press_c = peak_of(&c, &u, 7, Channel::MouthPressLeft);
    assert!(
        (press_d - press_c).abs() < 0.25 * press_c,
        "press C {press_c} D {press_d}"
    );
}

fn peak_of(g: &Generated, u: &Utterance, k: usize, channel: Channel) -> f64 {
    let s = &u.syllables[k];
    let (lo, hi) = ((s.start_s * 60.0) as usize, (s.end_s * 60.0) as usize);
    g.trajectory.frames[lo..hi]
        .iter()
        .map(|p| p.get(channel))
        .fold(0.0, f64::max)
}

#[test]
fn silent_audio_leaves_the_motion_unscaled_with_a_note() {
    let lib = ours();
    let u = material::sentence(material::S1);
    let zeros = vec![0.0; 109];
    let g = generate(&u, &lib, Some(&zeros), &config(Method::D)).unwrap();
    assert_eq!(g.notes.len(), 1);
    assert!(g.notes[0].contains("speech level is 0"));
    assert!(g.frame_info.iter().all(|f| f.gain == 1.0));
}

#[test]
fn outputs_are_clamped_even_with_a_large_gain() {
    let lib = ours();
    let u = material::sentence(material::S1);
    let mut cfg = config(Method::D);
    cfg.energy.gain_min = 3.0;
    cfg.energy.gain_max = 3.0;
    let g = generate(&u, &lib, Some(&material::envelope(&u, 60.0)), &cfg).unwrap();
    let jaw_max = g
        .trajectory
        .channel(Channel::JawOpen)
        .into_iter()
        .fold(0.0, f64::max);
    assert!(jaw_max <= 1.0 && jaw_max > 0.9, "{jaw_max}");
}

// ---- other rates, empty input, determinism ----

#[test]
fn another_frame_rate_and_an_utterance_without_syllables() {
    let lib = ours();
    let u = material::sentence(material::S2);
    let mut cfg = config(Method::C);
    cfg.frame_rate_hz = 30.0;
    let g = generate(&u, &lib, None, &cfg).unwrap();
    assert_eq!(
        g.trajectory.len(),
        (u.duration_s * 30.0 + 1e-9) as usize + 1
    );
    let empty = Utterance {
        syllables: vec![],
        pauses: vec![],
        diagnostics: vec![],
        duration_s: 1.0,
    };
    for method in Method::ALL {
        let energy = vec![0.0; 61];
        let g = generate(&empty, &lib, Some(&energy), &config(method)).unwrap();
        assert_eq!(g.trajectory.len(), 61);
        assert!(
            g.trajectory.frames.iter().all(|p| *p == lib.rest()),
            "{method}"
        );
    }
    let zero = Utterance {
        duration_s: 0.0,
        ..empty
    };
    assert_eq!(
        generate(&zero, &lib, None, &config(Method::A))
            .unwrap()
            .trajectory
            .len(),
        1
    );
}

#[test]
fn generation_is_deterministic() {
    let lib = ours();
    let u = material::sentence(material::S4);
    for method in Method::ALL {
        let bits = |g: Generated| -> Vec<u64> {
            g.trajectory
                .frames
                .iter()
                .flat_map(|p| p.0.map(f64::to_bits))
                .collect()
        };
        assert_eq!(
            bits(run(&u, &lib, method)),
            bits(run(&u, &lib, method)),
            "{method}"
        );
    }
}

// ---- errors ----

fn check_error(u: &Utterance, energy: Option<&[f64]>, cfg: &GenerationConfig, expected: &str) {
    match generate(u, &ours(), energy, cfg) {
        Ok(_) => panic!("expected an error containing {expected:?}"),
        Err(e) => assert!(e.to_string().contains(expected), "{e} lacks {expected:?}"),
    }
}

#[test]
fn bad_input_is_a_clear_error() {
    let u = material::sentence(material::S1);
    let d = config(Method::D);
    check_error(&u, None, &d, "method D needs the audio's energy envelope");
    assert_eq!(
        generate(&u, &ours(), None, &d).unwrap_err(),
        GenerateError::EnergyRequired
    );
    check_error(
        &u,
        Some(&[0.1; 10]),
        &d,
        "10 values; the output has 109 frames",
    );
    let mut e = material::envelope(&u, 60.0);
    e[17] = f64::NAN;
    check_error(&u, Some(&e), &d, "frame 17: value NaN");
    e[17] = -1.0;
    check_error(&u, Some(&e), &d, "frame 17: value -1");

    let c = config(Method::C);
    let mut bad = u.clone();
    bad.syllables[2].start_s = bad.syllables[1].start_s;
    check_error(&bad, None, &c, "syllable 2 (`大`");
    check_error(&bad, None, &c, "starts before the previous syllable ends");
    let mut bad = u.clone();
    bad.syllables[4].end_s = bad.duration_s + 1.0;
    check_error(&bad, None, &c, "syllable 4 (`瓜`");
    let mut bad = u.clone();
    bad.syllables[0].slots.clear();
    check_error(&bad, None, &c, "has 0 viseme slots");
    let mut bad = u.clone();
    bad.syllables[1].end_s = bad.syllables[1].start_s;
    check_error(&bad, None, &c, "does not end after it starts");
    let mut bad = u.clone();
    bad.syllables[3].slots[1].start_s -= 0.5;
    check_error(&bad, None, &c, "viseme slot 1 (V11_I");
    let mut bad = u.clone();
    bad.duration_s = f64::INFINITY;
    check_error(&bad, None, &c, "duration inf s");
    let mut bad = u.clone();
    bad.duration_s = 1e9;
    check_error(&bad, None, &c, "more than the limit");
    let mut cfg = c.clone();
    cfg.fusion.weight_exponent_a = 0.0;
    check_error(&u, None, &cfg, "fusion.weight_exponent_a = 0 is invalid");
}

// ---- golden ----

/// Every method on S1–S4 with our library, a few channels every sixth frame, to 6 decimals:
/// any change in behaviour shows up here. `LIPBENCH_BLESS=1` rewrites the file.
#[test]
fn golden_outputs_of_every_method_on_the_four_sentences() {
    let lib = ours();
    let channels = [
        Channel::JawOpen,
        Channel::MouthClose,
        Channel::MouthPucker,
        Channel::MouthStretchLeft,
        Channel::MouthFunnel,
    ];
    let mut text = String::from(
        "# sentence method frame: jawOpen mouthClose mouthPucker mouthStretchLeft mouthFunnel\n",
    );
    for (name, specs) in material::SENTENCES {
        let u = material::sentence(specs);
        for method in Method::ALL {
            let g = run(&u, &lib, method);
            for (i, p) in g.trajectory.frames.iter().enumerate().step_by(6) {
                let values: Vec<String> = channels
                    .iter()
                    .map(|&c| format!("{:.6}", p.get(c)))
                    .collect();
                text.push_str(&format!("{name} {method} {i}: {}\n", values.join(" ")));
            }
        }
    }
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/methods.txt");
    if std::env::var_os("LIPBENCH_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &text).unwrap();
        return;
    }
    let golden = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (LIPBENCH_BLESS=1 writes it)", path.display()));
    let data = |t: &'_ str| -> Vec<String> {
        t.lines()
            .filter(|l| !l.starts_with('#'))
            .map(str::to_string)
            .collect()
    };
    let (got, want) = (data(&text), data(&golden));
    assert_eq!(
        got.len(),
        want.len(),
        "line count differs from {}",
        path.display()
    );
    for (g, w) in got.iter().zip(&want) {
        let (gk, gv) = g.split_once(':').unwrap_or((g, ""));
        let (wk, wv) = w.split_once(':').unwrap_or((w, ""));
        assert_eq!(gk, wk);
        for (a, b) in gv.split_whitespace().zip(wv.split_whitespace()) {
            let (a, b): (f64, f64) = (a.parse().unwrap(), b.parse().unwrap());
            assert!(
                (a - b).abs() < 2e-6,
                "{gk}: got {g:?}, golden {w:?} (LIPBENCH_BLESS=1 to accept)"
            );
        }
    }
}
