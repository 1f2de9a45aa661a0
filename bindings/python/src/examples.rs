//! Mirror of the bundled examples (`colinear_cli::examples`): their names,
//! and writing one into a directory.

use crate::errors::input_error;
use pyo3::prelude::*;
use std::path::Path;

/// (name, what it is) of every bundled example.
#[pyfunction]
fn example_names() -> Vec<(&'static str, &'static str)> {
    colinear_cli::examples::EXAMPLES
        .iter()
        .map(|e| (e.name, e.about))
        .collect()
}

/// Writes example `name` into `directory`; the path of its project file.
#[pyfunction]
#[pyo3(signature = (name, directory, force=false))]
fn write_example(py: Python<'_>, name: &str, directory: &str, force: bool) -> PyResult<String> {
    colinear_cli::examples::write_example(name, Path::new(directory), force)
        .map(|p| p.to_string_lossy().into_owned())
        .map_err(|f| input_error(py, f.message))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(example_names, m)?)?;
    m.add_function(wrap_pyfunction!(write_example, m)?)?;
    Ok(())
}
