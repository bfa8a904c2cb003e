//! The JUnit XML of a suite's summary, as every CI system renders it (test tabs, failure
//! annotations, trend charts), written with `quick-junit` (nextest's serialiser).
//!
//! - one `testsuite` per run, named after the scenario (`fast`; `fast/A` with `--ablation`),
//!   with the scenario file, method and speech length as properties and the run's wall time;
//! - one `testcase` per check (`max_torque_saturation:jaw`), its value and threshold in
//!   `system-out`; a check past its threshold that the scenario did not expect is a `failure`
//!   with a one-line message; an expected failure (a scenario that must saturate) is a pass
//!   whose `system-out` says so; a check that does not apply is `skipped` with the reason;
//! - one `testcase` per expected failure (`expect max_torque_saturation:jaw`): a `failure`
//!   when the check it names passed;
//! - a run that could not be carried out is one `testcase` `run` with an `error`;
//! - a run that is not judged (the other methods of an `--ablation`) reports its failing
//!   checks as `skipped` ("not judged"), so the ablation never fails a build.

use std::time::Duration;

use quick_junit::{NonSuccessKind, Property, Report, TestCase, TestCaseStatus, TestSuite};

use super::{CheckOutcome, CheckRecord, RunSummary, Status, Summary, one_line};

/// The JUnit XML document of `summary`.
pub fn render(summary: &Summary) -> Result<String, quick_junit::SerializeError> {
    let mut report = Report::new("lipbench");
    let total: f64 = summary.runs.iter().map(|r| r.wall_s).sum();
    report.set_time(seconds(total));
    for run in &summary.runs {
        report.add_test_suite(suite_of(run, summary.suite.ablation));
    }
    report.to_string()
}

fn seconds(s: f64) -> Duration {
    Duration::try_from_secs_f64(s).unwrap_or_default()
}

fn suite_of(run: &RunSummary, ablation: bool) -> TestSuite {
    let name = run.title(ablation);
    let classname = format!("lipbench.{name}");
    let mut suite = TestSuite::new(name.as_str());
    suite.set_time(seconds(run.wall_s));
    suite.add_properties([
        Property::new("file", run.file.as_str()),
        Property::new("method", run.method.as_str()),
        Property::new("judged", run.judged.to_string()),
        Property::new("status", run.status.label()),
        Property::new("syllables", run.syllables.to_string()),
        Property::new("duration_s", format!("{:.3}", run.duration_s)),
    ]);
    if run.status == Status::Error {
        let mut status = TestCaseStatus::non_success(NonSuccessKind::Error);
        status.set_message(one_line(&run.problems.join("; ")));
        status.set_type("error");
        status.set_description(run.problems.join("\n"));
        let mut case = TestCase::new("run", status);
        case.set_classname(classname.as_str());
        suite.add_test_case(case);
        return suite;
    }
    for check in &run.checks {
        let mut case = TestCase::new(check.id.as_str(), check_status(check, run.judged));
        case.set_classname(classname.as_str());
        case.set_system_out(describe(check));
        suite.add_test_case(case);
    }
    for e in &run.expectations {
        let status = if e.met || !run.judged {
            TestCaseStatus::success()
        } else {
            let mut status = TestCaseStatus::non_success(NonSuccessKind::Failure);
            status.set_message(format!(
                "{} was expected to fail (scenario [expect]) but passed",
                e.pattern
            ));
            status.set_type("expectation");
            status
        };
        let mut case = TestCase::new(format!("expect {}", e.pattern), status);
        case.set_classname(classname.as_str());
        case.set_system_out(format!("[expect] outcome = \"fail\" on {}", e.pattern));
        suite.add_test_case(case);
    }
    suite
}

fn check_status(check: &CheckRecord, judged: bool) -> TestCaseStatus {
    match check.outcome {
        CheckOutcome::Pass | CheckOutcome::ExpectedFail => TestCaseStatus::success(),
        CheckOutcome::Fail if judged => {
            let mut status = TestCaseStatus::non_success(NonSuccessKind::Failure);
            status.set_message(failure_message(check));
            status.set_type("threshold");
            status
        }
        CheckOutcome::Fail => {
            let mut status = TestCaseStatus::skipped();
            status.set_message(format!(
                "not judged (an ablation run of another method): {}",
                failure_message(check)
            ));
            status
        }
        CheckOutcome::Skipped => {
            let mut status = TestCaseStatus::skipped();
            status.set_message(check.reason.as_deref().unwrap_or("does not apply"));
            status
        }
    }
}

/// `max_torque_saturation:jaw = 0.0451, must be ≤ 0.02`.
pub fn failure_message(check: &CheckRecord) -> String {
    let value = check
        .value
        .map_or("undefined".to_string(), |v| format!("{v:.4}"));
    match (&check.direction, check.threshold) {
        (Some(d), Some(t)) => format!("{} = {value}, must be {d} {t}", check.id),
        _ => format!("{} = {value}", check.id),
    }
}

fn describe(check: &CheckRecord) -> String {
    let value = check
        .value
        .map_or("undefined".to_string(), |v| format!("{v:.6}"));
    let threshold = match (&check.direction, check.threshold) {
        (Some(d), Some(t)) => format!("{d} {t}"),
        _ => "—".to_string(),
    };
    let outcome = match check.outcome {
        CheckOutcome::Pass => "pass",
        CheckOutcome::Fail => "fail",
        CheckOutcome::ExpectedFail => "fail, as the scenario expects ([expect] outcome = \"fail\")",
        CheckOutcome::Skipped => "skipped",
    };
    format!("value {value}; threshold {threshold}; {outcome}")
}
