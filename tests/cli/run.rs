//! `lipbench run`: scenario suites end to end — expected outcomes and exit codes, bad scenario
//! files, sharding, the ablation table, reports, determinism, and the recordings of a real run
//! read back.

use std::collections::BTreeMap;
use std::path::Path;

use super::common::{
    FAILING_MAJ, PASSING, expect_exit, repo, s, scenario, scratch, stand_in_capture,
};

fn report(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap()
}

#[test]
fn expected_outcomes_decide_the_exit_code() {
    let dir = scratch("run-outcomes");
    let suite = dir.join("suite");
    std::fs::create_dir_all(&suite).unwrap();
    scenario(&suite, "passes", PASSING);
    scenario(
        &suite,
        "fails_as_expected",
        &format!("{FAILING_MAJ}[expect]\noutcome = \"fail\"\nchecks = [\"max_maj\"]\n"),
    );
    let out = dir.join("out");
    let (stdout, stderr) = expect_exit(&["run", s(&suite), "--no-record", "--out", s(&out)], 0);
    assert!(
        stdout.contains("| passes | D |") && stdout.contains("as expected"),
        "{stdout}"
    );
    assert!(
        stderr.contains("[2/2]"),
        "plain progress lines off a terminal: {stderr}"
    );
    let passed = report(&out.join("passes"));
    assert_eq!(passed["version"], 1);
    assert_eq!(passed["outcome"]["met"], true);
    assert_eq!(passed["scenario"]["method"], "D");
    assert!(
        passed["checks"].as_array().unwrap().len() >= 28,
        "14 actuators × 2 checks"
    );
    assert!(passed["simulation"]["actuators"].as_array().unwrap().len() == 14);
    let failed = report(&out.join("fails_as_expected"));
    assert_eq!(failed["outcome"]["met"], true);
    let maj: Vec<&serde_json::Value> = failed["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["key"] == "max_maj")
        .collect();
    assert_eq!(maj.len(), 2, "generated and achieved");
    assert!(maj.iter().all(|c| c["passed"] == false));
    for file in [
        "report.md",
        "jaw_open.svg",
        "utilisation.svg",
        "saturation.svg",
        "blendshapes.csv",
        "commands.csv",
        "sim.json",
    ] {
        assert!(out.join("passes").join(file).is_file(), "{file}");
    }
    assert!(out.join("summary.md").is_file());

    // An unexpected failure: exit 1, naming the check.
    let lone = scenario(&dir, "unexpected", FAILING_MAJ);
    let (_, stderr) = expect_exit(&["run", s(&lone), "--no-record", "--out", s(&out)], 1);
    assert!(stderr.contains("max_maj:generated failed"), "{stderr}");
    // An expected failure that does not happen: exit 1 too.
    let lone = scenario(
        &dir,
        "no_failure",
        &format!("{PASSING}[expect]\noutcome = \"fail\"\nchecks = [\"max_lag_ms:jaw\"]\n"),
    );
    let (_, stderr) = expect_exit(&["run", s(&lone), "--no-record", "--out", s(&out)], 1);
    assert!(
        stderr.contains("max_lag_ms:jaw was expected to fail but passed"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_scenarios_exit_2_naming_the_file_and_key() {
    let dir = scratch("run-bad");
    let out = dir.join("out");
    let check = |extra: &str, expected: &str| {
        let path = scenario(&dir, "bad", extra);
        let (_, stderr) = expect_exit(&["run", s(&path), "--out", s(&out)], 2);
        assert!(
            stderr.contains("bad.toml") && stderr.contains(expected),
            "{expected:?} missing from {stderr}"
        );
    };
    check("colour = \"red\"\n", "colour");
    check(
        "[checks]\nmax_torque_saturation = 2.0\n",
        "checks.max_torque_saturation",
    );
    check(
        "[checks.actuators.tongue]\nmax_lag_ms = 10\n",
        "no actuator `tongue`",
    );
    check("capture = \"missing.csv\"\n", "`capture`");
    check("[config.generation]\nema = 3\n", "ema");
    check(
        "[checks]\nmax_lag_ms = 10\n[expect]\noutcome = \"fail\"\nchecks = [\"max_lag_ms:tongue\"]\n",
        "no actuator `tongue`",
    );
    let (_, stderr) = expect_exit(&["run", s(&dir.join("nowhere"))], 2);
    assert!(stderr.contains("nowhere"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn shards_split_the_suite_and_ablation_runs_every_method() {
    let dir = scratch("run-shards");
    let suite = dir.join("suite");
    std::fs::create_dir_all(&suite).unwrap();
    for name in ["a", "b", "c"] {
        scenario(&suite, name, PASSING);
    }
    let mut seen = Vec::new();
    for shard in ["1/2", "2/2"] {
        let out = dir.join(shard.replace('/', "of"));
        expect_exit(
            &[
                "run",
                s(&suite),
                "--shard",
                shard,
                "--no-record",
                "--out",
                s(&out),
            ],
            0,
        );
        for name in ["a", "b", "c"] {
            if out.join(name).join("report.json").is_file() {
                seen.push(name);
            }
        }
    }
    seen.sort_unstable();
    assert_eq!(seen, ["a", "b", "c"], "each scenario in exactly one shard");
    let (_, stderr) = expect_exit(&["run", s(&suite), "--shard", "3/2"], 2);
    assert!(stderr.contains("3/2"), "{stderr}");

    let out = dir.join("ablation");
    let one = suite.join("a.toml");
    let (stdout, _) = expect_exit(
        &[
            "run",
            s(&one),
            "--ablation",
            "--no-record",
            "--out",
            s(&out),
        ],
        0,
    );
    assert!(stdout.contains("ablation table"), "{stdout}");
    for m in ["A", "B", "C", "D"] {
        assert!(out.join("a").join(m).join("report.json").is_file(), "{m}");
    }
    let table = std::fs::read_to_string(out.join("ablation.md")).unwrap();
    for row in ["| A |", "| B |", "| C |", "| D |"] {
        assert!(table.contains(row), "{row} missing from\n{table}");
    }
    let cells: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(out.join("ablation.json")).unwrap()).unwrap();
    assert_eq!(cells.len(), 4);
    // The paper's ablation in smoothness: fusion (C) is smoother than hard cuts (B), and the
    // energy + EMA stage (D) smoother still.
    let maj = |m: &str| {
        cells.iter().find(|c| c["method"] == m).unwrap()["generated_maj_1e3"]
            .as_f64()
            .unwrap()
    };
    assert!(maj("D") < maj("C") && maj("C") < maj("B"), "{cells:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A `.rrd`'s rows per entity path (static rows left out), and its scalar series in time
/// order, one per instance, keyed `<entity>/<series name>` (a source's entity holds its series
/// as instances named by its static `SeriesLines` names): (time on `time` in ns, value).
type RrdRows = (BTreeMap<String, usize>, BTreeMap<String, Vec<(i64, f64)>>);

fn rrd_series(path: &Path) -> RrdRows {
    use re_log_encoding::DecoderApp;
    use rerun::log::{Chunk, LogMsg};
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let timeline = rerun::TimelineName::from("time");
    let scalars = rerun::Scalars::descriptor_scalars().component;
    let series_names = rerun::SeriesLines::descriptor_names().component;
    let mut rows: BTreeMap<String, usize> = BTreeMap::new();
    let mut names: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut entity_rows: BTreeMap<String, Vec<(i64, Vec<f64>)>> = BTreeMap::new();
    for msg in DecoderApp::decode_lazy(file) {
        if let LogMsg::ArrowMsg(_, arrow) = msg.unwrap() {
            let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
            let entity = chunk.entity_path().to_string();
            if chunk.is_static() {
                for n in chunk.iter_slices::<String>(series_names) {
                    names.insert(entity.clone(), n.iter().map(|n| n.to_string()).collect());
                }
                continue;
            }
            *rows.entry(entity.clone()).or_default() += chunk.num_rows();
            let times = chunk.iter_component_indices(timeline, scalars);
            let values = chunk.iter_slices::<f64>(scalars);
            let scalar_rows = times
                .zip(values)
                .map(|((t, _), v)| (t.as_i64(), v.to_vec()));
            entity_rows.entry(entity).or_default().extend(scalar_rows);
        }
    }
    let mut series: BTreeMap<String, Vec<(i64, f64)>> = BTreeMap::new();
    for (entity, mut list) in entity_rows {
        // Entities without series names hold no scalars (the mouth, the events).
        let Some(names) = names.get(&entity) else {
            continue;
        };
        list.sort_by_key(|(t, _)| *t);
        for (k, name) in names.iter().enumerate() {
            let one = list.iter().map(|(t, v)| (*t, v[k])).collect();
            series.insert(format!("{entity}/{name}"), one);
        }
    }
    (rows, series)
}

/// Column `name` of a CSV file, parsed, in row order (`filter`: only rows whose column
/// `key.0` is `key.1`).
fn csv_column(path: &Path, name: &str, key: Option<(&str, &str)>) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = |column: &str| header.iter().position(|h| *h == column).unwrap();
    let value = at(name);
    let key = key.map(|(column, wanted)| (at(column), wanted));
    lines
        .map(|l| l.split(',').collect::<Vec<&str>>())
        .filter(|cells| key.is_none_or(|(k, wanted)| cells[k] == wanted))
        .map(|cells| cells[value].parse().unwrap())
        .collect()
}

/// A series of the `.rrd` against the samples it was made from (`times_s`, `values`, as the run's
/// CSV files have them, to the last bit): the first and last samples are rows, no more rows than
/// samples, and at every sample's time the viewer shows (latest at) that sample's value.
fn check_series(entity: &str, rows: &[(i64, f64)], times_s: &[f64], values: &[f64]) {
    let ns = |t: f64| (t * 1e9).round() as i64;
    assert_eq!(times_s.len(), values.len(), "{entity}");
    assert!(
        rows.len() >= 2 && rows.len() <= values.len(),
        "{entity}: {} rows",
        rows.len()
    );
    assert_eq!(
        rows.first().map(|r| r.0),
        times_s.first().map(|&t| ns(t)),
        "{entity}"
    );
    assert_eq!(
        rows.last().map(|r| r.0),
        times_s.last().map(|&t| ns(t)),
        "{entity}"
    );
    for (&t, &v) in times_s.iter().zip(values) {
        let shown = rows.partition_point(|(r, _)| *r <= ns(t));
        assert_eq!(
            rows[shown - 1].1.to_bits(),
            v.to_bits(),
            "{entity} at {t} s: {} shown, {v} sampled",
            rows[shown - 1].1
        );
    }
}

#[test]
fn runs_are_deterministic_and_their_recordings_read_back() {
    let dir = scratch("run-determinism");
    // Method B of the same sentence stands in for a human capture.
    let capture = stand_in_capture(&dir, "s1", "一个大西瓜");
    let path = scenario(
        &dir,
        "with_capture",
        &format!(
            "capture = \"{}\"\n[checks]\nmax_lag_ms = 10000\n[checks.capture]\nmin_pcc = -1.0\nmax_rmse = 1.0\n",
            s(&capture)
        ),
    );
    let (one, two) = (dir.join("one"), dir.join("two"));
    expect_exit(&["run", s(&path), "--out", s(&one)], 0);
    expect_exit(&["run", s(&path), "--out", s(&two)], 0);
    for file in [
        "report.json",
        "report.md",
        "blendshapes.csv",
        "sim.json",
        "actuators.csv",
        "run.mcap",
        "run.ros2.mcap",
        "jaw_open.svg",
        "saturation.svg",
    ] {
        let a = std::fs::read(one.join("with_capture").join(file)).unwrap();
        let b = std::fs::read(two.join("with_capture").join(file)).unwrap();
        assert!(
            a == b,
            "{file} differs between two runs of the same scenario"
        );
    }
    let r = report(&one.join("with_capture"));
    assert!(r["metrics"]["achieved_vs_capture"]["active"]["mean_pcc"].is_number());
    assert_eq!(
        r["checks"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|c| c["key"] == "min_pcc")
            .count(),
        1
    );

    // The .rrd reproduces the run's own CSVs exactly: generated and achieved blendshapes, the
    // jaw's torque and the pucker's utilisation. A source (one entity, its channels the
    // instances) keeps only the rows the view needs: a stretch where every channel rests is its
    // first and last row.
    let out = one.join("with_capture");
    let (rows, series) = rrd_series(&out.join("recording.rrd"));
    let frames = 106;
    let blendshape_times: Vec<f64> = (0..frames).map(|i| i as f64 / 60.0).collect();
    let mut constant = 0;
    for (source, csv) in [
        ("generated", "blendshapes.csv"),
        ("achieved", "achieved.csv"),
    ] {
        for channel in ["JawOpen", "JawLeft", "MouthClose", "MouthPucker"] {
            let values = csv_column(&out.join(csv), channel, None);
            assert_eq!(values.len(), frames, "{csv}");
            let mut arkit = channel.to_string();
            arkit[..1].make_ascii_lowercase();
            let entity = format!("/blendshapes/{source}/{arkit}");
            let rows = &series[&entity];
            check_series(&entity, rows, &blendshape_times, &values);
            if values.iter().all(|v| v.to_bits() == values[0].to_bits()) {
                constant += 1;
            }
        }
    }
    assert!(
        constant > 0,
        "a real run has channels that never move (jawLeft)"
    );
    let jaw_open = &series["/blendshapes/achieved/jawOpen"];
    assert!(jaw_open.len() > frames * 3 / 4, "{} rows", jaw_open.len());
    let capture = &series["/blendshapes/capture/jawOpen"];
    assert!(
        (2..=frames).contains(&capture.len()),
        "{} rows",
        capture.len()
    );
    let actuators = out.join("actuators.csv");
    for (actuator, field, column) in [
        ("jaw", "torque", "torque_nm"),
        ("lip_pucker", "utilisation", "utilisation"),
    ] {
        let key = Some(("actuator", actuator));
        let times = csv_column(&actuators, "time_s", key);
        let values = csv_column(&actuators, column, key);
        let entity = format!("/actuators/{field}/{actuator}");
        check_series(&entity, &series[&entity], &times, &values);
    }
    for (key, values) in &series {
        let entity = key.rsplit_once('/').unwrap().0;
        assert_eq!(values.len(), rows[entity], "{key}: a value in every row");
    }
    for source in ["generated", "achieved", "capture"] {
        assert!(
            rows.contains_key(&format!("/blendshapes/{source}")),
            "{rows:?}"
        );
    }
    assert!(
        rows.get("/events").is_some_and(|&n| n >= 5),
        "a syllable event each"
    );
    assert!(rows.keys().any(|k| k.starts_with("/mouth")), "{rows:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Issue 18: a reader sees the outcome and the failed or nearest-to-limit checks first, and the
/// plots' axes carry round values.
#[test]
fn report_md_puts_the_failing_check_on_the_first_screen() {
    let dir = scratch("run-first-screen");
    let out = dir.join("out");
    expect_exit(
        &[
            "run",
            s(&repo("scenarios/fast.toml")),
            "--no-record",
            "--out",
            s(&out),
        ],
        0,
    );
    let md = std::fs::read_to_string(out.join("fast/report.md")).unwrap();
    let first: Vec<&str> = md.lines().take(25).collect();
    let row = first
        .iter()
        .find(|l| l.starts_with("| max_torque_saturation |"))
        .unwrap_or_else(|| panic!("no torque row in the first 25 lines:\n{}", first.join("\n")));
    assert!(
        row.contains("| jaw (of 14) |") && row.contains("fail (expected)"),
        "{row}"
    );
    let glance = first
        .iter()
        .position(|l| l.starts_with("| check | worst |"));
    let torque = first.iter().position(|l| l == row);
    assert_eq!(
        glance.map(|g| g + 2),
        torque,
        "the failed check is the first row"
    );
    // Round ticks: on every axis of every plot the labels are evenly spaced by a step of 1, 2
    // or 5 × 10ⁿ and each is a whole multiple of it (not `0.13, 0.26, 0.39` or `0.88`).
    for plot in ["jaw_open.svg", "utilisation.svg", "saturation.svg"] {
        let svg = std::fs::read_to_string(out.join("fast").join(plot)).unwrap();
        let mut axes = 0;
        for panel in svg.split("<g>").skip(usize::from(svg.contains("<g>"))) {
            for anchor in ["end", "middle"] {
                let marker = format!(r##"text-anchor="{anchor}" fill="#555">"##);
                let ticks: Vec<f64> = (panel.split(marker.as_str()).skip(1))
                    .filter_map(|rest| rest.split('<').next()?.parse::<f64>().ok())
                    .collect();
                if ticks.len() < 2 {
                    continue;
                }
                axes += 1;
                let step = ticks[1] - ticks[0];
                let power = 10f64.powf(step.log10().floor());
                assert!(
                    [1.0, 2.0, 5.0, 10.0]
                        .iter()
                        .any(|m| (step / power - m).abs() < 1e-6),
                    "{plot}: step {step} of {ticks:?}"
                );
                for t in &ticks {
                    let k = t / step;
                    assert!((k - k.round()).abs() < 1e-6, "{plot}: {t} in {ticks:?}");
                }
                for pair in ticks.windows(2) {
                    assert!(
                        ((pair[1] - pair[0]) - step).abs() < 1e-9,
                        "{plot}: {ticks:?}"
                    );
                }
            }
        }
        let least = if plot == "saturation.svg" { 1 } else { 2 }; // a timeline has only x
        assert!(axes >= least, "{plot}: {axes} axes with ticks");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
