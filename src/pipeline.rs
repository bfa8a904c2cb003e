//! The stages every command shares, with the file handling around them: text (+ audio, + a
//! timing file) → timed syllables; timed syllables (+ the audio's energy) → a trajectory.
//! Errors name the file they come from.

use std::path::Path;

use anyhow::Context as _;
use lipcore::audio::{self, Audio};
use lipcore::generate::{Generated, Method};
use lipcore::library::VisemeLibrary;
use lipcore::speech;
use lipcore::syllable::Utterance;
use lipcore::text;
use lipcore::timing::{SourceAudio, TimingFile};

use crate::config::PipelineConfig;

/// Where the inputs of the front end are.
#[derive(Debug, Clone, Copy, Default)]
pub struct Inputs<'a> {
    /// The text to speak (Hanzi or pinyin).
    pub text: &'a str,
    /// The audio of the text, a WAV file.
    pub wav: Option<&'a Path>,
    /// A timing file (JSON or TextGrid) for the text.
    pub timing: Option<&'a Path>,
}

/// The front end's result.
#[derive(Debug, Clone)]
pub struct FrontEnd {
    /// The syllables placed in time.
    pub utterance: Utterance,
    /// The decoded audio, when a WAV was given (`job::execute` drops it once the energy
    /// envelope is made).
    pub audio: Option<Audio>,
    /// Which timing source was used: `"timing file"`, `"audio"` or `"speaking rate"`.
    pub timing_source: &'static str,
}

/// The longest speech lipbench takes, s (2 hours: the bound the Live Link Face parser puts on a
/// capture, `lipcore::livelink::MAX_CAPTURE_S`, so a trajectory, a capture and speech share
/// one limit). A run's memory grows with its length (about 2 GB per hour of speech with the
/// twin, measured in the README); this bound is checked before the work that would allocate
/// for it: on the WAV header and on the timed utterance.
pub const MAX_SPEECH_S: f64 = lipcore::livelink::MAX_CAPTURE_S;

/// The longest text lipbench reads, characters (two hours of speech at a brisk 6
/// syllables per second is 43 200 syllables).
pub const MAX_TEXT_CHARS: usize = 50_000;

/// Refuses `duration_s` of speech (from `source`) beyond [`MAX_SPEECH_S`], or not finite.
pub fn check_speech_length(source: &str, duration_s: f64) -> anyhow::Result<()> {
    if duration_s.is_finite() && duration_s <= MAX_SPEECH_S {
        return Ok(());
    }
    let hours = duration_s / 3600.0;
    let shown = if hours.is_finite() && hours < 1e4 {
        format!("{hours:.2} h")
    } else if hours.is_finite() {
        format!("{hours:.1e} h")
    } else {
        "of unbounded length".to_string()
    };
    anyhow::bail!(
        "{source}: the speech is {shown}; lipbench takes at most {:.0} h at a time (split it)",
        MAX_SPEECH_S / 3600.0
    )
}

/// Reads and decodes a WAV file; its length is checked on the header, before decoding.
pub fn read_wav(path: &Path) -> anyhow::Result<Audio> {
    let bytes = crate::io::read_bytes(path)?;
    let name = path.display().to_string();
    if let Ok(reader) = hound::WavReader::new(std::io::Cursor::new(&bytes)) {
        let spec = reader.spec();
        let duration_s = f64::from(reader.duration()) / f64::from(spec.sample_rate.max(1));
        check_speech_length(&name, duration_s)?;
    } // A header hound cannot read: decode_wav says what is wrong with it.
    Ok(audio::decode_wav(&name, &bytes)?)
}

/// Text (+ audio, + timing file) → timed syllables, by the best timing source given.
pub fn front_end(inputs: Inputs<'_>, config: &PipelineConfig) -> anyhow::Result<FrontEnd> {
    let chars = inputs.text.chars().count();
    if chars > MAX_TEXT_CHARS {
        anyhow::bail!(
            "the text is {chars} characters long; lipbench reads at most {MAX_TEXT_CHARS} at a \
             time (about two hours of speech: split it)"
        );
    }
    // The WAV is read and decoded beside the text (neither needs the other); the text's error,
    // if both fail, is the one reported, as when it was read first.
    let (transcript, audio) = std::thread::scope(|scope| {
        let audio = inputs
            .wav
            .map(|wav| (wav, scope.spawn(move || read_wav(wav))));
        let transcript = text::read(inputs.text, &config.text).context("cannot read the text");
        let audio = audio.map(|(wav, reader)| {
            crate::io::joined(reader, || {
                format!("cannot read {}: its reader panicked", wav.display())
            })
        });
        (transcript, audio)
    });
    let transcript = transcript?;
    let audio = audio.transpose()?;
    let wav_name = inputs.wav.map(|p| p.display().to_string());
    let source_audio = match (&audio, &wav_name) {
        (Some(audio), Some(name)) => Some(SourceAudio {
            source_name: name,
            audio,
        }),
        _ => None,
    };
    let timing_file = match inputs.timing {
        Some(path) => {
            let bytes = crate::io::read_bytes(path)?;
            Some(TimingFile::parse(
                &path.display().to_string(),
                &bytes,
                config.timing.textgrid_tier.as_deref(),
            )?)
        }
        None => None,
    };
    let timed = speech::time(
        &transcript,
        source_audio,
        timing_file.as_ref(),
        &config.timing,
    )?;
    let (utterance, timing_source) = (timed.utterance, timed.timing.name());
    let source_name = match (inputs.timing, inputs.wav) {
        (Some(path), _) | (None, Some(path)) => path.display().to_string(),
        (None, None) => "the text, timed from the speaking rate,".to_string(),
    };
    check_speech_length(&source_name, utterance.duration_s)?;
    Ok(FrontEnd {
        utterance,
        audio,
        timing_source,
    })
}

/// The audio's RMS envelope on the generation frame grid, as method D needs it.
pub fn energy_envelope(audio: &Audio, utterance: &Utterance, config: &PipelineConfig) -> Vec<f64> {
    speech::energy_envelope(audio, utterance, &config.generation)
}

/// The method a run uses ([`speech::choose_method`]): the one asked for, else the configured
/// one, except that without audio a configured D falls back to C (the note says so).
pub use lipcore::speech::choose_method;

/// Timed syllables → a trajectory, with `method` (overriding the configuration's). `energy` is
/// the audio's [`energy_envelope`]; method D needs it, and without it the error says so.
pub fn generate(
    front: &FrontEnd,
    library: &VisemeLibrary,
    method: Method,
    energy: Option<&[f64]>,
    config: &PipelineConfig,
) -> anyhow::Result<Generated> {
    speech::generate(
        &front.utterance,
        library,
        method,
        energy,
        &config.generation,
    )
    .with_context(|| format!("method {method}: cannot generate the trajectory"))
}
