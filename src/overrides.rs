//! `--set PATH=VALUE`: override a parameter of a task by its path, as text in
//! the source, so that the value goes through the same parser, unit checks
//! and analysis as the file itself (and errors point at it).
//!
//! Paths: `plant.KEY`, `plant.BLOCK.KEY` (`plant.model.mass`,
//! `plant.limits.force`), `control.KEY`, `sensor.KEY`,
//! `environment.NAME.KEY`, `tool.NAME.KEY`, `phase.NAME.gains.KEY`,
//! `phase.NAME.artificial.AXIS` (a setpoint: `phase.press.artificial.fz=15 N`),
//! `phase.NAME.artificial.speed` (a path's speed), `phase.NAME.timeout` and
//! `let.NAME` (a named value, in the task or at file level); a
//! component of a vector as `KEY\[i\]` (`tool.peg.start[0]=1.2 mm`), and a
//! property's estimate as `KEY.estimate` (`environment.wall.stiffness.estimate=
//! 2.5e3 N/m`). The value
//! is written as in the file: `0.4`, `1e6 N/m`, `[1.2, 0, 6] mm`. An existing
//! property's values are replaced (its `estimate` and `within` are kept); a
//! missing one is added to the block. Lines do not move, so diagnostics keep
//! their line numbers.

use crate::source::{SourceFile, Span};
use crate::syntax::ast::{self, DeclKind, PropEntry, Props};
use crate::syntax::splice::{Edit, Site};

/// Why an override cannot be applied.
#[derive(Clone, Debug, PartialEq)]
pub enum OverrideError {
    /// Text that is not `PATH=VALUE` with a one-line value.
    Malformed(String),
    /// A path the task does not have, or a component or estimate it cannot
    /// take (the message says what exists).
    Path(String),
    /// The file does not parse, so nothing can be set in it.
    NotParsed { file: String },
    /// The file declares several tasks and none was chosen.
    NeedsTask { file: String },
    /// Two overrides change the same property.
    Conflict,
}

impl std::fmt::Display for OverrideError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OverrideError::Malformed(m) | OverrideError::Path(m) => f.write_str(m),
            OverrideError::NotParsed { file } => {
                write!(
                    f,
                    "{file}: cannot apply --set to a file that does not parse"
                )
            }
            OverrideError::NeedsTask { file } => {
                write!(f, "{file}: --set needs one task (use --task)")
            }
            OverrideError::Conflict => f.write_str("two --set overrides change the same property"),
        }
    }
}

impl std::error::Error for OverrideError {}

#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    pub path: Vec<String>,
    pub value: String,
}

impl std::str::FromStr for Override {
    type Err = OverrideError;
    fn from_str(s: &str) -> Result<Override, OverrideError> {
        let (path, value) = s.split_once('=').ok_or_else(|| {
            OverrideError::Malformed(format!(
                "`{s}`: expected PATH=VALUE, e.g. environment.hole.friction=0.4"
            ))
        })?;
        let path: Vec<String> = path
            .trim()
            .split('.')
            .map(|p| p.trim().to_string())
            .collect();
        if path.len() < 2 || path.iter().any(|p| p.is_empty()) {
            return Err(OverrideError::Malformed(format!(
                "`{s}`: the path needs a block and a key, e.g. plant.mass"
            )));
        }
        let value = value.trim();
        if value.is_empty() || value.contains(['\n', '\r', ';', '{', '}', '#']) {
            return Err(OverrideError::Malformed(format!(
                "`{s}`: the value must be one expression on one line"
            )));
        }
        Ok(Override {
            path,
            value: value.to_string(),
        })
    }
}

impl std::fmt::Display for Override {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}={}", self.path.join("."), self.value)
    }
}

/// An [`OverrideError::Path`] with a formatted message.
macro_rules! path {
    ($($t:tt)*) => {
        OverrideError::Path(format!($($t)*))
    };
}

fn kind_of(word: &str) -> Option<DeclKind> {
    Some(match word {
        "plant" => DeclKind::Plant,
        "control" => DeclKind::Control,
        "sensor" => DeclKind::Sensor,
        "environment" => DeclKind::Environment,
        "tool" => DeclKind::Tool,
        "world" => DeclKind::World,
        _ => return None,
    })
}

/// `start[0]` → (`start`, Some(0)); `start` → (`start`, None).
fn split_index(key: &str) -> Result<(&str, Option<usize>), OverrideError> {
    match key.split_once('[') {
        None => Ok((key, None)),
        Some((name, rest)) => {
            let i = rest
                .strip_suffix(']')
                .and_then(|i| i.trim().parse::<usize>().ok())
                .ok_or_else(|| path!("`{key}`: a component is written `{name}[0]`"))?;
            Ok((name, Some(i)))
        }
    }
}

/// The edit that sets one component of a vector property: the item's text is
/// replaced, divided by the vector's unit when it has one, so that a value
/// with its own unit (`1.2 mm` in `[0.8, 0, 6] mm`) is unit-checked like the
/// rest: `[(1.2 mm) / (1 mm), 0, 6] mm`.
fn edit_component(p: &ast::Prop, i: usize, value: &str, what: &str) -> Result<Edit, OverrideError> {
    let key = &p.key.name;
    let [v] = p.values.as_slice() else {
        return Err(path!(
            "{what}.{key} is not one vector, so `{key}[{i}]` has no meaning"
        ));
    };
    let ast::ExprKind::Vector { items, unit } = &v.kind else {
        return Err(path!(
            "{what}.{key} is not a vector, so `{key}[{i}]` has no meaning"
        ));
    };
    let item = items.get(i).ok_or_else(|| {
        path!(
            "{what}.{key} has {} components (`{key}[0]` to `{key}[{}]`)",
            items.len(),
            items.len().saturating_sub(1)
        )
    })?;
    // a plain quantity is checked here, so the message names the component;
    // an expression is left to the analysis of the edited file
    if let Some(u) = unit
        && let Ok((_, vu, _, vdim)) = crate::model::units::quantity(value)
        && let Ok((_, udim)) = crate::model::units::parse_unit(&u.text)
        && vdim != udim
    {
        let dim_name = |d: crate::model::units::Dim| {
            d.name()
                .map_or_else(|| d.si_unit(), |n| format!("{n} ({})", d.si_unit()))
        };
        return Err(if vu.is_empty() {
            path!(
                "`{key}[{i}]` is a {} like the rest of `{key}`: write the unit, e.g. `{value} {}`",
                dim_name(udim),
                u.text
            )
        } else {
            path!(
                "`{key}[{i}]` is a {} (the vector is in {}), but `{value}` is a {}",
                dim_name(udim),
                u.text,
                dim_name(vdim)
            )
        });
    }
    let text = match unit {
        Some(u) => format!("({value}) / (1 {})", u.text),
        None => value.to_string(),
    };
    Ok(Edit {
        span: item.span,
        text,
        site: Site::Expr,
    })
}

/// The edit that sets (or adds) the `estimate` of a property.
fn edit_estimate(p: &ast::Prop, value: &str) -> Edit {
    match &p.estimate {
        Some(e) => Edit {
            span: e.span,
            text: value.to_string(),
            site: Site::Expr,
        },
        None => {
            let at = p.values.last().map_or(p.key.span.end, |v| v.span.end);
            Edit {
                span: Span::new(at, at),
                text: format!(" estimate {value}"),
                site: Site::Estimate { key: p.key.span },
            }
        }
    }
}

/// The edit that sets `key` (possibly `block.key`, `key\[i\]` or `key.estimate`)
/// in a props block.
fn edit_props(
    props: &Props,
    keys: &[String],
    value: &str,
    what: &str,
) -> Result<Edit, OverrideError> {
    match keys {
        [key] => {
            let (key, index) = split_index(key)?;
            for e in &props.entries {
                if let PropEntry::Prop(p) = e
                    && p.key.name == *key
                {
                    if let Some(i) = index {
                        return edit_component(p, i, value, what);
                    }
                    let span = match (p.values.first(), p.values.last()) {
                        (Some(a), Some(b)) => a.span.to(b.span),
                        _ => Span::new(p.key.span.end, p.key.span.end),
                    };
                    let text = if p.values.is_empty() {
                        format!(" {value}")
                    } else {
                        value.to_string()
                    };
                    return Ok(Edit {
                        span,
                        text,
                        site: Site::Values { key: p.key.span },
                    });
                }
            }
            if index.is_some() {
                return Err(path!("{what} has no `{key}` to set a component of"));
            }
            // absent: add it right after the opening brace
            let at = props.span.start + 1;
            Ok(Edit {
                span: Span::new(at, at),
                text: format!(" {key} {value};"),
                site: Site::Prop,
            })
        }
        [key, est] if est == "estimate" => {
            for e in &props.entries {
                if let PropEntry::Prop(p) = e
                    && p.key.name == *key
                {
                    return Ok(edit_estimate(p, value));
                }
            }
            Err(path!("{what} has no `{key}` to set the estimate of"))
        }
        [block, rest @ ..] => {
            for e in &props.entries {
                if let PropEntry::Block { name, props } = e
                    && name.name == *block
                {
                    return edit_props(props, rest, value, &format!("{what}.{block}"));
                }
            }
            Err(path!("{what} has no block `{block}`"))
        }
        [] => Err(path!("{what}: the path has no key")),
    }
}

/// `phase.NAME.artificial.AXIS`: the setpoint of an axis (an equation's
/// right side; a range becomes the value when it is one, keeps its form when
/// it is a range `[a, b]`), or `phase.NAME.artificial.speed`: a path's speed.
fn edit_artificial(
    ph: &ast::PhaseDecl,
    key: &str,
    value: &str,
    ov: &Override,
) -> Result<Edit, OverrideError> {
    let name = &ph.name.name;
    let mut axes = Vec::new();
    for c in ph.artificial.iter().flat_map(|b| &b.constraints) {
        match c {
            ast::Constraint::Eq { lhs, rhs, .. } => {
                if let Some(id) = lhs.as_ident() {
                    if id.name == key {
                        return Ok(Edit {
                            span: rhs.span,
                            text: value.to_string(),
                            site: Site::Expr,
                        });
                    }
                    axes.push(id.name.clone());
                }
            }
            ast::Constraint::Range {
                var, range, span, ..
            } => {
                if var.name == key {
                    return Ok(if value.starts_with('[') {
                        Edit {
                            span: range.span,
                            text: value.to_string(),
                            site: Site::Expr,
                        }
                    } else {
                        Edit {
                            span: *span,
                            text: format!("{key} = {value}"),
                            site: Site::Constraint,
                        }
                    });
                }
                axes.push(var.name.clone());
            }
            ast::Constraint::Path { speed, .. } if key == "speed" => {
                return Ok(Edit {
                    span: speed.span,
                    text: value.to_string(),
                    site: Site::Expr,
                });
            }
            _ => {}
        }
    }
    Err(path!(
        "`{ov}`: phase `{name}` commands no `{key}` (its artificial constraints name: {})",
        if axes.is_empty() {
            "none".to_string()
        } else {
            axes.join(", ")
        }
    ))
}

fn edit_for(task: &ast::Task, lets: &[ast::Let], ov: &Override) -> Result<Edit, OverrideError> {
    let p = &ov.path;
    if p[0] == "let" {
        let [_, name] = p.as_slice() else {
            return Err(path!("`{ov}`: a named value is set as let.NAME"));
        };
        let l = task
            .lets
            .iter()
            .chain(lets)
            .find(|l| l.name.name == *name)
            .ok_or_else(|| path!("`{ov}`: no `let {name}` in the task or its file"))?;
        return Ok(Edit {
            span: l.value.span,
            text: ov.value.clone(),
            site: Site::Expr,
        });
    }
    if p[0] == "phase" {
        let name = p
            .get(1)
            .ok_or_else(|| path!("`{ov}`: phase paths are phase.NAME.KEY"))?;
        let ph = task
            .phases
            .iter()
            .find(|ph| ph.name.name == *name)
            .ok_or_else(|| path!("`{ov}`: no phase `{name}`"))?;
        match &p[2..] {
            [a, key] if a == "artificial" => return edit_artificial(ph, key, &ov.value, ov),
            [t] if t == "timeout" => {
                let to = ph
                    .timeouts
                    .first()
                    .ok_or_else(|| path!("`{ov}`: phase `{name}` has no timeout to set"))?;
                return Ok(Edit {
                    span: to.after.span,
                    text: ov.value.clone(),
                    site: Site::Expr,
                });
            }
            [g, _] if g == "gains" => {}
            _ => {
                return Err(path!(
                    "`{ov}`: phase paths are phase.NAME.gains.KEY, phase.NAME.artificial.AXIS (or .speed) and phase.NAME.timeout"
                ));
            }
        }
        let key = &p[3];
        let g = ph
            .gains
            .first()
            .ok_or_else(|| path!("`{ov}`: phase `{name}` has no gains block to set in"))?;
        return edit_props(
            g,
            std::slice::from_ref(key),
            &ov.value,
            &format!("phase {name} gains"),
        );
    }
    let kind = kind_of(&p[0]).ok_or_else(|| {
        path!(
            "`{ov}`: `{}` is not plant, control, sensor, environment, tool, phase or let",
            p[0]
        )
    })?;
    let decls: Vec<&ast::Decl> = task.decls.iter().filter(|d| d.kind == kind).collect();
    let named = matches!(kind, DeclKind::Environment | DeclKind::Tool);
    let (decl, keys) = if named {
        let name = &p[1];
        let d = decls
            .iter()
            .find(|d| d.name.as_ref().is_some_and(|n| n.name == *name))
            .ok_or_else(|| {
                let names: Vec<&str> = decls
                    .iter()
                    .filter_map(|d| d.name.as_ref().map(|n| n.name.as_str()))
                    .collect();
                path!(
                    "`{ov}`: no {} `{name}` (declared: {})",
                    p[0],
                    if names.is_empty() {
                        "none".to_string()
                    } else {
                        names.join(", ")
                    }
                )
            })?;
        (*d, &p[2..])
    } else {
        let d = decls
            .first()
            .ok_or_else(|| path!("`{ov}`: the task declares no {}", p[0]))?;
        (*d, &p[1..])
    };
    if keys.is_empty() {
        return Err(path!("`{ov}`: the path has no key"));
    }
    edit_props(&decl.props, keys, &ov.value, &p[0])
}

thread_local! {
    /// The last base text this thread parsed to apply overrides to, and its
    /// AST: a batch's cases of one entry share their file, so each thread
    /// parses it once, not once per case. Compared by content, so a hit is
    /// the same text and the same AST.
    static LAST_BASE: std::cell::RefCell<Option<(String, std::rc::Rc<ast::Ast>)>> =
        const { std::cell::RefCell::new(None) };
}

/// The AST of a file that parses (None when it does not), from the cache
/// when this thread parsed the same text last.
fn base_ast(file: &SourceFile) -> Option<std::rc::Rc<ast::Ast>> {
    let hit = LAST_BASE.with(|c| {
        c.borrow()
            .as_ref()
            .filter(|(text, _)| *text == file.text)
            .map(|(_, a)| a.clone())
    });
    if hit.is_some() {
        return hit;
    }
    let (parsed, diags) = crate::syntax::parse(file);
    if !diags.is_empty() {
        return None;
    }
    let parsed = std::rc::Rc::new(parsed);
    LAST_BASE.with(|c| *c.borrow_mut() = Some((file.text.clone(), parsed.clone())));
    Some(parsed)
}

/// A file with overrides applied: the edited text, and its AST when the
/// overrides could be spliced into the unedited file's parse (see
/// [`crate::syntax::splice`]; `None`: parse `file`).
#[derive(Clone, Debug)]
pub(crate) struct Applied {
    pub file: SourceFile,
    pub ast: Option<ast::Ast>,
}

/// The source with the overrides applied to task `task` (the only task when `None`).
pub(crate) fn apply(
    file: &SourceFile,
    task: Option<&str>,
    ovs: &[Override],
) -> Result<Applied, OverrideError> {
    if ovs.is_empty() {
        return Ok(Applied {
            file: file.clone(),
            ast: None,
        });
    }
    let Some(ast) = base_ast(file) else {
        return Err(OverrideError::NotParsed {
            file: file.path.clone(),
        });
    };
    let t = match task {
        Some(name) => ast.tasks.iter().find(|t| t.name.name == name),
        None if ast.tasks.len() == 1 => ast.tasks.first(),
        None => None,
    }
    .ok_or_else(|| OverrideError::NeedsTask {
        file: file.path.clone(),
    })?;
    let mut edits = ovs
        .iter()
        .map(|o| edit_for(t, &ast.lets, o))
        .collect::<Result<Vec<_>, _>>()?;
    edits.sort_by_key(|e| std::cmp::Reverse(e.span.start));
    for w in edits.windows(2) {
        if w[1].span.end > w[0].span.start {
            return Err(OverrideError::Conflict);
        }
    }
    let mut text = file.text.clone();
    for e in &edits {
        text.replace_range(e.span.start..e.span.end, &e.text);
    }
    // the edited text must pass the parser's limits as a whole (a value can
    // make its line too long), so a splice is tried only when it does
    // (an edit without brackets or operators cannot: the file parsed)
    let risky = edits
        .iter()
        .any(|e| crate::syntax::may_reach_limits(&e.text));
    let spliced = if !risky || crate::syntax::within_limits(&text) {
        crate::syntax::splice::splice(&ast, &edits)
    } else {
        None
    };
    Ok(Applied {
        file: SourceFile::new(file.path.clone(), text),
        ast: spliced,
    })
}

/// The text `path` has in task `task` of `file` as written, with its unit
/// (`0.2`, `10.1 mm`; a vector's component with the vector's unit:
/// `6 mm` of `start [0.8, 0, 6] mm`), or `None` where the file does not
/// give the property (an override would add it) or does not parse. What
/// `falsify` shrinks a `--vary` range towards.
pub(crate) fn current_text(file: &SourceFile, task: Option<&str>, path: &str) -> Option<String> {
    // not a plain quantity: no component unit check applies to it
    const PROBE: &str = "(0)";
    let ov: Override = format!("{path}={PROBE}").parse().ok()?;
    let ast = base_ast(file)?;
    let t = match task {
        Some(name) => ast.tasks.iter().find(|t| t.name.name == name),
        None if ast.tasks.len() == 1 => ast.tasks.first(),
        None => None,
    }?;
    let edit = edit_for(t, &ast.lets, &ov).ok()?;
    if edit.span.start == edit.span.end || !matches!(edit.site, Site::Expr | Site::Values { .. }) {
        return None;
    }
    let written = file.text.get(edit.span.start..edit.span.end)?.trim();
    // a component is replaced by `(VALUE) / (1 UNIT)`: UNIT is the vector's
    match edit
        .text
        .strip_prefix(&format!("({PROBE}) / (1 "))
        .and_then(|r| r.strip_suffix(')'))
    {
        Some(unit) => Some(format!("{written} {unit}")),
        None => Some(written.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_current_text_of_a_path_is_what_the_file_writes() {
        let f = SourceFile::new("t.task", TASK.to_string());
        let at = |p: &str| current_text(&f, None, p);
        assert_eq!(at("plant.mass").as_deref(), Some("1 kg"));
        assert_eq!(at("tool.probe.start[2]").as_deref(), Some("5 mm"));
        assert_eq!(at("environment.wall.stiffness").as_deref(), Some("1e4 N/m"));
        assert_eq!(at("environment.wall.friction"), None);
        assert_eq!(at("environment.nowhere.friction"), None);
    }

    const TASK: &str = "task t {
  plant cartesian { mass 1 kg; model { mass 1 kg within [2/3, 3/2] }; limits { force 50 N } }
  environment wall { position [0, 0, 0] mm; normal [0, 0, 1]; stiffness 1e4 N/m estimate 1e4 N/m within x2 }
  tool probe { start [0, 0, 5] mm }
  phase p { gains { bandwidth 5 Hz } }
}
";

    /// The text with the overrides applied, or the error's message.
    fn set(args: &[&str]) -> Result<String, String> {
        let ovs: Vec<Override> = args
            .iter()
            .map(|a| a.parse())
            .collect::<Result<_, OverrideError>>()
            .map_err(|e| e.to_string())?;
        apply(&SourceFile::new("t.task", TASK), None, &ovs)
            .map(|f| f.file.text)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn values_are_replaced_in_place_keeping_estimates() {
        let t = set(&[
            "environment.wall.stiffness=4e4 N/m",
            "tool.probe.start=[1.2,0,6]mm",
        ])
        .unwrap();
        assert!(
            t.contains("stiffness 4e4 N/m estimate 1e4 N/m within x2"),
            "{t}"
        );
        assert!(t.contains("start [1.2,0,6]mm }"), "{t}");
        assert_eq!(t.lines().count(), TASK.lines().count());
        let t = set(&["plant.model.mass=1.2 kg", "plant.limits.force=80 N"]).unwrap();
        assert!(
            t.contains("model { mass 1.2 kg within") && t.contains("force 80 N"),
            "{t}"
        );
    }

    #[test]
    fn a_missing_property_is_added_to_its_block() {
        let t = set(&[
            "environment.wall.friction=0.4",
            "phase.p.gains.force_bandwidth=20 Hz",
        ])
        .unwrap();
        assert!(
            t.contains("environment wall { friction 0.4; position"),
            "{t}"
        );
        assert!(
            t.contains("gains { force_bandwidth 20 Hz; bandwidth"),
            "{t}"
        );
    }

    #[test]
    fn components_and_estimates_are_set_with_unit_checking() {
        let t = set(&[
            "tool.probe.start[0]=1.2 mm",
            "environment.wall.stiffness.estimate=2e4 N/m",
        ])
        .unwrap();
        assert!(t.contains("start [(1.2 mm) / (1 mm), 0, 5] mm"), "{t}");
        assert!(
            t.contains("stiffness 1e4 N/m estimate 2e4 N/m within x2"),
            "{t}"
        );
        let t = set(&["plant.mass.estimate=1.1 kg"]).unwrap();
        assert!(t.contains("mass 1 kg estimate 1.1 kg;"), "{t}");
        // a plain quantity of the wrong dimension is refused with the component's name
        let e = set(&["tool.probe.start[2]=3 N"]).unwrap_err();
        assert!(
            e.contains("`start[2]` is a length (m)") && e.contains("`3 N` is a force (N)"),
            "{e}"
        );
        let e = set(&["tool.probe.start[2]=3"]).unwrap_err();
        assert!(e.contains("write the unit, e.g. `3 mm`"), "{e}");
        // an expression is checked as the file: a force where a length goes is TF0102
        let bad = apply(
            &SourceFile::new("t.task", TASK),
            None,
            &["tool.probe.start[2]=2 * 3 N".parse().unwrap()],
        )
        .unwrap()
        .file;
        let a = crate::analysis::check(&bad);
        assert!(
            a.diagnostics.iter().any(|d| d.code.0 == "TF0102"),
            "{:?}",
            a.diagnostics
        );
        let e = set(&["tool.probe.start[3]=1 mm"]).unwrap_err();
        assert!(e.contains("3 components"), "{e}");
        assert!(
            set(&["tool.probe.start[x]=1 mm"])
                .unwrap_err()
                .contains("start[0]")
        );
        assert!(
            set(&["plant.limits.force[0]=1 N"])
                .unwrap_err()
                .contains("not a vector")
        );
    }

    #[test]
    fn bad_paths_say_what_exists() {
        let e = set(&["environment.hole.friction=0.4"]).unwrap_err();
        assert!(
            e.contains("no environment `hole`") && e.contains("wall"),
            "{e}"
        );
        assert!(set(&["plant"]).unwrap_err().contains("PATH=VALUE"));
        assert!(set(&["robot.mass=1 kg"]).unwrap_err().contains("not plant"));
        assert!(
            set(&["plant.mass=1 kg; stiffness 3"])
                .unwrap_err()
                .contains("one expression")
        );
        assert!(
            set(&["plant.gripper.mass=1 kg"])
                .unwrap_err()
                .contains("no block `gripper`")
        );
    }

    /// The splice's invariant: the AST spliced from the unedited parse is
    /// the AST of the edited text, spans included. Some(false): no splice
    /// although the edited text parses; None: not applicable, or the edited
    /// text does not parse (so no splice is right).
    fn check_splice(file: &SourceFile, task: &str, ovs: &[Override]) -> Option<bool> {
        let applied = apply(file, Some(task), ovs).ok()?;
        let Some(spliced) = applied.ast else {
            // right when the edited text does not parse: its diagnostic is the parser's
            let (_, diags) = crate::syntax::parse(&applied.file);
            return diags.is_empty().then_some(false);
        };
        let (parsed, diags) = crate::syntax::parse(&applied.file);
        assert!(
            diags.is_empty(),
            "{ovs:?} gave text that does not parse, yet spliced"
        );
        assert!(
            spliced == parsed,
            "{}: {}: the splice of {ovs:?} differs from the parse of\n{}",
            file.path,
            task,
            applied.file.text
        );
        Some(true)
    }

    fn examples() -> Vec<SourceFile> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks");
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "task"))
            .collect();
        files.sort();
        files
            .iter()
            .map(|p| SourceFile::new(p.display().to_string(), std::fs::read_to_string(p).unwrap()))
            .collect()
    }

    /// Every override of every case of every example manifest splices, and
    /// gives the parse of its text.
    #[test]
    fn manifest_overrides_splice_to_the_parse_of_the_edited_text() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks");
        let (mut cases, mut spliced) = (0, 0);
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_none_or(|x| x != "yaml") {
                continue;
            }
            let m = crate::batch::manifest::load(&p).unwrap();
            for c in crate::batch::expand(&m).unwrap().iter().take(300) {
                if c.overrides.is_empty() {
                    continue;
                }
                cases += 1;
                if check_splice(&c.file, &c.task, &c.overrides) == Some(true) {
                    spliced += 1;
                }
            }
        }
        eprintln!("{cases} manifest cases with overrides, {spliced} spliced");
        assert!(cases > 500, "{cases} cases with overrides");
        assert_eq!(spliced, cases, "every manifest case splices");
    }

    /// Overrides made from each example's own AST, at every kind of site:
    /// a property's values (with a unit, several, none), a vector's
    /// component, an estimate replaced and added, a property added to a
    /// block, a setpoint, a range set to a value and to a range, a path's
    /// speed, a timeout, a `let`. Each alone, then all of one task at once.
    #[test]
    fn overrides_at_every_site_splice_to_the_parse_of_the_edited_text() {
        let (mut tried, mut spliced) = (0, 0);
        for f in examples() {
            let (ast, _) = crate::syntax::parse(&f);
            for t in &ast.tasks {
                let mut ovs: Vec<String> = Vec::new();
                for d in &t.decls {
                    let head = match (&d.name, d.kind) {
                        (Some(n), DeclKind::Environment | DeclKind::Tool) => {
                            format!("{}.{}", d.kind.keyword(), n.name)
                        }
                        (_, DeclKind::Environment | DeclKind::Tool | DeclKind::World) => continue,
                        _ => d.kind.keyword().to_string(),
                    };
                    ovs.push(format!("{head}.zz_added=1"));
                    let mut blocks = vec![(head.clone(), &d.props)];
                    while let Some((at, ps)) = blocks.pop() {
                        for e in &ps.entries {
                            match e {
                                PropEntry::Block { name, props } => {
                                    blocks.push((format!("{at}.{}", name.name), props))
                                }
                                PropEntry::Prop(p) => {
                                    let key = format!("{at}.{}", p.key.name);
                                    if let (Some(a), Some(b)) = (p.values.first(), p.values.last())
                                    {
                                        let text = f.slice(a.span.to(b.span));
                                        if p.values.len() > 1 {
                                            ovs.push(format!("{key}={text}"));
                                        } else if !text.contains('"') {
                                            ovs.push(format!("{key}=2 * ({text})"));
                                        }
                                        ovs.push(format!("{key}.estimate={}", f.slice(a.span)));
                                        if let ast::ExprKind::Vector { items, .. } = &a.kind
                                            && let Some(i) = items.first()
                                        {
                                            ovs.push(format!("{key}[0]={}", f.slice(i.span)));
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
                for l in &t.lets {
                    ovs.push(format!("let.{}=({})", l.name.name, f.slice(l.value.span)));
                }
                for ph in &t.phases {
                    let at = format!("phase.{}", ph.name.name);
                    if !ph.gains.is_empty() {
                        ovs.push(format!("{at}.gains.bandwidth=7 Hz"));
                    }
                    if !ph.timeouts.is_empty() {
                        ovs.push(format!("{at}.timeout=9 s"));
                    }
                    for c in ph.artificial.iter().flat_map(|b| &b.constraints) {
                        match c {
                            ast::Constraint::Eq { lhs, .. } => {
                                if let Some(id) = lhs.as_ident() {
                                    ovs.push(format!("{at}.artificial.{}=-(3 N)", id.name));
                                }
                            }
                            ast::Constraint::Range { var, .. } => {
                                ovs.push(format!("{at}.artificial.{}=4 N", var.name));
                                ovs.push(format!("{at}.artificial.{}=[1 N, 2 N]", var.name));
                            }
                            ast::Constraint::Path { .. } => {
                                ovs.push(format!("{at}.artificial.speed=3 mm/s"));
                            }
                            ast::Constraint::Friction { .. } => {}
                        }
                    }
                }
                let parsed: Vec<Override> = ovs.iter().filter_map(|o| o.parse().ok()).collect();
                for o in &parsed {
                    if let Some(ok) = check_splice(&f, &t.name.name, std::slice::from_ref(o)) {
                        tried += 1;
                        spliced += usize::from(ok);
                    }
                }
                // all at once, the conflicting ones (two edits of one range) left out
                let mut all: Vec<Override> = Vec::new();
                for o in parsed {
                    let mut with = all.clone();
                    with.push(o);
                    if apply(&f, Some(&t.name.name), &with).is_ok() {
                        all = with;
                    }
                }
                if let Some(ok) = check_splice(&f, &t.name.name, &all) {
                    tried += 1;
                    spliced += usize::from(ok);
                }
            }
        }
        eprintln!("{tried} override sets, {spliced} spliced");
        assert!(tried > 300, "{tried} override sets");
        assert_eq!(spliced, tried, "every override set splices");
    }

    /// What a splice cannot be sure of is parsed whole: a value that is not
    /// one expression (`1, 2` where one goes) and a line over the parser's
    /// operator limit.
    #[test]
    fn what_is_not_one_node_is_parsed_whole() {
        let f = SourceFile::new("t.task", TASK);
        let a = apply(&f, None, &["let.k=1".parse().unwrap()]);
        assert!(a.is_err(), "no let k");
        let a = apply(
            &f,
            None,
            &["phase.p.gains.bandwidth=1 Hz, 2 Hz".parse().unwrap()],
        )
        .unwrap();
        assert!(a.ast.is_some(), "a property's values may be a list");
        let a = apply(
            &f,
            None,
            &["tool.probe.start[0]=1 mm, 2 mm".parse().unwrap()],
        )
        .unwrap();
        assert!(a.ast.is_none(), "a component is one expression");
        let long = vec!["1"; crate::syntax::MAX_OPERATORS_PER_LINE + 2].join("+");
        let a = apply(
            &f,
            None,
            &[format!("plant.mass={long} kg").parse().unwrap()],
        )
        .unwrap();
        assert!(a.ast.is_none());
        let a = crate::analysis::check(&a.file);
        assert!(a.diagnostics.iter().any(|d| d.code == crate::rules::SYNTAX));
    }
}
