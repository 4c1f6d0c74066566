//! Batch execution: task suites and parameter sweeps.
//!
//! `Manifest → expand → [Case] → execute (rayon) → [CaseRecord] → BatchReport → reports`.
//!
//! Invariants (tested in `tests/batch.rs`):
//! - **Expansion is deterministic.** The case list depends only on the
//!   manifest, the task files' contents and the master seed: never on threads,
//!   order of completion or the clock ([`expand()`]).
//! - **A case id is a content hash**: BLAKE3 of the task file's text, the task
//!   name, the overrides (path=value, in order) and the entry's seed; 16 hex
//!   digits. The case's run seed is BLAKE3(master seed, id): so results do not
//!   depend on the thread count, and `taskframe run FILE --task T --seed S
//!   --set …` replays a case bit for bit (`run --replay REPORT ID` does that
//!   from a report, after checking the file still hashes to the id).
//! - **Cases are isolated.** A panic is caught and recorded as that case's
//!   `error`; a wall-clock limit (`--case-timeout`) ends the simulation
//!   cooperatively (checked every 64 ticks) as `case_timeout`; the batch goes on.
//! - **Shards are a deterministic slice** ([`Shard`]). Every shard report
//!   carries the whole plan (the ids in order), so [`merge()`] can tell a
//!   missing case from a smaller batch.

mod case;
mod execute;
mod expand;
pub(crate) mod html;
mod junit;
pub mod manifest;
mod merge;
mod report;
mod shard;
mod summary;

pub(crate) use case::overrides_of;
pub use case::{Case, CaseError, Param, case_id, expected_seed, run_seed, shell_word};
pub use execute::{
    CaseResult, PoolError, RunOptions, TraceError, compile_case, execute, meets, run_case,
    trace_svg,
};
pub use expand::{ExpandError, expand, expand_owned};
pub use junit::{JunitError, junit};
pub use manifest::Manifest;
pub use merge::{VERIFY_PER_SHARD, Verify, merge};
pub use report::{BatchReport, CaseRecord, ReportError, SCHEMA};
pub use shard::{Shard, ShardError};
pub use summary::{Group, groups, replay_command, summary, wilson};
