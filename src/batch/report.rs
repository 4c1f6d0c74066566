//! The batch report (`--json`, schema `taskframe/batch/1`), and what is made
//! from it: the terminal summary, JUnit XML, the merge of shard reports.
//!
//! A report is a pure function of the plan and the case results: merging the
//! shards of a batch gives the report of the single-machine run, field for
//! field (only the measured `wall_time_s` of each case differs between two
//! executions).

use super::{Case, CaseOutcome, CaseResult, Expected, Param, Shard};
use serde::{Deserialize, Serialize};

pub const SCHEMA: &str = "taskframe/batch/1";

/// One case of a report: what ran and what it gave.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseRecord {
    pub id: String,
    pub group: String,
    pub entry: usize,
    pub file: String,
    pub task: String,
    pub params: Vec<Param>,
    /// The run's seed, and the entry's seed that is part of the id.
    pub seed: u64,
    pub entry_seed: u64,
    pub expected: Expected,
    /// Whether the outcome is the expected one.
    pub as_expected: bool,
    /// What the run gave (its fields inline in the JSON).
    #[serde(flatten)]
    pub result: CaseResult,
    /// The command that re-runs this case bit for bit.
    pub run_command: String,
}

impl CaseRecord {
    /// Check that the task file still is what the case ran (its id is a hash
    /// of the content), and give the file to replay.
    pub fn verify(&self, text: &str) -> Result<(), String> {
        let ovs: Vec<(String, String)> = self
            .params
            .iter()
            .map(|p| (p.path.clone(), p.value.clone()))
            .collect();
        let id = super::case_id(text, &self.task, &ovs, self.entry_seed);
        if id == self.id {
            Ok(())
        } else {
            Err(format!(
                "{} changed since the report was written (the case hashes to {id}, not {}): the replay would not be the same run",
                self.file, self.id
            ))
        }
    }

    pub fn new(c: &Case, r: CaseResult) -> CaseRecord {
        CaseRecord {
            id: c.id.clone(),
            group: c.group.clone(),
            entry: c.entry,
            file: c.file.path.clone(),
            task: c.task.clone(),
            params: c.params.clone(),
            seed: c.seed,
            entry_seed: c.entry_seed,
            as_expected: super::meets(&c.expected, &r),
            expected: c.expected.clone(),
            result: r,
            run_command: c.run_command(),
        }
    }

    /// The case's name in JUnit and listings: the task and its swept values.
    pub fn name(&self) -> String {
        let swept: Vec<String> = self
            .params
            .iter()
            .filter(|p| p.swept)
            .map(|p| format!("{}={}", p.path, p.value))
            .collect();
        if swept.is_empty() {
            format!("{} [{}]", self.task, self.id)
        } else {
            format!("{} {{{}}} [{}]", self.task, swept.join(", "), self.id)
        }
    }

    /// Why the case is not as expected (or what failed), in one line.
    pub fn why(&self) -> String {
        let failed: Vec<String> = self
            .result
            .expectations
            .iter()
            .filter(|c| !c.passed)
            .map(|c| match c.measured {
                Some(m) => format!(
                    "`{}` measured {}",
                    c.text,
                    crate::model::text::fmt_num(m)
                ),
                None => format!("`{}` (nothing measured)", c.text),
            })
            .collect();
        let mut s = format!("expected {}, got {}", self.expected, self.result.outcome);
        if self.result.ending != "done" {
            s.push_str(&format!(" ({})", self.result.ending));
        }
        if !failed.is_empty() {
            s.push_str(&format!("; failed {}", failed.join(", ")));
        }
        s
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BatchReport {
    pub schema: String,
    /// The manifest (or directory) the batch was expanded from.
    pub manifest: String,
    pub master_seed: u64,
    /// Every case id of the batch in order (all shards).
    pub plan: Vec<String>,
    /// The slice this report holds (`null`: the whole batch).
    pub shard: Option<Shard>,
    pub cases: Vec<CaseRecord>,
}

impl BatchReport {
    pub fn new(
        manifest: &str,
        master_seed: u64,
        plan: Vec<String>,
        shard: Option<Shard>,
        cases: Vec<CaseRecord>,
    ) -> BatchReport {
        BatchReport {
            schema: SCHEMA.into(),
            manifest: manifest.into(),
            master_seed,
            plan,
            shard,
            cases,
        }
    }

    pub fn all_as_expected(&self) -> bool {
        self.cases.iter().all(|c| c.as_expected)
    }

    pub fn from_json(text: &str, path: &str) -> Result<BatchReport, String> {
        let r: BatchReport = serde_json::from_str(text).map_err(|e| {
            format!(
                "{path}:{}:{}: not a batch report: {e}",
                e.line(),
                e.column()
            )
        })?;
        if r.schema != SCHEMA {
            return Err(format!(
                "{path}: schema `{}`, expected `{SCHEMA}`",
                r.schema
            ));
        }
        Ok(r)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }
}

/// The Wilson score interval of k successes in n at 95 % (z = 1.96).
pub fn wilson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n, z) = (k as f64, n as f64, 1.959_963_984_540_054);
    let p = k / n;
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z / d * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    ((c - h).max(0.0), (c + h).min(1.0))
}

/// Per-group counts, in order of first appearance.
pub struct Group {
    pub name: String,
    pub cases: usize,
    pub pass: usize,
    pub fail: usize,
    pub other: usize,
    pub as_expected: usize,
}

impl Group {
    /// The pass rate and its 95 % Wilson interval, in percent.
    pub fn pass_rate(&self) -> (f64, f64, f64) {
        let (lo, hi) = wilson(self.pass, self.cases);
        (
            100.0 * self.pass as f64 / self.cases.max(1) as f64,
            100.0 * lo,
            100.0 * hi,
        )
    }
}

pub fn groups(r: &BatchReport) -> Vec<Group> {
    let mut out: Vec<Group> = Vec::new();
    for c in &r.cases {
        let i = match out.iter().position(|g| g.name == c.group) {
            Some(i) => i,
            None => {
                out.push(Group {
                    name: c.group.clone(),
                    cases: 0,
                    pass: 0,
                    fail: 0,
                    other: 0,
                    as_expected: 0,
                });
                out.len() - 1
            }
        };
        let g = &mut out[i];
        g.cases += 1;
        match c.result.outcome {
            CaseOutcome::Pass => g.pass += 1,
            CaseOutcome::Fail | CaseOutcome::Diverged => g.fail += 1,
            _ => g.other += 1,
        }
        g.as_expected += usize::from(c.as_expected);
    }
    out
}

/// The terminal summary. `timing` is the batch's (wall time [s], jobs) when
/// it ran here (a merge has none); `report_path` (the `--json` file) goes
/// into the replay commands.
pub fn summary(r: &BatchReport, timing: Option<(f64, usize)>, report_path: Option<&str>) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let n = r.cases.len();
    let ok = r.cases.iter().filter(|c| c.as_expected).count();
    let shard = r
        .shard
        .map(|sh| {
            format!(
                " (shard {}/{} of {} cases)",
                sh.index,
                sh.count,
                r.plan.len()
            )
        })
        .unwrap_or_default();
    let timing = timing
        .map(|(wall, jobs)| {
            format!(
                " ({wall:.2} s wall on {jobs} job{})",
                if jobs == 1 { "" } else { "s" }
            )
        })
        .unwrap_or_default();
    let _ = writeln!(
        s,
        "batch {}: {n} cases{shard}, {ok} as expected, {} not{timing}",
        r.manifest,
        n - ok
    );
    let gs = groups(r);
    let width = gs.iter().map(|g| g.name.len()).max().unwrap_or(5).max(5);
    let _ = writeln!(
        s,
        "  {:<width$}  {:>5}  {:>5}  {:>5}  {:>5}  {:>9}  {:<15}  as expected",
        "group", "cases", "pass", "fail", "error", "pass rate", "95% CI"
    );
    for g in &gs {
        let (rate, lo, hi) = g.pass_rate();
        let _ = writeln!(
            s,
            "  {:<width$}  {:>5}  {:>5}  {:>5}  {:>5}  {rate:>8.1}%  [{lo:>5.1}, {hi:>5.1}]%  {}/{}",
            g.name, g.cases, g.pass, g.fail, g.other, g.as_expected, g.cases
        );
    }
    let mut slow: Vec<&CaseRecord> = r.cases.iter().collect();
    slow.sort_by(|a, b| b.result.wall_time_s.total_cmp(&a.result.wall_time_s));
    let _ = writeln!(s, "slowest:");
    for c in slow.iter().take(3) {
        let _ = writeln!(
            s,
            "  {:>8.4} s wall  {:>7.3} s simulated  {}",
            c.result.wall_time_s,
            c.result.sim_time_s,
            c.name()
        );
    }
    let bad: Vec<&CaseRecord> = r.cases.iter().filter(|c| !c.as_expected).collect();
    if !bad.is_empty() {
        let _ = writeln!(s, "not as expected ({}):", bad.len());
        for c in bad.iter().take(20) {
            let _ = writeln!(s, "  {}", c.name());
            let _ = writeln!(s, "    {}", c.why());
            let _ = writeln!(s, "    replay: {}", replay_command(c, report_path));
        }
        if bad.len() > 20 {
            let _ = writeln!(s, "  … and {} more (see the JSON report)", bad.len() - 20);
        }
    }
    s
}

/// How to re-run a case: from the report when there is one, else the run command.
pub fn replay_command(c: &CaseRecord, report_path: Option<&str>) -> String {
    match report_path {
        Some(p) => format!("taskframe run --replay {} {}", super::shell_word(p), c.id),
        None => c.run_command.clone(),
    }
}

/// JUnit XML: one testsuite per group, one testcase per case (classname the
/// task, so CI systems group by task); a case not as expected is a failure
/// carrying the failed expectations and the replay commands.
pub fn junit(r: &BatchReport, report_path: Option<&str>) -> Result<String, String> {
    use quick_junit::{NonSuccessKind, Report, TestCase, TestCaseStatus, TestSuite};
    let mut report = Report::new("taskframe batch");
    for g in groups(r) {
        let mut suite = TestSuite::new(g.name.clone());
        for c in r.cases.iter().filter(|c| c.group == g.name) {
            let status = if c.as_expected {
                TestCaseStatus::success()
            } else {
                let mut st =
                    TestCaseStatus::non_success(if c.result.outcome == CaseOutcome::Error {
                        NonSuccessKind::Error
                    } else {
                        NonSuccessKind::Failure
                    });
                st.set_message(c.why());
                st.set_type(c.result.outcome.to_string());
                let mut body = String::new();
                for x in &c.result.expectations {
                    body.push_str(&format!(
                        "{} {}  measured {}\n",
                        if x.passed { "pass" } else { "FAIL" },
                        x.text,
                        x.measured
                            .map_or("—".into(), crate::model::text::fmt_num)
                    ));
                }
                body.push_str(&format!("ending: {}\n", c.result.ending));
                body.push_str(&format!("replay: {}\n", replay_command(c, report_path)));
                if report_path.is_some() {
                    body.push_str(&format!("or: {}\n", c.run_command));
                }
                st.set_description(body);
                st
            };
            let mut tc = TestCase::new(c.name(), status);
            tc.set_classname(format!("taskframe.{}", c.task));
            tc.set_time(std::time::Duration::from_secs_f64(
                c.result.wall_time_s.max(0.0),
            ));
            suite.add_test_case(tc);
        }
        report.add_test_suite(suite);
    }
    report.to_string().map_err(|e| format!("JUnit: {e}"))
}

/// Merge shard reports into the single-machine report: the same batch (plan,
/// manifest, seed), each case once (a case in two shards must be identical but
/// for its wall time), none missing.
pub fn merge(shards: &[(String, BatchReport)]) -> Result<BatchReport, String> {
    let (first_path, first) = shards
        .first()
        .ok_or("merge needs at least one shard report")?;
    for (p, s) in &shards[1..] {
        if s.plan != first.plan
            || s.master_seed != first.master_seed
            || s.manifest != first.manifest
        {
            return Err(format!(
                "{p} comes from a different batch than {first_path} (manifest, seed or case list differ)"
            ));
        }
    }
    let plan: std::collections::HashSet<&str> = first.plan.iter().map(String::as_str).collect();
    let mut by_id: std::collections::HashMap<&str, (&str, &CaseRecord)> = Default::default();
    for (p, s) in shards {
        for c in &s.cases {
            if !plan.contains(c.id.as_str()) {
                return Err(format!("{p}: case {} is not in the batch's plan", c.id));
            }
            if let Some((q, prev)) = by_id.get(c.id.as_str()) {
                let mut same = c.clone();
                same.result.wall_time_s = prev.result.wall_time_s;
                if same != **prev {
                    return Err(format!(
                        "case {} differs between {q} and {p}: the shards did not run the same thing",
                        c.id
                    ));
                }
                continue;
            }
            by_id.insert(c.id.as_str(), (p.as_str(), c));
        }
    }
    let missing: Vec<&String> = first
        .plan
        .iter()
        .filter(|id| !by_id.contains_key(id.as_str()))
        .collect();
    if !missing.is_empty() {
        let shown: Vec<&str> = missing.iter().take(5).map(|s| s.as_str()).collect();
        let count_hint = first
            .shard
            .map(|s| {
                format!(
                    " (the batch has {} shards; {} given)",
                    s.count,
                    shards.len()
                )
            })
            .unwrap_or_default();
        return Err(format!(
            "{} of {} cases are in no shard report{count_hint}: {}{}",
            missing.len(),
            first.plan.len(),
            shown.join(", "),
            if missing.len() > 5 { ", …" } else { "" }
        ));
    }
    let cases = first
        .plan
        .iter()
        .filter_map(|id| by_id.get(id.as_str()).map(|(_, c)| (*c).clone()))
        .collect();
    Ok(BatchReport::new(
        &first.manifest,
        first.master_seed,
        first.plan.clone(),
        None,
        cases,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_the_closed_form() {
        // 8 of 10: the textbook interval [0.490, 0.943]
        let (lo, hi) = wilson(8, 10);
        assert!(
            (lo - 0.4902).abs() < 1e-3 && (hi - 0.9433).abs() < 1e-3,
            "{lo} {hi}"
        );
        // all pass: the upper bound is 1, the lower n/(n + z²)
        let (lo, hi) = wilson(20, 20);
        assert!((hi - 1.0).abs() < 1e-12);
        assert!((lo - 20.0 / (20.0 + 1.959_963_984_540_054f64.powi(2))).abs() < 1e-9);
        assert_eq!(wilson(0, 0), (0.0, 1.0));
    }
}
