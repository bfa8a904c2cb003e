//! Text-only timing and audio segmentation on synthetic input: the rules as documented, the
//! invariants of every utterance (property tests), and clear errors for audio without speech.

use lipcore::audio::Audio;
use lipcore::syllable::{Diagnostic, PauseKind, Syllable, Transcript, TranscriptItem, Utterance};
use lipcore::timing::{SourceAudio, TimingConfig, TimingError, TimingSource, time};
use lipcore::viseme::VisemeId;
use lipcore_testkit::material;
use proptest::prelude::*;

/// Invariants every utterance keeps: spans increasing and non-overlapping inside
/// `[0, duration]`, slots contiguous over each syllable, pauses sorted, disjoint and clear of
/// the syllables.
fn check_utterance(u: &Utterance) {
    let mut t = 0.0;
    for s in &u.syllables {
        assert!(
            s.start_s >= t - 1e-12 && s.end_s > s.start_s,
            "{:?}",
            (s.start_s, s.end_s, t)
        );
        assert_eq!(s.slots.len(), s.syllable.visemes.len());
        assert_eq!(s.slots.first().map(|x| x.start_s), Some(s.start_s));
        assert_eq!(s.slots.last().map(|x| x.end_s), Some(s.end_s));
        for pair in s.slots.windows(2) {
            assert_eq!(pair[0].end_s, pair[1].start_s);
        }
        t = s.end_s;
    }
    assert!(t <= u.duration_s + 1e-9);
    let mut p_end = 0.0;
    for p in &u.pauses {
        assert!(
            p.start_s >= p_end - 1e-12 && p.end_s > p.start_s,
            "{:?}",
            u.pauses
        );
        for s in &u.syllables {
            assert!(
                p.end_s <= s.start_s + 1e-9 || p.start_s >= s.end_s - 1e-9,
                "pause {p:?} overlaps {}",
                s.syllable.text
            );
        }
        p_end = p.end_s;
    }
    assert!(p_end <= u.duration_s + 1e-9);
}

fn text_only(t: &Transcript, config: &TimingConfig) -> Utterance {
    let u = time(t, TimingSource::Text, config).unwrap();
    check_utterance(&u);
    u
}

fn spans(u: &Utterance) -> Vec<(f64, f64)> {
    u.syllables.iter().map(|s| (s.start_s, s.end_s)).collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

#[test]
fn text_only_uses_the_default_rate_and_silences() {
    let config = TimingConfig::default();
    let u = text_only(
        &material::transcript("一个大西瓜", "yi2 ge4 da4 xi1 gua1"),
        &config,
    );
    let d = 1.0 / config.speaking_rate_syl_per_s;
    for (k, (a, b)) in spans(&u).into_iter().enumerate() {
        assert!(
            close(a, 0.2 + k as f64 * d) && close(b, 0.2 + (k + 1) as f64 * d),
            "{k}: {a} {b}"
        );
    }
    assert!(close(u.duration_s, 0.4 + 5.0 * d));
    assert_eq!(u.pauses.len(), 2);
}

#[test]
fn text_only_punctuation_pauses_and_neutral_tones() {
    let config = TimingConfig::default();
    let u = text_only(
        &material::transcript("师傅，你好。", "shi1 fu5，ni3 hao3。"),
        &config,
    );
    let s = spans(&u);
    // 4 syllables take 4 / 4.5 s; fu5 weighs 0.6.
    let unit = (4.0 / 4.5) / 3.6;
    assert!(close(s[0].1 - s[0].0, unit) && close(s[1].1 - s[1].0, 0.6 * unit));
    assert!(close(s[2].0 - s[1].1, 0.25), "short pause at the comma");
    // The final full stop lengthens the trailing silence to the long pause.
    assert!(close(u.duration_s - s[3].1, 0.5));
    let pause_lengths: Vec<f64> = u.pauses.iter().map(|p| p.end_s - p.start_s).collect();
    assert_eq!(pause_lengths.len(), 3);
    assert!(close(pause_lengths[1], 0.25));
}

#[test]
fn text_only_punctuation_runs_count_once_as_the_longest() {
    let config = TimingConfig::default();
    let u = text_only(
        &material::transcript("你好，。！再见", "ni3 hao3，。！zai4 jian4"),
        &config,
    );
    let s = spans(&u);
    assert!(close(s[2].0 - s[1].1, 0.5));
    let lead = material::transcript("，你好", "，ni3 hao3");
    let u = text_only(&lead, &config);
    assert!(close(u.syllables[0].start_s, 0.25));
}

#[test]
fn diagnostics_pass_through_and_empty_transcripts_are_errors() {
    let mut t = material::transcript("你好", "ni3 hao3");
    t.diagnostics.push(Diagnostic {
        position: 2,
        message: "skipped `A`".to_string(),
    });
    let u = text_only(&t, &TimingConfig::default());
    assert_eq!(u.diagnostics, t.diagnostics);
    let empty = Transcript::default();
    assert_eq!(
        time(&empty, TimingSource::Text, &TimingConfig::default()),
        Err(TimingError::NoSyllables)
    );
    let only_pauses = Transcript {
        items: vec![TranscriptItem::Pause {
            kind: PauseKind::Long,
            position: 0,
        }],
        diagnostics: vec![],
    };
    assert!(time(&only_pauses, TimingSource::Text, &TimingConfig::default()).is_err());
    let bad = TimingConfig {
        speaking_rate_syl_per_s: -1.0,
        ..TimingConfig::default()
    };
    let err = time(&t, TimingSource::Text, &bad).unwrap_err().to_string();
    assert!(err.contains("speaking_rate_syl_per_s"), "{err}");
}

/// Synthetic "speech": harmonic vowel bursts with 10 ms ramps, separated by the given
/// silences; returns the audio and the true onsets.
fn bursts(
    rate: u32,
    lead_s: f64,
    parts: &[(f64, f64)],
    trail_s: f64,
    noise: f32,
) -> (Audio, Vec<f64>) {
    let mut samples = Vec::new();
    let mut onsets = Vec::new();
    let mut seed = 12345u32;
    let mut noise_sample = move || {
        seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (seed >> 8) as f32 / 16_777_216.0 - 0.5
    };
    let push_silence = |samples: &mut Vec<f32>, s: f64, n: &mut dyn FnMut() -> f32| {
        for _ in 0..(s * f64::from(rate)) as usize {
            samples.push(noise * n());
        }
    };
    push_silence(&mut samples, lead_s, &mut noise_sample);
    for (k, &(dur_s, gap_s)) in parts.iter().enumerate() {
        onsets.push(samples.len() as f64 / f64::from(rate));
        let n = (dur_s * f64::from(rate)) as usize;
        let f0 = 120.0 + 15.0 * k as f64;
        for i in 0..n {
            let t = i as f64 / f64::from(rate);
            let ramp = (t / 0.01).min((dur_s - t) / 0.01).clamp(0.0, 1.0);
            let v: f64 = (1..6)
                .map(|h| (2.0 * std::f64::consts::PI * f0 * h as f64 * t).sin() / h as f64)
                .sum();
            samples.push((0.3 * ramp * v) as f32 + noise * noise_sample());
        }
        push_silence(&mut samples, gap_s, &mut noise_sample);
    }
    push_silence(&mut samples, trail_s, &mut noise_sample);
    (
        Audio {
            sample_rate_hz: rate,
            samples,
        },
        onsets,
    )
}

fn syllables(n: usize, pause_after: &[usize]) -> Transcript {
    let mut items = Vec::new();
    for k in 0..n {
        items.push(TranscriptItem::Syllable(Syllable {
            text: "啊".to_string(),
            position: items.len(),
            pinyin: "a1".to_string(),
            initial: String::new(),
            final_: "a".to_string(),
            visemes: vec![VisemeId::V8A],
            lang: Default::default(),
        }));
        if pause_after.contains(&k) {
            items.push(TranscriptItem::Pause {
                kind: PauseKind::Short,
                position: items.len(),
            });
        }
    }
    Transcript {
        items,
        diagnostics: vec![],
    }
}

fn from_audio(t: &Transcript, audio: &Audio) -> Result<Utterance, TimingError> {
    time(
        t,
        TimingSource::Audio(SourceAudio {
            source_name: "synth.wav",
            audio,
        }),
        &TimingConfig::default(),
    )
}

#[test]
fn bursts_are_found_and_the_punctuated_gap_is_the_pause() {
    for rate in [8_000, 16_000, 44_100] {
        for noise in [0.0, 0.003] {
            let parts = [
                (0.2, 0.03),
                (0.18, 0.03),
                (0.22, 0.3),
                (0.2, 0.03),
                (0.25, 0.0),
            ];
            let (audio, onsets) = bursts(rate, 0.4, &parts, 0.4, noise);
            let u = from_audio(&syllables(5, &[2]), &audio).unwrap();
            check_utterance(&u);
            // After a short gap inside speech a syllable starts where the gap starts (a
            // closure belongs to the syllable after it); after the pause, where sound resumes.
            let expected: Vec<f64> = (0..5)
                .map(|k| {
                    if k == 0 || k == 3 {
                        onsets[k]
                    } else {
                        onsets[k - 1] + parts[k - 1].0
                    }
                })
                .collect();
            for (s, t) in u.syllables.iter().zip(&expected) {
                assert!(
                    (s.start_s - t).abs() < 0.015,
                    "{rate} Hz noise {noise}: {} vs {t}",
                    s.start_s
                );
            }
            // Leading silence, the 0.3 s pause after syllable 3, trailing silence.
            assert_eq!(u.pauses.len(), 3, "{:?}", u.pauses);
            assert!((u.pauses[1].start_s - (onsets[2] + 0.22)).abs() < 0.015);
            assert!(u.diagnostics.is_empty(), "{:?}", u.diagnostics);
        }
    }
}

#[test]
fn a_comma_without_a_pause_in_the_audio_is_a_diagnostic() {
    let (audio, _) = bursts(
        16_000,
        0.3,
        &[(0.25, 0.0), (0.25, 0.0), (0.25, 0.0)],
        0.3,
        0.0,
    );
    let u = from_audio(&syllables(3, &[0]), &audio).unwrap();
    check_utterance(&u);
    assert_eq!(u.syllables.len(), 3);
    assert_eq!(u.diagnostics.len(), 1, "{:?}", u.diagnostics);
    assert_eq!(u.diagnostics[0].position, 1);
    assert!(
        u.diagnostics[0].message.contains("synth.wav")
            && u.diagnostics[0].message.contains("comma")
    );
}

#[test]
fn far_more_syllables_than_the_speech_holds_still_gives_every_syllable_a_span() {
    let (audio, _) = bursts(16_000, 0.2, &[(0.3, 0.0)], 0.2, 0.0);
    let u = from_audio(&syllables(60, &[10, 30]), &audio).unwrap();
    check_utterance(&u);
    assert_eq!(u.syllables.len(), 60);
    let one = from_audio(&syllables(1, &[]), &audio).unwrap();
    check_utterance(&one);
    assert!(
        (one.syllables[0].start_s - 0.2).abs() < 0.01
            && (one.syllables[0].end_s - 0.5).abs() < 0.01
    );
}

#[test]
fn audio_without_speech_is_an_error_naming_the_file() {
    let t = syllables(3, &[]);
    let silent = Audio {
        sample_rate_hz: 16_000,
        samples: vec![0.0; 16_000],
    };
    let (noise_only, _) = bursts(16_000, 1.0, &[], 0.0, 0.01);
    let bad = [
        silent,
        noise_only,
        Audio {
            sample_rate_hz: 0,
            samples: vec![0.1; 100],
        },
        Audio {
            sample_rate_hz: 16_000,
            samples: vec![],
        },
        Audio {
            sample_rate_hz: 16_000,
            samples: vec![0.1, f32::NAN, 0.2],
        },
    ];
    for audio in &bad {
        let err = from_audio(&t, audio).unwrap_err().to_string();
        assert!(err.starts_with("synth.wav: "), "{err}");
    }
}

#[test]
fn segmentation_is_deterministic() {
    let dir = material::speech_dir();
    let bytes = std::fs::read(dir.join("dev05.wav")).unwrap();
    let audio = lipcore::audio::decode_wav("dev05.wav", &bytes).unwrap();
    let clip = material::clips(&dir)
        .into_iter()
        .find(|c| c.id == "dev05")
        .unwrap();
    let t = material::transcript(&clip.hanzi, &clip.pinyin);
    let bits = |u: &Utterance| -> Vec<u64> {
        u.syllables
            .iter()
            .flat_map(|s| [s.start_s.to_bits(), s.end_s.to_bits()])
            .chain(
                u.pauses
                    .iter()
                    .flat_map(|p| [p.start_s.to_bits(), p.end_s.to_bits()]),
            )
            .collect()
    };
    let a = bits(&from_audio(&t, &audio).unwrap());
    let b = bits(&from_audio(&t, &audio).unwrap());
    assert_eq!(a, b);
}

fn random_transcript(n: usize, pauses: &[bool], neutral: &[bool]) -> Transcript {
    let mut items = Vec::new();
    for k in 0..n {
        let tone = if neutral.get(k).copied().unwrap_or(false) {
            5
        } else {
            1 + k % 4
        };
        items.push(TranscriptItem::Syllable(Syllable {
            text: "字".to_string(),
            position: items.len(),
            pinyin: format!("ba{tone}"),
            initial: "b".to_string(),
            final_: "a".to_string(),
            visemes: vec![VisemeId::V1Bpm, VisemeId::V8A],
            lang: Default::default(),
        }));
        if pauses.get(k).copied().unwrap_or(false) {
            let kind = if k % 2 == 0 {
                PauseKind::Short
            } else {
                PauseKind::Long
            };
            items.push(TranscriptItem::Pause {
                kind,
                position: items.len(),
            });
        }
    }
    Transcript {
        items,
        diagnostics: vec![],
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn text_only_timing_keeps_the_invariants_and_the_rate(
        n in 1usize..60,
        pauses in proptest::collection::vec(any::<bool>(), 60),
        neutral in proptest::collection::vec(any::<bool>(), 60),
        rate in 1.0f64..10.0,
    ) {
        let config = TimingConfig { speaking_rate_syl_per_s: rate, ..TimingConfig::default() };
        let u = text_only(&random_transcript(n, &pauses, &neutral), &config);
        prop_assert_eq!(u.syllables.len(), n);
        let speech: f64 = u.syllables.iter().map(|s| s.end_s - s.start_s).sum();
        prop_assert!((speech - n as f64 / rate).abs() < 1e-9);
    }

    #[test]
    fn segmentation_keeps_the_invariants_on_any_bursts(
        parts in proptest::collection::vec((0.03f64..0.4, 0.0f64..0.5), 1..12),
        n in 1usize..25,
        pauses in proptest::collection::vec(any::<bool>(), 25),
        noise in 0.0f32..0.02,
        rate in prop_oneof![Just(8_000u32), Just(16_000), Just(22_050)],
    ) {
        let (audio, _) = bursts(rate, 0.1, &parts, 0.1, noise);
        match from_audio(&random_transcript(n, &pauses, &[]), &audio) {
            Ok(u) => {
                check_utterance(&u);
                prop_assert_eq!(u.syllables.len(), n);
                prop_assert_eq!(u.duration_s, audio.duration_s());
            }
            Err(e) => prop_assert!(e.to_string().starts_with("synth.wav: no speech"), "{}", e),
        }
    }
}
