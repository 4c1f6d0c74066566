//! Issue 14 (hardening): one regression test per defect a hostile user or a
//! fuzzer found, each failing before its fix. CLI behaviour is driven through
//! the binary, as a user meets it.

use assert_cmd::Command;
use std::path::Path;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn tf() -> Command {
    let mut c = Command::cargo_bin("taskframe").unwrap();
    c.current_dir(ROOT).env_remove("SLURM_ARRAY_TASK_ID");
    c.env_remove("JOB_COMPLETION_INDEX");
    c
}

fn out(args: &[&str]) -> std::process::Output {
    tf().args(args).output().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn p(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A manifest may name any path, but an error about a file that is not a
/// task file never quotes its content (`task: /etc/passwd` printed
/// "unexpected `root`").
#[test]
fn a_manifest_error_never_quotes_a_file_that_is_not_a_task() {
    let dir = tempfile::tempdir().unwrap();
    let secret = dir.path().join("secret.txt");
    std::fs::write(&secret, "hunter2-token rest of the line\n").unwrap();
    let m = dir.path().join("m.yaml");
    std::fs::write(&m, format!("cases:\n  - task: {}\n", secret.display())).unwrap();
    let o = out(&["batch", p(&m)]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("is not a task file"), "{err}");
    assert!(!err.contains("hunter2"), "{err}");
}
