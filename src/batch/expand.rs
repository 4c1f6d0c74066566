//! Expansion: a manifest → its cases, in a deterministic order (entries in
//! order; files in path order; a file's tasks in order; sweep points in
//! order). Random sweeps draw their points from a ChaCha8 generator seeded by
//! (master seed, entry index), rounded to six significant digits so that the
//! value the task reads is the text the report shows (more for a point that
//! six would make equal to an earlier one: the points are distinct up to
//! the case limit).

use super::case::{Case, CaseError, Param, case_id_after, id_prefix, overrides_of, run_seed};
use super::manifest::{self, Dist, Manifest, Sweep, Value, number_text};
use crate::model::outcome::ExitStatus;
use rand::SeedableRng;
use rand_distr::Distribution;

/// Why a manifest does not expand.
#[derive(Debug)]
pub enum ExpandError {
    /// More than [`manifest::MAX_CASES`] cases.
    TooMany {
        entry: usize,
        entry_cases: usize,
    },
    /// Two entries make the same case (same task, overrides and seed).
    Duplicate {
        id: String,
        task: String,
        entries: (usize, usize),
    },
    Case(CaseError),
}

impl std::fmt::Display for ExpandError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ExpandError::TooMany { entry, entry_cases } => write!(
                f,
                "the batch expands to more than {} cases (entry {entry} alone makes {entry_cases})",
                manifest::MAX_CASES
            ),
            // one random sweep drawing a point twice in every bit (a range
            // narrower than the f64s in it)
            ExpandError::Duplicate { id, task, entries } if entries.0 == entries.1 => write!(
                f,
                "manifest entry {} makes case {id} (task `{task}` with the same overrides and seed) twice: a random sweep drew the same point again (its range holds fewer numbers than the samples drawn); draw fewer samples or widen a range",
                entries.0
            ),
            ExpandError::Duplicate { id, task, entries } => write!(
                f,
                "manifest entries {} and {} both make case {id} (task `{task}` with the same overrides and seed); give one a different `seed`",
                entries.0, entries.1
            ),
            ExpandError::Case(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for ExpandError {}

impl ExitStatus for ExpandError {
    fn exit_code(&self) -> u8 {
        2
    }
}

/// The points of an entry's sweep, each a list of (path, value), made one
/// at a time: a sweep of a million points is never held whole.
fn points<'a>(
    m: &Manifest,
    e: &'a manifest::Entry,
) -> Box<dyn Iterator<Item = Vec<(String, Value)>> + 'a> {
    match &e.sweep {
        Sweep::None => Box::new(std::iter::once(Vec::new())),
        Sweep::Grid(params) => {
            // the product in order, the last parameter varying fastest
            let total: usize = params.iter().map(|(_, v)| v.len()).product();
            Box::new((0..total).map(move |mut k| {
                let mut digits = vec![0; params.len()];
                for (d, (_, vals)) in digits.iter_mut().zip(params).rev() {
                    *d = k % vals.len();
                    k /= vals.len();
                }
                params
                    .iter()
                    .zip(digits)
                    .map(|((path, vals), d)| (path.clone(), vals[d].clone()))
                    .collect()
            }))
        }
        Sweep::Random { samples, params } => {
            let mut h = blake3::Hasher::new();
            h.update(b"taskframe-sweep/1\0");
            h.update(&m.seed.to_le_bytes());
            h.update(&(e.index as u64).to_le_bytes());
            let mut rng = rand_chacha::ChaCha8Rng::from_seed(*h.finalize().as_bytes());
            // the points drawn so far, by a hash of their values' bits (a
            // false match only costs a point more digits)
            let mut seen = std::collections::HashSet::new();
            Box::new((0..*samples).map(move |_| {
                let raw: Vec<f64> = params
                    .iter()
                    .map(|(_, d, _)| match *d {
                        Dist::Uniform { lo, hi } => {
                            rand_distr::Uniform::new(lo, hi).map_or(lo, |u| u.sample(&mut rng))
                        }
                        Dist::LogUniform { lo, hi } => {
                            let u = rand_distr::Uniform::new(lo.ln(), hi.ln())
                                .map_or(lo.ln(), |u| u.sample(&mut rng));
                            u.exp()
                        }
                        Dist::Normal { mean, sd } => {
                            rand_distr::Normal::new(mean, sd).map_or(mean, |n| n.sample(&mut rng))
                        }
                    })
                    .collect();
                let point = distinct(&raw, &mut seen);
                params
                    .iter()
                    .zip(point)
                    .map(|((path, _, unit), x)| {
                        (
                            path.clone(),
                            Value {
                                text: number_text(x, unit),
                                number: x,
                                unit: unit.clone(),
                            },
                        )
                    })
                    .collect()
            }))
        }
    }
}

/// The significant digits a random point's values are written with: six,
/// readable; more only for a point that six would make equal to one drawn
/// before (a dense sweep of a narrow range), up to 17, the f64 itself.
const DIGITS: [usize; 4] = [6, 9, 12, 17];

/// A drawn point's values, rounded to the fewest [`DIGITS`] that make it a
/// point not `seen` before (each value then exactly what the task reads and
/// the report shows). Only a point equal to an earlier one in every bit
/// stays equal: the batch then refuses the duplicate case.
fn distinct(raw: &[f64], seen: &mut std::collections::HashSet<u64>) -> Vec<f64> {
    use std::hash::{Hash, Hasher};
    let mut point = raw.to_vec();
    for digits in DIGITS {
        point = raw
            .iter()
            .map(|x| format!("{x:.*e}", digits - 1).parse().unwrap_or(*x))
            .collect();
        let mut h = std::collections::hash_map::DefaultHasher::new();
        for x in &point {
            x.to_bits().hash(&mut h);
        }
        if seen.insert(h.finish()) {
            break;
        }
    }
    point
}

/// Expand a manifest into its cases, in a deterministic order. Two cases
/// with the same id (the same task, overrides and seed twice) are an error.
pub fn expand(m: &Manifest) -> Result<Vec<Case>, ExpandError> {
    expand_owned(m, |_| true).map(|(_, cases)| cases)
}

/// Expand a manifest for one shard: the whole plan (every case's id, in
/// order, which each shard's report carries so that shards merge), and the
/// cases at the indices `owns` accepts, in order. Only those cases are made
/// (their parameters, overrides and expectations); every other point costs
/// its id, so a shard of a million-case plan holds the ids, not the cases.
pub fn expand_owned(
    m: &Manifest,
    owns: impl Fn(usize) -> bool,
) -> Result<(Vec<String>, Vec<Case>), ExpandError> {
    let mut plan: Vec<String> = Vec::new();
    let mut cases = Vec::new();
    // ids are 16 hex digits: a u64 key is the id
    let mut seen: std::collections::HashMap<u64, usize> = std::collections::HashMap::new();
    for e in &m.entries {
        let per_point: usize = e.targets.iter().map(|(_, names)| names.len()).sum();
        let planned = e.sweep.point_count();
        if plan.len().saturating_add(planned.saturating_mul(per_point)) > manifest::MAX_CASES {
            return Err(ExpandError::TooMany {
                entry: e.index + 1,
                entry_cases: planned.saturating_mul(per_point),
            });
        }
        for (file, names) in &e.targets {
            // the file's text is hashed once, not once per case
            let prefix = id_prefix(&file.text);
            for name in names {
                for pt in points(m, e) {
                    let ovs: Vec<(String, String)> = e
                        .set
                        .iter()
                        .map(|(p, v)| (p.clone(), v.text.clone()))
                        .chain(pt.iter().map(|(p, v)| (p.clone(), v.text.clone())))
                        .collect();
                    let id = case_id_after(&prefix, name, &ovs, e.seed, e.law);
                    let key = u64::from_str_radix(&id, 16).unwrap_or_default();
                    if let Some(prev) = seen.insert(key, e.index) {
                        return Err(ExpandError::Duplicate {
                            id,
                            task: name.clone(),
                            entries: (prev + 1, e.index + 1),
                        });
                    }
                    let index = plan.len();
                    plan.push(id.clone());
                    if !owns(index) {
                        continue;
                    }
                    let params: Vec<Param> = e
                        .set
                        .iter()
                        .map(|(p, v)| (p, v, false))
                        .chain(pt.iter().map(|(p, v)| (p, v, true)))
                        .map(|(p, v, swept)| Param {
                            path: p.clone(),
                            value: v.text.clone(),
                            number: v.number,
                            unit: v.unit.clone(),
                            swept,
                        })
                        .collect();
                    let group = e.label.clone().unwrap_or_else(|| {
                        let name = match e.law {
                            Some(t) => format!("{name} as {}", t.name()),
                            None => name.clone(),
                        };
                        if matches!(e.sweep, Sweep::None) {
                            name
                        } else {
                            format!("{name} sweep")
                        }
                    });
                    cases.push(Case {
                        overrides: overrides_of(&params).map_err(ExpandError::Case)?,
                        seed: e.run_seed.unwrap_or_else(|| run_seed(m.seed, &id)),
                        pinned_seed: e.run_seed.is_some(),
                        entry_seed: e.seed,
                        id,
                        entry: e.index,
                        group,
                        file: file.clone(),
                        task: name.clone(),
                        params,
                        expected: e.expected.clone(),
                        law: e.law,
                    });
                }
            }
        }
    }
    Ok((plan, cases))
}
