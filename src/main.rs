//! The `lipbench` command line: glue between files, terminals and the library crates.
//!
//! Every subcommand lives in `cmd/<name>.rs` with its own `Args` and `run`. Exit codes:
//!
//! | code | meaning |
//! |---|---|
//! | 0 | success (also when the reader of stdout went away, as `lipbench syllables … \| head` does) |
//! | 1 | a run completed but did not meet its expected outcome |
//! | 2 | bad input: a file, option or setting lipbench cannot use (the message names it) |
//! | 3 | an I/O failure writing outputs (disk full, permissions, a special file in the way) |
//! | 4 | an internal error: a bug in lipbench (please report the message) |

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use lipbench::cmd;

/// Speech-driven lip motion for robot heads: generate, simulate, record, check.
#[derive(Debug, Parser)]
#[command(name = "lipbench", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Text (and audio or a timing file) to timed syllables and their visemes.
    Syllables(cmd::syllables::Args),
    /// Text (and audio) to a 60 FPS ARKit lip trajectory by method A, B, C or D.
    Generate(cmd::generate::Args),
    /// Compares a generated trajectory with a capture (PCC, RMSE, MAJ).
    Compare(cmd::compare::Args),
    /// Viseme-library tools.
    #[command(subcommand)]
    Visemes(cmd::visemes::Command),
    /// Executes a blendshape trajectory on the digital twin of a robot head.
    Simulate(cmd::simulate::Args),
    /// Runs scenario files: generate, retarget, simulate, check, record.
    Run(cmd::run::Args),
    /// Merges the summaries of a suite's shards into one (summary, JUnit, ablation table).
    Merge(cmd::merge::Args),
    /// Robot head model tools (design the retargeting map; export to MuJoCo's MJCF).
    #[command(subcommand)]
    Model(cmd::model::Command),
    /// Calibration of a head's map from a capture of its face (plan → play → capture → fit).
    #[command(subcommand)]
    Calibrate(cmd::calibrate::Command),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    std::panic::set_hook(Box::new(|info| {
        let message = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        // Printing to a closed pipe (`lipbench syllables … | head`): the reader has what it
        // wanted; stop quietly, as command-line tools do.
        if message.contains("Broken pipe") || message.contains("failed printing to stdout") {
            std::process::exit(0);
        }
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        eprintln!(
            "internal error (a bug in lipbench; please report it with the command that caused \
             it): {message}{at}"
        );
    }));
    match std::panic::catch_unwind(|| run(cli)) {
        Ok(code) => code,
        Err(_) => ExitCode::from(lipbench::io::EXIT_INTERNAL),
    }
}

fn run(cli: Cli) -> ExitCode {
    let result = match cli.command {
        Command::Syllables(args) => cmd::syllables::run(args),
        Command::Generate(args) => cmd::generate::run(args),
        Command::Compare(args) => cmd::compare::run(args),
        Command::Visemes(command) => cmd::visemes::run(command),
        Command::Simulate(args) => cmd::simulate::run(args),
        Command::Run(args) => cmd::run::run(args),
        Command::Merge(args) => cmd::merge::run(args),
        Command::Model(command) => cmd::model::run(command),
        Command::Calibrate(command) => cmd::calibrate::run(command),
    };
    match result {
        Ok(code) => code,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::from(cmd::exit_code_of(&error))
        }
    }
}
