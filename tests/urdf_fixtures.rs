//! Malformed robot descriptions (`tests/fixtures/urdf/*.urdf`, each
//! `base.urdf` with one defect) are located TF0302 errors in lint, and
//! `compile`, `run` and `export` refuse them the same way: nothing `run`
//! refuses exports. Deep nesting, and inertial values finite or not, never
//! panic or hang.

mod support;

use assert_cmd::Command;
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use taskframe::dynamics::urdf::chain;
use taskframe::{diagnostic, driver, source::SourceFile};

fn dir() -> PathBuf {
    support::root().join("tests/fixtures/urdf")
}

/// The fixtures' task naming `urdf` (a file name in the fixtures' folder),
/// with the path it would have there.
fn task_for(urdf: &str) -> SourceFile {
    let text = std::fs::read_to_string(dir().join("arm.task"))
        .unwrap()
        .replace("robot.urdf", urdf);
    let stem = urdf.trim_end_matches(".urdf");
    SourceFile::new(format!("tests/fixtures/urdf/{stem}.task"), text)
}

fn fixtures() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".urdf") && n != "base.urdf")
        .collect();
    names.sort();
    names
}

#[test]
fn the_base_arm_is_a_valid_chain() {
    let text = std::fs::read_to_string(dir().join("base.urdf")).unwrap();
    let c = chain(&text, "base", "tip").unwrap();
    assert_eq!(c.dof(), 2);
    let a = driver::lint(&task_for("base.urdf"));
    assert!(
        a.diagnostics.iter().all(|d| d.code.0 != "TF0302"),
        "{:?}",
        a.diagnostics
    );
}

#[test]
fn every_malformed_description_is_a_located_tf0302() {
    let names = fixtures();
    assert!(names.len() >= 17, "{names:?}");
    for name in &names {
        let file = task_for(name);
        let a = driver::lint(&file);
        let d = a
            .diagnostics
            .iter()
            .find(|d| d.code.0 == "TF0302")
            .unwrap_or_else(|| panic!("{name}: no TF0302 in {:?}", a.diagnostics));
        assert!(d.is_error(), "{name}");
        // on the `file` property of `plant urdf` in the task
        assert_eq!(file.line_col(d.span.start).line, 6, "{name}");
        // and, but for the chain-level inertia check, at a line and column of the description
        if name != "missing_inertials.urdf" {
            let at = format!("tests/fixtures/urdf/{name}:");
            assert!(d.message.contains(&at), "{name}: {}", d.message);
        }
        assert!(d.help.is_some(), "{name}");
    }
}

#[test]
fn malformed_descriptions_render_as_snapshots() {
    insta::glob!("fixtures/urdf/*.urdf", |path| {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name == "base.urdf" {
            return;
        }
        let file = task_for(&name);
        let a = driver::lint(&file);
        let all: Vec<String> = a
            .diagnostics
            .iter()
            .map(|d| diagnostic::render(&file, d, false))
            .collect();
        insta::assert_snapshot!(all.join("\n\n"));
    });
}

fn tf(dir: &Path) -> Command {
    let mut c = Command::cargo_bin("taskframe").unwrap();
    c.current_dir(dir);
    c
}

#[test]
fn compile_run_and_export_refuse_what_lint_refuses_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    for name in fixtures() {
        std::fs::copy(dir().join(&name), tmp.path().join(&name)).unwrap();
        let task = tmp.path().join("arm.task");
        std::fs::write(&task, &task_for(&name).text).unwrap();
        for args in [
            vec!["compile", "arm.task", "-o", "out.json"],
            vec!["run", "arm.task", "--trace", "out.csv"],
            vec![
                "export",
                "arm.task",
                "--target",
                "urscript",
                "-o",
                "out.script",
            ],
            vec![
                "export",
                "arm.task",
                "--target",
                "ros2-admittance",
                "-o",
                "out",
            ],
        ] {
            let out = tf(tmp.path()).args(&args).output().unwrap();
            let code = out.status.code();
            assert!(
                matches!(code, Some(1) | Some(2)),
                "{name}: {args:?} exited {code:?}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            assert!(
                String::from_utf8_lossy(&out.stderr).contains("TF0302"),
                "{name}: {args:?}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        for out in ["out.json", "out.csv", "out.script", "out"] {
            assert!(!tmp.path().join(out).exists(), "{name}: {out} written");
        }
    }
}

#[test]
fn a_hundred_thousand_nested_elements_are_refused_at_the_limit() {
    let n = 100_000;
    let text = format!(
        "<robot name=\"deep\"><link name=\"a\">{}{}</link></robot>",
        "<visual>".repeat(n),
        "</visual>".repeat(n)
    );
    let e = chain(&text, "a", "a").unwrap_err();
    assert!(e.message.contains("nest more than"), "{}", e.message);
    // the first element past the limit: `robot`, `link`, then 31 visuals
    let limit = taskframe::dynamics::urdf::MAX_DEPTH;
    let col = "<robot name=\"deep\"><link name=\"a\">".len() + (limit - 2) * "<visual>".len() + 1;
    assert_eq!(e.at, Some((1, col as u32)));
}

#[test]
fn a_description_that_is_not_a_regular_file_is_refused_at_once() {
    let tmp = tempfile::tempdir().unwrap();
    let fifo = tmp.path().join("robot.urdf");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    let text = task_for("robot.urdf")
        .text
        .replace("robot.urdf", fifo.to_str().unwrap());
    let task = tmp.path().join("arm.task");
    std::fs::write(&task, &text).unwrap();
    // a reader that blocked on the FIFO would never answer: the test's own
    // time limit (it would hang) is what fails it
    for args in [vec!["lint", "arm.task"], vec!["run", "arm.task"]] {
        let out = tf(tmp.path())
            .args(&args)
            .timeout(std::time::Duration::from_secs(60))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(if args[0] == "lint" { 1 } else { 2 }),
            "{args:?}: {err}"
        );
        assert!(err.contains("is a FIFO, not a regular file"), "{err}");
    }
    // a device that never ends is refused, not read
    let dev = text.replace(fifo.to_str().unwrap(), "/dev/zero");
    let a = driver::lint(&SourceFile::new(task.display().to_string(), dev));
    assert!(
        a.diagnostics.iter().any(|d| d
            .message
            .contains("is a character device, not a regular file")),
        "{:?}",
        a.diagnostics
    );
}

/// A link's inertia tensor: principal moments `m` turned by the rotation
/// of angle `a` about axis `u`, written as URDF's six entries.
fn tensor(m: [f64; 3], u: [f64; 3], a: f64) -> [f64; 6] {
    let r = nalgebra::Rotation3::from_axis_angle(
        &nalgebra::Unit::new_normalize(nalgebra::Vector3::from(u)),
        a,
    );
    let i = r.matrix() * nalgebra::Matrix3::from_diagonal(&m.into()) * r.matrix().transpose();
    [
        i[(0, 0)],
        i[(0, 1)],
        i[(0, 2)],
        i[(1, 1)],
        i[(1, 2)],
        i[(2, 2)],
    ]
}

fn with_inertia(mass: f64, t: [f64; 6]) -> String {
    std::fs::read_to_string(dir().join("base.urdf")).unwrap().replacen(
        "<mass value=\"1\"/>\n      <inertia ixx=\"0.001\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/>",
        &format!(
            "<mass value=\"{mass:e}\"/>\n      <inertia ixx=\"{:e}\" ixy=\"{:e}\" ixz=\"{:e}\" iyy=\"{:e}\" iyz=\"{:e}\" izz=\"{:e}\"/>",
            t[0], t[1], t[2], t[3], t[4], t[5]
        ),
        1,
    )
}

/// What a tensor is by construction, for the property below.
#[derive(Clone, Debug)]
enum Inertial {
    /// principal moments obeying the triangle inequality with room
    Physical(f64, [f64; 3]),
    /// one principal moment negative by at least 1 % of the largest
    NotSemiDefinite(f64, [f64; 3]),
    /// I₁ + I₂ below I₃ by at least 1 % of it
    Triangle(f64, [f64; 3]),
    /// an entry NaN, ±∞ or past the bound
    NotFinite(f64, usize, f64),
}

fn inertials() -> impl Strategy<Value = Inertial> {
    let mass = 1e-3f64..100.0;
    let scale = 1e-4f64..10.0;
    prop_oneof![
        (mass.clone(), scale.clone(), 0.0f64..1.0, 0.0f64..1.0).prop_map(|(m, s, a, b)| {
            // I₃ ≤ I₁ + I₂ with I₁ ≤ I₂ ≤ I₃: I₁ = s·(0.2 + a), I₂ = I₁ + s·b, I₃ in [I₂, 0.98 (I₁ + I₂)]
            let i1 = s * (0.2 + a);
            let i2 = i1 + s * b;
            let i3 = i2 + (0.98 * (i1 + i2) - i2).max(0.0) * a;
            Inertial::Physical(m, [i1, i2, i3])
        }),
        (mass.clone(), scale.clone(), 0.01f64..1.0)
            .prop_map(|(m, s, f)| { Inertial::NotSemiDefinite(m, [-f * s, s, s]) }),
        (mass.clone(), scale, 0.01f64..0.9).prop_map(|(m, s, f)| {
            // I₁ + I₂ = (1 − f) I₃
            Inertial::Triangle(m, [0.5 * (1.0 - f) * s, 0.5 * (1.0 - f) * s, s])
        }),
        (
            mass,
            0usize..6,
            prop_oneof![
                Just(f64::NAN),
                Just(f64::INFINITY),
                Just(f64::NEG_INFINITY),
                Just(1e300),
                Just(-1e7)
            ]
        )
            .prop_map(|(m, k, v)| Inertial::NotFinite(m, k, v)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn inertial_values_are_accepted_exactly_when_a_rigid_body_has_them(
        i in inertials(),
        u in prop::array::uniform3(-1.0f64..1.0),
        angle in -3.2f64..3.2,
    ) {
        prop_assume!(u.iter().map(|x| x * x).sum::<f64>() > 1e-2);
        let (text, physical) = match &i {
            Inertial::Physical(m, p) => (with_inertia(*m, tensor(*p, u, angle)), true),
            Inertial::NotSemiDefinite(m, p) | Inertial::Triangle(m, p) => {
                (with_inertia(*m, tensor(*p, u, angle)), false)
            }
            Inertial::NotFinite(m, k, v) => {
                let mut t = tensor([0.001, 0.01, 0.01], u, angle);
                t[*k] = *v;
                (with_inertia(*m, t), false)
            }
        };
        let got = chain(&text, "base", "tip");
        prop_assert_eq!(got.is_ok(), physical, "{:?}: {:?}", i, got.as_ref().err());
        if let Ok(c) = got {
            let h = c.mass_matrix(&[0.3, -0.4]);
            prop_assert!(h.iter().all(|x| x.is_finite()));
        }
    }

    #[test]
    fn a_mass_is_accepted_exactly_when_it_is_finite_and_within_bounds(
        m in prop_oneof![
            Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY),
            -1e3f64..-1e-9, 0.0f64..1e6, 1.0001e6f64..1e300
        ]
    ) {
        let text = with_inertia(m, tensor([0.001, 0.01, 0.01], [0.0, 0.0, 1.0], 0.0));
        let ok = m.is_finite() && (0.0..=1e6).contains(&m);
        prop_assert_eq!(chain(&text, "base", "tip").is_ok(), ok, "mass {}", m);
    }
}

/// A DOCTYPE (some exporters write one) is read; entities that expand
/// without bound (billion laughs) are refused at once, not expanded.
#[test]
fn a_doctype_is_read_and_an_entity_bomb_refused() {
    let base = std::fs::read_to_string(dir().join("base.urdf")).unwrap();
    let with_dtd = base.replacen("<robot", "<!DOCTYPE robot>\n<robot", 1);
    assert!(chain(&with_dtd, "base", "tip").is_ok());
    let mut bomb =
        String::from("<?xml version=\"1.0\"?>\n<!DOCTYPE lolz [\n<!ENTITY l0 \"lol\">\n");
    for k in 1..12 {
        let refs = format!("&l{};", k - 1).repeat(10);
        bomb += &format!("<!ENTITY l{k} \"{refs}\">\n");
    }
    bomb += "]>\n<robot name=\"&l11;\"><link name=\"a\"/></robot>";
    let e = chain(&bomb, "a", "a").unwrap_err();
    assert!(e.message.starts_with("not XML"), "{}", e.message);
}
