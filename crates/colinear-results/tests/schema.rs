//! The published JSON Schemas are the ones the types generate
//! (`UPDATE_SNAPSHOTS=1` rewrites them after a change of the model).
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;

fn docs() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs")
}

fn published(name: &str, schema: serde_json::Value) {
    let path = docs().join(name);
    let mut text = serde_json::to_string_pretty(&schema).unwrap();
    text.push('\n');
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() || !path.exists() {
        std::fs::write(&path, &text).unwrap();
    }
    let want = std::fs::read_to_string(&path).unwrap();
    assert!(
        text == want,
        "{} is not the schema of the types (UPDATE_SNAPSHOTS=1 cargo test -p colinear-results)",
        path.display()
    );
}

#[test]
fn the_published_results_schema_is_generated_from_the_types() {
    published("results.schema.json", colinear_results::json_schema());
}

#[test]
fn the_published_check_schema_is_generated_from_the_types() {
    published("check.schema.json", colinear_results::check_json_schema());
}

#[test]
fn the_schema_names_its_version_and_every_termination() {
    let s = colinear_results::json_schema().to_string();
    for t in [
        "parameter_tolerance",
        "function_tolerance",
        "gradient_tolerance",
        "no_unknowns",
        "max_iterations",
        "no_descent",
        "time_limit",
        "interrupted",
    ] {
        assert!(s.contains(t), "{t}");
    }
}

#[test]
fn a_results_file_of_another_schema_is_refused_by_name() {
    let e = colinear_results::Results::from_json(r#"{"schema": "colinear.results/1", "converged": true}"#).unwrap_err();
    assert!(
        e.to_string().contains("colinear.results/1") && e.to_string().contains("colinear.results/2"),
        "{e}"
    );
    let e = colinear_results::Results::from_json(r#"{"converged": true}"#).unwrap_err();
    assert!(matches!(e, colinear_results::ReadError::Schema { found: None }), "{e}");
}

#[test]
fn numbers_that_are_not_finite_are_null_and_read_back_as_nan() {
    use colinear_results::Real;
    assert_eq!(serde_json::to_string(&Real(f64::NAN)).unwrap(), "null");
    assert_eq!(serde_json::to_string(&Real(f64::INFINITY)).unwrap(), "null");
    assert_eq!(serde_json::to_string(&Real(1.5)).unwrap(), "1.5");
    let back: Real = serde_json::from_str("null").unwrap();
    assert!(back.get().is_nan());
    assert_eq!(serde_json::from_str::<Real>("2").unwrap(), Real(2.0));
}
