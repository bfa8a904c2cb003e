//! `lipbench compare GENERATED.csv CAPTURE.csv`: the paper's metrics (PCC, RMSE, MAJ) of a
//! generated trajectory against a capture, per channel and averaged, as a table or JSON.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use lipcore::blendshape::Channel;
use lipcore::livelink::{self, ParseOptions};
use lipcore::metrics::{self, CompareOptions, Comparison, Summary, per_s3_to_1e3};
use serde::Serialize;

/// Arguments of `lipbench compare`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The generated trajectory (a Live Link Face CSV, as `lipbench generate` writes).
    pub generated: PathBuf,
    /// The reference capture (a Live Link Face CSV); its timecodes count from its first row.
    pub capture: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Search this many milliseconds either way for the lag that maximises the mean PCC of the
    /// nine most active channels; 0 compares as the files are (0–2000).
    #[arg(long, default_value_t = 200.0, value_parser = super::max_lag_ms)]
    pub max_lag_ms: f64,
    /// Frame rate of both files' timecodes and of the comparison grid, Hz (1–1000).
    #[arg(long, default_value_t = 60.0, value_parser = super::frame_rate_hz)]
    pub fps: f64,
}

/// The JSON report: the two files and the comparison.
#[derive(Debug, Serialize)]
struct Report<'a> {
    generated: String,
    capture: String,
    #[serde(flatten)]
    comparison: &'a Comparison,
}

fn read_capture(path: &Path, fps: f64) -> anyhow::Result<livelink::Capture> {
    let text = crate::io::read_text(path)?;
    let options = ParseOptions {
        timecode_fps: fps,
        ..ParseOptions::default()
    };
    let capture = livelink::parse(&path.display().to_string(), &text, &options)?;
    for warning in &capture.warnings {
        eprintln!("warning: {warning}");
    }
    Ok(capture)
}

/// Runs `lipbench compare`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let generated = read_capture(&args.generated, args.fps)?.resample(args.fps);
    let capture = read_capture(&args.capture, args.fps)?;
    let options = CompareOptions {
        max_lag_s: args.max_lag_ms / 1000.0,
        ..CompareOptions::default()
    };
    let comparison = metrics::compare_capture(&generated, &capture, &options).map_err(|e| {
        anyhow::anyhow!(
            "cannot compare {} with {}: {e}",
            args.generated.display(),
            args.capture.display()
        )
    })?;
    if args.json {
        let report = Report {
            generated: args.generated.display().to_string(),
            capture: args.capture.display().to_string(),
            comparison: &comparison,
        };
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!(
            "{}",
            table(
                &args.generated.display().to_string(),
                &args.capture.display().to_string(),
                &comparison
            )
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn pcc_text(pcc: Option<f64>) -> String {
    pcc.map_or_else(|| "—".to_string(), |p| format!("{p:.3}"))
}

/// The human-readable report.
pub fn table(generated: &str, capture: &str, c: &Comparison) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "generated: {generated}");
    let _ = writeln!(out, "capture:   {capture}");
    let lag_note = match c.lag_frames.signum() {
        1 => " (the capture moves later)",
        -1 => " (the capture moves earlier)",
        _ => "",
    };
    let _ = writeln!(
        out,
        "lag {:+.1} ms{lag_note}; compared {} frames at {} Hz ({:.2}–{:.2} s of the generated)",
        c.lag_ms, c.overlap_frames, c.frame_rate_hz, c.overlap_start_s, c.overlap_end_s
    );
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "  {:<22} {:>7} {:>8} {:>10} {:>10}",
        "channel", "PCC", "RMSE", "MAJ gen", "MAJ cap"
    );
    for m in &c.channels {
        let mark = if c.active.channels.contains(&m.channel) {
            '*'
        } else {
            ' '
        };
        let _ = writeln!(
            out,
            "{mark} {:<22} {:>7} {:>8.4} {:>10.2} {:>10.2}",
            m.channel.arkit_name(),
            pcc_text(m.pcc),
            m.rmse,
            per_s3_to_1e3(m.candidate_maj_per_s3),
            per_s3_to_1e3(m.reference_maj_per_s3)
        );
    }
    let _ = writeln!(out);
    let summary = |out: &mut String, label: &str, s: &Summary| {
        let _ = writeln!(
            out,
            "  {:<22} {:>7} {:>8.4} {:>10.2} {:>10.2}",
            label,
            pcc_text(s.mean_pcc),
            s.mean_rmse,
            per_s3_to_1e3(s.candidate_maj_per_s3),
            per_s3_to_1e3(s.reference_maj_per_s3)
        );
    };
    let j = &c.jaw_open;
    let _ = writeln!(
        out,
        "  {:<22} {:>7} {:>8.4} {:>10.2} {:>10.2}",
        "jawOpen",
        pcc_text(j.pcc),
        j.rmse,
        per_s3_to_1e3(j.candidate_maj_per_s3),
        per_s3_to_1e3(j.reference_maj_per_s3)
    );
    summary(
        &mut out,
        &format!("mean, {} most active *", c.active.channels.len()),
        &c.active,
    );
    summary(&mut out, "mean, all 27", &c.all);
    let undefined = Channel::ALL.len() - c.all.pcc_channels;
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "MAJ (mean absolute jerk) in 10³/s³. * = the nine channels of largest variance in the \
         capture.{}",
        if undefined > 0 {
            format!(" PCC — : a constant channel ({undefined} of 27), left out of the mean PCC.")
        } else {
            String::new()
        }
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use lipcore::blendshape::Pose;
    use lipcore::trajectory::Trajectory;

    #[test]
    fn the_table_marks_active_channels_and_undefined_pccs() {
        let mut t = Trajectory::new(60.0);
        for i in 0..120 {
            let mut p = Pose::ZERO;
            p.set(Channel::JawOpen, 0.3 + 0.2 * (i as f64 * 0.2).sin());
            p.set(Channel::MouthFunnel, 0.2 + 0.1 * (i as f64 * 0.13).cos());
            t.frames.push(p);
        }
        let c = metrics::compare(&t, &t, &CompareOptions::default()).unwrap();
        let text = table("g.csv", "c.csv", &c);
        assert!(text.contains("generated: g.csv"));
        assert!(text.contains("lag +0.0 ms; compared 120 frames"));
        let jaw = text.lines().find(|l| l.starts_with("* jawOpen")).unwrap();
        assert!(jaw.contains("1.000"), "{jaw}");
        let close = text.lines().find(|l| l.contains(" mouthClose ")).unwrap();
        assert!(close.contains('—'), "{close}");
        assert!(text.contains("mean, 9 most active *"));
        assert!(text.contains("a constant channel (25 of 27)"));
    }
}
