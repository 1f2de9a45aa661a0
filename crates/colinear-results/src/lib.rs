//! # colinear-results
//!
//! The results of an adjustment as types: one model that `colinear adjust`
//! writes (colinear-formats), the HTML report reads (colinear-report) and
//! the Python binding hands over, published as the JSON Schema
//! `docs/results.schema.json` (generated from these types by
//! [`json_schema`]; docs/results.md explains every field).
//!
//! ```
//! let text = include_str!("../../colinear-report/tests/fixtures/pair.results.json");
//! let r: colinear_results::Results = serde_json::from_str(text).unwrap();
//! assert_eq!(r.schema, colinear_results::SCHEMA);
//! assert!(r.converged && r.photos.contains_key("101"));
//! ```

mod check;
mod real;
mod results;

pub use check::{Check, Finding, Severity, Verdict};
pub use real::{matrix, Matrix, Pair, Real};
pub use results::*;

/// The schema's name and version, the `schema` field of every file;
/// bumped on any incompatible change.
pub const SCHEMA: &str = "colinear.results/2";

/// The JSON Schema of [`Results`] (draft 2020-12), as published in
/// `docs/results.schema.json`.
pub fn json_schema() -> serde_json::Value {
    schemars::schema_for!(Results).to_value()
}

/// The JSON Schema of [`Check`], the output of `colinear check --json`.
pub fn check_json_schema() -> serde_json::Value {
    schemars::schema_for!(Check).to_value()
}

/// Why a results file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// Not JSON, or not the fields of this schema.
    #[error("{0}")]
    Json(#[from] serde_json::Error),
    /// Another version of the schema (or none).
    #[error("schema {} is not {SCHEMA}: written by another version of colinear (run colinear adjust again on its project)", found.as_deref().unwrap_or("(none)"))]
    Schema {
        /// The file's `schema` field, if any.
        found: Option<String>,
    },
}

impl Results {
    /// Reads a results file's text, refusing other schema versions first (so
    /// that an old file gets that message, not a missing field's).
    pub fn from_json(text: &str) -> Result<Results, ReadError> {
        #[derive(serde::Deserialize)]
        struct Version {
            schema: Option<String>,
        }
        let v: Version = serde_json::from_str(text)?;
        if v.schema.as_deref() != Some(SCHEMA) {
            return Err(ReadError::Schema { found: v.schema });
        }
        Ok(serde_json::from_str(text)?)
    }
}
