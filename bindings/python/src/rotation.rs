//! Mirror of `colinear_geometry::rotation` and `angle`.

use crate::errors::{geometry_error, input_error};
use colinear_geometry::{AngleUnit, Matrix3, RotationKind};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;

pub fn parse_unit(py: Python<'_>, unit: &str) -> PyResult<AngleUnit> {
    unit.parse().map_err(|e| geometry_error(py, &e, None))
}

pub fn parse_kind(py: Python<'_>, kind: &str) -> PyResult<RotationKind> {
    kind.parse().map_err(|e| geometry_error(py, &e, None))
}

/// A rotation kind an adjustment estimates (opk, pok or quaternion).
pub fn parse_adjusted(py: Python<'_>, kind: &str) -> PyResult<colinear_photogrammetry::adjust::AdjustedRotation> {
    use colinear_photogrammetry::adjust::NotAdjustable;
    kind.parse().map_err(|e| match e {
        NotAdjustable::Unknown(g) => geometry_error(py, &g, None),
        NotAdjustable::AngleAxis => input_error(py, e.to_string()),
    })
}

/// (N, k) parameters → (N, 3, 3) matrices R (photo → object).
#[pyfunction]
fn rotation_matrices<'py>(
    py: Python<'py>,
    params: PyReadonlyArray2<'py, f64>,
    kind: &str,
    unit: &str,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let (kind, unit) = (parse_kind(py, kind)?, parse_unit(py, unit)?);
    let p = params.as_array();
    if p.ncols() != kind.len() {
        return Err(input_error(
            py,
            format!(
                "{kind} rotations take {} parameters per row, got {}",
                kind.len(),
                p.ncols()
            ),
        ));
    }
    let mut out = Array3::<f64>::zeros((p.nrows(), 3, 3));
    for (i, row) in p.rows().into_iter().enumerate() {
        let row: Vec<f64> = row.iter().copied().collect();
        plausible(py, kind, unit, &row)?;
        let r = kind
            .matrix_from_params(&row, unit)
            .map_err(|e| geometry_error(py, &e, Some(i)))?;
        for a in 0..3 {
            for b in 0..3 {
                out[[i, a, b]] = r[(a, b)];
            }
        }
    }
    Ok(out.into_pyarray(py))
}

/// (N, 3, 3) matrices → (N, k) parameters.
#[pyfunction]
fn rotation_params<'py>(
    py: Python<'py>,
    matrices: PyReadonlyArray3<'py, f64>,
    kind: &str,
    unit: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (kind, unit) = (parse_kind(py, kind)?, parse_unit(py, unit)?);
    let m = matrices.as_array();
    let n = m.shape()[0];
    let mut out = Array2::<f64>::zeros((n, kind.len()));
    for i in 0..n {
        let r = Matrix3::from_fn(|a, b| m[[i, a, b]]);
        let p = kind
            .params_from_matrix(&r, unit)
            .map_err(|e| geometry_error(py, &e, Some(i)))?;
        for (j, v) in p.into_iter().enumerate() {
            out[[i, j]] = v;
        }
    }
    Ok(out.into_pyarray(py))
}

/// Radians per unit (`rad`, `deg`, `gon`).
#[pyfunction]
fn radians_per_unit(py: Python<'_>, unit: &str) -> PyResult<f64> {
    Ok(parse_unit(py, unit)?.radians_per_unit())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(rotation_matrices, m)?)?;
    m.add_function(wrap_pyfunction!(rotation_params, m)?)?;
    m.add_function(wrap_pyfunction!(radians_per_unit, m)?)?;
    Ok(())
}

/// The CLI's and the project files' guard on angles read as radians (#29):
/// a parameter beyond a full turn is refused, naming the likely unit.
pub(crate) fn plausible(py: Python<'_>, kind: RotationKind, unit: AngleUnit, params: &[f64]) -> PyResult<()> {
    match colinear_formats::implausible_angles(kind, unit, params) {
        Some((name, problem)) => Err(input_error(py, format!("{name} {problem}"))),
        None => Ok(()),
    }
}
