//! Live Link Face CSV in the shapes real iPhone exports have (fixtures in
//! `tests/data/livelink/`, made for these tests): lost-tracking rows, 30 Hz on a 60 FPS
//! timecode, midnight, both spellings of the count column, 52 columns without rotations.

use lipcore::blendshape::Channel;
use lipcore::livelink::{self, Capture, ParseOptions};

fn read(name: &str, options: &ParseOptions) -> Capture {
    let path = format!("{}/tests/data/livelink/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    livelink::parse(name, &text, options).unwrap()
}

fn jaw(c: &Capture) -> Vec<f64> {
    c.poses.iter().map(|p| p.get(Channel::JawOpen)).collect()
}

#[test]
fn lost_tracking_rows_are_gaps_with_a_warning_not_errors() {
    let c = read("lost_tracking_60hz.csv", &ParseOptions::default());
    // 24 rows, 13 of them lost (`16:48:52:26.134,0`): 11 tracked rows remain.
    assert_eq!(c.poses.len(), 11);
    assert_eq!(c.gaps.len(), 2);
    assert_eq!(c.gaps[0].rows, 3);
    assert_eq!(c.gaps[0].first_line, 8);
    assert_eq!(c.gaps[1].rows, 10);
    assert!((c.gaps[0].duration_s() - 4.0 / 60.0).abs() < 1e-9);
    assert!((c.gaps[1].duration_s() - 11.0 / 60.0).abs() < 1e-9);
    assert!(c.gaps.iter().all(|g| !g.held));
    let warning = c
        .warnings
        .iter()
        .find(|w| w.contains("tracking lost"))
        .unwrap();
    assert!(warning.starts_with("lost_tracking_60hz.csv"), "{warning}");
    assert!(
        warning.contains("16:48:52:26.134–16:48:52:28.134"),
        "{warning}"
    );
    assert!(warning.contains("bridged linearly"), "{warning}");
    // Bridged linearly: the resampled trajectory has every frame, the gap interpolated.
    let t = c.resample(60.0);
    assert_eq!(t.len(), 24);
    let j = t.channel(Channel::JawOpen);
    for (i, v) in j.iter().enumerate() {
        assert!((v - (0.1 + 0.02 * i as f64)).abs() < 1e-9, "frame {i}: {v}");
    }
    assert!(c.gap_mask(60.0).iter().all(|m| !m));
}

#[test]
fn long_gaps_are_held_and_masked() {
    let options = ParseOptions {
        max_bridge_s: 0.1,
        ..ParseOptions::default()
    };
    let c = read("lost_tracking_60hz.csv", &options);
    assert!(!c.gaps[0].held && c.gaps[1].held);
    let warning = c
        .warnings
        .iter()
        .find(|w| w.contains("tracking lost"))
        .unwrap();
    assert!(
        warning.contains("held at the last tracked pose"),
        "{warning}"
    );
    let t = c.resample(60.0);
    let j = t.channel(Channel::JawOpen);
    // Held from the last tracked row (frame 11) until the next (frame 22).
    for v in &j[11..22] {
        assert!((v - (0.1 + 0.02 * 11.0)).abs() < 1e-9);
    }
    let mask = c.gap_mask(60.0);
    assert_eq!(mask.iter().filter(|m| **m).count(), 10);
    assert!(mask[12] && mask[21] && !mask[11] && !mask[22]);
}

#[test]
fn thirty_hz_on_a_sixty_fps_timecode_reads_at_its_own_times() {
    let c = read("30hz_on_60fps_timecode.csv", &ParseOptions::default());
    assert_eq!(c.poses.len(), 16);
    for (i, t) in c.times_s.iter().enumerate() {
        assert!((t - i as f64 / 30.0).abs() < 1e-9);
    }
    assert!(c.warnings.is_empty(), "{:?}", c.warnings);
    // At 60 Hz the frames between the 30 Hz rows are interpolated.
    let t = c.resample(60.0);
    assert_eq!(t.len(), 31);
    assert!((t.frames[1].get(Channel::JawOpen) - 0.11).abs() < 1e-9);
}

#[test]
fn timecodes_crossing_midnight_keep_counting() {
    let c = read("midnight.csv", &ParseOptions::default());
    assert_eq!(c.poses.len(), 10);
    for (i, t) in c.times_s.iter().enumerate() {
        assert!((t - i as f64 / 60.0).abs() < 1e-9, "row {i}: {t}");
    }
    assert_eq!(jaw(&c)[9], 0.1 + 0.02 * 9.0);
}

#[test]
fn fifty_two_columns_without_rotations_read_alike() {
    let c = read("arkit52.csv", &ParseOptions::default());
    assert_eq!(c.poses.len(), 8);
    assert_eq!(c.poses[3].get(Channel::JawOpen), 0.16);
    assert_eq!(c.poses[3].get(Channel::MouthClose), 0.05);
}

#[test]
fn short_rows_with_values_are_errors_and_lost_rows_at_the_ends_are_dropped() {
    // A row with the count 61 but too few values is a broken file, not lost tracking.
    let path = format!(
        "{}/tests/data/livelink/arkit52.csv",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut text = std::fs::read_to_string(path).unwrap();
    text.push_str("12:00:00:09,52,0.1,0.2\n");
    let err = livelink::parse("x.csv", &text, &ParseOptions::default()).unwrap_err();
    assert!(
        err.to_string().contains("line 10: expected 54 fields"),
        "{err}"
    );
    // Lost rows at the very start and end are dropped, and said so.
    let mut text = String::new();
    let path = format!(
        "{}/tests/data/livelink/arkit52.csv",
        env!("CARGO_MANIFEST_DIR")
    );
    let original = std::fs::read_to_string(path).unwrap();
    let mut lines = original.lines();
    text.push_str(lines.next().unwrap());
    text.push_str("\n11:59:59:59,0\n");
    for l in lines {
        text.push_str(l);
        text.push('\n');
    }
    text.push_str("12:00:00:08,0\n");
    let c = livelink::parse("y.csv", &text, &ParseOptions::default()).unwrap();
    assert_eq!(c.poses.len(), 8);
    assert!((c.times_s[0] - 1.0 / 60.0).abs() < 1e-9);
    let w = c
        .warnings
        .iter()
        .find(|w| w.contains("tracking lost"))
        .unwrap();
    assert!(
        w.contains("1 lost row(s) before") && w.contains("1 lost row(s) after"),
        "{w}"
    );
}
