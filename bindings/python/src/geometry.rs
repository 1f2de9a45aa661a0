//! Mirror of `colinear_geometry::{collinearity, distortion, interior}`.
//! Every function takes C-contiguous float64 arrays and releases the GIL
//! while it computes.

use crate::errors::{geometry_error, input_error};
use crate::rotation::{parse_kind, parse_unit};
use colinear_geometry::{
    object_from_photo_at_z, project, project_with_matrix, BrownDistortion, CameraModel, CameraModelKind, GeometryError,
    InteriorOrientation, Matrix3, Opk, PixelGrid, Pok, ProjectionJacobians, RotationKind, RotationParameterisation,
    UnitQuaternion, Vector2, Vector3,
};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

fn slice<'a>(py: Python<'_>, a: &'a PyReadonlyArray2<'_, f64>, cols: usize, what: &str) -> PyResult<&'a [f64]> {
    let shape = a.shape();
    if shape[1] != cols {
        return Err(input_error(
            py,
            format!("{what} must have shape (N, {cols}), got {shape:?}"),
        ));
    }
    a.as_slice()
        .map_err(|_| input_error(py, format!("{what} must be C-contiguous")))
}

pub(crate) fn interior(py: Python<'_>, io: &[f64]) -> PyResult<InteriorOrientation> {
    if io.len() != 11 {
        return Err(input_error(
            py,
            format!(
                "interior orientation takes 11 values (c, x0, y0, k1, k2, k3, p1, p2, b1, b2, aspect), got {}",
                io.len()
            ),
        ));
    }
    let d = BrownDistortion::from_array(std::array::from_fn(|i| io[3 + i]));
    InteriorOrientation::with_distortion(io[0], io[1], io[2], d).map_err(|e| geometry_error(py, &e, None))
}

/// The camera of a task's values: the photogrammetric camera's 11 (c, x0,
/// y0, k1..p2, b1, b2, aspect) or the OpenCV camera's 17 (fx, fy, cx, cy,
/// skew, k1..k6, p1, p2, s1..s4); the Python layer passes one or the other.
pub(crate) fn camera(py: Python<'_>, v: &[f64]) -> PyResult<CameraModel> {
    match v.len() {
        17 => CameraModel::from_values(CameraModelKind::OpenCv, v).map_err(|e| geometry_error(py, &e, None)),
        _ => interior(py, v).map(CameraModel::from),
    }
}

fn centre(py: Python<'_>, c: &[f64]) -> PyResult<Vector3> {
    if c.len() != 3 || c.iter().any(|v| !v.is_finite()) {
        return Err(input_error(
            py,
            format!("projection centre must be 3 finite numbers, got {c:?}"),
        ));
    }
    Ok(Vector3::new(c[0], c[1], c[2]))
}

fn matrix(py: Python<'_>, kind: RotationKind, params: &[f64], unit: &str) -> PyResult<Matrix3> {
    let unit = parse_unit(py, unit)?;
    crate::rotation::plausible(py, kind, unit, params)?;
    kind.matrix_from_params(params, unit)
        .map_err(|e| geometry_error(py, &e, None))
}

/// Photo coordinates (N, 2) of object points (N, 3).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn project_points<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    io: PyReadonlyArray1<'py, f64>,
    centre_in_object: PyReadonlyArray1<'py, f64>,
    rotation: PyReadonlyArray1<'py, f64>,
    kind: &str,
    unit: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let pts = slice(py, &points, 3, "points")?;
    let io = interior(py, io.as_slice()?)?;
    let c = centre(py, centre_in_object.as_slice()?)?;
    let r = matrix(py, parse_kind(py, kind)?, rotation.as_slice()?, unit)?;
    let result = py.detach(|| -> Result<Vec<f64>, (usize, GeometryError)> {
        let mut out = Vec::with_capacity(pts.len() / 3 * 2);
        for (i, p) in pts.chunks_exact(3).enumerate() {
            let xy = project_with_matrix(&io, &r, &c, &Vector3::new(p[0], p[1], p[2])).map_err(|e| (i, e))?;
            out.extend_from_slice(&[xy.x, xy.y]);
        }
        Ok(out)
    });
    let out = result.map_err(|(i, e)| geometry_error(py, &e, Some(i)))?;
    let n = out.len() / 2;
    Array2::from_shape_vec((n, 2), out)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| input_error(py, e.to_string()))
}

type Jacobians<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray3<f64>>,
);

/// Photo coordinates and the five Jacobian blocks, row-major per point.
type FlatJacobians = (Vec<f64>, [Vec<f64>; 5]);

fn jacobians_with<const N: usize, R: RotationParameterisation<N> + Send + Sync>(
    py: Python<'_>,
    pts: &[f64],
    io: &InteriorOrientation,
    rot: &R,
    c: &Vector3,
) -> PyResult<FlatJacobians> {
    let result = py.detach(|| -> Result<FlatJacobians, (usize, GeometryError)> {
        let mut xy = Vec::new();
        let mut blocks: [Vec<f64>; 5] = Default::default();
        for (i, p) in pts.chunks_exact(3).enumerate() {
            let mut j = ProjectionJacobians::<N>::default();
            let v = project(io, rot, c, &Vector3::new(p[0], p[1], p[2]), Some(&mut j)).map_err(|e| (i, e))?;
            xy.extend_from_slice(&[v.x, v.y]);
            // Row-major (2, k) per point.
            let push = |dst: &mut Vec<f64>, m: &dyn Fn(usize, usize) -> f64, k: usize| {
                for a in 0..2 {
                    for b in 0..k {
                        dst.push(m(a, b));
                    }
                }
            };
            push(&mut blocks[0], &|a, b| j.d_xy_d_io[(a, b)], 3);
            push(&mut blocks[1], &|a, b| j.d_xy_d_distortion[(a, b)], 8);
            push(&mut blocks[2], &|a, b| j.d_xy_d_rotation[(a, b)], N);
            push(&mut blocks[3], &|a, b| j.d_xy_d_centre[(a, b)], 3);
            push(&mut blocks[4], &|a, b| j.d_xy_d_point[(a, b)], 3);
        }
        Ok((xy, blocks))
    });
    result.map_err(|(i, e)| geometry_error(py, &e, Some(i)))
}

/// Photo coordinates and the Jacobians d_xy_d_io (N,2,3), d_xy_d_distortion
/// (N,2,8: k1, k2, k3, p1, p2, b1, b2, aspect), d_xy_d_rotation (N,2,k, per radian), d_xy_d_centre (N,2,3),
/// d_xy_d_point (N,2,3).
#[pyfunction]
fn project_jacobians<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    io: PyReadonlyArray1<'py, f64>,
    centre_in_object: PyReadonlyArray1<'py, f64>,
    rotation: PyReadonlyArray1<'py, f64>,
    kind: &str,
    unit: &str,
) -> PyResult<Jacobians<'py>> {
    let pts = slice(py, &points, 3, "points")?;
    let io = interior(py, io.as_slice()?)?;
    let c = centre(py, centre_in_object.as_slice()?)?;
    let kind = parse_kind(py, kind)?;
    let p = rotation.as_slice()?;
    // Validates count and values; the parameterisation is then built from
    // the same numbers so that xy equals project_points' bit for bit.
    matrix(py, kind, p, unit)?;
    let a = |i: usize| parse_unit(py, unit).map(|u| u.to_rad(p[i]));
    let geo = |e: GeometryError| geometry_error(py, &e, None);
    let (xy, blocks, k) = match kind {
        RotationKind::Opk => {
            let (a, b) = jacobians_with(py, pts, &io, &Opk::new(a(0)?, a(1)?, a(2)?), &c)?;
            (a, b, 3)
        }
        RotationKind::Pok => {
            let (a, b) = jacobians_with(py, pts, &io, &Pok::new(a(0)?, a(1)?, a(2)?), &c)?;
            (a, b, 3)
        }
        RotationKind::Quaternion => {
            let q = UnitQuaternion::new(p[0], p[1], p[2], p[3]).map_err(geo)?;
            let (a, b) = jacobians_with(py, pts, &io, &q, &c)?;
            (a, b, 4)
        }
        RotationKind::AngleAxis => {
            return Err(input_error(
                py,
                "Jacobians with respect to angle_axis parameters are not available; use opk, pok or quaternion".into(),
            ))
        }
    };
    let n = xy.len() / 2;
    let shape_err = |e: numpy::ndarray::ShapeError| input_error(py, e.to_string());
    let [b_io, b_dist, b_rot, b_centre, b_point] = blocks;
    Ok((
        Array2::from_shape_vec((n, 2), xy).map_err(shape_err)?.into_pyarray(py),
        Array3::from_shape_vec((n, 2, 3), b_io)
            .map_err(shape_err)?
            .into_pyarray(py),
        Array3::from_shape_vec((n, 2, 8), b_dist)
            .map_err(shape_err)?
            .into_pyarray(py),
        Array3::from_shape_vec((n, 2, k), b_rot)
            .map_err(shape_err)?
            .into_pyarray(py),
        Array3::from_shape_vec((n, 2, 3), b_centre)
            .map_err(shape_err)?
            .into_pyarray(py),
        Array3::from_shape_vec((n, 2, 3), b_point)
            .map_err(shape_err)?
            .into_pyarray(py),
    ))
}

/// Object points (N, 3) of photo points (N, 2) at heights z (N,).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn object_from_photo<'py>(
    py: Python<'py>,
    xy: PyReadonlyArray2<'py, f64>,
    z: PyReadonlyArray1<'py, f64>,
    io: PyReadonlyArray1<'py, f64>,
    centre_in_object: PyReadonlyArray1<'py, f64>,
    rotation: PyReadonlyArray1<'py, f64>,
    kind: &str,
    unit: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let xy = slice(py, &xy, 2, "photo points")?;
    let z = z.as_slice()?;
    if z.len() * 2 != xy.len() {
        return Err(input_error(
            py,
            format!(
                "z must have one height per photo point ({}), got {}",
                xy.len() / 2,
                z.len()
            ),
        ));
    }
    let io = interior(py, io.as_slice()?)?;
    let c = centre(py, centre_in_object.as_slice()?)?;
    let r = matrix(py, parse_kind(py, kind)?, rotation.as_slice()?, unit)?;
    let result = py.detach(|| -> Result<Vec<f64>, (usize, GeometryError)> {
        let mut out = Vec::with_capacity(z.len() * 3);
        for (i, (p, &h)) in xy.chunks_exact(2).zip(z).enumerate() {
            let x = object_from_photo_at_z(&io, &r, &c, &Vector2::new(p[0], p[1]), h).map_err(|e| (i, e))?;
            out.extend_from_slice(x.as_slice());
        }
        Ok(out)
    });
    let out = result.map_err(|(i, e)| geometry_error(py, &e, Some(i)))?;
    Array2::from_shape_vec((z.len(), 3), out)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| input_error(py, e.to_string()))
}

fn map_points<'py>(
    py: Python<'py>,
    xy: &PyReadonlyArray2<'py, f64>,
    what: &str,
    f: impl Fn(&Vector2<f64>) -> Result<Vector2<f64>, GeometryError> + Send + Sync,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let data = slice(py, xy, 2, what)?;
    let result = py.detach(|| -> Result<Vec<f64>, (usize, GeometryError)> {
        let mut out = Vec::with_capacity(data.len());
        for (i, p) in data.chunks_exact(2).enumerate() {
            let v = f(&Vector2::new(p[0], p[1])).map_err(|e| (i, e))?;
            out.extend_from_slice(&[v.x, v.y]);
        }
        Ok(out)
    });
    let out = result.map_err(|(i, e)| geometry_error(py, &e, Some(i)))?;
    let n = out.len() / 2;
    Array2::from_shape_vec((n, 2), out)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| input_error(py, e.to_string()))
}

fn distortion(py: Python<'_>, coeffs: &[f64]) -> PyResult<BrownDistortion> {
    if !matches!(coeffs.len(), 5 | 8) || coeffs.iter().any(|v| !v.is_finite()) {
        return Err(input_error(
            py,
            format!(
                "distortion takes 5 or 8 finite coefficients (k1, k2, k3, p1, p2[, b1, b2, aspect]), got {coeffs:?}"
            ),
        ));
    }
    Ok(BrownDistortion::from_array(std::array::from_fn(|i| {
        coeffs.get(i).copied().unwrap_or(0.0)
    })))
}

/// Ideal reduced coordinates from distorted ones (closed form).
#[pyfunction]
fn undistort<'py>(
    py: Python<'py>,
    xy: PyReadonlyArray2<'py, f64>,
    coeffs: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let d = distortion(py, coeffs.as_slice()?)?;
    map_points(py, &xy, "reduced photo points", move |p| Ok(d.undistort(p)))
}

/// Distorted reduced coordinates from ideal ones (Newton, 1e-12 tolerance).
#[pyfunction]
fn distort<'py>(
    py: Python<'py>,
    xy: PyReadonlyArray2<'py, f64>,
    coeffs: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let d = distortion(py, coeffs.as_slice()?)?;
    map_points(py, &xy, "reduced photo points", move |p| d.distort(p))
}

fn grid(py: Python<'_>, g: &[f64]) -> PyResult<PixelGrid> {
    if g.len() != 4 {
        return Err(input_error(
            py,
            "pixel grid takes (pixel_size_x, pixel_size_y, u_origin, v_origin)".into(),
        ));
    }
    PixelGrid::new(g[0], g[1], g[2], g[3]).map_err(|e| geometry_error(py, &e, None))
}

/// Photo coordinates (y up) from pixel coordinates (v down).
#[pyfunction]
fn photo_from_pixel<'py>(
    py: Python<'py>,
    uv: PyReadonlyArray2<'py, f64>,
    g: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let g = grid(py, g.as_slice()?)?;
    map_points(py, &uv, "pixel points", move |p| Ok(g.photo_from_pixel(p)))
}

/// Pixel coordinates (v down) from photo coordinates (y up).
#[pyfunction]
fn pixel_from_photo<'py>(
    py: Python<'py>,
    xy: PyReadonlyArray2<'py, f64>,
    g: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let g = grid(py, g.as_slice()?)?;
    map_points(py, &xy, "photo points", move |p| Ok(g.pixel_from_photo(p)))
}

/// Panics on purpose: lets the tests prove that a panic reaches Python as
/// a ColinearError, never as a crash.
#[pyfunction]
fn _panic_for_test() {
    panic!("deliberate panic for the test suite");
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(project_points, m)?)?;
    m.add_function(wrap_pyfunction!(project_jacobians, m)?)?;
    m.add_function(wrap_pyfunction!(object_from_photo, m)?)?;
    m.add_function(wrap_pyfunction!(undistort, m)?)?;
    m.add_function(wrap_pyfunction!(distort, m)?)?;
    m.add_function(wrap_pyfunction!(photo_from_pixel, m)?)?;
    m.add_function(wrap_pyfunction!(pixel_from_photo, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_test, m)?)?;
    Ok(())
}
