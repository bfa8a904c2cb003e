//! `lipbench visemes …`: look at and check a viseme library (ours, built in, or a directory of
//! Live Link Face CSVs such as the paper's).

use std::path::PathBuf;
use std::process::ExitCode;

use lipcore::blendshape::Channel;
use lipcore::library::{LibraryWarningKind, VisemeLibrary};

use crate::plot::{self, Figure, Panel, Series};

mod build;

/// Viseme-library subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum Command {
    /// Draws each viseme's main channels over its cycle, as small multiples in one SVG.
    Plot(PlotArgs),
    /// Loads a library and prints what validation found; exit 1 if it found anything.
    Check(CheckArgs),
    /// Builds a library from raw captures of repeated pronunciations (filter, cycles at
    /// peaks, outlier rejection, DTW alignment, mean, duration normalisation).
    Build(build::BuildArgs),
}

/// Arguments of `lipbench visemes plot`.
#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// Directory of V1_BPM.csv … V14_AI.csv (default: the built-in library).
    pub dir: Option<PathBuf>,
    /// Where to write the SVG.
    #[arg(long)]
    pub out: PathBuf,
    /// How many channels (a left/right pair counts once) to draw per viseme: those with the
    /// largest range over the cycle.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u16).range(1..=27))]
    pub channels: u16,
}

/// Arguments of `lipbench visemes check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// Directory of V1_BPM.csv … V14_AI.csv (default: the built-in library).
    pub dir: Option<PathBuf>,
}

/// Runs a `lipbench visemes` subcommand.
pub fn run(command: Command) -> anyhow::Result<ExitCode> {
    match command {
        Command::Plot(args) => plot_cmd(args),
        Command::Check(args) => check_cmd(args),
        Command::Build(args) => build::run(args),
    }
}

fn plot_cmd(args: PlotArgs) -> anyhow::Result<ExitCode> {
    let library = crate::load::library(args.dir.as_deref())?;
    for warning in library.warnings() {
        eprintln!("warning: {warning}");
    }
    let svg = plot::render(&library_figure(&library, args.channels as usize));
    crate::io::write_atomic(&args.out, svg.as_bytes())?;
    eprintln!("wrote {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}

fn check_cmd(args: CheckArgs) -> anyhow::Result<ExitCode> {
    let library = crate::load::library(args.dir.as_deref())?;
    println!("{}: 14 visemes loaded", library.name());
    for v in library.visemes() {
        let (channel, range) = Channel::ALL.into_iter().map(|c| (c, v.range(c))).fold(
            (Channel::JawOpen, f64::NEG_INFINITY),
            |best, x| {
                if x.1 > best.1 { x } else { best }
            },
        );
        println!(
            "  {:<7} {:>3} frames, peak at τ = {:.2}, largest range {channel} {range:.3}",
            v.id().name(),
            v.len(),
            v.peak_tau()
        );
    }
    let warnings = library.warnings();
    if warnings.is_empty() {
        println!("no warnings");
        return Ok(ExitCode::SUCCESS);
    }
    for warning in warnings {
        println!("warning: {warning}");
    }
    println!("{} warning(s)", warnings.len());
    Ok(ExitCode::from(1))
}

/// The figure of a library: one panel per viseme with its `families` most-moving channel
/// families (a left/right pair counts once: left solid, right dashed), and its peak marked.
pub fn library_figure(library: &VisemeLibrary, families: usize) -> Figure {
    let panels = library
        .visemes()
        .iter()
        .map(|v| {
            let mut ranked: Vec<(f64, Channel)> =
                Channel::ALL.into_iter().map(|c| (v.range(c), c)).collect();
            ranked.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
            let mut picked: Vec<String> = Vec::new();
            for (_, c) in &ranked {
                let (family, _) = plot::channel_family(*c);
                if !picked.contains(&family) && picked.len() < families {
                    picked.push(family);
                }
            }
            let series = Channel::ALL
                .into_iter()
                .filter(|c| picked.contains(&plot::channel_family(*c).0))
                .map(|c| {
                    let (color, dashed) = plot::channel_style(c);
                    Series {
                        label: plot::family_label(c),
                        values: v.frames().iter().map(|p| p.get(c)).collect(),
                        color: color.to_string(),
                        dashed,
                    }
                })
                .collect();
            let still = library
                .warnings()
                .iter()
                .any(|w| w.viseme == Some(v.id()) && w.kind == LibraryWarningKind::NoLipMotion);
            Panel {
                title: if still {
                    format!("{} — no lip motion (defect)", v.id())
                } else {
                    v.id().to_string()
                },
                x_range: (0.0, 1.0),
                y_range: (0.0, 1.0),
                x_label: format!("τ ({} frames; dotted: peak)", v.len()),
                series,
                markers: vec![v.peak_tau()],
            }
        })
        .collect();
    let warnings = library.warnings().len();
    Figure {
        title: format!("Viseme library: {}", library.name()),
        subtitle: format!(
            "each viseme's {families} most-moving channels over one cycle (a left/right pair counts \
             once: left solid, right dashed); {warnings} warning(s)"
        ),
        columns: 4,
        plot_width: plot::DEFAULT_PLOT_WIDTH,
        panels,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_library_figure_has_a_panel_per_viseme_with_its_main_channels() {
        let library = VisemeLibrary::embedded().unwrap();
        let figure = library_figure(&library, 5);
        assert_eq!(figure.panels.len(), 14);
        for panel in &figure.panels {
            let mut families: Vec<&str> = panel.series.iter().map(|s| s.label.as_str()).collect();
            families.dedup();
            assert!(families.len() <= 5, "{}: {families:?}", panel.title);
        }
        // V8's main channel is jawOpen; V12's mouthPucker.
        assert!(figure.panels[7].series.iter().any(|s| s.label == "jawOpen"));
        assert!(
            figure.panels[11]
                .series
                .iter()
                .any(|s| s.label == "mouthPucker")
        );
        let svg = plot::render(&figure);
        assert!(svg.contains("V14_AI"));
    }
}
