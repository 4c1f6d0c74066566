//! `falsify --shard K/N --exchange DIR`: the search across processes (a
//! Slurm array, a Kubernetes Indexed Job, the same shard numbering as
//! `batch --shard`). Every shard runs the same deterministic search; each
//! round of evaluations (the design, a generation, a shrinking step, the
//! probability's samples) is split as a batch splits its cases (point i to
//! shard i mod N + 1), each shard writes its results to the shared folder
//! and reads the others', and all continue from the same merged round. So
//! every shard ends with the report one process would have made.
//!
//! A round's file is `falsify-ID-rROUND-sK-of-N.json`, ID a hash of the
//! search (the task file, the task, the dimensions, the seeds, the law,
//! the budget and settings), written atomically: a reader never sees half
//! of one, and a stale file of another search has another name.

use crate::batch::{Case, CaseResult, PoolError, Shard};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// One shard's side of the exchange.
#[derive(Debug)]
pub struct Exchange {
    pub shard: Shard,
    pub dir: PathBuf,
    /// How long to wait for another shard's round before giving up.
    pub wait: Duration,
    /// The search's identity in the file names.
    pub id: String,
    round: AtomicUsize,
}

impl Exchange {
    pub fn new(shard: Shard, dir: PathBuf, wait: Duration, id: String) -> Exchange {
        Exchange {
            shard,
            dir,
            wait,
            id,
            round: AtomicUsize::new(0),
        }
    }

    fn path(&self, round: usize, k: usize) -> PathBuf {
        self.dir.join(format!(
            "falsify-{}-r{round:05}-s{k}-of-{}.json",
            self.id, self.shard.count
        ))
    }

    fn error(&self, what: String) -> PoolError {
        PoolError {
            jobs: 0,
            error: what,
        }
    }

    /// Run this shard's cases of a round with `run`, publish them, and
    /// gather every shard's: the results in the cases' order.
    pub fn round(
        &self,
        cases: &[Case],
        run: impl Fn(&[Case]) -> Result<Vec<CaseResult>, PoolError>,
    ) -> Result<Vec<CaseResult>, PoolError> {
        let round = self.round.fetch_add(1, Ordering::SeqCst);
        let mine: Vec<usize> = (0..cases.len()).filter(|&i| self.shard.owns(i)).collect();
        let own: Vec<Case> = mine.iter().map(|&i| cases[i].clone()).collect();
        let results = run(&own)?;
        let pairs: Vec<(usize, &CaseResult)> = mine.iter().copied().zip(&results).collect();
        let text = serde_json::to_string(&pairs).unwrap_or_default();
        crate::files::write_atomic(&self.path(round, self.shard.index), text.as_bytes()).map_err(
            |e| {
                self.error(format!(
                    "cannot write the round to {}: {e}",
                    self.dir.display()
                ))
            },
        )?;
        let mut merged: Vec<Option<CaseResult>> = vec![None; cases.len()];
        for (i, r) in mine.iter().zip(results) {
            merged[*i] = Some(r);
        }
        let deadline = Instant::now() + self.wait;
        for k in 1..=self.shard.count {
            if k == self.shard.index {
                continue;
            }
            let p = self.path(round, k);
            let text = loop {
                match std::fs::read_to_string(&p) {
                    Ok(t) => break t,
                    Err(_) if Instant::now() < deadline => {
                        std::thread::sleep(Duration::from_millis(20))
                    }
                    Err(e) => {
                        return Err(self.error(format!(
                            "shard {k} of {} did not publish round {round} within {:.0} s ({}: {e})",
                            self.shard.count,
                            self.wait.as_secs_f64(),
                            p.display()
                        )));
                    }
                }
            };
            let theirs: Vec<(usize, CaseResult)> = serde_json::from_str(&text).map_err(|e| {
                self.error(format!("{}: not a round of this search: {e}", p.display()))
            })?;
            for (i, r) in theirs {
                match merged.get_mut(i) {
                    Some(slot)
                        if Shard {
                            index: k,
                            count: self.shard.count,
                        }
                        .owns(i) =>
                    {
                        *slot = Some(r)
                    }
                    _ => {
                        return Err(
                            self.error(format!("{}: case {i} is not shard {k}'s", p.display()))
                        );
                    }
                }
            }
        }
        merged
            .into_iter()
            .enumerate()
            .map(|(i, r)| {
                r.ok_or_else(|| self.error(format!("round {round}: no shard ran case {i}")))
            })
            .collect()
    }
}
