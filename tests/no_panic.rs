//! No generated input makes any command exit with a panic status (101) or
//! die of a signal (issue 14): mutated task files, manifests, compiled
//! artifacts, robot descriptions and language-server message streams, and
//! argument vectors with extreme values, through every command of the
//! binary (`export` and `lsp` included). Exit statuses 0, 1 and 2 are the
//! only answers.
//! The seed is fixed so CI runs the same inputs; `PROPTEST_RNG_SEED=N`
//! explores others.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use std::path::Path;
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Run the binary with `stdin` as its input; the exit status as the shell sees it.
fn status(args: &[String], dir: &Path, stdin: &[u8]) -> Result<i32, String> {
    use std::io::Write;
    let bin = assert_cmd::cargo::cargo_bin("taskframe");
    let mut c = Command::new(bin);
    c.args(args)
        .current_dir(dir)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped());
    let mut child = c.spawn().map_err(|e| e.to_string())?;
    let mut input = child.stdin.take().expect("piped");
    let data = stdin.to_vec();
    // written on its own thread: a server that answers while it reads must not block us
    let writer = std::thread::spawn(move || {
        let _ = input.write_all(&data);
    });
    let out = child.wait_with_output().map_err(|e| e.to_string())?;
    let _ = writer.join();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        if let Some(sig) = out.status.signal() {
            return Err(format!("killed by signal {sig}: {err}"));
        }
    }
    match out.status.code() {
        Some(c @ 0..=2) => Ok(c),
        Some(c) => Err(format!("exit {c}: {err}")),
        None => Err(format!("no exit status: {err}")),
    }
}

/// One edit of a text: a cut, a byte flip, a splice of a token, a digit
/// string replaced by an extreme number.
#[derive(Clone, Debug)]
enum Edit {
    Cut(usize, usize),
    Flip(usize, u8),
    Splice(usize, usize),
    Number(usize, usize),
}

const TOKENS: &[&str] = &[
    "{",
    "}",
    "[",
    "]",
    "(",
    ")",
    ";",
    "\n",
    "=",
    ":",
    "- ",
    "\\\n",
    "é",
    "\u{1b}[31m",
    "\0",
    "1e308",
    "-1e308",
    "0",
    "-0",
    "NaN",
    "inf",
    "1/0",
    "99999999999999999999",
    "mm",
    "kHz",
    "N/m",
    "fz",
    "phase",
    "cases:",
    "task: x",
    "sweep:",
    "grid:",
    "\"",
    "'",
    "&a",
    "*a",
    "null",
    "true",
    "[]",
    "{}",
];

const NUMBERS: &[&str] = &[
    "0",
    "-1",
    "1e308",
    "1e-308",
    "18446744073709551616",
    "0.0",
    "1e999",
    "-0",
];

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), 1usize..40).prop_map(|(a, n)| Edit::Cut(a, n)),
        (any::<usize>(), any::<u8>()).prop_map(|(a, b)| Edit::Flip(a, b)),
        (any::<usize>(), 0..TOKENS.len()).prop_map(|(a, t)| Edit::Splice(a, t)),
        (any::<usize>(), 0..NUMBERS.len()).prop_map(|(a, t)| Edit::Number(a, t)),
    ]
}

fn apply(text: &str, edits: &[Edit]) -> Vec<u8> {
    let mut b = text.as_bytes().to_vec();
    for e in edits {
        let n = b.len().max(1);
        match *e {
            Edit::Cut(a, k) => {
                let a = a % n;
                let end = (a + k).min(b.len());
                if a < end {
                    b.drain(a..end);
                }
            }
            Edit::Flip(a, x) => {
                if !b.is_empty() {
                    let i = a % b.len();
                    b[i] = x;
                }
            }
            Edit::Splice(a, t) => {
                let i = a % n;
                let i = i.min(b.len());
                b.splice(i..i, TOKENS[t].bytes());
            }
            Edit::Number(a, t) => {
                // the next run of digits from a point is replaced
                let start = (a % n).min(b.len());
                if let Some(off) = b[start..].iter().position(u8::is_ascii_digit) {
                    let s = start + off;
                    let e = b[s..]
                        .iter()
                        .position(|c| !(c.is_ascii_digit() || *c == b'.'))
                        .map_or(b.len(), |k| s + k);
                    b.splice(s..e, NUMBERS[t].bytes());
                }
            }
        }
    }
    b
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(Path::new(ROOT).join(rel)).unwrap()
}

/// What a generated case puts in front of the binary.
#[derive(Clone, Debug)]
enum Input {
    Task(usize, Vec<Edit>),
    Manifest(usize, Vec<Edit>),
    Artifact(Vec<Edit>),
    Urdf(usize, Vec<Edit>),
    Lsp(Vec<Edit>),
    Args(Vec<usize>),
}

const ROBOTS: &[&str] = &["robots/ur5e.urdf", "tests/fixtures/urdf/base.urdf"];

/// A client's session, framed: what `Input::Lsp` mutates.
fn lsp_session() -> String {
    let text = serde_json::to_string(&read("tasks/ur5e_peg.task")).unwrap();
    [
        r#"{"jsonrpc":"2.0","id":1,"method":"initialize","params":{"capabilities":{}}}"#.to_string(),
        r#"{"jsonrpc":"2.0","method":"initialized","params":{}}"#.to_string(),
        format!(r#"{{"jsonrpc":"2.0","method":"textDocument/didOpen","params":{{"textDocument":{{"uri":"file:///w/tasks/p.task","languageId":"taskframe","version":1,"text":{text}}}}}}}"#),
        r#"{"jsonrpc":"2.0","id":2,"method":"textDocument/hover","params":{"textDocument":{"uri":"file:///w/tasks/p.task"},"position":{"line":12,"character":8}}}"#.to_string(),
        r#"{"jsonrpc":"2.0","id":3,"method":"textDocument/rename","params":{"textDocument":{"uri":"file:///w/tasks/p.task"},"position":{"line":12,"character":16},"newName":"x"}}"#.to_string(),
        r#"{"jsonrpc":"2.0","id":4,"method":"shutdown"}"#.to_string(),
        r#"{"jsonrpc":"2.0","method":"exit"}"#.to_string(),
    ]
    .iter()
    .map(|b| format!("Content-Length: {}\r\n\r\n{b}", b.len()))
    .collect()
}

const TASKS: &[&str] = &[
    "tasks/force_1dof.task",
    "tasks/peg_insertion.task",
    "tasks/screw_driving.task",
    "tasks/surface_following.task",
    "tasks/crank.task",
    "tasks/deburring.task",
];

const MANIFESTS: &[&str] = &[
    "tasks/force_robustness.yaml",
    "tasks/peg_sweep.yaml",
    "tests/fixtures/batch/replay.yaml",
];

/// Arguments a user might give, extreme values included.
const ARGS: &[&str] = &[
    "--jobs",
    "0",
    "100000",
    "--seed",
    "18446744073709551615",
    "--case-timeout",
    "1e-300",
    "inf",
    "NaN",
    "-1",
    "--max-steps",
    "0",
    "1e30",
    "--timeout",
    "1e308",
    "--shard",
    "0/0",
    "3/2",
    "auto",
    "--shard-count",
    "--set",
    "plant.mass=0 kg",
    "control.rate=1e308 kHz",
    "x.y[99999999999]=1",
    "phase..timeout=1 s",
    "--task",
    "",
    "--format",
    "yaml",
    "--replay",
    "f.task",
    "m.yaml",
    "a.json",
    "--trace",
    "/dev/null",
    "--deny",
    "warnings",
    "--explain",
];

fn input() -> impl Strategy<Value = Input> {
    prop_oneof![
        (0..TASKS.len(), prop::collection::vec(edit(), 1..4)).prop_map(|(f, e)| Input::Task(f, e)),
        (0..MANIFESTS.len(), prop::collection::vec(edit(), 1..4))
            .prop_map(|(f, e)| Input::Manifest(f, e)),
        prop::collection::vec(edit(), 1..4).prop_map(Input::Artifact),
        (0..ROBOTS.len(), prop::collection::vec(edit(), 1..4)).prop_map(|(f, e)| Input::Urdf(f, e)),
        prop::collection::vec(edit(), 1..4).prop_map(Input::Lsp),
        prop::collection::vec(0..ARGS.len(), 0..6).prop_map(Input::Args),
    ]
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

proptest! {
    #![proptest_config(Config {
        cases: 64,
        failure_persistence: None,
        rng_seed: std::env::var("PROPTEST_RNG_SEED")
            .ok()
            .and_then(|s| s.parse().ok())
            .map_or(RngSeed::Fixed(14), RngSeed::Fixed),
        ..Config::default()
    })]
    #[test]
    fn no_input_makes_a_command_panic_or_die_of_a_signal(inp in input()) {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        // a task, a manifest naming it and an artifact, for every case
        std::fs::write(d.join("f.task"), read("tasks/force_1dof.task")).unwrap();
        std::fs::write(d.join("m.yaml"), "cases:\n  - task: f.task\n").unwrap();
        let art = Command::new(assert_cmd::cargo::cargo_bin("taskframe"))
            .args(["compile", "f.task"])
            .current_dir(d)
            .output()
            .unwrap()
            .stdout;
        std::fs::write(d.join("a.json"), &art).unwrap();
        let limits = strings(&["--max-steps", "2e6", "--timeout", "20"]);
        let batch_limits = strings(&["--max-steps", "2e6", "--case-timeout", "20"]);
        let mut stdin = Vec::new();
        let runs: Vec<Vec<String>> = match &inp {
            Input::Task(f, edits) => {
                let name = format!("t{f}.task");
                std::fs::write(d.join(&name), apply(&read(TASKS[*f]), edits)).unwrap();
                vec![
                    strings(&["lint", &name]),
                    strings(&["compile", &name, "--explain"]),
                    [strings(&["run", &name]), limits.clone()].concat(),
                    [strings(&["batch", &name]), batch_limits.clone()].concat(),
                    strings(&["export", &name, "--target", "urscript", "-o", "o.script"]),
                    strings(&["export", &name, "--target", "ros2-admittance", "-o", "out"]),
                    strings(&["export", &name, "--target", "rapid"]),
                ]
            }
            Input::Urdf(f, edits) => {
                // the fixtures' two-joint task on the mutated base arm; the
                // UR5e's own task on the mutated UR5e
                let (task, robot) = if *f == 0 {
                    (read("tasks/ur5e_peg.task").replace("../robots/ur5e.urdf", "robot.urdf"), 0)
                } else {
                    (read("tests/fixtures/urdf/arm.task"), 1)
                };
                std::fs::write(d.join("robot.urdf"), apply(&read(ROBOTS[robot]), edits)).unwrap();
                std::fs::write(d.join("u.task"), task).unwrap();
                vec![
                    strings(&["lint", "u.task"]),
                    strings(&["compile", "u.task"]),
                    [strings(&["run", "u.task"]), limits.clone()].concat(),
                    strings(&["export", "u.task", "--target", "urscript"]),
                    strings(&["export", "u.task", "--target", "cartesian-controllers", "-o", "out"]),
                ]
            }
            Input::Lsp(edits) => {
                stdin = apply(&lsp_session(), edits);
                vec![strings(&["lsp"])]
            }
            Input::Manifest(f, edits) => {
                // the manifest's tasks are found beside it
                for t in std::fs::read_dir(Path::new(ROOT).join("tasks")).unwrap() {
                    let t = t.unwrap().path();
                    if t.extension().is_some_and(|x| x == "task") {
                        std::fs::copy(&t, d.join(t.file_name().unwrap())).unwrap();
                    }
                }
                let text = read(MANIFESTS[*f]).replace("../tasks/", "").replace("../../tasks/", "");
                std::fs::write(d.join("g.yaml"), apply(&text, edits)).unwrap();
                vec![[strings(&["batch", "g.yaml", "--shard", "1/50"]), batch_limits.clone()].concat()]
            }
            Input::Artifact(edits) => {
                let text = String::from_utf8_lossy(&art).into_owned();
                std::fs::write(d.join("b.json"), apply(&text, edits)).unwrap();
                vec![[strings(&["run", "b.json"]), limits.clone()].concat()]
            }
            Input::Args(picks) => {
                let rest: Vec<String> = picks.iter().map(|i| ARGS[*i].to_string()).collect();
                ["lint", "compile", "run", "batch", "explain"]
                    .iter()
                    .map(|cmd| {
                        let target = match *cmd {
                            "batch" => "m.yaml",
                            "explain" => "TF0201",
                            _ => "f.task",
                        };
                        [strings(&[cmd, target]), rest.clone()].concat()
                    })
                    .collect()
            }
        };
        for args in runs {
            if let Err(why) = status(&args, d, &stdin) {
                prop_assert!(false, "taskframe {}: {why}\ninput: {inp:?}", args.join(" "));
            }
        }
    }
}
