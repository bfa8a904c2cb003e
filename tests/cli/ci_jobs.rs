//! CI integration: the JUnit report read by an independent parser, shards merged back into
//! the summary of one unsharded run (and overlapping or missing shards refused by name), and
//! the ready job files of `docs/ci/` run locally — their own `lipbench` commands, with the
//! variables each CI system sets.

use std::path::{Path, PathBuf};
use std::process::Command;

use super::common::{FAILING_MAJ, PASSING, expect_exit, repo, s, scenario, scratch, text};

/// A small suite in `dir/suite/`: two passing scenarios, one failing as expected, one failing
/// unexpectedly (its two MAJ checks) and, with `broken`, one that cannot run (its audio is
/// not a WAV file).
fn suite(dir: &Path, broken: bool) -> PathBuf {
    let suite = dir.join("suite");
    std::fs::create_dir_all(&suite).unwrap();
    scenario(&suite, "a_passes", PASSING);
    scenario(&suite, "b_passes", PASSING);
    scenario(
        &suite,
        "c_fails_as_expected",
        &format!("{FAILING_MAJ}[expect]\noutcome = \"fail\"\nchecks = [\"max_maj\"]\n"),
    );
    scenario(&suite, "d_fails", FAILING_MAJ);
    if broken {
        let wav = suite.join("noise.wav");
        std::fs::write(&wav, b"RIFF this is not a WAV file").unwrap();
        std::fs::write(
            suite.join("e_broken.toml"),
            format!(
                "name = \"e_broken\"\ntext = \"一个大西瓜\"\naudio = \"{}\"\n{PASSING}",
                s(&wav)
            ),
        )
        .unwrap();
    }
    suite
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A summary without what legitimately differs between a merged and an unsharded run: wall
/// times, output paths and the provenance of a merge.
fn comparable(mut summary: serde_json::Value) -> serde_json::Value {
    summary["suite"]
        .as_object_mut()
        .unwrap()
        .remove("merged_from");
    for run in summary["runs"].as_array_mut().unwrap() {
        let run = run.as_object_mut().unwrap();
        for key in ["wall_s", "recordings_s", "report"] {
            run.remove(key);
        }
    }
    summary
}

#[test]
fn junit_report_parses_with_one_testcase_per_check_and_the_right_failures() {
    let dir = scratch("junit");
    let suite = suite(&dir, true);
    let out = dir.join("out");
    let xml = dir.join("report.xml");
    // A scenario that cannot run: exit 2, and the JUnit report is still written.
    expect_exit(
        &[
            "run",
            s(&suite),
            "--no-record",
            "--out",
            s(&out),
            "--junit",
            s(&xml),
        ],
        2,
    );
    let reader = std::io::BufReader::new(std::fs::File::open(&xml).unwrap());
    let report = junit_parser::from_reader(reader).expect("an independent parser reads it");
    let summary = json(&out.join("summary.json"));
    let runs = summary["runs"].as_array().unwrap();
    assert_eq!(report.suites.len(), 5, "one testsuite per scenario");
    for (suite, run) in report.suites.iter().zip(runs) {
        assert_eq!(suite.name, run["scenario"].as_str().unwrap());
        let checks = run["checks"].as_array().unwrap().len();
        let expectations = run["expectations"].as_array().unwrap().len();
        if run["status"] == "ERROR" {
            assert_eq!(suite.cases.len(), 1);
            assert!(suite.cases[0].status.is_error());
            assert_eq!(suite.errors, 1);
            continue;
        }
        // PASSING sets two checks per actuator; FAILING_MAJ one per motion.
        let least = if suite.name.ends_with("passes") {
            28
        } else {
            2
        };
        assert!(checks >= least, "{}: {checks} checks", suite.name);
        assert_eq!(suite.cases.len(), checks + expectations, "{}", suite.name);
        assert_eq!(suite.tests as usize, suite.cases.len());
        let skipped = (run["checks"].as_array().unwrap().iter())
            .filter(|c| c["outcome"] == "skipped")
            .count();
        assert_eq!(suite.skipped as usize, skipped, "{}", suite.name);
        for case in &suite.cases {
            assert_eq!(
                case.classname.as_deref(),
                Some(format!("lipbench.{}", suite.name).as_str())
            );
        }
    }
    let failures: Vec<(&str, &str)> = (report.suites.iter())
        .flat_map(|suite| {
            (suite.cases.iter())
                .filter(|c| c.status.is_failure())
                .map(move |c| (suite.name.as_str(), c.original_name.as_str()))
        })
        .collect();
    assert_eq!(
        failures,
        [
            ("d_fails", "max_maj:generated"),
            ("d_fails", "max_maj:achieved")
        ],
        "only the unexpected failures fail; the expected ones pass"
    );
    assert_eq!(report.failures, 2);
    assert_eq!(report.errors, 1);
    let expected = &report.suites[2];
    let maj = (expected.cases.iter())
        .find(|c| c.original_name == "max_maj:generated")
        .unwrap();
    assert!(maj.status.is_success());
    assert!(
        maj.system_out
            .as_deref()
            .unwrap_or_default()
            .contains("as the scenario expects"),
        "{maj:?}"
    );
    assert!(
        expected
            .cases
            .iter()
            .any(|c| c.original_name == "expect max_maj" && c.status.is_success())
    );
    let failure = (report.suites[3].cases.iter())
        .find(|c| c.status.is_failure())
        .unwrap();
    let message = match &failure.status {
        junit_parser::TestStatus::Failure(f) => f.message.clone(),
        other => panic!("{other:?}"),
    };
    assert!(
        message.starts_with("max_maj:generated = ") && message.contains("must be ≤ 0"),
        "{message}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn merge_refuses_overlapping_missing_and_foreign_shards_by_name() {
    let dir = scratch("merge-refuse");
    let suite = suite(&dir, false);
    let shard = |k: usize| {
        let out = dir.join(format!("shard-{k}"));
        let spec = format!("{k}/4");
        let status = super::common::lipbench(&[
            "run",
            s(&suite),
            "--shard",
            &spec,
            "--no-record",
            "--out",
            s(&out),
        ])
        .status;
        assert!(
            status.code().is_some_and(|c| c <= 1),
            "shard {spec}: {status}"
        );
        out
    };
    let shards: Vec<PathBuf> = (1..=4).map(shard).collect();
    let merged = dir.join("merged");
    let (_, stderr) = expect_exit(
        &[
            "merge",
            s(&shards[0]),
            s(&shards[1]),
            s(&shards[3]),
            "--out",
            s(&merged),
        ],
        2,
    );
    assert!(stderr.contains("shard 3/4 is missing"), "{stderr}");
    let (_, stderr) = expect_exit(
        &[
            "merge",
            s(&shards[0]),
            s(&shards[1]),
            s(&shards[1]),
            s(&shards[2]),
            s(&shards[3]),
            "--out",
            s(&merged),
        ],
        2,
    );
    assert!(
        stderr.contains("shard 2/4 is given more than once") && stderr.contains("shard-2"),
        "{stderr}"
    );
    let whole = dir.join("whole");
    expect_exit(
        &[
            "run",
            s(&suite.join("a_passes.toml")),
            "--no-record",
            "--out",
            s(&whole),
        ],
        0,
    );
    let (_, stderr) = expect_exit(&["merge", s(&shards[0]), s(&whole), "--out", s(&merged)], 2);
    assert!(stderr.contains("is not of the same suite"), "{stderr}");
    let (_, stderr) = expect_exit(&["merge", s(&dir.join("nowhere")), "--out", s(&merged)], 2);
    assert!(
        stderr.contains("nowhere") && stderr.contains("no shard summary"),
        "{stderr}"
    );
    let (_, stderr) = expect_exit(
        &[
            "merge",
            s(&shards[0]),
            s(&shards[1]),
            s(&shards[2]),
            s(&shards[3]),
            "--out",
            s(&shards[0]),
        ],
        2,
    );
    assert!(
        stderr.contains("refusing to overwrite the input") && stderr.contains("summary.json"),
        "{stderr}"
    );
    assert!(!merged.exists(), "nothing written by a refused merge");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The `lipbench …` command lines of a job file (YAML `run:`/`- ` entries or shell lines).
fn lipbench_commands(file: &str) -> Vec<String> {
    let text = std::fs::read_to_string(repo(file)).unwrap();
    text.lines()
        .map(|l| l.trim_start())
        .map(|l| l.strip_prefix("- ").unwrap_or(l))
        .map(|l| l.strip_prefix("run: ").unwrap_or(l))
        .filter(|l| l.starts_with("lipbench run") || l.starts_with("lipbench merge"))
        .map(str::to_string)
        .collect()
}

/// Runs `command` with bash in `dir`, the built `lipbench` first on PATH and `env` set;
/// returns its exit code.
fn sh(dir: &Path, command: &str, env: &[(&str, String)]) -> i32 {
    let bin = Path::new(env!("CARGO_BIN_EXE_lipbench")).parent().unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let out = Command::new("bash")
        .arg("-c")
        .arg(command)
        .current_dir(dir)
        .env("PATH", path)
        .env_remove("GITHUB_ACTIONS")
        .envs(env.iter().map(|(k, v)| (k, v)))
        .output()
        .unwrap();
    assert!(
        out.status.code().is_some_and(|c| c <= 2),
        "{command}\n{}\n{}",
        text(&out.stdout),
        text(&out.stderr)
    );
    out.status.code().unwrap()
}

/// Checks that `merged` (a merge's --out) holds what the unsharded `whole` does.
fn same_as_unsharded(merged: &Path, whole: &Path, what: &str) {
    assert_eq!(
        comparable(json(&merged.join("summary.json"))),
        comparable(json(&whole.join("summary.json"))),
        "{what}: merged shards differ from one unsharded run"
    );
    assert_eq!(
        std::fs::read_to_string(merged.join("summary.md"))
            .unwrap()
            .lines()
            .count(),
        std::fs::read_to_string(whole.join("summary.md"))
            .unwrap()
            .lines()
            .count()
    );
    let reader = std::io::BufReader::new(std::fs::File::open(merged.join("junit.xml")).unwrap());
    let report = junit_parser::from_reader(reader).unwrap();
    assert_eq!(report.suites.len(), 4, "{what}");
    assert_eq!(report.failures, 2, "{what}: d_fails's two MAJ checks");
}

#[test]
fn the_job_files_shard_and_merge_to_the_unsharded_summary() {
    let dir = scratch("ci-jobs");
    suite(&dir, false);
    fn env(extra: &[(&'static str, String)]) -> Vec<(&'static str, String)> {
        let mut env = vec![("SUITE", "suite/".to_string()), ("SHARDS", "4".to_string())];
        env.extend(extra.iter().cloned());
        env
    }
    let unsharded = sh(&dir, "lipbench run \"$SUITE\" --out whole", &env(&[]));
    assert_eq!(unsharded, 1, "d_fails fails unexpectedly");
    let whole = dir.join("whole");

    // GitHub Actions: the matrix is 1..=SHARDS; `${{ matrix.shard }}` is the job's entry.
    let file = "docs/ci/github-actions.yml";
    let yaml = std::fs::read_to_string(repo(file)).unwrap();
    assert!(
        yaml.contains("SHARDS: 4") && yaml.contains("shard: [1, 2, 3, 4]"),
        "{file}"
    );
    let [run, merge] = &lipbench_commands(file)[..] else {
        panic!("{file}: one run and one merge command");
    };
    let mut codes = Vec::new();
    for k in 1..=4 {
        let command = run.replace("${{ matrix.shard }}", &k.to_string());
        codes.push(sh(&dir, &command, &env(&[])));
    }
    assert!(
        codes.contains(&1) && codes.iter().all(|c| *c <= 1),
        "{codes:?}"
    );
    assert_eq!(
        sh(&dir, merge, &env(&[])),
        unsharded,
        "{file}: merge exits as the run"
    );
    same_as_unsharded(&dir.join("merged"), &whole, file);
    std::fs::remove_dir_all(dir.join("shards")).unwrap();
    std::fs::remove_dir_all(dir.join("merged")).unwrap();

    // GitLab CI: `parallel: 4` sets CI_NODE_INDEX (1-based) and CI_NODE_TOTAL.
    let file = "docs/ci/gitlab-ci.yml";
    let yaml = std::fs::read_to_string(repo(file)).unwrap();
    assert!(yaml.contains("parallel: 4"), "{file}");
    let [run, merge] = &lipbench_commands(file)[..] else {
        panic!("{file}: one run and one merge command");
    };
    for k in 1..=4 {
        let node = [
            ("CI_NODE_INDEX", k.to_string()),
            ("CI_NODE_TOTAL", "4".to_string()),
        ];
        sh(&dir, run, &env(&node));
    }
    assert_eq!(sh(&dir, merge, &env(&[])), unsharded, "{file}");
    same_as_unsharded(&dir.join("merged"), &whole, file);

    // Slurm: the array script as each task runs it, then the merge script.
    let array = repo("docs/ci/slurm-shards.sh");
    let script = std::fs::read_to_string(&array).unwrap();
    assert!(script.contains("#SBATCH --array=1-4"));
    for k in 1..=4 {
        let task = [
            ("SLURM_ARRAY_TASK_ID", k.to_string()),
            ("SLURM_ARRAY_TASK_COUNT", "4".to_string()),
            ("SLURM_CPUS_PER_TASK", "1".to_string()),
            ("OUT", "slurm".to_string()),
        ];
        sh(&dir, &format!("bash {}", s(&array)), &env(&task));
    }
    let merge = repo("docs/ci/slurm-merge.sh");
    let code = sh(
        &dir,
        &format!("bash {}", s(&merge)),
        &env(&[("OUT", "slurm".to_string())]),
    );
    assert_eq!(code, unsharded, "slurm-merge.sh");
    same_as_unsharded(&dir.join("slurm/merged"), &whole, "docs/ci/slurm-*.sh");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ci_terminal_prints_one_line_per_run_and_github_annotations() {
    let dir = scratch("ci-terminal");
    let suite = suite(&dir, false);
    let out = Command::new(env!("CARGO_BIN_EXE_lipbench"))
        .args([
            "run",
            s(&suite),
            "--no-record",
            "--out",
            s(&dir.join("out")),
        ])
        .env("CI", "true")
        .env("GITHUB_ACTIONS", "true")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    let progress: Vec<&str> = stderr.lines().filter(|l| l.starts_with('[')).collect();
    assert_eq!(progress.len(), 4, "one line per run:\n{stderr}");
    assert!(
        !stderr.contains('\u{1b}'),
        "no escape sequences (bars, colour) in CI"
    );
    let failing = progress.iter().find(|l| l.contains("d_fails")).unwrap();
    assert!(
        failing.contains("UNEXPECTED in") && failing.contains(": max_maj:generated failed"),
        "{failing}"
    );
    // The annotation points at the line of the scenario file that sets `max_maj`.
    let file = suite.join("d_fails.toml");
    let line = std::fs::read_to_string(&file)
        .unwrap()
        .lines()
        .position(|l| l.starts_with("max_maj"))
        .unwrap()
        + 1;
    let annotations: Vec<&str> = stdout
        .lines()
        .filter(|l| l.starts_with("::error "))
        .collect();
    assert_eq!(annotations.len(), 2, "{stdout}");
    assert_eq!(
        annotations[0],
        format!(
            "::error file={},line={line},title=lipbench d_fails::max_maj:generated = {}",
            s(&file),
            annotations[0].rsplit(" = ").next().unwrap()
        )
    );
    assert!(
        annotations[0].ends_with("must be ≤ 0"),
        "{}",
        annotations[0]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
