//! Scores the text front end on the CPP polyphone benchmark's development split
//! (`../shared/data/cpp/dev.sent` + `dev.lb`): the toneful and toneless reading of the one
//! marked polyphone of each sentence.
//!
//! The split is fixed: sentence `k` (0-based line number) is **held out** when `k % 5 == 4`
//! (1,978 of 9,893 sentences), and in the **training** part otherwise. The shipped model is
//! trained on all of dev (`train_polyphone`), so `held` scores it on its own training data:
//! the honest held-out figure is that of the model trained with `TRAIN_ON=part` (embed it,
//! rebuild, run `held`; `tools/polyphone/README.md`), and the honest figure of the shipped
//! model is `train_polyphone`'s 5-fold cross-validation (`CV5=1`).
//!
//! Run: `cargo run -p lipcore --release --example cpp_eval -- DEV.sent DEV.lb [held|train|all|fold0…fold4] [--misses]`
//! Output: `split sentences toneful% toneless%`, and with `--misses` one line per miss:
//! `char expected got sentence`.

use std::process::ExitCode;

use lipcore::text::{TextConfig, read};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(sent), Some(lb)) = (args.first(), args.get(1)) else {
        eprintln!("usage: cpp_eval DEV.sent DEV.lb [held|train|all|fold0…fold4] [--misses]");
        return ExitCode::from(2);
    };
    let split = args.get(2).map_or("held", String::as_str);
    let misses = args.iter().any(|a| a == "--misses");
    let (sents, labels) = match (std::fs::read_to_string(sent), std::fs::read_to_string(lb)) {
        (Ok(s), Ok(l)) => (s, l),
        (Err(e), _) => {
            eprintln!("error: cannot read {sent}: {e}");
            return ExitCode::FAILURE;
        }
        (_, Err(e)) => {
            eprintln!("error: cannot read {lb}: {e}");
            return ExitCode::FAILURE;
        }
    };
    let config = TextConfig {
        ambiguity_diagnostics: true,
        ..TextConfig::default()
    };
    // Targets reported ambiguous, and how many of those were misread.
    let (mut flagged, mut flagged_wrong, mut wrong) = (0usize, 0usize, 0usize);
    let (mut n, mut toneful, mut toneless) = (0usize, 0usize, 0usize);
    // Time spent in `read`, and the characters it read.
    let (mut read_s, mut read_chars) = (0.0f64, 0usize);
    for (k, (s, label)) in sents.lines().zip(labels.lines()).enumerate() {
        let held = k % 5 == 4;
        let take = match split {
            "held" => held,
            "train" => !held,
            // `foldF`: the sentences with k % 5 == F (`train_polyphone`'s `TRAIN_ON=foldF`).
            s => s
                .strip_prefix("fold")
                .and_then(|f| f.parse::<usize>().ok())
                .is_none_or(|f| k % 5 == f),
        };
        if !take {
            continue;
        }
        let Some(mark) = s.find('▁') else { continue };
        let target = s[..mark].chars().count();
        let text: String = s.chars().filter(|&c| c != '▁').collect();
        let ch = text.chars().nth(target).unwrap_or(' ');
        let expected = label.trim().replace("u:", "v");
        let mut ambiguous = false;
        let started = std::time::Instant::now();
        let result = read(&text, &config);
        read_s += started.elapsed().as_secs_f64();
        read_chars += text.chars().count();
        let got = match result {
            Ok(t) => {
                ambiguous = t.diagnostics.iter().any(|d| d.position == target);
                let mut got = String::from("?");
                for syl in t.syllables() {
                    let len = syl.text.chars().count();
                    if syl.position == target {
                        got = syl.pinyin.clone();
                        // A merged erhua syllable: 儿 is its second character.
                    } else if len == 2 && syl.position + 1 == target && ch == '儿' {
                        got = "r5".to_string();
                    }
                }
                got
            }
            Err(_) => "?".to_string(),
        };
        n += 1;
        let strip = |p: &str| p.trim_end_matches(|c: char| c.is_ascii_digit()).to_string();
        if got == expected {
            toneful += 1;
        } else {
            wrong += 1;
        }
        if ambiguous {
            if std::env::var_os("FLAGGED").is_some() {
                println!("flagged\t{ch}\t{expected}\t{got}\t{s}");
            }
            flagged += 1;
            flagged_wrong += usize::from(got != expected);
        }
        if strip(&got) == strip(&expected) {
            toneless += 1;
        }
        if got != expected && misses {
            println!("{ch}\t{expected}\t{got}\t{s}");
        }
    }
    let pct = |x: usize| 100.0 * x as f64 / n.max(1) as f64;
    println!(
        "{split}\t{n}\t{:.2}\t{:.2}\tambiguous: {flagged} flagged, {flagged_wrong} of them \
         misread, of {wrong} misread in all",
        pct(toneful),
        pct(toneless)
    );
    eprintln!(
        "read {read_chars} characters in {:.3} s: {:.0} characters/s (one core, diagnostics on)",
        read_s,
        read_chars as f64 / read_s.max(1e-9)
    );
    ExitCode::SUCCESS
}
