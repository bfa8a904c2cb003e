//! Development evaluation of audio-only syllable timing on real continuous human speech
//! against reference boundaries (issue 10). Not the held-out evaluation: the clips are the
//! few public ones found for development, kept outside the repository (their licences do not
//! let us commit them).
//!
//! ```text
//! cargo run -p lipcore --release --example timing_real -- DIR [--noise KIND:SNR]… [--no-punctuation]
//! LIPBENCH_REAL_SPEECH_DIR=DIR cargo run -p lipcore --release --example timing_real
//! ```
//!
//! `--noise white:15` (or `pink:10`; repeatable) runs the clips again with seeded white or
//! pink noise added at that SNR, the speech's power measured over the reference's speech
//! (first onset to last end), as `tests/timing_robustness.rs` does for the espeak-ng set
//! (`lipcore_testkit::noise`): the held-out recordings of issue 10 have a noise floor 10–15 dB
//! under the speech, and these clips are quiet. One table per condition, clean first.
//!
//! Every `ID.wav` in `DIR` and in its immediate subdirectories with an `ID.TextGrid` beside
//! it is one clip; without a directory, or an empty one, it prints why and exits. Two kinds
//! of reference are read:
//! - **Phones**: a tier named `phones` (a forced aligner's initials and finals). They are
//!   grouped into syllables (`lipcore_testkit::onsets::syllables_from_phones`) and every
//!   syllable's onset is scored. The text is `ID.txt` if present, else the `words` tier's
//!   labels.
//! - **Phrases** (inter-pausal units, as SPPAS writes them): the first tier, its labels the
//!   Hanzi of each unit and `#` the silences between. Only each unit's first syllable has a
//!   reference onset (the unit's start) and its last a reference end. The units are joined
//!   with `，` for the transcript: the text a user has marks its pauses. With
//!   `--no-punctuation` they are joined with nothing, as ASR corpora give transcripts.
//!
//! The transcript comes from the text front end (`lipcore::text::read`), as in use. Printed
//! per clip and overall: the syllable count against the reference's, the median and p90
//! onset error, and how many syllables lie in the reference's non-speech.
//! `LIPBENCH_SEG_DETAIL=1` prints every syllable.
//!
//! The development clips (not redistributed; fetch them from their repositories):
//! - `USTCPhonetics/FlexAligner` at `f514f5bc5db3bb967fbc3560a6eb25e6236b660f` (MIT):
//!   `assets/examples/SP01_001.wav` with `tests/testfiles/zh/SP01_001.{TextGrid,txt}`, one
//!   read sentence of 18 syllables with the aligner's `words` and `phones` tiers.
//! - `mirfan899/sppas` (a copy of Brigitte Bigi's SPPAS 2.x) at
//!   `c0e5932cc1e16bfcafc48f70f71db75d670a5de2`, `samples/samples-cmn/`: `f1_P8`, `f2_P7`,
//!   `f5_P9`, `p8` (`.wav` + `.TextGrid`), four read passages of 16–25 s, inter-pausal units
//!   only; the samples are CC BY-NC-SA 4.0.
//! - `soskuthy/mandarin_forced_alignment` at `27ca5e1f4d14c1e0ea2c9b4bef74506903ebed84`
//!   (no licence stated; the audio looks like excerpts of CALLHOME Mandarin, LDC96S34):
//!   `raw_data/manual_suyuan/ma_NNNN/`, twelve one-minute excerpts of one side of a phone
//!   call (8 kHz, spontaneous, 2,940 syllables), phone tiers hand-corrected from a forced
//!   aligner. Their UTF-16 TextGrids split the codas off (`x ia4 n`) and name the tiers
//!   `word` and `phone`: converted to `words` and `phones` with each coda joined to its
//!   final, 儿 joined where the front end reads erhua, and non-Hanzi words as `spn`.

use std::path::{Path, PathBuf};

use lipcore::audio::{Audio, decode_wav};
use lipcore::syllable::Utterance;
use lipcore::text::{TextConfig, read};
use lipcore::timing::{SourceAudio, TimingConfig, TimingEntry, TimingFile, TimingSource, time};
use lipcore_testkit::material::median_p90;
use lipcore_testkit::noise;
use lipcore_testkit::onsets::{
    Score, count_in_non_speech, is_non_speech, print_detail, syllables_from_phones,
};
use lipcore_testkit::rng::Rng;

type Error = Box<dyn std::error::Error>;

/// One clip's figures.
#[derive(Default)]
struct Clip {
    /// Onset errors of the syllables with a reference onset, ms.
    onset_ms: Vec<f64>,
    /// End errors of the phrases' last syllables (phrase references only), ms.
    end_ms: Vec<f64>,
    /// Syllables in the transcript, and in the reference (`None` for phrase references,
    /// which do not count them).
    count: (usize, Option<usize>),
    /// Syllables placed in the reference's non-speech.
    in_non_speech: usize,
}

fn clips(dir: &Path) -> Vec<PathBuf> {
    let mut dirs = vec![dir.to_path_buf()];
    if let Ok(entries) = std::fs::read_dir(dir) {
        dirs.extend(
            entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_dir()),
        );
    }
    let mut wavs: Vec<PathBuf> = dirs
        .iter()
        .filter_map(|d| std::fs::read_dir(d).ok())
        .flatten()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|x| x == "wav") && p.with_extension("TextGrid").is_file()
        })
        .collect();
    wavs.sort();
    wavs
}

/// Added noise: its kind and SNR, dB.
#[derive(Debug, Clone, Copy)]
enum Condition {
    Clean,
    White(f64),
    Pink(f64),
}

impl Condition {
    fn parse(spec: &str) -> Result<Condition, Error> {
        let (kind, snr) = spec
            .split_once(':')
            .ok_or_else(|| format!("--noise {spec}: expected KIND:SNR, e.g. white:15"))?;
        let snr: f64 = snr
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| format!("--noise {spec}: the SNR is not a number of dB"))?;
        match kind {
            "white" => Ok(Condition::White(snr)),
            "pink" => Ok(Condition::Pink(snr)),
            _ => Err(format!("--noise {spec}: the kind is white or pink").into()),
        }
    }

    fn name(self) -> String {
        match self {
            Condition::Clean => "clean".to_string(),
            Condition::White(snr) => format!("white noise at {snr} dB SNR"),
            Condition::Pink(snr) => format!("pink noise at {snr} dB SNR"),
        }
    }

    /// The clip's audio with the noise added, the speech's power taken over
    /// `speech_s` (seconds); a seed of the clip's name, so every run adds the same noise.
    fn apply(self, name: &str, mut audio: Audio, speech_s: (f64, f64)) -> Audio {
        let snr = match self {
            Condition::Clean => return audio,
            Condition::White(snr) | Condition::Pink(snr) => snr,
        };
        let seed = name.bytes().fold(0xCBF2_9CE4_8422_2325u64, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x100_0000_01B3)
        });
        let mut x: Vec<f64> = audio.samples.iter().map(|&v| f64::from(v)).collect();
        let rate = f64::from(audio.sample_rate_hz);
        let a = ((speech_s.0 * rate) as usize).min(x.len());
        let b = ((speech_s.1 * rate) as usize).clamp(a, x.len());
        let power = noise::mean_square(&x[a..b]);
        let mut rng = Rng(seed);
        let nz = match self {
            Condition::Pink(_) => noise::pink(x.len(), &mut rng),
            _ => noise::white(x.len(), &mut rng),
        };
        noise::add_at_snr(&mut x, &nz, power, snr);
        audio.samples = x.iter().map(|&v| v as f32).collect();
        audio
    }
}

fn timed(
    name: &str,
    wav: &Path,
    text: &str,
    condition: Condition,
    speech_s: (f64, f64),
) -> Result<Utterance, Error> {
    let transcript = read(text, &TextConfig::default())?;
    let audio = condition.apply(name, decode_wav(name, &std::fs::read(wav)?)?, speech_s);
    Ok(time(
        &transcript,
        TimingSource::Audio(SourceAudio {
            source_name: name,
            audio: &audio,
        }),
        &TimingConfig::default(),
    )?)
}

fn speech_text(entries: &[TimingEntry], separator: &str) -> String {
    entries
        .iter()
        .filter(|e| !is_non_speech(e))
        .map(|e| e.text.trim().trim_start_matches('\u{feff}'))
        .collect::<Vec<_>>()
        .join(separator)
}

fn phone_clip(
    name: &str,
    wav: &Path,
    grid: &[u8],
    phones: &TimingFile,
    condition: Condition,
) -> Result<Clip, Error> {
    let text = match std::fs::read_to_string(wav.with_extension("txt")) {
        Ok(t) => t,
        Err(_) => speech_text(&TimingFile::from_textgrid(name, grid, None)?.entries, ""),
    };
    let reference = syllables_from_phones(&phones.entries);
    let span = (
        reference.first().map_or(0.0, |r| r.0),
        reference.last().map_or(0.0, |r| r.1),
    );
    let u = timed(name, wav, &text, condition, span)?;
    let mut clip = Clip {
        count: (u.syllables.len(), Some(reference.len())),
        ..Clip::default()
    };
    if u.syllables.len() != reference.len() {
        return Ok(clip);
    }
    let onsets: Vec<f64> = reference.iter().map(|r| r.0).collect();
    let score = Score::new(&u, &onsets, &phones.entries);
    if std::env::var_os("LIPBENCH_SEG_DETAIL").is_some() {
        print_detail(&u, &onsets.iter().copied().map(Some).collect::<Vec<_>>());
    }
    clip.onset_ms = score.errors_ms;
    clip.in_non_speech = score.in_non_speech;
    Ok(clip)
}

fn phrase_clip(
    name: &str,
    wav: &Path,
    phrases: &TimingFile,
    condition: Condition,
    separator: &str,
) -> Result<Clip, Error> {
    let units: Vec<&TimingEntry> = phrases
        .entries
        .iter()
        .filter(|e| !is_non_speech(e))
        .collect();
    let text = speech_text(&phrases.entries, separator);
    let span = (
        units.first().map_or(0.0, |e| e.start_s),
        units.last().map_or(0.0, |e| e.end_s),
    );
    let u = timed(name, wav, &text, condition, span)?;
    // Each unit's syllable count, from the front end on the unit alone.
    let mut counts = Vec::new();
    for unit in &units {
        let t = read(
            unit.text.trim().trim_start_matches('\u{feff}'),
            &TextConfig::default(),
        )?;
        counts.push(t.syllables().count());
    }
    let mut clip = Clip {
        count: (u.syllables.len(), None),
        ..Clip::default()
    };
    if counts.iter().sum::<usize>() != u.syllables.len() {
        println!(
            "{name}: the units' syllables ({}) are not the whole text's ({})",
            counts.iter().sum::<usize>(),
            u.syllables.len()
        );
        return Ok(clip);
    }
    let mut truth: Vec<Option<f64>> = vec![None; u.syllables.len()];
    let mut first = 0;
    for (unit, n) in units.iter().zip(&counts) {
        if *n == 0 {
            continue;
        }
        truth[first] = Some(unit.start_s);
        clip.onset_ms
            .push((u.syllables[first].start_s - unit.start_s).abs() * 1000.0);
        clip.end_ms
            .push((u.syllables[first + n - 1].end_s - unit.end_s).abs() * 1000.0);
        first += n;
    }
    clip.in_non_speech = count_in_non_speech(&u, &phrases.entries);
    if std::env::var_os("LIPBENCH_SEG_DETAIL").is_some() {
        print_detail(&u, &truth);
    }
    Ok(clip)
}

fn main() -> Result<(), Error> {
    let mut args = std::env::args_os().skip(1);
    let mut dir = None;
    let mut conditions = vec![Condition::Clean];
    let mut separator = "，";
    while let Some(arg) = args.next() {
        if arg == "--no-punctuation" {
            separator = "";
        } else if arg == "--noise" {
            let spec = args.next().ok_or("--noise needs KIND:SNR, e.g. white:15")?;
            conditions.push(Condition::parse(&spec.to_string_lossy())?);
        } else if dir.is_none() {
            dir = Some(PathBuf::from(arg));
        } else {
            return Err(format!("unexpected argument {}", arg.to_string_lossy()).into());
        }
    }
    let Some(dir) = dir.or_else(|| std::env::var_os("LIPBENCH_REAL_SPEECH_DIR").map(PathBuf::from))
    else {
        println!("skipping timing_real: give a directory (or LIPBENCH_REAL_SPEECH_DIR)");
        return Ok(());
    };
    let wavs = clips(&dir);
    if wavs.is_empty() {
        println!(
            "skipping timing_real: no ID.wav with an ID.TextGrid in {}",
            dir.display()
        );
        return Ok(());
    }
    for (k, &condition) in conditions.iter().enumerate() {
        if conditions.len() > 1 {
            println!("{}== {}", if k > 0 { "\n" } else { "" }, condition.name());
        }
        evaluate(&wavs, condition, separator)?;
    }
    Ok(())
}

/// Scores every clip under `condition` and prints the table; `separator` joins the phrase
/// references' units into the transcript.
fn evaluate(wavs: &[PathBuf], condition: Condition, separator: &str) -> Result<(), Error> {
    let (mut syllable_onsets, mut phrase_onsets, mut phrase_ends) = (vec![], vec![], vec![]);
    let (mut counts_right, mut counted, mut placed_in_non_speech, mut syllables) = (0, 0, 0, 0);
    for wav in wavs {
        let name = wav
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        let grid = std::fs::read(wav.with_extension("TextGrid"))?;
        let (kind, clip) = match TimingFile::from_textgrid(&name, &grid, Some("phones")) {
            Ok(phones) => ("phones", phone_clip(&name, wav, &grid, &phones, condition)?),
            Err(_) => {
                let phrases = TimingFile::from_textgrid(&name, &grid, None)?;
                (
                    "phrases",
                    phrase_clip(&name, wav, &phrases, condition, separator)?,
                )
            }
        };
        syllables += clip.count.0;
        if let Some(n) = clip.count.1 {
            counted += 1;
            counts_right += usize::from(n == clip.count.0);
        }
        placed_in_non_speech += clip.in_non_speech;
        let (m, p) = if clip.onset_ms.is_empty() {
            (f64::NAN, f64::NAN)
        } else {
            median_p90(&clip.onset_ms)
        };
        let count = match clip.count.1 {
            Some(n) => format!("{:>3}/{n:<3}", clip.count.0),
            None => format!("{:>3}    ", clip.count.0),
        };
        let ends = if clip.end_ms.is_empty() {
            String::new()
        } else {
            let (em, ep) = median_p90(&clip.end_ms);
            format!("  phrase ends median {em:5.1} p90 {ep:5.1} ms")
        };
        println!(
            "{name:<24} {kind:<7} syl {count} onsets ({:>2}) median {m:6.1} p90 {p:6.1} ms  in non-speech {}{ends}",
            clip.onset_ms.len(),
            clip.in_non_speech
        );
        match kind {
            "phones" => syllable_onsets.extend(clip.onset_ms),
            _ => {
                phrase_onsets.extend(clip.onset_ms);
                phrase_ends.extend(clip.end_ms);
            }
        }
    }
    for (what, v) in [
        ("syllable onsets (phone references)", &syllable_onsets),
        ("phrase onsets (phrase references)", &phrase_onsets),
        ("phrase ends (phrase references)", &phrase_ends),
    ] {
        if !v.is_empty() {
            let (m, p) = median_p90(v);
            println!(
                "{what:<38} n {:>3}  median {m:6.1} ms  p90 {p:6.1} ms",
                v.len()
            );
        }
    }
    println!(
        "clips {}  syllables {syllables}  counts right {counts_right}/{counted}  syllables in non-speech {placed_in_non_speech}",
        wavs.len()
    );
    Ok(())
}
