//! One manifest entry checked and resolved: its task files (each must lint),
//! names, fixed overrides, sweep, and expected outcome; every override is
//! applied to every task it names and analysed, as `run --set` would.

use super::error::ManifestError;
use super::raw::{Ordered, RawDist, RawEntry, RawExpect, RawRandom, RawSweep, Scalar};
use super::{
    Dist, Entry, MAX_CASES, Sweep, clean, lint_names, number_text, read_task, task_files, value_of,
};
use crate::driver::{self, Override};
use crate::model::outcome::{Expected, FailReason, expectation_matches};
use crate::source::SourceFile;
use crate::yaml::{Located, Pos};
use std::path::Path;
use std::sync::Arc;

/// (file, task names to run).
type Target = (Arc<SourceFile>, Vec<String>);

/// An entry being checked: every error found, and every override path with
/// a representative value, to be applied to every target afterwards.
struct Check<'a> {
    file: &'a SourceFile,
    errors: Vec<ManifestError>,
    overrides: Vec<(String, String, Pos)>,
}

pub(super) fn entry(
    index: usize,
    e: RawEntry,
    file: &SourceFile,
    base: &Path,
) -> Result<Entry, Vec<ManifestError>> {
    let mut c = Check {
        file,
        errors: Vec::new(),
        overrides: Vec::new(),
    };
    let targets = c.targets(&e, base)?;
    let mut set = Vec::new();
    if let Some(s) = &e.set {
        for (k, v) in &s.0 {
            match value_of(v, file) {
                Ok((val, _, _)) => {
                    c.overrides.push((k.value.clone(), val.text.clone(), k.pos));
                    set.push((k.value.clone(), val));
                }
                Err(err) => c.errors.push(err),
            }
        }
    }
    let sweep = match e.sweep {
        None => Sweep::None,
        Some(sw) => match sw.value {
            RawSweep::Grid(g) => c.grid(g, sw.pos),
            RawSweep::Random(r) => c.random(r, sw.pos),
        },
    };
    let expect_pos = e.expect.as_ref().map_or(e.task.pos, |x| x.pos);
    let expected = match e.expect {
        None => Expected::Pass,
        Some(x) => c.expected(&x),
    };
    let law = e.law.as_ref().and_then(|l| {
        let t = crate::export::Target::from_name(&l.value)
            .filter(|t| crate::export::Target::SIMULATED.contains(t));
        if t.is_none() {
            let names = crate::export::Target::SIMULATED.map(|t| t.name());
            let help = match crate::model::text::suggest(&l.value, names) {
                Some(s) if s != l.value => format!("did you mean `{s}`?"),
                _ => format!(
                    "one of {} (rapid's damping is not in its export, docs/targets.md)",
                    names.join(", ")
                ),
            };
            c.errors.push(
                c.at(
                    l.pos,
                    format!("`as: {}` is not a simulated export target", l.value),
                )
                .help(help),
            );
        }
        t
    });
    c.apply_overrides(&targets);
    if let Expected::Fail(Some(FailReason::Expectation(text))) = &expected {
        c.expectation_exists(&targets, text, expect_pos);
    }
    if !c.errors.is_empty() {
        return Err(c.errors);
    }
    Ok(Entry {
        index,
        targets,
        label: e.label,
        seed: e.seed.unwrap_or(0),
        run_seed: e.run_seed,
        set,
        sweep,
        expected,
        law,
    })
}

impl Check<'_> {
    fn at(&self, pos: Pos, message: impl Into<String>) -> ManifestError {
        ManifestError::at(pos, self.file, message)
    }

    /// The task files an entry's `task:` names (a file, or every `*.task`
    /// below a directory) and the tasks of each to run. A path that names
    /// nothing is fatal for the entry.
    fn targets(&mut self, e: &RawEntry, base: &Path) -> Result<Vec<Target>, Vec<ManifestError>> {
        let path = clean(&base.join(&e.task.value));
        let files = if path.is_dir() {
            match task_files(&path) {
                Ok(f) if !f.is_empty() => f,
                Ok(_) => {
                    return Err(vec![
                        self.at(e.task.pos, "no *.task files below this directory"),
                    ]);
                }
                Err(err) => {
                    let m = format!("cannot read this directory: {err}");
                    return Err(vec![self.at(e.task.pos, m)]);
                }
            }
        } else if path.is_file() {
            vec![path.clone()]
        } else {
            let m = format!("no file or directory {}", path.display());
            return Err(vec![
                self.at(e.task.pos, m)
                    .label("not found")
                    .help("task paths are relative to the manifest's directory"),
            ]);
        };
        let mut targets = Vec::new();
        for f in &files {
            if let Some(t) = self.target(e, f, files.len() == 1) {
                targets.push(t);
            }
        }
        if targets.is_empty()
            && self.errors.is_empty()
            && let Some(n) = &e.name
        {
            let m = format!("no file below {} has a task `{}`", path.display(), n.value);
            self.errors.push(self.at(n.pos, m));
        }
        Ok(targets)
    }

    /// One task file: it must read and lint; `name:` picks one of its tasks
    /// (a file of a directory without that task is skipped).
    fn target(&mut self, e: &RawEntry, f: &Path, only_file: bool) -> Option<Target> {
        // a manifest may name any path; only a task file's text is ever
        // quoted back (an error about `/etc/passwd` must not print its
        // first word)
        if f.extension().is_none_or(|x| x != "task") {
            let m = format!("{} is not a task file", f.display());
            let err = self
                .at(e.task.pos, m)
                .label("task files end in `.task`")
                .help("name a `.task` file or a directory of them");
            self.errors.push(err);
            return None;
        }
        let sf = match read_task(f) {
            Ok(sf) => sf,
            Err(m) => {
                self.errors.push(self.at(e.task.pos, m.to_string()));
                return None;
            }
        };
        let names = match lint_names(&sf) {
            Ok(n) => n,
            Err(m) => {
                let err = self
                    .at(e.task.pos, "this task does not compile")
                    .label(m.to_string())
                    .help(format!("`taskframe lint {}` shows every error", sf.path));
                self.errors.push(err);
                return None;
            }
        };
        let names = match &e.name {
            Some(n) if names.contains(&n.value) => vec![n.value.clone()],
            Some(n) => {
                if only_file {
                    let m = format!("{} has no task `{}`", sf.path, n.value);
                    let err = self
                        .at(n.pos, m)
                        .help(format!("it declares {}", names.join(", ")));
                    self.errors.push(err);
                }
                return None;
            }
            None => names,
        };
        Some((Arc::new(sf), names))
    }

    /// `grid:` every parameter lists values of one dimension; the product
    /// stays within [`MAX_CASES`].
    fn grid(&mut self, g: Ordered<Vec<Located<Scalar>>>, pos: Pos) -> Sweep {
        let mut params = Vec::new();
        for (k, vals) in g.0 {
            if vals.is_empty() {
                self.errors
                    .push(self.at(k.pos, "this grid parameter lists no values"));
                continue;
            }
            let mut out = Vec::new();
            let mut dim0 = None;
            for v in &vals {
                let (val, _, dim) = match value_of(v, self.file) {
                    Ok(x) => x,
                    Err(err) => {
                        self.errors.push(err);
                        continue;
                    }
                };
                match dim0 {
                    None => dim0 = Some(dim),
                    Some(d0) if d0 != dim => {
                        let why = format!(
                            "{} where the first value is {}",
                            dim.si_unit(),
                            d0.si_unit()
                        );
                        let err = self
                            .at(v.pos, "the grid's values differ in dimension")
                            .label(why);
                        self.errors.push(err);
                    }
                    _ => {}
                }
                out.push(val);
            }
            if let Some(first) = out.first() {
                self.overrides
                    .push((k.value.clone(), first.text.clone(), k.pos));
            }
            params.push((k.value, out));
        }
        let grid = Sweep::Grid(params);
        let size = grid.point_count();
        if size > MAX_CASES {
            let err = self
                .at(pos, "the grid is too large")
                .label(format!(
                    "{size} points; a batch runs at most {MAX_CASES} cases"
                ))
                .help("use fewer values per parameter, or a random sweep");
            self.errors.push(err);
        }
        grid
    }

    /// `random:` between one and [`MAX_CASES`] samples of at least one
    /// distribution.
    fn random(&mut self, r: RawRandom, pos: Pos) -> Sweep {
        if r.samples.value == 0 {
            let err = self.at(r.samples.pos, "a random sweep needs at least one sample");
            self.errors.push(err);
        }
        if r.samples.value > MAX_CASES {
            let err = self.at(r.samples.pos, "too many samples")
                .label(format!("a batch runs at most {MAX_CASES} cases"))
                .help("split the sweep over several manifests, or run it in shards of smaller batches");
            self.errors.push(err);
        }
        let mut params = Vec::new();
        let errors_before = self.errors.len();
        for (k, d) in r.params.0 {
            match dist(&d, self.file) {
                Ok((dist, unit, rep)) => {
                    self.overrides.push((k.value.clone(), rep, k.pos));
                    params.push((k.value, dist, unit));
                }
                Err(err) => self.errors.push(err),
            }
        }
        if params.is_empty() && self.errors.len() == errors_before {
            self.errors
                .push(self.at(pos, "a random sweep needs `params`"));
        }
        Sweep::Random {
            samples: r.samples.value,
            params,
        }
    }

    fn expected(&mut self, x: &Located<RawExpect>) -> Expected {
        expected(&x.value).unwrap_or_else(|m| {
            let err = self.at(x.pos, "not an expected outcome").label(m.0).help(
                "write `pass`, `fail`, `any`, or `fail: diverged`, `fail: timeout`, `fail: abort`, `fail: protective_stop`, `fail: expectation \"TEXT\"`",
            );
            self.errors.push(err);
            Expected::Pass
        })
    }

    /// Every override, applied alone with a representative value, must lint
    /// as the file does.
    fn apply_overrides(&mut self, targets: &[Target]) {
        for (path, value, pos) in std::mem::take(&mut self.overrides) {
            let ov: Override = match format!("{path}={value}").parse() {
                Ok(o) => o,
                Err(m) => {
                    let err = self.at(pos, "not an override").label(m.to_string());
                    self.errors.push(err);
                    continue;
                }
            };
            for (sf, names) in targets {
                for name in names {
                    if let Some(m) = check_override(sf, name, &ov) {
                        let err = self.at(pos, format!("`{path}` cannot be set in task `{name}`"))
                            .label(m)
                            .help("paths and units are those of `taskframe run --set` (docs/commands.md)");
                        self.errors.push(err);
                    }
                }
            }
        }
    }

    /// `expect: fail: expectation "TEXT"` names an expectation every target
    /// task declares.
    fn expectation_exists(&mut self, targets: &[Target], text: &str, pos: Pos) {
        for (sf, names) in targets {
            let a = driver::analyse(sf);
            for name in names {
                let Some(t) = a.tasks.iter().find(|t| &t.name == name) else {
                    continue;
                };
                if t.expectations
                    .iter()
                    .any(|x| expectation_matches(&x.text, text))
                {
                    continue;
                }
                let theirs: Vec<String> = t
                    .expectations
                    .iter()
                    .map(|x| format!("\"{}\"", x.text))
                    .collect();
                let err = self
                    .at(pos, format!("task `{name}` has no expectation \"{text}\""))
                    .help(format!("its expectations: {}", theirs.join(", ")));
                self.errors.push(err);
            }
        }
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
                "protective_stop" => Ok(Expected::Fail(Some(FailReason::ProtectiveStop))),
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
    let a = driver::analyse_applied(&edited);
    let edited = edited.file;
    a.diagnostics.iter().find(|d| d.is_structural()).map(|d| {
        let at = edited.slice(d.span).to_string();
        format!("error[{}]: {} (at `{at}`)", d.code.0, d.message)
    })
}
