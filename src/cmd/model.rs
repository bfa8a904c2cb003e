//! `lipbench model`: tools for robot head models. `model export --mjcf` writes the model as an
//! MJCF file for MuJoCo (the mapping and its frames: `sim::mjcf`).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use sim::mjcf::{MjcfOptions, to_mjcf};

use crate::cmd::ConfigArgs;
use crate::io;

/// The `model` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum Command {
    /// Writes the model in another simulator's format (MuJoCo's MJCF).
    Export(ExportArgs),
}

/// Arguments of `lipbench model export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// Write MJCF (MuJoCo's XML model format; the only format so far).
    #[arg(long, required = true)]
    pub mjcf: bool,
    /// Robot head model (TOML); the built-in head14 when absent.
    #[arg(long, value_name = "F.toml")]
    pub model: Option<PathBuf>,
    /// The file to write (atomically).
    #[arg(long, value_name = "F.xml")]
    pub out: PathBuf,
    /// Configuration file and overrides: the `[simulation]` section's `step_hz` becomes the
    /// MJCF timestep and its `gravity_m_s2` (skull frame) the MJCF gravity.
    #[command(flatten)]
    pub config: ConfigArgs,
}

/// Runs `lipbench model …`.
pub fn run(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Export(args) => export(args),
    }
}

fn export(args: ExportArgs) -> anyhow::Result<ExitCode> {
    let model = crate::load::model(args.model.as_deref())?;
    if let (Some(input), Some(name)) = (&args.model, args.out.file_name()) {
        let dir = args.out.parent().unwrap_or(std::path::Path::new("."));
        let dir = if dir.as_os_str().is_empty() {
            std::path::Path::new(".")
        } else {
            dir
        };
        io::refuse_to_overwrite(dir, &[&name.to_string_lossy()], &[input.as_path()])?;
    }
    let config = args.config.load()?.simulation;
    config.validate()?;
    let source = args.model.as_ref().map_or_else(
        || "the built-in model".to_string(),
        |p| p.display().to_string(),
    );
    let xml = to_mjcf(&model, &MjcfOptions::from_config(&config))
        .with_context(|| format!("cannot export {source} as MJCF"))?;
    io::write_atomic(&args.out, xml.as_bytes())?;
    println!("wrote {} (MJCF of {})", args.out.display(), model.name());
    Ok(ExitCode::SUCCESS)
}
