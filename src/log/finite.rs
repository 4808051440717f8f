//! A serde pass that finds non-finite floats before they are written.
//!
//! serde_json writes NaN and infinity as `null`, which would silently turn a number into a missing value.
//! Every record is walked by [`check`] before it is encoded; the first non-finite float is reported with its
//! JSON path (`entities/0/pose/position/x`).

use serde::ser::{self, Serialize};
use std::fmt;

/// Returns the JSON path of the first non-finite float in `value`, if any.
pub fn check<T: Serialize + ?Sized>(value: &T) -> Result<(), String> {
    let mut walker = Walker { path: Vec::new() };
    match value.serialize(&mut walker) {
        Ok(()) => Ok(()),
        Err(Found(path)) => Err(path),
    }
}

/// One step of a JSON path. Field names and indices are kept as they are and only rendered when a
/// non-finite number is found: the walk runs on every record written, so it allocates nothing for fields.
enum Step {
    Field(&'static str),
    Index(usize),
    Key(String),
}

impl fmt::Display for Step {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Step::Field(name) => f.write_str(name),
            Step::Index(i) => write!(f, "{i}"),
            Step::Key(key) => f.write_str(key),
        }
    }
}

struct Walker {
    path: Vec<Step>,
}

#[derive(Debug)]
struct Found(String);

impl fmt::Display for Found {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "non-finite number at /{}", self.0)
    }
}
impl std::error::Error for Found {}
impl ser::Error for Found {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        Found(format!("(serialisation error: {msg})"))
    }
}

impl Walker {
    fn float(&self, v: f64) -> Result<(), Found> {
        if v.is_finite() {
            Ok(())
        } else {
            let steps: Vec<String> = self.path.iter().map(Step::to_string).collect();
            Err(Found(steps.join("/")))
        }
    }
    fn nested<T: Serialize + ?Sized>(&mut self, key: Step, value: &T) -> Result<(), Found> {
        self.path.push(key);
        value.serialize(&mut *self)?;
        self.path.pop();
        Ok(())
    }
}

macro_rules! ok_scalars {
    ($($name:ident: $ty:ty),*) => {
        $(fn $name(self, _v: $ty) -> Result<(), Found> { Ok(()) })*
    };
}

/// Walks sequences, tuples, maps and structs, naming each element by its index or key.
struct Compound<'a> {
    walker: &'a mut Walker,
    index: usize,
    key: Option<String>,
}

impl<'a> ser::Serializer for &'a mut Walker {
    type Ok = ();
    type Error = Found;
    type SerializeSeq = Compound<'a>;
    type SerializeTuple = Compound<'a>;
    type SerializeTupleStruct = Compound<'a>;
    type SerializeTupleVariant = Compound<'a>;
    type SerializeMap = Compound<'a>;
    type SerializeStruct = Compound<'a>;
    type SerializeStructVariant = Compound<'a>;

    ok_scalars!(serialize_bool: bool, serialize_i8: i8, serialize_i16: i16, serialize_i32: i32,
        serialize_i64: i64, serialize_u8: u8, serialize_u16: u16, serialize_u32: u32, serialize_u64: u64,
        serialize_char: char, serialize_str: &str, serialize_bytes: &[u8]);

    fn serialize_f32(self, v: f32) -> Result<(), Found> {
        self.float(f64::from(v))
    }
    fn serialize_f64(self, v: f64) -> Result<(), Found> {
        self.float(v)
    }
    fn serialize_none(self) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<(), Found> {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_unit_struct(self, _name: &'static str) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, _: &'static str) -> Result<(), Found> {
        Ok(())
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _: &'static str, value: &T) -> Result<(), Found> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        value: &T,
    ) -> Result<(), Found> {
        self.nested(Step::Field(variant), value)
    }
    fn serialize_seq(self, _len: Option<usize>) -> Result<Compound<'a>, Found> {
        Ok(Compound {
            walker: self,
            index: 0,
            key: None,
        })
    }
    fn serialize_tuple(self, len: usize) -> Result<Compound<'a>, Found> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_struct(self, _: &'static str, len: usize) -> Result<Compound<'a>, Found> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        len: usize,
    ) -> Result<Compound<'a>, Found> {
        self.serialize_seq(Some(len))
    }
    fn serialize_map(self, len: Option<usize>) -> Result<Compound<'a>, Found> {
        self.serialize_seq(len)
    }
    fn serialize_struct(self, _: &'static str, len: usize) -> Result<Compound<'a>, Found> {
        self.serialize_seq(Some(len))
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        len: usize,
    ) -> Result<Compound<'a>, Found> {
        self.serialize_seq(Some(len))
    }
}

impl Compound<'_> {
    fn element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
        let key = Step::Index(self.index);
        self.index += 1;
        self.walker.nested(key, value)
    }
}

macro_rules! element_impls {
    ($($tr:ident :: $method:ident),*) => {
        $(impl ser::$tr for Compound<'_> {
            type Ok = ();
            type Error = Found;
            fn $method<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
                self.element(value)
            }
            fn end(self) -> Result<(), Found> {
                Ok(())
            }
        })*
    };
}
element_impls!(
    SerializeSeq::serialize_element,
    SerializeTuple::serialize_element,
    SerializeTupleStruct::serialize_field,
    SerializeTupleVariant::serialize_field
);

impl ser::SerializeMap for Compound<'_> {
    type Ok = ();
    type Error = Found;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Result<(), Found> {
        // Keys of maps in records are strings or integers; render them for the path.
        self.key = Some(serde_json::to_string(key).map_or_else(|_| "?".into(), |k| k.trim_matches('"').to_string()));
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Found> {
        let key = self.key.take().unwrap_or_default();
        self.walker.nested(Step::Key(key), value)
    }
    fn end(self) -> Result<(), Found> {
        Ok(())
    }
}

macro_rules! field_impls {
    ($($tr:ident),*) => {
        $(impl ser::$tr for Compound<'_> {
            type Ok = ();
            type Error = Found;
            fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, value: &T) -> Result<(), Found> {
                self.walker.nested(Step::Field(key), value)
            }
            fn end(self) -> Result<(), Found> {
                Ok(())
            }
        })*
    };
}
field_impls!(SerializeStruct, SerializeStructVariant);

#[cfg(test)]
mod tests {
    use super::check;
    use serde::Serialize;
    use std::collections::BTreeMap;

    #[derive(Serialize)]
    struct Point {
        x: f64,
        y: f32,
    }
    #[derive(Serialize)]
    struct Track {
        id: u32,
        path: Vec<Point>,
        extra: BTreeMap<String, f64>,
        maybe: Option<f64>,
    }

    #[test]
    fn finite_values_pass() {
        let t = Track {
            id: 1,
            path: vec![Point { x: 1.0, y: 2.0 }],
            extra: BTreeMap::new(),
            maybe: None,
        };
        assert_eq!(check(&t), Ok(()));
    }

    #[test]
    fn nan_is_reported_with_its_path() {
        let t = Track {
            id: 1,
            path: vec![
                Point { x: 1.0, y: 2.0 },
                Point {
                    x: 0.0,
                    y: f32::INFINITY,
                },
            ],
            extra: BTreeMap::new(),
            maybe: None,
        };
        assert_eq!(check(&t), Err("path/1/y".to_string()));
        let mut extra = BTreeMap::new();
        extra.insert("gain".to_string(), f64::NAN);
        let t = Track {
            id: 1,
            path: vec![],
            extra,
            maybe: Some(f64::NEG_INFINITY),
        };
        assert_eq!(check(&t), Err("extra/gain".to_string()));
    }
}
