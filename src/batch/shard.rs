//! Shards: a deterministic slice of a batch's plan, for clusters. Case i (in
//! plan order) belongs to shard (i mod N) + 1; `auto` reads a Slurm job array
//! or a Kubernetes Indexed Job.

use crate::model::outcome::ExitStatus;
use serde::{Deserialize, Serialize};

/// A shard that cannot be told (bad `K/N`, or an environment that does not say).
#[derive(Clone, Debug, PartialEq)]
pub struct ShardError(pub String);

impl std::fmt::Display for ShardError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ShardError {}

impl ExitStatus for ShardError {
    fn exit_code(&self) -> u8 {
        2
    }
}

/// `K/N` (1-based K).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = ShardError;
    fn from_str(s: &str) -> Result<Shard, ShardError> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| ShardError(format!("`{s}`: write the shard as K/N, e.g. 2/4")))?;
        let (k, n): (usize, usize) = (
            k.trim()
                .parse()
                .map_err(|_| ShardError(format!("`{s}`: K is not a number")))?,
            n.trim()
                .parse()
                .map_err(|_| ShardError(format!("`{s}`: N is not a number")))?,
        );
        if n == 0 || k == 0 || k > n {
            return Err(ShardError(format!("`{s}`: the shard K/N needs 1 ≤ K ≤ N")));
        }
        Ok(Shard { index: k, count: n })
    }
}

impl Shard {
    /// The shard this process is in a Slurm array or a Kubernetes Indexed Job:
    /// `SLURM_ARRAY_TASK_ID` (less `SLURM_ARRAY_TASK_MIN`, so arrays may start
    /// at 0 or 1) of `SLURM_ARRAY_TASK_COUNT`, or `JOB_COMPLETION_INDEX` (0-based)
    /// of `count` (`--shard-count`).
    pub fn from_env(
        get: impl Fn(&str) -> Option<String>,
        count: Option<usize>,
    ) -> Result<Shard, ShardError> {
        let num = |k: &str| -> Result<Option<usize>, ShardError> {
            match get(k) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse()
                    .map(Some)
                    .map_err(|_| ShardError(format!("{k}={v} is not a number"))),
            }
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let n = num("SLURM_ARRAY_TASK_COUNT")?
                .or(count)
                .ok_or_else(|| ShardError("SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not (or pass --shard-count)".into()))?;
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let k = id.checked_sub(min).ok_or_else(|| {
                ShardError("SLURM_ARRAY_TASK_ID is below SLURM_ARRAY_TASK_MIN".into())
            })?;
            return format!("{}/{n}", k + 1).parse();
        }
        if let Some(i) = num("JOB_COMPLETION_INDEX")? {
            let n = count.ok_or_else(|| {
                ShardError(
                    "JOB_COMPLETION_INDEX is set: pass --shard-count N (the Job's `completions`)"
                        .into(),
                )
            })?;
            return format!("{}/{n}", i + 1).parse();
        }
        Err(ShardError(
            "--shard auto: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set".into(),
        ))
    }

    /// Whether the case at `i` in plan order belongs to this shard.
    pub fn owns(&self, i: usize) -> bool {
        i % self.count == self.index - 1
    }
}
