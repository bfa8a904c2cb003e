//! The speech chain on parsed inputs, as every front end runs it: text (+ decoded audio, + a
//! parsed timing file) → timed syllables from the best timing source given → the audio's
//! energy envelope on the generation frame grid → a trajectory by the chosen method.
//!
//! The stages, in order (each a function, so a caller that reads its inputs from files can
//! interleave the reading and keep its own error context; [`speak`] runs them all):
//! 1. [`crate::text::read`]: the text → a transcript.
//! 2. [`time`]: the transcript → an utterance, from the timing file if there is one (checked
//!    against the audio when there is audio too), else from the audio (segmentation), else
//!    from the configured speaking rate ([`TimingUsed`] says which).
//! 3. [`energy_envelope`]: the audio's RMS envelope, one value per generated frame.
//! 4. [`choose_method`]: the method asked for, else the configured one, with method D
//!    (energy modulation) falling back to C when there is no audio.
//! 5. [`generate`]: the utterance → a trajectory by that method.
//!
//! No file is read here: the caller decodes the WAV ([`crate::audio::decode_wav`]) and parses
//! the timing file ([`TimingFile::parse`]), naming their sources.

use std::fmt;

use crate::audio::{self, Audio};
use crate::generate::{self, GenerateError, Generated, GenerationConfig, Method};
use crate::library::VisemeLibrary;
use crate::syllable::{Transcript, Utterance};
use crate::text::{self, TextConfig, TextError};
use crate::timing::{self, SourceAudio, TimingConfig, TimingError, TimingFile, TimingSource};

/// Which timing source placed the syllables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimingUsed {
    /// A timing file (JSON or TextGrid).
    File,
    /// Segmentation of the audio.
    Audio,
    /// The configured speaking rate (neither a timing file nor audio).
    SpeakingRate,
}

impl TimingUsed {
    /// The words reports and terminals use: `timing file`, `audio`, `speaking rate`.
    pub const fn name(self) -> &'static str {
        match self {
            TimingUsed::File => "timing file",
            TimingUsed::Audio => "audio",
            TimingUsed::SpeakingRate => "speaking rate",
        }
    }
}

impl fmt::Display for TimingUsed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The syllables placed in time, and by which source.
#[derive(Debug, Clone, PartialEq)]
pub struct Timed {
    /// The timed syllables and pauses.
    pub utterance: Utterance,
    /// The source that timed them.
    pub timing: TimingUsed,
}

/// The best timing source given: the timing file (with the audio, if any, to check it
/// against), else the audio, else the speaking rate.
pub fn timing_source<'a>(
    audio: Option<SourceAudio<'a>>,
    timing_file: Option<&'a TimingFile>,
) -> (TimingSource<'a>, TimingUsed) {
    match (timing_file, audio) {
        (Some(file), audio) => (TimingSource::File { file, audio }, TimingUsed::File),
        (None, Some(audio)) => (TimingSource::Audio(audio), TimingUsed::Audio),
        (None, None) => (TimingSource::Text, TimingUsed::SpeakingRate),
    }
}

/// Stage 2: `transcript` → timed syllables from the best timing source given
/// ([`timing_source`]).
pub fn time(
    transcript: &Transcript,
    audio: Option<SourceAudio<'_>>,
    timing_file: Option<&TimingFile>,
    config: &TimingConfig,
) -> Result<Timed, TimingError> {
    let (source, used) = timing_source(audio, timing_file);
    Ok(Timed {
        utterance: timing::time(transcript, source, config)?,
        timing: used,
    })
}

/// Stage 3: the audio's RMS envelope on the generation frame grid of `utterance` (one value
/// per frame of the trajectory [`generate`] makes), as method D needs it.
pub fn energy_envelope(
    audio: &Audio,
    utterance: &Utterance,
    generation: &GenerationConfig,
) -> Vec<f64> {
    let n = generate::frame_count(utterance.duration_s, generation.frame_rate_hz);
    audio::rms_envelope(
        audio,
        generation.frame_rate_hz,
        generation.energy.window_s,
        n,
    )
}

/// Stage 4: the method a run uses: the one asked for, else the configured one — except that
/// without audio the configured method D (which needs the audio's energy) falls back to C.
/// The second value says when that happened. Asking for D explicitly without audio is left
/// to fail in generation with a clear error.
pub fn choose_method(
    requested: Option<Method>,
    configured: Method,
    has_audio: bool,
) -> (Method, Option<&'static str>) {
    match requested {
        Some(m) => (m, None),
        None if configured == Method::D && !has_audio => (
            Method::C,
            Some("no audio, so method D (energy modulation) falls back to method C"),
        ),
        None => (configured, None),
    }
}

/// Stage 5: `utterance` → a trajectory by `method` (overriding `generation.method`).
/// `energy` is the audio's [`energy_envelope`]; method D needs it, and without it the error
/// says so.
pub fn generate(
    utterance: &Utterance,
    library: &VisemeLibrary,
    method: Method,
    energy: Option<&[f64]>,
    generation: &GenerationConfig,
) -> Result<Generated, GenerateError> {
    let mut generation = generation.clone();
    generation.method = method;
    generate::generate(utterance, library, energy, &generation)
}

/// The parsed inputs of [`speak`].
#[derive(Debug, Clone, Copy)]
pub struct SpeechInput<'a> {
    /// The text to speak (Hanzi or pinyin).
    pub text: &'a str,
    /// The decoded audio of the text and the name of its source, if any.
    pub audio: Option<SourceAudio<'a>>,
    /// A parsed timing file for the text, if any.
    pub timing_file: Option<&'a TimingFile>,
}

/// The configuration of every stage [`speak`] runs.
#[derive(Debug, Clone, Copy)]
pub struct SpeechConfig<'a> {
    /// The text front end.
    pub text: &'a TextConfig,
    /// Timing.
    pub timing: &'a TimingConfig,
    /// Generation; its `method` is the configured one [`choose_method`] starts from.
    pub generation: &'a GenerationConfig,
}

/// What [`speak`] produced.
#[derive(Debug, Clone)]
pub struct Speech {
    /// The timed syllables.
    pub utterance: Utterance,
    /// The source that timed them.
    pub timing: TimingUsed,
    /// The audio's energy envelope, when there was audio.
    pub energy: Option<Vec<f64>>,
    /// The method used, and the note of [`choose_method`] when D fell back to C.
    pub method: (Method, Option<&'static str>),
    /// The generated trajectory.
    pub generated: Generated,
}

/// Why [`speak`] failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpeechError {
    /// The text front end refused the text.
    #[error("cannot read the text")]
    Text(#[source] TextError),
    /// Timing failed.
    #[error(transparent)]
    Timing(#[from] TimingError),
    /// Generation failed.
    #[error("method {method}: cannot generate the trajectory")]
    Generate {
        /// The method tried.
        method: Method,
        /// Why.
        #[source]
        source: GenerateError,
    },
}

/// The whole chain (stages 1 to 5) on parsed inputs, with `requested` the method asked for
/// (`None`: the configured one, D falling back to C without audio).
pub fn speak(
    input: SpeechInput<'_>,
    library: &VisemeLibrary,
    requested: Option<Method>,
    config: SpeechConfig<'_>,
) -> Result<Speech, SpeechError> {
    let transcript = text::read(input.text, config.text).map_err(SpeechError::Text)?;
    let Timed { utterance, timing } =
        time(&transcript, input.audio, input.timing_file, config.timing)?;
    let energy = input
        .audio
        .map(|a| energy_envelope(a.audio, &utterance, config.generation));
    let (method, note) = choose_method(requested, config.generation.method, input.audio.is_some());
    let generated = generate(
        &utterance,
        library,
        method,
        energy.as_deref(),
        config.generation,
    )
    .map_err(|source| SpeechError::Generate { method, source })?;
    Ok(Speech {
        utterance,
        timing,
        energy,
        method: (method, note),
        generated,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn method_d_falls_back_to_c_only_when_not_asked_for() {
        assert_eq!(choose_method(None, Method::D, true), (Method::D, None));
        let (m, note) = choose_method(None, Method::D, false);
        assert_eq!(m, Method::C);
        assert!(note.is_some_and(|n| n.contains("falls back")));
        assert_eq!(choose_method(None, Method::B, false), (Method::B, None));
        assert_eq!(
            choose_method(Some(Method::D), Method::C, false),
            (Method::D, None)
        );
        assert_eq!(
            choose_method(Some(Method::A), Method::D, true),
            (Method::A, None)
        );
    }

    #[test]
    fn without_audio_or_file_the_speaking_rate_times_and_d_falls_back_to_c() {
        let library = VisemeLibrary::embedded().unwrap();
        let generation = GenerationConfig::default();
        let speech = speak(
            SpeechInput {
                text: "一个大西瓜",
                audio: None,
                timing_file: None,
            },
            &library,
            None,
            SpeechConfig {
                text: &TextConfig::default(),
                timing: &TimingConfig::default(),
                generation: &generation,
            },
        )
        .unwrap();
        assert_eq!(speech.timing, TimingUsed::SpeakingRate);
        assert_eq!(speech.timing.name(), "speaking rate");
        assert_eq!(speech.method.0, Method::C);
        assert!(speech.energy.is_none());
        assert_eq!(speech.utterance.syllables.len(), 5);
        assert_eq!(
            speech.generated.trajectory.frames.len(),
            generate::frame_count(speech.utterance.duration_s, generation.frame_rate_hz)
        );
    }

    #[test]
    fn errors_say_which_stage() {
        let library = VisemeLibrary::embedded().unwrap();
        let config = SpeechConfig {
            text: &TextConfig::default(),
            timing: &TimingConfig::default(),
            generation: &GenerationConfig::default(),
        };
        let input = |text| SpeechInput {
            text,
            audio: None,
            timing_file: None,
        };
        let err = speak(input(""), &library, None, config).unwrap_err();
        assert!(matches!(err, SpeechError::Text(_) | SpeechError::Timing(_)));
        // Method D asked for without audio: generation says so, naming the method.
        let err = speak(input("一个"), &library, Some(Method::D), config).unwrap_err();
        assert!(err.to_string().starts_with("method D: cannot generate"));
    }
}
