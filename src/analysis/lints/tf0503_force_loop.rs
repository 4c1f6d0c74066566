//! TF0503 force-loop-unstable: the force law (7-19) uses the estimate k̂_E;
//! with the true k_E the loop gain scales by k_E/k̂_E (underestimating k_E
//! raises the effective bandwidth, section 7.3.1). The sampled closed loop
//! ([`crate::kernel::force_loop`]) is checked across the declared stiffness
//! and mass bounds, for each force-controlled phase with well-posed rows
//! under a (7-19) law; the message names the stiffness where it fails and a
//! bandwidth that is stable. Behind a compliant wrist, k_E along each
//! commanded force row is the part's in series with the wrist's along it.
//! On the two-link arm the loop's mass is the effective mass 1/(dᵀΛ⁻¹d)
//! along the row (what the simulator's law scales by), checked at every
//! configuration the phase can visit ([`crate::kernel::two_link::configurations`]):
//! it changes with the configuration, and grows without bound along a
//! stretched arm.
//!
//! Impedance-type phases have a contact loop of their own, checked the same
//! way ([`crate::kernel::force_loop::impedance_loop_check`]) on each frame
//! axis a part's stiffness acts along (a wall's normal, an axis whose motion
//! a natural constraint holds): dynamic impedance sliding control feeds the
//! part's force back through its target, whose rate (k_P + k_E)/k_D on a
//! stiff part can be faster than the sampled loop follows (it bounces off
//! the part instead of resting at (7-12)); (7-5)'s K_D is a gain on the
//! sampled velocity. Predictive: `run` still simulates the task.

use super::super::resolve::{Resolved, ResolvedPhase};
use super::Cx;
use crate::diagnostic::Diagnostic;
use crate::kernel::force_loop::{
    Blame, dynamic_impedance_gain, force_loop_check, impedance_gain, impedance_loop_check,
};
use crate::kernel::two_link;
use crate::model::spec::{EnvSpec, Plant, PlantSpec, Uncertain, effective_stiffness};
use crate::model::task::{ControllerKind, Origin};
use crate::model::text::fmt_num;
use crate::rules;

pub(super) fn check(cx: &Cx, out: &mut Vec<Diagnostic>) {
    let r = cx.task;
    let (Some(plant), Some(rate)) = (&r.plant, r.control.as_ref().map(|c| c.rate_hz)) else {
        return;
    };
    // the sensor's low-pass filter is in the force loop (the simulator's model)
    let filter_hz = r.sensor.as_ref().and_then(|s| s.filter_hz);
    for p in &r.phases {
        if p.controller.is_impedance() {
            impedance_loop(r, plant, rate, p, out);
            continue;
        }
        if p.controller == ControllerKind::Admittance {
            if p.rows_ok() && p.force_controlled() {
                admittance_loop(r, plant, rate, p, out);
            }
            continue;
        }
        if !p.rows_ok() || !p.force_controlled() {
            continue;
        }
        let name = &p.ast.name;
        let span = p.gains.spans.force_bandwidth.unwrap_or(name.span);
        // the directions the phase commands a force along (frame axes)
        let rows = p.force_directions();
        let frame = r.frame_of(p).map(|f| f.rotation);
        let masses = PhaseMasses::new(r, plant, p);
        for env in r.contacts_of(p) {
            let declared = &env.contact.stiffness.value;
            let failing = rows.iter().find_map(|d| {
                let k = match &frame {
                    Some(f) => effective_stiffness(declared, r.tools.first(), f, *d),
                    None => *declared,
                };
                masses.along(*d).into_iter().find_map(|(q, m)| {
                    force_loop_check(&m, &k, &p.gains, rate, filter_hz).map(|f| (f, k, q, m))
                })
            });
            let Some((fail, k, q, m)) = failing else {
                continue;
            };
            let (k_fail, radius, safe) = (fail.stiffness, fail.radius, fail.safe_bandwidth);
            let bound = match fail.blame {
                Blame::Stiffness => "tighten the stiffness bound".to_string(),
                Blame::Mass => format!(
                    "tighten the mass bound (the loop fails at m = {} kg, stable at the true mass)",
                    fmt_num(fail.mass)
                ),
                Blame::Both => "tighten the stiffness and mass bounds".to_string(),
            };
            let mut d = Diagnostic::new(rules::FORCE_LOOP_UNSTABLE, span, format!(
                    "the force loop of phase `{}` is unstable at {} Hz for k_E = {} N/m (spectral radius {})",
                    name.name,
                    fmt_num(rate),
                    fmt_num(k_fail),
                    fmt_num(radius)
                ))
                .label(env.span, stiffness_label(env, declared, &k));
            let mut fixes = format!(
                "lower `force_bandwidth` below {} Hz, raise the control rate",
                fmt_num(safe)
            );
            if let (Some(fc), Some(sensor)) = (filter_hz, r.sensor.as_ref()) {
                // is it the filter? the same loop without it
                let unfiltered = force_loop_check(&m, &k, &p.gains, rate, None).is_none();
                let what = if unfiltered {
                    format!(
                        "the loop reads the force through the sensor's {} Hz filter, whose lag makes it unstable (stable without it)",
                        fmt_num(fc)
                    )
                } else {
                    format!(
                        "the loop reads the force through the sensor's {} Hz filter",
                        fmt_num(fc)
                    )
                };
                d = d.label(sensor.span, what);
                if unfiltered {
                    fixes.push_str(&format!(
                        ", raise the filter's cut-off well above {} Hz",
                        fmt_num(p.gains.force_bandwidth_hz)
                    ));
                }
            }
            let d = d.help(format!("{fixes}, or {bound}"));
            out.push(mass_label(d, plant, q, &m));
        }
    }
}

/// The sampled admittance loop across the declared stiffness and mass
/// bounds, along each commanded force row.
fn admittance_loop(
    r: &crate::analysis::resolve::Resolved,
    plant: &Plant,
    rate: f64,
    p: &crate::analysis::resolve::ResolvedPhase,
    out: &mut Vec<Diagnostic>,
) {
    use crate::kernel::force_loop::admittance_loop_radius;
    let g = &p.gains;
    let w = 2.0 * std::f64::consts::PI * g.bandwidth_hz;
    let (kp, kd) = (w * w, 2.0 * g.damping * w);
    let frame = r.frame_of(p).map(|f| f.rotation);
    let rows = p.force_directions();
    let masses = PhaseMasses::new(r, plant, p);
    let filter = crate::kernel::force_loop::filter_alpha(
        r.sensor.as_ref().and_then(|s| s.filter_hz),
        1.0 / rate,
    );
    for env in r.contacts_of(p) {
        let declared = &env.contact.stiffness.value;
        for d in &rows {
            let k = match &frame {
                Some(f) => effective_stiffness(declared, r.tools.first(), f, *d),
                None => *declared,
            };
            let k_a = g
                .admittance
                .unwrap_or(2.0 * std::f64::consts::PI * g.force_bandwidth_hz / k.estimate);
            let [k_lo, k_hi] = k.true_range();
            for (q, m) in masses.along(*d) {
                let [m_lo, m_hi] = m.true_range();
                let failing = (0..=24)
                    .map(|i| k_lo * (k_hi / k_lo).powf(f64::from(i) / 24.0))
                    .flat_map(|kk| [m_lo, m_hi, m.value].map(|mm| (kk, mm)))
                    .map(|(kk, mm)| {
                        (
                            kk,
                            mm,
                            admittance_loop_radius(
                                mm,
                                m.estimate,
                                kk,
                                k_a,
                                kp,
                                kd,
                                1.0 / rate,
                                filter,
                            ),
                        )
                    })
                    .find(|x| x.2 >= 1.0 || x.2.is_nan());
                let Some((k_fail, m_fail, radius)) = failing else {
                    continue;
                };
                let d = Diagnostic::new(
                    rules::FORCE_LOOP_UNSTABLE,
                    g.spans.force_bandwidth.unwrap_or(p.ast.name.span),
                    format!(
                        "the admittance loop of phase `{}` is unstable at {} Hz for k_E = {} N/m and m = {} kg (spectral radius {})",
                        p.ast.name.name,
                        fmt_num(rate),
                        fmt_num(k_fail),
                        fmt_num(m_fail),
                        fmt_num(radius)
                    ),
                )
                .label(env.span, stiffness_label(env, declared, &k))
                .help(format!(
                    "K_a = {} m/(N·s) moves the reference at K_a·k_E = {} 1/s against this part: lower `admittance` (or `force_bandwidth`), lower the position loop's `bandwidth`, or raise the control rate",
                    fmt_num(k_a),
                    fmt_num(k_a * k_fail)
                ));
                out.push(mass_label(d, plant, q, &m));
                return;
            }
        }
    }
}

/// What the label on an environment says of its stiffness along the row.
fn stiffness_label(
    env: &crate::model::spec::Environment,
    declared: &Uncertain,
    k: &Uncertain,
) -> String {
    let (verb, behind) = if k == declared {
        ("declares", "")
    } else {
        ("gives", " (the part in series with the wrist)")
    };
    let [lo, hi] = k.true_range();
    format!(
        "`{}` {verb} k_E in [{}, {}] N/m around the estimate {} N/m{behind}",
        env.name,
        fmt_num(lo),
        fmt_num(hi),
        fmt_num(k.estimate)
    )
}

/// On the arm, a label saying at which configuration and effective mass the loop fails.
fn mass_label(d: Diagnostic, plant: &Plant, q: Option<Vec<f64>>, m: &Uncertain) -> Diagnostic {
    match q {
        Some(q) => d.label(plant.span, format!(
            "at q = {} the arm's effective mass along the row is {} kg (the controller's estimate {} kg)",
            crate::model::text::fmt_degrees(&q),
            fmt_num(m.value),
            fmt_num(m.estimate)
        )),
        None => d,
    }
}

/// The masses a phase's loops act on: the body's, or the arm's effective
/// mass along a direction at each configuration the phase can visit.
pub(super) struct PhaseMasses<'a> {
    plant: &'a Plant,
    frame: Option<[[f64; 3]; 3]>,
    configurations: Vec<Vec<f64>>,
}

impl<'a> PhaseMasses<'a> {
    pub(super) fn new(r: &Resolved, plant: &'a Plant, p: &ResolvedPhase) -> PhaseMasses<'a> {
        let frame = r.frame_of(p).map(|f| f.rotation);
        let timeout = p.guards.timeout.as_ref().map_or(0.0, |t| t.after);
        let configurations = match (&plant.spec, &frame, r.tools.first()) {
            (PlantSpec::TwoLink(arm), Some(f), Some(tool)) => {
                two_link::configurations(arm, tool.start, f, &p.rows.motion, &p.rows.paths, timeout)
                    .into_iter()
                    .map(|q| q.to_vec())
                    .collect()
            }
            (PlantSpec::Urdf(arm), Some(f), Some(tool)) => crate::kernel::serial::configurations(
                arm,
                tool.start,
                f,
                &p.rows.motion,
                &p.rows.paths,
                timeout,
            ),
            _ => Vec::new(),
        };
        PhaseMasses {
            plant,
            frame,
            configurations,
        }
    }

    /// Along the frame direction `d`: (configuration, mass) pairs.
    pub(super) fn along(&self, d: [f64; 3]) -> Vec<(Option<Vec<f64>>, Uncertain)> {
        let world =
            |f: &[[f64; 3]; 3]| std::array::from_fn(|i| (0..3).map(|j| f[j][i] * d[j]).sum());
        match (&self.plant.spec, &self.frame) {
            (PlantSpec::TwoLink(arm), Some(f)) => {
                let qs: Vec<[f64; 2]> = self
                    .configurations
                    .iter()
                    .filter_map(|q| q.as_slice().try_into().ok())
                    .collect();
                two_link::effective_masses(arm, &qs, world(f))
                    .into_iter()
                    .map(|(q, m)| (Some(q.to_vec()), m))
                    .collect()
            }
            (PlantSpec::Urdf(arm), Some(f)) => {
                crate::kernel::serial::effective_masses(arm, &self.configurations, world(f))
                    .into_iter()
                    .zip(&self.configurations)
                    .filter(|(m, _)| m.value.is_finite() && m.estimate.is_finite())
                    .map(|(m, q)| (Some(q.clone()), m))
                    .collect()
            }
            _ => vec![(None, self.plant.mass())],
        }
    }
}

/// The contact loop of an impedance-type phase on each frame axis a part's
/// stiffness acts along.
fn impedance_loop(
    r: &Resolved,
    plant: &Plant,
    rate: f64,
    p: &ResolvedPhase,
    out: &mut Vec<Diagnostic>,
) {
    let Some(frame) = r.frame_of(p).map(|f| f.rotation) else {
        return;
    };
    let dynamic = p.controller == ControllerKind::DynamicImpedance;
    let g = &p.gains;
    let m_hat = plant.mass().estimate;
    let masses = PhaseMasses::new(r, plant, p);
    let lambda = 2.0 * std::f64::consts::PI * g.bandwidth_hz;
    let span = p
        .ast
        .controllers
        .first()
        .map_or(p.ast.name.span, |c| c.span);
    // the axes whose motion a natural constraint holds
    let held: Vec<usize> = p
        .rows
        .motion
        .iter()
        .filter(|row| row.origin == Origin::Natural)
        .filter_map(|row| {
            let nonzero: Vec<usize> = (0..6).filter(|j| row.coef[*j] != 0.0).collect();
            (nonzero.len() == 1 && nonzero[0] < 3).then_some(nonzero[0])
        })
        .collect();
    for i in 0..3 {
        // k_P and k_D on this axis, as the laws take them
        let (k_p, k_d) = match (g.impedance_stiffness, g.impedance_damping) {
            (Some(s), d) => (s[i], d.map_or(0.0, |d| d[i])),
            (None, _) if dynamic => (m_hat * g.kp[i], m_hat * g.kd[i]),
            // (7-5) without a stiffness is the trajectory loop
            (None, _) => return,
        };
        if dynamic && k_d <= 0.0 {
            continue;
        }
        let mut axis = [0.0; 3];
        axis[i] = 1.0;
        for env in r.contacts_of(p) {
            // the share of the part's stiffness along this axis
            let share = match &env.spec {
                EnvSpec::Wall(h) | EnvSpec::Plane(h) => (0..3)
                    .map(|j| frame[i][j] * h.normal[j])
                    .sum::<f64>()
                    .powi(2),
                _ if held.contains(&i) => 1.0,
                _ => 0.0,
            };
            if share < 1e-3 {
                continue;
            }
            let declared = &env.contact.stiffness.value;
            let k_law = effective_stiffness(declared, r.tools.first(), &frame, axis);
            let k = Uncertain {
                value: share * k_law.value,
                estimate: share * k_law.estimate,
                ..k_law
            };
            let failing = masses.along(axis).into_iter().find_map(|(q, m)| {
                impedance_loop_check(&m, &k, k_d, rate, dynamic, |m_hat, k, kd| {
                    if dynamic {
                        dynamic_impedance_gain(m_hat, k, k_law.estimate, k_p, kd, lambda)
                    } else {
                        impedance_gain(k_p, kd)
                    }
                })
                .map(|f| (f, q, m))
            });
            let Some(((k_fail, radius, fix), q, m)) = failing else {
                continue;
            };
            let axis_name = ["x", "y", "z"][i];
            let message = if dynamic {
                let rate_target = (k_p + k_fail) / k_d;
                format!(
                    "dynamic impedance in phase `{}` cannot follow its target on `{}` at {} Hz: along frame {axis_name} the target's rate (k_P + k_E)/k_D = {} rad/s is {} per control period (spectral radius {} at k_E = {} N/m)",
                    p.ast.name.name,
                    env.name,
                    fmt_num(rate),
                    fmt_num(rate_target),
                    fmt_num(rate_target / rate),
                    fmt_num(radius),
                    fmt_num(k_fail)
                )
            } else {
                format!(
                    "impedance control in phase `{}` is unstable on `{}` at {} Hz: along frame {axis_name} its damping K_D = {} N·s/m is too large a gain for the sampled loop (spectral radius {} at k_E = {} N/m)",
                    p.ast.name.name,
                    env.name,
                    fmt_num(rate),
                    fmt_num(k_d),
                    fmt_num(radius),
                    fmt_num(k_fail)
                )
            };
            let help = match (fix, dynamic) {
                (Some(kd), true) => format!(
                    "raise the damping k_D along {axis_name} to at least {} N·s/m (`impedance_damping`, or `kd` without a `stiffness`), raise the control rate, or use `controller impedance` (7-5), which does not feed the part's force back",
                    fmt_num(kd)
                ),
                (Some(kd), false) => format!(
                    "lower the damping K_D along {axis_name} below {} N·s/m (`impedance_damping`), or raise the control rate",
                    fmt_num(kd)
                ),
                (None, _) => {
                    "raise the control rate, or soften the contact (a compliant wrist)".to_string()
                }
            };
            let d = Diagnostic::new(rules::FORCE_LOOP_UNSTABLE, span, message)
                .label(env.span, stiffness_label(env, declared, &k_law))
                .help(help);
            let d = match g.spans.block {
                b if b != p.ast.name.span => d.label(
                    b,
                    format!(
                        "k_P = {} N/m, k_D = {} N·s/m along {axis_name}",
                        fmt_num(k_p),
                        fmt_num(k_d)
                    ),
                ),
                _ => d,
            };
            out.push(mass_label(d, plant, q, &m));
        }
    }
}
