//! The ROS sequencer's decision logic (`ros/taskframe_sequencer`, Python)
//! against taskframe's own phase machine: for every example that exports to
//! a ROS target, the sequence file drives the sequencer's machine through
//! the trace of `taskframe run`, and the phases it enters, with their times,
//! are the ones taskframe entered. The machine reads each tick's signals in
//! its own phase's frame from the sequence's frames, so a wrong frame,
//! condition, dwell or precedence in either shows. The joints it reads
//! (`drawer.travel`) are computed from the TCP with the sequence's geometry
//! as well, and must stay within the grip's give of the part's.
//! `tests/fixtures/sequencer/` adds what the examples leave out (their
//! frames are symmetric rotations, their guards have no dwell): with the
//! machine reading positions through Rᵀ's transpose, or ignoring a dwell,
//! this test fails on it.
//!
//! Needs Python 3 (the standard library; `.ci/run` installs it where
//! missing); the test fails and says so without it.

mod support;

use std::process::Command;
use taskframe::export::Target;

/// `python -B ARGS…`'s standard output, a JSON value; `what` names the
/// run when it fails.
fn python_json(python: &str, args: &[&std::ffi::OsStr], what: &str) -> serde_json::Value {
    let out = Command::new(python).arg("-B").args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{what}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// An export's sequence file, as JSON (the machine's test input).
fn sequence_json(ex: &taskframe::driver::Exported) -> serde_json::Value {
    let seq = ex
        .files
        .iter()
        .find(|f| f.name.ends_with("_sequence.yaml"))
        .unwrap();
    serde_saphyr::from_str(&seq.text).unwrap()
}

#[test]
fn the_sequencer_enters_the_phases_taskframe_enters() {
    let root = support::root();
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    assert!(
        Command::new(&python)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success()),
        "tests/sequencer.rs runs the sequencer's machine in Python 3: install it (`apt-get install python3`, as .ci/run does) or set PYTHON"
    );
    let replay = root.join("ros/taskframe_sequencer/test/replay.py");
    let dir = support::tmp();
    // the examples, and a fixture with what they leave out: a frame whose
    // rotation is not its own transpose, a guard with a dwell
    let mut paths: Vec<_> = ["tasks", "tests/fixtures/sequencer"]
        .iter()
        .flat_map(|d| std::fs::read_dir(root.join(d)).unwrap())
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "task"))
        .collect();
    paths.sort();
    let mut checked = Vec::new();
    let mut multi_phase = 0;
    for path in paths {
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let file = taskframe::source::SourceFile::new(
            path.to_string_lossy(),
            std::fs::read_to_string(&path).unwrap(),
        );
        if taskframe::driver::prepare(&file, None, &[]).is_err() {
            continue;
        }
        for target in [Target::Ros2Admittance, Target::CartesianControllers] {
            let ex =
                taskframe::driver::export(&file, None, &[], target, &Default::default()).unwrap();
            if ex.refused() {
                continue;
            }
            let value = sequence_json(&ex);
            if value["phases"]
                .as_array()
                .unwrap()
                .iter()
                .any(|p| p.get("path").is_some())
            {
                continue; // a path's reference is not the machine's business
            }
            let seq_path = dir.path().join(format!("{name}@{}.json", target.name()));
            std::fs::write(&seq_path, value.to_string()).unwrap();
            let trace = dir.path().join(format!("{name}.csv"));
            if !trace.exists() {
                support::tf()
                    .args(["run", path.to_str().unwrap(), "--trace"])
                    .arg(&trace)
                    .output()
                    .unwrap();
            }
            let got = python_json(
                &python,
                &[replay.as_os_str(), seq_path.as_os_str(), trace.as_os_str()],
                &format!("{name}@{}", target.name()),
            );
            // taskframe's entries: the trace's phase column where it changes
            let text = std::fs::read_to_string(&trace).unwrap();
            let mut entries: Vec<(String, f64)> = Vec::new();
            for line in text.lines().skip(1) {
                let mut cells = line.split(',');
                let t: f64 = cells.next().unwrap().parse().unwrap();
                let phase = cells.next().unwrap();
                if entries.last().is_none_or(|(p, _)| p != phase) {
                    entries.push((phase.to_string(), t));
                }
            }
            let theirs: Vec<(String, f64)> = got["entries"]
                .as_array()
                .unwrap()
                .iter()
                .map(|e| (e[0].as_str().unwrap().to_string(), e[1].as_f64().unwrap()))
                .collect();
            assert_eq!(theirs, entries, "{name}@{}", target.name());
            // the trace ends at the tick before the run's ending: the
            // sequencer has not ended either
            assert_eq!(got["ending"], "running", "{name}@{}: {got}", target.name());
            for (joint, gap) in got["joint_gap"].as_object().unwrap() {
                let gap = gap.as_f64().unwrap();
                assert!(
                    gap < 2e-3,
                    "{name}: `{joint}` from the TCP is {gap} m off the part's"
                );
            }
            if entries.len() > 1 {
                multi_phase += 1;
            }
            checked.push(format!("{name}@{}", target.name()));
        }
    }
    assert!(checked.len() >= 10, "only {checked:?}");
    // the node (rclpy, not importable here) at least compiles
    let node = root.join("ros/taskframe_sequencer/taskframe_sequencer/node.py");
    let out = Command::new(&python)
        .args(["-c", "import py_compile, sys; py_compile.compile(sys.argv[1], cfile=sys.argv[2], doraise=True)"])
        .arg(&node)
        .arg(dir.path().join("node.pyc"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        multi_phase >= 4,
        "only {multi_phase} multi-phase sequences in {checked:?}"
    );
}

/// The sequencer's release (`machine.Release`, what the node publishes
/// after `done` before it stops) is the documented one: on force_1dof's
/// sequence the reference ramps linearly from the phase's wrench to zero
/// over the release's duration, and the controller may be switched once
/// the ramp is over and the pushed axis reads at most the threshold, or
/// when the wait has run out, not before.
#[test]
fn the_sequencer_lets_go_as_the_release_says() {
    let root = support::root();
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let file = support::read("tasks/force_1dof.task");
    let ex = taskframe::driver::export(
        &file,
        None,
        &[],
        Target::Ros2Admittance,
        &Default::default(),
    )
    .unwrap();
    let value = sequence_json(&ex);
    let phase = &value["phases"][0];
    let (w, rel) = (phase["wrench"].clone(), phase["release"].clone());
    let (d, settle, thr) = (
        rel["duration"].as_f64().unwrap(),
        rel["settle"].as_f64().unwrap(),
        rel["threshold"].as_f64().unwrap(),
    );
    let wz = w[2].as_f64().unwrap();
    assert!(wz != 0.0 && thr > 0.0);
    let dir = support::tmp();
    let seq_path = dir.path().join("force_1dof.json");
    std::fs::write(&seq_path, value.to_string()).unwrap();
    let script = r#"
import json, sys
sys.path.insert(0, sys.argv[1])
from taskframe_sequencer import machine
seq = machine.Sequence(json.load(open(sys.argv[2])))
r = seq.phases[0].release
d, s, thr = r.duration, r.settle, r.threshold
reading = lambda fz: [0, 0, fz, 0, 0, 0]
print(json.dumps({
    "wrench": [r.wrench_at(t)[2] for t in (0.0, 0.25 * d, 0.5 * d, d, 2 * d)],
    "let_go": [
        r.let_go(0.5 * d, reading(0.0)),
        r.let_go(d, reading(0.5 * thr)),
        r.let_go(d, reading(-0.5 * thr)),
        r.let_go(d, reading(2 * thr)),
        r.let_go(d + 0.5 * s, reading(2 * thr)),
        r.let_go(d + s, reading(2 * thr)),
    ],
}))
"#;
    let package = root.join("ros/taskframe_sequencer");
    let got = python_json(
        &python,
        &[
            "-c".as_ref(),
            script.as_ref(),
            package.as_os_str(),
            seq_path.as_os_str(),
        ],
        "the release",
    );
    let expected = [wz, 0.75 * wz, 0.5 * wz, 0.0, 0.0];
    for (g, e) in got["wrench"].as_array().unwrap().iter().zip(expected) {
        assert!((g.as_f64().unwrap() - e).abs() < 1e-12, "{got}");
    }
    let let_go: Vec<bool> = got["let_go"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b.as_bool().unwrap())
        .collect();
    assert_eq!(let_go, [false, true, true, false, false, true], "{got}");
    assert!(d > 0.0 && settle > 0.0);
}
