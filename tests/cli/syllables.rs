//! `lipbench syllables`: the paper's four sentences against golden files, timed from their
//! audio alone, and the front end's bad-input behaviour.
//!
//! `LIPBENCH_BLESS=1 cargo test --test cli` rewrites the golden files; review the diff.

use super::common::{expect_exit, repo, s};

/// Runs `lipbench syllables TEXT --wav W --json` and compares with `tests/golden/syllables/ID.json`.
fn check_golden(id: &str, text: &str) {
    let wav = repo(&format!("scenarios/audio/{id}.wav"));
    let (stdout, _) = expect_exit(&["syllables", text, "--wav", s(&wav), "--json"], 0);
    let golden = repo(&format!("tests/golden/syllables/{id}.json"));
    if std::env::var_os("LIPBENCH_BLESS").is_some() {
        std::fs::write(&golden, &stdout).unwrap();
    }
    let expected = std::fs::read_to_string(&golden)
        .unwrap_or_else(|e| panic!("{}: {e} (LIPBENCH_BLESS=1 writes it)", golden.display()));
    assert_eq!(
        stdout,
        expected,
        "{id}: output differs from {}",
        golden.display()
    );

    // The required shape, and onsets close to espeak-ng's own (the committed boundary file).
    let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let syllables = json["syllables"].as_array().unwrap();
    for key in [
        "text",
        "pinyin",
        "initial",
        "final",
        "visemes",
        "start_s",
        "end_s",
        "confidence",
    ] {
        assert!(
            syllables.iter().all(|x| x.get(key).is_some()),
            "{id}: `{key}`"
        );
    }
    assert!(json["pauses"].is_array() && json["diagnostics"].is_array());
    let truth: Vec<serde_json::Value> = serde_json::from_str(
        &std::fs::read_to_string(repo(&format!("scenarios/audio/{id}.json"))).unwrap(),
    )
    .unwrap();
    let onsets: Vec<f64> = truth
        .iter()
        .filter(|t| t["text"].as_str() != Some(""))
        .map(|t| t["start_s"].as_f64().unwrap())
        .collect();
    assert_eq!(onsets.len(), syllables.len(), "{id}");
    for (x, t) in syllables.iter().zip(onsets) {
        let error_ms = 1000.0 * (x["start_s"].as_f64().unwrap() - t).abs();
        assert!(
            error_ms < 60.0,
            "{id}: {} onset off by {error_ms:.0} ms",
            x["text"]
        );
    }
}

#[test]
fn the_papers_four_sentences_match_their_golden_files() {
    check_golden("s1", "一个大西瓜");
    check_golden("s2", "师傅喝绿茶");
    check_golden("s3", "爸爸买白菜");
    check_golden("s4", "自己做早餐");
}

#[test]
fn syllables_print_a_table_and_decompose_the_papers_examples() {
    let (stdout, _) = expect_exit(&["syllables", "ba gua zuo ei a"], 0);
    for row in [
        "ba       b       a      V1_BPM V8_A",
        "gua      g       ua     V4_GKH V12_U V8_A",
        "zuo      z       uo     V6_ZCS V12_U V9_O",
        "ei       ",
        "V14_AI",
    ] {
        assert!(stdout.contains(row), "{row:?} missing from\n{stdout}");
    }
    assert!(stdout.contains("timed from the speaking rate"), "{stdout}");
}

#[test]
fn bad_input_is_a_clear_error_with_exit_2() {
    let (_, stderr) = expect_exit(&["syllables", "   "], 2);
    assert!(stderr.contains("empty"), "{stderr}");
    let (_, stderr) = expect_exit(&["syllables", "ni3 hao3 qwx"], 2);
    assert!(
        stderr.contains("`qwx`") && stderr.contains("character 9"),
        "{stderr}"
    );
    let (_, stderr) = expect_exit(&["syllables", "你好", "--wav", "no/such.wav"], 2);
    assert!(stderr.contains("no/such.wav"), "{stderr}");
    let not_wav = repo("Cargo.toml");
    let (_, stderr) = expect_exit(&["syllables", "你好", "--wav", s(&not_wav)], 2);
    assert!(
        stderr.contains("Cargo.toml") && stderr.contains("WAV"),
        "{stderr}"
    );
    // A timing file for another sentence.
    let timing = repo("scenarios/audio/s2.json");
    let (_, stderr) = expect_exit(&["syllables", "一个大西瓜", "--timing", s(&timing)], 2);
    assert!(
        stderr.contains("s2.json") && stderr.contains("does not match"),
        "{stderr}"
    );
    // Characters that are skipped are diagnostics, not errors.
    let (stdout, _) = expect_exit(&["syllables", "你好 ЖЖЖ 😀", "--json"], 0);
    let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(json["syllables"].as_array().unwrap().len(), 2);
    assert!(!json["diagnostics"].as_array().unwrap().is_empty());
    // English syllables are marked `"lang": "en"`, Mandarin ones carry no `lang` (issue 19).
    let (stdout, _) = expect_exit(&["syllables", "打开WiFi", "--json"], 0);
    let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let langs: Vec<&str> = json["syllables"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["lang"].as_str().unwrap_or("zh"))
        .collect();
    assert_eq!(langs, ["zh", "zh", "en", "en"]);
    // On the terminal each is one warning that names its characters once (regression: the
    // position used to be printed twice, "character 3: skipped … at characters 3–5").
    let (_, stderr) = expect_exit(&["syllables", "你好 ЖЖЖ 😀"], 0);
    let warnings: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("warning:"))
        .collect();
    assert_eq!(warnings.len(), 2, "{stderr}");
    assert!(
        warnings[0].starts_with("warning: skipped \"ЖЖЖ\"")
            && warnings[0].matches("character").count() == 1
            && warnings[0].contains("at characters 3–5"),
        "{stderr}"
    );
}
