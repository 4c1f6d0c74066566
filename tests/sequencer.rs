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
            let seq = ex
                .files
                .iter()
                .find(|f| f.name.ends_with("_sequence.yaml"))
                .unwrap();
            let value: serde_json::Value = serde_saphyr::from_str(&seq.text).unwrap();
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
            let out = Command::new(&python)
                .arg("-B")
                .arg(&replay)
                .arg(&seq_path)
                .arg(&trace)
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{name}@{}: {}",
                target.name(),
                String::from_utf8_lossy(&out.stderr)
            );
            let got: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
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
