//! One manifest entry checked and resolved: its task files (each must lint),
//! names, fixed overrides, sweep, and expected outcome; every override is
//! applied to every task it names and analysed, as `run --set` would.

use super::error::ManifestError;
use super::raw::{RawDist, RawEntry, RawExpect, RawSweep};
use super::{
    Dist, Entry, MAX_CASES, Sweep, clean, lint_names, number_text, read_task, task_files, value_of,
};
use crate::driver::{self, Override};
use crate::model::outcome::{Expected, FailReason, expectation_matches};
use crate::source::SourceFile;
use crate::yaml::{Located, Pos};
use std::path::Path;
use std::sync::Arc;

pub(super) fn entry(
    index: usize,
    e: RawEntry,
    file: &SourceFile,
    base: &Path,
) -> Result<Entry, Vec<ManifestError>> {
    let mut errors = Vec::new();
    let path = clean(&base.join(&e.task.value));
    let files = if path.is_dir() {
        match task_files(&path) {
            Ok(f) if !f.is_empty() => f,
            Ok(_) => {
                return Err(vec![ManifestError::at(
                    e.task.pos,
                    file,
                    "no *.task files below this directory",
                )]);
            }
            Err(err) => {
                return Err(vec![ManifestError::at(
                    e.task.pos,
                    file,
                    format!("cannot read this directory: {err}"),
                )]);
            }
        }
    } else if path.is_file() {
        vec![path.clone()]
    } else {
        return Err(vec![
            ManifestError::at(
                e.task.pos,
                file,
                format!("no file or directory {}", path.display()),
            )
            .label("not found")
            .help("task paths are relative to the manifest's directory"),
        ]);
    };
    let mut targets = Vec::new();
    for f in &files {
        let sf = match read_task(f) {
            Ok(sf) => sf,
            Err(m) => {
                errors.push(ManifestError::at(e.task.pos, file, m.to_string()));
                continue;
            }
        };
        let names = match lint_names(&sf) {
            Ok(n) => n,
            Err(m) => {
                errors.push(
                    ManifestError::at(e.task.pos, file, "this task does not compile")
                        .label(m.to_string())
                        .help(format!("`taskframe lint {}` shows every error", sf.path)),
                );
                continue;
            }
        };
        let names = match &e.name {
            Some(n) if names.contains(&n.value) => vec![n.value.clone()],
            Some(n) => {
                if files.len() == 1 {
                    errors.push(
                        ManifestError::at(
                            n.pos,
                            file,
                            format!("{} has no task `{}`", sf.path, n.value),
                        )
                        .help(format!("it declares {}", names.join(", "))),
                    );
                }
                continue;
            }
            None => names,
        };
        targets.push((Arc::new(sf), names));
    }
    if targets.is_empty()
        && errors.is_empty()
        && let Some(n) = &e.name
    {
        errors.push(ManifestError::at(
            n.pos,
            file,
            format!("no file below {} has a task `{}`", path.display(), n.value),
        ));
    }
    // fixed overrides
    let mut set = Vec::new();
    let mut checks: Vec<(String, String, Pos)> = Vec::new();
    if let Some(s) = &e.set {
        for (k, v) in &s.0 {
            match value_of(v, file) {
                Ok((val, _, _)) => {
                    checks.push((k.value.clone(), val.text.clone(), k.pos));
                    set.push((k.value.clone(), val));
                }
                Err(err) => errors.push(err),
            }
        }
    }
    let sweep = match e.sweep {
        None => Sweep::None,
        Some(sw) => match sw.value {
            RawSweep::Grid(g) => {
                let mut params = Vec::new();
                for (k, vals) in g.0 {
                    if vals.is_empty() {
                        errors.push(ManifestError::at(
                            k.pos,
                            file,
                            "this grid parameter lists no values",
                        ));
                        continue;
                    }
                    let mut out = Vec::new();
                    let mut dim0 = None;
                    for v in &vals {
                        match value_of(v, file) {
                            Ok((val, _, dim)) => {
                                match dim0 {
                                    None => dim0 = Some(dim),
                                    Some(d0) if d0 != dim => errors.push(
                                        ManifestError::at(
                                            v.pos,
                                            file,
                                            "the grid's values differ in dimension",
                                        )
                                        .label(format!(
                                            "{} where the first value is {}",
                                            dim.si_unit(),
                                            d0.si_unit()
                                        )),
                                    ),
                                    _ => {}
                                }
                                out.push(val);
                            }
                            Err(err) => errors.push(err),
                        }
                    }
                    if let Some(first) = out.first() {
                        checks.push((k.value.clone(), first.text.clone(), k.pos));
                    }
                    params.push((k.value, out));
                }
                let grid = Sweep::Grid(params);
                let size = grid.point_count();
                if size > MAX_CASES {
                    errors.push(
                        ManifestError::at(sw.pos, file, "the grid is too large")
                            .label(format!(
                                "{size} points; a batch runs at most {MAX_CASES} cases"
                            ))
                            .help("use fewer values per parameter, or a random sweep"),
                    );
                }
                grid
            }
            RawSweep::Random(r) => {
                if r.samples.value == 0 {
                    errors.push(ManifestError::at(
                        r.samples.pos,
                        file,
                        "a random sweep needs at least one sample",
                    ));
                }
                if r.samples.value > MAX_CASES {
                    errors.push(
                        ManifestError::at(r.samples.pos, file, "too many samples")
                            .label(format!("a batch runs at most {MAX_CASES} cases"))
                            .help("split the sweep over several manifests, or run it in shards of smaller batches"),
                    );
                }
                let mut params = Vec::new();
                let errors_before = errors.len();
                for (k, d) in r.params.0 {
                    match dist(&d, file) {
                        Ok((dist, unit, rep)) => {
                            checks.push((k.value.clone(), rep, k.pos));
                            params.push((k.value, dist, unit));
                        }
                        Err(err) => errors.push(err),
                    }
                }
                if params.is_empty() && errors.len() == errors_before {
                    errors.push(ManifestError::at(
                        sw.pos,
                        file,
                        "a random sweep needs `params`",
                    ));
                }
                Sweep::Random {
                    samples: r.samples.value,
                    params,
                }
            }
        },
    };
    let expect_pos = e.expect.as_ref().map_or(e.task.pos, |x| x.pos);
    let expected = match e.expect {
        None => Expected::Pass,
        Some(x) => match expected(&x.value) {
            Ok(x) => x,
            Err(m) => {
                errors.push(
                    ManifestError::at(x.pos, file, "not an expected outcome").label(m.0).help(
                        "write `pass`, `fail`, `any`, or `fail: diverged`, `fail: timeout`, `fail: abort`, `fail: expectation \"TEXT\"`",
                    ),
                );
                Expected::Pass
            }
        },
    };
    // every override, applied alone with a representative value, must lint as the file does
    for (path, value, pos) in &checks {
        let ov: Override = match format!("{path}={value}").parse() {
            Ok(o) => o,
            Err(m) => {
                errors.push(ManifestError::at(*pos, file, "not an override").label(m.to_string()));
                continue;
            }
        };
        for (sf, names) in &targets {
            for name in names {
                if let Some(m) = check_override(sf, name, &ov) {
                    errors.push(
                        ManifestError::at(*pos, file, format!("`{path}` cannot be set in task `{name}`"))
                            .label(m)
                            .help("paths and units are those of `taskframe run --set` (README: Overrides)"),
                    );
                }
            }
        }
    }
    if let Expected::Fail(Some(FailReason::Expectation(text))) = &expected {
        for (sf, names) in &targets {
            for name in names {
                let a = driver::analyse(sf);
                if let Some(t) = a.tasks.iter().find(|t| &t.name == name)
                    && !t
                        .expectations
                        .iter()
                        .any(|x| expectation_matches(&x.text, text))
                {
                    errors.push(
                        ManifestError::at(
                            expect_pos,
                            file,
                            format!("task `{name}` has no expectation \"{text}\""),
                        )
                        .help(format!(
                            "its expectations: {}",
                            t.expectations
                                .iter()
                                .map(|x| format!("\"{}\"", x.text))
                                .collect::<Vec<_>>()
                                .join(", ")
                        )),
                    );
                }
            }
        }
    }
    if errors.is_empty() {
        Ok(Entry {
            index,
            targets,
            label: e.label,
            seed: e.seed.unwrap_or(0),
            set,
            sweep,
            expected,
        })
    } else {
        Err(errors)
    }
}

/// Text that is no expected outcome (quoted as written).
struct NotAnOutcome(String);

fn expected(x: &RawExpect) -> Result<Expected, NotAnOutcome> {
    match x {
        RawExpect::Word(w) => match w.trim() {
            "pass" => Ok(Expected::Pass),
            "fail" => Ok(Expected::Fail(None)),
            "any" => Ok(Expected::Any),
            other => Err(NotAnOutcome(format!("`{other}`"))),
        },
        RawExpect::Fail { fail } => {
            let f = fail.trim();
            match f {
                "diverged" => Ok(Expected::Fail(Some(FailReason::Diverged))),
                "timeout" => Ok(Expected::Fail(Some(FailReason::Timeout))),
                "abort" => Ok(Expected::Fail(Some(FailReason::Abort))),
                _ => {
                    let rest = f
                        .strip_prefix("expectation")
                        .map(str::trim)
                        .ok_or_else(|| NotAnOutcome(format!("`fail: {f}`")))?;
                    let text = rest
                        .strip_prefix('"')
                        .and_then(|r| r.strip_suffix('"'))
                        .unwrap_or(rest)
                        .trim();
                    if text.is_empty() {
                        return Err(NotAnOutcome(
                            "`fail: expectation` names no expectation".into(),
                        ));
                    }
                    Ok(Expected::Fail(Some(FailReason::Expectation(
                        text.to_string(),
                    ))))
                }
            }
        }
    }
}

/// A distribution, the unit its samples are written in, and a representative value.
fn dist(d: &Located<RawDist>, file: &SourceFile) -> Result<(Dist, String, String), ManifestError> {
    let (name, args) = match &d.value {
        RawDist::Uniform(a) => ("uniform", a),
        RawDist::Normal(a) => ("normal", a),
        RawDist::LogUniform(a) => ("log_uniform", a),
    };
    let [a, b] = args.as_slice() else {
        return Err(
            ManifestError::at(d.pos, file, format!("`{name}` takes two values")).help(match name {
                "normal" => "write `normal: [MEAN, SD]`, e.g. `normal: [0 mm, 0.3 mm]`",
                _ => "write `uniform: [LOW, HIGH]`, e.g. `uniform: [-1 mm, 1 mm]`",
            }),
        );
    };
    let (va, sa, da) = value_of(a, file)?;
    let (vb, sb, db) = value_of(b, file)?;
    if da != db {
        return Err(
            ManifestError::at(b.pos, file, "the bounds differ in dimension").label(format!(
                "{} where the first is {}",
                db.si_unit(),
                da.si_unit()
            )),
        );
    }
    // both in the first value's unit
    let x = va.number;
    let y = vb.number * sb / sa;
    let unit = va.unit.clone();
    let dist = match name {
        "uniform" | "log_uniform" => {
            if y <= x {
                return Err(ManifestError::at(
                    b.pos,
                    file,
                    "the upper bound is not above the lower one",
                ));
            }
            if name == "log_uniform" {
                if x <= 0.0 {
                    return Err(ManifestError::at(
                        a.pos,
                        file,
                        "`log_uniform` needs positive bounds",
                    ));
                }
                Dist::LogUniform { lo: x, hi: y }
            } else {
                Dist::Uniform { lo: x, hi: y }
            }
        }
        _ => {
            if y < 0.0 {
                return Err(ManifestError::at(
                    b.pos,
                    file,
                    "a standard deviation cannot be negative",
                ));
            }
            Dist::Normal { mean: x, sd: y }
        }
    };
    Ok((dist, unit.clone(), number_text(x, &unit)))
}

/// Apply one override to one task and analyse it: `None` when it lints as the
/// file does, else what is wrong.
fn check_override(sf: &SourceFile, task: &str, ov: &Override) -> Option<String> {
    let edited = match crate::overrides::apply(sf, Some(task), std::slice::from_ref(ov)) {
        Ok(f) => f,
        Err(m) => return Some(m.to_string()),
    };
    let a = driver::analyse(&edited);
    a.diagnostics.iter().find(|d| d.is_structural()).map(|d| {
        let at = edited.slice(d.span).to_string();
        format!("error[{}]: {} (at `{at}`)", d.code.0, d.message)
    })
}
