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

/// The repository's file `rel` written into `dir` as `name` with every
/// `from` replaced by `to` (nothing replaced when `from` is empty). The
/// edit must apply: a test of an unedited file would test nothing.
fn edited(dir: &Path, name: &str, rel: &str, from: &str, to: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(Path::new(ROOT).join(rel)).unwrap();
    assert!(
        from.is_empty() || text.contains(from),
        "{rel} has no `{from}`"
    );
    let f = dir.join(name);
    let text = if from.is_empty() {
        text
    } else {
        text.replace(from, to)
    };
    std::fs::write(&f, text).unwrap();
    f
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

/// force_1dof at 1 kHz, 1 kg on 1e4 N/m: ω = 100 rad/s, ω·T = 0.1 ≤ 0.2, so
/// one plant step per tick, and (1 + 2 s timeout) × 1 kHz = 3000 ticks.
const FORCE_1DOF_STEPS: u64 = 3000;

/// The cap on plant steps is checked before the first tick: one step under
/// the run's count is refused (exit 2, nothing run), the count itself runs.
#[test]
fn a_run_above_the_step_cap_is_refused_before_it_starts() {
    let under = (FORCE_1DOF_STEPS - 1).to_string();
    let o = out(&["run", "tasks/force_1dof.task", "--max-steps", &under]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("would take 3000 plant steps: 1 per 0.001 s tick"),
        "{err}"
    );
    let at = FORCE_1DOF_STEPS.to_string();
    let o = out(&["run", "tasks/force_1dof.task", "--max-steps", &at]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
}

/// Lint warns (TF0901) of the run `run` refuses with the default cap, and
/// the batch records the refusal as the case's error without running it.
#[test]
fn lint_warns_of_the_work_run_and_batch_refuse() {
    let f = "tests/fixtures/lint/tf0901_run_exceeds_work_limit.task";
    let o = out(&["lint", f]);
    assert_eq!(o.status.code(), Some(0));
    let said = text(&o.stdout) + &text(&o.stderr);
    assert!(said.contains("warning[TF0901]"), "{said}");
    let o = out(&["run", f]);
    assert_eq!(o.status.code(), Some(2));
    // 1e14 N/m under 1 kg: ω = 1e7 rad/s, 1e-3 s · 1e7 / 0.2 = 50 000 steps per tick
    assert!(
        text(&o.stderr).contains("2.000e8 plant steps: 50000 per 0.001 s tick"),
        "{}",
        text(&o.stderr)
    );
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("r.json");
    let o = out(&["batch", f, "--json", p(&json)]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stdout));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let case = &r["cases"][0];
    assert_eq!(case["outcome"], "error");
    assert!(
        case.to_string().contains("plant steps"),
        "{}",
        case.to_string()
    );
}

/// The wall-clock limit is looked at inside a tick, not only every 64 ticks:
/// at 1e20 N/m one tick is 5·10⁷ plant steps (ω = 1e10 rad/s), seconds of
/// work, and 64 of them never ended.
#[test]
fn the_wall_clock_limit_interrupts_a_long_tick() {
    let dir = tempfile::tempdir().unwrap();
    let task = edited(
        dir.path(),
        "stiff.task",
        "tests/fixtures/lint/tf0901_run_exceeds_work_limit.task",
        "1e14 N/m",
        "1e20 N/m",
    );
    let start = std::time::Instant::now();
    let o = out(&["run", p(&task), "--max-steps", "1e15", "--timeout", "0.3"]);
    let took = start.elapsed().as_secs_f64();
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("wall-clock limit passed after 0.000 s simulated"),
        "{err}"
    );
    assert!(took < 10.0, "took {took} s");
}

/// `--trace` to a FIFO writes through it (a reader gets the CSV) and leaves
/// a FIFO; the old temp-and-rename replaced it with a regular file.
#[cfg(unix)]
#[test]
fn a_trace_to_a_fifo_is_written_through_it() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("trace.fifo");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    let o = out(&["run", "tasks/force_1dof.task", "--trace", p(&fifo)]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let csv = reader.join().unwrap();
    assert!(
        csv.starts_with("t[s],phase,"),
        "{}",
        &csv[..csv.len().min(80)]
    );
    // the header and one row per tick: 1 s at 1 kHz ends on tick 1000
    assert!(csv.lines().count() > 1000, "{} lines", csv.lines().count());
    let kind = std::fs::symlink_metadata(&fifo).unwrap().file_type();
    assert!(kind.is_fifo(), "the FIFO was replaced: {kind:?}");
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "{left:?}");
}

/// A symlinked output is written through: the file it names gets the
/// report, the link stays a link (a rename over it replaced the link).
#[cfg(unix)]
#[test]
fn a_trace_to_a_symlink_replaces_its_target_and_keeps_the_link() {
    let dir = tempfile::tempdir().unwrap();
    let real = dir.path().join("real.csv");
    std::fs::write(&real, "old\n").unwrap();
    let link = dir.path().join("link.csv");
    std::os::unix::fs::symlink("real.csv", &link).unwrap();
    let o = out(&["run", "tasks/force_1dof.task", "--trace", p(&link)]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        std::fs::read_to_string(&real)
            .unwrap()
            .starts_with("t[s],phase,")
    );
    // and a dangling link creates the file it names
    let dangling = dir.path().join("dangling.csv");
    std::os::unix::fs::symlink("made.csv", &dangling).unwrap();
    let o = out(&["run", "tasks/force_1dof.task", "--trace", p(&dangling)]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(
        std::fs::symlink_metadata(&dangling)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(
        std::fs::read_to_string(dir.path().join("made.csv"))
            .unwrap()
            .starts_with("t[s],phase,")
    );
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.ends_with(".tmp")), "{names:?}");
}

/// Two outputs of one run that name one file (directly or through a link)
/// are refused before it runs; the file is untouched.
#[cfg(unix)]
#[test]
fn two_outputs_to_one_file_are_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("out");
    std::fs::write(&f, "keep").unwrap();
    let link = dir.path().join("alias");
    std::os::unix::fs::symlink(&f, &link).unwrap();
    for other in [&f, &link] {
        let o = out(&[
            "run",
            "tasks/force_1dof.task",
            "--trace",
            p(&f),
            "--plot",
            p(other),
        ]);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains("--trace and --plot both write"), "{err}");
        assert!(o.stdout.is_empty(), "it ran: {}", text(&o.stdout));
    }
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "keep");
}

/// SIGTERM during a run (a scheduler's cancel) leaves no temporary file
/// beside the output, and the process dies of the signal.
#[cfg(unix)]
#[test]
fn an_interrupted_run_leaves_no_temporary_file() {
    use std::os::unix::process::ExitStatusExt;
    let dir = tempfile::tempdir().unwrap();
    // 1e18 N/m on 1 kg: 5·10⁶ plant steps per tick, seconds per few ticks
    let task = edited(
        dir.path(),
        "slow.task",
        "tests/fixtures/lint/tf0901_run_exceeds_work_limit.task",
        "1e14 N/m",
        "1e18 N/m",
    );
    let trace = dir.path().join("t.csv");
    let bin = assert_cmd::cargo::cargo_bin("taskframe");
    let mut child = std::process::Command::new(bin)
        .args(["run", p(&task), "--max-steps", "1e15", "--trace", p(&trace)])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let temporaries = || -> Vec<String> {
        std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".tmp"))
            .collect()
    };
    let start = std::time::Instant::now();
    while temporaries().is_empty() {
        assert!(start.elapsed().as_secs() < 20, "no temporary file appeared");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    // SAFETY: signalling a child process we spawned and have not reaped
    unsafe {
        libc_kill(child.id() as i32, 15);
    }
    let status = child.wait().unwrap();
    assert_eq!(status.signal(), Some(15), "{status:?}");
    assert!(temporaries().is_empty(), "{:?}", temporaries());
    assert!(!trace.exists());
}

#[cfg(unix)]
unsafe extern "C" {
    #[link_name = "kill"]
    fn libc_kill(pid: i32, sig: i32) -> i32;
}

/// A report into a directory that takes no new file is refused before the
/// first case runs (it was found after the whole batch). `/proc` refuses
/// new files even to root, as CI machines often run.
#[cfg(target_os = "linux")]
#[test]
fn a_batch_into_an_unwritable_directory_fails_before_any_case_runs() {
    let o = out(&[
        "batch",
        "tasks/suite.yaml",
        "--json",
        "/proc/taskframe-report.json",
    ]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("cannot write in /proc"), "{err}");
    assert!(o.stdout.is_empty(), "cases ran: {}", text(&o.stdout));
}

/// Compile a task to its JSON artifact, as `compile -o` writes it.
fn artifact_of(task: &str) -> serde_json::Value {
    let o = out(&["compile", task]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// Run an edited artifact: a clear refusal (exit 2, "not a runnable
/// artifact" or a JSON error with its position), never a panic or a hang.
fn refused(a: &serde_json::Value, says: &str) {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("a.json");
    std::fs::write(&f, serde_json::to_vec(a).unwrap()).unwrap();
    let o = tf()
        .args(["run", p(&f)])
        .timeout(std::time::Duration::from_secs(20))
        .output()
        .unwrap();
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(says), "{err}");
}

/// Tampered artifacts: a signal index past the six axes (it indexed out of
/// bounds), an expectation on a phase that does not exist, no phases, a zero
/// rate, a number too large for a double.
#[test]
fn tampered_artifacts_are_refused_not_run() {
    let base = artifact_of("tasks/peg_insertion.task");
    let mut a = base.clone();
    a["phases"][0]["transitions"][0]["when"]["signal"]["axis"] = 1_099_511_627_776u64.into();
    refused(&a, "has a condition on a signal that does not exist");
    let mut a = base.clone();
    a["expectations"][1]["signal"]["first_axis"] = serde_json::json!(2);
    a["expectations"][1]["signal"]["kind"] = serde_json::json!("norm");
    refused(&a, "reads a signal or a phase that does not exist");
    let mut a = base.clone();
    a["expectations"][1]["during"] = serde_json::json!({ "phase": 99 });
    refused(&a, "reads a signal or a phase that does not exist");
    let mut a = base.clone();
    a["phases"] = serde_json::json!([]);
    refused(&a, "the task has no phases");
    let mut a = base.clone();
    a["control"]["rate_hz"] = serde_json::json!(0.0);
    refused(&a, "is not positive");
    // JSON has no infinity: a literal past the double range is a read error
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("a.json");
    let s = serde_json::to_string(&base).unwrap().replacen(
        "\"rate_hz\":1000.0",
        "\"rate_hz\":1e999",
        1,
    );
    assert!(s.contains("1e999"));
    std::fs::write(&f, s).unwrap();
    let o = out(&["run", p(&f)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("not a compiled artifact"),
        "{}",
        text(&o.stderr)
    );
}

/// A shard makes only its own cases, and they are the cases (and the plan)
/// the whole expansion gives: every example manifest, a 3-parameter grid
/// (last parameter fastest, as docs/batches.md's "the product, in order" and the
/// old eager product had it) and a random sweep, in 3 shards.
#[test]
fn shard_expansion_makes_only_its_cases_and_the_same_ones() {
    use taskframe::batch::{self, Shard, manifest};
    let dir = tempfile::tempdir().unwrap();
    edited(dir.path(), "f.task", "tasks/force_1dof.task", "", "");
    let grid = dir.path().join("grid.yaml");
    std::fs::write(
        &grid,
        "seed: 3\ncases:\n  - task: f.task\n    sweep:\n      grid:\n        plant.mass: [1 kg, 2 kg]\n        environment.wall.stiffness: [5e3 N/m, 1e4 N/m, 2e4 N/m]\n        environment.wall.damping: [0 N*s/m, 1 N*s/m]\n    expect: any\n",
    )
    .unwrap();
    let mut manifests: Vec<std::path::PathBuf> =
        ["force_robustness.yaml", "peg_sweep.yaml", "suite.yaml"]
            .iter()
            .map(|m| Path::new(ROOT).join("tasks").join(m))
            .collect();
    manifests.push(grid.clone());
    for path in manifests {
        let m = manifest::load(&path).unwrap_or_else(|_| panic!("{}", path.display()));
        let all = batch::expand(&m).unwrap();
        let plan: Vec<String> = all.iter().map(|c| c.id.clone()).collect();
        for k in 1..=3 {
            let s: Shard = format!("{k}/3").parse().unwrap();
            let (p, cases) = batch::expand_owned(&m, |i| s.owns(i)).unwrap();
            assert_eq!(p, plan, "{}", path.display());
            let want: Vec<&batch::Case> = all
                .iter()
                .enumerate()
                .filter(|(i, _)| s.owns(*i))
                .map(|(_, c)| c)
                .collect();
            assert_eq!(cases.len(), want.len());
            for (a, b) in cases.iter().zip(want) {
                assert_eq!(
                    (&a.id, a.seed, &a.task, &a.group),
                    (&b.id, b.seed, &b.task, &b.group)
                );
                let pa: Vec<_> = a
                    .params
                    .iter()
                    .map(|p| (&p.path, &p.value, p.swept))
                    .collect();
                let pb: Vec<_> = b
                    .params
                    .iter()
                    .map(|p| (&p.path, &p.value, p.swept))
                    .collect();
                assert_eq!(pa, pb);
            }
        }
    }
    let m = manifest::load(&grid).unwrap();
    let order: Vec<String> = batch::expand(&m)
        .unwrap()
        .iter()
        .map(|c| {
            c.params
                .iter()
                .map(|p| p.value.as_str())
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect();
    assert_eq!(order.len(), 12);
    assert_eq!(order[0], "1 kg 5e3 N/m 0 N*s/m");
    assert_eq!(order[1], "1 kg 5e3 N/m 1 N*s/m");
    assert_eq!(order[2], "1 kg 1e4 N/m 0 N*s/m");
    assert_eq!(order[6], "2 kg 5e3 N/m 0 N*s/m");
    assert_eq!(order[11], "2 kg 2e4 N/m 1 N*s/m");
}

/// A value that overflows only once derived (the tool inertia of a 1e300 mm
/// diameter, m(3r² + l²)/12) is a located TF0701: `compile` writes nothing
/// (it wrote `null`s that `run` could not read) and `run` refuses the task.
#[test]
fn a_derived_value_that_overflows_is_a_located_error() {
    let dir = tempfile::tempdir().unwrap();
    let task = edited(
        dir.path(),
        "wide.task",
        "tasks/surface_following.task",
        "diameter 4 mm; length 50 mm",
        "diameter 1e300 mm; length 50 mm",
    );
    let o = out(&["lint", p(&task)]);
    let said = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{said}");
    assert!(said.contains("error[TF0701]"), "{said}");
    assert!(said.contains("`tools[0].inertia[0]`"), "{said}");
    assert!(said.contains("wide.task:23:3"), "{said}");
    let art = dir.path().join("a.json");
    let o = out(&["compile", p(&task), "-o", p(&art)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(!art.exists());
    let o = out(&["run", p(&task)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
}

/// Control characters in user text (a file name, a task's `doc` string)
/// never reach the terminal raw: they are printed escaped (`\u{1b}`).
#[cfg(unix)]
#[test]
fn control_characters_in_user_text_are_escaped() {
    let dir = tempfile::tempdir().unwrap();
    let evil = edited(
        dir.path(),
        "e\u{1b}]0;pwned\u{7}x.task",
        "tasks/force_1dof.task",
        "doc \"Press",
        "doc \"\u{1b}[2J\u{1b}[31mPress",
    );
    let missing = dir.path().join("no\u{1b}[31m.task");
    for args in [
        vec!["lint", p(&evil), "--deny", "warnings"],
        vec!["compile", p(&evil), "--explain"],
        vec!["run", p(&evil)],
        vec!["run", p(&missing)],
        vec!["lint", p(&missing)],
    ] {
        let o = out(&args);
        for (what, bytes) in [("stdout", &o.stdout), ("stderr", &o.stderr)] {
            assert!(
                !bytes.contains(&0x1b) && !bytes.contains(&0x07),
                "{args:?} {what}: {}",
                text(bytes)
            );
        }
    }
    // the names are still shown, escaped
    let o = out(&["run", p(&missing)]);
    assert!(
        text(&o.stderr).contains("no\\u{1b}[31m.task"),
        "{}",
        text(&o.stderr)
    );
}

/// `--jobs` beyond what the machine can use is capped at 8 threads per core
/// (and one per case): the cases are CPU-bound.
#[test]
fn jobs_are_capped_per_core() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let o = out(&["batch", "tasks/suite.yaml", "--jobs", "100000"]);
    let s = text(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let cases = 26;
    let want = cases.min(8 * cores).min(512);
    let jobs = if want == 1 {
        "1 job".to_string()
    } else {
        format!("{want} jobs")
    };
    assert!(s.contains(&format!("wall on {jobs})")), "{s}");
}

/// Inputs the fuzz targets found (`tests/fixtures/fuzz/<target>/`): each is
/// refused or run, never a panic. `artifact/frame_axes_env_out_of_range`:
/// a frame whose origin follows one part and whose axes follow a part that
/// does not exist (only the origin's reference was checked; the axes'
/// indexed out of bounds).
#[test]
fn inputs_the_fuzzers_found_are_answered() {
    let root = Path::new(ROOT).join("tests/fixtures/fuzz");
    let mut n = 0;
    for (target, cmd, limit) in [
        ("artifact", "run", "--timeout"),
        ("parse_analyze", "lint", ""),
        ("manifest", "batch", "--case-timeout"),
    ] {
        let Ok(dir) = std::fs::read_dir(root.join(target)) else {
            continue;
        };
        for f in dir {
            let f = f.unwrap().path();
            let mut args = vec![cmd, p(&f)];
            if !limit.is_empty() {
                args.extend([limit, "10"]);
            }
            let o = tf()
                .args(&args)
                .timeout(std::time::Duration::from_secs(60))
                .output()
                .unwrap();
            let code = o.status.code();
            // a crash input of the artifact loader is never a runnable artifact
            let answered = if target == "artifact" {
                code == Some(2)
            } else {
                matches!(code, Some(0..=2))
            };
            assert!(
                answered,
                "{cmd} {}: {code:?}\n{}",
                f.display(),
                text(&o.stderr)
            );
            n += 1;
        }
    }
    assert!(n >= 1);
}

/// A random sweep draws distinct points up to the case limit: a million
/// samples of one parameter over a range six digits cannot tell apart
/// (10⁴ to 10⁴ + 1 N/m) expand to a million cases, their values written with
/// as many digits as each needs. Only a range with fewer numbers in it
/// than samples (two adjacent f64s) repeats a point, and says so.
#[test]
fn a_random_sweep_draws_distinct_points_up_to_the_case_limit() {
    let dir = tempfile::tempdir().unwrap();
    edited(dir.path(), "f.task", "tasks/force_1dof.task", "", "");
    let manifest = |samples: usize, range: &str| {
        format!(
            "seed: 1\ncases:\n  - task: f.task\n    sweep:\n      random:\n        samples: {samples}\n        params:\n          environment.wall.stiffness: {{ uniform: [{range}] }}\n    expect: any\n"
        )
    };
    let file =
        taskframe::source::SourceFile::new("m.yaml", manifest(1_000_000, "10000 N/m, 10001 N/m"));
    let m = taskframe::batch::manifest::parse(&file, dir.path()).unwrap();
    let (ids, _) = taskframe::batch::expand_owned(&m, |_| false).unwrap();
    assert_eq!(ids.len(), 1_000_000);
    let distinct: std::collections::HashSet<&String> = ids.iter().collect();
    assert_eq!(distinct.len(), ids.len());
    // six digits tell ten points of this range apart: the first keep six,
    // and later ones take more only when six would repeat
    let (_, cases) = taskframe::batch::expand_owned(&m, |i| i < 200).unwrap();
    let digits = |c: &taskframe::batch::Case| {
        c.params[0]
            .value
            .trim_end_matches(" N/m")
            .replace('.', "")
            .len()
    };
    assert!(digits(&cases[0]) <= 6, "{}", cases[0].params[0].value);
    let six = cases.iter().filter(|c| digits(c) <= 6).count();
    assert!((5..=11).contains(&six), "{six} of 200 with six digits");
    // over a range six digits resolve, every point keeps six
    let wide = taskframe::source::SourceFile::new("w.yaml", manifest(200, "1e4 N/m, 1e5 N/m"));
    let m = taskframe::batch::manifest::parse(&wide, dir.path()).unwrap();
    let (_, cases) = taskframe::batch::expand_owned(&m, |_| true).unwrap();
    assert!(
        cases.iter().all(|c| digits(c) <= 6),
        "{:?}",
        cases.iter().map(|c| &c.params[0].value).collect::<Vec<_>>()
    );
    // two adjacent f64s: 5,000 samples cannot be distinct
    let m = dir.path().join("m.yaml");
    std::fs::write(&m, manifest(5000, "1 N/m, 1.0000000000000002 N/m")).unwrap();
    let o = out(&["batch", p(&m)]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("manifest entry 1 makes case"), "{err}");
    assert!(err.contains("drew the same point again"), "{err}");
    assert!(o.stdout.is_empty());
}

/// A force limit below the commanded force (`plant.limits.force=0.5 N` on a
/// 10 N press) is TF0504 for lint and a failing run, not a panic in the
/// simulator's saturation (`clamp` with min > max panicked).
#[test]
fn a_force_limit_below_the_command_fails_the_run_without_a_panic() {
    let o = out(&["lint", "tasks/force_1dof.task"]);
    assert_eq!(o.status.code(), Some(0));
    let o = out(&[
        "run",
        "tasks/force_1dof.task",
        "--set",
        "plant.limits.force=0.5 N",
    ]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("error[TF0504]"), "{err}");
    assert!(text(&o.stdout).contains("FAIL"), "{}", text(&o.stdout));
}

/// The simulated-time limit can be raised or lowered (`--max-time`): a run
/// stops there, a batch records it, and replay runs the case under it.
#[test]
fn the_simulated_time_limit_is_the_users_to_set_and_replay_keeps_it() {
    // force_1dof's press ends by `until t >= 1 s`: at 0.5 s it has not
    let o = out(&[
        "run",
        "tasks/force_1dof.task",
        "--max-time",
        "0.5",
        "--format",
        "json",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["ending"]["kind"], "time_limit", "{v}");
    assert_eq!(v["sim_time_s"], 0.5);
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("r.json");
    let o = out(&[
        "batch",
        "tasks/force_1dof.task",
        "--max-time",
        "0.5",
        "--json",
        p(&json),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stdout));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(r["max_time_s"], 0.5);
    let id = r["cases"][0]["id"].as_str().unwrap().to_string();
    let o = out(&["run", "--replay", p(&json), &id, "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["ending"]["kind"], "time_limit", "{v}");
    assert_eq!(v["sim_time_s"], 0.5);
    // replay takes the limit from the report, not the command line
    let o = out(&["run", "--replay", p(&json), &id, "--max-time", "2"]);
    assert_eq!(o.status.code(), Some(2));
    for bad in ["0", "-1", "inf", "NaN"] {
        let o = out(&["run", "tasks/force_1dof.task", "--max-time", bad]);
        assert_eq!(o.status.code(), Some(2), "--max-time {bad}");
    }
}

/// A written file gets the mode any tool's new file would (0666 less the
/// umask, as `File::create` gives), not its temporary file's private 0600;
/// a replaced file keeps its own mode.
#[cfg(unix)]
#[test]
fn outputs_get_a_new_file_s_mode_and_a_replaced_one_keeps_its_own() {
    use std::os::unix::fs::PermissionsExt;
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    let dir = tempfile::tempdir().unwrap();
    let reference = dir.path().join("reference");
    std::fs::File::create(&reference).unwrap();
    let out = dir.path().join("a.json");
    let compile = || {
        tf().args(["compile", "tasks/force_1dof.task", "-o"])
            .arg(&out)
            .assert()
            .success();
    };
    compile();
    assert_eq!(mode(&out), mode(&reference));
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o640)).unwrap();
    compile();
    assert_eq!(mode(&out), 0o640);
}

/// `lint DIR` does not follow links to directories (two links to `..` ran
/// until killed) nor reads a FIFO named `*.task`, names each one it skipped,
/// and lints a link to a file.
#[test]
fn lint_of_a_folder_skips_its_links_to_folders_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().join("cell");
    std::fs::create_dir(&d).unwrap();
    edited(&d, "a.task", "tasks/force_1dof.task", "", "");
    std::os::unix::fs::symlink("..", d.join("up")).unwrap();
    std::os::unix::fs::symlink("..", d.join("up_again")).unwrap();
    std::os::unix::fs::symlink(".", d.join("here")).unwrap();
    std::os::unix::fs::symlink("a.task", d.join("b.task")).unwrap();
    // a FIFO named like a task: reading it would block until someone writes
    assert!(
        std::process::Command::new("mkfifo")
            .arg(d.join("pipe.task"))
            .status()
            .unwrap()
            .success()
    );
    let o = tf()
        .args(["lint", p(&d)])
        .timeout(std::time::Duration::from_secs(60))
        .output()
        .unwrap();
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("2 files checked"), "{err}");
    for link in ["up", "up_again", "here"] {
        let note = format!(
            "note: {}: a link to a directory, not followed",
            d.join(link).display()
        );
        assert!(err.contains(&note), "{link}: {err}");
    }
}

/// Each output that names an input of the same command is refused, and the
/// input is left as it was: `export`, `compile`, `run`, `batch` and `merge`.
#[test]
fn no_output_replaces_an_input_of_its_command() {
    let dir = tempfile::tempdir().unwrap();
    let task = edited(dir.path(), "f.task", "tasks/force_1dof.task", "", "");
    let before = std::fs::read(&task).unwrap();
    let link = dir.path().join("link.task");
    std::os::unix::fs::symlink(&task, &link).unwrap();
    let m = dir.path().join("m.yaml");
    std::fs::write(&m, "cases:\n  - task: f.task\n    expect: pass\n").unwrap();
    let report = dir.path().join("r.json");
    assert_eq!(
        out(&["batch", p(&m), "--json", p(&report)]).status.code(),
        Some(0)
    );
    let report_before = std::fs::read(&report).unwrap();
    for args in [
        vec!["export", p(&task), "--target", "urscript", "-o", p(&task)],
        vec!["export", p(&task), "--target", "rapid", "-o", p(&link)],
        vec!["compile", p(&task), "-o", p(&link)],
        vec!["run", p(&task), "--trace", p(&task)],
        vec!["run", p(&task), "--plot", p(&link)],
        vec!["batch", p(&m), "--json", p(&m)],
        vec!["batch", p(&m), "--junit", p(&task)],
        vec!["merge", p(&report), "--json", p(&report)],
    ] {
        let o = out(&args);
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("an input of this command"), "{args:?}: {err}");
    }
    assert_eq!(std::fs::read(&task).unwrap(), before);
    assert_eq!(std::fs::read(&report).unwrap(), report_before);
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
}

/// An export into a folder is one set: an earlier export's stale phase files
/// go, a link planted in the folder is refused (its target untouched), and
/// a folder holding anything taskframe did not export is refused whole.
#[test]
fn an_export_folder_is_written_as_one_set() {
    let dir = tempfile::tempdir().unwrap();
    let task = edited(dir.path(), "peg.task", "tasks/peg_insertion.task", "", "");
    let o = dir.path().join("out");
    let export = || {
        out(&[
            "export",
            p(&task),
            "--target",
            "ros2-admittance",
            "-o",
            p(&o),
        ])
    };
    let names = || -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(&o)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    assert_eq!(export().status.code(), Some(0));
    let first = names();
    assert!(first.len() >= 3, "{first:?}");
    // an earlier export's phase that this one no longer has
    std::fs::write(
        o.join("peg_insertion_old_phase.yaml"),
        "# Generated by taskframe from an older task\n",
    )
    .unwrap();
    assert_eq!(export().status.code(), Some(0));
    assert_eq!(names(), first);
    // nothing is left beside the folder
    let beside: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(beside.is_empty(), "{beside:?}");
    // a planted link: refused, and the file it names is not written
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, "mine").unwrap();
    std::os::unix::fs::symlink(&victim, o.join(&first[0])).ok();
    std::fs::remove_file(o.join(&first[0])).unwrap();
    std::os::unix::fs::symlink(&victim, o.join(&first[0])).unwrap();
    let r = export();
    assert_eq!(r.status.code(), Some(2), "{}", text(&r.stderr));
    assert!(
        text(&r.stderr).contains("is a symbolic link"),
        "{}",
        text(&r.stderr)
    );
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "mine");
    // a user's file in the folder: refused, kept
    std::fs::remove_file(o.join(&first[0])).unwrap();
    std::fs::write(o.join("notes.md"), "my notes").unwrap();
    let r = export();
    assert_eq!(r.status.code(), Some(2));
    assert!(
        text(&r.stderr).contains("a file taskframe did not export"),
        "{}",
        text(&r.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(o.join("notes.md")).unwrap(),
        "my notes"
    );
}

/// A batch killed (SIGTERM, as a scheduler cancels) at any moment leaves its
/// JSON, JUnit and HTML reports all from the old run or all from the new,
/// and no temporary file: twenty kills near the end of a peg batch, where
/// its reports are made and written (the HTML re-runs the worst cases for
/// their traces), half of them just after the JSON report changed.
/// Written one by one, as before, the other two were then still the old
/// run's.
#[test]
fn a_killed_batch_leaves_the_old_reports_or_the_new_never_a_mix() {
    let dir = tempfile::tempdir().unwrap();
    let (json, junit, html) = (
        dir.path().join("r.json"),
        dir.path().join("r.xml"),
        dir.path().join("r.html"),
    );
    let bin = assert_cmd::cargo::cargo_bin("taskframe");
    let batch = |seed: &str| {
        std::process::Command::new(&bin)
            .current_dir(ROOT)
            .args(["batch", "tasks/peg_jamming.yaml", "--seed", seed])
            .args(["--json", p(&json), "--junit", p(&junit), "--html", p(&html)])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap()
    };
    let start = std::time::Instant::now();
    assert!(batch("1").wait().unwrap().code().is_some());
    // the kills fall from 70 % to 105 % of an uninterrupted run
    let whole = start.elapsed().as_secs_f64();
    // which run a set is from: its master seed in each report
    let seed_of = || -> [Option<u64>; 3] {
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        let master = j["master_seed"].as_u64().unwrap();
        let x = std::fs::read_to_string(&junit).unwrap();
        let h = std::fs::read_to_string(&html).unwrap();
        let in_junit = [1u64, 2].into_iter().find(|s| {
            let id = j["cases"][0]["id"].as_str().unwrap();
            x.contains(&format!("value=\"{}\"", taskframe::batch::run_seed(*s, id)))
        });
        let in_html = [1u64, 2]
            .into_iter()
            .find(|s| h.contains(&format!("seed {s}.")));
        [Some(master), in_junit, in_html]
    };
    assert_eq!(seed_of(), [Some(1); 3]);
    let (mut old, mut new) = (0, 0);
    for k in 0..20u64 {
        let current = seed_of()[0].unwrap();
        let next = if current == 1 { "2" } else { "1" };
        let stamp = || std::fs::metadata(&json).and_then(|m| m.modified()).ok();
        let before = stamp();
        let mut child = batch(next);
        if k % 2 == 0 {
            // anywhere near the end of the run
            std::thread::sleep(std::time::Duration::from_secs_f64(
                whole * (0.7 + 0.35 * k as f64 / 19.0),
            ));
        } else {
            // just after the JSON report is replaced: one by one, the
            // JUnit and HTML reports would still be the old run's
            let deadline =
                std::time::Instant::now() + std::time::Duration::from_secs_f64(2.0 * whole + 5.0);
            while stamp() == before && std::time::Instant::now() < deadline {
                std::thread::sleep(std::time::Duration::from_micros(100));
            }
            std::thread::sleep(std::time::Duration::from_micros(500 * k));
        }
        // SAFETY: signalling a child process we spawned and have not reaped
        unsafe {
            libc_kill(child.id() as i32, 15);
        }
        let _ = child.wait().unwrap();
        let s = seed_of();
        assert!(
            s[0] == s[1] && s[1] == s[2],
            "trial {k}: a mix of reports {s:?}"
        );
        if s[0] == Some(current) {
            old += 1
        } else {
            new += 1
        }
        let tmp: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".tmp"))
            .collect();
        assert!(tmp.is_empty(), "trial {k}: {tmp:?}");
    }
    eprintln!("{old} kills left the old reports, {new} the new");
}
