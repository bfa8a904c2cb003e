//! The command line's subcommands, one module each, and the pieces they share: the
//! configuration arguments and the terminal summary of a simulated run. Only `main.rs` uses
//! this module; nothing else in the crate imports `cmd`, and no subcommand imports another.

use std::fmt::Write as _;
use std::path::PathBuf;

use sim::report::{Episode, LimitMap};
use sim::run::SimRun;

use crate::config::PipelineConfig;

pub mod compare;
pub mod generate;
pub mod model;
pub mod run;
pub mod simulate;
pub mod syllables;
pub mod visemes;

/// The configuration options every pipeline command takes.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ConfigArgs {
    /// A configuration file (TOML with [text], [timing], [generation], [simulation] sections).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Override one setting, e.g. `--set timing.speaking_rate_syl_per_s=5` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

impl ConfigArgs {
    /// The configuration these options describe.
    pub fn load(&self) -> anyhow::Result<PipelineConfig> {
        PipelineConfig::from_args(self.config.as_deref(), &self.sets)
    }
}

/// `torque 3.2 % (longest 0.120 s at 1.000–1.120 s)` for each flag that was ever set.
fn flagged(fractions: &LimitMap<f64>, longest: &LimitMap<Option<Episode>>) -> Vec<String> {
    fractions
        .iter()
        .filter(|(_, fraction)| **fraction > 0.0)
        .map(|(limit, fraction)| {
            format!(
                "{} {:.1} % ({})",
                limit.name(),
                100.0 * fraction,
                episode(&longest[limit])
            )
        })
        .collect()
}

fn episode(e: &Option<Episode>) -> String {
    match e {
        Some(e) => format!(
            "longest {:.3} s at {:.3}–{:.3} s",
            e.duration_s, e.start_s, e.end_s
        ),
        None => String::new(),
    }
}

/// A short human summary: which actuators and cables hit a limit, and for how long.
pub fn sim_summary(run: &SimRun) -> String {
    let r = &run.report;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "simulated {:.2} s ({} frames) on {} at {} Hz; jaw {:.3}..{:.3} rad",
        r.duration_s, r.frames, r.model, r.step_hz, r.jaw.min_angle_rad, r.jaw.max_angle_rad
    );
    let mut clean = Vec::new();
    for a in &r.actuators {
        if !a.saturated() {
            clean.push(a.name.as_str());
            continue;
        }
        let _ = writeln!(
            out,
            "  {}: {}; peak utilisation {:.2}",
            a.name,
            flagged(&a.fractions, &a.longest).join(", "),
            a.peaks.utilisation.value
        );
    }
    for c in &r.cables {
        let parts = flagged(&c.fractions, &c.longest);
        if !parts.is_empty() {
            let _ = writeln!(
                out,
                "  cable {}: {}; peak tension {:.2} N",
                c.name,
                parts.join(", "),
                c.peak_tension.value
            );
        }
    }
    if clean.is_empty() {
        let _ = writeln!(out, "  every actuator reached a limit");
    } else {
        let _ = writeln!(out, "  within limits: {}", clean.join(", "));
    }
    out
}
