//! What an editor offers where the user types (the language server's
//! completion and hover): the properties a block takes, with their units
//! and documentation, and the features a part or tool has. Read from the
//! same tables analysis checks against, so the two cannot disagree.

use super::schema::{self, ENV_KINDS, EnvKind, Shape, Spec};

/// A property as an editor offers it.
#[derive(Clone, Debug, PartialEq)]
pub struct PropertyInfo {
    pub key: &'static str,
    /// The unit it is written in (`N/m`; empty for a number or text).
    pub unit: String,
    pub doc: &'static str,
    pub required: bool,
    /// Whether it may carry `estimate` / `within`.
    pub uncertain: bool,
}

fn info(specs: &[Spec]) -> Vec<PropertyInfo> {
    specs
        .iter()
        .map(|s| PropertyInfo {
            key: s.key,
            unit: match s.shape {
                Shape::Scalar(d) | Shape::Vector(d, _) | Shape::List(d) => d.written_unit(),
                Shape::Values(ds) => ds
                    .iter()
                    .map(|d| d.written_unit())
                    .collect::<Vec<_>>()
                    .join(", "),
                Shape::Curve => "m".into(),
                Shape::Text => String::new(),
            },
            doc: s.doc,
            required: s.required,
            uncertain: s.uncertain,
        })
        .collect()
}

fn env_kind(type_name: &str) -> Option<EnvKind> {
    ENV_KINDS
        .iter()
        .find(|(n, _)| *n == type_name)
        .map(|(_, k)| *k)
}

/// The types an environment may be (`plane`, `hole`, …) and a plant's.
pub fn environment_types() -> Vec<&'static str> {
    ENV_KINDS.iter().map(|(n, _)| *n).collect()
}

pub const PLANT_TYPES: &[&str] = &["cartesian", "two_link", "urdf"];

/// The properties of a block: `kind` is its keyword (`plant`, `control`,
/// `sensor`, `environment`, `tool`, `world`, or a phase's `gains` /
/// `limits`), `type_name` its type (`cartesian`, `hole`), `sub` the nested
/// block the cursor is in (`model`, `limits`, `wrist`). Empty when unknown.
pub fn properties(kind: &str, type_name: Option<&str>, sub: Option<&str>) -> Vec<PropertyInfo> {
    let specs: Vec<Spec> = match (kind, type_name.unwrap_or(""), sub) {
        ("plant", "cartesian", None) => schema::CARTESIAN.to_vec(),
        ("plant", "cartesian", Some("model")) => schema::MODEL_CARTESIAN.to_vec(),
        ("plant", "cartesian", Some("limits")) => schema::LIMITS_CARTESIAN.to_vec(),
        ("plant", "two_link", None) => schema::TWO_LINK.to_vec(),
        ("plant", "two_link", Some("model")) => schema::MODEL_TWO_LINK.to_vec(),
        ("plant", "two_link", Some("limits")) => schema::LIMITS_TWO_LINK.to_vec(),
        ("plant", "urdf", None) => schema::URDF.to_vec(),
        ("plant", "urdf", Some("model")) => schema::MODEL_URDF.to_vec(),
        ("plant", "urdf", Some("limits")) => schema::LIMITS_URDF.to_vec(),
        ("control", _, None) => schema::CONTROL.to_vec(),
        ("sensor", _, None) => schema::SENSOR.to_vec(),
        ("tool", _, None) => schema::TOOL.to_vec(),
        ("tool", _, Some("wrist")) => schema::WRIST.to_vec(),
        ("world", _, None) => schema::WORLD.to_vec(),
        ("gains", _, None) => schema::GAINS.to_vec(),
        ("environment", t, None) => env_kind(t).map(schema::env_schema).unwrap_or_default(),
        _ => Vec::new(),
    };
    info(&specs)
}

/// The nested blocks a block takes (`model`, `limits` in a plant).
pub fn sub_blocks(kind: &str) -> &'static [&'static str] {
    match kind {
        "plant" => &["model", "limits"],
        "tool" => &["wrist"],
        _ => &[],
    }
}

/// The features of a part of this type, or of a tool (`type_name` None):
/// what `NAME.FEATURE` may name in a frame.
pub fn features(type_name: Option<&str>) -> &'static [&'static str] {
    let Some(t) = type_name else {
        return &["tip", "axis", "x_axis", "y_axis"];
    };
    match env_kind(t) {
        Some(EnvKind::Wall) => &["position", "normal"],
        Some(EnvKind::Plane) => &["point", "normal"],
        Some(EnvKind::Hole | EnvKind::Screw) => &["position", "axis"],
        Some(EnvKind::Crank | EnvKind::Hinge) => {
            &["position", "axis", "handle", "radial", "tangent"]
        }
        Some(EnvKind::Slider) => &["position", "axis", "handle"],
        Some(EnvKind::Surface) => &["origin", "point", "tangent", "normal", "plane_normal"],
        None => &[],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::SourceFile;

    /// Every property the editor offers for a part analyses: a file that
    /// sets it (to a value of its unit) gets no "unknown property" error.
    #[test]
    fn what_the_editor_offers_is_what_analysis_accepts() {
        for t in environment_types() {
            for p in properties("environment", Some(t), None) {
                let text = format!(
                    "task t {{\n  environment e: {t} {{ {} 1 {} }}\n}}\n",
                    p.key, p.unit
                );
                let a = crate::analysis::check(&SourceFile::new("t.task", text.clone()));
                assert!(
                    // TF0704: a property the block does not have
                    !a.diagnostics.iter().any(|d| d.code.0 == "TF0704"),
                    "{text}: {:?}",
                    a.diagnostics.iter().map(|d| &d.message).collect::<Vec<_>>()
                );
            }
        }
        assert!(
            properties("environment", Some("hole"), None)
                .iter()
                .any(|p| p.key == "stiffness" && p.unit == "N/m")
        );
        assert!(
            properties("gains", None, None)
                .iter()
                .any(|p| p.key == "force_bandwidth" && p.unit == "Hz")
        );
    }
}
