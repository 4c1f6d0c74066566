//! Every lint rule fires on its fixture (`tests/fixtures/lint/tfNNNN_*.task`)
//! with a span and a help line; the full rendered output is a snapshot.

mod support;

use std::path::Path;
use taskframe::analysis::Analysis;
use taskframe::{diagnostic, driver, rules, source::SourceFile};

fn check(path: &Path) -> (SourceFile, Analysis) {
    let rel = path
        .strip_prefix(support::root())
        .unwrap_or(path)
        .display()
        .to_string();
    let file = support::read(&rel);
    let a = driver::lint(&file);
    (file, a)
}

/// Every diagnostic rendered as a person sees it (no colour).
fn rendered(file: &SourceFile, a: &Analysis) -> String {
    let all: Vec<String> = a
        .diagnostics
        .iter()
        .map(|d| diagnostic::render(file, d, false))
        .collect();
    all.join("\n\n")
}

#[test]
fn fixtures_render_as_snapshots() {
    insta::glob!("fixtures/lint/*.task", |path| {
        let (file, a) = check(path);
        insta::assert_snapshot!(rendered(&file, &a));
    });
}

#[test]
fn each_fixture_triggers_the_rule_it_is_named_after() {
    let dir = support::root().join("tests/fixtures/lint");
    let mut covered = std::collections::BTreeSet::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let (_, a) = check(&path);
        assert!(!a.diagnostics.is_empty(), "{name}: no diagnostics");
        for d in &a.diagnostics {
            assert!(d.help.is_some(), "{name}: {} has no help line", d.code.0);
            assert!(d.span.end >= d.span.start);
        }
        let Some(code) = name.split('_').next().filter(|c| c.starts_with("tf")) else {
            continue;
        };
        let code = code.to_ascii_uppercase();
        assert!(
            a.diagnostics.iter().any(|d| d.code.0 == code),
            "{name}: expected {code}, got {:?}",
            a.diagnostics.iter().map(|d| d.code.0).collect::<Vec<_>>()
        );
        covered.insert(code);
    }
    // the export rules have theirs in tests/fixtures/export (tests/export.rs)
    for r in rules::RULES
        .iter()
        .filter(|r| !rules::EXPORT.contains(&r.code))
    {
        assert!(
            covered.contains(r.code.0),
            "rule {} ({}) has no fixture",
            r.code.0,
            r.name
        );
    }
}

#[test]
fn analysis_reports_every_error_in_one_pass() {
    let (_, a) = check(&support::root().join("tests/fixtures/lint/many_errors_in_one_pass.task"));
    let codes: Vec<&str> = a.diagnostics.iter().map(|d| d.code.0).collect();
    for c in ["TF0101", "TF0401", "TF0201"] {
        assert!(codes.contains(&c), "{codes:?}");
    }
}

#[test]
fn clean_fixtures_have_no_diagnostics() {
    insta::glob!("fixtures/ok/*.task", |path| {
        let (file, a) = check(path);
        assert!(a.diagnostics.is_empty(), "{}", rendered(&file, &a));
        assert_eq!(a.tasks.len(), 1);
    });
}

#[test]
fn the_docs_list_every_rule() {
    let docs = std::fs::read_to_string(support::root().join("docs/lint-rules.md")).unwrap();
    for r in rules::RULES {
        let row = format!("| {} | {} |", r.code.0, r.name);
        assert!(
            docs.contains(&row),
            "docs/lint-rules.md's rule table lacks `{row}`"
        );
    }
}

#[test]
fn a_conjunctive_abort_is_not_a_force_limit() {
    // `|fx| > 15 N and t > 1 s` aborts only after 1 s, so a 20 N guard can fire first
    let text = support::read("tests/fixtures/lint/tf0405_guard_above_abort.task")
        .text
        .replace(
            "abort when |fx| > 15 N",
            "abort when |fx| > 15 N and t > 1 s",
        );
    let a = driver::analyse(&SourceFile::new("conjunctive.task", text.clone()));
    assert!(
        a.diagnostics
            .iter()
            .all(|d| d.code != rules::GUARD_NEVER_FIRES),
        "{:?}",
        a.diagnostics
    );
    // while either branch of an `or` is a limit on its own
    let text = text.replace(
        "abort when |fx| > 15 N and t > 1 s",
        "abort when t > 9 s or |fx| > 15 N",
    );
    let a = driver::analyse(&SourceFile::new("disjunctive.task", text));
    assert!(
        a.diagnostics
            .iter()
            .any(|d| d.code == rules::GUARD_NEVER_FIRES),
        "{:?}",
        a.diagnostics
    );
}
