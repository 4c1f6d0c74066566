//! The batch manifest (YAML, through [`crate::yaml`]): what to run, with which
//! overrides and sweeps, and what outcome each case must have. Reading it
//! checks everything that can be checked before a case runs: files exist and
//! lint, every override path exists and its value has the unit the task
//! expects (by applying it and analysing the result, exactly as `run --set`
//! does), distributions are known and their bounds agree in dimension. Each
//! error carries the manifest position of the value that caused it.
//!
//! ```yaml
//! seed: 7                      # master seed (default 0)
//! cases:
//!   - task: peg_insertion.task # a file (relative to the manifest) or a directory of *.task
//!     name: peg_insertion      # which task of the file (default: all of them)
//!     label: peg sweep         # the group in reports (default: the task's name)
//!     seed: 0                  # part of the case id (default 0)
//!     set: { environment.hole.friction: 0.3 }
//!     sweep:
//!       random:
//!         samples: 200
//!         params:
//!           tool.peg.start[0]: { uniform: [-1.5 mm, 1.5 mm] }
//!           environment.hole.friction: { log_uniform: [0.1, 0.6] }
//!     expect: any              # pass (default) | fail | any | { fail: diverged | timeout | abort | expectation "TEXT" }
//! ```
//!
//! A `grid` sweep is `sweep: { grid: { PATH: [v1, v2, …], … } }`: the product
//! of the lists, in the order written.

use crate::overrides::Override;
use crate::source::{SourceFile, Span};
use crate::model::units::{self, Dim};
use crate::yaml::{self, Located, Pos};
use serde::Deserialize;
use serde::de::{Deserializer, MapAccess, Visitor};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The most cases one batch expands to (a sweep beyond it is a manifest error).
pub const MAX_CASES: usize = 1_000_000;

/// A scalar as written: a YAML number, or text such as `-1.5 mm`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Scalar {
    Int(i64),
    Num(f64),
    Text(String),
}

impl Scalar {
    pub fn text(&self) -> String {
        match self {
            Scalar::Int(i) => i.to_string(),
            Scalar::Num(x) => x.to_string(),
            Scalar::Text(t) => t.trim().to_string(),
        }
    }
}

/// A YAML mapping read in the order written (serde maps would sort it).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ordered<V>(pub Vec<(Located<String>, V)>);

impl<'de, V: Deserialize<'de>> Deserialize<'de> for Ordered<V> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V2<V>(std::marker::PhantomData<V>);
        impl<'de, V: Deserialize<'de>> Visitor<'de> for V2<V> {
            type Value = Ordered<V>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a mapping of parameter paths")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut m: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::new();
                while let Some((k, v)) = m.next_entry::<Located<String>, V>()? {
                    out.push((k, v));
                }
                Ok(Ordered(out))
            }
        }
        d.deserialize_map(V2(std::marker::PhantomData))
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawManifest {
    #[serde(default)]
    seed: Option<Located<u64>>,
    cases: Located<Vec<RawEntry>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEntry {
    task: Located<String>,
    #[serde(default)]
    name: Option<Located<String>>,
    #[serde(default)]
    label: Option<String>,
    #[serde(default)]
    seed: Option<u64>,
    #[serde(default)]
    set: Option<Ordered<Located<Scalar>>>,
    #[serde(default)]
    sweep: Option<Located<RawSweep>>,
    #[serde(default)]
    expect: Option<Located<RawExpect>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
enum RawSweep {
    Grid(Ordered<Vec<Located<Scalar>>>),
    Random(RawRandom),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRandom {
    samples: Located<usize>,
    params: Ordered<Located<RawDist>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
enum RawDist {
    Uniform(Vec<Located<Scalar>>),
    Normal(Vec<Located<Scalar>>),
    LogUniform(Vec<Located<Scalar>>),
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum RawExpect {
    Word(String),
    Fail { fail: String },
}

/// Why a negative control must fail.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailReason {
    /// The run diverged.
    Diverged,
    /// A phase's timeout (or the run's time limit) ended it.
    Timeout,
    /// An abort condition fired.
    Abort,
    /// This expectation failed (its text, or the text before `during`).
    Expectation(String),
}

/// The outcome a case must have.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Expected {
    Pass,
    /// Fail or diverge, for the reason if one is given.
    Fail(Option<FailReason>),
    /// Any verdict (an exploratory sweep); an error or a case timeout is still unexpected.
    Any,
}

impl std::fmt::Display for Expected {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Expected::Pass => write!(f, "pass"),
            Expected::Any => write!(f, "any"),
            Expected::Fail(None) => write!(f, "fail"),
            Expected::Fail(Some(FailReason::Diverged)) => write!(f, "fail: diverged"),
            Expected::Fail(Some(FailReason::Timeout)) => write!(f, "fail: timeout"),
            Expected::Fail(Some(FailReason::Abort)) => write!(f, "fail: abort"),
            Expected::Fail(Some(FailReason::Expectation(t))) => {
                write!(f, "fail: expectation \"{t}\"")
            }
        }
    }
}

/// A value of a parameter: its text for the task, and its number in the
/// unit written (for plots).
#[derive(Clone, Debug, PartialEq)]
pub struct Value {
    pub text: String,
    pub number: f64,
    pub unit: String,
}

/// A sampling distribution; bounds in `unit` (the unit of the first bound).
#[derive(Clone, Debug, PartialEq)]
pub enum Dist {
    Uniform { lo: f64, hi: f64 },
    Normal { mean: f64, sd: f64 },
    LogUniform { lo: f64, hi: f64 },
}

#[derive(Clone, Debug, PartialEq)]
pub enum Sweep {
    None,
    /// Every combination, the first parameter varying slowest.
    Grid(Vec<(String, Vec<Value>)>),
    Random {
        samples: usize,
        params: Vec<(String, Dist, String)>,
    },
}

impl Sweep {
    /// How many points the sweep makes (saturating: a huge grid stays huge).
    pub fn point_count(&self) -> usize {
        match self {
            Sweep::None => 1,
            Sweep::Grid(params) => params
                .iter()
                .fold(1usize, |n, (_, v)| n.saturating_mul(v.len())),
            Sweep::Random { samples, .. } => *samples,
        }
    }
}

/// One entry of the manifest, resolved: the task files it names and what to do with them.
#[derive(Clone, Debug)]
pub struct Entry {
    pub index: usize,
    /// (file, task names to run) in path order.
    pub targets: Vec<(Arc<SourceFile>, Vec<String>)>,
    pub label: Option<String>,
    pub seed: u64,
    pub set: Vec<(String, Value)>,
    pub sweep: Sweep,
    pub expected: Expected,
}

#[derive(Clone, Debug)]
pub struct Manifest {
    /// The manifest's path, or the directory run without one.
    pub path: String,
    pub seed: u64,
    pub entries: Vec<Entry>,
}

/// A manifest error: what, where (a span of the manifest text), and a help line.
#[derive(Clone, Debug, PartialEq)]
pub struct ManifestError {
    pub message: String,
    pub span: Option<Span>,
    pub label: Option<String>,
    pub help: Option<String>,
}

impl ManifestError {
    fn at(pos: Pos, file: &SourceFile, message: impl Into<String>) -> ManifestError {
        ManifestError {
            message: message.into(),
            span: Some(span_of(pos, file)),
            label: None,
            help: None,
        }
    }
    fn label(mut self, l: impl Into<String>) -> Self {
        self.label = Some(l.into());
        self
    }
    fn help(mut self, h: impl Into<String>) -> Self {
        self.help = Some(h.into());
        self
    }
}

/// The byte span of a YAML position (its offset, or its line and column).
fn span_of(pos: Pos, file: &SourceFile) -> Span {
    let start = pos.offset.unwrap_or_else(|| {
        let line_start: usize = file
            .text
            .split_inclusive('\n')
            .take(pos.line.saturating_sub(1))
            .map(str::len)
            .sum();
        line_start + pos.column.saturating_sub(1)
    });
    let start = start.min(file.text.len());
    // a value's span ends at the end of its text on that line
    let len = if pos.len > 0 {
        pos.len
    } else {
        file.text[start..]
            .find('\n')
            .unwrap_or(file.text.len() - start)
    };
    Span::new(start, (start + len.max(1)).min(file.text.len()))
}

/// Render a manifest error rustc-style.
pub fn render(file: &SourceFile, e: &ManifestError, color: bool) -> String {
    use annotate_snippets::{AnnotationKind, Group, Level, Renderer, Snippet};
    let mut group: Group = match e.span {
        Some(span) => {
            let mut a = AnnotationKind::Primary.span(span.start..span.end);
            if let Some(l) = &e.label {
                a = a.label(l.as_str());
            }
            Level::ERROR.primary_title(e.message.as_str()).element(
                Snippet::source(file.text.as_str())
                    .path(file.path.as_str())
                    .annotation(a),
            )
        }
        None => Level::ERROR
            .primary_title(e.message.as_str())
            .element(Level::NOTE.message(format!("in {}", file.path))),
    };
    if let Some(h) = &e.help {
        group = group.element(Level::HELP.message(h.as_str()));
    }
    let r = if color {
        Renderer::styled()
    } else {
        Renderer::plain()
    };
    r.render(&[group])
}

/// Format a number so that it reads back exactly (Rust's shortest round-trip form).
pub fn number_text(x: f64, unit: &str) -> String {
    if unit.is_empty() {
        format!("{x}")
    } else {
        format!("{x} {unit}")
    }
}

fn value_of(s: &Located<Scalar>, file: &SourceFile) -> Result<(Value, f64, Dim), ManifestError> {
    let text = s.value.text();
    let (number, unit, scale, dim) = units::quantity(&text).map_err(|e| {
        ManifestError::at(s.pos, file, "not a value").label(e).help(
            "write a number with an optional unit, as in the task: `0.4`, `1.5 mm`, `2e4 N/m`",
        )
    })?;
    Ok((Value { text, number, unit }, scale, dim))
}

/// Read and check a manifest. `path` is the manifest file.
pub fn load(path: &Path) -> Result<Manifest, (SourceFile, Vec<ManifestError>)> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        (
            SourceFile::new(path.display().to_string(), String::new()),
            vec![ManifestError {
                message: format!("cannot read {}: {e}", path.display()),
                span: None,
                label: None,
                help: None,
            }],
        )
    })?;
    let file = SourceFile::new(path.display().to_string(), text);
    let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    parse(&file, &base).map_err(|e| (file, e))
}

/// Parse and check manifest text; task paths are relative to `base`.
pub fn parse(file: &SourceFile, base: &Path) -> Result<Manifest, Vec<ManifestError>> {
    let raw: RawManifest = yaml::from_str(&file.text).map_err(|e| {
        vec![match e.pos {
            Some(p) => ManifestError::at(p, file, e.message)
                .help("a manifest is `cases:` with a list of entries; see README (Batch runs)"),
            None => ManifestError {
                message: e.message,
                span: None,
                label: None,
                help: None,
            },
        }]
    })?;
    let mut errors = Vec::new();
    let mut entries = Vec::new();
    if raw.cases.value.is_empty() {
        errors.push(ManifestError::at(
            raw.cases.pos,
            file,
            "the manifest lists no cases",
        ));
    }
    for (index, e) in raw.cases.value.into_iter().enumerate() {
        match entry(index, e, file, base) {
            Ok(en) => entries.push(en),
            Err(mut es) => errors.append(&mut es),
        }
    }
    // in the order of the text (an entry checks its parts in its own order)
    errors.sort_by_key(|e| e.span.map_or(0, |s| s.start));
    if errors.is_empty() {
        Ok(Manifest {
            path: file.path.clone(),
            seed: raw.seed.map_or(0, |s| s.value),
            entries,
        })
    } else {
        Err(errors)
    }
}

/// `a/b/../c` → `a/c`, `./a` → `a`: the path as reports show it (lexically,
/// without touching the file system; a leading `..` stays).
pub fn clean(p: &Path) -> PathBuf {
    use std::path::Component;
    let mut out: Vec<Component> = Vec::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                out.pop();
            }
            c => out.push(c),
        }
    }
    if out.is_empty() {
        PathBuf::from(".")
    } else {
        out.iter().collect()
    }
}

/// Every `*.task` below `dir`, sorted.
pub fn task_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d)? {
            let p = e?.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "task") {
                out.push(p);
            }
        }
    }
    out.sort();
    Ok(out)
}

/// The manifest `taskframe batch DIR` runs: every task below DIR once,
/// expecting pass (or a single `.task` file's tasks).
pub fn of_directory(dir: &Path) -> Result<Manifest, String> {
    let files = if dir.is_file() {
        vec![dir.to_path_buf()]
    } else {
        task_files(dir).map_err(|e| format!("{}: {e}", dir.display()))?
    };
    if files.is_empty() {
        return Err(format!("{}: no *.task files below it", dir.display()));
    }
    let mut targets = Vec::new();
    for f in files {
        let sf = read_task(&f).map_err(|e| e.to_string())?;
        let names = lint_names(&sf).map_err(|e| e.to_string())?;
        targets.push((Arc::new(sf), names));
    }
    Ok(Manifest {
        path: dir.display().to_string(),
        seed: 0,
        entries: vec![Entry {
            index: 0,
            targets,
            label: None,
            seed: 0,
            set: Vec::new(),
            sweep: Sweep::None,
            expected: Expected::Pass,
        }],
    })
}

fn read_task(p: &Path) -> Result<SourceFile, String> {
    std::fs::read_to_string(p)
        .map(|t| SourceFile::new(p.display().to_string(), t))
        .map_err(|e| format!("cannot read {}: {e}", p.display()))
}

/// The tasks of a file, or the first structural error that keeps it from running.
fn lint_names(f: &SourceFile) -> Result<Vec<String>, String> {
    let a = crate::analysis::check(f);
    if let Some(d) = a.diagnostics.iter().find(|d| d.is_structural()) {
        return Err(d.one_line(f));
    }
    if a.tasks.is_empty() {
        return Err(format!("{} declares no task", f.path));
    }
    Ok(a.tasks.iter().map(|t| t.name.clone()).collect())
}

fn entry(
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
                errors.push(ManifestError::at(e.task.pos, file, m));
                continue;
            }
        };
        let names = match lint_names(&sf) {
            Ok(n) => n,
            Err(m) => {
                errors.push(
                    ManifestError::at(e.task.pos, file, "this task does not compile")
                        .label(m)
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
                    ManifestError::at(x.pos, file, "not an expected outcome").label(m).help(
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
                errors.push(ManifestError::at(*pos, file, "not an override").label(m));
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
                let a = crate::analysis::check(sf);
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

/// Whether an expectation's text is the one a manifest names: equal, or equal
/// to its part before ` during `.
pub fn expectation_matches(text: &str, wanted: &str) -> bool {
    let norm = |s: &str| s.split_whitespace().collect::<Vec<_>>().join(" ");
    let (t, w) = (norm(text), norm(wanted));
    t == w || t.split(" during ").next() == Some(w.as_str())
}

fn expected(x: &RawExpect) -> Result<Expected, String> {
    match x {
        RawExpect::Word(w) => match w.trim() {
            "pass" => Ok(Expected::Pass),
            "fail" => Ok(Expected::Fail(None)),
            "any" => Ok(Expected::Any),
            other => Err(format!("`{other}`")),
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
                        .ok_or_else(|| format!("`fail: {f}`"))?;
                    let text = rest
                        .strip_prefix('"')
                        .and_then(|r| r.strip_suffix('"'))
                        .unwrap_or(rest)
                        .trim();
                    if text.is_empty() {
                        return Err("`fail: expectation` names no expectation".into());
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
        Err(m) => return Some(m),
    };
    let a = crate::analysis::check(&edited);
    a.diagnostics.iter().find(|d| d.is_structural()).map(|d| {
        let at = edited.slice(d.span).to_string();
        format!("error[{}]: {} (at `{at}`)", d.code.0, d.message)
    })
}

#[cfg(test)]
mod tests {
    use super::clean;
    use std::path::Path;

    #[test]
    fn paths_are_cleaned_lexically() {
        assert_eq!(
            clean(Path::new("tasks/../tests/n.task")),
            Path::new("tests/n.task")
        );
        assert_eq!(
            clean(Path::new("./tasks/./a.task")),
            Path::new("tasks/a.task")
        );
        assert_eq!(clean(Path::new("../x/../y")), Path::new("../y"));
        assert_eq!(clean(Path::new("tasks/..")), Path::new("."));
        assert_eq!(clean(Path::new("/a/../b")), Path::new("/b"));
    }
}
