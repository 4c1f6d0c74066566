//! `taskframe export`: golden outputs for every example task and target; a
//! read-back of every exported phase against the artifact (the selection,
//! the wrench with its sign, the frame, the twist and the limits), with a
//! small reader of the URScript and RAPID subsets the exporters write and
//! the YAML parsed back; the ros2 parameter files checked against the
//! admittance_controller's own parameter definitions; every refusal on its
//! fixture.

mod support;

use serde_json::Value;
use std::collections::BTreeMap;
use taskframe::diagnostic;
use taskframe::driver::{self, Exported};
use taskframe::export::{Coupling, Options, Target};
use taskframe::model::artifact::{CompiledPhase, CompiledTask, Mode, Origin, PlantSpec, Setpoint};
use taskframe::rules;
use taskframe::source::SourceFile;

/// Every example file and the tasks it declares.
fn examples() -> Vec<(SourceFile, String)> {
    let mut out = Vec::new();
    for p in support::task_files("tasks") {
        let file = support::read(&p.to_string_lossy());
        for t in driver::analyse(&file).tasks {
            out.push((file.clone(), t.name.clone()));
        }
    }
    out
}

fn export(file: &SourceFile, task: &str, target: Target, coupling: Coupling) -> Exported {
    driver::export(file, Some(task), &[], target, &Options { coupling }).unwrap()
}

fn rendered(ex: &Exported) -> String {
    ex.diagnostics
        .iter()
        .map(|d| diagnostic::render(&ex.file, d, false))
        .collect::<Vec<_>>()
        .join("\n\n")
}

fn artifact(file: &SourceFile, task: &str) -> CompiledTask {
    driver::prepare(file, Some(task), &[]).unwrap().artifact
}

#[test]
fn golden_outputs_for_every_example_and_target() {
    for (file, task) in examples() {
        for target in Target::ALL {
            let ex = export(&file, &task, target, Coupling::Refuse);
            let mut text = rendered(&ex);
            for f in &ex.files {
                text.push_str(&format!("\n==> {} <==\n{}", f.name, f.text));
            }
            insta::assert_snapshot!(format!("{task}@{}", target.name()), text);
        }
    }
}

#[test]
fn every_refusal_has_a_fixture_that_triggers_it() {
    let mut covered = std::collections::BTreeSet::new();
    for p in support::task_files("tests/fixtures/export") {
        let name = p.file_stem().unwrap().to_string_lossy().to_string();
        let (rule, target) = name
            .split_once('@')
            .expect("fixture names are RULE_what@target");
        let code = rule.split('_').next().unwrap().to_ascii_uppercase();
        let target = Target::ALL
            .into_iter()
            .find(|t| t.name() == target)
            .unwrap_or_else(|| panic!("{name}: no target `{target}`"));
        let file = support::read(&format!("tests/fixtures/export/{name}.task"));
        // lint-clean: what refuses is the export, not the task
        let lint = driver::lint(&file);
        assert!(
            lint.diagnostics.is_empty(),
            "{name}: {:?}",
            lint.diagnostics
        );
        let task = lint.tasks[0].name.clone();
        // as `taskframe export` makes it: verified under the target's law
        let (ex, _) = driver::export_verified(
            &file,
            Some(&task),
            &[],
            target,
            &Options {
                coupling: Coupling::Refuse,
            },
            &Default::default(),
        )
        .unwrap();
        let hits: Vec<_> = ex.diagnostics.iter().filter(|d| d.code.0 == code).collect();
        assert!(
            !hits.is_empty(),
            "{name}: expected {code}, got {:?}",
            ex.diagnostics
        );
        for d in &hits {
            assert!(
                d.help.is_some() && d.span.end > d.span.start,
                "{name}: {d:?}"
            );
        }
        let rule = rules::lookup(&code).unwrap();
        // an error refuses the export (no files); a warning lets it through
        assert_eq!(
            ex.refused(),
            rule.severity == rules::Severity::Error,
            "{name}"
        );
        assert_eq!(ex.files.is_empty(), ex.refused(), "{name}");
        insta::assert_snapshot!(format!("refusal@{name}"), rendered(&ex));
        covered.insert(code);
    }
    for c in rules::EXPORT {
        assert!(covered.contains(c.0), "export rule {} has no fixture", c.0);
    }
}

// ---------------------------------------------------------------------------
// What each exported phase must say, derived from the artifact here.

/// The wrench the robot applies on a phase's force-controlled axes: −w_d of
/// the bias QP (taskframe's wrench is the environment's on the tool).
fn robot_wrench(p: &CompiledPhase) -> [f64; 6] {
    std::array::from_fn(|i| {
        if p.sigma[i] == 0 {
            -p.bias.wrench[i]
        } else {
            0.0
        }
    })
}

/// The commanded velocity along each axis: an artificial (or natural)
/// velocity row on that axis alone, value / coefficient.
fn commanded_twist(p: &CompiledPhase) -> [f64; 6] {
    std::array::from_fn(|i| {
        let s = &p.slots[i];
        let alone = (0..6).all(|j| j == i || s.row.coef[j] == 0.0);
        match (&s.row.setpoint, s.mode, alone) {
            (Setpoint::Constant { value }, Mode::Motion, true) => value / s.row.coef[i],
            (Setpoint::Ramp { to, .. }, Mode::Motion, true) => to / s.row.coef[i],
            _ => 0.0,
        }
    })
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs()))
}

fn assert_close6(what: &str, got: &[f64], want: &[f64; 6]) {
    assert_eq!(got.len(), 6, "{what}: {got:?}");
    for i in 0..6 {
        assert!(
            close(got[i], want[i]),
            "{what}[{i}]: {} != {}",
            got[i],
            want[i]
        );
    }
}

/// R = I + sin θ K + (1 − cos θ) K² of a rotation vector (Rodrigues).
fn rodrigues(v: [f64; 3]) -> [[f64; 3]; 3] {
    let th = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let mut r = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    if th == 0.0 {
        return r;
    }
    let k = [v[0] / th, v[1] / th, v[2] / th];
    let km = [[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]];
    for i in 0..3 {
        for j in 0..3 {
            let k2: f64 = (0..3).map(|m| km[i][m] * km[m][j]).sum();
            r[i][j] += th.sin() * km[i][j] + (1.0 - th.cos()) * k2;
        }
    }
    r
}

/// R of a unit quaternion [x, y, z, w].
fn quat_matrix(q: [f64; 4]) -> [[f64; 3]; 3] {
    let [x, y, z, w] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// A rotation (row-major) equals a frame's (the model keeps columns).
fn assert_frame(what: &str, r: [[f64; 3]; 3], frame_columns: &[[f64; 3]; 3]) {
    for (i, row) in r.iter().enumerate() {
        for (j, x) in row.iter().enumerate() {
            assert!(
                (x - frame_columns[j][i]).abs() < 1e-12,
                "{what}: {r:?} vs {frame_columns:?}"
            );
        }
    }
}

// ---------------------------------------------------------------------------
// A reader of the URScript the exporter writes: per phase function, its
// force_mode call, its twist and its frame.

struct UrPhase {
    selection: Vec<f64>,
    wrench: Vec<f64>,
    kind: f64,
    limits: Vec<f64>,
    twist: Vec<f64>,
    frame: String,
    exits: usize,
}

/// The numbers of a `[a, b, ...]` list; an element `A + (B - A) * tf_ramp(..)`
/// reads as its end value B.
fn numbers(list: &str) -> Vec<f64> {
    let inner = list.trim().trim_start_matches('[').trim_end_matches(']');
    let mut out = Vec::new();
    let mut depth = 0;
    let mut cur = String::new();
    for c in inner.chars() {
        match c {
            '(' => depth += 1,
            ')' => depth -= 1,
            _ => {}
        }
        if c == ',' && depth == 0 {
            out.push(value(&cur));
            cur.clear();
        } else {
            cur.push(c);
        }
    }
    if !cur.trim().is_empty() {
        out.push(value(&cur));
    }
    out
}

fn value(s: &str) -> f64 {
    let s = s.trim();
    if let Ok(x) = s.parse::<f64>() {
        return x;
    }
    // `A + (B - A) * tf_ramp(tf_t, D)`
    let open = s.find('(').unwrap_or_else(|| panic!("not a number: {s}"));
    let inside = &s[open + 1..s.find(')').unwrap()];
    inside.split(" - ").next().unwrap().trim().parse().unwrap()
}

/// The top-level comma-separated arguments of a call.
fn args(call: &str) -> Vec<String> {
    let open = call.find('(').unwrap();
    let body = &call[open + 1..call.rfind(')').unwrap()];
    let mut out = Vec::new();
    let (mut depth, mut cur) = (0, String::new());
    for c in body.chars() {
        match c {
            '(' | '[' => depth += 1,
            ')' | ']' => depth -= 1,
            _ => {}
        }
        if c == ',' && depth == 0 {
            out.push(cur.trim().to_string());
            cur.clear();
        } else {
            cur.push(c);
        }
    }
    out.push(cur.trim().to_string());
    out
}

fn read_urscript(text: &str) -> Vec<UrPhase> {
    let mut phases = Vec::new();
    let mut lines = text.lines().peekable();
    while let Some(l) = lines.next() {
        if !l.trim_start().starts_with("def tf_phase_") {
            continue;
        }
        let mut p = UrPhase {
            selection: vec![],
            wrench: vec![],
            kind: 0.0,
            limits: vec![],
            twist: vec![],
            frame: String::new(),
            exits: 0,
        };
        for l in lines.by_ref() {
            let t = l.trim();
            if t == "return tf_next" {
                break;
            }
            if let Some(f) = t.strip_prefix("tf_frame = ")
                && p.frame.is_empty()
            {
                p.frame = f.to_string();
            }
            if let Some(v) = t.strip_prefix("tf_twist = ") {
                p.twist = numbers(v);
            }
            if t.starts_with("force_mode(") && p.selection.is_empty() {
                let a = args(t);
                assert_eq!(a.len(), 5, "{t}");
                p.selection = numbers(&a[1]);
                p.wrench = numbers(&a[2]);
                p.kind = a[3].parse().unwrap();
                p.limits = numbers(&a[4]);
            }
            if t.starts_with("tf_next = ") {
                p.exits += 1;
            }
        }
        phases.push(p);
    }
    phases
}

#[test]
fn urscript_reads_back_as_the_artifact_says() {
    let mut checked = 0;
    for (file, task) in examples() {
        let ex = export(&file, &task, Target::Urscript, Coupling::Refuse);
        let Some(out) = ex.files.first() else {
            continue;
        };
        let art = artifact(&file, &task);
        let phases = read_urscript(&out.text);
        assert_eq!(phases.len(), art.phases.len(), "{task}");
        for (p, ph) in art.phases.iter().zip(&phases) {
            let what = format!("{task}/{}", p.name);
            let sel: [f64; 6] = std::array::from_fn(|i| if p.sigma[i] == 0 { 1.0 } else { 0.0 });
            assert_close6(&format!("{what} selection"), &ph.selection, &sel);
            assert_close6(&format!("{what} wrench"), &ph.wrench, &robot_wrench(p));
            assert_eq!(ph.kind, 2.0, "{what}: type 2, the frame as given");
            if p.paths.is_empty() {
                assert_close6(&format!("{what} twist"), &ph.twist, &commanded_twist(p));
            }
            // limits: the declared ones; else a speed at least twice the fastest command
            let fastest = commanded_twist(p)[..3].iter().fold(
                p.paths.iter().map(|q| q.speed).fold(0.0, f64::max),
                |m, v| m.max(v.abs()),
            );
            for i in 0..6 {
                let l = ph.limits[i];
                match (p.sigma[i], i < 3) {
                    (0, true) => match p.limits.speed {
                        Some(s) => assert!(close(l, s), "{what} limit {i}"),
                        None => assert!(l >= 2.0 * fastest && l >= 0.01, "{what} limit {i}"),
                    },
                    (0, false) => assert!(l > 0.0, "{what} limit {i}"),
                    (_, true) => {
                        assert!(close(l, p.limits.deviation.unwrap_or(0.005)), "{what}")
                    }
                    (_, false) => assert!(l > 0.0, "{what} limit {i}"),
                }
            }
            // every abort, guard and timeout has its branch
            let exits = p.aborts.len() + p.transitions.len() + p.timeout.iter().count();
            assert_eq!(ph.exits, exits, "{what}");
            // a frame fixed in the world: its rotation vector is the frame's rotation
            let fr = &art.frames[p.frame.0];
            if matches!(fr.axes_rule, taskframe::model::artifact::AxesRule::Fixed) {
                // p[x, y, z, rx, ry, rz]: the origin may be the TCP's (`tf_q[0]`)
                let inner = ph.frame.trim_start_matches("p[").trim_end_matches(']');
                let rv: Vec<f64> = inner
                    .split(", ")
                    .skip(3)
                    .map(|x| x.parse().unwrap())
                    .collect();
                assert_frame(&what, rodrigues([rv[0], rv[1], rv[2]]), &fr.rotation);
            }
            checked += 1;
        }
    }
    assert!(checked >= 20, "only {checked} phases read back");
}

#[test]
fn the_screw_exports_with_its_coupling_fed_forward_when_asked() {
    let file = support::read("tasks/screw_driving.task");
    let refused = export(&file, "screw_driving", Target::Urscript, Coupling::Refuse);
    assert!(refused.refused() && refused.files.is_empty());
    let ex = export(
        &file,
        "screw_driving",
        Target::Urscript,
        Coupling::Feedforward,
    );
    assert!(!ex.refused(), "{}", rendered(&ex));
    assert!(
        ex.diagnostics
            .iter()
            .any(|d| d.code == rules::EXPORT_COUPLED_AXIS && !d.is_error())
    );
    let drive = &read_urscript(&ex.files[0].text)[1];
    // 2 rev/s on a 0.5 mm/rev thread: 1 mm/s along the axis, into the part
    assert!((drive.twist[2] - -0.001).abs() < 1e-15, "{:?}", drive.twist);
    assert!((drive.twist[5] - -4.0 * std::f64::consts::PI).abs() < 1e-12);
    // z is compliant, pressing into the part with the bias the QP chose (12 N)
    assert_eq!(drive.selection[2], 1.0);
    assert!((drive.wrench[2] - -12.0).abs() < 1e-9, "{:?}", drive.wrench);
    // and its speed limit lets the fed-forward speed through
    assert!(drive.limits[2] >= 0.002 - 1e-15);
}

// ---------------------------------------------------------------------------
// The ros2 parameter files against the admittance_controller's definitions.

fn definitions() -> BTreeMap<String, Value> {
    let text = std::fs::read_to_string(
        support::root().join("tests/fixtures/export/admittance_controller_parameters.json"),
    )
    .unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    v["parameters"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect()
}

/// The dotted names and values of a ros2 parameter tree.
fn flatten(prefix: &str, v: &Value, out: &mut BTreeMap<String, Value>) {
    match v.as_object() {
        Some(m) => {
            for (k, x) in m {
                let name = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&name, x, out);
            }
        }
        None => {
            out.insert(prefix.to_string(), v.clone());
        }
    }
}

fn yaml(text: &str) -> Value {
    serde_saphyr::from_str(text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn check_definition(what: &str, name: &str, v: &Value, def: &Value) {
    let ty = def["type"].as_str().unwrap();
    let ok = match ty {
        "bool" => v.is_boolean(),
        "double" => v.is_number(),
        "string" => v.is_string(),
        "string_array" => v.as_array().is_some_and(|a| a.iter().all(Value::is_string)),
        "bool_array" => v
            .as_array()
            .is_some_and(|a| a.iter().all(Value::is_boolean)),
        "double_array" => v
            .as_array()
            .is_some_and(|a| a.iter().all(|x| x.is_f64() || x.is_i64() || x.is_u64())),
        _ => panic!("type {ty}"),
    };
    assert!(ok, "{what}: {name} = {v} is not a {ty}");
    if let Some(n) = def["fixed_size"].as_u64() {
        assert_eq!(v.as_array().unwrap().len() as u64, n, "{what}: {name}");
    }
    if let Some(b) = def["element_bounds"].as_array() {
        let (lo, hi) = (b[0].as_f64().unwrap(), b[1].as_f64().unwrap());
        for x in v.as_array().unwrap() {
            let x = x.as_f64().unwrap();
            assert!(
                (lo..=hi).contains(&x),
                "{what}: {name} element {x} outside [{lo}, {hi}]"
            );
        }
    }
    if let Some(lo) = def["gt_eq"].as_f64() {
        assert!(v.as_f64().unwrap() >= lo, "{what}: {name}");
    }
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn estimated_mass(art: &CompiledTask) -> [f64; 6] {
    match &art.plant.spec {
        PlantSpec::Cartesian(c) => {
            let m = c.mass.estimate;
            let i = c.inertia_estimate;
            [m, m, m, i[0], i[1], i[2]]
        }
        _ => [1.0, 1.0, 1.0, 0.01, 0.01, 0.01],
    }
}

/// The largest estimated stiffness a loop along axis `i` of phase `p`'s
/// frame meets: each part's k̂ in series with the tool's wrist, whose
/// compliance along the axis is Σ_j (d·t_j)²/k_j over the tool's axes t_j
/// (lateral, lateral, axial).
fn k_along(art: &CompiledTask, p: &taskframe::model::artifact::CompiledPhase, i: usize) -> f64 {
    let d = art.frames[p.frame.0].rotation[i];
    let compliance = art.tools.first().and_then(|t| {
        t.wrist.as_ref().map(|w| {
            let k = [w.lateral, w.lateral, w.axial];
            (0..3)
                .map(|j| {
                    let c: f64 = (0..3).map(|r| d[r] * t.rotation[j][r]).sum();
                    c * c / k[j]
                })
                .sum::<f64>()
        })
    });
    art.environments
        .iter()
        .map(|e| e.contact.stiffness.value.estimate)
        .map(|k| compliance.map_or(k, |c| 1.0 / (1.0 / k + c)))
        .fold(0.0, f64::max)
}

#[test]
fn ros2_parameters_match_the_controller_definitions_and_the_artifact() {
    let defs = definitions();
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut checked = 0;
    for (file, task) in examples() {
        let ex = export(&file, &task, Target::Ros2Admittance, Coupling::Refuse);
        if ex.refused() {
            continue;
        }
        let art = artifact(&file, &task);
        assert_eq!(ex.files.len(), art.phases.len() + 1, "{task}");
        let seq = yaml(&ex.files.last().unwrap().text);
        assert_eq!(seq["schema"], "taskframe/sequence/1");
        let m = estimated_mass(&art);
        for (k, p) in art.phases.iter().enumerate() {
            let what = format!("{task}/{}", p.name);
            let v = yaml(&ex.files[k].text);
            let params = &v["admittance_controller"]["ros__parameters"];
            assert!(params.is_object(), "{what}");
            let mut flat = BTreeMap::new();
            flatten("", params, &mut flat);
            for (name, value) in &flat {
                let def = defs.get(name).unwrap_or_else(|| {
                    panic!("{what}: `{name}` is not an admittance_controller parameter")
                });
                check_definition(&what, name, value, def);
            }
            // the selection, and the spring the force loop's bandwidth makes
            let sel: Vec<bool> = flat["admittance.selected_axes"]
                .as_array()
                .unwrap()
                .iter()
                .map(|b| b.as_bool().unwrap())
                .collect();
            let stiff = floats(&flat["admittance.stiffness"]);
            let zeta = floats(&flat["admittance.damping_ratio"]);
            // the mass: the plant's estimate, but k̂/λ² on a translational
            // force axis of a force loop (docs/targets.md), k̂ the part's in
            // series with the wrist along the axis
            let force_loop = !p.controller.is_impedance();
            let mass_want: [f64; 6] = std::array::from_fn(|i| {
                let lambda = two_pi * p.gains.params.force_bandwidth_hz;
                if force_loop
                    && sel[i]
                    && i < 3
                    && p.controller == taskframe::model::artifact::ControllerKind::Hybrid
                {
                    k_along(&art, p, i) / (lambda * lambda)
                } else {
                    m[i]
                }
            });
            let got_mass = floats(&flat["admittance.mass"]);
            for i in 0..6 {
                let derived = force_loop && sel[i] && i < 3;
                if !derived || p.controller == taskframe::model::artifact::ControllerKind::Hybrid {
                    assert!(
                        (got_mass[i] - mass_want[i]).abs() <= 1e-9 * mass_want[i].abs().max(1.0),
                        "{what} mass[{i}]: {} != {}",
                        got_mass[i],
                        mass_want[i]
                    );
                }
            }
            match &p.gains.impedance {
                Some(imp) if p.controller.is_impedance() => {
                    assert!(sel.iter().all(|s| *s), "{what}");
                    for i in 0..6 {
                        assert!(close(stiff[i], imp.K_P[i][i]), "{what}");
                        if stiff[i] > 0.0 {
                            let d = 2.0 * zeta[i] * (m[i] * stiff[i]).sqrt();
                            assert!(close(d, imp.K_D[i][i]), "{what} damping {i}");
                        }
                    }
                }
                _ => {
                    // a force axis has no spring: the force reference is the
                    // controller's ~/wrench_reference
                    for i in 0..6 {
                        assert_eq!(sel[i], p.sigma[i] == 0, "{what} axis {i}");
                        assert_eq!(stiff[i], 0.0, "{what} {i}");
                        let _ = zeta[i];
                    }
                }
            }
            // the sequence: the wrench the robot applies, the exits
            let sp = &seq["phases"][k];
            assert_eq!(sp["name"], p.name.as_str());
            assert_close6(
                &format!("{what} wrench"),
                &floats(&sp["wrench"]),
                &robot_wrench(p),
            );
            let exits = p.aborts.len() + p.transitions.len() + p.timeout.iter().count();
            assert_eq!(sp["exits"].as_array().unwrap().len(), exits, "{what}");
            // the control frame: a static transform with the frame's rotation
            let fr = &art.frames[p.frame.0];
            let id = sp["control_frame"].as_str().unwrap();
            let f = seq["frames"]
                .as_array()
                .unwrap()
                .iter()
                .find(|f| f["id"] == id)
                .unwrap_or_else(|| panic!("{what}: no frame {id}"));
            if matches!(fr.axes_rule, taskframe::model::artifact::AxesRule::Fixed) {
                let q = floats(&f["rotation"]);
                assert_frame(&what, quat_matrix([q[0], q[1], q[2], q[3]]), &fr.rotation);
                assert_eq!(params["control"]["frame"]["id"], id);
            }
            // limits: speeds on the compliant axes, deviations on the others
            let speed = floats(&sp["limits"]["speed"]);
            let dev = floats(&sp["limits"]["deviation"]);
            for i in 0..6 {
                assert_eq!(speed[i] > 0.0, p.sigma[i] == 0, "{what} speed limit {i}");
                assert_eq!(dev[i] > 0.0, p.sigma[i] == 1, "{what} deviation limit {i}");
                if let (0, true, Some(v)) = (p.sigma[i], i < 3, p.limits.speed) {
                    assert!(close(speed[i], v), "{what}");
                }
            }
            // the wrench reference is the wrench the robot applies, in the
            // F/T sensor's frame (`ft_sensor.frame.id`, the tip link: the
            // only frame admittance_controller.cpp accepts) at the start:
            // S₀ ref = R w, S₀ the tip link's axes (a URDF arm's from its
            // start angles), R the control frame's
            if let Some(r) = sp.get("wrench_reference").filter(|o| !o.is_null()) {
                assert_eq!(params["ft_sensor"]["frame"]["id"], "tool0", "{what}");
                let q = floats(&seq["start"]["rotation"]);
                let s0 = quat_matrix([q[0], q[1], q[2], q[3]]);
                if let taskframe::model::spec::PlantSpec::Urdf(u) = &art.plant.spec {
                    let (tip, _) = u.chain.tip(&u.start);
                    for i in 0..3 {
                        for j in 0..3 {
                            assert!((s0[i][j] - tip[(i, j)]).abs() < 1e-9, "{what}: start axes");
                        }
                    }
                }
                let (r, w) = (floats(r), robot_wrench(p));
                let world = |m: &[[f64; 3]; 3], v: &[f64]| -> [f64; 3] {
                    std::array::from_fn(|i| (0..3).map(|j| m[i][j] * v[j]).sum())
                };
                let rot = fr.rotation;
                let r_frame: [[f64; 3]; 3] =
                    std::array::from_fn(|i| std::array::from_fn(|j| rot[j][i]));
                for b in [0, 3] {
                    let (a, c) = (world(&s0, &r[b..b + 3]), world(&r_frame, &w[b..b + 3]));
                    for i in 0..3 {
                        assert!(
                            (a[i] - c[i]).abs() < 1e-8,
                            "{what} wrench_reference: {a:?} vs {c:?}"
                        );
                    }
                }
            }
            checked += 1;
        }
    }
    assert!(checked >= 15, "only {checked} phases checked");
}

#[test]
fn the_sensor_filter_becomes_the_exponential_smoothing_coefficient() {
    // peg insertion: a 200 Hz first-order filter sampled at 1 kHz
    let ex = export(
        &support::read("tasks/peg_insertion.task"),
        "peg_insertion",
        Target::Ros2Admittance,
        Coupling::Refuse,
    );
    let v = yaml(&ex.files[0].text);
    let alpha = v["admittance_controller"]["ros__parameters"]["ft_sensor"]["filter_coefficient"]
        .as_f64()
        .unwrap();
    // the controller's smoothing y += α (x − y), stepped at 1 kHz, follows the
    // task's filter: the step response of the first-order low-pass at 200 Hz,
    // 1 − e^{−t/τ} with τ = 1/(2π·200 Hz), at every sample
    let tau = 1.0 / (2.0 * std::f64::consts::PI * 200.0);
    let mut y = 0.0;
    for k in 1..=20 {
        y += alpha * (1.0 - y);
        let t = k as f64 / 1000.0;
        assert!(
            (y - (1.0 - (-t / tau).exp())).abs() < 1e-12,
            "sample {k}: {y}"
        );
    }
}

#[test]
fn cartesian_controllers_stiffness_is_the_trajectory_loop_s() {
    let two_pi = 2.0 * std::f64::consts::PI;
    let names = ["trans_x", "trans_y", "trans_z", "rot_x", "rot_y", "rot_z"];
    let mut checked = 0;
    for (file, task) in examples() {
        let ex = export(&file, &task, Target::CartesianControllers, Coupling::Refuse);
        if ex.refused() {
            continue;
        }
        let art = artifact(&file, &task);
        let m = estimated_mass(&art);
        let seq = yaml(&ex.files.last().unwrap().text);
        for (k, p) in art.phases.iter().enumerate() {
            let what = format!("{task}/{}", p.name);
            let v = yaml(&ex.files[k].text);
            let params = &v["cartesian_compliance_controller"]["ros__parameters"];
            for key in [
                "end_effector_link",
                "robot_base_link",
                "ft_sensor_ref_link",
                "compliance_ref_link",
            ] {
                assert!(params[key].is_string(), "{what}: {key}");
            }
            let omega = two_pi * p.gains.params.bandwidth_hz;
            for (i, n) in names.iter().enumerate() {
                let s = params["stiffness"][n].as_f64().unwrap();
                let want = match &p.gains.impedance {
                    Some(imp) if p.controller.is_impedance() => imp.K_P[i][i],
                    _ if p.sigma[i] == 0 => 0.0,
                    _ => m[i] * omega * omega,
                };
                assert!(close(s, want), "{what} {n}: {s} != {want}");
                assert!(params["pd_gains"][n]["p"].is_number(), "{what}");
            }
            assert_close6(
                &format!("{what} target wrench"),
                &floats(&seq["phases"][k]["wrench"]),
                &robot_wrench(p),
            );
            checked += 1;
        }
    }
    assert!(checked >= 15, "only {checked} phases checked");
}

// ---------------------------------------------------------------------------
// A reader of the RAPID the exporter writes.

struct RapidPhase {
    wrench: [f64; 6],
    line: Option<(String, f64, f64)>,
    wobj: String,
}

/// The work objects of a RAPID module: name → (origin mm, quaternion [w, x, y, z]).
fn rapid_wobjs(text: &str) -> BTreeMap<String, ([f64; 3], [f64; 4])> {
    let mut out = BTreeMap::new();
    for l in text.lines() {
        let Some(rest) = l.trim().strip_prefix("PERS wobjdata ") else {
            continue;
        };
        let (name, value) = rest.split_once(" := ").unwrap();
        // [FALSE, TRUE, "", [[x, y, z], [q1, q2, q3, q4]], [[0, 0, 0], [1, 0, 0, 0]]]
        let nums: Vec<f64> = value
            .split(['[', ']', ',', ';'])
            .filter_map(|t| t.trim().parse().ok())
            .collect();
        out.insert(
            name.to_string(),
            (
                [nums[0], nums[1], nums[2]],
                [nums[3], nums[4], nums[5], nums[6]],
            ),
        );
    }
    out
}

fn read_rapid(text: &str) -> Vec<RapidPhase> {
    let mut out = Vec::new();
    let mut cur: Option<RapidPhase> = None;
    for l in text.lines() {
        let t = l.trim();
        if t.starts_with("PROC tf_phase_") {
            cur = Some(RapidPhase {
                wrench: [f64::NAN; 6],
                line: None,
                wobj: String::new(),
            });
        }
        let Some(p) = cur.as_mut() else { continue };
        if let Some(rest) = t.strip_prefix("FCAct tf_tool \\WObj:=") {
            p.wobj = rest.split_whitespace().next().unwrap().to_string();
        }
        if let Some(rest) = t
            .strip_prefix("FCRefForce ")
            .or_else(|| t.strip_prefix("FCRefTorque "))
        {
            for a in rest.trim_end_matches(';').split_whitespace() {
                let (name, v) = a.trim_start_matches('\\').split_once(":=").unwrap();
                let i = ["Fx", "Fy", "Fz", "Tx", "Ty", "Tz"]
                    .iter()
                    .position(|n| *n == name)
                    .unwrap();
                p.wrench[i] = v.parse().unwrap();
            }
        }
        if let Some(rest) = t
            .strip_prefix("FCRefLine ")
            .or_else(|| t.strip_prefix("FCRefRot "))
        {
            let a: Vec<&str> = rest.trim_end_matches(';').split(", ").collect();
            p.line = Some((
                a[0].to_string(),
                a[1].parse().unwrap(),
                a[2].parse().unwrap(),
            ));
        }
        if t == "ENDPROC"
            && let Some(p) = cur.take()
        {
            out.push(p);
        }
    }
    out
}

#[test]
fn rapid_reads_back_in_rapid_units_and_the_robot_s_sign() {
    let mut checked = 0;
    for (file, task) in examples() {
        let ex = export(&file, &task, Target::Rapid, Coupling::Refuse);
        let Some(out) = ex.files.first() else {
            continue;
        };
        let art = artifact(&file, &task);
        let phases = read_rapid(&out.text);
        let wobjs = rapid_wobjs(&out.text);
        assert_eq!(phases.len(), art.phases.len(), "{task}");
        for (p, rp) in art.phases.iter().zip(&phases) {
            let what = format!("{task}/{}", p.name);
            // Force Control's frame: the work object at the frame's reference, with its axes
            let fr = &art.frames[p.frame.0];
            let (origin, q) = wobjs[&rp.wobj];
            for (o, r) in origin.iter().zip(fr.reference) {
                assert!(close(*o, r * 1000.0), "{what} wobj origin");
            }
            assert_frame(&what, quat_matrix([q[1], q[2], q[3], q[0]]), &fr.rotation);
            // N and N·m: the robot's wrench, unscaled
            assert_close6(&format!("{what} wrench"), &rp.wrench, &robot_wrench(p));
            let tw = commanded_twist(p);
            match (&rp.line, (0..6).find(|i| tw[*i] != 0.0)) {
                (None, None) => {}
                (Some((dir, dist, speed)), Some(i)) => {
                    let names = [
                        "FC_LIN_X", "FC_LIN_Y", "FC_LIN_Z", "FC_ROT_X", "FC_ROT_Y", "FC_ROT_Z",
                    ];
                    assert_eq!(dir, names[i], "{what}");
                    // mm/s and deg/s; the distance the timeout allows, signed
                    let unit = if i < 3 {
                        1000.0
                    } else {
                        180.0 / std::f64::consts::PI
                    };
                    assert!(close(*speed, tw[i].abs() * unit), "{what} speed");
                    assert_eq!(dist.signum(), tw[i].signum(), "{what} direction");
                }
                other => panic!("{what}: {:?}", other.0),
            }
            checked += 1;
        }
    }
    assert!(checked >= 8, "only {checked} phases read back");
}

#[test]
fn the_artifact_setpoints_are_what_every_target_commands() {
    // the range the screw's QP chose (12 N) is what the robot is told, with
    // the robot's sign, not the range's middle or its ends
    let file = support::read("tasks/screw_driving.task");
    let art = artifact(&file, "screw_driving");
    let drive = &art.phases[1];
    let row = drive
        .wrench_rows
        .iter()
        .find(|r| r.origin == Origin::Artificial && matches!(r.setpoint, Setpoint::Range { .. }))
        .unwrap();
    assert!(matches!(row.setpoint, Setpoint::Range { min, max, .. } if min == 5.0 && max == 20.0));
    assert_eq!(robot_wrench(drive)[2], -12.0);
    let ex = export(
        &file,
        "screw_driving",
        Target::Ros2Admittance,
        Coupling::Feedforward,
    );
    assert!(!ex.refused(), "{}", rendered(&ex));
    let seq = yaml(&ex.files.last().unwrap().text);
    assert_eq!(floats(&seq["phases"][1]["wrench"])[2], -12.0);
    // fed forward along the helix: 1 mm/s into the part
    assert!((floats(&seq["phases"][1]["twist"])[2] - -0.001).abs() < 1e-15);
}

#[test]
fn export_writes_a_directory_for_ros2_and_nothing_when_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("peg");
    support::tf()
        .args([
            "export",
            "tasks/peg_insertion.task",
            "--target",
            "ros2-admittance",
            "-o",
        ])
        .arg(&out)
        .current_dir(support::root())
        .assert()
        .code(0);
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "peg_insertion_approach.yaml",
            "peg_insertion_insert.yaml",
            "peg_insertion_sequence.yaml"
        ]
    );
    // refused: exit 1, the diagnostic on stderr, no file
    let script = dir.path().join("screw.script");
    let a = support::tf()
        .args([
            "export",
            "tasks/screw_driving.task",
            "--target",
            "urscript",
            "--color",
            "never",
            "-o",
        ])
        .arg(&script)
        .current_dir(support::root())
        .assert()
        .code(1);
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(
        err.contains("error[TF1001]") && err.contains("screw_driving.task:37:50"),
        "{err}"
    );
    assert!(!script.exists());
    // a task with errors is not exported either
    support::tf()
        .args([
            "export",
            "tests/fixtures/lint/tf0201_commanded_twice.task",
            "--target",
            "urscript",
        ])
        .current_dir(support::root())
        .assert()
        .code(1);
}

/// A task file whose path holds a newline, quotes and every target's comment
/// and string markers: the path stays inside its header comment (escaped),
/// so each output has the lines of the same export from a plain path, and
/// reads back the same.
#[test]
fn a_hostile_path_stays_inside_the_header_comment() {
    let text = std::fs::read_to_string(support::root().join("tasks/force_1dof.task")).unwrap();
    let evil = "tasks/a\nend\n}\r\n# \"q\" ! ' ENDMODULE\t%.task";
    let plain = SourceFile::new("tasks/force_1dof.task", text.clone());
    let hostile = SourceFile::new(evil, text);
    for target in Target::ALL {
        let a = export(&plain, "force_1dof", target, Coupling::Refuse);
        let b = export(&hostile, "force_1dof", target, Coupling::Refuse);
        assert!(
            !a.files.is_empty() && a.files.len() == b.files.len(),
            "{target:?}"
        );
        for (fa, fb) in a.files.iter().zip(&b.files) {
            let (la, lb): (Vec<&str>, Vec<&str>) =
                (fa.text.lines().collect(), fb.text.lines().collect());
            assert_eq!(
                la.len(),
                lb.len(),
                "{target:?} {}: a line break escaped the comment",
                fb.name
            );
            for (x, y) in la.iter().zip(&lb) {
                if x != y {
                    // only the header differs, by the path escaped in its
                    // comment, and the sequence's `source`, a YAML string
                    let t = y.trim_start();
                    if t.starts_with("source:") {
                        continue;
                    }
                    assert!(t.starts_with('#') || t.starts_with('!'), "{target:?}: {y}");
                    assert!(
                        y.contains(r#"tasks/a\nend\n}\r\n# "q" ! ' ENDMODULE\t%.task"#),
                        "{y}"
                    );
                }
            }
            if fb.name.ends_with(".yaml") {
                // the sequence's `source` is YAML's own string: it reads back as given
                let v = yaml(&fb.text);
                if let Some(s) = v.get("source") {
                    assert_eq!(s.as_str(), Some(evil));
                }
            }
        }
        if target == Target::Urscript {
            let (pa, pb) = (
                read_urscript(&a.files[0].text),
                read_urscript(&b.files[0].text),
            );
            assert_eq!(pa.len(), pb.len());
        }
    }
}

/// Every number an export writes is a plain decimal of at most
/// `MAX_NUMBER_CHARS` characters that reads back to the value (or 0, below
/// `NUMBER_ZERO`); a value that is not finite or reaches `NUMBER_LIMIT` is
/// written by no target: the export is refused.
#[test]
fn every_exported_number_is_short_and_reads_back() {
    use taskframe::export::plan::{MAX_NUMBER_CHARS, NUMBER_LIMIT, NUMBER_ZERO, num, unwritable};
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        rng
    };
    for _ in 0..200_000 {
        let x = f64::from_bits(next());
        let t = num(x);
        assert!(t.len() <= MAX_NUMBER_CHARS, "{x:e}: {t}");
        assert!(!t.contains(['e', 'E', 'i', 'N']), "{x:e}: {t}");
        let back: f64 = t.parse().unwrap();
        if x.is_finite() && x.abs() < NUMBER_LIMIT && x.abs() >= NUMBER_ZERO {
            assert_eq!(back, x, "{x:e}: {t}");
        } else {
            assert_eq!(back, 0.0, "{x:e}: {t}");
        }
    }
    let _ = unwritable();
    for x in [f64::NAN, f64::INFINITY, -1e300, NUMBER_LIMIT] {
        let _ = num(x);
        assert!(unwritable().is_some(), "{x}");
    }
    // and in the files: every number-like token of every example's export
    for (file, task) in examples() {
        for target in Target::ALL {
            for f in export(&file, &task, target, Coupling::Refuse).files {
                for tok in f
                    .text
                    .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
                {
                    assert!(tok.len() <= MAX_NUMBER_CHARS + 6, "{}: {tok}", f.name);
                }
            }
        }
    }
}

/// A value out of every controller's range refuses the export (TF1004),
/// on every target.
#[test]
fn a_number_past_the_limit_refuses_every_target() {
    let file = support::read("tasks/force_1dof.task");
    let set: Vec<driver::Override> = [
        "tool.probe.start=[1e20, 0, 0] mm",
        "environment.wall.position=[1e20, 0, 0] mm",
    ]
    .iter()
    .map(|s| s.parse().unwrap())
    .collect();
    for target in Target::ALL {
        let ex = driver::export(&file, None, &set, target, &Options::default()).unwrap();
        assert!(ex.files.is_empty(), "{target:?}");
        assert!(
            ex.diagnostics
                .iter()
                .any(|d| d.code == rules::EXPORT_UNSUPPORTED
                    && d.message.contains("would write the number")),
            "{target:?}: {}",
            rendered(&ex)
        );
    }
}

/// `taskframe export` verifies by default: a task that fails its `expect`
/// block under the target's law (the TF1006 fixture: 9 N within 40 ms
/// behind UR's 30 Hz servo) is refused with exit 1, the diagnostic at the
/// failing expectation and its replay command, and the user's file at `-o`
/// is left as it was. `--no-verify` writes it with a warning; rapid, whose
/// law is not simulated, is written with a note, and `--verify` on it is a
/// usage error (exit 2).
#[test]
fn export_refuses_by_default_what_fails_under_the_targets_law() {
    let dir = support::tmp();
    let out = dir.path().join("press.script");
    std::fs::write(&out, "# the user's own program\n").unwrap();
    let stderr = |args: &[&str], code: i32| support::text(&support::cli(args, code).stderr);
    let task = "tests/fixtures/export/tf1006_verify_fails@urscript.task";
    let out_s = out.to_str().unwrap();
    let said = stderr(&["export", task, "--target", "urscript", "-o", out_s], 1);
    assert!(said.contains("error[TF1006]"), "{said}");
    assert!(said.contains(&format!("--> {task}:31:5")), "{said}");
    assert!(
        said.contains(&format!("`taskframe run {task} --as urscript`")),
        "{said}"
    );
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        "# the user's own program\n"
    );
    // the replay command it prints reproduces the failure
    support::cli(&["run", task, "--as", "urscript"], 1);
    let said = stderr(
        &[
            "export",
            task,
            "--target",
            "urscript",
            "--no-verify",
            "-o",
            out_s,
        ],
        0,
    );
    assert!(said.contains("warning: not verified"), "{said}");
    assert!(
        std::fs::read_to_string(&out)
            .unwrap()
            .contains("force_mode(")
    );
    // a task that passes under the law is written, and says so
    let f = dir.path().join("f.script");
    let press = "tasks/force_1dof.task";
    let said = stderr(
        &[
            "export",
            press,
            "--target",
            "urscript",
            "-o",
            f.to_str().unwrap(),
        ],
        0,
    );
    assert!(said.contains("verified under urscript's own law"), "{said}");
    let rapid = dir.path().join("f.mod");
    let said = stderr(
        &[
            "export",
            press,
            "--target",
            "rapid",
            "-o",
            rapid.to_str().unwrap(),
        ],
        0,
    );
    assert!(said.contains("note: not verified"), "{said}");
    support::cli(&["export", press, "--target", "rapid", "--verify"], 2);
}

/// The sensor is zeroed in free space or not at all: for every example and
/// target, a first phase with every axis under motion control (free space)
/// gets the zeroing before it (UR's `zero_ftsensor()`, ABB's `FCCalib`, the
/// sequence's `zero_sensor: before_first_phase`) and no TF1007; a first
/// phase in contact gets no zeroing in the program, `before_contact`, and
/// TF1007 at that phase.
#[test]
fn the_sensor_is_zeroed_in_free_space_or_the_export_warns() {
    let mut checked = 0;
    for (file, task) in examples() {
        let art = artifact(&file, &task);
        let free = art.phases[0].modes.iter().all(|m| *m == Mode::Motion);
        for target in Target::ALL {
            let ex = export(&file, &task, target, Coupling::Refuse);
            if ex.refused() {
                continue;
            }
            checked += 1;
            let warned = ex.diagnostics.iter().any(|d| d.code.0 == "TF1007");
            assert_eq!(warned, !free, "{task} {}", target.name());
            let text = &ex.files.last().unwrap().text;
            let zeroes = match target {
                Target::Urscript => text
                    .lines()
                    .any(|l| l.trim_start().starts_with("zero_ftsensor()")),
                Target::Rapid => text.lines().any(|l| l.trim_start().starts_with("FCCalib ")),
                _ => {
                    let when = yaml(text)["zero_sensor"].as_str().unwrap().to_string();
                    assert!(
                        when == "before_first_phase" || when == "before_contact",
                        "{when}"
                    );
                    when == "before_first_phase"
                }
            };
            assert_eq!(zeroes, free, "{task} {}", target.name());
        }
    }
    assert!(checked >= 20, "{checked}");
}
