//! Merging shard reports into the single-machine report: the same batch
//! (plan, manifest, seed), each case once (a case in two shards must be
//! identical but for its wall time), none missing, and nothing taken on
//! trust that can be checked: the shards' headers against each other and
//! the plan, each case's seed against the one the batch derives for it, its
//! `as_expected` against its outcome, and a sample of the cases re-run from
//! their task files ([`Verify`]), their outcomes and measured values
//! compared bit for bit (a simulation is deterministic for its seed).

use super::report::{BatchReport, CaseRecord, ReportError};

/// How many cases of each shard `merge` re-runs (chosen at random, so a
/// forger cannot tell which), and where their task files are.
pub struct Verify<'a> {
    /// Cases re-run per shard (0: none; the other checks still hold).
    pub per_shard: usize,
    /// The task file a shard's case ran, from where `merge` runs.
    pub locate: &'a dyn Fn(usize, &CaseRecord) -> std::path::PathBuf,
}

/// The default sample: 32 cases a shard. One forged case among n is drawn
/// with probability 32/n (every case of a shard of up to 32); a shard with
/// k forged cases escapes with probability about (1 − k/n)^32. Re-running
/// costs 32 runs a shard, whatever the batch's size.
pub const VERIFY_PER_SHARD: usize = 32;

/// Re-run a case as its batch ran it and compare it with its record.
fn rerun(
    shard: &str,
    report: &BatchReport,
    c: &CaseRecord,
    file: &std::path::Path,
) -> Result<(), ReportError> {
    let case = super::Case::from_record(c, file).map_err(|e| {
        ReportError::Merge(format!(
            "{shard}: case {} cannot be re-run to verify it: {e} (`--verify 0` merges without re-running)",
            c.id
        ))
    })?;
    let opts = super::RunOptions {
        max_time: report.max_time_s,
        ..Default::default()
    };
    let mut got = super::run_case(&case, &opts);
    got.wall_time_s = c.result.wall_time_s;
    if got != c.result {
        return Err(ReportError::Merge(format!(
            "{shard}: case {} records {} but re-runs to {}: the report was edited or the task changed since",
            c.id,
            c.result.ending_text(),
            got.ending_text()
        )));
    }
    Ok(())
}

/// The shards' headers: one whole report, or shards of one count; each
/// shard holds every case of the plan it owns and no other, each once.
fn check_shards(shards: &[(String, BatchReport)]) -> Result<(), ReportError> {
    let bad = |m: String| Err(ReportError::Merge(m));
    let first = &shards[0].1;
    let index: std::collections::HashMap<&str, usize> = first
        .plan
        .iter()
        .enumerate()
        .map(|(i, id)| (id.as_str(), i))
        .collect();
    if index.len() != first.plan.len() {
        return bad(format!("{}: its plan lists a case twice", shards[0].0));
    }
    for (p, s) in shards {
        match (s.shard, first.shard) {
            (Some(sh), Some(f)) => {
                // a shard given twice merges as once (its cases must agree)
                if sh.count != f.count || sh.index == 0 || sh.index > sh.count {
                    return bad(format!(
                        "{p} says it is shard {}/{}, which does not fit a batch of {} shards",
                        sh.index, sh.count, f.count
                    ));
                }
            }
            (None, None) if shards.len() == 1 => {}
            _ => {
                return bad(format!(
                    "{p}: a whole batch's report and shard reports do not merge (or two whole reports)"
                ));
            }
        }
        let mut ids = std::collections::HashSet::new();
        for c in &s.cases {
            if !ids.insert(c.id.as_str()) {
                return bad(format!("{p} lists case {} twice", c.id));
            }
            if let (Some(sh), Some(&i)) = (s.shard, index.get(c.id.as_str()))
                && !sh.owns(i)
            {
                return bad(format!(
                    "{p}: case {} is case {} of the plan, which shard {}/{} does not run",
                    c.id,
                    i + 1,
                    sh.index,
                    sh.count
                ));
            }
        }
        let owned = first
            .plan
            .iter()
            .enumerate()
            .filter(|(i, _)| s.shard.is_none_or(|sh| sh.owns(*i)))
            .count();
        if ids.len() != owned {
            return bad(format!(
                "{p} holds {} cases, but its shard of the plan has {owned}",
                ids.len()
            ));
        }
    }
    Ok(())
}

/// Merge shard reports into the single-machine report: the same batch (plan,
/// manifest, seed), each case once (a case in two shards must be identical but
/// for its wall time), none missing, its headers, seeds and outcomes checked
/// and a sample of each shard re-run ([`Verify`]).
pub fn merge(
    shards: &[(String, BatchReport)],
    verify: &Verify<'_>,
) -> Result<BatchReport, ReportError> {
    let (first_path, first) = shards
        .first()
        .ok_or_else(|| ReportError::Merge("merge needs at least one shard report".into()))?;
    for (p, s) in &shards[1..] {
        if s.plan != first.plan
            || s.master_seed != first.master_seed
            || s.manifest != first.manifest
            || s.max_time_s != first.max_time_s
        {
            return Err(ReportError::Merge(format!(
                "{p} comes from a different batch than {first_path} (manifest, seed, case list or --max-time differ)"
            )));
        }
    }
    check_shards(shards)?;
    let plan: std::collections::HashSet<&str> = first.plan.iter().map(String::as_str).collect();
    let mut by_id: std::collections::HashMap<&str, (&str, &CaseRecord)> = Default::default();
    for (p, s) in shards {
        for c in &s.cases {
            if !plan.contains(c.id.as_str()) {
                return Err(ReportError::Merge(format!(
                    "{p}: case {} is not in the batch's plan",
                    c.id
                )));
            }
            // the seed is derived, not trusted: an edited one is another run
            let derived = super::case::expected_seed(first.master_seed, &c.id, c.run_seed);
            if c.seed != derived {
                return Err(ReportError::Merge(format!(
                    "{p}: case {} records seed {}, but the batch gives it {derived}: the report was edited",
                    c.id, c.seed
                )));
            }
            // `as_expected` is derived, not trusted: a failed case edited to
            // look passed must not merge to exit 0
            if c.as_expected != super::execute::meets(&c.expected, &c.result) {
                return Err(ReportError::Merge(format!(
                    "{p}: case {} says as_expected = {} but its outcome says otherwise: the report was edited",
                    c.id, c.as_expected
                )));
            }
            if let Some((q, prev)) = by_id.get(c.id.as_str()) {
                let mut same = c.clone();
                same.result.wall_time_s = prev.result.wall_time_s;
                if same != **prev {
                    return Err(ReportError::Merge(format!(
                        "case {} differs between {q} and {p}: the shards did not run the same thing",
                        c.id
                    )));
                }
                continue;
            }
            by_id.insert(c.id.as_str(), (p.as_str(), c));
        }
    }
    // a sample of each shard run again; a case stopped by its wall clock
    // is not reproducible and is not drawn
    if verify.per_shard > 0 {
        use rand::seq::IndexedRandom;
        let mut rng = rand::rng();
        for (k, (p, s)) in shards.iter().enumerate() {
            let runnable: Vec<&CaseRecord> = s
                .cases
                .iter()
                .filter(|c| c.result.outcome != crate::model::outcome::Outcome::CaseTimeout)
                .collect();
            for c in runnable.choose_multiple(&mut rng, verify.per_shard) {
                rerun(p, s, c, &(verify.locate)(k, c))?;
            }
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
        return Err(ReportError::Merge(format!(
            "{} of {} cases are in no shard report{count_hint}: {}{}",
            missing.len(),
            first.plan.len(),
            shown.join(", "),
            if missing.len() > 5 { ", …" } else { "" }
        )));
    }
    let cases = first
        .plan
        .iter()
        .filter_map(|id| by_id.get(id.as_str()).map(|(_, c)| (*c).clone()))
        .collect();
    let mut merged = BatchReport::new(
        &first.manifest,
        first.master_seed,
        first.plan.clone(),
        None,
        cases,
    );
    merged.max_time_s = first.max_time_s;
    merged.root = first.root.clone();
    Ok(merged)
}
