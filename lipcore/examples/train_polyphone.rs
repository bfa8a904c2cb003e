//! Trains the learned polyphone disambiguator (`lipcore/src/text/disambig.rs`) and writes
//! `lipcore/data/polyphone_model.bin`.
//!
//! **Data**: the training part of the CPP development split (Apache-2.0; kakaobrain/g2pM,
//! `data/dev.sent` + `dev.lb`): the sentences whose 0-based line number `k` has `k % 5 != 4`.
//! The held-out part (`k % 5 == 4`) is scored at the end, never trained on; the CPP test split
//! is not used. Deterministic: the same data gives the same bytes.
//!
//! **Model**: an averaged perceptron (Collins 2002) over the features of `disambig.rs`, one
//! decision per marked character among its candidates (the readings the training data gives
//! the character, plus the system reading); `EPOCHS` passes in a fixed shuffled order. The
//! averaged weights are quantised to `i16` at `SCALE` steps per perceptron unit, and only the
//! non-zero ones are written.
//!
//! Run: `cargo run -p lipcore --release --example train_polyphone -- DEV.sent DEV.lb OUT.bin`

use std::collections::{BTreeMap, HashMap};
use std::process::ExitCode;

use lipcore::text::disambig::{TrainingExample, training_example_at};

/// Passes over the training data (`EPOCHS` in the environment overrides, for tuning).
const EPOCHS: usize = 6;
const SCALE: f64 = 32.0;

struct Example {
    ex: TrainingExample,
    gold: String,
}

fn candidates_of<'a>(cands: &'a BTreeMap<char, Vec<String>>, e: &'a Example) -> Vec<&'a str> {
    let mut c: Vec<&str> = cands
        .get(&e.ex.ch)
        .map(|v| v.iter().map(String::as_str).collect())
        .unwrap_or_default();
    let sys = e.ex.system_reading();
    if !c.contains(&sys) {
        c.push(sys);
    }
    c
}

/// The best candidate: highest score, ties to the system reading, then candidate order (as
/// `disambig::apply`), without a margin.
fn predict<'a>(cands: &[&'a str], ex: &TrainingExample, w: impl Fn(u32) -> f64) -> &'a str {
    predict_with(cands, ex, w, 0.0, false)
}

/// The same, keeping the system reading unless the best beats it by `margin`, and, for a
/// character with `mixed` training readings, unless the best also beats it without the bias
/// (as `disambig::apply`).
fn predict_with<'a>(
    cands: &[&'a str],
    ex: &TrainingExample,
    w: impl Fn(u32) -> f64,
    margin: f64,
    mixed: bool,
) -> &'a str {
    let score = |c: &str| -> f64 { ex.keys(c).iter().map(|&k| w(k)).sum() };
    let context = |c: &str| -> f64 { ex.context_keys(c).iter().map(|&k| w(k)).sum() };
    let mut best: Option<(&str, f64)> = None;
    for &c in cands {
        let s = score(c);
        let better = match best {
            None => true,
            Some((b, bs)) => s > bs || (s == bs && c == ex.system_reading() && b != c),
        };
        if better {
            best = Some((c, s));
        }
    }
    match best {
        Some((b, s)) if b != ex.system_reading() => {
            match cands.iter().find(|&&c| c == ex.system_reading()) {
                Some(&sys) if s - score(sys) < margin => sys,
                Some(&sys)
                    if mixed
                        && context(b) - context(sys)
                            <= lipcore::text::disambig::CONTEXT_MARGIN * SCALE =>
                {
                    sys
                }
                _ => b,
            }
        }
        Some((b, _)) => b,
        None => "",
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(sent), Some(lb), Some(out)) = (args.first(), args.get(1), args.get(2)) else {
        eprintln!("usage: train_polyphone DEV.sent DEV.lb OUT.bin");
        return ExitCode::from(2);
    };
    let (Ok(sents), Ok(labels)) = (std::fs::read_to_string(sent), std::fs::read_to_string(lb))
    else {
        eprintln!("error: cannot read {sent} or {lb}");
        return ExitCode::FAILURE;
    };
    let mut train = Vec::new();
    let mut held = Vec::new();
    for (k, (s, label)) in sents.lines().zip(labels.lines()).enumerate() {
        let Some(mark) = s.find('▁') else { continue };
        let target = s[..mark].chars().count();
        let text: String = s.chars().filter(|&c| c != '▁').collect();
        let gold = label.trim().replace("u:", "v");
        // Erhua (`r5`) and 儿 are the erhua rules' business.
        if gold.starts_with('r') || text.chars().nth(target) == Some('儿') {
            continue;
        }
        let Some(ex) = training_example_at(&text, target).filter(|e| e.decides() || k % 5 == 4)
        else {
            continue;
        };
        let e = Example { ex, gold };
        if k % 5 == 4 {
            held.push(e)
        } else {
            train.push(e)
        }
    }
    // Candidates: each character's training readings, most frequent first.
    let mut counts: BTreeMap<char, BTreeMap<String, usize>> = BTreeMap::new();
    for e in &train {
        *counts
            .entry(e.ex.ch)
            .or_default()
            .entry(e.gold.clone())
            .or_default() += 1;
    }
    let cands: BTreeMap<char, Vec<String>> = counts
        .iter()
        .map(|(&c, m)| {
            let mut v: Vec<(&String, &usize)> = m.iter().collect();
            v.sort_by(|a, b| b.1.cmp(a.1).then_with(|| a.0.cmp(b.0)));
            (c, v.into_iter().map(|(r, _)| r.clone()).collect())
        })
        .collect();
    // Averaged perceptron with lazy averaging: w, and u = Σ t·Δw.
    let mut w: HashMap<u32, (f64, f64)> = HashMap::new();
    let mut t = 1.0f64;
    let mut order: Vec<usize> = (0..train.len()).collect();
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let epochs = std::env::var("EPOCHS")
        .ok()
        .and_then(|e| e.parse().ok())
        .unwrap_or(EPOCHS);
    for epoch in 0..epochs {
        // Fisher–Yates with a fixed xorshift generator.
        for i in (1..order.len()).rev() {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            order.swap(i, (rng % (i as u64 + 1)) as usize);
        }
        let mut wrong = 0;
        for &i in &order {
            let e = &train[i];
            let c = candidates_of(&cands, e);
            let pred = predict(&c, &e.ex, |k| w.get(&k).map_or(0.0, |x| x.0));
            if pred != e.gold {
                wrong += 1;
                for k in e.ex.keys(&e.gold) {
                    let x = w.entry(k).or_default();
                    x.0 += 1.0;
                    x.1 += t;
                }
                for k in e.ex.keys(pred) {
                    let x = w.entry(k).or_default();
                    x.0 -= 1.0;
                    x.1 -= t;
                }
            }
            t += 1.0;
        }
        eprintln!(
            "epoch {epoch}: {wrong} training mistakes of {}",
            train.len()
        );
    }
    let mut weights: Vec<(u32, i16)> = w
        .iter()
        .filter_map(|(&k, &(w, u))| {
            let q = ((w - u / t) * SCALE).round().clamp(-32767.0, 32767.0) as i16;
            (q != 0).then_some((k, q))
        })
        .collect();
    weights.sort_unstable();
    let quantised: HashMap<u32, f64> = weights.iter().map(|&(k, q)| (k, f64::from(q))).collect();
    let score = |set: &[Example], margin: f64, mixed_rule: bool| {
        let (mut sys, mut model) = (0, 0);
        for e in set {
            let c = candidates_of(&cands, e);
            sys += usize::from(e.ex.system_reading() == e.gold);
            let pred = if e.ex.decides() {
                let mixed = mixed_rule && cands.get(&e.ex.ch).is_some_and(|v| v.len() > 1);
                predict_with(
                    &c,
                    &e.ex,
                    |k| quantised.get(&k).copied().unwrap_or(0.0),
                    margin * SCALE,
                    mixed,
                )
            } else {
                e.ex.system_reading()
            };
            model += usize::from(pred == e.gold);
            if pred != e.gold && std::env::var_os("MISSES").is_some() {
                println!(
                    "{}\t{}\t{}\t{}",
                    e.ex.ch,
                    e.gold,
                    pred,
                    e.ex.system_reading()
                );
            }
        }
        let pct = |x: usize| 100.0 * x as f64 / set.len().max(1) as f64;
        (pct(sys), pct(model))
    };
    for margin in [0.0, 1.0, 2.0] {
        for mixed in [false, true] {
            let (hs, hm) = score(&held, margin, mixed);
            eprintln!(
                "margin {margin}, mixed rule {mixed}: held out: system {hs:.2} % → model {hm:.2} %"
            );
        }
    }
    let (ts, tm) = score(&train, lipcore::text::disambig::MARGIN, true);
    let (hs, hm) = score(&held, lipcore::text::disambig::MARGIN, true);
    eprintln!(
        "train {}: system {ts:.2} % → model {tm:.2} %; held out {}: system {hs:.2} % → model {hm:.2} % (toneful, 儿 excluded)",
        train.len(),
        held.len()
    );
    let mut text = String::new();
    for (c, v) in &cands {
        text.push(*c);
        text.push('\t');
        text.push_str(&v.join(" "));
        text.push('\n');
    }
    let mut bytes = Vec::new();
    bytes.extend_from_slice(b"LPM1");
    bytes.extend_from_slice(&(SCALE as u32).to_le_bytes());
    bytes.extend_from_slice(&(text.len() as u32).to_le_bytes());
    bytes.extend_from_slice(text.as_bytes());
    bytes.extend_from_slice(&(weights.len() as u32).to_le_bytes());
    for (k, _) in &weights {
        bytes.extend_from_slice(&k.to_le_bytes());
    }
    for (_, q) in &weights {
        bytes.extend_from_slice(&q.to_le_bytes());
    }
    let tmp = format!("{out}.tmp");
    if let Err(e) = std::fs::write(&tmp, &bytes).and_then(|()| std::fs::rename(&tmp, out)) {
        eprintln!("error: cannot write {out}: {e}");
        return ExitCode::FAILURE;
    }
    eprintln!(
        "wrote {out}: {} characters, {} weights, {} bytes",
        cands.len(),
        weights.len(),
        bytes.len()
    );
    ExitCode::SUCCESS
}
