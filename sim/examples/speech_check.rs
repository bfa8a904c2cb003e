//! Checks a robot model on real speech: every clip of `scenarios/audio/index.tsv` (or the ids
//! given) through text → timing (the clip's JSON) → method D with the embedded viseme library →
//! retargeting → the twin, one line per clip: the worst saturation fractions, the longest cable
//! slack, the largest tracking lag, the jaw's range and how well the achieved blendshapes follow
//! the generated ones (PCC on jawOpen and the mean over the 9 most active channels).
//!
//! ```text
//! cargo run -p sim --release --example speech_check [-- [--model F.toml] [--verbose] [ID…]]
//! ```
//!
//! The last column lists what breaks the normal-speech limits (saturation fractions ≤ 1 %, no
//! travel-limit hit, clamp ≤ 1 %, slack episodes ≤ 50 ms, lag ≤ 60 ms); `fast` is expected to
//! break them at the jaw. `--verbose` adds every actuator and cable of each clip.

use sim_testkit::speech;

use sim::model::HeadModel;
use sim::report::{Limit, LimitMap};

/// ` torque   0.0% speed   1.2% …`: each flag of `fractions` with its time fraction.
fn fractions(fractions: &LimitMap<f64>) -> String {
    fractions
        .iter()
        .map(|(l, f)| format!(" {} {:5.1}%", l.tag(), f * 100.0))
        .collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut model_path = None;
    let mut verbose = false;
    let mut ids = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--model" => model_path = Some(args.next().ok_or("--model needs a file")?),
            "--verbose" => verbose = true,
            _ => ids.push(arg),
        }
    }
    let model = match &model_path {
        Some(path) => HeadModel::from_toml_str(path, &std::fs::read_to_string(path)?)?,
        None => HeadModel::embedded_default()?,
    };
    let dir = speech::audio_dir().ok_or("scenarios/audio/index.tsv not found")?;
    let mut clips = speech::clips(&dir)?;
    if !ids.is_empty() {
        clips.retain(|c| ids.contains(&c.id));
    }
    println!(
        "model {}; % of the time; slack = longest episode; lag = largest over moving actuators",
        model.name()
    );
    println!(
        "{:<12} {:>5} | {:>5} {:>5} | {:>5} {:>5} {:>5} {:>5} | {:>5} {:>6} {:>4} | {:>11} | {:>5} {:>5} | violations",
        "clip",
        "syl/s",
        "jawτ",
        "jawω",
        "lipτ",
        "lipω",
        "trav",
        "clamp",
        "slack",
        "over",
        "lag",
        "jaw rad",
        "PCCj",
        "PCC9"
    );
    for clip in &clips {
        let trajectory = speech::generate_clip(&dir, clip)?;
        let (run, d) = speech::run(&model, &trajectory)?;
        let violations = speech::normal_speech_violations(&d);
        let pcc = |p: Option<f64>| p.map_or_else(|| "-".into(), |v| format!("{v:.3}"));
        println!(
            "{:<12} {:>5.2} | {:>5.1} {:>5.1} | {:>5.1} {:>5.1} {:>5.1} {:>5.1} | {:>5.0} {:>6.2} {:>4.0} | {:.3}–{:.3} | {:>5} {:>5} | {}",
            clip.id,
            clip.speech_rate_syl_per_s,
            d.jaw_torque * 100.0,
            d.jaw_speed * 100.0,
            d.lip_torque.value * 100.0,
            d.lip_speed.value * 100.0,
            d.travel.value * 100.0,
            d.clamp.value * 100.0,
            d.slack_s.value * 1e3,
            d.over_tension.value * 100.0,
            d.lag_ms.value,
            d.jaw_range_rad.0,
            d.jaw_range_rad.1,
            pcc(d.pcc_jaw),
            pcc(d.pcc_active),
            if violations.is_empty() {
                "none".to_string()
            } else {
                violations.join("; ")
            }
        );
        if verbose {
            for a in &run.report.actuators {
                println!(
                    "    {:<22}{}  peak τ {:.3} N·m util {:.2} ω {:5.2} rad/s  rms {:.4} rad lag {:>5.1} ms",
                    a.name,
                    fractions(&a.fractions),
                    a.peaks.torque_nm.value,
                    a.peaks.utilisation.value,
                    a.peaks.speed_rad_s.value,
                    a.tracking.rms_error_rad,
                    a.tracking.lag_ms.unwrap_or(f64::NAN),
                );
            }
            for c in &run.report.cables {
                println!(
                    "    {:<22}{} (longest slack {:4.0} ms)  peak {:.2} N mean {:.2} N",
                    c.name,
                    fractions(&c.fractions),
                    c.longest[Limit::CableSlack].map_or(0.0, |e| e.duration_s * 1e3),
                    c.peak_tension.value,
                    c.mean_tension_n
                );
            }
            println!(
                "    most active: {}",
                d.active
                    .iter()
                    .map(|c| c.arkit_name())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }
    Ok(())
}
