//! The terminal summary of a batch: per group, cases, pass, fail, error, the
//! pass rate with its 95 % Wilson interval; the slowest cases; every case not
//! as expected with what failed and how to replay it.

use super::case::shell_word;
use super::report::{BatchReport, CaseRecord};
use crate::model::outcome::Outcome;
use crate::model::text::pad;
use unicode_width::UnicodeWidthStr;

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
            Outcome::Pass => g.pass += 1,
            Outcome::Fail | Outcome::Diverged => g.fail += 1,
            _ => g.other += 1,
        }
        g.as_expected += usize::from(c.as_expected);
    }
    out
}

/// The terminal summary. `timing` is the batch's (wall time \[s\], jobs) when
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
    let names: Vec<String> = gs.iter().map(|g| shown(&g.name)).collect();
    // the names padded by the columns a terminal gives them (a CJK
    // character takes two), not by their characters
    let width = names
        .iter()
        .map(|n| UnicodeWidthStr::width(n.as_str()))
        .max()
        .unwrap_or(5)
        .max(5);
    let _ = writeln!(
        s,
        "  {}  {:>5}  {:>5}  {:>5}  {:>5}  {:>9}  {:<15}  as expected",
        pad("group", width),
        "cases",
        "pass",
        "fail",
        "error",
        "pass rate",
        "95% CI"
    );
    for (g, name) in gs.iter().zip(&names) {
        let (rate, lo, hi) = g.pass_rate();
        let _ = writeln!(
            s,
            "  {}  {:>5}  {:>5}  {:>5}  {:>5}  {rate:>8.1}%  [{lo:>5.1}, {hi:>5.1}]%  {}/{}",
            pad(name, width),
            g.cases,
            g.pass,
            g.fail,
            g.other,
            g.as_expected,
            g.cases
        );
    }
    // the least robust case that ran: how close the batch came to failing
    let least = r
        .cases
        .iter()
        .filter_map(|c| {
            c.result
                .verdict
                .as_ref()
                .and_then(|v| v.critical())
                .map(|m| (c, m))
        })
        .fold(
            None,
            |w: Option<(&CaseRecord, &crate::model::margin::Margin)>, x| match w {
                Some(w) if w.1.normalised <= x.1.normalised => Some(w),
                _ => Some(x),
            },
        );
    if let Some((c, m)) = least {
        let _ = writeln!(
            s,
            "least robust: {} margin {} ({})",
            shown(&c.name()),
            crate::model::text::fmt_num(m.normalised),
            shown(&m.describe())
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
            c.result.sim_time_s(),
            shown(&c.name())
        );
    }
    let bad: Vec<&CaseRecord> = r.cases.iter().filter(|c| !c.as_expected).collect();
    if !bad.is_empty() {
        let _ = writeln!(s, "not as expected ({}):", bad.len());
        for c in bad.iter().take(20) {
            let _ = writeln!(s, "  {}", c.name());
            let _ = writeln!(s, "    {}", c.why());
            if let Some(m) = c.result.verdict.as_ref().and_then(|v| v.critical()) {
                let _ = writeln!(
                    s,
                    "    smallest margin {} ({})",
                    crate::model::text::fmt_num(m.normalised),
                    shown(&m.describe())
                );
            }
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
        Some(p) => format!("taskframe run --replay {} {}", shell_word(p), c.id),
        None => c.run_command.clone(),
    }
}

/// A label or name as the terminal shows it: control characters (a label's
/// escape sequences) written as escapes, not sent to the terminal, and at
/// most 60 characters (a 64 KiB group name overflowed the table's width).
pub(crate) fn shown(name: &str) -> String {
    const MAX: usize = 60;
    let cut: String = name.chars().take(MAX).collect();
    // one line per case: newlines are escaped too
    let mut out = crate::model::text::escape_controls_but(&cut, &[]).into_owned();
    if name.chars().nth(MAX).is_some() {
        out.push('…');
    }
    out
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
