//! `lipbench model`: tools for robot head models. `model design` derives a model's retargeting
//! map, command ranges, offsets and leads from its prime movers for the library it will play
//! (the procedure: `sim::design`); `model export --mjcf` writes the model as an MJCF file for
//! MuJoCo (the mapping and its frames: `sim::mjcf`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use sim::design::{DesignSpec, design_model};
use sim::mjcf::{MjcfOptions, to_mjcf};
use sim::model::EMBEDDED_DEFAULT_TOML;

use crate::cmd::ConfigArgs;
use crate::io;

/// The `model` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum Command {
    /// Derives a model's follower terms, command ranges, offsets and command leads from its
    /// prime movers (a design file) for the envelope of a viseme library, on the twin; prints
    /// the sizing and each viseme's peak held; writes the model (other lines and comments kept).
    Design(DesignArgs),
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

/// Arguments of `lipbench model design`.
#[derive(Debug, clap::Args)]
pub struct DesignArgs {
    /// The design file: each actuator's prime movers (`models/head14.design.toml` is head14's).
    #[arg(value_name = "DESIGN.toml")]
    pub design: PathBuf,
    /// The model to design (TOML); the built-in head14 when absent.
    #[arg(long, value_name = "M.toml")]
    pub model: Option<PathBuf>,
    /// The viseme library the model will play (a directory of CSVs); the built-in one when
    /// absent.
    #[arg(long, value_name = "DIR")]
    pub visemes: Option<PathBuf>,
    /// The model file to write (atomically; never one of the inputs).
    #[arg(long, value_name = "M.toml")]
    pub out: PathBuf,
    /// Configuration file and overrides: the `[generation]` section's `energy.gain_max`, method
    /// D's largest energy gain, scales the library's envelope.
    #[command(flatten)]
    pub config: ConfigArgs,
}

/// Runs `lipbench model …`.
pub fn run(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Design(args) => design(args),
        Command::Export(args) => export(args),
    }
}

fn design(args: DesignArgs) -> anyhow::Result<ExitCode> {
    let mut inputs: Vec<&Path> = vec![args.design.as_path()];
    inputs.extend(args.model.as_deref());
    io::refuse_to_overwrite_file(&args.out, &inputs)?;
    let gain_max = args.config.load()?.generation.energy.gain_max;
    let (model_name, model_text) = match &args.model {
        Some(path) => (path.display().to_string(), io::read_text(path)?),
        None => (
            "the built-in model (models/head14.toml)".to_string(),
            EMBEDDED_DEFAULT_TOML.to_string(),
        ),
    };
    let spec_name = args.design.display().to_string();
    let spec = DesignSpec::from_toml_str(&spec_name, &io::read_text(&args.design)?)?;
    let library = crate::load::library(args.visemes.as_deref())?;
    let designed = design_model(
        &model_name,
        &model_text,
        &spec_name,
        &spec,
        &library,
        gain_max,
    )
    .with_context(|| format!("cannot design {model_name} from {spec_name}"))?;
    print!("{}", designed.report);
    io::write_atomic(&args.out, designed.toml.as_bytes())?;
    let (clamped, frames) = designed.report.clamped_frames;
    println!(
        "wrote {} ({} designed from {spec_name} for {}; {clamped} of {frames} library frames clamped)",
        args.out.display(),
        designed.model.name(),
        args.visemes.as_ref().map_or_else(
            || "the built-in viseme library".to_string(),
            |d| d.display().to_string()
        ),
    );
    Ok(ExitCode::SUCCESS)
}

fn export(args: ExportArgs) -> anyhow::Result<ExitCode> {
    let model = crate::load::model(args.model.as_deref())?;
    if let Some(input) = &args.model {
        io::refuse_to_overwrite_file(&args.out, &[input.as_path()])?;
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
