//! `summary.md` and the ablation table, from a suite's run summaries.

use std::fmt::Write as _;

use lipcore::generate::Method;
use serde::Serialize;

use super::RunSummary;

fn opt(value: Option<f64>, decimals: usize) -> String {
    value.map_or("—".to_string(), |v| format!("{v:.decimals$}"))
}

/// `summary.md`: one row per run.
pub fn summary_table(summaries: &[RunSummary]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "| scenario | method | syllables | s | result | worst saturation | PCC vs capture | \
         MAJ gen./ach. | tracking PCC |"
    );
    let _ = writeln!(out, "|---|---|---:|---:|---|---|---:|---:|---:|");
    for s in summaries {
        let status = if s.judged {
            s.status.to_string()
        } else {
            format!("({})", s.status)
        };
        let worst = s
            .worst_saturation
            .as_ref()
            .map_or("—".to_string(), |(name, f)| {
                format!("{name} {:.1} %", 100.0 * f)
            });
        let _ = writeln!(
            out,
            "| {} | {} | {} | {:.1} | {} | {} | {} | {}/{} | {} |",
            s.scenario,
            s.method,
            s.syllables,
            s.duration_s,
            status,
            worst,
            opt(s.pcc_vs_capture, 3),
            opt(s.generated_maj_1e3, 2),
            opt(s.achieved_maj_1e3, 2),
            opt(s.tracking_pcc, 3),
        );
    }
    out
}

/// One cell of the ablation table.
#[derive(Debug, Serialize)]
struct AblationCell {
    scenario: String,
    method: String,
    pcc_vs_capture: Option<f64>,
    rmse_vs_capture: Option<f64>,
    generated_maj_1e3: Option<f64>,
    achieved_maj_1e3: Option<f64>,
    tracking_pcc: Option<f64>,
    worst_saturation: Option<(String, f64)>,
}

/// The ablation table in the paper's shape — a row per method, per sentence its PCC, RMSE
/// and MAJ — plus the saturation and tracking of each method, as Markdown and JSON.
pub fn ablation_table(summaries: &[RunSummary]) -> (String, String) {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Ablation: methods A–D\n\nPCC and RMSE: mean over the 9 most active channels of the \
         capture, achieved motion against the capture (— where a scenario has no capture). \
         MAJ: mean absolute jerk of the generated / achieved motion, 10³/s³. Tracking: PCC of \
         achieved against generated motion. Saturation: the actuator with the largest fraction \
         of time at its torque or speed limit.\n"
    );
    let mut names: Vec<&str> = Vec::new();
    for s in summaries {
        if !names.contains(&s.scenario.as_str()) {
            names.push(&s.scenario);
        }
    }
    let cell = |scenario: &str, method: Method| {
        summaries
            .iter()
            .find(|s| s.scenario == scenario && s.method == method.name())
    };
    for (title, f) in [
        (
            "PCC ↑",
            &(|s: &RunSummary| opt(s.pcc_vs_capture, 3)) as &dyn Fn(&RunSummary) -> String,
        ),
        ("RMSE ↓", &|s: &RunSummary| opt(s.rmse_vs_capture, 4)),
        ("MAJ generated / achieved ↓", &|s: &RunSummary| {
            format!(
                "{} / {}",
                opt(s.generated_maj_1e3, 2),
                opt(s.achieved_maj_1e3, 2)
            )
        }),
        ("tracking PCC ↑", &|s: &RunSummary| opt(s.tracking_pcc, 3)),
        ("worst saturation ↓", &|s: &RunSummary| {
            s.worst_saturation
                .as_ref()
                .map_or("—".to_string(), |(n, f)| {
                    format!("{n} {:.1} %", 100.0 * f)
                })
        }),
    ] {
        let _ = writeln!(md, "## {title}\n");
        let _ = writeln!(md, "| method | {} |", names.join(" | "));
        let _ = writeln!(md, "|---|{}", "---:|".repeat(names.len()));
        for m in Method::ALL {
            let cells: Vec<String> = names
                .iter()
                .map(|n| cell(n, m).map_or("—".to_string(), f))
                .collect();
            let _ = writeln!(md, "| {} | {} |", m.name(), cells.join(" | "));
        }
        md.push('\n');
    }
    let cells: Vec<AblationCell> = summaries
        .iter()
        .map(|s| AblationCell {
            scenario: s.scenario.clone(),
            method: s.method.clone(),
            pcc_vs_capture: s.pcc_vs_capture,
            rmse_vs_capture: s.rmse_vs_capture,
            generated_maj_1e3: s.generated_maj_1e3,
            achieved_maj_1e3: s.achieved_maj_1e3,
            tracking_pcc: s.tracking_pcc,
            worst_saturation: s.worst_saturation.clone(),
        })
        .collect();
    let json = serde_json::to_string_pretty(&cells).unwrap_or_else(|_| "[]".to_string()) + "\n";
    (md, json)
}
