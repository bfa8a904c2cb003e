//! `lipbench merge DIR… --out DIR [--junit FILE]`: puts the shards of a suite back together.
//! Reads `summary.json` from each directory (the `--out` of one `lipbench run --shard K/N`,
//! from one CI job or machine), refuses summaries of different suites and overlapping or
//! missing shards with a message naming them, and writes into `--out` what one unsharded run
//! writes: `summary.json`, `summary.md`, `junit.xml` (or `--junit FILE`) and, for an
//! `--ablation` suite, `ablation.md` and `.json`. Exits as `lipbench run` would have: 0 when
//! every judged run met its expectation, 1 when one did not, 2 for a run that could not be
//! carried out or for input that cannot be merged.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;

use super::Terminal;
use crate::summary::{self, Summary};

/// Arguments of `lipbench merge`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The shards' output directories (each with its `summary.json`), or `summary.json` files.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Where the merged summary goes (created if need be; a shard's summary in it is never
    /// overwritten).
    #[arg(long)]
    pub out: PathBuf,
    /// The merged JUnit XML (default `OUT/junit.xml`).
    #[arg(long, value_name = "FILE")]
    pub junit: Option<PathBuf>,
}

/// Runs `lipbench merge`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let mut parts = Vec::new();
    for dir in &args.dirs {
        let file = if dir.is_dir() {
            dir.join("summary.json")
        } else {
            dir.clone()
        };
        let bytes = crate::io::read_bytes(&file).with_context(|| {
            format!(
                "{}: no shard summary here (is it the --out of a `lipbench run`?)",
                dir.display()
            )
        })?;
        let part: Summary = serde_json::from_slice(&bytes).with_context(|| {
            format!(
                "{}: not a lipbench summary.json (version {})",
                file.display(),
                summary::SUMMARY_VERSION
            )
        })?;
        parts.push((file.display().to_string(), part));
    }
    let junit = args.junit.unwrap_or_else(|| args.out.join("junit.xml"));
    let files: Vec<PathBuf> = parts.iter().map(|(f, _)| PathBuf::from(f)).collect();
    let inputs: Vec<&std::path::Path> = files.iter().map(PathBuf::as_path).collect();
    super::prepare_suite_output(&args.out, Some(&junit), &inputs)?;
    let merged = summary::merge(&parts)?;
    super::write_summary_files(&args.out, &merged, Some(&junit))?;
    println!(
        "merged {} shard(s): {} run(s) of {} scenario(s) into {}",
        parts.len(),
        merged.runs.len(),
        merged.suite.scenarios.len(),
        args.out.display()
    );
    // The shards' own runs printed the GitHub annotations; printing them again would show
    // every failed check twice on the pull request.
    let terminal = Terminal {
        github: false,
        ..Terminal::detect()
    };
    Ok(super::finish(&merged, terminal))
}
