//! A phase's controller and gains, resolved with their defaults. Whether the
//! gains are sound (critically damped, below a tenth of the rate, a stable
//! force loop) is for the lints (TF0501–TF0503).
//!
//! Trajectory loop: u = ẍ_d + K_D ė + K_P e, F = Ĥ u (Fig. 7-7), with
//! K_P = ω², K_D = 2ζω, ω = 2π·bandwidth (critically damped at ζ = 1).
//! Force loop (7-18), (7-19): α_P = λ², α_D = 2ζ_F λ, λ = 2π·force_bandwidth.
//!
//! Defaults: bandwidth 10 Hz, damping 1, force_bandwidth = bandwidth / 2,
//! force_damping 1; impedance damping ratio 1; an impedance axis without a
//! declared stiffness gets the trajectory bandwidth's, K_P = ω² Ĥ.

use super::Ctx;
use super::decls;
use super::schema::GAINS;
use crate::diagnostic::Diagnostic;
use crate::model::task::*;
use crate::rules;
use crate::syntax::ast;
use std::f64::consts::PI;

pub(super) fn controller(ctx: &mut Ctx, ph: &ast::PhaseDecl) -> ControllerKind {
    for (i, c) in ph.controllers.iter().enumerate() {
        if i > 0 {
            ctx.diags.push(
                Diagnostic::new(
                    rules::DUPLICATE,
                    c.span,
                    "a second `controller` in one phase".to_string(),
                )
                .label(ph.controllers[0].span, "first here")
                .help("a phase has one controller"),
            );
        }
    }
    match ph.controllers.first().map(|c| (c, c.name.as_str())) {
        None | Some((_, "hybrid")) => ControllerKind::Hybrid,
        Some((_, "impedance")) => ControllerKind::Impedance,
        Some((_, "sliding")) => ControllerKind::Sliding,
        Some((_, "dynamic_impedance")) => ControllerKind::DynamicImpedance,
        Some((_, "admittance")) => ControllerKind::Admittance,
        Some((c, other)) => {
            ctx.diags.push(
                Diagnostic::new(
                    rules::UNRESOLVED,
                    c.span,
                    format!("no controller named `{other}`"),
                )
                .did_you_mean(
                    other,
                    [
                        "hybrid",
                        "impedance",
                        "sliding",
                        "dynamic_impedance",
                        "admittance",
                    ],
                    || {
                        "controllers: hybrid (default), impedance, sliding, dynamic_impedance, admittance".into()
                    },
                ),
            );
            ControllerKind::Hybrid
        }
    }
}

/// The phase's gains; `inertia_hat` is the controller's diagonal inertia
/// estimate Ĥ in the frame (m̂ ×3, Î ×3), which sets the impedance defaults.
pub(super) fn gains(ctx: &mut Ctx, ph: &ast::PhaseDecl, inertia_hat: [f64; 6]) -> Gains {
    let empty = ast::Props {
        entries: vec![],
        span: ph.name.span,
    };
    for extra in ph.gains.iter().skip(1) {
        ctx.diags.push(
            Diagnostic::new(
                rules::DUPLICATE,
                extra.span,
                "a second `gains` block in one phase".to_string(),
            )
            .label(ph.gains[0].span, "first here")
            .help("put all gains in one block"),
        );
    }
    let props = ph.gains.first().unwrap_or(&empty);
    let c = decls::check(props, GAINS, &[], "gains", props.span, &mut ctx.ev());
    let p = &c.params;
    let bw = p.scalar("bandwidth").unwrap_or(10.0);
    let zeta = p.scalar("damping").unwrap_or(1.0);
    let w = 2.0 * PI * bw;
    let mut kp = [w * w; 6];
    let mut kd = [2.0 * zeta * w; 6];
    if let Some(v) = p.get("kp") {
        kp.copy_from_slice(v);
    }
    if let Some(v) = p.get("kd") {
        kd.copy_from_slice(v);
    }
    let fbw = p.scalar("force_bandwidth").unwrap_or(bw / 2.0);
    let fz = p.scalar("force_damping").unwrap_or(1.0);
    let lam = 2.0 * PI * fbw;
    let imp_zeta = p.scalar("impedance_damping").unwrap_or(1.0);
    let stiff = match (p.get("stiffness"), p.get("rot_stiffness")) {
        (None, None) => None,
        (s, r) => Some(std::array::from_fn(|i| {
            let given = if i < 3 {
                s.map(|v| v[i])
            } else {
                r.map(|v| v[i - 3])
            };
            given.unwrap_or(w * w * inertia_hat[i])
        })),
    };
    // critically damped against the estimated inertia: K_D = 2ζ√(K_P Ĥ)
    let damp = stiff.map(|k: [f64; 6]| {
        std::array::from_fn(|i| 2.0 * imp_zeta * (k[i] * inertia_hat[i]).sqrt())
    });
    Gains {
        bandwidth_hz: bw,
        damping: zeta,
        kp,
        kd,
        force_bandwidth_hz: fbw,
        force_damping: fz,
        alpha_p: lam * lam,
        alpha_d: 2.0 * fz * lam,
        impedance_stiffness: stiff,
        impedance_damping: damp,
        antisymmetric: p.scalar("antisymmetric"),
        boundary_layer: p.scalar("boundary_layer"),
        disturbance: p.scalar("disturbance").unwrap_or(0.0),
        eta: p.scalar("eta").unwrap_or(0.0),
        bias_every: p.scalar("bias_every").map(|n| n.round().max(1.0) as u32),
        admittance: p.scalar("admittance"),
        spans: GainSpans {
            block: props.span,
            bandwidth: p.span("bandwidth"),
            damping: p.span("damping"),
            kp: p.span("kp"),
            kd: p.span("kd"),
            force_bandwidth: p.span("force_bandwidth"),
        },
    }
}

/// The controller's diagonal inertia estimate Ĥ in the frame: m̂ on
/// translations, the inertia estimate on rotations. For the two-link arm, the
/// total estimated link mass and m̂·l² about the shoulder.
pub(super) fn inertia_estimate(p: &Plant) -> [f64; 6] {
    let m = p.mass().estimate;
    let (m, rot) = match &p.spec {
        PlantSpec::Cartesian(c) => (m, c.inertia_estimate),
        PlantSpec::TwoLink(a) => {
            let l: f64 = a.link_lengths.iter().sum();
            (m, [m * l * l; 3])
        }
        // the lightest estimated effective mass and inertia at the start
        PlantSpec::Urdf(u) => {
            use crate::kernel::serial;
            let (m, i) = serial::mobility(u, &u.start, serial::Which::Estimated)
                .map_or((m, 1.0), |w| serial::lightest(&w));
            (m, [i; 3])
        }
    };
    [m, m, m, rot[0], rot[1], rot[2]]
}
