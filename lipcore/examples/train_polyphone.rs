//! Trains the learned polyphone disambiguator (`lipcore/src/text/disambig.rs`) and writes
//! `lipcore/data/polyphone_model.bin`.
//!
//! **Data**: the CPP development split (Apache-2.0; kakaobrain/g2pM, `data/dev.sent` +
//! `dev.lb`). The shipped model learns from **all** of it (the benchmark's reserved test split
//! is what measures it, and is not used here). `TRAIN_ON=part` learns from the training part
//! alone (0-based line number `k % 5 != 4`) and scores the held-out part (`k % 5 == 4`): the
//! model that `cpp_eval held` reports on honestly (that is the model shipped until the
//! design was fixed; with the all-dev model embedded, `cpp_eval held` scores training data).
//! `TRAIN_ON=foldF` holds fold `k % 5 == F` out instead, for `cpp_eval foldF`.
//! Deterministic: the same data gives the same bytes.
//!
//! **Model**: an averaged perceptron (Collins 2002) over the features of `disambig.rs`, one
//! decision per marked character among its candidates (the readings the training data gives
//! the character, plus the system reading); `EPOCHS` passes in a fixed shuffled order, each
//! example also updating while its best rival comes within `UPDATE_MARGIN` perceptron units of
//! the gold reading (a margin perceptron: chosen by cross-validation, 96.19 → 96.37 %). The
//! averaged weights are quantised to `i16` at `SCALE` steps per perceptron unit, and only the
//! non-zero ones are written.
//!
//! **Cross-validation**. `CV=1`: four folds inside the training part (fold `f` = 0…3 tests
//! the lines with `k % 5 == f` and trains on the other three), with the accuracy at each
//! margin rule and the log-loss of the confidence at each softmax temperature: the design
//! (features, learner, constants) is chosen on these folds, never on the held-out part.
//! `CV5=1`: five folds over all of dev (each trained on the other four; fold 4 is the held-out
//! part), pooled: the honest estimate for the model trained on all of dev, reported, not tuned
//! on. `DUMP=FILE` appends every test example's candidates and scores to FILE (for
//! `tools/polyphone/ensemble.py`). `MISSES=1` prints the folds' misses (`char gold model system line`). `EPOCHS`, `UM`
//! (update margin) and `CM` (context margin) override the constants; `LEARNER=logistic` trains
//! an L2-regularised multinomial logistic model on the same features instead (AdaGrad; `L2`,
//! `ETA`, `LR_EPOCHS`, `LR_UNIT`), tried and not adopted: 96.38 % against the perceptron's
//! 96.37 % on the four inner folds (96.46 % with the lexicon-word features that were tried
//! too, within the folds' noise), at three times the size.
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
    /// 0-based line number in the split.
    k: usize,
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
/// (the model-alone rule, as `disambig::apply` had it before the BiLSTM).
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
                Some(&sys) if mixed && context(b) - context(sys) <= context_margin() * SCALE => sys,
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
    let mut all = Vec::new();
    for (k, (s, label)) in sents.lines().zip(labels.lines()).enumerate() {
        let Some(mark) = s.find('▁') else { continue };
        let target = s[..mark].chars().count();
        let text: String = s.chars().filter(|&c| c != '▁').collect();
        let gold = label.trim().replace("u:", "v");
        // Erhua (`r5`) and 儿 are the erhua rules' business.
        if gold.starts_with('r') || text.chars().nth(target) == Some('儿') {
            continue;
        }
        let Some(ex) = training_example_at(&text, target) else {
            continue;
        };
        all.push(Example { ex, gold, k });
    }
    let train: Vec<&Example> = all.iter().filter(|e| e.k % 5 != 4).collect();
    if std::env::var_os("CV").is_some() {
        cross_validate(&train, 4, epochs_setting());
    }
    if std::env::var_os("CV5").is_some() {
        cross_validate(&all.iter().collect::<Vec<_>>(), 5, epochs_setting());
    }
    // The shipped model learns from all of the development split; `TRAIN_ON=part` trains on
    // the training part alone and scores the held-out part (the figure of `cpp_eval held`
    // with that model embedded); `TRAIN_ON=foldF` (F = 0…4) does the same with fold F held out
    // (`cpp_eval foldF`: the 5-fold figure of the whole front end).
    let held_fold = match std::env::var("TRAIN_ON").as_deref() {
        Ok("part") => Some(4),
        Ok(v) => v.strip_prefix("fold").and_then(|f| f.parse::<usize>().ok()),
        Err(_) => None,
    };
    let fit_set: Vec<&Example> = all
        .iter()
        .filter(|e| held_fold.is_none_or(|f| e.k % 5 != f))
        .collect();
    let (cands, weights) = fit(&fit_set, epochs_setting(), true);
    let quantised: HashMap<u32, f64> = weights.iter().map(|&(k, q)| (k, f64::from(q))).collect();
    let margin = MARGIN;
    let (ts, tm, _) = score(&fit_set, &cands, &quantised, margin, true, false);
    let what = match held_fold {
        Some(f) => format!("k % 5 != {f}"),
        None => "all of dev".to_string(),
    };
    eprintln!(
        "trained on {} ({what}): system {ts:.2} % → model {tm:.2} % on them (toneful, 儿 excluded)",
        fit_set.len()
    );
    if let Some(f) = held_fold {
        let held: Vec<&Example> = all.iter().filter(|e| e.k % 5 == f).collect();
        let (hs, hm, hl) = score(&held, &cands, &quantised, margin, true, false);
        eprintln!(
            "held out {} (k % 5 == {f}): system {hs:.2} % → model {hm:.2} % toneful, {hl:.2} % \
             toneless (儿 excluded)",
            held.len()
        );
    }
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

/// The softmax temperatures whose log-loss cross-validation reports (`disambig`'s
/// `TEMPERATURE` is the best of them).
const TEMPERATURES: [f64; 8] = [2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 16.0, 24.0];

/// Training also updates on a correct decision whose best rival scores within this many
/// perceptron units of it (`UM` in the environment overrides, for cross-validation).
const UPDATE_MARGIN: f64 = 4.0;

fn update_margin() -> f64 {
    std::env::var("UM")
        .ok()
        .and_then(|e| e.parse().ok())
        .unwrap_or(UPDATE_MARGIN)
}

/// The model-alone decision rule this example scores (`lipcore` itself weighs the perceptron
/// against the BiLSTM, and uses this rule only where the perceptron decides alone, see
/// `disambig.rs`): the system reading stays unless the best candidate beats it by `MARGIN`
/// perceptron units, and, for a character with more than one training reading, unless the
/// context (all features but the bias) favours it by more than `disambig::CONTEXT_MARGIN`.
const MARGIN: f64 = 0.0;

/// `disambig::CONTEXT_MARGIN`, or `CM` in the environment (for cross-validation).
fn context_margin() -> f64 {
    std::env::var("CM")
        .ok()
        .and_then(|e| e.parse().ok())
        .unwrap_or(lipcore::text::disambig::CONTEXT_MARGIN)
}

fn epochs_setting() -> usize {
    std::env::var("EPOCHS")
        .ok()
        .and_then(|e| e.parse().ok())
        .unwrap_or(EPOCHS)
}

type Candidates = BTreeMap<char, Vec<String>>;

/// Trains on the examples the model decides: the candidates (each character's training
/// readings, most frequent first) and the averaged, quantised weights, sorted by key.
fn fit(train: &[&Example], epochs: usize, verbose: bool) -> (Candidates, Vec<(u32, i16)>) {
    if std::env::var("LEARNER").is_ok_and(|v| v == "logistic") {
        return fit_logistic(train);
    }
    fit_perceptron(train, epochs, verbose)
}

/// The examples a model learns from (those whose character has a decision to make) and the
/// candidate readings of each character, most frequent first (ties by reading): what both
/// learners start from.
fn deciding_examples<'a>(train: &[&'a Example]) -> (Vec<&'a Example>, Candidates) {
    let train: Vec<&Example> = train.iter().copied().filter(|e| e.ex.decides()).collect();
    let mut counts: BTreeMap<char, BTreeMap<String, usize>> = BTreeMap::new();
    for e in &train {
        *counts
            .entry(e.ex.ch)
            .or_default()
            .entry(e.gold.clone())
            .or_default() += 1;
    }
    let cands: Candidates = counts
        .iter()
        .map(|(&c, m)| {
            let mut v: Vec<(&String, &usize)> = m.iter().collect();
            v.sort_by(|a, b| b.1.cmp(a.1).then_with(|| a.0.cmp(b.0)));
            (c, v.into_iter().map(|(r, _)| r.clone()).collect())
        })
        .collect();
    (train, cands)
}

/// The averaged perceptron.
fn fit_perceptron(
    train: &[&Example],
    epochs: usize,
    verbose: bool,
) -> (Candidates, Vec<(u32, i16)>) {
    let (train, cands) = deciding_examples(train);
    // Averaged perceptron with lazy averaging: w, and u = Σ t·Δw.
    let mut w: HashMap<u32, (f64, f64)> = HashMap::new();
    let mut t = 1.0f64;
    let mut order: Vec<usize> = (0..train.len()).collect();
    let mut rng = 0x2545_f491_4f6c_dd1du64;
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
            let Some(e) = train.get(i) else { continue };
            let c = candidates_of(&cands, e);
            let weight = |k: u32| w.get(&k).map_or(0.0, |x| x.0);
            let score = |r: &str| -> f64 { e.ex.keys(r).iter().map(|&k| weight(k)).sum() };
            let mut pred = predict(&c, &e.ex, weight);
            if pred == e.gold && update_margin() > 0.0 {
                // The best rival: updated against while it comes within the margin.
                let gold = score(&e.gold);
                if let Some(&rival) = c
                    .iter()
                    .filter(|&&r| r != e.gold)
                    .max_by(|a, b| score(a).total_cmp(&score(b)))
                    && gold - score(rival) < update_margin()
                {
                    pred = rival;
                }
            }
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
        if verbose {
            eprintln!(
                "epoch {epoch}: {wrong} training mistakes of {}",
                train.len()
            );
        }
    }
    let mut weights: Vec<(u32, i16)> = w
        .iter()
        .filter_map(|(&k, &(w, u))| {
            let q = ((w - u / t) * SCALE).round().clamp(-32767.0, 32767.0) as i16;
            (q != 0).then_some((k, q))
        })
        .collect();
    weights.sort_unstable();
    (cands, weights)
}

fn env_f(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|e| e.parse().ok())
        .unwrap_or(default)
}

/// The candidates (as `fit`) and the weights of a multinomial logistic model over the same
/// keys, L2-regularised, trained by AdaGrad.
fn fit_logistic(train: &[&Example]) -> (Candidates, Vec<(u32, i16)>) {
    let (train, cands) = deciding_examples(train);
    let epochs = env_f("LR_EPOCHS", 30.0) as usize;
    let l2 = env_f("L2", 3e-3);
    let eta = env_f("ETA", 0.05);
    let unit = env_f("LR_UNIT", 4.0);
    // Precomputed keys per example and candidate, the gold's index.
    let data: Vec<(Vec<Vec<u32>>, usize)> = train
        .iter()
        .filter_map(|e| {
            let c = candidates_of(&cands, e);
            let g = c.iter().position(|&r| r == e.gold)?;
            (c.len() > 1).then(|| (c.iter().map(|r| e.ex.keys(r)).collect(), g))
        })
        .collect();
    // Weight, and the sum of its squared gradients (AdaGrad's step size).
    let mut w: HashMap<u32, (f64, f64)> = HashMap::new();
    let mut order: Vec<usize> = (0..data.len()).collect();
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    for _ in 0..epochs {
        for i in (1..order.len()).rev() {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            order.swap(i, (rng % (i as u64 + 1)) as usize);
        }
        for &i in &order {
            let Some((keys, g)) = data.get(i) else {
                continue;
            };
            let s: Vec<f64> = keys
                .iter()
                .map(|ks| ks.iter().map(|k| w.get(k).map_or(0.0, |x| x.0)).sum())
                .collect();
            let top = s.iter().copied().fold(f64::MIN, f64::max);
            let z: f64 = s.iter().map(|x| (x - top).exp()).sum();
            let mut grads: HashMap<u32, f64> = HashMap::new();
            for (j, ks) in keys.iter().enumerate() {
                let p = (s[j] - top).exp() / z;
                let d = p - if j == *g { 1.0 } else { 0.0 };
                for &k in ks {
                    *grads.entry(k).or_default() += d;
                }
            }
            let mut sorted: Vec<(u32, f64)> = grads.into_iter().collect();
            sorted.sort_unstable_by_key(|x| x.0);
            for (k, d) in sorted {
                let x = w.entry(k).or_default();
                let grad = d + l2 * x.0;
                x.1 += grad * grad;
                x.0 -= eta * grad / (x.1.sqrt() + 1e-8);
            }
        }
    }
    let mut weights: Vec<(u32, i16)> = w
        .iter()
        .filter_map(|(&k, &(w, _))| {
            let q = (w * unit * SCALE).round().clamp(-32767.0, 32767.0) as i16;
            (q != 0).then_some((k, q))
        })
        .collect();
    weights.sort_unstable();
    (cands, weights)
}

/// Toneful accuracy (%) on `set` of the system reading and of the model (characters the model
/// does not decide keep the system reading). With `MISSES` set, prints the model's misses.
fn score(
    set: &[&Example],
    cands: &Candidates,
    quantised: &HashMap<u32, f64>,
    margin: f64,
    mixed_rule: bool,
    print: bool,
) -> (f64, f64, f64) {
    let (mut sys, mut model, mut toneless) = (0, 0, 0);
    let plain = |r: &str| r.trim_end_matches(|c: char| c.is_ascii_digit()).to_string();
    for e in set {
        let c = candidates_of(cands, e);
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
        toneless += usize::from(plain(pred) == plain(&e.gold));
        if pred != e.gold && print {
            println!(
                "{}\t{}\t{}\t{}\t{}",
                e.ex.ch,
                e.gold,
                pred,
                e.ex.system_reading(),
                e.k
            );
        }
    }
    let pct = |x: usize| 100.0 * x as f64 / set.len().max(1) as f64;
    (pct(sys), pct(model), pct(toneless))
}

/// `folds`-fold cross-validation of `set`: fold `f` tests the lines with `k % 5 == f` and
/// trains on the others. With `folds = 4` and the training part (`k % 5 != 4`) for `set`, the
/// design is chosen without the held-out part; with `folds = 5` and all of dev, it is the
/// honest estimate of a model trained on all of dev (its fold 4 is the held-out figure).
fn cross_validate(set: &[&Example], folds: usize, epochs: usize) {
    let margins = [0.0, 1.0];
    let mut totals = vec![(0.0, 0.0); margins.len() * 2];
    let mut nll = vec![0.0; TEMPERATURES.len()];
    let (mut right, mut right_toneless, mut n) = (0.0, 0.0, 0usize);
    for fold in 0..folds {
        let fit_set: Vec<&Example> = set.iter().copied().filter(|e| e.k % 5 != fold).collect();
        let test: Vec<&Example> = set.iter().copied().filter(|e| e.k % 5 == fold).collect();
        let (cands, weights) = fit(&fit_set, epochs, false);
        let q: HashMap<u32, f64> = weights.iter().map(|&(k, w)| (k, f64::from(w))).collect();
        // The confidence's softmax temperature: the log-loss of the gold reading among the
        // candidates the model weighs, at each temperature.
        for (t, sum) in TEMPERATURES.iter().zip(nll.iter_mut()) {
            for e in test.iter().filter(|e| e.ex.decides()) {
                let c = candidates_of(&cands, e);
                if c.len() < 2 {
                    continue;
                }
                let s: Vec<f64> = c
                    .iter()
                    .map(|r| {
                        e.ex.keys(r)
                            .iter()
                            .map(|k| q.get(k).copied().unwrap_or(0.0))
                            .sum::<f64>()
                            / (SCALE * t)
                    })
                    .collect();
                let top = s.iter().copied().fold(f64::MIN, f64::max);
                let z: f64 = s.iter().map(|x| (x - top).exp()).sum();
                let gold = c.iter().position(|&r| r == e.gold).and_then(|g| s.get(g));
                // A gold reading that is no candidate costs as much as a probability of 1e-3.
                *sum += gold.map_or(6.9, |g| -(g - top - z.ln()));
            }
        }
        if let Ok(path) = std::env::var("DUMP") {
            dump(&path, &test, &cands, &q);
        }
        let mut line = format!("fold {fold} ({}):", test.len());
        for (i, &margin) in margins.iter().enumerate() {
            for (j, mixed) in [false, true].into_iter().enumerate() {
                let print = margin == 0.0 && mixed && std::env::var_os("MISSES").is_some();
                let (s, m, l) = score(&test, &cands, &q, margin, mixed, print);
                if let Some(t) = totals.get_mut(2 * i + j) {
                    t.0 += s / folds as f64;
                    t.1 += m / folds as f64;
                }
                if margin == MARGIN && mixed {
                    right += m * test.len() as f64 / 100.0;
                    right_toneless += l * test.len() as f64 / 100.0;
                    n += test.len();
                }
                line.push_str(&format!(" m{margin}/{mixed} {m:.2}"));
            }
        }
        eprintln!("{line}");
    }
    for (t, sum) in TEMPERATURES.iter().zip(&nll) {
        eprintln!("CV temperature {t}: log-loss {:.1}", sum);
    }
    for (i, &margin) in margins.iter().enumerate() {
        for (j, mixed) in [false, true].into_iter().enumerate() {
            if let Some((s, m)) = totals.get(2 * i + j) {
                eprintln!(
                    "CV{folds} margin {margin} mixed {mixed}: system {s:.2} % → model {m:.2} %"
                );
            }
        }
    }
    eprintln!(
        "CV{folds} (shipped rule), pooled over the {n} test sentences: model {:.2} % toneful, \
         {:.2} % toneless",
        100.0 * right / n.max(1) as f64,
        100.0 * right_toneless / n.max(1) as f64
    );
}

/// Appends each test example's decision to `path` (`DUMP=path`), one line each: line number,
/// character, gold reading, the model-alone decision, the system reading, whether the model
/// decides, and every candidate with its score in perceptron units (`hang2:1.5 xing2:-0.25`).
/// `tools/polyphone/ensemble.py` weighs these against g2pM's BiLSTM.
fn dump(path: &str, test: &[&Example], cands: &Candidates, q: &HashMap<u32, f64>) {
    use std::fmt::Write as _;
    let mut text = String::new();
    for e in test {
        let c = candidates_of(cands, e);
        let mixed = cands.get(&e.ex.ch).is_some_and(|v| v.len() > 1);
        let w = |k: u32| q.get(&k).copied().unwrap_or(0.0);
        let pred = if e.ex.decides() {
            predict_with(&c, &e.ex, w, MARGIN * SCALE, mixed)
        } else {
            e.ex.system_reading()
        };
        let scores: Vec<String> = c
            .iter()
            .map(|r| {
                let s: f64 = e.ex.keys(r).iter().map(|&k| w(k)).sum();
                format!("{r}:{}", s / SCALE)
            })
            .collect();
        let _ = writeln!(
            text,
            "{}\t{}\t{}\t{}\t{}\t{}\t{}",
            e.k,
            e.ex.ch,
            e.gold,
            pred,
            e.ex.system_reading(),
            e.ex.decides(),
            scores.join(" ")
        );
    }
    let written = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .and_then(|mut f| std::io::Write::write_all(&mut f, text.as_bytes()));
    if let Err(e) = written {
        eprintln!("error: cannot append to {path}: {e}");
    }
}
