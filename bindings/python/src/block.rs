//! Mirror of the adjustment: projects in their JSON form in, results JSON
//! out (parsed into numpy arrays by `colinear/block.py`). Every call
//! releases the GIL while it computes.

use crate::errors::raise;
use colinear_formats::project::parse_project;
use colinear_formats::project_json::project_json;
use colinear_formats::results::{check_json, results_json, Layout};
use colinear_formats::{read_project, FormatError};
use colinear_lsq::{LinearSolver, Options};
use colinear_photogrammetry::adjust::{adjust, check_with_rank, AdjustError, AdjustmentSettings, Severity};
use pyo3::prelude::*;
use std::path::Path;

fn input(py: Python<'_>, e: FormatError) -> PyErr {
    raise(py, "InputError", e.to_string(), &[])
}

fn parse(py: Python<'_>, text: &str) -> PyResult<colinear_formats::Project> {
    parse_project(text, Path::new("<block>.json")).map_err(|e| input(py, e))
}

fn settings(
    p: &colinear_formats::Project,
    max_iterations: usize,
    solver: &str,
    full_covariance: bool,
) -> Result<AdjustmentSettings, String> {
    let linear_solver = match solver {
        "auto" => LinearSolver::Auto,
        "dense-schur" => LinearSolver::DenseSchur,
        "sparse-schur" => LinearSolver::SparseSchur,
        "dense-normal" => LinearSolver::DenseNormal,
        other => {
            return Err(format!(
                "solver {other:?} is not auto, dense-schur, sparse-schur or dense-normal"
            ))
        }
    };
    Ok(AdjustmentSettings {
        rotation: p.settings.rotation,
        photo_sigma: p.settings.photo_sigma,
        options: Options {
            max_iterations,
            linear_solver,
            ..Options::default()
        },
        full_covariance,
        ..AdjustmentSettings::default()
    })
}

fn adjust_error(py: Python<'_>, e: AdjustError) -> PyErr {
    match &e {
        AdjustError::NotSolvable(report) => {
            let findings: Vec<String> = report
                .findings
                .iter()
                .filter(|f| f.severity() == Severity::Error)
                .map(|f| f.to_string())
                .collect();
            let attrs: Vec<(&str, Py<PyAny>)> = match findings.clone().into_pyobject(py) {
                Ok(o) => vec![("findings", o.into_any().unbind())],
                Err(_) => Vec::new(),
            };
            raise(
                py,
                "NotSolvableError",
                format!("not solvable: {}", findings.join("; ")),
                &attrs,
            )
        }
        AdjustError::NoApproximation { .. } => raise(py, "NotSolvableError", e.to_string(), &[]),
        AdjustError::Engine(_) => raise(py, "NotConvergedError", e.to_string(), &[]),
        _ => raise(py, "InputError", e.to_string(), &[]),
    }
}

/// The project file at `path` (with its CSV files) as project JSON.
#[pyfunction]
fn load_project(py: Python<'_>, path: &str) -> PyResult<String> {
    // The error is boxed to cross the GIL boundary cheaply.
    let p = py
        .detach(|| read_project(Path::new(path)).map_err(Box::new))
        .map_err(|e| input(py, *e))?;
    Ok(project_json(&p.block, &p.settings).to_string())
}

/// Validates project JSON (errors name the entry) and returns it canonical.
#[pyfunction]
fn validate_project(py: Python<'_>, project: &str) -> PyResult<String> {
    let p = parse(py, project)?;
    Ok(project_json(&p.block, &p.settings).to_string())
}

/// The verdict before solving, as JSON.
#[pyfunction]
fn check_project(py: Python<'_>, project: &str) -> PyResult<String> {
    let p = parse(py, project)?;
    let st = settings(&p, 50, "auto", false).map_err(|e| raise(py, "InputError", e, &[]))?;
    let r = py
        .detach(|| check_with_rank(&p.block, &st))
        .map_err(|e| adjust_error(py, e))?;
    Ok(check_json(&r).to_string())
}

/// Adjusts project JSON; returns the results JSON (also when the iteration
/// did not converge: then without estimates).
#[pyfunction]
#[pyo3(signature = (project, max_iterations=50, solver="auto", full_covariance=false))]
fn adjust_project(
    py: Python<'_>,
    project: &str,
    max_iterations: usize,
    solver: &str,
    full_covariance: bool,
) -> PyResult<String> {
    let p = parse(py, project)?;
    let st = settings(&p, max_iterations, solver, full_covariance).map_err(|e| raise(py, "InputError", e, &[]))?;
    let a = py.detach(|| adjust(&p.block, &st)).map_err(|e| adjust_error(py, e))?;
    Ok(results_json(&p, &a, Layout::Inline).to_string())
}

/// The HTML report of a results JSON text.
#[pyfunction]
fn report_html(py: Python<'_>, results: &str, title: &str) -> PyResult<String> {
    let v: serde_json::Value =
        serde_json::from_str(results).map_err(|e| raise(py, "InputError", format!("results JSON: {e}"), &[]))?;
    Ok(colinear_report::html_report(&v, title))
}

/// Writes `text` to `path` atomically (temporary file and rename).
#[pyfunction]
fn write_atomic(py: Python<'_>, path: &str, text: &str) -> PyResult<()> {
    colinear_formats::write_atomic(Path::new(path), text.as_bytes()).map_err(|e| input(py, e))
}

/// Runs the `colinear` command line (argv with the program name first).
#[pyfunction]
fn run_cli(py: Python<'_>, argv: Vec<String>) -> u8 {
    py.detach(|| colinear_cli::run(argv))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(load_project, m)?)?;
    m.add_function(wrap_pyfunction!(validate_project, m)?)?;
    m.add_function(wrap_pyfunction!(check_project, m)?)?;
    m.add_function(wrap_pyfunction!(adjust_project, m)?)?;
    m.add_function(wrap_pyfunction!(report_html, m)?)?;
    m.add_function(wrap_pyfunction!(write_atomic, m)?)?;
    m.add_function(wrap_pyfunction!(run_cli, m)?)?;
    Ok(())
}
