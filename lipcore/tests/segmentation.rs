//! Accuracy of audio-only syllable timing on the committed espeak-ng test set
//! (`tests/data/speech`): per file and per set, the median and 90th percentile of the absolute
//! syllable-onset error against espeak-ng's exact boundaries, with the targets of issue 2
//! (median ≤ 30 ms, p90 ≤ 60 ms) asserted for the development and the held-out set alike.
//!
//! Set `LIPBENCH_SPEECH_DIR=DIR` to measure another set made by
//! `tools/espeak-timing/regenerate.sh MANIFEST DIR`, `LIPBENCH_SEG_DETAIL=1` to print every syllable's error, and `LIPBENCH_SEG_SET=dev` to
//! run one set (or one clip) only (tuning looks at the development set alone).

use lipcore::audio::decode_wav;
use lipcore::timing::{SourceAudio, TimingConfig, TimingSource, time};
use lipcore_testkit::material;

#[test]
fn onset_errors_meet_the_targets_on_dev_and_heldout() {
    // Any directory written by tools/espeak-timing/regenerate.sh can be measured instead.
    let dir = std::env::var_os("LIPBENCH_SPEECH_DIR").map_or_else(material::speech_dir, Into::into);
    let detail = std::env::var_os("LIPBENCH_SEG_DETAIL").is_some();
    let config = TimingConfig::default();
    let mut by_set: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    let only = std::env::var("LIPBENCH_SEG_SET").ok();
    for clip in material::clips(&dir) {
        if only
            .as_ref()
            .is_some_and(|only| *only != clip.set && *only != clip.id)
        {
            continue;
        }
        let name = format!("{}.wav", clip.id);
        let bytes = std::fs::read(dir.join(&name)).unwrap();
        let audio = decode_wav(&name, &bytes).unwrap();
        let transcript = material::transcript(&clip.hanzi, &clip.pinyin);
        let utterance = time(
            &transcript,
            TimingSource::Audio(SourceAudio {
                source_name: &name,
                audio: &audio,
            }),
            &config,
        )
        .unwrap();
        let truth = material::truth(&dir, &clip.id);
        assert_eq!(utterance.syllables.len(), truth.len(), "{}", clip.id);
        let errors: Vec<f64> = utterance
            .syllables
            .iter()
            .zip(&truth)
            .map(|(s, t)| (s.start_s - t.start_s).abs() * 1000.0)
            .collect();
        if detail {
            for (s, t) in utterance.syllables.iter().zip(&truth) {
                println!(
                    "  {} {} {:<6} true {:7.3}–{:7.3}  got {:7.3}–{:7.3}  onset error {:+6.0} ms",
                    clip.id,
                    t.text,
                    s.syllable.pinyin,
                    t.start_s,
                    t.end_s,
                    s.start_s,
                    s.end_s,
                    (s.start_s - t.start_s) * 1000.0
                );
            }
        }
        let (median, p90) = material::median_p90(&errors);
        let worst = errors.iter().copied().fold(0.0, f64::max);
        println!(
            "{:<8} {:<8} {:>5} Hz {:>2} syl  median {:5.1} ms  p90 {:5.1} ms  worst {:5.1} ms",
            clip.id,
            clip.set,
            clip.sample_rate_hz,
            errors.len(),
            median,
            p90,
            worst
        );
        by_set.entry(clip.set.clone()).or_default().extend(errors);
    }
    let mut all = Vec::new();
    for (set, errors) in &by_set {
        let (median, p90) = material::median_p90(errors);
        let worst = errors.iter().copied().fold(0.0, f64::max);
        println!(
            "set {set:<8} {:>4} syllables  median {median:5.1} ms  p90 {p90:5.1} ms  worst {worst:5.1} ms",
            errors.len()
        );
        all.extend_from_slice(errors);
    }
    let (median, p90) = material::median_p90(&all);
    println!(
        "overall  {:>4} syllables  median {median:5.1} ms  p90 {p90:5.1} ms",
        all.len()
    );
    for (set, errors) in &by_set {
        let (median, p90) = material::median_p90(errors);
        assert!(
            median <= 30.0,
            "{set}: median onset error {median:.1} ms > 30 ms"
        );
        assert!(p90 <= 60.0, "{set}: p90 onset error {p90:.1} ms > 60 ms");
    }
}

/// The boundary files agree with the audio: silence entries are at the noise floor, sound
/// starts right at each onset after silence, and every syllable holds speech.
#[test]
fn boundary_files_agree_with_the_audio() {
    for dir in [material::speech_dir(), material::scenario_dir()] {
        for clip in material::clips(&dir) {
            let name = format!("{}.wav", clip.id);
            let audio = decode_wav(&name, &std::fs::read(dir.join(&name)).unwrap()).unwrap();
            let frame_rate_hz = 200.0;
            let n = (audio.duration_s() * frame_rate_hz) as usize;
            let env = lipcore::audio::rms_envelope(&audio, frame_rate_hz, 0.01, n);
            let level = |a: f64, b: f64| {
                let (i, j) = (
                    (a * frame_rate_hz).ceil() as usize,
                    (b * frame_rate_hz) as usize,
                );
                env[i.min(n)..j.min(n).max(i.min(n))]
                    .iter()
                    .copied()
                    .fold(0.0, f64::max)
            };
            let bytes = std::fs::read(dir.join(format!("{}.json", clip.id))).unwrap();
            let entries: Vec<material::Truth> = serde_json::from_slice(&bytes).unwrap();
            // The noise floor: the quietest 10 ms inside the leading silence.
            let lead = &entries[0];
            assert!(lead.text.is_empty(), "{name}: starts with silence");
            let floor = level(lead.start_s + 0.01, lead.end_s - 0.01);
            let peak = env.iter().copied().fold(0.0, f64::max);
            for (k, e) in entries.iter().enumerate() {
                if e.text.is_empty() {
                    // Silence, well below the speech (5 ms margins for the window).
                    let inside = level(e.start_s + 0.005, e.end_s - 0.005);
                    assert!(
                        inside <= floor * 2.0 + peak * 0.01,
                        "{name}: silence {k} holds sound ({inside} vs floor {floor})"
                    );
                } else {
                    let loudest = level(e.start_s, e.end_s);
                    assert!(
                        loudest > 10.0 * floor.max(peak * 0.003),
                        "{name}: `{}` holds no speech",
                        e.text
                    );
                    if k > 0 && entries[k - 1].text.is_empty() {
                        // Sound begins within 15 ms of an onset after silence.
                        let start = level(e.start_s, e.start_s + 0.015);
                        assert!(
                            start > 1.25 * floor && start > peak * 0.001,
                            "{name}: nothing at the onset of `{}`",
                            e.text
                        );
                    }
                }
            }
        }
    }
}
