//! Audio: WAV decoding into mono samples, and the short-time RMS envelope.
//!
//! [`decode_wav`] reads the bytes of a RIFF/WAVE file with `hound`: 8–48 kHz, 8/16/24/32-bit
//! integer PCM or 32-bit IEEE float, plain or `WAVE_FORMAT_EXTENSIBLE` headers, any channel count
//! (downmixed to mono by averaging the channels). Anything else — a file that is not WAV, a
//! truncated data chunk, an unsupported encoding or rate, non-finite float samples, no samples
//! at all — is an [`AudioError`] naming the file and the problem; no input panics.
//!
//! Integer samples are scaled by the container's full scale so that it maps to `[-1, 1)` (a
//! sample with fewer valid bits than its container is left-justified, as WAVE_FORMAT_EXTENSIBLE
//! requires — 24 valid bits in 32-bit containers read correctly); float samples are taken as
//! they are (nominally in `[-1, 1]`; louder floats are kept, not clipped).
//!
//! hound parses and validates the header; the data chunk is then converted here in bulk,
//! because hound's per-sample iterator is an order of magnitude slower and the timing stage
//! must run thousands of times faster than real time.

use std::io::Cursor;

/// Lowest sample rate accepted by [`decode_wav`], Hz (telephone band).
pub const MIN_SAMPLE_RATE_HZ: u32 = 8_000;
/// Highest sample rate accepted by [`decode_wav`], Hz.
pub const MAX_SAMPLE_RATE_HZ: u32 = 48_000;

/// Mono audio: samples at a fixed rate, nominally in `[-1, 1]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Audio {
    /// Samples per second, Hz.
    pub sample_rate_hz: u32,
    /// The samples, in time order; sample `k` is at `k / sample_rate_hz` seconds.
    pub samples: Vec<f32>,
}

impl Audio {
    /// Length of the audio, seconds (`0` when the sample rate is `0`).
    pub fn duration_s(&self) -> f64 {
        if self.sample_rate_hz == 0 {
            return 0.0;
        }
        self.samples.len() as f64 / f64::from(self.sample_rate_hz)
    }
}

/// What went wrong decoding a WAV file. Every message starts with the file's name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[allow(missing_docs)] // fields are named for what they hold
pub enum AudioError {
    #[error("{source_name}: not a readable WAV file: {reason}")]
    NotWav { source_name: String, reason: String },
    #[error("{source_name}: unsupported WAV encoding: {what}")]
    Unsupported { source_name: String, what: String },
    #[error(
        "{source_name}: sample rate {sample_rate_hz} Hz is outside the accepted range \
         {min_hz}–{max_hz} Hz"
    )]
    SampleRate {
        source_name: String,
        sample_rate_hz: u32,
        min_hz: u32,
        max_hz: u32,
    },
    #[error(
        "{source_name}: truncated: the header declares {declared_frames} sample frames but the \
         data ends after {read_frames}"
    )]
    Truncated {
        source_name: String,
        declared_frames: u64,
        read_frames: u64,
    },
    #[error(
        "{source_name}: sample {frame} (channel {channel}, at {time_s:.6} s) is {value}, \
         not a finite number"
    )]
    NonFinite {
        source_name: String,
        frame: u64,
        channel: u16,
        time_s: f64,
        value: f32,
    },
    #[error("{source_name}: the file holds no audio (zero samples)")]
    Empty { source_name: String },
}

/// What a 64-bit float WAV (valid, just not read here) is told.
const SIXTY_FOUR_BIT_FLOAT: &str = "64-bit float samples (or float of another width than 32 \
     bits); expected integer PCM or 32-bit float (convert with `sox IN.wav -b 16 OUT.wav`)";

/// How samples of `spec` in `container`-byte containers are read, or why they are not.
fn encoding(
    source_name: &str,
    spec: hound::WavSpec,
    container: usize,
) -> Result<Encoding, AudioError> {
    let unsupported = |what: String| AudioError::Unsupported {
        source_name: source_name.to_string(),
        what,
    };
    match (spec.sample_format, spec.bits_per_sample, container) {
        // Integer samples narrower than their container (WAVE_FORMAT_EXTENSIBLE's valid bits)
        // are left-justified: reading the whole container is exact.
        (hound::SampleFormat::Int, 8, 1) => Ok(Encoding::U8),
        (hound::SampleFormat::Int, 9..=16, 2) => Ok(Encoding::I16),
        (hound::SampleFormat::Int, 17..=24, 3) => Ok(Encoding::I24),
        (hound::SampleFormat::Int, 9..=32, 4) => Ok(Encoding::I32),
        (hound::SampleFormat::Float, 32, 4) => Ok(Encoding::F32),
        (hound::SampleFormat::Float, _, 8) => Err(unsupported(SIXTY_FOUR_BIT_FLOAT.to_string())),
        (format, bits, container) => Err(unsupported(format!(
            "{bits}-bit {} in {container}-byte containers; expected 8/16/24/32-bit integer PCM \
             or 32-bit float",
            match format {
                hound::SampleFormat::Int => "integer PCM",
                hound::SampleFormat::Float => "float",
            }
        ))),
    }
}

/// Decodes the bytes of a WAV file into mono [`Audio`], averaging the channels.
///
/// `source_name` names the file in errors. See the module documentation for what is accepted.
pub fn decode_wav(source_name: &str, bytes: &[u8]) -> Result<Audio, AudioError> {
    let name = || source_name.to_string();
    let reader = hound::WavReader::new(Cursor::new(bytes)).map_err(|e| match e {
        hound::Error::Unsupported => AudioError::Unsupported {
            source_name: name(),
            what: "only integer PCM and 32-bit IEEE float are read".to_string(),
        },
        // hound refuses float samples of any width but 32 with this message; say it in the
        // user's terms (a 64-bit float WAV is a valid WAV, just not one we read).
        hound::Error::FormatError(m) if m.contains("bits per sample is not 32") => {
            AudioError::Unsupported {
                source_name: name(),
                what: SIXTY_FOUR_BIT_FLOAT.to_string(),
            }
        }
        other => AudioError::NotWav {
            source_name: name(),
            reason: describe(&other),
        },
    })?;
    let spec = reader.spec();
    if !(MIN_SAMPLE_RATE_HZ..=MAX_SAMPLE_RATE_HZ).contains(&spec.sample_rate) {
        return Err(AudioError::SampleRate {
            source_name: name(),
            sample_rate_hz: spec.sample_rate,
            min_hz: MIN_SAMPLE_RATE_HZ,
            max_hz: MAX_SAMPLE_RATE_HZ,
        });
    }
    let channels = spec.channels;
    let declared_frames = u64::from(reader.duration());
    if declared_frames == 0 {
        return Err(AudioError::Empty {
            source_name: name(),
        });
    }
    // hound has validated the header and stands at the first byte of the data chunk; the
    // samples are converted here in bulk (hound's per-sample iterator is an order of
    // magnitude slower, and the timing stage's speed budget is the audio's).
    let data_start = usize::try_from(reader.into_inner().position()).unwrap_or(usize::MAX);
    let Some(container) = container_bytes(bytes, channels) else {
        return Err(AudioError::NotWav {
            source_name: name(),
            reason: "the fmt chunk's block alignment cannot be read".to_string(),
        });
    };
    let kind = encoding(source_name, spec, container)?;
    let frame_bytes = container * usize::from(channels);
    let data = bytes.get(data_start..).unwrap_or_default();
    let available_frames = (data.len() / frame_bytes.max(1)) as u64;
    if available_frames < declared_frames {
        return Err(AudioError::Truncated {
            source_name: name(),
            declared_frames,
            read_frames: available_frames,
        });
    }
    let n_frames = usize::try_from(declared_frames).unwrap_or(0);
    let data = data.get(..n_frames * frame_bytes).unwrap_or_default();
    let samples = convert(data, kind, usize::from(channels), container);
    // Only float samples can be NaN or infinite.
    let non_finite = match kind {
        Encoding::F32 => samples.iter().position(|v| !v.is_finite()),
        _ => None,
    };
    if let Some(k) = non_finite {
        // Find the channel that holds the bad value for the message.
        let frame = data.chunks_exact(frame_bytes).nth(k);
        let (channel, value) = frame
            .and_then(|f| {
                f.chunks_exact(container)
                    .enumerate()
                    .find_map(|(c, b)| match b {
                        [a, b, c2, d] => {
                            let v = f32::from_le_bytes([*a, *b, *c2, *d]);
                            (!v.is_finite()).then_some((c, v))
                        }
                        _ => None,
                    })
            })
            .unwrap_or((0, samples.get(k).copied().unwrap_or(f32::NAN)));
        return Err(AudioError::NonFinite {
            source_name: name(),
            frame: k as u64,
            channel: u16::try_from(channel).unwrap_or(u16::MAX),
            time_s: k as f64 / f64::from(spec.sample_rate),
            value,
        });
    }
    Ok(Audio {
        sample_rate_hz: spec.sample_rate,
        samples,
    })
}

/// How the samples of the data chunk are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Encoding {
    U8,
    I16,
    I24,
    I32,
    F32,
}

/// Bytes per sample of one channel: the fmt chunk's block alignment over the channel count.
/// Walks the chunks as hound does (hound has already accepted the file).
fn container_bytes(bytes: &[u8], channels: u16) -> Option<usize> {
    let mut offset = 12usize;
    loop {
        let id = bytes.get(offset..offset + 4)?;
        let len_bytes: [u8; 4] = bytes.get(offset + 4..offset + 8)?.try_into().ok()?;
        let len = usize::try_from(u32::from_le_bytes(len_bytes)).ok()?;
        if id == b"fmt " {
            let align: [u8; 2] = bytes.get(offset + 20..offset + 22)?.try_into().ok()?;
            let block_align = usize::from(u16::from_le_bytes(align));
            return Some(block_align / usize::from(channels.max(1)));
        }
        offset = offset.checked_add(8)?.checked_add(len)?;
    }
}

/// Converts interleaved samples to mono `f32`, averaging the channels.
fn convert(data: &[u8], kind: Encoding, channels: usize, container: usize) -> Vec<f32> {
    // One monomorphised loop per encoding: the per-sample work is a load and a multiply.
    match kind {
        Encoding::U8 => mix(data, channels, container, |b| match b {
            [x] => (f32::from(*x) - 128.0) * (1.0 / 128.0),
            _ => 0.0,
        }),
        Encoding::I16 => mix(data, channels, container, |b| match b {
            [a, b] => f32::from(i16::from_le_bytes([*a, *b])) * (1.0 / 32_768.0),
            _ => 0.0,
        }),
        // Sign-extend by placing the 24 bits at the top of an i32.
        Encoding::I24 => mix(data, channels, container, |b| match b {
            [a, b, c] => (i32::from_le_bytes([0, *a, *b, *c]) >> 8) as f32 * (1.0 / 8_388_608.0),
            _ => 0.0,
        }),
        Encoding::I32 => mix(data, channels, container, |b| match b {
            [a, b, c, d] => {
                (f64::from(i32::from_le_bytes([*a, *b, *c, *d])) * (1.0 / 2_147_483_648.0)) as f32
            }
            _ => 0.0,
        }),
        Encoding::F32 => mix(data, channels, container, |b| match b {
            [a, b, c, d] => f32::from_le_bytes([*a, *b, *c, *d]),
            _ => 0.0,
        }),
    }
}

/// Reads every `container`-byte sample with `one` and averages each frame's `channels`.
fn mix(data: &[u8], channels: usize, container: usize, one: impl Fn(&[u8]) -> f32) -> Vec<f32> {
    if channels == 1 {
        return data.chunks_exact(container).map(one).collect();
    }
    let scale = 1.0 / channels as f32;
    data.chunks_exact(container * channels)
        .map(|frame| frame.chunks_exact(container).map(&one).sum::<f32>() * scale)
        .collect()
}

/// A human-readable reason from a `hound` error, without its "Ill-formed WAVE file" prefix.
fn describe(e: &hound::Error) -> String {
    match e {
        hound::Error::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            "the file ends inside its header".to_string()
        }
        hound::Error::IoError(io) => io.to_string(),
        hound::Error::FormatError(reason) => (*reason).to_string(),
        hound::Error::TooWide => "a sample is wider than its declared size".to_string(),
        hound::Error::UnfinishedSample => "the last sample frame is incomplete".to_string(),
        hound::Error::Unsupported => "unsupported encoding".to_string(),
        hound::Error::InvalidSampleFormat => "sample format does not match the header".to_string(),
    }
}

/// Short-time RMS envelope of `audio`: `n_frames` values, one per frame time `i / frame_rate_hz`
/// seconds (`i = 0, 1, …`).
///
/// Value `i` is the root-mean-square of the samples in a window of `window_s` seconds centred
/// on frame time `i` — linear amplitude, on the same scale as the samples (a full-scale sine
/// gives `1/√2`). Samples outside the audio count as zeros, so frames near or past the ends
/// fall off smoothly to `0`. The window is rounded to whole samples and spans at least one.
///
/// A non-finite or non-positive `frame_rate_hz`, a sample rate of `0` or empty audio gives
/// `n_frames` zeros. The work is `O(samples + n_frames)` (block prefix sums of squares in `f64`, [`SquareSums`]) and
/// the result is deterministic.
pub fn rms_envelope(audio: &Audio, frame_rate_hz: f64, window_s: f64, n_frames: usize) -> Vec<f64> {
    let mut out = vec![0.0; n_frames];
    let rate = f64::from(audio.sample_rate_hz);
    if !(frame_rate_hz.is_finite() && frame_rate_hz > 0.0) || rate == 0.0 {
        return out;
    }
    if audio.samples.is_empty() {
        return out;
    }
    let sums = SquareSums::new(&audio.samples);
    let len = audio.samples.len() as f64;
    let window_samples = if window_s.is_finite() {
        (window_s * rate).round().max(1.0)
    } else {
        1.0
    };
    let half = window_samples / 2.0;
    for (i, value) in out.iter_mut().enumerate() {
        let centre = i as f64 / frame_rate_hz * rate;
        let lo = (centre - half).round();
        let hi = lo + window_samples;
        let lo_c = lo.clamp(0.0, len) as usize;
        let hi_c = hi.clamp(0.0, len) as usize;
        *value = (sums.between(lo_c, hi_c).max(0.0) / window_samples).sqrt();
    }
    out
}

/// Samples per block of [`SquareSums`].
const SQUARE_BLOCK: usize = 16;

/// Sums of squared samples over any range in O(1): a prefix sum of squares at the start of every
/// block of [`SQUARE_BLOCK`] samples (in `f64`), plus the few samples between a block start and
/// the range's end. Summing within a block over four lanes keeps the dependency chain short,
/// which makes this several times faster than a per-sample prefix sum; the result is
/// deterministic.
pub(crate) struct SquareSums<'a> {
    samples: &'a [f32],
    /// `blocks[j]` = Σ x² over `samples[..j · SQUARE_BLOCK]`, for `j = 0 ..= len / SQUARE_BLOCK`.
    blocks: Vec<f64>,
}

fn sum_of_squares(samples: &[f32]) -> f64 {
    let mut lanes = [0.0f64; 4];
    let chunks = samples.chunks_exact(4);
    let rest = chunks.remainder();
    for chunk in chunks {
        for (lane, &x) in lanes.iter_mut().zip(chunk) {
            let x = f64::from(x);
            *lane += x * x;
        }
    }
    for (lane, &x) in lanes.iter_mut().zip(rest) {
        let x = f64::from(x);
        *lane += x * x;
    }
    (lanes[0] + lanes[1]) + (lanes[2] + lanes[3])
}

impl<'a> SquareSums<'a> {
    pub(crate) fn new(samples: &'a [f32]) -> SquareSums<'a> {
        let mut blocks = Vec::with_capacity(samples.len() / SQUARE_BLOCK + 1);
        let mut acc = 0.0f64;
        blocks.push(acc);
        for block in samples.chunks_exact(SQUARE_BLOCK) {
            acc += sum_of_squares(block);
            blocks.push(acc);
        }
        SquareSums { samples, blocks }
    }

    /// Σ x² over `samples[..end]` (`end` clamped to the length).
    fn up_to(&self, end: usize) -> f64 {
        let end = end.min(self.samples.len());
        let block = end / SQUARE_BLOCK;
        // `blocks` holds one sum per whole block and the leading 0, so `block` is in it.
        debug_assert!(
            block < self.blocks.len(),
            "block {block} of {}",
            self.blocks.len()
        );
        let whole = self.blocks.get(block).copied().unwrap_or(0.0);
        whole
            + sum_of_squares(
                self.samples
                    .get(block * SQUARE_BLOCK..end)
                    .unwrap_or_default(),
            )
    }

    /// Σ x² over `samples[lo..hi]` (0 when `hi ≤ lo`).
    pub(crate) fn between(&self, lo: usize, hi: usize) -> f64 {
        if hi <= lo {
            0.0
        } else {
            self.up_to(hi) - self.up_to(lo)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(rate: u32, freq_hz: f64, seconds: f64, amplitude: f64) -> Audio {
        let n = (seconds * f64::from(rate)) as usize;
        Audio {
            sample_rate_hz: rate,
            samples: (0..n)
                .map(|k| {
                    (amplitude
                        * (2.0 * std::f64::consts::PI * freq_hz * k as f64 / f64::from(rate)).sin())
                        as f32
                })
                .collect(),
        }
    }

    #[test]
    fn envelope_of_a_sine_is_its_rms_inside_and_falls_to_zero_outside() {
        let audio = sine(16_000, 200.0, 1.0, 0.5);
        let env = rms_envelope(&audio, 100.0, 0.02, 120);
        assert_eq!(env.len(), 120);
        for &v in &env[5..95] {
            assert!((v - 0.5 / 2f64.sqrt()).abs() < 1e-3, "{v}");
        }
        // At the very start half the window is outside the audio.
        assert!(
            (env[0] - 0.5 / 2f64.sqrt() / 2f64.sqrt()).abs() < 0.01,
            "{}",
            env[0]
        );
        for &v in &env[102..] {
            assert_eq!(v, 0.0);
        }
    }

    #[test]
    fn envelope_degenerate_arguments_give_zeros() {
        let audio = sine(16_000, 200.0, 0.1, 0.5);
        assert_eq!(rms_envelope(&audio, 0.0, 0.02, 3), vec![0.0; 3]);
        assert_eq!(rms_envelope(&audio, f64::NAN, 0.02, 3), vec![0.0; 3]);
        let empty = Audio {
            sample_rate_hz: 16_000,
            samples: vec![],
        };
        assert_eq!(rms_envelope(&empty, 60.0, 0.02, 2), vec![0.0; 2]);
        // A zero or non-finite window is one sample wide.
        let one = rms_envelope(&audio, 60.0, 0.0, 2);
        assert!(one.iter().all(|v| v.is_finite()));
        let inf = rms_envelope(&audio, 60.0, f64::INFINITY, 2);
        assert!(inf.iter().all(|v| v.is_finite()));
    }

    proptest::proptest! {
        #[test]
        fn square_sums_match_a_direct_sum(
            samples in proptest::collection::vec(-1.0f32..1.0, 0..200),
            a in 0usize..220,
            b in 0usize..220,
        ) {
            let sums = SquareSums::new(&samples);
            let (lo, hi) = (a.min(b), a.max(b));
            let direct: f64 = samples
                .iter()
                .take(hi)
                .skip(lo)
                .map(|&x| f64::from(x) * f64::from(x))
                .sum();
            proptest::prop_assert!((sums.between(lo, hi) - direct).abs() <= 1e-9);
            proptest::prop_assert_eq!(sums.between(hi, lo), 0.0);
        }
    }

    #[test]
    fn duration_counts_samples() {
        let audio = sine(8_000, 100.0, 0.5, 0.1);
        assert!((audio.duration_s() - 0.5).abs() < 1e-9);
        let odd = Audio {
            sample_rate_hz: 0,
            samples: vec![0.0; 10],
        };
        assert_eq!(odd.duration_s(), 0.0);
    }
}
