//! The manifest as YAML says it (through [`crate::yaml`]): every value with
//! its position, maps in the order written.

use crate::yaml::Located;
use serde::Deserialize;
use serde::de::{Deserializer, MapAccess, Visitor};

/// A scalar as written: a YAML number, or text such as `-1.5 mm`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub(crate) enum Scalar {
    Int(i64),
    Num(f64),
    Text(String),
}

impl Scalar {
    pub(crate) fn text(&self) -> String {
        match self {
            Scalar::Int(i) => i.to_string(),
            Scalar::Num(x) => x.to_string(),
            Scalar::Text(t) => t.trim().to_string(),
        }
    }
}

/// A YAML mapping read in the order written (serde maps would sort it).
#[derive(Clone, Debug, Default, PartialEq)]
pub(super) struct Ordered<V>(pub Vec<(Located<String>, V)>);

impl<'de, V: Deserialize<'de>> Deserialize<'de> for Ordered<V> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V2<V>(std::marker::PhantomData<V>);
        impl<'de, V: Deserialize<'de>> Visitor<'de> for V2<V> {
            type Value = Ordered<V>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a mapping of parameter paths")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut m: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::new();
                while let Some((k, v)) = m.next_entry::<Located<String>, V>()? {
                    out.push((k, v));
                }
                Ok(Ordered(out))
            }
        }
        d.deserialize_map(V2(std::marker::PhantomData))
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawManifest {
    #[serde(default)]
    pub(super) seed: Option<Located<u64>>,
    pub(super) cases: Located<Vec<RawEntry>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawEntry {
    pub(super) task: Located<String>,
    #[serde(default)]
    pub(super) name: Option<Located<String>>,
    #[serde(default)]
    pub(super) label: Option<String>,
    #[serde(default)]
    pub(super) seed: Option<u64>,
    /// Pin every case's run seed (the sensor noise, the disturbance)
    /// instead of deriving it from the master seed and the id: a
    /// counterexample `falsify` found, on the noise it ran with.
    #[serde(default)]
    pub(super) run_seed: Option<u64>,
    #[serde(default)]
    pub(super) set: Option<Ordered<Located<Scalar>>>,
    #[serde(default)]
    pub(super) sweep: Option<Located<RawSweep>>,
    #[serde(default)]
    pub(super) expect: Option<Located<RawExpect>>,
    /// `as: urscript`: run the entry's cases under an export target's law.
    #[serde(default, rename = "as")]
    pub(super) law: Option<Located<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub(super) enum RawSweep {
    Grid(Ordered<Vec<Located<Scalar>>>),
    Random(RawRandom),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawRandom {
    pub(super) samples: Located<usize>,
    pub(super) params: Ordered<Located<RawDist>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub(super) enum RawDist {
    Uniform(Vec<Located<Scalar>>),
    Normal(Vec<Located<Scalar>>),
    LogUniform(Vec<Located<Scalar>>),
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub(super) enum RawExpect {
    Word(String),
    Fail { fail: String },
}
