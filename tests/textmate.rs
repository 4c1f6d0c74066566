//! The TextMate grammar (`editors/taskframe.tmLanguage.json`) against the
//! parser: every example task and lint fixture is tokenized by VS Code's
//! own engine (vscode-textmate with oniguruma, `editors/test/tokenize.mjs`,
//! run with Node) and each keyword, number, unit, string, comment and
//! property key the parse tree finds must carry the matching scope.
//!
//! Needs Node.js and `npm ci` in `editors/test` (`.ci/run` does both); the
//! test fails and says so without them.

mod support;

use std::process::Command;

#[test]
fn the_textmate_grammar_scopes_what_the_parser_finds() {
    let root = support::root();
    let test_dir = root.join("editors/test");
    assert!(
        test_dir.join("node_modules/vscode-textmate").is_dir(),
        "run `npm ci` in editors/test (Node.js and the npm registry), as .ci/run does"
    );
    let out = support::tmp();
    let mut files: Vec<std::path::PathBuf> = Vec::new();
    for dir in ["tasks", "tests/fixtures/lint", "tests/negative"] {
        let mut v: Vec<_> = std::fs::read_dir(root.join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "task"))
            .collect();
        v.sort();
        files.extend(v);
    }
    let mut parsed = 0;
    for (i, f) in files.iter().enumerate() {
        let text = std::fs::read_to_string(f).unwrap();
        // the grammar is checked against parse trees: a fixture that does
        // not parse has only its lexical tokens
        if !taskframe::syntax::pest_only(&text) {
            continue;
        }
        parsed += 1;
        let tokens: Vec<serde_json::Value> = taskframe::syntax::tokens::tokens(&text)
            .into_iter()
            .map(|t| {
                let line = text[..t.span.start].matches('\n').count();
                let start = text[..t.span.start].rfind('\n').map_or(0, |i| i + 1);
                let col = text[start..t.span.start].encode_utf16().count();
                let len = text[t.span.start..t.span.end].encode_utf16().count();
                serde_json::json!({
                    "line": line, "col": col, "len": len, "kind": format!("{:?}", t.kind)
                })
            })
            .collect();
        let name = format!("{i:03}_{}.json", f.file_stem().unwrap().to_string_lossy());
        std::fs::write(
            out.path().join(name),
            serde_json::json!({ "text": text, "tokens": tokens }).to_string(),
        )
        .unwrap();
    }
    assert!(parsed > 100, "{parsed} files parsed");
    let node = Command::new("node")
        .arg(test_dir.join("tokenize.mjs"))
        .arg(out.path())
        .output()
        .expect("Node.js runs editors/test/tokenize.mjs");
    let stdout = String::from_utf8_lossy(&node.stdout);
    assert!(
        node.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&node.stderr)
    );
    assert!(stdout.starts_with("ok: "), "{stdout}");
}

#[test]
fn the_vscode_extension_starts_the_server_with_this_grammar() {
    let root = support::root();
    let read = |p: &str| std::fs::read_to_string(root.join(p)).unwrap();
    let manifest: serde_json::Value =
        serde_json::from_str(&read("editors/vscode/package.json")).unwrap();
    let grammar: serde_json::Value =
        serde_json::from_str(&read("editors/taskframe.tmLanguage.json")).unwrap();
    let c = &manifest["contributes"];
    assert_eq!(c["languages"][0]["id"], "taskframe");
    assert_eq!(c["languages"][0]["extensions"][0], ".task");
    assert_eq!(c["grammars"][0]["scopeName"], grammar["scopeName"]);
    assert_eq!(c["grammars"][0]["path"], "./taskframe.tmLanguage.json");
    // the grammar is copied in from editors/ when the extension is packaged
    assert!(
        manifest["scripts"]["vscode:prepublish"]
            .as_str()
            .unwrap()
            .contains("'../taskframe.tmLanguage.json', 'taskframe.tmLanguage.json'")
    );
    let js = read("editors/vscode/extension.js");
    assert!(js.contains("args: [\"lsp\"]"));
    // and `taskframe lsp` is a command
    let help = support::cli(&["lsp", "--help"], 0);
    assert!(support::text(&help.stdout).contains("language server"));
}
