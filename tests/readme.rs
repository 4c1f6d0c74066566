//! The README's quick start and tutorial, run as a new user would and
//! checked against what the README says they print.
//!
//! In the sections "Quick start" and "Five-minute tutorial": a fenced block
//! after `<!-- file: NAME -->` is written to NAME; every line of a `sh`
//! block is run with `sh -c` (`cargo run --release --` read as
//! `taskframe`, the binary under test first on PATH; `cargo test` itself is
//! skipped), and must exit with the code its `# exit N` comment gives (0
//! without one); every line of a `text` block after `<!-- output -->` must
//! be part of a line the command before it printed. Commands run in a
//! scratch directory that links the checkout's `tasks/`, `tests/` and
//! `robots/`.

mod support;

use std::path::Path;
use std::process::Command;

struct Ran {
    command: String,
    output: String,
}

fn section<'a>(readme: &'a str, heading: &str) -> &'a str {
    let start = readme
        .find(&format!("\n## {heading}\n"))
        .unwrap_or_else(|| panic!("README has no section `{heading}`"));
    let rest = &readme[start + 1..];
    let end = rest[3..].find("\n## ").map_or(rest.len(), |e| e + 4);
    &rest[..end]
}

/// Run one section's blocks in `dir`; the commands run, with their output.
fn run_section(text: &str, dir: &Path, path: &str) -> Vec<Ran> {
    let mut ran: Vec<Ran> = Vec::new();
    let mut lines = text.lines().peekable();
    let mut marker: Option<String> = None;
    while let Some(line) = lines.next() {
        if let Some(m) = line
            .strip_prefix("<!-- ")
            .and_then(|l| l.strip_suffix(" -->"))
        {
            marker = Some(m.to_string());
            continue;
        }
        let Some(lang) = line.strip_prefix("```") else {
            if !line.trim().is_empty() {
                marker = None;
            }
            continue;
        };
        let mut body = Vec::new();
        for l in lines.by_ref() {
            if l.starts_with("```") {
                break;
            }
            body.push(l);
        }
        match (marker.take().as_deref(), lang) {
            (Some(m), _) if m.starts_with("file: ") => {
                let name = &m["file: ".len()..];
                std::fs::write(dir.join(name), body.join("\n") + "\n").unwrap();
            }
            (Some("output"), _) => {
                let last = ran.last().expect("an output block follows a command");
                for want in body.iter().map(|l| l.trim_end()).filter(|l| !l.is_empty()) {
                    assert!(
                        last.output.lines().any(|got| got.contains(want)),
                        "the README says `{}` prints\n  {want}\nbut it printed:\n{}",
                        last.command,
                        last.output
                    );
                }
            }
            (_, "sh") => {
                for l in body {
                    let (cmd, comment) = l.split_once('#').unwrap_or((l, ""));
                    let cmd = cmd.trim().replace("cargo run --release --", "taskframe");
                    if cmd.is_empty() || cmd.starts_with("cargo test") {
                        continue;
                    }
                    let code: i32 = comment
                        .trim()
                        .strip_prefix("exit ")
                        .map_or(0, |c| c.trim().parse().unwrap());
                    let out = Command::new("sh")
                        .arg("-c")
                        .arg(&cmd)
                        .current_dir(dir)
                        .env("PATH", path)
                        .env("NO_COLOR", "1")
                        .output()
                        .unwrap();
                    let output = format!(
                        "{}{}",
                        String::from_utf8_lossy(&out.stdout),
                        String::from_utf8_lossy(&out.stderr)
                    );
                    assert_eq!(
                        out.status.code(),
                        Some(code),
                        "README command `{cmd}`:\n{output}"
                    );
                    ran.push(Ran {
                        command: cmd,
                        output,
                    });
                }
            }
            _ => {}
        }
    }
    ran
}

#[test]
fn the_quick_start_and_the_tutorial_do_what_the_readme_says() {
    let root = support::root();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let bin = assert_cmd::cargo::cargo_bin("taskframe");
    let path = format!(
        "{}:{}",
        bin.parent().unwrap().display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let dir = support::tmp();
    for d in ["tasks", "tests", "robots"] {
        std::os::unix::fs::symlink(root.join(d), dir.path().join(d)).unwrap();
    }
    let quick = run_section(section(&readme, "Quick start"), dir.path(), &path);
    assert_eq!(quick.len(), 5, "the quick start's commands");
    let tutorial = run_section(section(&readme, "Five-minute tutorial"), dir.path(), &path);
    assert_eq!(tutorial.len(), 8, "the tutorial's commands");
    // what the tutorial says it leaves behind
    for f in [
        "press.svg",
        "press.html",
        "press.json",
        "blackboard.csv",
        "blackboard.svg",
    ] {
        assert!(dir.path().join(f).is_file(), "{f}");
    }
}
