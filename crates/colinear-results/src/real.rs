//! A number of the results: JSON has no NaN or infinity, so a value that is
//! not finite is written as `null` and read back as NaN.

use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::borrow::Cow;

/// A real number, written as `null` where it is not finite.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default)]
pub struct Real(pub f64);

impl Real {
    /// The value; NaN where the file holds `null`.
    pub fn get(self) -> f64 {
        self.0
    }

    /// The value where it is finite.
    pub fn finite(self) -> Option<f64> {
        self.0.is_finite().then_some(self.0)
    }
}

impl From<f64> for Real {
    fn from(v: f64) -> Self {
        Real(v)
    }
}

impl Serialize for Real {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.finite() {
            Some(v) => s.serialize_f64(v),
            None => s.serialize_none(),
        }
    }
}

impl<'de> Deserialize<'de> for Real {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(Real(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN)))
    }
}

impl JsonSchema for Real {
    fn schema_name() -> Cow<'static, str> {
        "Real".into()
    }

    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "A real number; null where the value is not finite.",
            "type": ["number", "null"]
        })
    }
}

/// A matrix as a list of rows.
pub type Matrix = Vec<Vec<Real>>;

/// A matrix of `nalgebra`-like storage given as a closure over (row, column).
pub fn matrix(rows: usize, cols: usize, at: impl Fn(usize, usize) -> f64) -> Matrix {
    (0..rows).map(|i| (0..cols).map(|j| Real(at(i, j))).collect()).collect()
}

/// Two values written as a JSON list (as serde writes an array), kept a
/// list, not a tuple, where the results cross into Python.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pair<T>(pub [T; 2]);

impl<T> std::ops::Deref for Pair<T> {
    type Target = [T; 2];
    fn deref(&self) -> &[T; 2] {
        &self.0
    }
}

impl<T: Serialize> Serialize for Pair<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(self.0.iter())
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Pair<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v: Vec<T> = Vec::deserialize(d)?;
        let n = v.len();
        let a: [T; 2] = v
            .try_into()
            .map_err(|_| serde::de::Error::invalid_length(n, &"two values"))?;
        Ok(Pair(a))
    }
}

impl<T: JsonSchema> JsonSchema for Pair<T> {
    fn inline_schema() -> bool {
        <[T; 2]>::inline_schema()
    }

    fn schema_name() -> Cow<'static, str> {
        <[T; 2]>::schema_name()
    }

    fn json_schema(g: &mut SchemaGenerator) -> Schema {
        <[T; 2]>::json_schema(g)
    }
}
