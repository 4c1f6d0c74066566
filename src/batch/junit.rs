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
pub fn junit(r: &BatchReport, report_path: Option<&str>) -> Result<String, JunitError> {
    use quick_junit::{NonSuccessKind, Report, TestCase, TestCaseStatus, TestSuite};
    let mut report = Report::new("taskframe batch");
    for g in groups(r) {
        let mut suite = TestSuite::new(g.name.clone());
        for c in r.cases.iter().filter(|c| c.group == g.name) {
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
                        x.measured.map_or("—".into(), fmt_num)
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
            // a merged report's times are data: one out of a Duration's range is the largest
            tc.set_time(
                std::time::Duration::try_from_secs_f64(c.result.wall_time_s.max(0.0))
                    .unwrap_or(std::time::Duration::MAX),
            );
            suite.add_test_case(tc);
        }
        report.add_test_suite(suite);
    }
    report.to_string().map_err(|e| JunitError(e.to_string()))
}
