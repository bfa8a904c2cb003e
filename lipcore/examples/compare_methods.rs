//! Prints how methods A–D differ on the paper's four sentences: smoothness (mean absolute
//! jerk, largest frame-to-frame step) and agreement with each other (mean PCC and RMSE over
//! the nine most active channels of the method compared against).
//!
//! ```text
//! cargo run -p lipcore --example compare_methods [-- VISEMES_DIR]
//! ```
//!
//! With no directory it uses the built-in library. The sentences' timing and the energy
//! envelope for D are synthetic (see `lipcore_testkit::material`): this shows how the methods
//! differ from each other, not how close any is to a human.

use lipcore::blendshape::Channel;
use lipcore::generate::{Generated, GenerationConfig, Method, generate};
use lipcore::library::{LibraryOptions, VisemeLibrary};
use lipcore::metrics::{CompareOptions, compare, mean_abs_jerk};
use lipcore_testkit::material;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let library = match std::env::args_os().nth(1) {
        None => VisemeLibrary::embedded()?,
        Some(dir) => {
            let dir = std::path::PathBuf::from(dir);
            let files = material::read_dir(&dir);
            let named: Vec<(&str, &[u8])> = files
                .iter()
                .filter(|(n, _)| n.ends_with(".csv"))
                .map(|(n, b)| (n.as_str(), b.as_slice()))
                .collect();
            VisemeLibrary::load(
                &dir.display().to_string(),
                &named,
                &LibraryOptions::default(),
            )?
        }
    };
    for w in library.warnings() {
        eprintln!("warning: {w}");
    }
    println!("library: {}", library.name());
    let no_lag = CompareOptions {
        max_lag_s: 0.0,
        ..CompareOptions::default()
    };
    let n = Method::ALL.len();
    let (mut maj_all, mut maj_jaw, mut step) = (vec![0.0; n], vec![0.0; n], vec![0.0f64; n]);
    let mut pcc = vec![vec![0.0; n]; n];
    let mut rmse = vec![vec![0.0; n]; n];
    for (name, specs) in material::SENTENCES {
        let u = material::sentence(specs);
        let energy = material::envelope(&u, 60.0);
        let runs: Vec<Generated> = Method::ALL
            .iter()
            .map(|&method| {
                let config = GenerationConfig {
                    method,
                    ..GenerationConfig::default()
                };
                generate(&u, &library, Some(&energy), &config)
            })
            .collect::<Result<_, _>>()?;
        print!("{name}: MAJ all 27 (10³/s³)");
        for (i, g) in runs.iter().enumerate() {
            let t = &g.trajectory;
            let all = Channel::ALL
                .iter()
                .filter_map(|&c| mean_abs_jerk(&t.channel(c), 60.0))
                .sum::<f64>()
                / 27.0;
            let jaw = mean_abs_jerk(&t.channel(Channel::JawOpen), 60.0).unwrap_or(0.0);
            let s = t
                .frames
                .windows(2)
                .flat_map(|w| w[0].0.iter().zip(w[1].0.iter()).map(|(a, b)| (a - b).abs()))
                .fold(0.0, f64::max);
            print!("  {}={:.2}", Method::ALL[i], all / 1e3);
            maj_all[i] += all / 4.0;
            maj_jaw[i] += jaw / 4.0;
            step[i] = step[i].max(s);
            for (j, other) in runs.iter().enumerate() {
                let c = compare(t, &other.trajectory, &no_lag)?;
                pcc[i][j] += c.active.mean_pcc.unwrap_or(f64::NAN) / 4.0;
                rmse[i][j] += c.active.mean_rmse / 4.0;
            }
        }
        println!();
    }
    println!("\nmean over S1–S4:");
    println!(
        "method  MAJ all 27  MAJ jawOpen  max step   PCC vs A  PCC vs B  PCC vs C  PCC vs D   RMSE vs A RMSE vs B RMSE vs C RMSE vs D"
    );
    for i in 0..n {
        print!(
            "  {}     {:>8.2}    {:>8.2}    {:>7.3}  ",
            Method::ALL[i],
            maj_all[i] / 1e3,
            maj_jaw[i] / 1e3,
            step[i]
        );
        for p in &pcc[i] {
            print!(" {p:>8.3} ");
        }
        print!(" ");
        for r in &rmse[i] {
            print!(" {r:>8.4} ");
        }
        println!();
    }
    println!(
        "\nMAJ in 10³/s³; max step: largest change of any channel between two frames (60 FPS); \
         PCC/RMSE: mean over the 9 most active channels of the column's method."
    );
    Ok(())
}
