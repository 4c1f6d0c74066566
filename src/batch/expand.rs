//! Expansion: a manifest → its cases, in a deterministic order (entries in
//! order; files in path order; a file's tasks in order; sweep points in
//! order). Random sweeps draw their points from a ChaCha8 generator seeded by
//! (master seed, entry index), rounded to six significant digits so that the
//! value the task reads is the text the report shows.

use super::case::{Case, CaseError, Param, case_id, overrides_of, run_seed};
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

/// The points of an entry's sweep: each a list of (path, value).
fn points(m: &Manifest, e: &manifest::Entry) -> Vec<Vec<(String, Value)>> {
    match &e.sweep {
        Sweep::None => vec![Vec::new()],
        Sweep::Grid(params) => {
            let mut out: Vec<Vec<(String, Value)>> = vec![Vec::new()];
            for (path, vals) in params {
                out = out
                    .into_iter()
                    .flat_map(|p| {
                        vals.iter().map(move |v| {
                            let mut q = p.clone();
                            q.push((path.clone(), v.clone()));
                            q
                        })
                    })
                    .collect();
            }
            out
        }
        Sweep::Random { samples, params } => {
            let mut h = blake3::Hasher::new();
            h.update(b"taskframe-sweep/1\0");
            h.update(&m.seed.to_le_bytes());
            h.update(&(e.index as u64).to_le_bytes());
            let mut rng = rand_chacha::ChaCha8Rng::from_seed(*h.finalize().as_bytes());
            (0..*samples)
                .map(|_| {
                    params
                        .iter()
                        .map(|(path, d, unit)| {
                            let x = match *d {
                                Dist::Uniform { lo, hi } => rand_distr::Uniform::new(lo, hi)
                                    .map_or(lo, |u| u.sample(&mut rng)),
                                Dist::LogUniform { lo, hi } => {
                                    let u = rand_distr::Uniform::new(lo.ln(), hi.ln())
                                        .map_or(lo.ln(), |u| u.sample(&mut rng));
                                    u.exp()
                                }
                                Dist::Normal { mean, sd } => rand_distr::Normal::new(mean, sd)
                                    .map_or(mean, |n| n.sample(&mut rng)),
                            };
                            // six significant digits: readable, and exactly what the task reads
                            let x: f64 = format!("{x:.6e}").parse().unwrap_or(x);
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
                })
                .collect()
        }
    }
}

/// Expand a manifest into its cases, in a deterministic order. Two cases
/// with the same id (the same task, overrides and seed twice) are an error.
pub fn expand(m: &Manifest) -> Result<Vec<Case>, ExpandError> {
    let mut cases = Vec::new();
    let mut seen = std::collections::HashMap::new();
    for e in &m.entries {
        let per_point: usize = e.targets.iter().map(|(_, names)| names.len()).sum();
        let planned = e.sweep.point_count();
        if cases
            .len()
            .saturating_add(planned.saturating_mul(per_point))
            > manifest::MAX_CASES
        {
            return Err(ExpandError::TooMany {
                entry: e.index + 1,
                entry_cases: planned.saturating_mul(per_point),
            });
        }
        let pts = points(m, e);
        for (file, names) in &e.targets {
            for name in names {
                for pt in &pts {
                    let mut params: Vec<Param> = e
                        .set
                        .iter()
                        .map(|(p, v)| Param {
                            path: p.clone(),
                            value: v.text.clone(),
                            number: v.number,
                            unit: v.unit.clone(),
                            swept: false,
                        })
                        .collect();
                    for (p, v) in pt {
                        params.push(Param {
                            path: p.clone(),
                            value: v.text.clone(),
                            number: v.number,
                            unit: v.unit.clone(),
                            swept: true,
                        });
                    }
                    let ovs: Vec<(String, String)> = params
                        .iter()
                        .map(|p| (p.path.clone(), p.value.clone()))
                        .collect();
                    let id = case_id(&file.text, name, &ovs, e.seed);
                    if let Some(prev) = seen.insert(id.clone(), e.index) {
                        return Err(ExpandError::Duplicate {
                            id,
                            task: name.clone(),
                            entries: (prev + 1, e.index + 1),
                        });
                    }
                    let group = e.label.clone().unwrap_or_else(|| {
                        if matches!(e.sweep, Sweep::None) {
                            name.clone()
                        } else {
                            format!("{name} sweep")
                        }
                    });
                    cases.push(Case {
                        overrides: overrides_of(&params).map_err(ExpandError::Case)?,
                        seed: run_seed(m.seed, &id),
                        entry_seed: e.seed,
                        id,
                        entry: e.index,
                        group,
                        file: file.clone(),
                        task: name.clone(),
                        params,
                        expected: e.expected.clone(),
                    });
                }
            }
        }
    }
    Ok(cases)
}
