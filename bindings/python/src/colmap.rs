//! Mirror of `colinear_formats::colmap_import`: a COLMAP model written as a
//! project.

use crate::errors::input_error;
use colinear_formats::colmap_block::Datum;
use colinear_formats::colmap_import::{import_colmap, ImportOptions};
use pyo3::prelude::*;
use std::path::PathBuf;

/// (observations file, how the datum is held, control points left out
/// with their distance, ground points not placed, rigs not kept, untracked
/// 2D points, second 2D points of a 3D point in one image).
type Imported = (
    String,
    String,
    Vec<(String, f64)>,
    Vec<String>,
    Vec<(u32, u32)>,
    usize,
    usize,
);

/// Writes the COLMAP model in `model` as the project `output`.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (model, output, sigma, datum, estimate_cameras, control=None, marks=None, crs=None, force=false))]
fn import_colmap_model(
    py: Python<'_>,
    model: PathBuf,
    output: PathBuf,
    sigma: f64,
    datum: &str,
    estimate_cameras: bool,
    control: Option<PathBuf>,
    marks: Option<PathBuf>,
    crs: Option<String>,
    force: bool,
) -> PyResult<Imported> {
    let datum = match datum {
        "colmap" => Datum::Colmap,
        "none" => Datum::None,
        other => return Err(input_error(py, format!("datum {other:?} is not colmap or none"))),
    };
    let options = ImportOptions {
        sigma,
        datum,
        estimate_cameras,
        control,
        marks,
        crs,
    };
    let r = py
        .detach(|| {
            let mut outputs = colinear_formats::Outputs::new(Vec::new(), force);
            import_colmap(&model, &output, &options, &mut outputs).map_err(Box::new)
        })
        .map_err(|e| input_error(py, e.to_string()))?;
    Ok((
        r.observations.to_string_lossy().to_string(),
        r.datum,
        r.left_out,
        r.unplaced,
        r.rigs_not_kept,
        r.untracked,
        r.duplicates,
    ))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(import_colmap_model, m)?)?;
    Ok(())
}
