//! Metrics: PCC, RMSE and MAJ on series, channel ranking, and comparisons with alignment.

use lipcore::blendshape::{Channel, LIVE_LINK_COLUMNS, Pose};
use lipcore::livelink::{self, ParseOptions};
use lipcore::metrics::{
    CompareOptions, MetricsError, compare, compare_capture, compare_skipping, mean_abs_jerk,
    most_active_channels, pearson, per_s3_to_1e3, rmse,
};
use lipcore::trajectory::Trajectory;
use proptest::prelude::*;

/// A smooth, non-periodic test signal per channel.
fn signal(channel: usize, t: f64, phase: f64) -> f64 {
    let c = channel as f64;
    0.5 + 0.2 * (2.3 * t * (1.0 + 0.1 * c) + phase + c).sin() + 0.1 * (5.1 * t + 0.7 * c).cos()
}

/// `n` frames at `fps` from `start_s`, every channel a smooth signal, shifted by `delay_s`.
fn trajectory(n: usize, fps: f64, start_s: f64, delay_s: f64, phase: f64) -> Trajectory {
    let frames = (0..n)
        .map(|i| {
            let t = start_s + i as f64 / fps - delay_s;
            Pose(std::array::from_fn(|c| signal(c, t, phase)))
        })
        .collect();
    Trajectory {
        frame_rate_hz: fps,
        start_s,
        frames,
    }
}

/// Series whose standard deviation is at least 0.01: after the tests' smallest scaling (0.1)
/// still far above `MIN_VARIANCE`'s.
fn non_constant() -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(-10.0f64..10.0, 2..200).prop_filter("not constant", |x| {
        let n = x.len() as f64;
        let m = x.iter().sum::<f64>() / n;
        x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n >= 1e-4
    })
}

/// Regression: a channel that does not move but for one solver blip (the twin's virtual
/// capture of a press it cannot make: 0 everywhere, 5·10⁻⁴ in one frame) has no PCC, so it
/// does not drag the mean over the active channels down with the correlation of its noise.
#[test]
fn a_single_blip_on_a_still_channel_has_no_pcc() {
    let moving: Vec<f64> = (0..100).map(|i| (f64::from(i) * 0.3).sin()).collect();
    let mut still = vec![0.0; 100];
    still[65] = 4.76e-4;
    assert_eq!(pearson(&moving, &still), None);
    // A real, small movement still has one: a 0.01 swing.
    let small: Vec<f64> = moving.iter().map(|v| 0.005 * v).collect();
    assert!((pearson(&moving, &small).unwrap() - 1.0).abs() < 1e-12);
}

proptest! {
    #[test]
    fn pcc_of_a_series_with_itself_is_1_and_rmse_0(x in non_constant()) {
        prop_assert!((pearson(&x, &x).unwrap() - 1.0).abs() < 1e-12);
        prop_assert_eq!(rmse(&x, &x), Some(0.0));
    }

    #[test]
    fn pcc_ignores_scale_and_offset_and_is_symmetric(
        x in non_constant(), y_seed in any::<u64>(), scale in 0.1f64..10.0, offset in -5.0f64..5.0,
    ) {
        let y: Vec<f64> = x.iter().map(|v| scale * v + offset).collect();
        prop_assert!((pearson(&x, &y).unwrap() - 1.0).abs() < 1e-9);
        let neg: Vec<f64> = x.iter().map(|v| -scale * v + offset).collect();
        prop_assert!((pearson(&x, &neg).unwrap() + 1.0).abs() < 1e-9);
        // Any other series: in [−1, 1], symmetric.
        let mut state = y_seed | 1;
        let z: Vec<f64> = x.iter().map(|_| {
            state ^= state << 13; state ^= state >> 7; state ^= state << 17;
            (state % 1000) as f64 / 1000.0
        }).collect();
        if let (Some(a), Some(b)) = (pearson(&x, &z), pearson(&z, &x)) {
            prop_assert!((-1.0..=1.0).contains(&a));
            prop_assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn rmse_of_an_offset_is_the_offset(x in non_constant(), c in -3.0f64..3.0) {
        let y: Vec<f64> = x.iter().map(|v| v + c).collect();
        prop_assert!((rmse(&x, &y).unwrap() - c.abs()).abs() < 1e-9);
        prop_assert_eq!(rmse(&x, &y), rmse(&y, &x));
    }

    #[test]
    fn the_jerk_of_a_cubic_is_constant(
        c0 in -1.0f64..1.0, c1 in -5.0f64..5.0, c2 in -20.0f64..20.0, c3 in -100.0f64..100.0,
        fps in prop::sample::select(vec![30.0, 60.0, 100.0]),
    ) {
        let x: Vec<f64> = (0..120).map(|i| {
            let t = i as f64 / fps;
            c0 + c1 * t + c2 * t * t + c3 * t * t * t
        }).collect();
        // Every third difference is 6·c3 / fps³ up to rounding, so the mean |jerk| is |6·c3|.
        let fps3 = fps * fps * fps;
        for w in x.windows(4) {
            let j = (w[3] - 3.0 * w[2] + 3.0 * w[1] - w[0]) * fps3;
            prop_assert!((j - 6.0 * c3).abs() < 1e-4, "{} vs {}", j, 6.0 * c3);
        }
        let maj = mean_abs_jerk(&x, fps).unwrap();
        prop_assert!((maj - 6.0 * c3.abs()).abs() < 1e-4, "{} vs {}", maj, 6.0 * c3);
    }
}

#[test]
fn the_jerk_of_a_known_cubic_is_exact_and_a_line_has_none() {
    // x = t³ at 10 Hz: every third difference is 6 / 1000, the jerk exactly 6 /s³.
    let x: Vec<f64> = (0..20).map(|i| (i as f64 / 10.0).powi(3)).collect();
    assert!((mean_abs_jerk(&x, 10.0).unwrap() - 6.0).abs() < 1e-9);
    let line: Vec<f64> = (0..20).map(|i| 0.3 + 0.01 * i as f64).collect();
    assert!(mean_abs_jerk(&line, 60.0).unwrap() < 1e-6);
    assert_eq!(mean_abs_jerk(&[0.0, 1.0, 2.0], 60.0), None);
    assert_eq!(per_s3_to_1e3(4500.0), 4.5);
}

#[test]
fn undefined_cases_are_none_not_nan() {
    assert_eq!(
        pearson(
            &[0.5; 10],
            &[0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
        ),
        None
    );
    assert_eq!(pearson(&[1.0, 2.0], &[1.0]), None);
    assert_eq!(pearson(&[1.0], &[1.0]), None);
    assert_eq!(rmse(&[], &[]), None);
    assert_eq!(rmse(&[1.0], &[1.0, 2.0]), None);
}

#[test]
fn the_most_active_channels_rank_by_reference_variance_ties_in_arkit_order() {
    let mut t = Trajectory::new(60.0);
    for i in 0..50 {
        let mut p = Pose::ZERO;
        let x = (i as f64 * 0.3).sin();
        p.set(Channel::MouthPucker, 0.5 + 0.4 * x);
        p.set(Channel::JawOpen, 0.5 + 0.2 * x);
        p.set(Channel::MouthSmileRight, 0.5 + 0.1 * x);
        p.set(Channel::MouthSmileLeft, 0.5 + 0.1 * x);
        t.frames.push(p);
    }
    let ranked = most_active_channels(&t, 9);
    assert_eq!(
        ranked,
        [
            Channel::MouthPucker,
            Channel::JawOpen,
            Channel::MouthSmileLeft,
            Channel::MouthSmileRight,
            // the still channels, in ARKit order
            Channel::JawForward,
            Channel::JawLeft,
            Channel::JawRight,
            Channel::MouthClose,
            Channel::MouthFunnel,
        ]
    );
}

fn no_lag() -> CompareOptions {
    CompareOptions {
        max_lag_s: 0.0,
        ..CompareOptions::default()
    }
}

#[test]
fn a_trajectory_compared_with_itself_is_perfect() {
    let t = trajectory(240, 60.0, 0.0, 0.0, 0.3);
    let c = compare(&t, &t, &CompareOptions::default()).unwrap();
    assert_eq!(c.lag_frames, 0);
    assert_eq!(c.overlap_frames, 240);
    assert!((c.active.mean_pcc.unwrap() - 1.0).abs() < 1e-12);
    assert_eq!(c.active.pcc_channels, 9);
    assert_eq!(c.all.mean_rmse, 0.0);
    assert_eq!(c.jaw_open.channel, Channel::JawOpen);
    assert!((c.jaw_open.pcc.unwrap() - 1.0).abs() < 1e-12);
    assert_eq!(
        c.jaw_open.candidate_maj_per_s3,
        c.jaw_open.reference_maj_per_s3
    );
    assert_eq!(c.channels.len(), 27);
    assert_eq!(c.active.channels.len(), 9);
}

proptest! {
    #[test]
    fn the_lag_search_recovers_a_known_shift(lag in -12i64..=12, phase in 0.0f64..6.0) {
        // The reference is the candidate delayed by `lag` frames: reference(t + lag) = candidate(t).
        let fps = 60.0;
        let candidate = trajectory(300, fps, 0.0, 0.0, phase);
        let reference = trajectory(300, fps, 0.0, lag as f64 / fps, phase);
        let c = compare(&candidate, &reference, &CompareOptions::default()).unwrap();
        prop_assert_eq!(c.lag_frames, lag);
        prop_assert!((c.lag_ms - lag as f64 * 1000.0 / 60.0).abs() < 1e-9);
        prop_assert_eq!(c.overlap_frames, 300 - lag.unsigned_abs() as usize);
        prop_assert!(c.active.mean_pcc.unwrap() > 0.999_999);
        prop_assert!(c.all.mean_rmse < 1e-9);
    }
}

#[test]
fn the_lag_search_stays_within_its_window() {
    let candidate = trajectory(300, 60.0, 0.0, 0.0, 1.0);
    let reference = trajectory(300, 60.0, 0.0, 0.5, 1.0); // 30 frames late
    let c = compare(&candidate, &reference, &CompareOptions::default()).unwrap();
    assert!(c.lag_frames.abs() <= 12, "{}", c.lag_frames);
    let wide = CompareOptions {
        max_lag_s: 0.6,
        ..CompareOptions::default()
    };
    assert_eq!(
        compare(&candidate, &reference, &wide).unwrap().lag_frames,
        30
    );
    assert_eq!(
        compare(&candidate, &reference, &no_lag())
            .unwrap()
            .lag_frames,
        0
    );
}

#[test]
fn start_times_and_frame_rates_are_aligned() {
    // The same signal, the reference starting 0.5 s later: the overlap is compared, no lag.
    let candidate = trajectory(300, 60.0, 0.0, 0.0, 2.0);
    let reference = trajectory(200, 60.0, 0.5, 0.0, 2.0);
    let c = compare(&candidate, &reference, &no_lag()).unwrap();
    assert_eq!(c.overlap_frames, 200);
    assert!((c.overlap_start_s - 0.5).abs() < 1e-12);
    assert!(c.all.mean_rmse < 1e-12);
    // A 30 Hz reference of the same signal: resampled onto the 60 Hz grid.
    let slow = trajectory(150, 30.0, 0.0, 0.0, 2.0);
    let c = compare(&candidate, &slow, &no_lag()).unwrap();
    assert_eq!(c.overlap_frames, 299);
    assert!(
        c.active.mean_pcc.unwrap() > 0.999,
        "{:?}",
        c.active.mean_pcc
    );
    assert!(c.all.mean_rmse < 2e-3);
}

#[test]
fn a_still_channel_has_no_pcc_and_serialises_as_null() {
    let mut t = trajectory(100, 60.0, 0.0, 0.0, 0.0);
    for p in &mut t.frames {
        p.set(Channel::MouthClose, 0.2);
    }
    let c = compare(&t, &t, &no_lag()).unwrap();
    let close = c
        .channels
        .iter()
        .find(|m| m.channel == Channel::MouthClose)
        .unwrap();
    assert_eq!(close.pcc, None);
    let json = serde_json::to_value(&c).unwrap();
    let entry = json["channels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["channel"] == "mouthClose")
        .unwrap();
    assert!(entry["pcc"].is_null());
    assert_eq!(json["jaw_open"]["channel"], "jawOpen");
    assert!(json["active"]["mean_pcc"].is_number());
    assert_eq!(c.all.pcc_channels, 26);
}

#[test]
fn too_little_overlap_is_an_error() {
    let a = trajectory(100, 60.0, 0.0, 0.0, 0.0);
    let b = trajectory(100, 60.0, 10.0, 0.0, 0.0);
    let e = compare(&a, &b, &CompareOptions::default()).unwrap_err();
    assert!(
        matches!(e, MetricsError::NoOverlap { overlap: 0, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("at least 4 are needed"));
    let mut bad = a.clone();
    bad.frame_rate_hz = 0.0;
    assert!(
        compare(&bad, &a, &no_lag())
            .unwrap_err()
            .to_string()
            .contains("candidate")
    );
}

#[test]
fn a_capture_is_compared_from_its_first_timecode() {
    let t = trajectory(180, 60.0, 0.0, 0.0, 0.7);
    // The capture: the same motion, timecodes from 01:02:03:10, some extra columns.
    let mut text = String::from("Timecode,BlendshapeCount");
    for c in LIVE_LINK_COLUMNS {
        text.push(',');
        text.push_str(c);
    }
    text.push('\n');
    for (i, pose) in t.frames.iter().enumerate() {
        let tc = livelink::format_timecode(3723.0 + (10 + i) as f64 / 60.0, 60.0);
        text.push_str(&tc);
        text.push_str(",61");
        for c in LIVE_LINK_COLUMNS {
            let v = Channel::from_name(c).map_or(0.0, |ch| pose.get(ch));
            text.push_str(&format!(",{v}"));
        }
        text.push('\n');
    }
    let capture = livelink::parse("cap.csv", &text, &ParseOptions::default()).unwrap();
    let c = compare_capture(&t, &capture, &CompareOptions::default()).unwrap();
    assert_eq!(c.lag_frames, 0);
    assert_eq!(c.overlap_frames, 180);
    assert!(c.all.mean_rmse < 1e-9);
}

/// Issue 12: frames where the phone lost the face (a held pose, not a measurement) are left
/// out of the comparison, so a perfect generated trajectory scores as perfect on a capture with
/// a long tracking gap; the same capture with the held frames counted scores worse.
#[test]
fn tracking_gaps_of_a_capture_are_left_out_of_the_metrics() {
    let t = trajectory(300, 60.0, 0.0, 0.0, 0.7);
    let mut text = String::from("Timecode,BlendshapeCount");
    for c in LIVE_LINK_COLUMNS {
        text.push(',');
        text.push_str(c);
    }
    text.push('\n');
    let gap = 100..160; // one second lost: longer than the 0.25 s bridged linearly
    for (i, pose) in t.frames.iter().enumerate() {
        text.push_str(&livelink::format_timecode(i as f64 / 60.0, 60.0));
        if gap.contains(&i) {
            text.push_str(",0\n");
            continue;
        }
        text.push_str(",61");
        for c in LIVE_LINK_COLUMNS {
            let v = Channel::from_name(c).map_or(0.0, |ch| pose.get(ch));
            text.push_str(&format!(",{v}"));
        }
        text.push('\n');
    }
    let capture = livelink::parse("gap.csv", &text, &ParseOptions::default()).unwrap();
    let options = CompareOptions {
        max_lag_s: 0.0,
        ..CompareOptions::default()
    };
    let skipped = compare_capture(&t, &capture, &options).unwrap();
    assert_eq!(skipped.overlap_frames, 300);
    assert_eq!(skipped.skipped_frames, 60, "the 60 lost frames, held");
    assert!(skipped.all.mean_rmse < 1e-9, "{}", skipped.all.mean_rmse);
    assert!(skipped.active.mean_pcc.unwrap() > 0.999_999);
    // Counting the held frames as measurements, as before, gets it wrong.
    let counted = compare(&t, &capture.resample(60.0), &options).unwrap();
    assert_eq!(counted.skipped_frames, 0);
    assert!(counted.all.mean_rmse > 1e-3, "{}", counted.all.mean_rmse);
    // Without a gap, skipping changes nothing, bit for bit.
    let whole = compare_skipping(&t, &t, &[false; 300], &options).unwrap();
    assert_eq!(whole, compare(&t, &t, &options).unwrap());
}
