//! `lipbench syllables TEXT [--wav F] [--timing F] [--json]`: the front end on its own — one row
//! per syllable with its pinyin, initial, final, visemes and times.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use super::ConfigArgs;
use crate::pipeline::{self, Inputs};

/// Arguments of `lipbench syllables`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The text: Hanzi, or pinyin with tone digits, tone marks or no tones.
    pub text: String,
    /// The audio of the text (WAV): syllables are found in it when there is no timing file.
    #[arg(long)]
    pub wav: Option<PathBuf>,
    /// A timing file for the text: JSON `[{"text", "start_s", "end_s"}, …]` or a Praat TextGrid.
    #[arg(long)]
    pub timing: Option<PathBuf>,
    /// Print JSON: `{"syllables": […], "pauses": […], "diagnostics": […], "duration_s": …}`.
    #[arg(long)]
    pub json: bool,
    /// Configuration file and overrides.
    #[command(flatten)]
    pub config: ConfigArgs,
}

/// Runs `lipbench syllables`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let config = args.config.load()?;
    let front = pipeline::front_end(
        Inputs {
            text: &args.text,
            wav: args.wav.as_deref(),
            timing: args.timing.as_deref(),
        },
        &config,
    )?;
    let utterance = &front.utterance;
    if args.json {
        println!("{}", serde_json::to_string_pretty(utterance)?);
        return Ok(ExitCode::SUCCESS);
    }
    for d in &utterance.diagnostics {
        eprintln!("warning: {}", d.message);
    }
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:>3}  {:<6} {:<8} {:<7} {:<6} {:<28} {:>8} {:>8} {:>10}",
        "#", "text", "pinyin", "initial", "final", "visemes", "start_s", "end_s", "confidence"
    );
    for (i, s) in utterance.syllables.iter().enumerate() {
        let mut visemes: Vec<&str> = s.syllable.visemes.iter().map(|v| v.name()).collect();
        if s.syllable.lang == lipcore::syllable::Lang::En {
            visemes.push("(en)");
        }
        let _ = writeln!(
            out,
            "{:>3}  {:<6} {:<8} {:<7} {:<6} {:<28} {:>8.3} {:>8.3} {:>10.2}",
            i + 1,
            s.syllable.text,
            s.syllable.pinyin,
            s.syllable.initial,
            s.syllable.final_,
            visemes.join(" "),
            s.start_s,
            s.end_s,
            s.confidence
        );
    }
    for p in &utterance.pauses {
        let _ = writeln!(out, "     pause {:.3}–{:.3} s", p.start_s, p.end_s);
    }
    let _ = writeln!(
        out,
        "{} syllables, {:.3} s, timed from the {}",
        utterance.syllables.len(),
        utterance.duration_s,
        front.timing_source
    );
    print!("{out}");
    Ok(ExitCode::SUCCESS)
}
