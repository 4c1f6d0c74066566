//! `natural from ENV` reproduces the hand-written natural constraints of
//! every example task: each phase whose natural block is written by hand is
//! rewritten as `natural from ENV` (or `ENV.face`), for the environment the
//! phase's frame is built on, and the rewritten file's natural rows must be
//! the hand-written ones (the same rows, coefficients and setpoints, in any
//! order). A phase that no contact reproduces fails the test.

use taskframe::driver;
use taskframe::model::task::{ConstraintRow, Origin, Setpoint};
use taskframe::source::SourceFile;
use taskframe::syntax::{self, ast};

fn examples() -> Vec<(String, String)> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut v: Vec<(String, String)> = std::fs::read_dir(root.join("tasks"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "task"))
        .map(|p| {
            (
                p.display().to_string(),
                std::fs::read_to_string(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// A row as comparable data: kind, coefficients and setpoint (rounded so
/// that a pitch written in mm/rev and one generated in m/rad compare).
fn key(r: &ConstraintRow) -> String {
    // `+ 0.0` makes −0 (a rearranged `tz = -p * fz`) the 0 it equals
    let round = |x: f64| format!("{:.9e}", x + 0.0);
    let coef: Vec<String> = r.coef.iter().map(|c| round(*c)).collect();
    let sp = match &r.setpoint {
        Setpoint::Constant { value } => format!("= {}", round(*value)),
        Setpoint::Friction { mu, normal_axis } => {
            format!("friction {} of {normal_axis}", round(*mu))
        }
        other => format!("{other:?}"),
    };
    format!("{:?} [{}] {sp}", r.kind, coef.join(", "))
}

fn natural_rows(p: &taskframe::model::task::Phase) -> Vec<String> {
    let mut v: Vec<String> = p
        .motion
        .iter()
        .chain(&p.wrench)
        .filter(|r| r.origin == Origin::Natural)
        .map(key)
        .collect();
    v.sort();
    v
}

#[test]
fn natural_from_reproduces_every_examples_hand_written_constraints() {
    let mut reproduced = Vec::new();
    for (path, text) in examples() {
        let file = SourceFile::new(path.clone(), text.clone());
        let (tree, diags) = syntax::parse(&file);
        assert!(diags.is_empty(), "{path}");
        let a = driver::analyse(&file);
        for (ti, t) in tree.tasks.iter().enumerate() {
            let checked = a.tasks.iter().find(|c| c.name == t.name.name).unwrap();
            let envs: Vec<&str> = t
                .decls
                .iter()
                .filter(|d| d.kind == ast::DeclKind::Environment)
                .filter_map(|d| d.name.as_ref().map(|n| n.name.as_str()))
                .collect();
            for (pi, ph) in t.phases.iter().enumerate() {
                let [block] = ph.natural.as_slice() else {
                    continue;
                };
                if block.free.is_some() || block.from.is_some() {
                    continue;
                }
                let want = natural_rows(&checked.phases[pi]);
                let mut found = None;
                'search: for env in &envs {
                    for spec in [env.to_string(), format!("{env}.face")] {
                        let mut edited = text.clone();
                        edited.replace_range(
                            block.span.start..block.span.end,
                            &format!("natural from {spec}"),
                        );
                        let f = SourceFile::new(format!("{path} ({spec})"), edited);
                        let b = driver::analyse(&f);
                        let Some(task) = b.tasks.iter().find(|c| c.name == t.name.name) else {
                            continue;
                        };
                        if natural_rows(&task.phases[pi]) == want {
                            found = Some(spec);
                            break 'search;
                        }
                    }
                }
                let spec = found.unwrap_or_else(|| {
                    panic!(
                        "{path}: task {ti} phase `{}`: no `natural from` reproduces {want:#?}",
                        ph.name.name
                    )
                });
                reproduced.push(format!("{path}: {} <- natural from {spec}", ph.name.name));
            }
        }
    }
    // every kind of contact the examples have: faces, a bore, threads, grips
    for needle in [
        "from hole",
        "from screw",
        "from crank",
        "from door",
        "from drawer",
        "from board",
        "from wave",
        "from wall",
        "from table",
    ] {
        assert!(
            reproduced.iter().any(|r| r.contains(needle)),
            "no example phase is `{needle}`: {reproduced:#?}"
        );
    }
    eprintln!("{}", reproduced.join("\n"));
}
