//! WAV decoding at the boundary: every accepted encoding decodes to the same mono signal that
//! hound's own sample iterator gives (averaged over channels), rejected inputs are errors that
//! name the file and the problem, and no byte string makes the decoder panic.

use std::io::Cursor;

use lipcore::audio::{AudioError, decode_wav};
use lipcore_testkit::material;
use proptest::prelude::*;

/// A test signal: a 220 Hz sine at 0.6 with a little of a 1 kHz one, per channel shifted.
fn signal(frames: usize, channels: u16, rate: u32) -> Vec<Vec<f64>> {
    (0..frames)
        .map(|k| {
            let t = k as f64 / f64::from(rate);
            (0..channels)
                .map(|c| {
                    0.6 * (2.0 * std::f64::consts::PI * 220.0 * t + f64::from(c)).sin()
                        + 0.1 * (2.0 * std::f64::consts::PI * 1000.0 * t).sin()
                })
                .collect()
        })
        .collect()
}

/// Writes `frames` with hound in the given encoding.
fn write(frames: &[Vec<f64>], channels: u16, rate: u32, bits: u16, float: bool) -> Vec<u8> {
    let spec = hound::WavSpec {
        channels,
        sample_rate: rate,
        bits_per_sample: bits,
        sample_format: if float {
            hound::SampleFormat::Float
        } else {
            hound::SampleFormat::Int
        },
    };
    let mut out = Cursor::new(Vec::new());
    let mut w = hound::WavWriter::new(&mut out, spec).unwrap();
    let full = f64::from(1u32 << (bits - 1)) - 1.0;
    for frame in frames {
        for &v in frame {
            if float {
                w.write_sample(v as f32).unwrap();
            } else if bits == 8 {
                w.write_sample((v * full).round() as i8).unwrap();
            } else if bits == 16 {
                w.write_sample((v * full).round() as i16).unwrap();
            } else {
                w.write_sample((v * full).round() as i32).unwrap();
            }
        }
    }
    w.finalize().unwrap();
    out.into_inner()
}

/// What hound's iterator decodes, as mono averages.
fn reference(bytes: &[u8]) -> Vec<f32> {
    let mut r = hound::WavReader::new(Cursor::new(bytes)).unwrap();
    let spec = r.spec();
    let ch = usize::from(spec.channels);
    let values: Vec<f32> = match spec.sample_format {
        hound::SampleFormat::Float => r.samples::<f32>().map(|s| s.unwrap()).collect(),
        hound::SampleFormat::Int => {
            let scale = 1.0 / f64::from(1u32 << (spec.bits_per_sample - 1));
            r.samples::<i32>()
                .map(|s| (f64::from(s.unwrap()) * scale) as f32)
                .collect()
        }
    };
    values
        .chunks(ch)
        .map(|f| f.iter().sum::<f32>() / ch as f32)
        .collect()
}

fn check(bits: u16, float: bool, channels: u16, rate: u32) {
    let frames = signal(rate as usize / 10, channels, rate);
    let bytes = write(&frames, channels, rate, bits, float);
    let audio = decode_wav("t.wav", &bytes).unwrap();
    assert_eq!(audio.sample_rate_hz, rate);
    assert_eq!(audio.samples.len(), frames.len());
    let expected = reference(&bytes);
    for (k, (a, b)) in audio.samples.iter().zip(&expected).enumerate() {
        assert!(
            (a - b).abs() <= 1e-6,
            "{bits}-bit float={float} ch={channels} frame {k}: {a} vs {b}"
        );
    }
    // And the signal itself, within the format's quantisation.
    let step = if float {
        1e-6
    } else {
        2.0 / f64::from(1u32 << (bits - 1))
    };
    for (k, (a, frame)) in audio.samples.iter().zip(&frames).enumerate() {
        let mean = frame.iter().sum::<f64>() / frame.len() as f64;
        assert!(
            (f64::from(*a) - mean).abs() <= step + 1e-6,
            "frame {k}: {a} vs {mean}"
        );
    }
}

#[test]
fn every_accepted_encoding_decodes_like_hound() {
    for (bits, float) in [
        (8, false),
        (16, false),
        (24, false),
        (32, false),
        (32, true),
    ] {
        for channels in [1, 2, 6] {
            check(bits, float, channels, 16_000);
        }
    }
    for rate in [8_000, 11_025, 16_000, 22_050, 32_000, 44_100, 48_000] {
        check(16, false, 1, rate);
    }
}

/// A mono WAVE_FORMAT_EXTENSIBLE file with `valid` bits in `container`-byte containers;
/// `samples` are full-scale `i32`s, stored left-justified.
fn extensible(samples: &[i32], rate: u32, valid: u16, container: u16) -> Vec<u8> {
    let mut b = Vec::new();
    let data_len = (samples.len() * usize::from(container)) as u32;
    b.extend_from_slice(b"RIFF");
    b.extend_from_slice(&(4 + 8 + 40 + 8 + data_len).to_le_bytes());
    b.extend_from_slice(b"WAVEfmt ");
    b.extend_from_slice(&40u32.to_le_bytes());
    b.extend_from_slice(&0xFFFEu16.to_le_bytes()); // extensible
    b.extend_from_slice(&1u16.to_le_bytes()); // channels
    b.extend_from_slice(&rate.to_le_bytes());
    b.extend_from_slice(&(rate * u32::from(container)).to_le_bytes());
    b.extend_from_slice(&container.to_le_bytes()); // block align
    b.extend_from_slice(&(container * 8).to_le_bytes()); // container bits
    b.extend_from_slice(&22u16.to_le_bytes()); // cbSize
    b.extend_from_slice(&valid.to_le_bytes()); // valid bits
    b.extend_from_slice(&4u32.to_le_bytes()); // channel mask
    b.extend_from_slice(&[
        0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x10, 0x00, 0x80, 0x00, 0x00, 0xAA, 0x00, 0x38, 0x9B,
        0x71,
    ]); // KSDATAFORMAT_SUBTYPE_PCM
    b.extend_from_slice(b"data");
    b.extend_from_slice(&data_len.to_le_bytes());
    for s in samples {
        // Keep the top `valid` bits, then the top `container` bytes.
        let kept = s & !((1i64 << (32 - valid)) - 1) as i32;
        b.extend_from_slice(&kept.to_le_bytes()[4 - usize::from(container)..]);
    }
    b
}

#[test]
fn fewer_valid_bits_than_the_container_are_left_justified() {
    let samples = [0, 1 << 30, -(1 << 30), i32::MAX, i32::MIN];
    let expected = [0.0, 0.5, -0.5, 1.0, -1.0];
    for (valid, container) in [(24, 4), (20, 3), (12, 2), (32, 4)] {
        let audio = decode_wav("x.wav", &extensible(&samples, 16_000, valid, container)).unwrap();
        for (a, e) in audio.samples.iter().zip(expected) {
            assert!((a - e).abs() < 1e-3, "{valid} in {container}: {a} vs {e}");
        }
    }
}

fn error(bytes: &[u8]) -> String {
    decode_wav("speech.wav", bytes).unwrap_err().to_string()
}

#[test]
fn bad_rates_are_errors_naming_the_rate_and_range() {
    for rate in [4_000, 7_999, 48_001, 96_000] {
        let bytes = write(&signal(100, 1, rate), 1, rate, 16, false);
        let err = decode_wav("speech.wav", &bytes).unwrap_err();
        assert!(matches!(err, AudioError::SampleRate { .. }));
        let msg = err.to_string();
        assert!(
            msg.starts_with("speech.wav: ") && msg.contains(&rate.to_string()),
            "{msg}"
        );
        assert!(msg.contains("8000") && msg.contains("48000"), "{msg}");
    }
}

#[test]
fn non_finite_floats_name_the_sample() {
    let mut frames = signal(1000, 2, 16_000);
    frames[321][1] = f64::NAN;
    let bytes = write(&frames, 2, 16_000, 32, true);
    let msg = error(&bytes);
    assert!(
        msg.contains("sample 321") && msg.contains("channel 1") && msg.contains("NaN"),
        "{msg}"
    );
    frames[321][1] = 0.0;
    frames[7][0] = f64::INFINITY;
    let msg = error(&write(&frames, 2, 16_000, 32, true));
    assert!(msg.contains("sample 7") && msg.contains("inf"), "{msg}");
}

#[test]
fn empty_truncated_and_foreign_files_are_errors() {
    let empty = write(&[], 1, 16_000, 16, false);
    assert!(error(&empty).contains("no audio"), "{}", error(&empty));

    let full = write(&signal(1600, 1, 16_000), 1, 16_000, 16, false);
    let cut = &full[..full.len() - 1001];
    let msg = error(cut);
    assert!(msg.contains("truncated") && msg.contains("1600"), "{msg}");
    let header_only = &full[..30];
    assert!(
        error(header_only).starts_with("speech.wav: not a readable WAV file"),
        "{}",
        error(header_only)
    );

    for (bytes, what) in [
        (&b""[..], "empty"),
        (&b"ID3\x03\x00 not a wav at all"[..], "mp3"),
        (&b"RIFF\x24\x00\x00\x00AVI LIST"[..], "avi"),
        (&b"fLaC\x00\x00\x00\x22"[..], "flac"),
    ] {
        let msg = error(bytes);
        assert!(msg.starts_with("speech.wav: "), "{what}: {msg}");
    }

    // 64-bit float is not supported by hound: a clear error, not a panic.
    let mut f64_wav = write(&signal(10, 1, 16_000), 1, 16_000, 32, true);
    f64_wav[34] = 64; // bits per sample
    f64_wav[32] = 8; // block align
    f64_wav[28..32].copy_from_slice(&(16_000u32 * 8).to_le_bytes());
    // Issue 16: it said "bits per sample is not 32"; it says what the file is and what to do.
    let msg = error(&f64_wav);
    assert!(
        msg.starts_with("speech.wav: unsupported WAV encoding: ") && msg.contains("64-bit float"),
        "{msg}"
    );
}

#[test]
fn committed_variants_decode() {
    let dir = material::speech_dir();
    for clip in material::clips(&dir) {
        let name = format!("{}.wav", clip.id);
        let audio = decode_wav(&name, &std::fs::read(dir.join(&name)).unwrap()).unwrap();
        assert_eq!(audio.sample_rate_hz, clip.sample_rate_hz, "{name}");
        assert!(
            (audio.duration_s() - clip.duration_s).abs() < 0.01,
            "{name}"
        );
        let peak = audio.samples.iter().fold(0.0f32, |m, s| m.max(s.abs()));
        assert!(peak > 0.01 && peak <= 1.0, "{name}: peak {peak}");
    }
    let formats: std::collections::BTreeSet<(String, u16)> = material::clips(&dir)
        .into_iter()
        .map(|c| (c.format, c.channels))
        .collect();
    assert!(formats.len() >= 4, "{formats:?}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
        let _ = decode_wav("random.wav", &bytes);
    }

    #[test]
    fn corrupted_and_truncated_wavs_never_panic(
        cut in 0usize..400,
        flips in proptest::collection::vec((0usize..200, any::<u8>()), 0..6),
    ) {
        let mut bytes = write(&signal(80, 2, 16_000), 2, 16_000, 24, false);
        for (at, value) in flips {
            if let Some(b) = bytes.get_mut(at % 80) {
                *b = value;
            }
        }
        bytes.truncate(cut.min(bytes.len()));
        match decode_wav("mangled.wav", &bytes) {
            Ok(audio) => prop_assert!(audio.samples.iter().all(|s| s.is_finite())),
            Err(e) => prop_assert!(e.to_string().starts_with("mangled.wav: ")),
        }
    }
}
