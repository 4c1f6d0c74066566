//! `taskframe falsify` and the robustness margins it minimises, against
//! references outside the code: the exact zero-order-hold discretization of
//! the 1-DOF force loop (7-13), (7-14), (7-19), written here, for the
//! planted failure of `tests/fixtures/falsify/force_loop_edge.task`; replay
//! of every counterexample bit for bit; shrinking that never returns a
//! passing case; a robust task with no false failure.

mod support;

use std::sync::Arc;
use support::{cli, json, tmp};
use taskframe::falsify::{self, Settings};

const EDGE: &str = "tests/fixtures/falsify/force_loop_edge.task";

/// The planted task's loop, as the chapter writes it, sampled exactly: m ẍ
/// = F_n − k x between ticks (a spring wall, x < 0 in contact), F_n held
/// from tick n, F_n = −F_E + (m̂/k̂)(α_D·(−k̂ ẋ) + α_P (F_E − F_d)) (7-19)
/// with Ḟ_E ≈ −k̂ ẋ (7-17), F_E = −k x. Returns the largest contact force
/// over the ticks of `seconds` (the samples `max fz` reads), from rest at
/// the wall at zero force.
fn peak_force(m: f64, k: f64, seconds: f64) -> f64 {
    let (m_hat, k_hat, f_d, rate) = (1.0, 1e4, 10.0, 1000.0);
    let lambda = 2.0 * std::f64::consts::PI * 80.0;
    let (a_p, a_d) = (lambda * lambda, 2.0 * lambda); // force damping ratio 1
    let t = 1.0 / rate;
    let w = (k / m).sqrt();
    let (c, s) = ((w * t).cos(), (w * t).sin());
    let (mut x, mut v, mut peak) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..(seconds * rate).round() as usize {
        let f_e = (-k * x).max(0.0);
        peak = peak.max(f_e);
        let f = -f_e + m_hat / k_hat * (a_d * (-k_hat * v) + a_p * (f_e - f_d));
        // x(t) = x_p + (x − x_p) cos ωt + (v/ω) sin ωt, x_p = F/k
        let xp = f / k;
        let (x1, v1) = (xp + (x - xp) * c + v / w * s, -(x - xp) * w * s + v * c);
        x = x1;
        v = v1;
    }
    peak
}

/// The stiffness above which the peak passes `limit` at the mass `m`
/// (bisection on a log scale between the nominal 1e4 N/m and the range's top).
fn boundary(m: f64, limit: f64) -> f64 {
    let (mut lo, mut hi) = (1e4f64, 1e4 / 0.13);
    assert!(peak_force(m, lo, 2.0) < limit && peak_force(m, hi, 2.0) > limit);
    for _ in 0..60 {
        let mid = (lo * hi).sqrt();
        if peak_force(m, mid, 2.0) > limit {
            hi = mid
        } else {
            lo = mid
        }
    }
    hi
}

fn edge_problem(seed: u64) -> falsify::Problem {
    let file = Arc::new(support::read(EDGE));
    falsify::problem(file, None, &[], &[], seed, None).unwrap()
}

/// The failing share of the planted task's declared box (log-uniform in
/// mass and stiffness), from the reference model on a 200 × 200 grid.
fn failing_share() -> f64 {
    let n = 200;
    let (m0, m1, k0, k1) = (0.8f64, 1.25f64, 1e4f64 / 1.5, 1e4f64 / 0.13);
    let mut fail = 0;
    for i in 0..n {
        for j in 0..n {
            let m = m0 * (m1 / m0).powf((i as f64 + 0.5) / n as f64);
            let k = k0 * (k1 / k0).powf((j as f64 + 0.5) / n as f64);
            fail += usize::from(peak_force(m, k, 2.0) >= 19.0);
        }
    }
    fail as f64 / (n * n) as f64
}

#[test]
fn the_reference_model_agrees_with_the_simulator_at_the_nominal_and_near_the_edge() {
    // the simulator's `max fz` against the discretization above: 10 N at
    // the nominal (critically damped, no overshoot) and the ringing peak
    // below the edge, within 1 % (the plant is integrated in substeps)
    for k in [1e4, 5e4, 7.5e4] {
        let set = format!("environment.wall.stiffness={k} N/m");
        let p = support::prepare(&support::read(EDGE), None, &[&set]);
        let (_, v) = support::run(&p.artifact, 0);
        let sim = v.expectations[1].measured.unwrap();
        let reference = peak_force(1.0, k, 2.0);
        assert!(
            (sim - reference).abs() < 0.01 * reference,
            "k = {k}: simulated {sim} N, reference {reference} N"
        );
    }
}

#[test]
fn falsify_finds_the_planted_failure_far_sooner_than_uniform_sampling() {
    let p = failing_share();
    // the planted region is narrow: under 1 % of the box
    assert!(p > 0.003 && p < 0.01, "failing share {p}");
    // uniform sampling needs n for a 95 % chance of one failure
    let n95 = (0.05f64.ln() / (1.0 - p).ln()).ceil() as usize;
    let first = |seed, corners| {
        falsify::falsify(
            &edge_problem(seed),
            &Settings {
                budget: 100,
                corners,
                ..Settings::default()
            },
            &|_, _| {},
        )
        .unwrap()
        .first_failure
    };
    // the design's ends of each range (the others nominal) reach the band
    for seed in [0, 1, 2] {
        let n = first(seed, true).expect("a failure");
        assert!(
            n * 10 <= n95,
            "seed {seed}: first failure after {n}, uniform needs {n95}"
        );
    }
    // and the cross-entropy search alone, at the median of five seeds
    let mut alone: Vec<usize> = (0..5)
        .map(|seed| first(seed, false).unwrap_or(usize::MAX))
        .collect();
    alone.sort_unstable();
    assert!(
        alone[2] * 10 <= n95,
        "without the design: {alone:?}, uniform needs {n95}"
    );
}

#[test]
fn the_minimal_counterexample_sits_at_the_analytic_boundary() {
    let r = falsify::falsify(&edge_problem(0), &Settings::default(), &|_, _| {}).unwrap();
    let c = r.counterexample.as_ref().expect("a counterexample");
    // shrunk to the nominal mass: only the stiffness is overridden
    assert_eq!(c.set.len(), 1, "{:?}", c.set);
    let k = c.values["environment.wall.stiffness"];
    let k_star = boundary(1.0, 19.0);
    // just beyond the boundary: the bisection's last step is 2.0/256 of the
    // log range (0.8 %), and the simulator and the reference agree to 1 %
    assert!(
        k >= 0.98 * k_star && k <= 1.03 * k_star,
        "k = {k}, boundary {k_star}"
    );
    // and its margin is small: the run fails, barely
    let m = c.margin.unwrap();
    assert!(m < 0.0 && m > -0.6, "margin {m}");
}

#[test]
fn every_counterexample_replays_bit_for_bit_and_fails() {
    let dir = tmp();
    let out = cli(
        &[
            "falsify",
            EDGE,
            "--budget",
            "30",
            "--seed",
            "5",
            "--format",
            "json",
            "-o",
            dir.path().to_str().unwrap(),
        ],
        1,
    );
    let r = json(&out.stdout);
    let c = &r["counterexample"];
    assert!(c["margin"].as_f64().unwrap() < 0.0);
    // the run command, as written, through a shell (its quoting is the
    // shell's), the binary under test first on PATH
    let bin = assert_cmd::cargo::cargo_bin("taskframe");
    let path = format!(
        "{}:{}",
        bin.parent().unwrap().display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let cmd = c["run_command"].as_str().unwrap();
    assert!(cmd.starts_with("taskframe run "), "{cmd}");
    let out = std::process::Command::new("sh")
        .current_dir(support::root())
        .env("PATH", path)
        .args(["-c", &format!("{cmd} --format json")])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", support::text(&out.stderr));
    let run = json(&out.stdout);
    assert_eq!(run["robustness"].as_f64(), c["margin"].as_f64());
    // the replayable report
    let report = dir.path().join("counterexample.json");
    let id = c["id"].as_str().unwrap();
    let replay = json(
        &cli(
            &[
                "run",
                "--replay",
                report.to_str().unwrap(),
                id,
                "--format",
                "json",
            ],
            1,
        )
        .stdout,
    );
    assert_eq!(replay["robustness"].as_f64(), c["margin"].as_f64());
    // the manifest row: a batch of it makes the same case and the same margin
    let yaml = dir.path().join("counterexample.yaml");
    let bj = dir.path().join("b.json");
    cli(
        &[
            "batch",
            yaml.to_str().unwrap(),
            "--json",
            bj.to_str().unwrap(),
        ],
        1,
    );
    let b: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&bj).unwrap()).unwrap();
    assert_eq!(b["cases"][0]["id"].as_str(), Some(id));
    assert_eq!(
        b["cases"][0]["verdict"]["robustness"].as_f64(),
        c["margin"].as_f64()
    );
    // the report keeps the fields the issue names
    for key in ["simulations", "nominal_margin", "worst", "counterexample"] {
        assert!(!r[key].is_null(), "{key}");
    }
    for key in ["margin", "criterion", "values"] {
        assert!(!r["worst"][key].is_null(), "worst.{key}");
    }
}

#[test]
fn shrinking_never_returns_a_passing_case() {
    for seed in 0..4 {
        let r = falsify::falsify(
            &edge_problem(seed),
            &Settings {
                budget: 50,
                ..Settings::default()
            },
            &|_, _| {},
        )
        .unwrap();
        let c = r.counterexample_eval.as_ref().expect("a counterexample");
        assert!(c.failed(), "seed {seed}");
        // never further from the nominal than the worst case, per dimension
        let w = r
            .evaluations
            .iter()
            .find(|e| e.case.id == r.worst.id)
            .unwrap();
        for (i, d) in r.dimensions.iter().enumerate() {
            let nom = d.position(d.nominal.unwrap());
            let at = |p: &falsify::Point| p[i].map_or(nom, |x| d.position(x));
            assert!((at(&c.point) - nom).abs() <= (at(&w.point) - nom).abs() + 1e-12);
        }
    }
}

#[test]
fn a_robust_task_has_no_counterexample_and_no_false_failure() {
    let file = Arc::new(support::read("tasks/force_robustness.task"));
    let p = falsify::problem(file, None, &[], &[], 0, None).unwrap();
    let r = falsify::falsify(
        &p,
        &Settings {
            budget: 40,
            ..Settings::default()
        },
        &|_, _| {},
    )
    .unwrap();
    assert!(r.counterexample.is_none());
    assert_eq!(r.first_failure, None);
    assert!(
        r.evaluations
            .iter()
            .all(|e| e.result.outcome == taskframe::model::outcome::Outcome::Pass)
    );
    let least = r
        .evaluations
        .iter()
        .filter_map(|e| e.margin())
        .fold(f64::INFINITY, f64::min);
    assert_eq!(r.worst.margin, Some(least));
    assert!(least > 0.0);
}

#[test]
fn the_search_does_not_depend_on_the_thread_count() {
    let run = |jobs| {
        let r = falsify::falsify(
            &edge_problem(3),
            &Settings {
                budget: 24,
                jobs,
                ..Settings::default()
            },
            &|_, _| {},
        )
        .unwrap();
        serde_json::to_string(&r).unwrap()
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn vary_takes_the_files_units_and_the_file_value_as_nominal() {
    let file = Arc::new(support::read("tasks/peg_jamming.task"));
    let p = falsify::problem(
        file,
        None,
        &[],
        &[
            "tool.peg.orientation[1]=0 deg..2.1 deg".into(),
            "environment.hole.friction=0.05..0.35".into(),
        ],
        0,
        None,
    )
    .unwrap();
    let d = p
        .dims
        .iter()
        .find(|d| d.path == "tool.peg.orientation[1]")
        .unwrap();
    assert_eq!(d.unit, "deg");
    assert_eq!(d.nominal, Some(1.0));
    let f = p
        .dims
        .iter()
        .find(|d| d.path == "environment.hole.friction")
        .unwrap();
    assert_eq!(f.nominal, Some(0.3));
    // a --vary on a declared range is refused, as is one the task cannot take
    let file = Arc::new(support::read("tasks/peg_jamming.task"));
    let dup = falsify::problem(
        file.clone(),
        None,
        &[],
        &["environment.hole.stiffness=1e7 N/m..1e8 N/m".into()],
        0,
        None,
    );
    assert!(matches!(dup, Err(falsify::ProblemError::Duplicate(_))));
    let bad = falsify::problem(file, None, &[], &["tool.peg.colour=1..2".into()], 0, None);
    assert!(matches!(bad, Err(falsify::ProblemError::Vary(_))));
}

#[test]
fn the_cli_refuses_bad_input_with_a_clear_error() {
    let out = cli(&["falsify", "tasks/force_1dof.task"], 2);
    assert!(support::text(&out.stderr).contains("declares no uncertainty"));
    let out = cli(
        &["falsify", EDGE, "--vary", "environment.wall.friction=0.5"],
        2,
    );
    assert!(support::text(&out.stderr).contains("LOW..HIGH"));
    let out = cli(&["falsify", "tests/fixtures/falsify/nowhere.task"], 2);
    assert!(support::text(&out.stderr).contains("nowhere.task"));
}

#[test]
fn a_bound_that_fails_where_the_range_keeps_contact_is_a_warning_and_confirm_says_so() {
    let f = "tests/fixtures/falsify/stiff_press.task";
    let v = json(&cli(&["lint", "--format", "json", f], 0).stdout);
    assert_eq!(v[0]["code"], "TF0504");
    assert_eq!(v[0]["severity"], "warning");
    // the run keeps contact at both ends of the declared stiffness range
    for k in ["1e5 N/m", "4e5 N/m"] {
        let set = format!("environment.part.stiffness={k}");
        let r = json(&cli(&["run", f, "--set", &set, "--format", "json"], 0).stdout);
        assert_eq!(r["verdict"], "pass", "{k}");
        assert!(r["expectations"][1]["passed"].as_bool().unwrap());
    }
    // and the search finds no run that fails: still a warning, saying so
    let v = json(&cli(&["lint", "--confirm=20", "--format", "json", f], 0).stdout);
    assert_eq!(v[0]["severity"], "warning");
    let help = v[0]["help"].as_str().unwrap();
    assert!(
        help.contains("ran 20 simulations over the declared range and none failed"),
        "{help}"
    );
}

#[test]
fn the_importance_sampled_failure_probability_brackets_the_planted_share() {
    // the reference model's failing share of the box (log-uniform in both
    // ranges, as the estimate takes them)
    let p = failing_share();
    let r = falsify::falsify(
        &edge_problem(0),
        &Settings {
            budget: 60,
            probability_samples: 2000,
            ..Settings::default()
        },
        &|_, _| {},
    )
    .unwrap();
    let e = r.probability.expect("an estimate");
    // the band is 3 % of the log stiffness range at most and the reference
    // and the simulator place its edge 0.3 % apart in k_E: their shares
    // differ by up to a fifth (10⁴ plain samples of the simulator: 0.0073)
    let (lo, hi) = (e.importance_interval[0], e.importance_interval[1]);
    assert!(
        lo <= 1.2 * p && hi >= p / 1.2,
        "importance sampling [{lo}, {hi}] against {p}"
    );
    let (plo, phi) = (e.plain_interval[0], e.plain_interval[1]);
    assert!(
        plo <= 1.2 * p && phi >= p / 1.2,
        "plain Monte-Carlo [{plo}, {phi}] against {p}"
    );
    // around the failures the search found, the interval is the narrower
    assert!(
        hi - lo < 0.7 * (phi - plo),
        "[{lo}, {hi}] against [{plo}, {phi}]"
    );
    assert_eq!(e.importance_samples, 2000);
    assert_eq!(
        r.simulations,
        r.search_simulations + r.shrink_simulations + 4000
    );
}

#[test]
fn every_batch_case_carries_its_margins_and_the_html_shows_their_distribution() {
    let dir = tmp();
    let (j, h) = (dir.path().join("r.json"), dir.path().join("r.html"));
    cli(
        &[
            "batch",
            "tasks/force_robustness.yaml",
            "--json",
            j.to_str().unwrap(),
            "--html",
            h.to_str().unwrap(),
        ],
        0,
    );
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&j).unwrap()).unwrap();
    let mut least = f64::INFINITY;
    for c in r["cases"].as_array().unwrap() {
        let v = &c["verdict"];
        let m = v["robustness"].as_f64().unwrap();
        // the sign is the outcome: a run passes exactly when no margin is negative
        assert_eq!(m >= 0.0, v["verdict"] == "pass", "{}", c["id"]);
        let smallest = v["margins"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["normalised"].as_f64().unwrap())
            .fold(f64::INFINITY, f64::min);
        assert_eq!(m, smallest);
        least = least.min(m);
    }
    let html = std::fs::read_to_string(&h).unwrap();
    assert!(html.contains("<h2>Margins</h2>"));
    // the terminal summary names the least robust case, the JUnit report each case's robustness
    let out = cli(&["batch", "tasks/force_robustness.yaml"], 0);
    let summary = support::text(&out.stdout);
    assert!(
        summary.contains(&format!(
            "margin {}",
            taskframe::model::text::fmt_num(least)
        )),
        "{summary}"
    );
    let x = dir.path().join("r.xml");
    cli(
        &[
            "batch",
            "tasks/force_robustness.yaml",
            "--junit",
            x.to_str().unwrap(),
        ],
        0,
    );
    assert!(
        std::fs::read_to_string(&x)
            .unwrap()
            .contains("robustness = ")
    );
    assert!(html.contains("each case&apos;s smallest margin"));
    // the least robust case heads its table
    let table = &html[html.find("least robust cases").unwrap()..];
    let first = &table[table.find("<tr").unwrap()..];
    let first = &first[first.find("<tr").unwrap() + 3..];
    let first = &first[first.find("<tr").unwrap()..];
    assert!(
        first.contains(&taskframe::model::text::fmt_num(least)),
        "{least}: {}",
        &first[..200.min(first.len())]
    );
}

#[test]
fn sharded_the_search_gives_every_shard_the_one_process_report() {
    let dir = tmp();
    let ex = dir.path().join("exchange");
    let bin = assert_cmd::cargo::cargo_bin("taskframe");
    let search = [
        "falsify",
        EDGE,
        "--budget",
        "30",
        "--probability",
        "20",
        "--format",
        "json",
    ];
    let shard = |k: &str| {
        std::process::Command::new(&bin)
            .current_dir(support::root())
            .args(search)
            .args(["--shard", k, "--exchange"])
            .arg(&ex)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (shard("1/2"), shard("2/2"));
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert_eq!(a.status.code(), Some(1), "{}", support::text(&a.stderr));
    assert_eq!(b.status.code(), Some(1), "{}", support::text(&b.stderr));
    let one = cli(&search, 1);
    assert_eq!(a.stdout, one.stdout);
    assert_eq!(b.stdout, one.stdout);
    // each round is split as a batch splits its cases: both shards wrote every round
    let files = std::fs::read_dir(&ex).unwrap().count();
    assert!(
        files >= 2 * 5 && files.is_multiple_of(2),
        "{files} round files"
    );
    // a shard whose partner never comes gives up with a clear error
    let out = cli(
        &[
            "falsify",
            EDGE,
            "--budget",
            "30",
            "--seed",
            "9",
            "--shard",
            "1/2",
            "--shard-wait",
            "0.5",
            "--exchange",
            ex.to_str().unwrap(),
        ],
        2,
    );
    assert!(
        support::text(&out.stderr).contains("shard 2 of 2 did not publish round 0"),
        "{}",
        support::text(&out.stderr)
    );
}
