//! Real speech through the whole chain, without the application: a clip of
//! `scenarios/audio/` (text from `index.tsv`, the 16-bit WAV, its exact syllable timing JSON)
//! → `lipcore::speech::speak` (text front end, timing from the file checked against the
//! audio, the audio's RMS envelope, method D with the embedded viseme library) →
//! `sim::run::simulate` on a model → a one-line digest against the limits of a normal-speech
//! check.
//!
//! `lipcore::speech` is the chain the application's pipeline runs too (it chooses the timing
//! source and the method); this file only reads the clip's files and uses the default
//! settings. So a model can be checked on speech in seconds without the application: `sim`
//! cannot depend on the root package (that is a dependency cycle, and it would pull the
//! recording SDK into sim's tests). Used by `sim/tests/speech.rs` and the examples `speech_check`
//! and `mujoco_twin`.

use std::path::{Path, PathBuf};

use lipcore::audio;
use lipcore::blendshape::Channel;
use lipcore::generate::GenerationConfig;
use lipcore::library::VisemeLibrary;
use lipcore::metrics::{self, CompareOptions};
use lipcore::speech::{self, SpeechConfig, SpeechInput};
use lipcore::text::TextConfig;
use lipcore::timing::{SourceAudio, TimingConfig, TimingFile};
use lipcore::trajectory::Trajectory;
use sim::config::SimConfig;
use sim::model::HeadModel;
use sim::report::Limit;
use sim::run::SimRun;

/// The scenario audio directory (`scenarios/audio` at the repository root), or `None` when the
/// checkout has none.
pub fn audio_dir() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/audio");
    dir.join("index.tsv").is_file().then_some(dir)
}

/// One clip of `index.tsv`.
#[derive(Debug, Clone)]
pub struct Clip {
    /// `s1`, `fast`, …
    pub id: String,
    /// The text as a scenario gives it (Hanzi, punctuation included).
    pub text: String,
    /// Syllables per second of speech, pauses included (the index's `speech_rate_syl_per_s`).
    pub speech_rate_syl_per_s: f64,
}

/// The clips of `dir/index.tsv`, in file order.
pub fn clips(dir: &Path) -> Result<Vec<Clip>, String> {
    let path = dir.join("index.tsv");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split('\t').collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| format!("{}: no column `{name}`", path.display()))
    };
    let (id, hanzi, rate) = (
        column("id")?,
        column("hanzi")?,
        column("speech_rate_syl_per_s")?,
    );
    lines
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, line)| {
            let fields: Vec<&str> = line.split('\t').collect();
            let get = |c: usize| {
                fields
                    .get(c)
                    .copied()
                    .ok_or_else(|| format!("{}: line {}: too few columns", path.display(), i + 2))
            };
            Ok(Clip {
                id: get(id)?.to_string(),
                text: get(hanzi)?.to_string(),
                speech_rate_syl_per_s: get(rate)?
                    .parse()
                    .map_err(|e| format!("{}: line {}: rate: {e}", path.display(), i + 2))?,
            })
        })
        .collect()
}

/// The clip `id` of `dir/index.tsv`.
pub fn clip(dir: &Path, id: &str) -> Result<Clip, String> {
    clips(dir)?
        .into_iter()
        .find(|c| c.id == id)
        .ok_or_else(|| format!("no clip `{id}` in {}", dir.join("index.tsv").display()))
}

/// Method D's trajectory of `clip` with the default settings and the embedded library, timed
/// by the clip's JSON with its WAV (as `lipbench generate --text T --wav W --timing J`):
/// the files read here, the chain is `lipcore::speech::speak`, the application's own.
pub fn generate_clip(dir: &Path, clip: &Clip) -> Result<Trajectory, String> {
    let wav_path = dir.join(format!("{}.wav", clip.id));
    let json_path = dir.join(format!("{}.json", clip.id));
    let (wav_name, json_name) = (
        wav_path.display().to_string(),
        json_path.display().to_string(),
    );
    let read = |p: &Path| std::fs::read(p).map_err(|e| format!("{}: {e}", p.display()));
    let audio = audio::decode_wav(&wav_name, &read(&wav_path)?).map_err(|e| e.to_string())?;
    let file =
        TimingFile::parse(&json_name, &read(&json_path)?, None).map_err(|e| e.to_string())?;
    let library = VisemeLibrary::embedded().map_err(|e| e.to_string())?;
    let speech = speech::speak(
        SpeechInput {
            text: &clip.text,
            audio: Some(SourceAudio {
                source_name: &wav_name,
                audio: &audio,
            }),
            timing_file: Some(&file),
        },
        &library,
        None,
        SpeechConfig {
            text: &TextConfig::default(),
            timing: &TimingConfig::default(),
            generation: &GenerationConfig::default(),
        },
    )
    .map_err(|e| e.to_string())?;
    Ok(speech.generated.trajectory)
}

/// The worst value of a quantity over actuators (or cables), with whose it is.
#[derive(Debug, Clone, PartialEq)]
pub struct Worst {
    /// The value.
    pub value: f64,
    /// The actuator or cable.
    pub name: String,
}

impl Worst {
    fn of<'a>(items: impl Iterator<Item = (&'a str, f64)>) -> Worst {
        items.fold(
            Worst {
                value: 0.0,
                name: "-".into(),
            },
            |best, (name, value)| {
                if value > best.value {
                    Worst {
                        value,
                        name: name.to_string(),
                    }
                } else {
                    best
                }
            },
        )
    }
}

/// A run boiled down to what the normal-speech criteria look at.
#[derive(Debug, Clone, PartialEq)]
pub struct Digest {
    /// Largest torque-saturation fraction over the lip actuators.
    pub lip_torque: Worst,
    /// Largest speed-saturation fraction over the lip actuators.
    pub lip_speed: Worst,
    /// The jaw servo's torque-saturation fraction.
    pub jaw_torque: f64,
    /// The jaw servo's speed-saturation fraction.
    pub jaw_speed: f64,
    /// Largest travel-limit fraction over all actuators.
    pub travel: Worst,
    /// Largest command-clamp fraction over all actuators.
    pub clamp: Worst,
    /// Longest slack episode over all cables, s.
    pub slack_s: Worst,
    /// Largest over-tension fraction over all cables.
    pub over_tension: Worst,
    /// Largest tracking lag over the actuators whose command moves (≥ 2 % of its range), ms.
    pub lag_ms: Worst,
    /// The jaw's angle range, rad.
    pub jaw_range_rad: (f64, f64),
    /// PCC of achieved vs generated jawOpen (`None` if either is constant).
    pub pcc_jaw: Option<f64>,
    /// Mean PCC over the 9 most active generated channels.
    pub pcc_active: Option<f64>,
    /// The 9 most active generated channels.
    pub active: Vec<Channel>,
}

/// Runs `trajectory` on `model` with default settings and digests it.
pub fn run(model: &HeadModel, trajectory: &Trajectory) -> Result<(SimRun, Digest), String> {
    let run =
        sim::run::simulate(model, trajectory, &SimConfig::default()).map_err(|e| e.to_string())?;
    let digest = digest(model, trajectory, &run)?;
    Ok((run, digest))
}

/// The digest of `run`, the simulation of `generated` on `model`.
pub fn digest(model: &HeadModel, generated: &Trajectory, run: &SimRun) -> Result<Digest, String> {
    let report = &run.report;
    let jaw = model.jaw_actuator();
    let lips = || {
        report
            .actuators
            .iter()
            .enumerate()
            .filter(move |(i, _)| *i != jaw)
            .map(|(_, a)| a)
    };
    let jaw_report = report.actuators.get(jaw).ok_or("no jaw report")?;
    let moves = |i: usize| {
        let (lo, hi) = run
            .commands
            .frames
            .iter()
            .filter_map(|f| f.values.get(i))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(*v), h.max(*v))
            });
        hi - lo >= 0.02
    };
    let comparison = metrics::compare(
        &run.achieved,
        generated,
        &CompareOptions {
            max_lag_s: 0.0,
            ..CompareOptions::default()
        },
    )
    .map_err(|e| e.to_string())?;
    Ok(Digest {
        lip_torque: Worst::of(lips().map(|a| (a.name.as_str(), a.fractions[Limit::Torque]))),
        lip_speed: Worst::of(lips().map(|a| (a.name.as_str(), a.fractions[Limit::Speed]))),
        jaw_torque: jaw_report.fractions[Limit::Torque],
        jaw_speed: jaw_report.fractions[Limit::Speed],
        travel: Worst::of(
            report
                .actuators
                .iter()
                .map(|a| (a.name.as_str(), a.fractions[Limit::Travel])),
        ),
        clamp: Worst::of(
            report
                .actuators
                .iter()
                .map(|a| (a.name.as_str(), a.fractions[Limit::CommandClamp])),
        ),
        slack_s: Worst::of(report.cables.iter().map(|c| {
            (
                c.name.as_str(),
                c.longest[Limit::CableSlack].map_or(0.0, |e| e.duration_s),
            )
        })),
        over_tension: Worst::of(
            report
                .cables
                .iter()
                .map(|c| (c.name.as_str(), c.fractions[Limit::CableOverTension])),
        ),
        lag_ms: Worst::of(
            report
                .actuators
                .iter()
                .enumerate()
                .filter(|(i, _)| moves(*i))
                .map(|(_, a)| (a.name.as_str(), a.tracking.lag_ms.unwrap_or(0.0))),
        ),
        jaw_range_rad: (report.jaw.min_angle_rad, report.jaw.max_angle_rad),
        pcc_jaw: comparison.jaw_open.pcc,
        pcc_active: comparison.active.mean_pcc,
        active: comparison.active.channels.clone(),
    })
}

/// The normal-speech limits: every saturation fraction ≤ 1 %, no travel-limit hit, no slack
/// episode longer than 50 ms, lag ≤ 60 ms. The violations, empty when within limits.
pub fn normal_speech_violations(d: &Digest) -> Vec<String> {
    let mut out = Vec::new();
    let mut check = |what: &str, ok: bool, detail: String| {
        if !ok {
            out.push(format!("{what}: {detail}"));
        }
    };
    let pct = |w: &Worst| format!("{:.2} % ({})", w.value * 100.0, w.name);
    check("lip torque", d.lip_torque.value <= 0.01, pct(&d.lip_torque));
    check("lip speed", d.lip_speed.value <= 0.01, pct(&d.lip_speed));
    check(
        "jaw torque",
        d.jaw_torque <= 0.01,
        format!("{:.2} %", d.jaw_torque * 100.0),
    );
    check(
        "jaw speed",
        d.jaw_speed <= 0.01,
        format!("{:.2} %", d.jaw_speed * 100.0),
    );
    check("travel limit", d.travel.value == 0.0, pct(&d.travel));
    check("command clamp", d.clamp.value <= 0.01, pct(&d.clamp));
    check(
        "slack",
        d.slack_s.value <= 0.05,
        format!("{:.0} ms ({})", d.slack_s.value * 1e3, d.slack_s.name),
    );
    check(
        "over-tension",
        d.over_tension.value == 0.0,
        pct(&d.over_tension),
    );
    check(
        "lag",
        d.lag_ms.value <= 60.0,
        format!("{:.0} ms ({})", d.lag_ms.value, d.lag_ms.name),
    );
    out
}
