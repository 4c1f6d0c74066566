//! Declarations → typed specs: `plant`, `control`, `sensor`, `environment`
//! and `tool` blocks are checked against their schemas, then every property
//! (or its default) is written into the typed field the later phases read.
//! Geometry that cannot be built (a surface without a tangent at its start, a
//! crank whose zero lies along its axis) is a TF0301 here.

use super::Ctx;
use super::decls::{self, Checked};
use super::schema::{self, EnvKind};
use crate::diagnostic::Diagnostic;
use crate::model::formula::Curve;
use crate::model::spec::*;
use crate::model::text::suggest;
use crate::rules;
use crate::syntax::ast;
use nalgebra::Vector3;

fn spanned(c: &Checked, key: &str) -> Option<Spanned<f64>> {
    Some(Spanned::new(
        c.params.scalar(key)?,
        c.params.span(key).unwrap_or_default(),
    ))
}

pub(super) fn plant(ctx: &mut Ctx, d: &ast::Decl) -> Option<Plant> {
    let kind_name = d.name.as_ref().map(|n| n.name.as_str()).unwrap_or("");
    let (schema, model, limits) = match kind_name {
        "cartesian" => (
            schema::CARTESIAN,
            schema::MODEL_CARTESIAN,
            schema::LIMITS_CARTESIAN,
        ),
        "two_link" => (
            schema::TWO_LINK,
            schema::MODEL_TWO_LINK,
            schema::LIMITS_TWO_LINK,
        ),
        "urdf" => (schema::URDF, schema::MODEL_URDF, schema::LIMITS_URDF),
        other => {
            let span = d.name.as_ref().map(|n| n.span).unwrap_or(d.kind_span);
            ctx.diags.push(
                Diagnostic::new(rules::UNRESOLVED, span, format!("unknown plant `{other}`"))
                    .did_you_mean(other, ["cartesian", "two_link", "urdf"], || {
                        "plants: `cartesian` (6-DOF rigid body), `two_link` (planar arm of Fig. 7-3) and `urdf` (a serial arm from its description)"
                            .into()
                    }),
            );
            return None;
        }
    };
    let c = decls::check(
        &d.props,
        schema,
        &[("model", model), ("limits", limits)],
        &format!("plant {kind_name}"),
        d.kind_span
            .to(d.name.as_ref().map(|n| n.span).unwrap_or(d.kind_span)),
        &mut ctx.ev(),
    );
    let model = c.blocks.get("model");
    let lim = c.blocks.get("limits");
    let spec = if kind_name == "cartesian" {
        let (mass, span) = decls::uncertain("mass", &c, model)?;
        ctx.bounded.push(("mass", mass, span));
        let inertia = c.params.vec3("inertia")?;
        PlantSpec::Cartesian(CartesianSpec {
            mass,
            inertia,
            inertia_estimate: model
                .and_then(|m| m.params.vec3("inertia"))
                .unwrap_or(inertia),
        })
    } else if kind_name == "urdf" {
        PlantSpec::Urdf(Box::new(urdf(ctx, &c, model, lim, d.span)?))
    } else {
        let link_masses = c.params.vec2("link_masses")?;
        PlantSpec::TwoLink(TwoLinkSpec {
            link_lengths: c.params.vec2("link_lengths")?,
            link_masses,
            link_masses_estimate: model
                .and_then(|m| m.params.vec2("link_masses"))
                .unwrap_or(link_masses),
            mass_ratio_bounds: [Some(&c), model]
                .into_iter()
                .flatten()
                .find_map(|x| x.estimates.get("link_masses").and_then(|e| e.bounds))
                .unwrap_or([1.0, 1.0]),
            joint_friction: c.params.scalar("joint_friction").unwrap_or(0.0),
            start_angles: c.params.vec2("start_angles")?,
            base: c.params.vec3("base").unwrap_or([0.0; 3]),
            joint_torque_limits: lim
                .and_then(|l| l.params.vec2("torque"))
                .unwrap_or([f64::INFINITY; 2]),
        })
    };
    // a two-link arm's `limits.torque` are joint torques (in its spec), not an
    // end-effector torque limit
    let torque = match spec {
        PlantSpec::Cartesian(_) => lim.and_then(|l| spanned(l, "torque")),
        PlantSpec::TwoLink(_) | PlantSpec::Urdf(_) => None,
    };
    Some(Plant {
        spec,
        limits: Limits {
            force: lim.and_then(|l| spanned(l, "force")),
            torque,
        },
        span: d.span,
    })
}

/// `plant urdf`: the description read relative to the task file, the chain
/// from `base` to `tip`, the start angles (one per moving joint) and the
/// model's deviations. An unreadable or malformed description, or a link it
/// lacks, is a TF0302 on the property that names it.
fn urdf(
    ctx: &mut Ctx,
    c: &Checked,
    model: Option<&Checked>,
    lim: Option<&Checked>,
    decl_span: crate::source::Span,
) -> Option<UrdfSpec> {
    let (file, file_span) = c.texts.get("file")?.clone();
    let (base, base_span) = c.texts.get("base")?.clone();
    let (tip, tip_span) = c.texts.get("tip")?.clone();
    let path = std::path::Path::new(&ctx.file.path)
        .parent()
        .unwrap_or(std::path::Path::new(""))
        .join(&file);
    let text = match crate::files::read_named_cached(&path) {
        Ok(t) => t,
        Err(e) => {
            ctx.diags.push(
                Diagnostic::new(
                    rules::UNRESOLVED,
                    file_span,
                    format!("cannot read the robot description `{}`: {e}", path.display()),
                )
                .primary("not readable")
                .help("the file is found relative to the task file's folder; `robots/` holds UR5e and Panda descriptions"),
            );
            return None;
        }
    };
    let chain = match crate::dynamics::urdf::chain(&text, &base, &tip) {
        Ok(chain) => chain,
        Err(e) => {
            // name the property the message is about: a defect of the
            // description itself (located in it) is on `file`
            let span = if e.at.is_some() {
                file_span
            } else if e.message.contains(&format!("`{tip}`")) {
                tip_span
            } else if e.message.contains(&format!("`{base}`")) {
                base_span
            } else {
                file_span
            };
            let help = if e.at.is_some() {
                "the description itself is wrong at the line and column named: a URDF is one tree of declared links, with finite numbers and physical masses and inertias"
            } else {
                "`base` and `tip` name links of the description, the tip below the base"
            };
            let place = match e.at {
                Some((line, col)) => format!("{}:{line}:{col}", path.display()),
                None => path.display().to_string(),
            };
            ctx.diags.push(
                Diagnostic::new(
                    rules::UNRESOLVED,
                    span,
                    format!("`{place}` does not give a serial arm: {e}"),
                )
                .help(help),
            );
            return None;
        }
    };
    let n = chain.dof();
    if n == 0 || n > crate::dynamics::MAX_DOF {
        ctx.diags.push(
            Diagnostic::new(
                rules::UNRESOLVED,
                tip_span,
                format!(
                    "the chain from `{base}` to `{tip}` has {n} moving joints; `plant urdf` simulates 1 to {}",
                    crate::dynamics::MAX_DOF
                ),
            )
            .help("choose a `tip` below at least one moving joint"),
        );
        return None;
    }
    if let Some(b) = chain
        .bodies
        .iter()
        .find(|b| b.kind == crate::dynamics::JointKind::Prismatic)
    {
        ctx.diags.push(
            Diagnostic::new(
                rules::UNRESOLVED,
                file_span,
                format!("joint `{}` is prismatic: `plant urdf` starts revolute joints only", b.joint),
            )
            .help("the dynamics handle prismatic joints, but `start` is a list of angles; use a chain of revolute joints"),
        );
        return None;
    }
    let start = c.params.get("start")?.to_vec();
    let start_span = c.params.span("start").unwrap_or(decl_span);
    if start.len() != n {
        let names: Vec<&str> = chain.bodies.iter().map(|b| b.joint.as_str()).collect();
        ctx.diags.push(
            Diagnostic::new(
                rules::DIMENSION,
                start_span,
                format!(
                    "`start` has {} angles, but the chain from `{base}` to `{tip}` has {n} joints",
                    start.len()
                ),
            )
            .help(format!(
                "one angle per joint, in order: {}",
                names.join(", ")
            )),
        );
        return None;
    }
    for (b, q) in chain.bodies.iter().zip(&start) {
        if *q < b.limits.lower - 1e-9 || *q > b.limits.upper + 1e-9 {
            ctx.diags.push(
                Diagnostic::new(
                    rules::OUT_OF_RANGE,
                    start_span,
                    format!(
                        "joint `{}` starts at {} deg, outside its limits [{}, {}] deg",
                        b.joint,
                        crate::model::text::fmt_num(q.to_degrees()),
                        crate::model::text::fmt_num(b.limits.lower.to_degrees()),
                        crate::model::text::fmt_num(b.limits.upper.to_degrees())
                    ),
                )
                .help("the description's `<limit lower upper>` bound every joint"),
            );
            return None;
        }
    }
    // what the simulator needs of the arm before its first tick (as `run`
    // refuses it): a joint-space inertia H(q) that is positive definite at
    // the start, which a body with no mass or inertia does not give
    if chain.mass_matrix(&start).cholesky().is_none() {
        let bare: Vec<&str> = chain
            .bodies
            .iter()
            .filter(|b| b.mass == 0.0 && b.inertia.iter().all(|x| *x == 0.0))
            .map(|b| b.joint.as_str())
            .collect();
        ctx.diags.push(
            Diagnostic::new(
                rules::UNRESOLVED,
                file_span,
                format!(
                    "`{}` has no positive-definite joint-space inertia H(q) at `start`{}",
                    path.display(),
                    if bare.is_empty() {
                        String::new()
                    } else {
                        format!(": the body of joint `{}` has no mass or inertia", bare.join("`, `"))
                    }
                ),
            )
            .label(start_span, "at these angles")
            .help("give each moving link an `<inertial>` with its mass and inertia (a link without one weighs nothing)"),
        );
        return None;
    }
    let mass_scale = match decls::uncertain("mass_scale", c, model) {
        Some((u, span)) => {
            ctx.bounded.push(("mass_scale", u, span));
            u
        }
        None => {
            let estimate = model.and_then(|m| m.params.scalar("mass_scale"));
            let bounds = [Some(c), model]
                .into_iter()
                .flatten()
                .find_map(|x| x.estimates.get("mass_scale").and_then(|e| e.bounds));
            Uncertain {
                value: 1.0,
                estimate: estimate.unwrap_or(1.0),
                ratio_bounds: bounds.unwrap_or([1.0, 1.0]),
            }
        }
    };
    let payload = c.params.scalar("payload").unwrap_or(0.0);
    let payload_estimate = model
        .and_then(|m| m.params.scalar("payload"))
        .or_else(|| {
            c.estimates
                .get("payload")
                .and_then(|e| e.estimate.as_ref()?.first().copied())
        })
        .unwrap_or(payload);
    let viscous = match c.params.scalar("joint_friction") {
        Some(d) => vec![d; n],
        None => chain.bodies.iter().map(|b| b.damping).collect(),
    };
    let coulomb = match c.params.scalar("joint_coulomb") {
        Some(f) => vec![f; n],
        None => chain.bodies.iter().map(|b| b.friction).collect(),
    };
    let joint_torque_limits = match lim.and_then(|l| l.params.get("torque")) {
        Some(t) if t.len() == n => t.to_vec(),
        Some(t) => {
            ctx.diags.push(
                Diagnostic::new(
                    rules::DIMENSION,
                    lim.and_then(|l| l.params.span("torque"))
                        .unwrap_or(decl_span),
                    format!(
                        "`limits.torque` has {} values, but the arm has {n} joints",
                        t.len()
                    ),
                )
                .help("one torque limit per joint, from the base"),
            );
            return None;
        }
        None => chain.bodies.iter().map(|b| b.limits.effort).collect(),
    };
    Some(UrdfSpec {
        file,
        base,
        tip,
        chain,
        start,
        mass_scale,
        payload,
        payload_estimate,
        viscous,
        coulomb,
        joint_torque_limits,
    })
}

pub(super) fn control(ctx: &mut Ctx, d: &ast::Decl) -> Option<Control> {
    if let Some(n) = &d.name {
        ctx.diags.push(
            Diagnostic::new(
                rules::UNKNOWN_PROPERTY,
                n.span,
                "`control` takes no name".to_string(),
            )
            .help("write `control { rate 1 kHz }`"),
        );
    }
    let c = decls::check(
        &d.props,
        schema::CONTROL,
        &[],
        "control",
        d.kind_span,
        &mut ctx.ev(),
    );
    c.params.scalar("rate").map(|rate_hz| Control {
        rate_hz,
        servo_hz: c.params.scalar("servo"),
        delay: c.params.scalar("delay"),
        virtual_mass: c.params.scalar("virtual_mass"),
    })
}

pub(super) fn sensor(ctx: &mut Ctx, d: &ast::Decl) -> Sensor {
    if let Some(n) = d.name.as_ref().filter(|n| n.name != "wrench") {
        ctx.diags.push(
            Diagnostic::new(
                rules::UNRESOLVED,
                n.span,
                format!("unknown sensor `{}`", n.name),
            )
            .help("the sensor is `sensor wrench { ... }` (a wrist force/torque sensor)"),
        );
    }
    let c = decls::check(
        &d.props,
        schema::SENSOR,
        &[],
        "sensor wrench",
        d.kind_span,
        &mut ctx.ev(),
    );
    let pair = |k: &str| {
        c.params
            .get(k)
            .map_or([0.0, 0.0], |v| [v[0], *v.get(1).unwrap_or(&v[0])])
    };
    Sensor {
        noise: pair("noise"),
        bias: pair("bias"),
        filter_hz: c.params.scalar("filter"),
        span: d.span,
    }
}

pub(super) fn world(ctx: &mut Ctx, d: &ast::Decl) -> World {
    if let Some(n) = &d.name {
        ctx.diags.push(
            Diagnostic::new(
                rules::UNKNOWN_PROPERTY,
                n.span,
                "`world` takes no name".to_string(),
            )
            .help("write `world { gravity [0, 0, -9.81] m/s^2 }`"),
        );
    }
    let c = decls::check(
        &d.props,
        schema::WORLD,
        &[],
        "world",
        d.kind_span,
        &mut ctx.ev(),
    );
    World {
        gravity: c.params.vec3("gravity").unwrap_or([0.0; 3]),
    }
}

pub(super) fn tool(ctx: &mut Ctx, d: &ast::Decl) -> Option<Tool> {
    let Some(name) = &d.name else {
        ctx.diags.push(
            Diagnostic::new(
                rules::MISSING,
                d.kind_span,
                "a tool needs a name".to_string(),
            )
            .help("write `tool peg { start [0, 0, 10] mm }`"),
        );
        return None;
    };
    let c = decls::check(
        &d.props,
        schema::TOOL,
        &[("wrist", schema::WRIST)],
        &format!("tool `{}`", name.name),
        name.span,
        &mut ctx.ev(),
    );
    let start = c.params.vec3("start")?;
    let [roll, pitch, yaw] = c.params.vec3("orientation").unwrap_or([0.0; 3]);
    let r = nalgebra::Rotation3::from_euler_angles(roll, pitch, yaw);
    let m = r.matrix();
    let diameter = c.params.scalar("diameter").unwrap_or(3e-3);
    let length = c.params.scalar("length");
    let mass = c.params.scalar("mass").unwrap_or(0.0);
    let wrist = match c.blocks.get("wrist") {
        None => None,
        Some(w) => {
            if mass <= 0.0 {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::MISSING,
                        name.span,
                        format!("tool `{}` has a wrist but no mass", name.name),
                    )
                    .help("the body beyond the wrist moves on its own: give its `mass`, e.g. `mass 0.2 kg`"),
                );
                return None;
            }
            Some(Wrist {
                lateral: w.params.scalar("lateral")?,
                axial: w.params.scalar("axial")?,
                rocking: w.params.scalar("rocking")?,
                torsion: w.params.scalar("torsion")?,
                center: w.params.scalar("center").unwrap_or(0.0),
                damping_ratio: w
                    .params
                    .scalar("damping_ratio")
                    .unwrap_or(DEFAULT_WRIST_DAMPING),
            })
        }
    };
    Some(Tool {
        name: name.name.clone(),
        start,
        rotation: std::array::from_fn(|j| std::array::from_fn(|i| m[(i, j)])),
        diameter,
        length,
        mass,
        inertia: c
            .params
            .vec3("inertia")
            .unwrap_or_else(|| cylinder_inertia(mass, diameter, length.unwrap_or(diameter))),
        center_of_mass: c
            .params
            .scalar("center_of_mass")
            .unwrap_or(0.5 * length.unwrap_or(0.0)),
        wrist,
        span: d.span,
    })
}

/// A solid cylinder's principal inertia about its centre [kg·m²]:
/// m(3r² + l²)/12 across, m r²/2 about its axis (z).
fn cylinder_inertia(m: f64, diameter: f64, length: f64) -> [f64; 3] {
    let r = 0.5 * diameter;
    let across = m * (3.0 * r * r + length * length) / 12.0;
    [across, across, 0.5 * m * r * r]
}

/// An environment declaration; `gripping_mass` \[kg\] sets a grip's default
/// damping (critical against the body that holds the handle).
pub(super) fn environment(ctx: &mut Ctx, d: &ast::Decl, gripping_mass: f64) -> Option<Environment> {
    let Some(name) = &d.name else {
        ctx.diags.push(
            Diagnostic::new(
                rules::MISSING,
                d.kind_span,
                "an environment needs a name".to_string(),
            )
            .help("write `environment hole { ... }` or `environment board: plane { ... }`"),
        );
        return None;
    };
    let ty = d.type_name.as_ref().unwrap_or(name);
    let Some((_, kind)) = schema::ENV_KINDS.iter().find(|(n, _)| *n == ty.name) else {
        let kinds: Vec<&str> = schema::ENV_KINDS.iter().map(|k| k.0).collect();
        let diag = Diagnostic::new(
            rules::UNRESOLVED,
            ty.span,
            format!("unknown environment kind `{}`", ty.name),
        );
        ctx.diags.push(
            match (
                d.type_name.is_some(),
                suggest(&ty.name, kinds.iter().copied()),
            ) {
                (_, Some(s)) => diag.help(format!("did you mean `{s}`?")).replace_with(s),
                (false, None) => diag.help(format!(
                    "give the kind after a colon: `environment {}: plane {{ ... }}`; kinds: {}",
                    name.name,
                    kinds.join(", ")
                )),
                (true, None) => diag.help(format!("kinds: {}", kinds.join(", "))),
            },
        );
        return None;
    };
    let c = decls::check(
        &d.props,
        &schema::env_schema(*kind),
        &[],
        &format!("environment `{}`", name.name),
        name.span,
        &mut ctx.ev(),
    );
    let (stiffness, span) = decls::uncertain("stiffness", &c, None)?;
    ctx.bounded.push(("stiffness", stiffness, span));
    let k_span = c.params.span("stiffness").unwrap_or(d.span);
    let spec = env_spec(ctx, *kind, &c, name)?;
    // a grip is critically damped against the plant (or the tool body behind a wrist)
    let damping = c.params.scalar("damping").unwrap_or(if spec.is_gripped() {
        2.0 * (stiffness.value * gripping_mass).sqrt()
    } else {
        0.0
    });
    let friction = c.params.scalar("friction").unwrap_or(0.0);
    let static_friction = c.params.scalar("static_friction").unwrap_or(friction);
    if static_friction < friction {
        ctx.diags.push(
            Diagnostic::new(
                rules::OUT_OF_RANGE,
                c.params.span("static_friction").unwrap_or(d.span),
                format!(
                    "the static friction of `{}` is below its kinetic friction",
                    name.name
                ),
            )
            .label(
                c.params.span("friction").unwrap_or(d.span),
                "kinetic friction",
            )
            .help("μ_s ≥ μ_k: it takes more force to start sliding than to keep sliding"),
        );
        return None;
    }
    Some(Environment {
        name: name.name.clone(),
        contact: Contact {
            stiffness: Spanned::new(stiffness, k_span),
            damping,
            friction,
            static_friction,
            max_force: spanned(&c, "max_force"),
            max_torque: spanned(&c, "max_torque"),
        },
        spec,
        span: d.span,
    })
}

fn env_spec(ctx: &mut Ctx, kind: EnvKind, c: &Checked, name: &ast::Ident) -> Option<EnvSpec> {
    let p = &c.params;
    Some(match kind {
        EnvKind::Wall | EnvKind::Plane => {
            let half = HalfSpaceSpec {
                point: p.vec3(if kind == EnvKind::Wall {
                    "position"
                } else {
                    "point"
                })?,
                normal: p.vec3("normal")?,
            };
            if kind == EnvKind::Wall {
                EnvSpec::Wall(half)
            } else {
                EnvSpec::Plane(half)
            }
        }
        EnvKind::Hole => EnvSpec::Hole(HoleSpec {
            position: p.vec3("position")?,
            axis: p.vec3("axis")?,
            diameter: p.scalar("diameter")?,
            chamfer: p.scalar("chamfer").unwrap_or(0.0),
            depth: p.scalar("depth")?,
        }),
        EnvKind::Screw => {
            let thread_mu = p.scalar("thread_mu").unwrap_or(0.0);
            let mean_diameter = p.scalar("mean_diameter");
            if thread_mu > 0.0 && mean_diameter.is_none() {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::MISSING,
                        p.span("thread_mu").unwrap_or(name.span),
                        format!("`{}` has a thread friction coefficient but no thread diameter", name.name),
                    )
                    .help("the friction torque μ_t·F·(d₂/2)/cos α needs the mean diameter: add `mean_diameter 2.675 mm` (M3)"),
                );
                return None;
            }
            EnvSpec::Screw(ScrewSpec {
                position: p.vec3("position")?,
                axis: p.vec3("axis")?,
                pitch: p.scalar("pitch")?,
                length: p.scalar("length")?,
                thread_friction: p.scalar("thread_friction").unwrap_or(0.0),
                thread_mu,
                mean_diameter: mean_diameter.unwrap_or(0.0),
                flank_angle: p.scalar("flank_angle").unwrap_or(30f64.to_radians()),
                seating_torque: p.scalar("seating_torque").unwrap_or(DEFAULT_SEATING_TORQUE),
                cam_out: spanned(c, "cam_out"),
            })
        }
        EnvKind::Crank => {
            let axis = p.vec3("axis")?;
            let zero = zero_direction(ctx, c, name, axis)?;
            EnvSpec::Crank(CrankSpec {
                position: p.vec3("position")?,
                axis,
                radius: p.scalar("radius")?,
                angle: p.scalar("angle").unwrap_or(0.0),
                zero: zero.into(),
                inertia: p.scalar("inertia").unwrap_or(DEFAULT_CRANK_INERTIA),
                joint_friction: p.scalar("joint_friction").unwrap_or(0.0),
            })
        }
        EnvKind::Slider => {
            let travel = p.scalar("travel")?;
            let start = p.scalar("start").unwrap_or(0.0);
            if start > travel {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::OUT_OF_RANGE,
                        p.span("start").unwrap_or(name.span),
                        format!("`{}` starts beyond its travel", name.name),
                    )
                    .label(p.span("travel").unwrap_or(name.span), "the stroke")
                    .help("the start is a travel between 0 (closed) and `travel`"),
                );
                return None;
            }
            EnvSpec::Slider(SliderSpec {
                position: p.vec3("position")?,
                axis: p.vec3("axis")?,
                travel,
                start,
                mass: p.scalar("mass").unwrap_or(1.0),
                joint_friction: p.scalar("joint_friction").unwrap_or(0.0),
                spring: p.scalar("spring").unwrap_or(0.0),
                preload: p.scalar("preload").unwrap_or(0.0),
            })
        }
        EnvKind::Hinge => {
            let axis = p.vec3("axis")?;
            let zero = zero_direction(ctx, c, name, axis)?;
            let radius = p.scalar("radius")?;
            let mass = p.scalar("mass").unwrap_or(0.0);
            let angle = p.scalar("angle").unwrap_or(0.0);
            let stops = p
                .vec2("stops")
                .unwrap_or([f64::NEG_INFINITY, f64::INFINITY]);
            if stops[0] >= stops[1] || angle < stops[0] || angle > stops[1] {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::OUT_OF_RANGE,
                        p.span("stops").or(p.span("angle")).unwrap_or(name.span),
                        format!("the stops of `{}` do not contain its start angle", name.name),
                    )
                    .help("write `stops [min, max]` with min < max and the start `angle` between them"),
                );
                return None;
            }
            EnvSpec::Hinge(HingeSpec {
                position: p.vec3("position")?,
                axis,
                radius,
                angle,
                zero: zero.into(),
                mass,
                inertia: p.scalar("inertia").unwrap_or(if mass > 0.0 {
                    mass * radius * radius / 3.0
                } else {
                    DEFAULT_CRANK_INERTIA
                }),
                joint_friction: p.scalar("joint_friction").unwrap_or(0.0),
                spring: p.scalar("spring").unwrap_or(0.0),
                preload: p.scalar("preload").unwrap_or(0.0),
                stops,
            })
        }
        EnvKind::Surface => {
            let range = p.vec2("range")?;
            let start = p.scalar("start").unwrap_or(range[0]);
            // the arc length runs over [s₀, s₁], and the tool starts on it
            let runs_upwards = range[0] < range[1] && range[0] <= start && start <= range[1];
            if !runs_upwards {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::OUT_OF_RANGE,
                        p.span("range").unwrap_or(name.span),
                        format!(
                            "the range of `{}` must run from a smaller to a larger arc length and contain its start",
                            name.name
                        ),
                    )
                    .primary(format!(
                        "[{}, {}] m, start {} m",
                        crate::model::text::fmt_num(range[0]),
                        crate::model::text::fmt_num(range[1]),
                        crate::model::text::fmt_num(start)
                    ))
                    .help("write `range [s0, s1]` with s0 < s1 and `start` between them"),
                );
                return None;
            }
            let spec = SurfaceSpec {
                origin: p.vec3("origin")?,
                x_axis: p.vec3("x_axis").unwrap_or([1.0, 0.0, 0.0]),
                y_axis: p.vec3("y_axis").unwrap_or([0.0, 0.0, 1.0]),
                curve: Curve {
                    x: c.curves.get("curve_x")?.clone(),
                    y: c.curves.get("curve_y")?.clone(),
                },
                range,
                start,
            };
            if spec.at(spec.start).is_none() {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::FRAME,
                        name.span,
                        format!("the curve of `{}` has no tangent at its start", name.name),
                    )
                    .help(
                        "the curve's derivative (x'(s), y'(s)) must be non-zero where the task starts",
                    ),
                );
                return None;
            }
            // the simulator walks the whole range: the curve and its
            // derivative must be numbers everywhere on it (`exp(s / 1 um)`
            // is not past the first millimetre)
            if let Some((key, at)) = surface_not_finite(&spec) {
                ctx.diags.push(
                    Diagnostic::new(
                        rules::OUT_OF_RANGE,
                        c.params.span(key).unwrap_or(name.span),
                        format!(
                            "the curve of `{}` is not a finite number at s = {} mm",
                            name.name,
                            crate::model::text::fmt_num(at * 1e3)
                        ),
                    )
                    .primary(format!("`{key}` or its derivative overflows there"))
                    .help("keep the curve finite over its whole `range`, or shorten the range"),
                );
                return None;
            }
            EnvSpec::Surface(spec)
        }
    })
}

/// Points of a surface's range sampled for finite values: both ends and
/// 1,023 between.
const SURFACE_SAMPLES: usize = 1024;

/// The first coordinate (`curve_x` or `curve_y`) and arc length where the
/// curve or its derivative is not a finite number, sampled over its range.
fn surface_not_finite(spec: &SurfaceSpec) -> Option<(&'static str, f64)> {
    let [s0, s1] = spec.range;
    (0..=SURFACE_SAMPLES).find_map(|k| {
        let s = s0 + (s1 - s0) * k as f64 / SURFACE_SAMPLES as f64;
        let bad = |(v, dv): (f64, f64)| !(v.is_finite() && dv.is_finite());
        if bad(spec.curve.x.eval(s)) {
            Some(("curve_x", s))
        } else if bad(spec.curve.y.eval(s)) {
            Some(("curve_y", s))
        } else {
            None
        }
    })
}

/// A revolute joint's `zero` direction: as declared, made perpendicular to
/// the axis, or by default the first world axis not parallel to it.
fn zero_direction(
    ctx: &mut Ctx,
    c: &Checked,
    name: &ast::Ident,
    axis: [f64; 3],
) -> Option<Vector3<f64>> {
    let a = Vector3::from(axis);
    let Some(z) = c.params.vec3("zero") else {
        return Some(perpendicular(&a));
    };
    if a.dot(&Vector3::from(z)).abs() > 0.999 {
        ctx.diags.push(
            Diagnostic::new(
                rules::FRAME,
                c.params.span("zero").unwrap_or(name.span),
                format!("the `zero` direction of `{}` is along its axis", name.name),
            )
            .help("give a direction perpendicular to the axis"),
        );
        return None;
    }
    let z = Vector3::from(z);
    Some((z - a * z.dot(&a)).normalize())
}
