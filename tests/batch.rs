//! `taskframe batch` (issue 5): deterministic expansion, isolation of cases,
//! shards that merge into the single run, JUnit that CI systems read, atomic
//! reports, located manifest errors, bit-for-bit replay, and the example
//! sweeps checked against the geometry and the chapter's closed forms.

use assert_cmd::Command;
use std::path::{Path, PathBuf};
use taskframe::batch::{self, Shard, manifest};
use taskframe::model::outcome::{Expected, FailReason, Outcome as CaseOutcome};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn tf() -> Command {
    let mut c = Command::cargo_bin("taskframe").unwrap();
    c.current_dir(ROOT).env_remove("SLURM_ARRAY_TASK_ID");
    c.env_remove("JOB_COMPLETION_INDEX");
    c
}

fn run(args: &[&str], code: i32) -> std::process::Output {
    tf().args(args).assert().code(code).get_output().clone()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn json_file(p: &Path) -> serde_json::Value {
    let t = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&t).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A report without what only the clock decides (each case's wall time).
fn without_wall_times(mut v: serde_json::Value) -> serde_json::Value {
    for c in v["cases"].as_array_mut().unwrap() {
        c.as_object_mut().unwrap().remove("wall_time_s");
    }
    v
}

fn load(rel: &str) -> manifest::Manifest {
    match manifest::load(&Path::new(ROOT).join(rel)) {
        Ok(m) => m,
        Err((f, es)) => panic!(
            "{rel}: {}",
            es.iter()
                .map(|e| manifest::render(&f, e, false))
                .collect::<Vec<_>>()
                .join("\n")
        ),
    }
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn path_str(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn expansion_is_deterministic_and_ids_hash_the_content() {
    let a = batch::expand(&load("tasks/peg_sweep.yaml")).unwrap();
    let b = batch::expand(&load("tasks/peg_sweep.yaml")).unwrap();
    assert_eq!(a.len(), 200);
    let key = |cs: &[batch::Case]| -> Vec<(String, u64, Vec<String>)> {
        cs.iter()
            .map(|c| {
                (
                    c.id.clone(),
                    c.seed,
                    c.params.iter().map(|p| p.value.clone()).collect(),
                )
            })
            .collect()
    };
    assert_eq!(key(&a), key(&b));
    let ids: std::collections::HashSet<&str> = a.iter().map(|c| c.id.as_str()).collect();
    assert_eq!(ids.len(), 200, "ids are distinct");
    for c in &a {
        let ovs: Vec<(String, String)> = c
            .params
            .iter()
            .map(|p| (p.path.clone(), p.value.clone()))
            .collect();
        assert_eq!(
            c.id,
            batch::case_id(&c.file.text, &c.task, &ovs, c.entry_seed, c.law)
        );
        assert_eq!(c.seed, batch::run_seed(2026, &c.id));
        // the swept values lie in their declared ranges
        let v = |path: &str| c.params.iter().find(|p| p.path == path).unwrap().number;
        assert!((-1.5..=1.5).contains(&v("tool.peg.start[0]")));
        assert!((0.1..=0.6).contains(&v("environment.hole.friction")));
        assert!((10.02..=10.3).contains(&v("environment.hole.diameter")));
    }
    // another master seed draws other points and other run seeds
    let mut m = load("tasks/peg_sweep.yaml");
    m.seed = 7;
    let c = batch::expand(&m).unwrap();
    assert_ne!(key(&a), key(&c));
    // a case without a sweep keeps its id (it hashes content, not the master
    // seed), but its run seed follows the master seed
    let mut s1 = load("tasks/suite.yaml");
    let one = batch::expand(&s1).unwrap();
    s1.seed = 99;
    let two = batch::expand(&s1).unwrap();
    assert_eq!(one[0].id, two[0].id);
    assert_ne!(one[0].seed, two[0].seed);
}

#[test]
fn results_do_not_depend_on_the_number_of_jobs() {
    let d = tmp();
    let (a, b) = (d.path().join("a.json"), d.path().join("b.json"));
    let m = "tasks/force_robustness.yaml";
    run(&["batch", m, "--jobs", "1", "--json", path_str(&a)], 0);
    run(&["batch", m, "--jobs", "2", "--json", path_str(&b)], 0);
    let (a, b) = (json_file(&a), json_file(&b));
    assert_eq!(a["cases"].as_array().unwrap().len(), 235);
    assert_eq!(without_wall_times(a), without_wall_times(b));
}

/// The JUnit report's cases are built on the batch's threads and assembled
/// in the cases' order: the XML is the same, byte for byte, on any number.
#[test]
fn the_junit_report_does_not_depend_on_the_threads_it_is_built_on() {
    let m = manifest::load(Path::new("tasks/force_robustness.yaml")).unwrap();
    let cases = batch::expand(&m).unwrap();
    let opts = batch::RunOptions::default();
    let results = batch::execute(&cases, 2, |c| batch::run_case(c, &opts), |_, _| {}).unwrap();
    // every case of the manifest is as expected: one in seven is taken not
    // to be, for the failures' messages and descriptions
    let records = cases
        .iter()
        .zip(results)
        .enumerate()
        .map(|(i, (c, r))| {
            let mut rec = batch::CaseRecord::new(c, r);
            rec.as_expected &= i % 7 != 0;
            rec
        })
        .collect();
    let plan = cases.iter().map(|c| c.id.clone()).collect();
    let r = batch::BatchReport::new(&m.path, m.seed, plan, None, records);
    let one = batch::junit(&r, Some("r.json"), 1).unwrap();
    assert_eq!(one.matches("<testsuite ").count(), 2);
    assert_eq!(one.matches("<failure").count(), 34);
    for jobs in [2, 3, 8] {
        assert!(
            batch::junit(&r, Some("r.json"), jobs).unwrap() == one,
            "{jobs} jobs"
        );
    }
}

#[test]
fn shards_merge_into_the_single_run() {
    let d = tmp();
    let p = |n: &str| d.path().join(n);
    let m = "tasks/force_robustness.yaml";
    run(
        &[
            "batch",
            m,
            "--json",
            path_str(&p("all.json")),
            "--junit",
            path_str(&p("all.xml")),
        ],
        0,
    );
    for k in 1..=3 {
        let out = run(
            &[
                "batch",
                m,
                "--shard",
                &format!("{k}/3"),
                "--json",
                path_str(&p(&format!("s{k}.json"))),
            ],
            0,
        );
        assert!(text(&out.stdout).contains(&format!("(shard {k}/3 of 235 cases)")));
    }
    let shard1 = json_file(&p("s1.json"));
    assert_eq!(shard1["cases"].as_array().unwrap().len(), 79); // ⌈235/3⌉
    assert_eq!(shard1["plan"].as_array().unwrap().len(), 235);
    // the shards in any order, one of them twice: the same report as one machine's
    run(
        &[
            "merge",
            path_str(&p("s3.json")),
            path_str(&p("s1.json")),
            path_str(&p("s2.json")),
            path_str(&p("s1.json")),
            "--json",
            path_str(&p("merged.json")),
            "--junit",
            path_str(&p("merged.xml")),
        ],
        0,
    );
    assert_eq!(
        without_wall_times(json_file(&p("merged.json"))),
        without_wall_times(json_file(&p("all.json")))
    );
    let junit = |n: &str| {
        let t = std::fs::read_to_string(p(n)).unwrap();
        strip_times(&t)
    };
    assert_eq!(junit("merged.xml"), junit("all.xml"));

    // a shard missing
    let out = run(
        &[
            "merge",
            path_str(&p("s1.json")),
            path_str(&p("s3.json")),
            "--json",
            path_str(&p("bad.json")),
        ],
        2,
    );
    let err = text(&out.stderr);
    assert!(
        err.contains("78 of 235 cases are in no shard report"),
        "{err}"
    );
    assert!(err.contains("(the batch has 3 shards; 2 given)"), "{err}");
    assert!(!p("bad.json").exists(), "no report from a failed merge");
    // a shard that ran something else for a case
    let mut v = json_file(&p("s2.json"));
    let dup = shard1["cases"][0].clone();
    let mut changed = dup.clone();
    changed["outcome"] = "diverged".into();
    v["cases"].as_array_mut().unwrap().push(changed);
    std::fs::write(p("s2x.json"), v.to_string()).unwrap();
    let out = run(
        &[
            "merge",
            path_str(&p("s1.json")),
            path_str(&p("s2x.json")),
            path_str(&p("s3.json")),
        ],
        2,
    );
    assert!(
        text(&out.stderr).contains(&format!(
            "case {} is case 1 of the plan, which shard 2/3 does not run",
            dup["id"].as_str().unwrap()
        )),
        "{}",
        text(&out.stderr)
    );
    // the same shard given twice with a case that differs
    let mut v = json_file(&p("s1.json"));
    v["cases"][0]["outcome"] = "diverged".into();
    std::fs::write(p("s1y.json"), v.to_string()).unwrap();
    let out = run(
        &[
            "merge",
            "--verify",
            "0",
            path_str(&p("s1.json")),
            path_str(&p("s1y.json")),
            path_str(&p("s2.json")),
            path_str(&p("s3.json")),
        ],
        2,
    );
    assert!(
        text(&out.stderr).contains(&format!(
            "case {} differs between",
            dup["id"].as_str().unwrap()
        )),
        "{}",
        text(&out.stderr)
    );
    // `as_expected` edited against the case's own outcome
    let mut v = json_file(&p("s1.json"));
    let flipped = !v["cases"][0]["as_expected"].as_bool().unwrap();
    v["cases"][0]["as_expected"] = flipped.into();
    std::fs::write(p("s1x.json"), v.to_string()).unwrap();
    let out = run(
        &[
            "merge",
            path_str(&p("s1x.json")),
            path_str(&p("s2.json")),
            path_str(&p("s3.json")),
        ],
        2,
    );
    assert!(
        text(&out.stderr).contains("the report was edited"),
        "{}",
        text(&out.stderr)
    );
    // a shard of another batch
    let other = p("other.json");
    run(
        &[
            "batch",
            m,
            "--seed",
            "5",
            "--shard",
            "2/3",
            "--json",
            path_str(&other),
        ],
        0,
    );
    let out = run(
        &[
            "merge",
            path_str(&p("s1.json")),
            path_str(&other),
            path_str(&p("s3.json")),
        ],
        2,
    );
    assert!(text(&out.stderr).contains("comes from a different batch"));
    // not a report
    std::fs::write(p("junk.json"), "{\"schema\": 3}").unwrap();
    let out = run(&["merge", path_str(&p("junk.json"))], 2);
    assert!(text(&out.stderr).contains("not a batch report"));
}

/// `merge` takes nothing on trust it can check: a measured value edited
/// (found by re-running the shard's cases), a seed edited, a case listed
/// twice in one shard, a shard header that does not fit the others or the
/// cases it holds. Each is refused with its reason and no report.
#[test]
fn merge_refuses_forged_shards() {
    let d = tmp();
    let p = |n: &str| d.path().join(n);
    let m = "tasks/force_robustness.yaml";
    for k in 1..=3 {
        run(
            &[
                "batch",
                m,
                "--shard",
                &format!("{k}/3"),
                "--json",
                path_str(&p(&format!("s{k}.json"))),
            ],
            0,
        );
    }
    let forge = |name: &str, edit: &dyn Fn(&mut serde_json::Value)| {
        let mut v = json_file(&p("s2.json"));
        edit(&mut v);
        std::fs::write(p(name), v.to_string()).unwrap();
        p(name)
    };
    let refused = |shard2: &Path, verify: &str, says: &str| {
        let out = run(
            &[
                "merge",
                "--verify",
                verify,
                path_str(&p("s1.json")),
                path_str(shard2),
                path_str(&p("s3.json")),
                "--json",
                path_str(&p("merged.json")),
            ],
            2,
        );
        let err = text(&out.stderr);
        assert!(err.contains(says), "{says}: {err}");
        assert!(!p("merged.json").exists());
    };
    // the honest shards merge, verified
    run(
        &[
            "merge",
            "--verify",
            "100",
            path_str(&p("s1.json")),
            path_str(&p("s2.json")),
            path_str(&p("s3.json")),
        ],
        0,
    );
    // a measured value nudged (the pass/fail unchanged): every case re-run finds it
    let nudged = forge("measured.json", &|v| {
        let e = &mut v["cases"][5]["verdict"]["expectations"][1];
        let x = e["measured"].as_f64().unwrap();
        e["measured"] = (x * 0.999).into();
        e["value"] = (x * 0.999).into();
    });
    refused(&nudged, "100", "re-runs to");
    // an edited seed
    let seeded = forge("seed.json", &|v| {
        let s = v["cases"][3]["seed"].as_u64().unwrap();
        v["cases"][3]["seed"] = (s ^ 1).into();
    });
    refused(&seeded, "0", "records seed");
    // a case twice in one shard
    let twice = forge("twice.json", &|v| {
        let c = v["cases"][0].clone();
        v["cases"].as_array_mut().unwrap().push(c);
    });
    refused(&twice, "0", "lists case");
    // a header that does not fit: another count, or another shard's index
    let count = forge("count.json", &|v| v["shard"]["count"] = 4.into());
    refused(&count, "0", "does not fit a batch of 3 shards");
    let index = forge("index.json", &|v| v["shard"]["index"] = 1.into());
    refused(&index, "0", "which shard 1/3 does not run");
    // a case dropped from a shard (and no other shard has it)
    let dropped = forge("dropped.json", &|v| {
        v["cases"].as_array_mut().unwrap().pop();
    });
    refused(
        &dropped,
        "0",
        "holds 77 cases, but its shard of the plan has 78",
    );
}

/// JUnit without its `time` attributes (the only thing two runs may differ in).
fn strip_times(xml: &str) -> String {
    let mut out = String::new();
    let mut rest = xml;
    while let Some(i) = rest.find(" time=\"") {
        out.push_str(&rest[..i]);
        let after = &rest[i + 7..];
        let j = after.find('"').unwrap();
        rest = &after[j + 1..];
    }
    out.push_str(rest);
    out
}

#[test]
fn shard_auto_reads_slurm_and_kubernetes() {
    let env = |pairs: &'static [(&'static str, &'static str)]| {
        move |k: &str| {
            pairs
                .iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    };
    let slurm = env(&[
        ("SLURM_ARRAY_TASK_ID", "3"),
        ("SLURM_ARRAY_TASK_COUNT", "4"),
    ]);
    assert_eq!(
        Shard::from_env(slurm, None),
        Ok(Shard { index: 4, count: 4 })
    );
    // `--array=1-4`: ids 1..4 are shards 1..4
    let from_one = env(&[
        ("SLURM_ARRAY_TASK_ID", "1"),
        ("SLURM_ARRAY_TASK_COUNT", "4"),
        ("SLURM_ARRAY_TASK_MIN", "1"),
    ]);
    assert_eq!(
        Shard::from_env(from_one, None),
        Ok(Shard { index: 1, count: 4 })
    );
    let k8s = env(&[("JOB_COMPLETION_INDEX", "0")]);
    assert_eq!(
        Shard::from_env(k8s, Some(5)),
        Ok(Shard { index: 1, count: 5 })
    );
    assert!(
        Shard::from_env(env(&[("JOB_COMPLETION_INDEX", "0")]), None)
            .unwrap_err()
            .to_string()
            .contains("--shard-count")
    );
    assert!(
        Shard::from_env(env(&[("JOB_COMPLETION_INDEX", "5")]), Some(5))
            .unwrap_err()
            .to_string()
            .contains("1 ≤ K ≤ N")
    );
    assert!(Shard::from_env(env(&[]), None).is_err());
    assert!("0/3".parse::<Shard>().is_err() && "4/3".parse::<Shard>().is_err());
    assert!(
        "2-3"
            .parse::<Shard>()
            .unwrap_err()
            .to_string()
            .contains("K/N")
    );
    // every case in exactly one shard
    let s: Vec<Shard> = (1..=3).map(|k| Shard { index: k, count: 3 }).collect();
    for i in 0..20 {
        assert_eq!(s.iter().filter(|sh| sh.owns(i)).count(), 1);
    }

    // and the CLI: shard 2/3 from a Kubernetes index equals `--shard 2/3`
    let d = tmp();
    let (a, b) = (d.path().join("a.json"), d.path().join("b.json"));
    let m = "tasks/force_robustness.yaml";
    run(&["batch", m, "--shard", "2/3", "--json", path_str(&a)], 0);
    tf().args([
        "batch",
        m,
        "--shard",
        "auto",
        "--shard-count",
        "3",
        "--json",
        path_str(&b),
    ])
    .env("JOB_COMPLETION_INDEX", "1")
    .assert()
    .code(0);
    assert_eq!(
        without_wall_times(json_file(&a)),
        without_wall_times(json_file(&b))
    );
    let out = run(&["batch", m, "--shard", "auto"], 2);
    assert!(text(&out.stderr).contains("neither SLURM_ARRAY_TASK_ID"));
}

#[test]
fn a_panicking_case_is_recorded_and_the_batch_goes_on() {
    let cases: Vec<batch::Case> = batch::expand(&load("tasks/force_robustness.yaml"))
        .unwrap()
        .into_iter()
        .take(6)
        .collect();
    let bad = cases[2].id.clone();
    let opts = batch::RunOptions::default();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results = batch::execute(
        &cases,
        2,
        |c| {
            if c.id == bad {
                panic!("a bug in case {}", c.id);
            }
            batch::run_case(c, &opts)
        },
        |_, _| {
            done.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        },
    )
    .unwrap();
    assert_eq!(done.into_inner(), 6, "progress sees every case");
    assert_eq!(results.len(), 6);
    for (c, r) in cases.iter().zip(&results) {
        if c.id == bad {
            assert_eq!(r.outcome, CaseOutcome::Error);
            assert_eq!(r.ending_text(), format!("panicked: a bug in case {bad}"));
        } else {
            assert_ne!(r.outcome, CaseOutcome::Error, "{}", r.ending_text());
            assert!(r.sim_time_s() > 0.3);
        }
    }
    // a panic is not what any case expects: the record says so
    let rec = batch::CaseRecord::new(&cases[2], results[2].clone());
    assert!(!rec.as_expected);
}

#[test]
fn a_case_past_its_wall_clock_limit_is_recorded_and_the_batch_goes_on() {
    let cases: Vec<batch::Case> = batch::expand(&load("tasks/suite.yaml"))
        .unwrap()
        .into_iter()
        .take(4)
        .collect();
    let slow = cases[1].id.clone();
    let results = batch::execute(
        &cases,
        2,
        |c| {
            let opts = batch::RunOptions {
                case_timeout: if c.id == slow { 1e-9 } else { f64::INFINITY },
                ..Default::default()
            };
            batch::run_case(c, &opts)
        },
        |_, _| {},
    )
    .unwrap();
    for (c, r) in cases.iter().zip(&results) {
        if c.id == slow {
            assert_eq!(r.outcome, CaseOutcome::CaseTimeout);
            assert!(
                r.ending_text().contains("wall-clock limit"),
                "{}",
                r.ending_text()
            );
        } else {
            assert_eq!(
                r.outcome,
                CaseOutcome::Pass,
                "{}: {}",
                c.task,
                r.ending_text()
            );
        }
    }
    // through the CLI: every case times out, the report still has them all, exit 1
    let d = tmp();
    let j = d.path().join("t.json");
    let out = run(
        &[
            "batch",
            "tasks/suite.yaml",
            "--case-timeout",
            "1e-9",
            "--json",
            path_str(&j),
        ],
        1,
    );
    assert!(text(&out.stdout).contains("26 cases, 0 as expected"));
    let v = json_file(&j);
    assert!(
        v["cases"]
            .as_array()
            .unwrap()
            .iter()
            .all(|c| c["outcome"] == "case_timeout")
    );
    run(&["batch", "tasks/suite.yaml", "--case-timeout", "-1"], 2);
    // two reports to one file, or into a directory that takes no file, are
    // refused before anything runs
    let dir = tempfile::tempdir().unwrap();
    let same = dir.path().join("r.out");
    let out = run(
        &[
            "batch",
            "tasks/crank.task",
            "--json",
            path_str(&same),
            "--junit",
            path_str(&same),
        ],
        2,
    );
    assert!(
        text(&out.stderr).contains("--json and --junit both write"),
        "{}",
        text(&out.stderr)
    );
    assert!(!same.exists());
    // a pool is never larger than the batch (`--jobs 100000` stalled the machine)
    let out = run(&["batch", "tasks/crank.task", "--jobs", "100000"], 0);
    assert!(
        text(&out.stdout).contains("wall on 1 job)"),
        "{}",
        text(&out.stdout)
    );
    // a limit past what a Duration holds is no limit (it panicked in every case)
    let out = run(&["batch", "tasks/crank.task", "--case-timeout", "1e308"], 0);
    assert!(
        text(&out.stdout).contains("1 cases, 1 as expected"),
        "{}",
        text(&out.stdout)
    );
}

/// The elements and attributes of the JUnit schema Jenkins, GitLab and
/// GitHub's test reporters read (jenkins-junit.xsd), as far as a report uses
/// them; plus `skipped` on `<testsuites>`, which quick-junit 0.8 (cargo
/// nextest's writer) adds and those readers accept (testmo's JUnit format
/// reference lists it).
fn junit_allowed(element: &str) -> Option<(&'static [&'static str], &'static [&'static str])> {
    Some(match element {
        "testsuites" => (
            &[
                "name", "time", "tests", "failures", "disabled", "errors", "skipped",
            ],
            &["testsuite"],
        ),
        "testsuite" => (
            &[
                "name",
                "tests",
                "failures",
                "errors",
                "group",
                "time",
                "disabled",
                "skipped",
                "timestamp",
                "hostname",
                "id",
                "package",
                "file",
                "log",
                "url",
                "version",
            ],
            &["properties", "testcase", "system-out", "system-err"],
        ),
        "testcase" => (
            &[
                "name",
                "classname",
                "assertions",
                "time",
                "status",
                "class",
                "file",
                "line",
                "log",
                "group",
                "url",
            ],
            &["skipped", "error", "failure", "system-out", "system-err"],
        ),
        "failure" | "error" => (&["message", "type"], &[]),
        "properties" => (&[], &["property"]),
        "property" => (&["name", "value"], &[]),
        "system-out" | "system-err" => (&[], &[]),
        _ => return None,
    })
}

fn check_junit(node: roxmltree::Node) {
    let name = node.tag_name().name();
    let (attrs, children) =
        junit_allowed(name).unwrap_or_else(|| panic!("<{name}> is not in the JUnit schema"));
    for a in node.attributes() {
        assert!(attrs.contains(&a.name()), "<{name} {}=…>", a.name());
    }
    for c in node.children().filter(|c| c.is_element()) {
        assert!(
            children.contains(&c.tag_name().name()),
            "<{}> in <{name}>",
            c.tag_name().name()
        );
        check_junit(c);
    }
}

#[test]
fn junit_has_the_structure_ci_systems_read() {
    let d = tmp();
    let (x, j) = (d.path().join("r.xml"), d.path().join("r.json"));
    let out = run(
        &[
            "batch",
            "tests/fixtures/batch/not_as_expected.yaml",
            "--junit",
            path_str(&x),
            "--json",
            path_str(&j),
        ],
        1,
    );
    let summary = text(&out.stdout);
    assert!(
        summary.contains("3 cases, 1 as expected, 2 not"),
        "{summary}"
    );
    assert!(summary.contains(&format!("replay: taskframe run --replay {}", j.display())));
    let xml = std::fs::read_to_string(&x).unwrap();
    let doc = roxmltree::Document::parse(&xml).unwrap();
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "testsuites");
    check_junit(root);
    assert_eq!(root.attribute("tests"), Some("3"));
    assert_eq!(root.attribute("failures"), Some("2"));
    let suites: Vec<_> = root.children().filter(|c| c.is_element()).collect();
    assert_eq!(suites.len(), 3, "a suite per group");
    let mut failures = 0;
    for s in &suites {
        let cases: Vec<_> = s
            .children()
            .filter(|c| c.has_tag_name("testcase"))
            .collect();
        assert_eq!(s.attribute("tests"), Some(cases.len().to_string().as_str()));
        for c in cases {
            let class = c.attribute("classname").unwrap();
            let name = c.attribute("name").unwrap();
            assert!(class.starts_with("taskframe."), "{class}");
            assert!(name.starts_with(&class["taskframe.".len()..]), "{name}");
            c.attribute("time").unwrap().parse::<f64>().unwrap();
            if let Some(f) = c.children().find(|n| n.has_tag_name("failure")) {
                failures += 1;
                let body = f.text().unwrap();
                assert!(f.attribute("message").unwrap().starts_with("expected "));
                assert!(body.contains("replay: taskframe run --replay"), "{body}");
                assert!(body.contains("FAIL "), "the failed expectations: {body}");
                assert!(body.contains("or: taskframe run tests/negative/"), "{body}");
            }
        }
    }
    assert_eq!(failures, 2);
    let screw = doc
        .descendants()
        .find(|n| n.attribute("classname") == Some("taskframe.screw_no_bias"))
        .unwrap();
    let f = screw
        .children()
        .find(|n| n.has_tag_name("failure"))
        .unwrap();
    assert!(
        f.attribute("message")
            .unwrap()
            .contains("`final z < -5.5 mm` measured"),
        "{:?}",
        f.attribute("message")
    );
    // the measured values in their units, with limit and margin: in the
    // case's output and as its suite's properties, keyed by the case's id
    let out = screw
        .children()
        .find(|n| n.has_tag_name("system-out"))
        .and_then(|n| n.text())
        .unwrap();
    let line = out
        .lines()
        .find(|l| l.starts_with("measured `final z < -5.5 mm` = "))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(line.ends_with(" mm"), "{line}");
    assert!(out.contains("limit `final z < -5.5 mm` = -5.5 mm"), "{out}");
    let suite = screw.parent().unwrap();
    let props: Vec<_> = suite
        .descendants()
        .filter(|n| n.has_tag_name("property"))
        .collect();
    assert!(props.iter().any(|p| {
        p.attribute("name")
            .unwrap()
            .ends_with(" measured `final z < -5.5 mm`")
            && p.attribute("value").unwrap().ends_with(" mm")
    }));
}

#[test]
fn reports_are_written_atomically_and_a_failure_keeps_the_old_file() {
    let d = tmp();
    let j = d.path().join("r.json");
    std::fs::write(&j, "the previous report").unwrap();
    // a bad manifest: nothing runs, nothing is written
    run(
        &[
            "batch",
            "tests/fixtures/batch/bad_many.yaml",
            "--json",
            path_str(&j),
        ],
        2,
    );
    assert_eq!(std::fs::read_to_string(&j).unwrap(), "the previous report");
    // an output directory that does not exist: refused before the batch runs
    let nowhere = d.path().join("no/such/dir/r.xml");
    let out = run(
        &["batch", "tasks/suite.yaml", "--junit", path_str(&nowhere)],
        2,
    );
    assert!(text(&out.stderr).contains("does not exist"));
    assert!(text(&out.stdout).is_empty(), "nothing ran");
    // a good run replaces the file whole and leaves no temporary file
    run(
        &[
            "batch",
            "tasks/suite.yaml",
            "--json",
            path_str(&j),
            "--html",
            path_str(&d.path().join("r.html")),
        ],
        0,
    );
    assert_eq!(json_file(&j)["schema"], "taskframe/batch/2");
    let mut names: Vec<String> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["r.html", "r.json"]);
}

#[test]
fn bad_manifests_are_located_errors_before_anything_runs() {
    insta::glob!("fixtures/batch/bad_*.yaml", |path| {
        let rel = path.strip_prefix(ROOT).unwrap();
        let (file, errors) = match manifest::load(rel) {
            Ok(_) => panic!("{} loads", rel.display()),
            Err(x) => x,
        };
        for e in &errors {
            assert!(
                e.span.is_some(),
                "{}: `{}` has no location",
                rel.display(),
                e.message
            );
        }
        let rendered: Vec<String> = errors
            .iter()
            .map(|e| manifest::render(&file, e, false))
            .collect();
        insta::assert_snapshot!(rendered.join("\n\n"));
    });
    // and the CLI: exit 2, nothing on stdout
    let out = run(
        &[
            "batch",
            "--color",
            "never",
            "tests/fixtures/batch/bad_unknown_path.yaml",
        ],
        2,
    );
    assert!(text(&out.stdout).is_empty());
    assert!(text(&out.stderr).contains("bad_unknown_path.yaml:3:12"));
    let out = run(&["batch", "tests/fixtures/batch/no_such.yaml"], 2);
    assert!(text(&out.stderr).contains("cannot read tests/fixtures/batch/no_such.yaml"));
}

/// Run `taskframe ARGS` in `dir`, assert its exit code, return its output.
fn run_in(dir: &Path, args: &[&str], code: i32) -> std::process::Output {
    Command::cargo_bin("taskframe")
        .unwrap()
        .current_dir(dir)
        .args(args)
        .assert()
        .code(code)
        .get_output()
        .clone()
}

/// Copy the peg task and the replay manifest into `dir`, for tests that edit them.
fn replay_fixture(dir: &Path) -> PathBuf {
    let task = std::fs::read_to_string(Path::new(ROOT).join("tasks/peg_insertion.task")).unwrap();
    std::fs::write(dir.join("peg.task"), task).unwrap();
    let m = std::fs::read_to_string(Path::new(ROOT).join("tests/fixtures/batch/replay.yaml"))
        .unwrap()
        .replace("../../../tasks/peg_insertion.task", "peg.task");
    let p = dir.join("replay.yaml");
    std::fs::write(&p, m).unwrap();
    p
}

#[test]
fn replay_reruns_a_case_bit_for_bit() {
    let d = tmp();
    let m = replay_fixture(d.path());
    let in_dir = |args: &[&str], code: i32| run_in(d.path(), args, code);
    in_dir(&["batch", path_str(&m), "--json", "r.json"], 0);
    let report = json_file(&d.path().join("r.json"));
    let cases = report["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 4);
    for rec in cases {
        let id = rec["id"].as_str().unwrap();
        // a unique prefix of the id will do
        let out = in_dir(
            &[
                "run",
                "--replay",
                "r.json",
                &id[..8],
                "--format",
                "json",
                "--trace",
                "a.csv",
            ],
            if rec["outcome"] == "pass" { 0 } else { 1 },
        );
        assert!(text(&out.stderr).contains(&format!("replaying case {id}")));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        // the measured values are the report's, to the last bit
        let measured = |v: &serde_json::Value| -> Vec<(String, Option<f64>)> {
            v["expectations"]
                .as_array()
                .unwrap()
                .iter()
                .map(|e| (e["text"].to_string(), e["measured"].as_f64()))
                .collect()
        };
        assert_eq!(measured(&v), measured(&rec["verdict"]), "{id}");
        assert_eq!(v["verdict"], rec["outcome"]);
        assert_eq!(v["sim_time_s"], rec["verdict"]["sim_time_s"]);
        // and the trace is the trace of the plain run command the report gives
        let mut args: Vec<String> = vec![
            "run".into(),
            rec["file"].as_str().unwrap().into(),
            "--task".into(),
            rec["task"].as_str().unwrap().into(),
            "--seed".into(),
            rec["seed"].to_string(),
            "--trace".into(),
            "b.csv".into(),
        ];
        for p in rec["params"].as_array().unwrap() {
            args.push("--set".into());
            args.push(format!(
                "{}={}",
                p["path"].as_str().unwrap(),
                p["value"].as_str().unwrap()
            ));
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        in_dir(&args, if rec["outcome"] == "pass" { 0 } else { 1 });
        let (a, b) = (
            std::fs::read(d.path().join("a.csv")).unwrap(),
            std::fs::read(d.path().join("b.csv")).unwrap(),
        );
        assert!(a.len() > 1000);
        assert!(
            a == b,
            "{id}: the replayed trace differs from the run command's"
        );
    }
    // a prefix of several ids, or of none
    let out = in_dir(&["run", "--replay", "r.json", "zz"], 2);
    assert!(text(&out.stderr).contains("no case `zz` among its 4 cases"));
    // the replay takes everything from the report
    let id = cases[0]["id"].as_str().unwrap();
    let out = in_dir(&["run", "--replay", "r.json", id, "--seed", "3"], 2);
    assert!(text(&out.stderr).contains("drop --seed"));
    // a forged seed: refused, it would replay another run
    let mut forged = report.clone();
    let s = forged["cases"][0]["seed"].as_u64().unwrap();
    forged["cases"][0]["seed"] = (s ^ 1).into();
    std::fs::write(d.path().join("forged.json"), forged.to_string()).unwrap();
    let out = in_dir(&["run", "--replay", "forged.json", id], 2);
    assert!(
        text(&out.stderr).contains("the report was edited"),
        "{}",
        text(&out.stderr)
    );
    // the task file changed since: refused, it would not be the same run
    let task = d.path().join("peg.task");
    let t = std::fs::read_to_string(&task).unwrap();
    std::fs::write(&task, t.replace("friction 0.2", "friction 0.25")).unwrap();
    let out = in_dir(&["run", "--replay", "r.json", id], 2);
    assert!(
        text(&out.stderr).contains("changed since the report was written"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn the_suite_is_as_expected_with_every_report() {
    let d = tmp();
    let p = |n: &str| d.path().join(n);
    let out = run(
        &[
            "batch",
            "tasks/suite.yaml",
            "--junit",
            path_str(&p("r.xml")),
            "--json",
            path_str(&p("r.json")),
            "--html",
            path_str(&p("r.html")),
        ],
        0,
    );
    let s = text(&out.stdout);
    assert!(s.contains("26 cases, 26 as expected, 0 not"), "{s}");
    assert!(s.contains("negative controls      8      0      8"), "{s}");
    let v = json_file(&p("r.json"));
    let cases = v["cases"].as_array().unwrap();
    assert!(cases.iter().all(|c| c["as_expected"] == true));
    // every example once: each task of tasks/ appears
    for f in manifest::task_files(&Path::new(ROOT).join("tasks")).unwrap() {
        let name = f.file_stem().unwrap().to_str().unwrap();
        assert!(
            cases
                .iter()
                .any(|c| c["file"] == format!("tasks/{name}.task")),
            "{name}"
        );
    }
    // each expectation carries its measured value; each case its phases and times
    let screw = cases.iter().find(|c| c["task"] == "screw_driving").unwrap();
    assert!(
        screw["verdict"]["expectations"][0]["measured"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    assert_eq!(screw["verdict"]["phases"][0]["name"], "engage");
    assert!(screw["verdict"]["sim_time_s"].as_f64().unwrap() > 1.0);
    assert!(screw["wall_time_s"].as_f64().unwrap() > 0.0);
    // the HTML page is self-contained: inline SVG, no scripts, nothing fetched
    let html = std::fs::read_to_string(p("r.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.matches("<svg").count() >= 3, "the worst cases' traces");
    for bad in ["<script", "<link", "src=", "href=", "<img"] {
        assert!(!html.contains(bad), "{bad}");
    }
    assert!(html.contains("Worst cases") && html.contains("peg_position_control"));
}

#[test]
fn a_directory_runs_every_task_once_expecting_pass() {
    let out = run(&["batch", "tasks"], 0);
    let s = text(&out.stdout);
    assert!(s.contains("batch tasks: 18 cases, 18 as expected"), "{s}");
    let out = run(&["batch", "tasks/two_link_stall.task"], 0);
    assert!(text(&out.stdout).contains("2 cases, 2 as expected"));
    let out = run(&["batch", "tests/negative"], 1);
    assert!(text(&out.stdout).contains("8 cases, 0 as expected, 8 not"));
    let d = tmp();
    let out = run(&["batch", path_str(d.path())], 2);
    assert!(text(&out.stderr).contains("no *.task files"));
}

#[test]
fn the_peg_sweep_succeeds_where_the_chamfer_catches_the_peg_unless_it_wedges() {
    // a 10 mm peg meets the 1 mm chamfer of a hole of diameter D (or drops
    // into the bore) only if |x0| < 1 mm + (D − 10 mm)/2; beyond, its bottom
    // face lands on the part's outer edge and no insertion can follow the
    // plan: every such case fails. Inside, the peg slides in, unless the
    // torque servo, rotating the peg to null the chamfer's moment about its
    // tip, brings it into two-point contact at a tilt above c/μ, where
    // Whitney's wedging holds it: such a case times out in the insert phase
    // (it is neither aborted nor diverged), and it needs a tight, rough hole
    let cases = batch::expand(&load("tasks/peg_sweep.yaml")).unwrap();
    let results = batch::execute(
        &cases,
        0,
        |c| batch::run_case(c, &batch::RunOptions::default()),
        |_, _| {},
    )
    .unwrap();
    let (mut inside, mut outside, mut wedged, mut wrong) = (0, 0, 0, Vec::new());
    let timeout = Expected::Fail(Some(FailReason::Timeout));
    for (c, r) in cases.iter().zip(&results) {
        let v = |path: &str| c.params.iter().find(|p| p.path == path).unwrap().number;
        let (x0, d) = (v("tool.peg.start[0]"), v("environment.hole.diameter"));
        let mu = v("environment.hole.friction");
        let edge = 1.0 + (d - 10.0) / 2.0;
        let margin = x0.abs() - edge;
        if margin.abs() < 0.05 {
            continue; // within 50 µm of the edge, where the rim rides the corner
        }
        // the clearance ratio over μ: the tilt above which two-point contact wedges
        let wedge_tilt = (d - 10.0) / d / mu;
        let ok = if margin > 0.0 {
            outside += 1;
            r.outcome == CaseOutcome::Fail
        } else {
            inside += 1;
            if r.outcome == CaseOutcome::Pass {
                true
            } else {
                wedged += 1;
                batch::meets(&timeout, r) && wedge_tilt < 0.02
            }
        };
        if !ok {
            wrong.push(format!(
                "x0 {x0:.3} mm, D {d:.3} mm, mu {mu:.2}: {}",
                r.ending_text()
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    assert!(
        inside > 100 && outside > 25 && wedged * 20 < inside,
        "{inside} inside ({wedged} wedged), {outside} outside"
    );
}

#[test]
fn the_jamming_sweep_fails_where_whitneys_conditions_put_wedging_and_jamming() {
    // tasks/peg_jamming.task: a 10 mm peg (d) in a 10.1 mm hole (D), c = (D −
    // d)/D, an RCC wrist centred at the tip (lateral K_x = 24 N/mm, rocking
    // K_θ = 30 N·m/rad), driven down by position control, aborting at F = 50 N.
    // Whitney (1982), quasi-static, each condition derived independently:
    // - wedging needs the two contacts' friction cones to overlap, l < μ d at
    //   the first two-point contact l₀ = c D/θ₀: θ₀ > c/μ. It is necessary,
    //   not sufficient (the peg must be driven into the wedge); we expect
    //   every case beyond twice that tilt to stick;
    // - two-point jamming: deeper in, the bore straightens the peg to θ = c D/l
    //   and the wrist pushes back with M = K_θ (θ₀ − θ); the contacts carry
    //   N = M/l each and the push needed, 2 μ N, peaks at l = 2 l₀ at
    //   F₂ = μ K_θ θ₀²/(2 c D);
    // - chamfer jamming (one-point): the chamfer must push the tip over by s =
    //   |x₀| − (D − d)/2 against the wrist, F_x = K_x s, which on a 45° face
    //   with friction takes F₁ = F_x (1 + μ)/(1 − μ).
    // A case passes where none can happen (θ₀ < 0.8 c/μ, F₂ and F₁ below 0.8
    // F); fails where any must (θ₀ > 2 c/μ, F₂ > 1.6 F, F₁ > 1.25 F: F₂ is a
    // peak estimate that neglects the wrist's lateral give); between, either.
    let cases = batch::expand(&load("tasks/peg_jamming.yaml")).unwrap();
    assert!(cases.len() >= 200);
    let results = batch::execute(
        &cases,
        0,
        |c| batch::run_case(c, &batch::RunOptions::default()),
        |_, _| {},
    )
    .unwrap();
    let (d, big_d, k_theta, k_x, limit) = (10e-3, 10.1e-3, 30.0, 24e3, 50.0);
    let c = (big_d - d) / big_d;
    let (mut passes, mut wedges, mut jams, mut wrong) = (0, 0, 0, Vec::new());
    for (case, r) in cases.iter().zip(&results) {
        let v = |path: &str| case.params.iter().find(|p| p.path == path).unwrap().number;
        let mu = v("environment.hole.friction");
        let theta = v("tool.peg.orientation[1]").to_radians();
        let x0 = v("tool.peg.start[0]") * 1e-3;
        let two_point = mu * k_theta * theta * theta / (2.0 * c * big_d);
        let chamfer = k_x * (x0.abs() - (big_d - d) / 2.0).max(0.0) * (1.0 + mu) / (1.0 - mu);
        let wedge = theta / (c / mu);
        let failed = r.outcome == CaseOutcome::Fail;
        let predicted = if wedge > 2.0 {
            wedges += 1;
            Some(true)
        } else if two_point > 1.6 * limit || chamfer > 1.25 * limit {
            jams += 1;
            Some(true)
        } else if wedge < 0.8 && two_point < 0.8 * limit && chamfer < 0.8 * limit {
            passes += 1;
            Some(false)
        } else {
            None
        };
        if predicted.is_some_and(|p| p != failed) {
            wrong.push(format!(
                "mu {mu:.2}, tilt {:.2} deg, x0 {:.2} mm: {} (θ/(c/μ) {wedge:.2}, F2 {two_point:.0} N, F1 {chamfer:.0} N)",
                theta.to_degrees(),
                x0 * 1e3,
                r.ending_text()
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    // each region is mapped, not just one
    assert!(
        passes > 40 && wedges > 30 && jams > 20,
        "{passes} free, {wedges} wedging, {jams} jamming"
    );
}

#[test]
fn the_force_robustness_grid_has_the_chapters_two_edges() {
    // the grid entry of tasks/force_robustness.yaml: k^/k over 1/4..4, m^/m over 2/3..3/2
    let m = load("tasks/force_robustness.yaml");
    let cases: Vec<batch::Case> = batch::expand(&m)
        .unwrap()
        .into_iter()
        .filter(|c| c.group == "robustness (grid)")
        .collect();
    assert_eq!(cases.len(), 35);
    let results = batch::execute(
        &cases,
        0,
        |c| batch::run_case(c, &batch::RunOptions::default()),
        |_, _| {},
    )
    .unwrap();
    let lambda = 2.0 * std::f64::consts::PI * 60.0;
    let measured = |r: &batch::CaseResult, prefix: &str| {
        r.expectations()
            .iter()
            .find(|x| x.text.starts_with(prefix))
            .and_then(|x| x.measured)
            .unwrap()
    };
    let mut peaks_at_unit_mass = Vec::new();
    for (c, r) in cases.iter().zip(&results) {
        let v = |path: &str| c.params.iter().find(|p| p.path == path).unwrap().number;
        let (k_ratio, m_ratio) = (
            v("environment.wall.stiffness.estimate") / 1e4,
            v("plant.model.mass"),
        );
        let peak = measured(r, "max fz");
        if (m_ratio - 1.0).abs() < 1e-9 {
            peaks_at_unit_mass.push((k_ratio, peak));
        }
        if (k_ratio - 1.0).abs() < 1e-9 {
            // exact k^: critically damped whatever m^ (ζ = √(m^/m) ≥ 0.8 … ≤ 1.22 barely rings)
            assert_eq!(r.outcome, CaseOutcome::Pass, "m^/m {m_ratio}");
        }
        if k_ratio < 0.3 {
            // underestimated fourfold: the stiffness term ×4, the loop rings past 12 N
            assert!(peak > 12.0, "k^/k {k_ratio}, m^/m {m_ratio}: peak {peak}");
        }
        if k_ratio > 3.9 {
            // overestimated fourfold: F~'' + (m^/m)2λ F~' + (m^/m)(λ²/4) F~ = 0,
            // overdamped; from F~(0) = −10 N, F~'(0) = 0 the force when `hold`
            // begins (t = 0.04 s) is the closed form, and below 9 N
            let (c1, w2) = (m_ratio * 2.0 * lambda, m_ratio * lambda * lambda / 4.0);
            let disc = (c1 * c1 / 4.0 - w2).sqrt();
            let (p1, p2) = (c1 / 2.0 - disc, c1 / 2.0 + disc);
            let t = 0.04;
            let f = 10.0 - 10.0 * (p2 * (-p1 * t).exp() - p1 * (-p2 * t).exp()) / (p2 - p1);
            let hold_min = measured(r, "min fz");
            assert!(
                (hold_min - f).abs() < 0.05,
                "m^/m {m_ratio}: measured {hold_min} N, closed form {f} N"
            );
            assert!(hold_min < 9.0 && r.outcome == CaseOutcome::Fail);
        }
    }
    // lowering k^ raises the effective bandwidth: the peak grows monotonically
    peaks_at_unit_mass.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert_eq!(peaks_at_unit_mass.len(), 7);
    for w in peaks_at_unit_mass.windows(2) {
        assert!(w[0].1 >= w[1].1 - 1e-9, "{peaks_at_unit_mass:?}");
    }
}

#[test]
fn the_documented_manifest_is_valid() {
    let readme = std::fs::read_to_string(Path::new(ROOT).join("docs/batches.md")).unwrap();
    let start = readme
        .find("```yaml\nseed: 2026")
        .expect("the manifest example")
        + 8;
    let end = start + readme[start..].find("```").unwrap();
    let file = taskframe::source::SourceFile::new("docs/batches.md", &readme[start..end]);
    let m = match manifest::parse(&file, &Path::new(ROOT).join("tasks")) {
        Ok(m) => m,
        Err(es) => panic!("{:?}", es),
    };
    let cases = batch::expand(&m).unwrap();
    assert_eq!(cases.len(), 200);
    assert_eq!(cases[0].params.len(), 4, "one fixed, three swept");
}

#[test]
fn sweep_scatters_use_a_log_axis_only_for_log_spread_values() {
    // k̂_E is swept log-uniformly over 16×: a log axis; the jamming sweep's
    // friction (0.05–0.6) and tilt (0–4°) are uniform: linear axes
    let d = tmp();
    let (a, b) = (d.path().join("a.html"), d.path().join("b.html"));
    run(
        &[
            "batch",
            "tasks/force_robustness.yaml",
            "--html",
            path_str(&a),
        ],
        0,
    );
    run(
        &["batch", "tasks/peg_jamming.yaml", "--html", path_str(&b)],
        0,
    );
    let a = std::fs::read_to_string(&a).unwrap();
    let b = std::fs::read_to_string(&b).unwrap();
    assert!(
        a.contains("stiffness.estimate [N/m] (log scale)"),
        "no log axis for k̂_E"
    );
    assert!(!b.contains("(log scale)"), "a log axis for a uniform sweep");
    assert!(b.contains("environment.hole.friction") && b.contains("tool.peg.orientation[1] [deg]"));
}

/// Labels are data: a 70 000-character group name and one with terminal
/// escape sequences are shown cut and escaped, and the summary is written
/// (the long one panicked after every case had run).
#[test]
fn labels_are_shown_cut_and_escaped() {
    let dir = tempfile::tempdir().unwrap();
    let task = Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks/crank.task");
    let manifest = |label: &str| {
        let p = dir.path().join(format!("m{}.yaml", label.len()));
        std::fs::write(
            &p,
            format!(
                "seed: 1\ncases:\n  - task: {}\n    label: \"{label}\"\n    expect: pass\n",
                task.display()
            ),
        )
        .unwrap();
        p
    };
    let long = manifest(&"a".repeat(70_000));
    let out = run(&["batch", path_str(&long)], 0);
    let s = text(&out.stdout);
    assert!(
        s.contains(&format!("{}…", "a".repeat(60))),
        "{}",
        &s[..s.len().min(400)]
    );
    let esc = manifest("x\\e[31mred\\e[0m");
    let out = run(&["batch", path_str(&esc)], 0);
    let s = text(&out.stdout);
    assert!(
        !s.contains('\u{1b}') && s.contains("x\\u{1b}[31mred"),
        "{s}"
    );
}

/// A random sweep's values are rounded to six significant digits (the
/// docs/batches.md's claim): the mantissa of every drawn value has at most six.
#[test]
fn random_sweep_values_have_six_significant_digits() {
    let cases = batch::expand(&load("tasks/force_robustness.yaml")).unwrap();
    let mut drawn = 0;
    for c in &cases {
        for p in &c.params {
            let m = format!("{:e}", p.number);
            let mantissa = m.split('e').next().unwrap().replace(['-', '.'], "");
            assert!(mantissa.len() <= 6, "{} = {m}", p.path);
            drawn += 1;
        }
    }
    // and a random sweep does draw values that need all six
    assert!(drawn > 200);
    assert!(cases.iter().flat_map(|c| &c.params).any(|p| {
        let m = format!("{:e}", p.number);
        m.split('e').next().unwrap().replace(['-', '.'], "").len() == 6
    }));
}

/// A report's relative task paths are relative to where the batch ran (the
/// report's `root`): `run --replay` finds them from any directory, and from
/// beside the report when the tree moved with it.
#[test]
fn replay_works_from_any_directory() {
    let d = tmp();
    replay_fixture(d.path());
    let report = d.path().join("r.json");
    Command::cargo_bin("taskframe")
        .unwrap()
        .current_dir(d.path())
        .args(["batch", "replay.yaml", "--json", "r.json"])
        .assert()
        .code(0);
    let v = json_file(&report);
    let file = v["cases"][0]["file"].as_str().unwrap();
    assert!(
        !Path::new(file).is_absolute() && file.ends_with("peg.task"),
        "{file}"
    );
    let id = v["cases"][0]["id"].as_str().unwrap().to_string();
    let expected = if v["cases"][0]["outcome"] == "pass" {
        0
    } else {
        1
    };
    // from another directory entirely
    let elsewhere = tmp();
    Command::cargo_bin("taskframe")
        .unwrap()
        .current_dir(elsewhere.path())
        .args(["run", "--replay"])
        .arg(&report)
        .arg(&id)
        .assert()
        .code(expected);
    // the tree moved with its report: found beside the report
    let moved = tmp();
    for f in ["peg.task", "r.json"] {
        std::fs::copy(d.path().join(f), moved.path().join(f)).unwrap();
    }
    drop(d);
    Command::cargo_bin("taskframe")
        .unwrap()
        .current_dir(elsewhere.path())
        .args(["run", "--replay"])
        .arg(moved.path().join("r.json"))
        .arg(&id)
        .assert()
        .code(expected);
}

/// `merge` is its own command: a directory named `merge` is batched like
/// any other, and `batch merge` without one says where merging went.
#[test]
fn a_directory_named_merge_is_a_batch() {
    let d = tmp();
    let dir = d.path().join("merge");
    std::fs::create_dir(&dir).unwrap();
    std::fs::copy(
        Path::new(ROOT).join("tasks/force_1dof.task"),
        dir.join("f.task"),
    )
    .unwrap();
    let out = Command::cargo_bin("taskframe")
        .unwrap()
        .current_dir(d.path())
        .args(["batch", "merge"])
        .assert()
        .code(0)
        .get_output()
        .clone();
    assert!(
        text(&out.stdout).contains("1 case"),
        "{}",
        text(&out.stdout)
    );
    let out = run(&["batch", "merge"], 2);
    assert!(text(&out.stderr).contains("taskframe merge SHARD.json"));
}

/// `as:` runs an entry's cases under an export target's law. force_robustness
/// (k_E = 1e4 N/m estimated, declared within ×2) swept over its true
/// stiffness's range under ros2's admittance rule: each case's verdict is,
/// to the last bit, the one `driver::export` → `target_program` →
/// `simulate_target` gives for the same override (the path `run --as`
/// takes), the ids differ from the own-law cases', the record names its
/// law and its run command has `--as`, and `run --replay` re-runs it under
/// that law. An export the target refuses is the case's error, naming the
/// rule.
#[test]
fn a_batch_runs_cases_under_a_targets_law() {
    let d = tmp();
    let task =
        std::fs::read_to_string(Path::new(ROOT).join("tasks/force_robustness.task")).unwrap();
    std::fs::write(d.path().join("fr.task"), &task).unwrap();
    let crank = std::fs::read_to_string(Path::new(ROOT).join("tasks/crank.task")).unwrap();
    std::fs::write(d.path().join("crank.task"), &crank).unwrap();
    let grid = "    sweep:\n      grid:\n        environment.wall.stiffness: [5e3 N/m, 1e4 N/m, 2e4 N/m]\n";
    let m = format!(
        "seed: 3\ncases:\n  - task: fr.task\n    as: ros2-admittance\n{grid}    expect: any\n  - task: fr.task\n{grid}    expect: any\n  - task: crank.task\n    as: ros2-admittance\n    expect: any\n"
    );
    std::fs::write(d.path().join("m.yaml"), m).unwrap();
    let in_dir = |args: &[&str], code: i32| run_in(d.path(), args, code);
    // the refused crank is an error, which no `expect` but `error` accepts
    in_dir(&["batch", "m.yaml", "--json", "r.json"], 1);
    let report = json_file(&d.path().join("r.json"));
    let cases = report["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 7);
    let file = taskframe::source::SourceFile::new("fr.task", task.clone());
    let target = taskframe::export::Target::Ros2Admittance;
    let mut outcomes = Vec::new();
    for rec in &cases[..3] {
        assert_eq!(rec["as"], "ros2-admittance");
        let cmd = rec["run_command"].as_str().unwrap();
        assert!(cmd.contains(" --as ros2-admittance"), "{cmd}");
        let value = rec["params"][0]["value"].as_str().unwrap();
        let set: [taskframe::driver::Override; 1] = [format!("environment.wall.stiffness={value}")
            .parse()
            .unwrap()];
        let ex = taskframe::driver::export(&file, None, &set, target, &Default::default()).unwrap();
        let (art, program) = taskframe::driver::target_program(&ex, target).unwrap();
        let opts = taskframe::sim::Options {
            seed: rec["seed"].as_u64().unwrap(),
            ..Default::default()
        };
        let run = taskframe::driver::simulate_target(&art, &program, &opts, &mut |_| {}).unwrap();
        let measured: Vec<Option<f64>> = rec["verdict"]["expectations"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["measured"].as_f64())
            .collect();
        let ours: Vec<Option<f64>> = run
            .verdict
            .expectations
            .iter()
            .map(|c| c.measured)
            .collect();
        assert_eq!(measured, ours, "{value}");
        outcomes.push((
            value.to_string(),
            rec["outcome"].as_str().unwrap().to_string(),
        ));
    }
    // `export --verify` stops at the soft end's failure; the sweep shows the
    // stiff end fails too (max fz 12.08 N over its 12 N): only nominal passes
    assert_eq!(
        outcomes,
        [
            ("5e3 N/m".to_string(), "fail".to_string()),
            ("1e4 N/m".into(), "pass".into()),
            ("2e4 N/m".into(), "fail".into())
        ]
    );
    for (a, b) in cases[..3].iter().zip(&cases[3..6]) {
        assert_ne!(a["id"], b["id"]);
        assert!(b.get("as").is_none(), "{b}");
    }
    let refused = &cases[6];
    assert_eq!(refused["outcome"], "error");
    let why = refused.to_string();
    assert!(why.contains("refused") && why.contains("TF1002"), "{why}");
    // the replay runs under the recorded law
    let id = cases[0]["id"].as_str().unwrap();
    let out = in_dir(&["run", "--replay", "r.json", id, "--format", "json"], 1);
    assert!(text(&out.stderr).contains("running as ros2-admittance"));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["expectations"], cases[0]["verdict"]["expectations"]);
    // and `batch --as` puts every entry without its own `as:` under the law
    in_dir(
        &["batch", "fr.task", "--as", "urscript", "--json", "u.json"],
        1,
    );
    let u = json_file(&d.path().join("u.json"));
    assert_eq!(u["cases"][0]["as"], "urscript");
}
