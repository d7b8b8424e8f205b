//! JSON values with explicit non-finite numbers (DESIGN.md §3.6: "non-finite numbers are stored
//! and returned explicitly, never silently turned into null").
//!
//! JSON has no NaN or infinities and `serde_json` turns them into `null`, which a client cannot
//! tell from a missing value. Here they become the strings `"NaN"`, `"Infinity"` and
//! `"-Infinity"` (the spellings JavaScript's `Number()` and Python's `float()` parse back).
//! [`to_value`] is `serde_json::to_value` with that one difference; [`num`] does it for a
//! single float. Every job result and stored record goes through these.

use serde::ser::{self, Serialize};
use serde_json::{Map, Number, Value};

/// A float as JSON: a number when finite, else `"NaN"`, `"Infinity"` or `"-Infinity"`.
pub fn num(x: f64) -> Value {
    match Number::from_f64(x) {
        Some(n) => Value::Number(n),
        None if x.is_nan() => Value::String("NaN".into()),
        None if x > 0.0 => Value::String("Infinity".into()),
        None => Value::String("-Infinity".into()),
    }
}

/// `serde_json::to_value` with non-finite floats encoded as by [`num`]. Only fails where
/// serde_json would (e.g. a map with non-string keys), and then returns `Value::Null`-free error
/// text as a string value rather than panicking.
pub fn to_value<T: Serialize + ?Sized>(v: &T) -> Value {
    v.serialize(Explicit)
        .unwrap_or_else(|e| Value::String(format!("unserializable: {e}")))
}

/// The serializer behind [`to_value`].
struct Explicit;

type Error = serde_json::Error;

fn key_of(v: Value) -> Result<String, Error> {
    match v {
        Value::String(s) => Ok(s),
        Value::Number(n) => Ok(n.to_string()),
        Value::Bool(b) => Ok(b.to_string()),
        other => Err(ser::Error::custom(format!(
            "map key must be a string, got {other}"
        ))),
    }
}

/// The integer methods: every integer is exactly representable as a JSON number.
macro_rules! integers {
    ($($name:ident: $t:ty),* $(,)?) => {
        $(fn $name(self, v: $t) -> Result<Value, Error> {
            Ok(v.into())
        })*
    };
}

impl ser::Serializer for Explicit {
    type Ok = Value;
    type Error = Error;
    type SerializeSeq = Seq;
    type SerializeTuple = Seq;
    type SerializeTupleStruct = Seq;
    type SerializeTupleVariant = Variant<Seq>;
    type SerializeMap = Obj;
    type SerializeStruct = Obj;
    type SerializeStructVariant = Variant<Obj>;

    fn serialize_bool(self, v: bool) -> Result<Value, Error> {
        Ok(Value::Bool(v))
    }
    integers!(
        serialize_i8: i8,
        serialize_i16: i16,
        serialize_i32: i32,
        serialize_i64: i64,
        serialize_u8: u8,
        serialize_u16: u16,
        serialize_u32: u32,
        serialize_u64: u64,
    );
    fn serialize_f32(self, v: f32) -> Result<Value, Error> {
        Ok(num(v as f64))
    }
    fn serialize_f64(self, v: f64) -> Result<Value, Error> {
        Ok(num(v))
    }
    fn serialize_char(self, v: char) -> Result<Value, Error> {
        Ok(Value::String(v.to_string()))
    }
    fn serialize_str(self, v: &str) -> Result<Value, Error> {
        Ok(Value::String(v.into()))
    }
    fn serialize_bytes(self, v: &[u8]) -> Result<Value, Error> {
        Ok(Value::Array(v.iter().map(|b| (*b).into()).collect()))
    }
    fn serialize_none(self) -> Result<Value, Error> {
        Ok(Value::Null)
    }
    fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> Result<Value, Error> {
        v.serialize(self)
    }
    fn serialize_unit(self) -> Result<Value, Error> {
        Ok(Value::Null)
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<Value, Error> {
        Ok(Value::Null)
    }
    fn serialize_unit_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
    ) -> Result<Value, Error> {
        Ok(Value::String(variant.into()))
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        v: &T,
    ) -> Result<Value, Error> {
        v.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        v: &T,
    ) -> Result<Value, Error> {
        let mut m = Map::new();
        m.insert(variant.into(), v.serialize(Explicit)?);
        Ok(Value::Object(m))
    }
    fn serialize_seq(self, len: Option<usize>) -> Result<Seq, Error> {
        Ok(Seq(Vec::with_capacity(len.unwrap_or(0))))
    }
    fn serialize_tuple(self, len: usize) -> Result<Seq, Error> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_struct(self, _: &'static str, len: usize) -> Result<Seq, Error> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        len: usize,
    ) -> Result<Variant<Seq>, Error> {
        Ok(Variant(variant, Seq(Vec::with_capacity(len))))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Obj, Error> {
        Ok(Obj(Map::new(), None))
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Obj, Error> {
        Ok(Obj(Map::new(), None))
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: usize,
    ) -> Result<Variant<Obj>, Error> {
        Ok(Variant(variant, Obj(Map::new(), None)))
    }
}

/// A sequence under construction.
struct Seq(Vec<Value>);

/// An object under construction (the pending key of a map entry).
struct Obj(Map<String, Value>, Option<String>);

/// An externally tagged enum variant under construction.
struct Variant<S>(&'static str, S);

impl ser::SerializeSeq for Seq {
    type Ok = Value;
    type Error = Error;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Error> {
        self.0.push(v.serialize(Explicit)?);
        Ok(())
    }
    fn end(self) -> Result<Value, Error> {
        Ok(Value::Array(self.0))
    }
}

impl ser::SerializeTuple for Seq {
    type Ok = Value;
    type Error = Error;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Error> {
        ser::SerializeSeq::serialize_element(self, v)
    }
    fn end(self) -> Result<Value, Error> {
        ser::SerializeSeq::end(self)
    }
}

impl ser::SerializeTupleStruct for Seq {
    type Ok = Value;
    type Error = Error;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Error> {
        ser::SerializeSeq::serialize_element(self, v)
    }
    fn end(self) -> Result<Value, Error> {
        ser::SerializeSeq::end(self)
    }
}

impl ser::SerializeTupleVariant for Variant<Seq> {
    type Ok = Value;
    type Error = Error;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Error> {
        ser::SerializeSeq::serialize_element(&mut self.1, v)
    }
    fn end(self) -> Result<Value, Error> {
        let mut m = Map::new();
        m.insert(self.0.into(), Value::Array(self.1 .0));
        Ok(Value::Object(m))
    }
}

impl ser::SerializeMap for Obj {
    type Ok = Value;
    type Error = Error;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, k: &T) -> Result<(), Error> {
        self.1 = Some(key_of(k.serialize(Explicit)?)?);
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Error> {
        let k = self
            .1
            .take()
            .ok_or_else(|| <Error as ser::Error>::custom("map value without a key"))?;
        self.0.insert(k, v.serialize(Explicit)?);
        Ok(())
    }
    fn end(self) -> Result<Value, Error> {
        Ok(Value::Object(self.0))
    }
}

impl ser::SerializeStruct for Obj {
    type Ok = Value;
    type Error = Error;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        k: &'static str,
        v: &T,
    ) -> Result<(), Error> {
        self.0.insert(k.into(), v.serialize(Explicit)?);
        Ok(())
    }
    fn end(self) -> Result<Value, Error> {
        Ok(Value::Object(self.0))
    }
}

impl ser::SerializeStructVariant for Variant<Obj> {
    type Ok = Value;
    type Error = Error;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        k: &'static str,
        v: &T,
    ) -> Result<(), Error> {
        ser::SerializeStruct::serialize_field(&mut self.1, k, v)
    }
    fn end(self) -> Result<Value, Error> {
        let mut m = Map::new();
        m.insert(self.0.into(), Value::Object(self.1 .0));
        Ok(Value::Object(m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Serialize;
    use std::collections::BTreeMap;

    #[derive(Serialize)]
    struct Record {
        objective: f64,
        gradient: Vec<f64>,
        limits: BTreeMap<String, (f64, f64)>,
        wall_time_s: Option<f64>,
        state: State,
    }

    #[derive(Serialize)]
    #[serde(tag = "reading", rename_all = "snake_case")]
    enum State {
        Plain { sigma: f64 },
    }

    /// Non-finite floats anywhere in a nested structure come out as the three strings; finite
    /// values and the rest of the shape are exactly what serde_json gives.
    #[test]
    fn non_finite_floats_are_explicit_and_the_rest_unchanged() {
        let r = Record {
            objective: f64::NAN,
            gradient: vec![1.5, f64::INFINITY, f64::NEG_INFINITY],
            limits: [("theta1".to_string(), (-90.0, f64::NAN))].into(),
            wall_time_s: None,
            state: State::Plain { sigma: -0.01 },
        };
        let v = to_value(&r);
        assert_eq!(v["objective"], "NaN");
        assert_eq!(
            v["gradient"],
            serde_json::json!([1.5, "Infinity", "-Infinity"])
        );
        assert_eq!(v["limits"]["theta1"], serde_json::json!([-90.0, "NaN"]));
        assert_eq!(v["wall_time_s"], Value::Null);
        assert_eq!(
            v["state"],
            serde_json::json!({"reading": "plain", "sigma": -0.01})
        );
        // The same structure with finite numbers matches serde_json exactly.
        let finite = Record {
            objective: 2.0,
            gradient: vec![1.0],
            limits: BTreeMap::new(),
            wall_time_s: Some(0.5),
            state: State::Plain { sigma: 0.0 },
        };
        assert_eq!(to_value(&finite), serde_json::to_value(&finite).unwrap());
    }
}
