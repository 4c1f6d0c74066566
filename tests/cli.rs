//! The `taskframe` binary: exit codes, the JSON diagnostic schema, `explain`,
//! `compile -o` and bad input of every kind.

mod support;

use std::path::Path;
use support::{cli as run, json, tf};

/// Every example lints without an error; the stall demonstration warns that
/// it is planned at the singularity (TF0508), which is its point.
#[test]
fn lint_examples_exits_zero() {
    tf().args(["lint", "tasks/"])
        .assert()
        .success()
        .stderr(predicates::str::contains(
            "17 files checked: 0 errors, 1 warning",
        ));
}

#[test]
fn lint_errors_exit_one_with_rustc_style_output() {
    let out = run(
        &[
            "lint",
            "--color",
            "never",
            "tests/fixtures/lint/tf0201_screw_vz_and_wz.task",
        ],
        1,
    )
    .stderr;
    let text = String::from_utf8(out).unwrap();
    assert!(
        text.contains("error[TF0201]: motion along `wz` is fixed twice"),
        "{text}"
    );
    assert!(
        text.contains("--> tests/fixtures/lint/tf0201_screw_vz_and_wz.task:9:64"),
        "{text}"
    );
    assert!(text.contains("= help:"), "{text}");
}

#[test]
fn json_diagnostics_follow_the_schema() {
    let out = run(
        &[
            "lint",
            "--format",
            "json",
            "tests/fixtures/lint/tf0201_natural_and_commanded.task",
        ],
        1,
    )
    .stdout;
    let v = json(&out);
    let arr = v.as_array().unwrap();
    assert_eq!(arr.len(), 1);
    let d = &arr[0];
    for key in [
        "file",
        "code",
        "severity",
        "message",
        "line",
        "column",
        "end_line",
        "end_column",
        "labels",
        "help",
    ] {
        assert!(d.get(key).is_some(), "missing {key}: {d}");
    }
    assert_eq!(d["code"], "TF0201");
    assert_eq!(d["severity"], "error");
    assert_eq!(
        (d["line"].as_u64(), d["column"].as_u64()),
        (Some(16), Some(41))
    );
    assert_eq!(
        (d["end_line"].as_u64(), d["end_column"].as_u64()),
        (Some(16), Some(53))
    );
    let labels = d["labels"].as_array().unwrap();
    assert!(labels.iter().any(|l| {
        l["text"]
            .as_str()
            .unwrap()
            .starts_with("natural constraint here")
            && l["line"] == 15
    }));
    for l in labels {
        for key in ["line", "column", "end_line", "end_column", "text"] {
            assert!(l.get(key).is_some());
        }
    }
}

#[test]
fn warnings_pass_unless_denied() {
    let f = "tests/fixtures/lint/tf0404_no_timeout.task";
    let out = run(&["lint", "--format", "json", f], 0).stdout;
    assert_eq!(json(&out)[0]["severity"], "warning");
    let out = run(&["lint", "--format", "json", "--deny", "warnings", f], 1).stdout;
    assert_eq!(json(&out)[0]["severity"], "error");
}

#[test]
fn usage_and_io_errors_exit_two() {
    tf().args(["lint", "no/such/file.task"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("no such file"));
    tf().args(["lint"]).assert().code(2);
    tf().args(["frobnicate"]).assert().code(2);
    tf().args(["explain", "TF9999"]).assert().code(2);
    tf().args(["compile", "missing.task"]).assert().code(2);
}

#[test]
fn random_bytes_are_a_diagnostic_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes: Vec<u8> = (0..2048u32)
        .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
        .collect();
    bytes.extend_from_slice(&[0xff, 0xfe, 0x00]);
    let p = dir.path().join("noise.task");
    std::fs::write(&p, &bytes).unwrap();
    let out = tf()
        .args(["lint", "--format", "json"])
        .arg(&p)
        .assert()
        .code(1)
        .get_output()
        .stdout
        .clone();
    assert_eq!(json(&out)[0]["code"], "TF0001");
    std::fs::write(&p, "task t { phase p { natural { vz = [[[ } } }").unwrap();
    tf().args(["lint"]).arg(&p).assert().code(1);
}

#[test]
fn explain_prints_wrong_and_right_examples() {
    let out = run(&["explain", "TF0201"], 0).stdout;
    let text = String::from_utf8(out).unwrap();
    assert!(
        text.contains("overspecified-axis") && text.contains("Wrong:") && text.contains("Right:")
    );
    let out = run(&["explain"], 0).stdout;
    assert_eq!(
        String::from_utf8(out).unwrap().lines().count(),
        taskframe::rules::RULES.len()
    );
}

#[test]
fn compile_writes_json_and_yaml_artifacts() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("peg.json");
    tf().args(["compile", "tasks/peg_insertion.task", "-o"])
        .arg(&out)
        .assert()
        .success();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["schema"], "taskframe/compiled/3");
    let insert = v["phases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "insert")
        .unwrap();
    assert_eq!(insert["sigma"], serde_json::json!([0, 0, 1, 0, 0, 1]));
    assert_eq!(insert["modes"][2], "motion");
    assert_eq!(insert["R"].as_array().unwrap().len(), 6);
    // the artifact deserializes into the runtime's type
    let _: taskframe::model::artifact::CompiledTask = serde_json::from_value(v).unwrap();
    // no temporary file is left behind
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    let out = run(
        &["compile", "--format", "yaml", "tasks/screw_driving.task"],
        0,
    )
    .stdout;
    let text = String::from_utf8(out).unwrap();
    assert!(
        text.contains("schema: taskframe/compiled/3"),
        "{}",
        &text[..200.min(text.len())]
    );
    let out = run(&["compile", "--explain", "tasks/peg_insertion.task"], 0).stdout;
    assert!(String::from_utf8(out).unwrap().contains("Σ_traject"));
}

#[test]
fn compile_refuses_a_broken_task_and_keeps_the_old_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("keep.json");
    std::fs::write(&out, "previous artifact").unwrap();
    tf().args([
        "compile",
        "tests/fixtures/lint/tf0201_commanded_twice.task",
        "-o",
    ])
    .arg(&out)
    .assert()
    .code(1);
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "previous artifact");
    assert!(Path::new(&out).exists());
}

#[test]
fn an_infeasible_bias_fails_lint_and_compile_and_keeps_the_old_output() {
    // exact: a force range against the plant's limit, friction's drag in it
    let f = "tests/fixtures/lint/tf0504_friction_drag.task";
    let out = run(&["lint", "--format", "json", f], 1).stdout;
    let v = json(&out);
    assert_eq!(v[0]["code"], "TF0504");
    assert_eq!(v[0]["severity"], "error");
    assert!(
        v[0]["help"]
            .as_str()
            .unwrap()
            .contains("raise the plant's `limits { force }`")
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("keep.json");
    std::fs::write(&out, "previous artifact").unwrap();
    tf().args(["compile", f, "-o"])
        .arg(&out)
        .assert()
        .code(1)
        .stderr(predicates::str::contains("error[TF0504]"));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "previous artifact");
    // resting on (7-43)'s bound: a warning, with its fixes, that compiles
    let f = "tests/fixtures/lint/tf0504_too_fast.task";
    let v = json(&run(&["lint", "--format", "json", f], 0).stdout);
    assert_eq!(v[0]["code"], "TF0504");
    assert_eq!(v[0]["severity"], "warning");
    let help = v[0]["help"].as_str().unwrap();
    assert!(help.contains("slow `wz = -40 rev/s`"), "{help}");
    assert!(help.contains("lint --confirm"), "{help}");
    tf().args(["compile", f])
        .assert()
        .code(0)
        .stderr(predicates::str::contains("warning[TF0504]"));
    // the solved bias is in the artifact and in --explain
    let out = run(&["compile", "--explain", "tasks/blackboard.task"], 0).stdout;
    let text = String::from_utf8(out).unwrap();
    assert!(
        text.contains("bias wrench (frame) = [0, 0, 5, 0, 0, 0]"),
        "{text}"
    );
}

#[test]
fn run_judges_a_task_and_writes_its_trace() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("trace.csv");
    let out = tf()
        .args([
            "run",
            "tasks/force_1dof.task",
            "--format",
            "json",
            "--trace",
        ])
        .arg(&csv)
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let v = json(&out);
    assert_eq!(v["task"], "force_1dof");
    assert_eq!(v["verdict"], "pass");
    assert_eq!(v["phases"][0]["name"], "press");
    assert_eq!(v["phases"][0]["t_enter"], 0.0);
    for e in v["expectations"].as_array().unwrap() {
        assert!(e["text"].is_string() && e["passed"] == true, "{e}");
    }
    assert!(v["sim_time_s"].as_f64().unwrap() >= 1.0);
    assert!(v["wall_time_s"].as_f64().is_some());
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&head[..5], ["t[s]", "phase", "x[m]", "y[m]", "z[m]"]);
    assert!(head.contains(&"fz[N]") && head.contains(&"sp_fz[N]") && head.contains(&"contact"));
    // 1 s at 1 kHz
    assert!(lines.count() >= 1000);
    // the same run from the compiled artifact
    let art = dir.path().join("f.json");
    tf().args(["compile", "tasks/force_1dof.task", "-o"])
        .arg(&art)
        .assert()
        .success();
    let out2 = tf()
        .args(["run", "--format", "json"])
        .arg(&art)
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let v2 = json(&out2);
    assert_eq!(v2["expectations"], v["expectations"]);
    // the table for people
    let out = run(&["run", "tasks/impedance_wall.task"], 0).stdout;
    let text = String::from_utf8(out).unwrap();
    assert!(
        text.contains("PASS") && text.contains("final fz > 1.9 N"),
        "{text}"
    );
}

#[test]
fn run_refuses_what_it_cannot_simulate_and_bad_artifacts() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{\n  \"schema\": 3\n}").unwrap();
    tf().arg("run")
        .arg(&bad)
        .assert()
        .code(2)
        .stderr(predicates::str::contains("bad.json:2:"));
    // a task with structural errors does not run
    tf().args(["run", "tests/fixtures/lint/tf0201_screw_vz_and_wz.task"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("TF0201"));
}

#[test]
fn run_simulates_a_negative_control_despite_a_predictive_error() {
    let out = tf()
        .args([
            "run",
            "tests/negative/screw_no_bias.task",
            "--format",
            "json",
        ])
        .assert()
        .code(1)
        .stderr(predicates::str::contains("error[TF0504]"))
        .stderr(predicates::str::contains("simulating it anyway"))
        .get_output()
        .stdout
        .clone();
    let v = json(&out);
    assert_eq!(v["verdict"], "fail");
    // but lint and compile refuse it
    run(&["lint", "tests/negative/screw_no_bias.task"], 1);
    run(&["compile", "tests/negative/screw_no_bias.task"], 1);
    // one whose TF0504 rests on (7-43)'s bound lints with a warning, and
    // `lint --confirm` finds the failing run the negative control is
    let f = "tests/negative/force_loop_underestimated.task";
    let v = json(&run(&["run", f, "--format", "json"], 1).stdout);
    assert_eq!(v["verdict"], "fail");
    run(&["lint", f], 0);
    let out = run(&["lint", "--confirm", f], 1);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("error[TF0504]") && err.contains("confirmed"),
        "{err}"
    );
    assert!(
        err.contains("taskframe run tests/negative/force_loop_underestimated.task"),
        "{err}"
    );
}

#[test]
fn run_set_overrides_a_parameter_with_the_files_units() {
    // (7-12): the wall's true stiffness moves the equilibrium, F = K_P K_E·5 mm/(K_P + K_E)
    let out = tf()
        .args(["run", "tasks/impedance_wall.task", "--format", "json"])
        .args(["--set", "environment.wall.stiffness=4e4 N/m"])
        .assert()
        .code(0)
        .get_output()
        .stdout
        .clone();
    let v = json(&out);
    let fz = v["expectations"][1]["measured"].as_f64().unwrap();
    let expected = 400.0 * 4e4 * 5e-3 / (400.0 + 4e4);
    assert!(
        (fz - expected).abs() < 2e-3 * expected,
        "{fz} vs {expected}"
    );
    // a wrong unit is the file's own diagnostic, at the overridden value
    tf().args(["run", "tasks/impedance_wall.task"])
        .args(["--set", "environment.wall.stiffness=4e4 N"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("TF0102"));
    tf().args(["run", "tasks/impedance_wall.task"])
        .args(["--set", "environment.hole.friction=0.4"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("no environment `hole`"));
    tf().args(["run", "tasks/impedance_wall.task", "--set", "plant"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("PATH=VALUE"));
}

#[test]
fn run_plot_writes_an_svg_of_forces_and_positions() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("f.svg");
    tf().args(["run", "tasks/force_1dof.task", "--plot"])
        .arg(&svg)
        .assert()
        .code(0);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg"), "{}", &text[..40.min(text.len())]);
    // the texts drawn: captions with units, the legend, the phase's name on
    // its band, the ending marked, the expectation's threshold named
    let texts: Vec<String> = text
        .split("<text")
        .skip(1)
        .filter_map(|t| t.split_once('>').and_then(|(_, r)| r.split_once("</text>")))
        .map(|(t, _)| t.trim().to_string())
        .collect();
    for label in [
        "task `force_1dof`",
        "fz [N] (frame)",
        "z [mm] (frame, from its reference)",
        "t [s]",
        "measured",
        "setpoint",
        "press",
        "expectation",
        "final fz &gt; 9.99 N",
        "reached `done`",
    ] {
        assert!(
            texts.iter().any(|t| t == label),
            "missing {label}: {texts:?}"
        );
    }
    // no tick a rounding away from zero
    assert!(!texts.iter().any(|t| t.contains("e-1")), "{texts:?}");
    assert!(text.contains("<polyline"), "no curves");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

/// A reader that goes away (`| head`) ends the command quietly by SIGPIPE,
/// as cat and grep end, not with a panic (exit status 101) on the write.
#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_the_command_quietly() {
    use std::io::Read;
    use std::os::unix::process::ExitStatusExt;
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(
        support::root().join("tests/fixtures/lint/tf0501_underdamped.task"),
    )
    .unwrap();
    for i in 0..300 {
        std::fs::write(dir.path().join(format!("f{i}.task")), &text).unwrap();
    }
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_taskframe"))
        .args(["lint", "--format", "json"])
        .arg(dir.path())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 16];
    child.stdout.take().unwrap().read_exact(&mut first).unwrap();
    // the reader is dropped here: the next writes meet a closed pipe
    let out = child.wait_with_output().unwrap();
    // SIGPIPE is signal 13 on Linux and macOS
    assert_eq!(
        out.status.signal(),
        Some(13),
        "{:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
}

#[test]
fn completions_and_the_man_page_cover_every_command() {
    for shell in ["bash", "zsh", "fish", "elvish", "powershell"] {
        let out = String::from_utf8(run(&["completions", shell], 0).stdout).unwrap();
        for cmd in ["lint", "compile", "run", "batch", "export", "explain"] {
            assert!(out.contains(cmd), "{shell} completions lack `{cmd}`");
        }
    }
    // the bash script parses
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("taskframe.bash");
    std::fs::write(&script, run(&["completions", "bash"], 0).stdout).unwrap();
    let ok = std::process::Command::new("bash")
        .arg("-n")
        .arg(&script)
        .status()
        .map(|s| s.success());
    assert!(ok.unwrap_or(true), "bash -n rejects the completion script");
    let man = String::from_utf8(run(&["man"], 0).stdout).unwrap();
    assert!(
        man.starts_with(".ie") && man.contains(".TH taskframe 1"),
        "{}",
        &man[..80]
    );
    assert!(man.contains("export") && man.contains("lint"));
}

#[test]
fn compile_explain_with_output_writes_the_artifact_and_prints_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("door.json");
    let o = tf()
        .args(["compile", "tasks/door_opening.task", "--explain", "-o"])
        .arg(&out)
        .assert()
        .success();
    let table = String::from_utf8(o.get_output().stdout.clone()).unwrap();
    // the table, with the frame's axes in world coordinates and units
    assert!(
        table.contains("frame `handle` in world at the start: x = [0, 1, 0]"),
        "{table}"
    );
    assert!(table.contains("[N ×3, N·m ×3]"));
    // the file is the artifact
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["schema"], "taskframe/compiled/3");
}

#[test]
fn the_verdict_reports_measurements_in_the_expectation_s_unit() {
    let o = run(&["run", "tasks/screw_driving.task"], 0);
    let table = String::from_utf8(o.stdout).unwrap();
    // `final z < -5.5 mm`: measured in mm, with the margin to the limit
    let line = table
        .lines()
        .find(|l| l.contains("final z < -5.5 mm"))
        .unwrap();
    let mm: f64 = line
        .split("measured ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(line.contains(" mm  (margin "), "{line}");
    let o = run(&["run", "tasks/screw_driving.task", "--format", "json"], 0);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let e = v["expectations"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["text"] == "final z < -5.5 mm")
        .unwrap();
    let si = e["measured"].as_f64().unwrap();
    assert_eq!(e["unit"], "mm");
    assert!((e["value"].as_f64().unwrap() - si * 1000.0).abs() < 1e-9);
    assert!((mm - si * 1000.0).abs() < 5e-3 * mm.abs());
    assert_eq!(e["limit"].as_f64().unwrap(), -5.5);
    // below the limit passes: the margin is how far below
    assert!((e["margin"].as_f64().unwrap() - (-5.5 - si * 1000.0)).abs() < 1e-9);
}

#[test]
fn a_path_task_s_plot_has_a_top_view_of_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("b.svg");
    tf().args(["run", "tasks/blackboard.task", "--plot"])
        .arg(&svg)
        .assert()
        .code(0);
    let text = std::fs::read_to_string(&svg).unwrap();
    for label in [
        "top view: tool tip x, y [mm] (world)",
        "commanded path",
        "tool tip",
    ] {
        assert!(text.contains(label), "missing {label}");
    }
    // a task without a path has none
    let svg = dir.path().join("f.svg");
    tf().args(["run", "tasks/force_1dof.task", "--plot"])
        .arg(&svg)
        .assert()
        .code(0);
    assert!(!std::fs::read_to_string(&svg).unwrap().contains("top view"));
}

#[test]
fn compile_explain_shows_a_turning_frame_at_its_phase_s_exit() {
    // the door's handle frame turns with the door about world z: at the
    // phase's exit its x axis is the start's turned by the door's angle, as
    // the nominal run's trace (seed 0) records it
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("door.csv");
    tf().args(["run", "tasks/door_opening.task", "--trace"])
        .arg(&csv)
        .assert()
        .success();
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "door.angle[rad]").unwrap();
    let last = text.lines().last().unwrap().split(',').collect::<Vec<_>>();
    let theta: f64 = last[col].parse().unwrap();
    let table =
        String::from_utf8(run(&["compile", "tasks/door_opening.task", "--explain"], 0).stdout)
            .unwrap();
    let exit = table
        .lines()
        .find(|l| l.trim_start().starts_with("at exit"))
        .unwrap_or_else(|| panic!("{table}"));
    let x: Vec<f64> = exit
        .split("x = [")
        .nth(1)
        .unwrap()
        .split(']')
        .next()
        .unwrap()
        .split(", ")
        .map(|v| v.parse().unwrap())
        .collect();
    // the start's x = [0, 1, 0] turned by θ about z (the door's angle is
    // measured from its start, the hinge along +z)
    let want = [-theta.sin(), theta.cos(), 0.0];
    for i in 0..3 {
        assert!(
            (x[i] - want[i]).abs() < 2e-3,
            "{exit}: x = {x:?}, want {want:?} (θ = {theta})"
        );
    }
}

#[test]
fn parallel_lint_prints_what_sequential_lint_prints() {
    // the whole fixture corpus, every format: byte-identical for 1 and 2 jobs
    let paths = [
        "tasks",
        "tests/fixtures/lint",
        "tests/fixtures/ok",
        "tests/negative",
    ];
    for format in ["human", "json", "sarif", "github"] {
        let out = |jobs: &str| {
            let o = tf()
                .args([
                    "lint", "--format", format, "--color", "never", "--jobs", jobs,
                ])
                .args(paths)
                .output()
                .unwrap();
            (o.status.code(), o.stdout, o.stderr)
        };
        let (one, two) = (out("1"), out("2"));
        assert_eq!(one.0, two.0, "{format}: exit codes");
        assert!(one.1 == two.1 && one.2 == two.2, "{format}: outputs differ");
        assert!(
            !one.1.is_empty() || !one.2.is_empty(),
            "{format}: no output"
        );
    }
}
