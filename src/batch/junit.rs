//! JUnit XML (quick-junit): one testsuite per group, one testcase per case
//! (classname the task, so CI systems group by task); a case not as expected
//! is a failure (an error for an `error` outcome) carrying the failed
//! expectations and the replay commands.

use super::report::BatchReport;
use super::summary::{groups, replay_command};
use crate::model::outcome::{ExitStatus, Outcome};
use crate::model::text::fmt_num;

/// The XML could not be written.
#[derive(Debug)]
pub struct JunitError(pub String);

impl std::fmt::Display for JunitError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "JUnit: {}", self.0)
    }
}

impl ExitStatus for JunitError {
    fn exit_code(&self) -> u8 {
        2
    }
}

/// JUnit XML: one testsuite per group, one testcase per case (classname the
/// task, so CI systems group by task); a case not as expected is a failure
/// carrying the failed expectations and the replay commands.
///
/// Each case's testcase and properties are built on `jobs` threads (the
/// batch's): quick-junit strips ANSI escapes from every string it is given,
/// about two thirds of the report's time, and that is per case. The suites
/// are then assembled and written in the cases' order on this thread, so the
/// XML does not depend on `jobs`.
pub fn junit(
    r: &BatchReport,
    report_path: Option<&str>,
    jobs: usize,
) -> Result<String, JunitError> {
    use quick_junit::{Report, TestSuite};
    let built = crate::parallel::map_in_order(&r.cases, jobs, |c| test_case(c, report_path));
    let groups = groups(r);
    let mut suites: Vec<TestSuite> = groups
        .iter()
        .map(|g| TestSuite::new(g.name.clone()))
        .collect();
    for (c, (tc, properties)) in r.cases.iter().zip(built) {
        // the groups are the cases' own: every case finds its suite
        if let Some(suite) = groups
            .iter()
            .position(|g| g.name == c.group)
            .map(|i| &mut suites[i])
        {
            for p in properties {
                suite.add_property(p);
            }
            suite.add_test_case(tc);
        }
    }
    let mut report = Report::new("taskframe batch");
    for suite in suites {
        report.add_test_suite(suite);
    }
    report.to_string().map_err(|e| JunitError(e.to_string()))
}

/// One case's testcase, and the properties it adds to its suite.
fn test_case(
    c: &super::report::CaseRecord,
    report_path: Option<&str>,
) -> (quick_junit::TestCase, Vec<quick_junit::Property>) {
    use quick_junit::{NonSuccessKind, Property, TestCase, TestCaseStatus};
    let status = if c.as_expected {
        TestCaseStatus::success()
    } else {
        let mut st = TestCaseStatus::non_success(if c.result.outcome == Outcome::Error {
            NonSuccessKind::Error
        } else {
            NonSuccessKind::Failure
        });
        st.set_message(c.why());
        st.set_type(c.result.outcome.to_string());
        let mut body = String::new();
        for x in c.result.expectations() {
            body.push_str(&format!(
                "{} {}  measured {}\n",
                if x.passed { "pass" } else { "FAIL" },
                x.text,
                x.measured_text()
            ));
        }
        body.push_str(&format!("ending: {}\n", c.result.ending_text()));
        body.push_str(&format!("replay: {}\n", replay_command(c, report_path)));
        if report_path.is_some() {
            body.push_str(&format!("or: {}\n", c.run_command));
        }
        st.set_description(body);
        st
    };
    let mut tc = TestCase::new(c.name(), status);
    tc.set_classname(format!("taskframe.{}", c.task));
    // the case's parameters and each expectation's measured value, in
    // its unit: as the suite's <properties> (the JUnit schema has none
    // on a testcase), keyed by the case's id, and as the case's output
    let mut out = String::new();
    let mut properties = Vec::new();
    let mut prop = |key: String, value: String| {
        out.push_str(&format!("{key} = {value}\n"));
        properties.push(Property::new(format!("{} {key}", c.id), value));
    };
    for p in &c.params {
        prop(format!("param {}", p.path), p.value.clone());
    }
    prop("seed".into(), c.seed.to_string());
    for x in c.result.expectations() {
        prop(format!("measured `{}`", x.text), x.measured_text());
        if let (Some(l), Some(m), Some(u)) = (x.limit, x.margin, &x.unit) {
            prop(format!("limit `{}`", x.text), format!("{} {u}", fmt_num(l)));
            prop(
                format!("margin `{}`", x.text),
                format!("{} {u}", fmt_num(m)),
            );
        }
    }
    // the run's robustness: its smallest normalised margin, and whose
    if let Some(m) = c.result.verdict.as_ref().and_then(|v| v.critical()) {
        prop(
            "robustness".into(),
            format!("{} ({})", fmt_num(m.normalised), m.describe()),
        );
    }
    tc.set_system_out(out);
    // a merged report's times are data: one out of a Duration's range is the largest
    tc.set_time(
        std::time::Duration::try_from_secs_f64(c.result.wall_time_s.max(0.0))
            .unwrap_or(std::time::Duration::MAX),
    );
    (tc, properties)
}
