//! The invariants of ARCHITECTURE.md that the source text can show: which
//! module may use which crate, which may print, and that the layers below the
//! phases import none of them.

use std::path::{Path, PathBuf};

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// (path relative to `src/`, its code with comments and unit tests removed).
fn code() -> Vec<(String, String)> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            let code: String = text
                .lines()
                .map(|l| match l.find("//") {
                    Some(i) => &l[..i],
                    None => l,
                })
                .collect::<Vec<_>>()
                .join("\n");
            let code = match code.find("#[cfg(test)]\nmod tests") {
                Some(i) => code[..i].to_string(),
                None => code,
            };
            let rel = p
                .strip_prefix(&src)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            (rel, code)
        })
        .collect()
}

fn offenders(allowed: impl Fn(&str) -> bool, needles: &[&str]) -> Vec<String> {
    code()
        .into_iter()
        .filter(|(rel, _)| !allowed(rel))
        .filter_map(|(rel, c)| {
            let hits: Vec<&str> = needles.iter().copied().filter(|n| c.contains(n)).collect();
            (!hits.is_empty()).then(|| format!("{rel}: {}", hits.join(", ")))
        })
        .collect()
}

#[test]
fn the_layers_below_the_phases_import_no_phase() {
    let phases = [
        "crate::syntax",
        "crate::analysis",
        "crate::compile",
        "crate::bias",
        "crate::sim",
        "crate::batch",
        "crate::falsify",
        "crate::cli",
        "crate::driver",
        "crate::overrides",
    ];
    let below = |rel: &str| {
        rel.starts_with("model/")
            || rel.starts_with("kernel/")
            || rel.starts_with("dynamics/")
            || [
                "source.rs",
                "rules.rs",
                "diagnostic.rs",
                "qp.rs",
                "parallel.rs",
            ]
            .contains(&rel)
    };
    let bad = offenders(|rel| !below(rel), &phases);
    assert!(bad.is_empty(), "{bad:#?}");
}

#[test]
fn each_foreign_parser_and_solver_stays_in_its_module() {
    let bad = offenders(|rel| rel.starts_with("syntax/"), &["pest::", "pest_derive"]);
    assert!(bad.is_empty(), "pest outside syntax/: {bad:#?}");
    let bad = offenders(|rel| rel == "qp.rs", &["clarabel"]);
    assert!(bad.is_empty(), "clarabel outside qp.rs: {bad:#?}");
    let bad = offenders(|rel| rel == "yaml.rs", &["serde_saphyr"]);
    assert!(bad.is_empty(), "serde-saphyr outside yaml.rs: {bad:#?}");
    let bad = offenders(
        |rel| rel == "mcap.rs",
        &[
            "mcap::records",
            "mcap::write",
            "mcap::Writer",
            "mcap::WriteOptions",
            "mcap::McapError",
        ],
    );
    assert!(bad.is_empty(), "the mcap crate outside mcap.rs: {bad:#?}");
    let bad = offenders(|rel| rel.starts_with("lsp/"), &["lsp_server", "lsp_types"]);
    assert!(bad.is_empty(), "the LSP crates outside lsp/: {bad:#?}");
    // a robot description is read (XML, then URDF) in one module
    let bad = offenders(|rel| rel == "dynamics/urdf.rs", &["urdf_rs", "roxmltree"]);
    assert!(
        bad.is_empty(),
        "urdf-rs or roxmltree outside dynamics/urdf.rs: {bad:#?}"
    );
    // one walk of folders, one bounded reader
    let bad = offenders(|rel| rel == "files.rs", &["walkdir"]);
    assert!(bad.is_empty(), "walkdir outside files.rs: {bad:#?}");
    // the allocator is the binary's choice: the library sets none
    let bad = offenders(|rel| rel == "main.rs", &["mimalloc", "global_allocator"]);
    assert!(bad.is_empty(), "an allocator outside main.rs: {bad:#?}");
}

#[test]
fn only_the_command_line_prints() {
    let bad = offenders(
        |rel| rel.starts_with("cli/") || rel == "main.rs",
        &["println!", "eprintln!", "print!(", "eprint!(", "dbg!("],
    );
    assert!(bad.is_empty(), "{bad:#?}");
}

#[test]
fn library_code_returns_typed_errors() {
    let bad = offenders(|rel| rel == "main.rs", &["Result<(), String>", ", String>"]);
    assert!(bad.is_empty(), "{bad:#?}");
}
