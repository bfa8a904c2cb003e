//! Runs a synthetic 10 s utterance on the default model and prints the summary.
use std::time::Instant;

/// ` torque   0.0% speed   1.2% …`: each flag of `fractions` with its time fraction.
fn fractions(fractions: &sim::report::LimitMap<f64>) -> String {
    fractions
        .iter()
        .map(|(l, f)| format!(" {} {:5.1}%", l.tag(), f * 100.0))
        .collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = sim::model::HeadModel::embedded_default()?;
    let trajectory = sim::synthetic::utterance(10.0, 1);
    let config = sim::config::SimConfig::default();
    let t0 = Instant::now();
    let run = sim::run::simulate(&model, &trajectory, &config)?;
    let el = t0.elapsed().as_secs_f64();
    println!(
        "{} steps in {el:.3} s: {:.1} µs/step, {:.1}x real time",
        run.report.steps,
        el / (run.report.steps as f64 + 500.0) * 1e6,
        10.0 / el
    );
    println!("jaw {:?}", run.report.jaw);
    for a in &run.report.actuators {
        println!(
            "{:22}{}  peak τ {:.3} util {:.2} ω {:.2}  rms {:.4} lag {:?} ms",
            a.name,
            fractions(&a.fractions),
            a.peaks.torque_nm.value,
            a.peaks.utilisation.value,
            a.peaks.speed_rad_s.value,
            a.tracking.rms_error_rad,
            a.tracking.lag_ms
        );
    }
    for c in &run.report.cables {
        println!(
            "{:22}{} peak {:.3} N mean {:.3}",
            c.name,
            fractions(&c.fractions),
            c.peak_tension.value,
            c.mean_tension_n
        );
    }
    Ok(())
}
