//! Where a serializable value holds a number that is not finite. JSON has
//! no NaN or infinity (serde_json writes `null`, which the reader then
//! refuses), so every artifact is checked before it is written or run: a
//! derived value that overflowed (a tool inertia from a 1e300 mm diameter)
//! is found at compile time with its path, not as an unreadable file.
//!
//! A serde [`Serializer`](serde::Serializer) that writes nothing: it walks
//! the value and records the path of the first non-finite float.

use serde::Serialize;
use serde::ser;

/// The path of the first non-finite number in `v`
/// (`tools[0].inertia[2]`), or `None` when every number is finite.
pub fn first_non_finite<T: Serialize + ?Sized>(v: &T) -> Option<Path> {
    first_non_finite_except(v, &|_: &[Seg]| false)
}

/// One step of a path: a struct field or variant, or an element's index.
/// Nothing is formatted until a number is found (the walk visits every
/// number of an artifact on every compile).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Seg {
    Key(&'static str),
    Index(usize),
}

/// Where a number is in a value: `tools[0].inertia[2]` when shown.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Path(pub Vec<Seg>);

impl std::fmt::Display for Path {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (k, seg) in self.0.iter().enumerate() {
            match seg {
                Seg::Key(key) if k == 0 => f.write_str(key)?,
                Seg::Key(key) => write!(f, ".{key}")?,
                Seg::Index(i) => write!(f, "[{i}]")?,
            }
        }
        Ok(())
    }
}

/// [`first_non_finite`], not looking below the paths `skip` accepts (given
/// the path's segments: `[Key("phases"), Index(1), Key("bias")]`).
pub fn first_non_finite_except<T: Serialize + ?Sized>(
    v: &T,
    skip: &dyn Fn(&[Seg]) -> bool,
) -> Option<Path> {
    first_number_where(v, skip, &|x| !x.is_finite()).map(|(p, _)| p)
}

/// The path and value of the first number of `v` that `bad` accepts, not
/// looking below the paths `skip` accepts (an export's check that no number
/// is out of every controller's range).
pub fn first_number_where<T: Serialize + ?Sized>(
    v: &T,
    skip: &dyn Fn(&[Seg]) -> bool,
    bad: &dyn Fn(f64) -> bool,
) -> Option<(Path, f64)> {
    let mut w = Walk {
        path: Vec::new(),
        found: None,
        skip,
        bad,
    };
    let _ = v.serialize(&mut w);
    w.found
}

struct Walk<'s> {
    path: Vec<Seg>,
    found: Option<(Path, f64)>,
    skip: &'s dyn Fn(&[Seg]) -> bool,
    bad: &'s dyn Fn(f64) -> bool,
}

impl Walk<'_> {
    fn float(&mut self, x: f64) -> Result<(), Stop> {
        if !(self.bad)(x) {
            return Ok(());
        }
        self.found = Some((Path(self.path.clone()), x));
        Err(Stop)
    }

    fn within<T: Serialize + ?Sized>(&mut self, seg: Seg, v: &T) -> Result<(), Stop> {
        self.path.push(seg);
        let r = if (self.skip)(&self.path) {
            Ok(())
        } else {
            v.serialize(&mut *self)
        };
        self.path.pop();
        r
    }
}

/// The walk stops at the first non-finite number (or a value serde cannot
/// describe, which the JSON writer would refuse too).
#[derive(Debug)]
struct Stop;

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("stop")
    }
}

impl std::error::Error for Stop {}

impl ser::Error for Stop {
    fn custom<M: std::fmt::Display>(_: M) -> Stop {
        Stop
    }
}

/// A sequence, tuple or map being walked: its elements are indexed.
struct Items<'a, 's> {
    w: &'a mut Walk<'s>,
    i: usize,
}

impl Items<'_, '_> {
    fn item<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Stop> {
        let seg = Seg::Index(self.i);
        self.i += 1;
        self.w.within(seg, v)
    }
}

macro_rules! ok {
    ($($name:ident($t:ty)),*) => {
        $(fn $name(self, _: $t) -> Result<(), Stop> { Ok(()) })*
    };
}

impl<'a, 's> ser::Serializer for &'a mut Walk<'s> {
    type Ok = ();
    type Error = Stop;
    type SerializeSeq = Items<'a, 's>;
    type SerializeTuple = Items<'a, 's>;
    type SerializeTupleStruct = Items<'a, 's>;
    type SerializeTupleVariant = Items<'a, 's>;
    type SerializeMap = Items<'a, 's>;
    type SerializeStruct = Fields<'a, 's>;
    type SerializeStructVariant = Fields<'a, 's>;

    ok!(
        serialize_bool(bool),
        serialize_i8(i8),
        serialize_i16(i16),
        serialize_i32(i32),
        serialize_i64(i64),
        serialize_u8(u8),
        serialize_u16(u16),
        serialize_u32(u32),
        serialize_u64(u64),
        serialize_char(char),
        serialize_str(&str),
        serialize_bytes(&[u8])
    );

    fn serialize_f32(self, x: f32) -> Result<(), Stop> {
        self.float(f64::from(x))
    }
    fn serialize_f64(self, x: f64) -> Result<(), Stop> {
        self.float(x)
    }
    fn serialize_none(self) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> Result<(), Stop> {
        v.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        v: &T,
    ) -> Result<(), Stop> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        v: &T,
    ) -> Result<(), Stop> {
        self.within(Seg::Key(variant), v)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Items<'a, 's>, Stop> {
        Ok(Items { w: self, i: 0 })
    }
    fn serialize_tuple(self, _: usize) -> Result<Items<'a, 's>, Stop> {
        Ok(Items { w: self, i: 0 })
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Items<'a, 's>, Stop> {
        Ok(Items { w: self, i: 0 })
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Items<'a, 's>, Stop> {
        Ok(Items { w: self, i: 0 })
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Items<'a, 's>, Stop> {
        Ok(Items { w: self, i: 0 })
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Fields<'a, 's>, Stop> {
        Ok(Fields { w: self })
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Fields<'a, 's>, Stop> {
        Ok(Fields { w: self })
    }
}

macro_rules! items {
    ($($tr:ident :: $f:ident),*) => {
        $(impl ser::$tr for Items<'_, '_> {
            type Ok = ();
            type Error = Stop;
            fn $f<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Stop> {
                self.item(v)
            }
            fn end(self) -> Result<(), Stop> {
                Ok(())
            }
        })*
    };
}

items!(
    SerializeSeq::serialize_element,
    SerializeTuple::serialize_element,
    SerializeTupleStruct::serialize_field,
    SerializeTupleVariant::serialize_field
);

impl ser::SerializeMap for Items<'_, '_> {
    type Ok = ();
    type Error = Stop;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, _: &T) -> Result<(), Stop> {
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Stop> {
        self.item(v)
    }
    fn end(self) -> Result<(), Stop> {
        Ok(())
    }
}

/// A struct being walked: its fields are named.
struct Fields<'a, 's> {
    w: &'a mut Walk<'s>,
}

macro_rules! fields {
    ($($tr:ident),*) => {
        $(impl ser::$tr for Fields<'_, '_> {
            type Ok = ();
            type Error = Stop;
            fn serialize_field<T: Serialize + ?Sized>(
                &mut self,
                key: &'static str,
                v: &T,
            ) -> Result<(), Stop> {
                self.w.within(Seg::Key(key), v)
            }
            fn end(self) -> Result<(), Stop> {
                Ok(())
            }
        })*
    };
}

fields!(SerializeStruct, SerializeStructVariant);

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct Tool {
        name: String,
        inertia: [f64; 3],
        wrist: Option<Wrist>,
    }

    #[derive(Serialize)]
    struct Wrist {
        stiffness: Vec<f64>,
    }

    #[derive(Serialize)]
    enum Setpoint {
        Ramp { from: f64, to: f64 },
    }

    #[test]
    fn finds_the_first_non_finite_number_by_its_path() {
        let ok = Tool {
            name: "peg".into(),
            inertia: [1.0, 2.0, 3.0],
            wrist: Some(Wrist {
                stiffness: vec![1e300, -0.0],
            }),
        };
        assert_eq!(first_non_finite(&ok), None);
        let tools = vec![
            ok,
            Tool {
                name: "bad".into(),
                inertia: [1.0, f64::INFINITY, f64::NAN],
                wrist: None,
            },
        ];
        assert_eq!(
            first_non_finite(&tools).map(|p| p.to_string()).as_deref(),
            Some("[1].inertia[1]")
        );
        let w = Tool {
            name: "w".into(),
            inertia: [0.0; 3],
            wrist: Some(Wrist {
                stiffness: vec![1.0, f64::NEG_INFINITY],
            }),
        };
        assert_eq!(
            first_non_finite(&w).map(|p| p.to_string()).as_deref(),
            Some("wrist.stiffness[1]")
        );
        let r = Setpoint::Ramp {
            from: 0.0,
            to: f64::NAN,
        };
        assert_eq!(
            first_non_finite(&r).map(|p| p.to_string()).as_deref(),
            Some("to")
        );
        let m: std::collections::BTreeMap<&str, f64> = [("a", 1.0), ("b", f64::NAN)].into();
        assert_eq!(
            first_non_finite(&m).map(|p| p.to_string()).as_deref(),
            Some("[1]")
        );
        // a skipped subtree is not looked into
        let skip_wrist = |p: &[Seg]| p.last() == Some(&Seg::Key("wrist"));
        assert_eq!(first_non_finite_except(&w, &skip_wrist), None);
    }
}
