//! Mirror of `colinear_photogrammetry::tasks`: resection, intersection,
//! monoplotting on flat float64 arrays; results as dicts of numpy arrays
//! that the Python layer wraps in dataclasses.

use crate::errors::{class, geometry_error, input_error, raise_as};
use crate::geometry::camera;
use crate::rotation::{parse_adjusted, parse_kind, parse_unit};
use colinear_geometry::terrain::GridDtm;
use colinear_geometry::{RotationMatrix, Vector2, Vector3};
use colinear_photogrammetry::adjust::AdjustError;
use colinear_photogrammetry::adjust::AdjustedRotation;
use colinear_photogrammetry::tasks::{
    intersect, intersect_closed_form, resect, resect_exterior, resect_exterior_batch, ExteriorResection,
    IntersectionRay, MonoplotSurface, ResectionInput, ResectionOptions, TaskError,
};
use colinear_photogrammetry::ExteriorOrientation;
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// The task error of item `index` of a batch, with that index attached.
fn indexed_task_error(py: Python<'_>, e: TaskError, index: usize) -> PyErr {
    let err = task_error(py, e);
    let _ = err.value(py).setattr("index", index);
    err
}

/// An `InputError` about the caller's row `row`, with `index` the item
/// (photo or point) it belongs to.
fn row_error(py: Python<'_>, message: String, index: i64, row: usize) -> PyErr {
    let err = input_error(py, message);
    let _ = err.value(py).setattr("index", index);
    let _ = err.value(py).setattr("row", row);
    err
}

pub(crate) fn task_error(py: Python<'_>, e: TaskError) -> PyErr {
    // docs/python.md: too few points or an unseparable configuration is
    // NotSolvableError, an iteration that did not settle NotConvergedError,
    // a point behind the photo PointBehindCameraError, bad values
    // InputError; each from its typed variant.
    let class = match &e {
        TaskError::LengthMismatch { .. }
        | TaskError::BadValue { .. }
        | TaskError::TwoRaysOnly { .. }
        | TaskError::UnknownParameter { .. }
        | TaskError::MarkSigma(_)
        | TaskError::AspectRatio
        | TaskError::TargetNotPlanar { .. }
        | TaskError::UnknownTargetPoint { .. }
        | TaskError::PhotogrammetricOnly { .. }
        | TaskError::Target(_) => py.get_type::<class::InputError>(),
        TaskError::Geometry(g) => return geometry_error(py, g, None),
        TaskError::TooFewPoints { .. }
        | TaskError::TooFewViews { .. }
        | TaskError::CoplanarControl
        | TaskError::CollinearControl
        | TaskError::GimbalLock
        | TaskError::Adjust(AdjustError::NotSolvable(_)) => py.get_type::<class::NotSolvableError>(),
        TaskError::MonoplotNotConverged { .. } | TaskError::NotConverged { .. } => {
            py.get_type::<class::NotConvergedError>()
        }
        TaskError::Behind { .. } => py.get_type::<class::PointBehindCameraError>(),
        TaskError::Block(_) | TaskError::Internal(_) => py.get_type::<class::InternalError>(),
        TaskError::NoApproximation(_)
        | TaskError::View { .. }
        | TaskError::Conversion(_)
        | TaskError::Intersection(_)
        | TaskError::OutsideTerrain { .. }
        | TaskError::Adjust(_) => py.get_type::<class::GeometryError>(),
    };
    raise_as(class, e.to_string(), &[])
}

fn rows<const N: usize>(py: Python<'_>, a: &PyReadonlyArray2<'_, f64>, what: &str) -> PyResult<Vec<[f64; N]>> {
    Ok(flat::<N>(py, a, what)?
        .chunks_exact(N)
        .map(|c| std::array::from_fn(|i| c[i]))
        .collect())
}

/// The buffer of an (n, N) C-contiguous array, without copying.
fn flat<'a, const N: usize>(py: Python<'_>, a: &'a PyReadonlyArray2<'_, f64>, what: &str) -> PyResult<&'a [f64]> {
    if a.shape()[1] != N {
        return Err(input_error(py, format!("{what} must have shape (n, {N})")));
    }
    a.as_slice()
        .map_err(|_| input_error(py, format!("{what} must be C-contiguous")))
}

fn eo_of(py: Python<'_>, centre: &[f64], rotation: &[f64], kind: &str, unit: &str) -> PyResult<ExteriorOrientation> {
    let r = parse_kind(py, kind)?
        .matrix_from_params(rotation, parse_unit(py, unit)?)
        .map_err(|e| crate::errors::geometry_error(py, &e, None))?;
    if centre.len() != 3 || centre.iter().any(|v| !v.is_finite()) {
        return Err(input_error(py, "centre must be 3 finite numbers".into()));
    }
    Ok(ExteriorOrientation {
        centre_in_object: Vector3::new(centre[0], centre[1], centre[2]),
        object_from_photo: RotationMatrix::new(r).map_err(|e| crate::errors::geometry_error(py, &e, None))?,
    })
}

/// Space resection; returns a dict (see `colinear.resect`).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn resect_photo<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    xy: PyReadonlyArray2<'py, f64>,
    camera_values: PyReadonlyArray1<'py, f64>,
    sigma: f64,
    estimate_io: bool,
    kind: &str,
    unit: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let pts: Vec<Vector3> = rows::<3>(py, &points, "points_in_object")?
        .into_iter()
        .map(Vector3::from)
        .collect();
    let q: Vec<Vector2<f64>> = rows::<2>(py, &xy, "xy_in_photo")?
        .into_iter()
        .map(Vector2::from)
        .collect();
    let cam = camera(py, camera_values.as_slice()?)?;
    let rotation = parse_adjusted(py, kind)?;
    let unit = parse_unit(py, unit)?;
    if let (false, AdjustedRotation::Opk, Some(io)) = (estimate_io, rotation, cam.interior().copied()) {
        // The exterior orientation alone in omega-phi-kappa: the fixed-size
        // resection (microseconds), tested against the general adjustment
        // below to the same solution and statistics.
        let r = py
            .detach(|| resect_exterior(&io, &pts, &q, sigma))
            .map_err(|e| task_error(py, e))?;
        let d = exterior_dict(py, &r, &io, unit)?;
        let others = if pts.len() == 3 {
            colinear_photogrammetry::tasks::other_p3p_solutions(&io, &pts, &q, &r.eo)
        } else {
            Vec::new()
        };
        d.set_item("alternatives", alternatives(py, &others, rotation.kind(), unit)?)?;
        return Ok(d);
    }
    let opts = ResectionOptions {
        estimate_io,
        sigma,
        rotation,
        approx: None,
        point_sigmas: None,
        photo: None,
    };
    // The general engine: long for many points, so under Ctrl-C.
    let r = crate::signals::watching_signals(py, None, move || resect(&cam, &pts, &q, &opts))?
        .map_err(|e| task_error(py, e))?;
    let a = &r.adjustment;
    let p = &a.photos[0];
    let d = PyDict::new(py);
    d.set_item(
        "centre",
        Array1::from(vec![p.centre_in_object.x, p.centre_in_object.y, p.centre_in_object.z]).into_pyarray(py),
    )?;
    let is_angle = rotation != AdjustedRotation::Quaternion;
    let conv = |v: f64| if is_angle { unit.from_rad(v) } else { v };
    d.set_item(
        "rotation",
        Array1::from(p.rotation.iter().map(|v| conv(*v)).collect::<Vec<_>>()).into_pyarray(py),
    )?;
    let n = p.covariance.nrows();
    // Covariance in the output units: angles converted.
    let f = |i: usize| if i >= 3 && is_angle { unit.from_rad(1.0) } else { 1.0 };
    let cov = Array2::from_shape_fn((n, n), |(i, j)| p.covariance[(i, j)] * f(i) * f(j));
    d.set_item("covariance", cov.into_pyarray(py))?;
    // The focal length(s) and principal point: c, x0, y0 or fx, fy, cx, cy.
    let fp = r.camera.kind().focal_and_principal_point();
    let adjusted = &a.cameras[0];
    d.set_item(
        "interior",
        Array1::from(adjusted.values[fp.clone()].to_vec()).into_pyarray(py),
    )?;
    d.set_item(
        "interior_covariance",
        Array2::from_shape_fn((fp.len(), fp.len()), |(i, j)| {
            adjusted.covariance[(fp.start + i, fp.start + j)]
        })
        .into_pyarray(py),
    )?;
    d.set_item("sigma0", a.summary.sigma0)?;
    d.set_item("redundancy", a.summary.redundancy)?;
    d.set_item("equations", a.check.equations)?;
    d.set_item("unknowns", a.check.unknowns)?;
    d.set_item("verdict", a.check.verdict.name())?;
    d.set_item("approximation", format!("{:?}", r.method).to_lowercase())?;
    d.set_item("residuals", residual_rows(py, a.observations.iter().map(|o| o.v))?)?;
    d.set_item(
        "alternatives",
        alternatives(py, &r.alternatives, rotation.kind(), unit)?,
    )?;
    Ok(d)
}

/// Other exact solutions of a three-point resection as (centre, rotation)
/// pairs in the result's rotation kind and unit.
fn alternatives<'py>(
    py: Python<'py>,
    eos: &[colinear_photogrammetry::ExteriorOrientation],
    kind: colinear_geometry::RotationKind,
    unit: colinear_geometry::AngleUnit,
) -> PyResult<Bound<'py, PyList>> {
    let list = PyList::empty(py);
    for e in eos {
        let c = e.centre_in_object;
        let params = kind
            .params_from_matrix(e.object_from_photo.as_matrix(), unit)
            .map_err(|g| crate::errors::geometry_error(py, &g, None))?;
        list.append((
            Array1::from(vec![c.x, c.y, c.z]).into_pyarray(py),
            Array1::from(params).into_pyarray(py),
        ))?;
    }
    Ok(list)
}

/// The dict of `resect_photo` from the fixed-size resection: the same keys,
/// the photo's unknowns in the general order (X0, Y0, Z0, ω, φ, κ).
fn exterior_dict<'py>(
    py: Python<'py>,
    r: &ExteriorResection,
    io: &colinear_geometry::InteriorOrientation,
    unit: colinear_geometry::AngleUnit,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let c = r.eo.centre_in_object;
    d.set_item("centre", Array1::from(vec![c.x, c.y, c.z]).into_pyarray(py))?;
    d.set_item(
        "rotation",
        Array1::from(r.opk.iter().map(|v| unit.from_rad(*v)).collect::<Vec<_>>()).into_pyarray(py),
    )?;
    // ExteriorResection orders (ω, φ, κ, X0, Y0, Z0).
    let perm = [3, 4, 5, 0, 1, 2];
    let f = |i: usize| if i >= 3 { unit.from_rad(1.0) } else { 1.0 };
    let cov = Array2::from_shape_fn((6, 6), |(i, j)| r.covariance[(perm[i], perm[j])] * f(i) * f(j));
    d.set_item("covariance", cov.into_pyarray(py))?;
    d.set_item("interior", Array1::from(vec![io.c, io.x0, io.y0]).into_pyarray(py))?;
    d.set_item("interior_covariance", Array2::<f64>::zeros((3, 3)).into_pyarray(py))?;
    d.set_item("sigma0", r.sigma0)?;
    d.set_item("redundancy", r.redundancy)?;
    let equations = 2 * r.residuals.len();
    d.set_item("equations", equations)?;
    d.set_item("unknowns", 6)?;
    d.set_item("verdict", colinear_lsq::Verdict::from_counts(equations, 6).name())?;
    d.set_item("approximation", format!("{:?}", r.method).to_lowercase())?;
    d.set_item("residuals", residual_rows(py, r.residuals.iter().copied())?)?;
    Ok(d)
}

/// Residuals as an (n, 2) array.
fn residual_rows<'py>(
    py: Python<'py>,
    v: impl ExactSizeIterator<Item = Vector2<f64>>,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let n = v.len();
    let flat: Vec<f64> = v.flat_map(|v| [v.x, v.y]).collect();
    Ok(Array2::from_shape_vec((n, 2), flat)
        .map_err(|e| input_error(py, e.to_string()))?
        .into_pyarray(py))
}

/// Space intersection of one point; returns a dict (see `colinear.intersect`).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn intersect_point<'py>(
    py: Python<'py>,
    xy: PyReadonlyArray2<'py, f64>,
    centres: PyReadonlyArray2<'py, f64>,
    rotations: PyReadonlyArray2<'py, f64>,
    kind: &str,
    unit: &str,
    io: PyReadonlyArray1<'py, f64>,
    sigma: f64,
    closed_form: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let q = rows::<2>(py, &xy, "xy_in_photo")?;
    let c = rows::<3>(py, &centres, "centres")?;
    let k = parse_kind(py, kind)?.len();
    if rotations.shape()[1] != k || rotations.shape()[0] != q.len() || c.len() != q.len() {
        return Err(input_error(
            py,
            format!("xy (n, 2), centres (n, 3) and rotations (n, {k}) must have the same n"),
        ));
    }
    let rot = rotations
        .as_slice()
        .map_err(|_| input_error(py, "rotations must be C-contiguous".into()))?;
    let cam = camera(py, io.as_slice()?)?;
    let mut rays = Vec::with_capacity(q.len());
    for i in 0..q.len() {
        let eo = eo_of(py, &c[i], &rot[i * k..(i + 1) * k], kind, unit)?;
        rays.push(IntersectionRay {
            camera: cam,
            eo,
            xy: Vector2::from(q[i]),
            sigma,
        });
    }
    if closed_form {
        let x = intersect_closed_form(&rays).map_err(|e| task_error(py, e))?;
        let d = PyDict::new(py);
        d.set_item("point", Array1::from(vec![x.x, x.y, x.z]).into_pyarray(py))?;
        return Ok(d);
    }
    let r = py.detach(|| intersect(&rays)).map_err(|e| task_error(py, e))?;
    let d = PyDict::new(py);
    let x = r.point_in_object;
    d.set_item("point", Array1::from(vec![x.x, x.y, x.z]).into_pyarray(py))?;
    d.set_item(
        "covariance",
        Array2::from_shape_fn((3, 3), |(i, j)| r.covariance[(i, j)]).into_pyarray(py),
    )?;
    d.set_item("sigma0", r.sigma0)?;
    d.set_item("redundancy", r.redundancy)?;
    d.set_item("angle", parse_unit(py, unit)?.from_rad(r.angle))?;
    d.set_item("glancing", r.glancing)?;
    Ok(d)
}

/// Points (n, 3) and covariances (n, 3, 3).
type Monoplotted<'py> = (Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray3<f64>>);

/// Monoplotting of photo points on heights z or a grid DTM.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (xy, centre, rotation, kind, unit, io, sigma, z=None, dtm=None, dtm_origin=None, dtm_cell=None, dtm_sigma=0.0))]
fn monoplot_points<'py>(
    py: Python<'py>,
    xy: PyReadonlyArray2<'py, f64>,
    centre: PyReadonlyArray1<'py, f64>,
    rotation: PyReadonlyArray1<'py, f64>,
    kind: &str,
    unit: &str,
    io: PyReadonlyArray1<'py, f64>,
    sigma: f64,
    z: Option<PyReadonlyArray1<'py, f64>>,
    dtm: Option<PyReadonlyArray2<'py, f64>>,
    dtm_origin: Option<(f64, f64)>,
    dtm_cell: Option<f64>,
    dtm_sigma: f64,
) -> PyResult<Monoplotted<'py>> {
    let q = rows::<2>(py, &xy, "xy_in_photo")?;
    let cam = camera(py, io.as_slice()?)?;
    let eo = eo_of(py, centre.as_slice()?, rotation.as_slice()?, kind, unit)?;
    let grid = match (&dtm, dtm_origin, dtm_cell) {
        (Some(h), Some((x_ll, y_ll)), Some(cell)) => {
            let (nrows, ncols) = (h.shape()[0], h.shape()[1]);
            let v = h
                .as_slice()
                .map_err(|_| input_error(py, "dtm must be C-contiguous".into()))?;
            Some(GridDtm {
                ncols,
                nrows,
                x_ll,
                y_ll,
                cell,
                heights: v.iter().map(|x| x.is_finite().then_some(*x)).collect(),
            })
        }
        (None, _, _) => None,
        _ => return Err(input_error(py, "a dtm needs dtm_origin and dtm_cell".into())),
    };
    let zs: Option<Vec<f64>> = z.map(|z| z.as_slice().map(|s| s.to_vec())).transpose()?;
    if grid.is_none() && zs.as_ref().is_none_or(|z| z.len() != q.len()) {
        return Err(input_error(py, "give z (one height per point) or a dtm".into()));
    }
    // In parallel, in chunks between which Ctrl-C is honoured (a hundred
    // thousand points take a second).
    let xy: Vec<Vector2<f64>> = q.iter().map(|p| Vector2::from(*p)).collect();
    let results = in_chunks(py, xy.len(), |r| {
        let at = r.start;
        let surface = |i: usize| match (&grid, &zs) {
            (Some(g), _) => MonoplotSurface::Terrain(g, dtm_sigma),
            (None, Some(z)) => MonoplotSurface::Height(z[at + i]),
            _ => MonoplotSurface::Height(0.0),
        };
        colinear_photogrammetry::tasks::monoplot_many(&cam, &eo, &xy[r], surface, sigma)
    })?;
    let mut pts = Vec::with_capacity(q.len() * 3);
    let mut covs = Vec::with_capacity(q.len() * 9);
    for (i, m) in results.into_iter().enumerate() {
        let m = m.map_err(|e| indexed_task_error(py, e, i))?;
        pts.extend(m.point_in_object.iter());
        covs.extend((0..9).map(|k| m.covariance[(k / 3, k % 3)]));
    }
    let n = q.len();
    let shape = |e: numpy::ndarray::ShapeError| input_error(py, e.to_string());
    Ok((
        Array2::from_shape_vec((n, 3), pts).map_err(shape)?.into_pyarray(py),
        Array3::from_shape_vec((n, 3, 3), covs).map_err(shape)?.into_pyarray(py),
    ))
}

/// Many points at once (parallel, GIL released): observations `xy` (m, 2)
/// with their photo and point indices; photos' `centres` (p, 3) and
/// `rotations` (p, k). Returns a dict of arrays over points 0..n.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn intersect_many<'py>(
    py: Python<'py>,
    xy: PyReadonlyArray2<'py, f64>,
    photo_index: PyReadonlyArray1<'py, i64>,
    point_index: PyReadonlyArray1<'py, i64>,
    centres: PyReadonlyArray2<'py, f64>,
    rotations: PyReadonlyArray2<'py, f64>,
    kind: &str,
    unit: &str,
    io: PyReadonlyArray1<'py, f64>,
    sigma: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let q = rows::<2>(py, &xy, "xy_in_photo")?;
    let (ph, pt) = (photo_index.as_slice()?, point_index.as_slice()?);
    if ph.len() != q.len() || pt.len() != q.len() {
        return Err(input_error(
            py,
            "xy, photo_index and point_index must have the same length".into(),
        ));
    }
    if let Some(i) = q.iter().position(|r| !r.iter().all(|v| v.is_finite())) {
        return Err(row_error(
            py,
            format!("row {i} (point {}): photo coordinates not finite", pt[i]),
            pt[i],
            i,
        ));
    }
    let c = rows::<3>(py, &centres, "centres")?;
    let k = parse_kind(py, kind)?.len();
    if rotations.shape()[1] != k || rotations.shape()[0] != c.len() {
        return Err(input_error(py, format!("rotations must have shape ({}, {k})", c.len())));
    }
    let rot = rotations
        .as_slice()
        .map_err(|_| input_error(py, "rotations must be C-contiguous".into()))?;
    let cam = camera(py, io.as_slice()?)?;
    let eos = (0..c.len())
        .map(|i| eo_of(py, &c[i], &rot[i * k..(i + 1) * k], kind, unit))
        .collect::<PyResult<Vec<_>>>()?;
    let n = dense_count(py, pt, "point_index", "points", 2)?;
    // Rays grouped by point in one array, so the batch allocates nothing
    // per point (indices are checked non-negative and below the rows).
    let mut point_of = Vec::with_capacity(pt.len());
    for (i, (&a, &b)) in ph.iter().zip(pt).enumerate() {
        let (Ok(a), Ok(b)) = (usize::try_from(a), usize::try_from(b)) else {
            return Err(input_error(py, format!("observation {i}: negative index")));
        };
        if a >= eos.len() {
            return Err(input_error(
                py,
                format!("observation {i}: photo index {a} out of range"),
            ));
        }
        point_of.push(b);
    }
    let colinear_photogrammetry::tasks::Groups { start, order } =
        colinear_photogrammetry::tasks::group_rows(&point_of, n);
    let rays: Vec<IntersectionRay> = order
        .iter()
        .map(|&i| IntersectionRay {
            camera: cam,
            eo: eos[ph[i] as usize],
            xy: Vector2::from(q[i]),
            sigma,
        })
        .collect();
    let results = in_chunks(py, n, |r| {
        colinear_photogrammetry::tasks::intersect_grouped(&rays, &start[r.start..=r.end])
    })?;
    let unit = parse_unit(py, unit)?;
    let (mut pts, mut covs): (Vec<f64>, Vec<f64>) = (Vec::with_capacity(3 * n), Vec::with_capacity(9 * n));
    let (mut s0, mut red, mut ang, mut gl): (Vec<f64>, Vec<i64>, Vec<f64>, Vec<bool>) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for (i, r) in results.into_iter().enumerate() {
        let r = r.map_err(|e| indexed_task_error(py, e, i))?;
        pts.extend(r.point_in_object.iter());
        covs.extend((0..9).map(|k| r.covariance[(k / 3, k % 3)]));
        s0.push(r.sigma0.unwrap_or(f64::NAN)); // NaN marks r = 0 (no estimate); Python masks it
        red.push(r.redundancy);
        ang.push(unit.from_rad(r.angle));
        gl.push(r.glancing);
    }
    let shape = |e: numpy::ndarray::ShapeError| input_error(py, e.to_string());
    let d = PyDict::new(py);
    d.set_item(
        "points",
        Array2::from_shape_vec((n, 3), pts).map_err(shape)?.into_pyarray(py),
    )?;
    d.set_item(
        "covariances",
        Array3::from_shape_vec((n, 3, 3), covs).map_err(shape)?.into_pyarray(py),
    )?;
    d.set_item("sigma0", Array1::from(s0).into_pyarray(py))?;
    d.set_item("redundancy", Array1::from(red).into_pyarray(py))?;
    d.set_item("angle", Array1::from(ang).into_pyarray(py))?;
    d.set_item("glancing", Array1::from(gl).into_pyarray(py))?;
    Ok(d)
}

/// Items `0..n` computed by `run` in chunks, the GIL released during each
/// and Ctrl-C honoured between them (a chunk takes well under a second),
/// results in order.
fn in_chunks<T: Send>(
    py: Python<'_>,
    n: usize,
    run: impl Fn(std::ops::Range<usize>) -> Vec<T> + Sync,
) -> PyResult<Vec<T>> {
    const CHUNK: usize = 1 << 14;
    let mut out = Vec::with_capacity(n);
    let mut at = 0;
    while at < n {
        let r = at..(at + CHUNK).min(n);
        at = r.end;
        out.extend(py.detach(|| run(r)));
        py.check_signals()?;
    }
    Ok(out)
}

/// The number of items that indices `0..n` name, checked against the rows
/// before it sizes anything: each of `n` items needs `least` rows, so an
/// index beyond the rows (2**40 for 8 rows) is an error, never an
/// allocation of 2**40 results.
fn dense_count(py: Python<'_>, index: &[i64], what: &str, items: &str, least: usize) -> PyResult<usize> {
    let Some((row, &max)) = index.iter().enumerate().max_by_key(|&(_, v)| *v) else {
        return Ok(0);
    };
    let min = index.iter().copied().min().unwrap_or(0);
    if min < 0 {
        return Err(input_error(py, format!("{what}: negative index {min}")));
    }
    let rows = index.len();
    match usize::try_from(max) {
        Ok(n) if n < rows => Ok(n + 1),
        _ => Err(input_error(
            py,
            format!(
                "{what}[{row}] = {max}: the {items} are numbered 0..n-1, each with {least} or more rows, \
                 and there are {rows} rows"
            ),
        )),
    }
}

/// Exterior orientations of many photos at once (fixed interior
/// orientation, fixed-size path); returns a dict (see `colinear.resect_many`).
#[pyfunction]
fn resect_many<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    xy: PyReadonlyArray2<'py, f64>,
    photo_index: PyReadonlyArray1<'py, i64>,
    io: PyReadonlyArray1<'py, f64>,
    sigma: f64,
    unit: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let x = flat::<3>(py, &points, "points_in_object")?;
    let q = flat::<2>(py, &xy, "xy_in_photo")?;
    let ph = photo_index.as_slice()?;
    if x.len() / 3 != q.len() / 2 || ph.len() != q.len() / 2 {
        return Err(input_error(
            py,
            "points_in_object, xy_in_photo and photo_index must have the same length".into(),
        ));
    }
    let cam = camera(py, io.as_slice()?)?;
    let unit = parse_unit(py, unit)?;
    let m = dense_count(py, ph, "photo_index", "photos", 3)?;
    // Points grouped by photo: read in place when the rows already come
    // photo by photo (the usual layout), else gathered once. No allocation
    // per photo either way (indices are checked non-negative by dense_count).
    let photo_of: Vec<usize> = ph.iter().map(|&p| p as usize).collect();
    let colinear_photogrammetry::tasks::Groups { start, order: grouped } =
        colinear_photogrammetry::tasks::group_rows(&photo_of, m);
    // Non-finite input named by the caller's row (the core would name the
    // point's place within its photo).
    if let Some(i) = (0..ph.len()).find(|&i| {
        !x[3 * i..3 * i + 3]
            .iter()
            .chain(&q[2 * i..2 * i + 2])
            .all(|v| v.is_finite())
    }) {
        return Err(row_error(
            py,
            format!("row {i} (photo {}): coordinates not finite", ph[i]),
            ph[i],
            i,
        ));
    }
    let sorted = ph.windows(2).all(|w| w[0] <= w[1]);
    let gathered: (Vec<Vector3>, Vec<Vector2<f64>>);
    // order[k]: the caller's row of the k-th point in photo order.
    let mut order = Vec::new();
    let (xs, qs): (&[Vector3], &[Vector2<f64>]) = if sorted {
        (bytemuck::cast_slice(x), bytemuck::cast_slice(q))
    } else {
        order = grouped;
        gathered = (
            order
                .iter()
                .map(|&i| Vector3::new(x[3 * i], x[3 * i + 1], x[3 * i + 2]))
                .collect(),
            order.iter().map(|&i| Vector2::new(q[2 * i], q[2 * i + 1])).collect(),
        );
        (&gathered.0, &gathered.1)
    };
    let inputs: Vec<ResectionInput<'_>> = start
        .windows(2)
        .map(|w| ResectionInput {
            camera: &cam,
            points: &xs[w[0]..w[1]],
            xy: &qs[w[0]..w[1]],
        })
        .collect();
    let results = in_chunks(py, inputs.len(), |r| resect_exterior_batch(&inputs[r], sigma))?;
    let k = unit.from_rad(1.0);
    let (mut cen, mut rot, mut cov): (Vec<f64>, Vec<f64>, Vec<f64>) = (
        Vec::with_capacity(3 * m),
        Vec::with_capacity(3 * m),
        Vec::with_capacity(36 * m),
    );
    let (mut s0, mut red, mut its): (Vec<f64>, Vec<i64>, Vec<i64>) =
        (Vec::with_capacity(m), Vec::with_capacity(m), Vec::with_capacity(m));
    // Per observation, in the caller's row order.
    let rows = ph.len();
    let (mut res, mut rn, mut ws) = (vec![0.0; 2 * rows], vec![0.0; 2 * rows], vec![0.0; 2 * rows]);
    for (i, r) in results.into_iter().enumerate() {
        let r = r.map_err(|e| indexed_task_error(py, e, i))?;
        for (k, ((v, q), w)) in r.residuals.iter().zip(&r.redundancy_numbers).zip(&r.w).enumerate() {
            let row = if sorted { start[i] + k } else { order[start[i] + k] };
            res[2 * row..2 * row + 2].copy_from_slice(v.as_slice());
            rn[2 * row..2 * row + 2].copy_from_slice(q);
            // NaN marks an uncontrolled coordinate; Python masks it.
            ws[2 * row..2 * row + 2].copy_from_slice(&w.map(|w| w.unwrap_or(f64::NAN)));
        }
        cen.extend(r.eo.centre_in_object.iter());
        rot.extend(r.opk.iter().map(|&v| unit.from_rad(v)));
        // [X0, Y0, Z0, ω, φ, κ] as `resect` orders it, angles in the caller's unit.
        const ORDER: [usize; 6] = [3, 4, 5, 0, 1, 2];
        let f = |a: usize| if a < 3 { k } else { 1.0 };
        cov.extend((0..36).map(|e| {
            let (i, j) = (ORDER[e / 6], ORDER[e % 6]);
            r.covariance[(i, j)] * f(i) * f(j)
        }));
        s0.push(r.sigma0.unwrap_or(f64::NAN)); // NaN marks r = 0 (no estimate); Python masks it
        red.push(r.redundancy);
        its.push(r.iterations as i64);
    }
    let shape = |e: numpy::ndarray::ShapeError| input_error(py, e.to_string());
    let d = PyDict::new(py);
    d.set_item(
        "centres",
        Array2::from_shape_vec((m, 3), cen).map_err(shape)?.into_pyarray(py),
    )?;
    d.set_item(
        "rotations",
        Array2::from_shape_vec((m, 3), rot).map_err(shape)?.into_pyarray(py),
    )?;
    d.set_item(
        "covariances",
        Array3::from_shape_vec((m, 6, 6), cov).map_err(shape)?.into_pyarray(py),
    )?;
    d.set_item("sigma0", Array1::from(s0).into_pyarray(py))?;
    d.set_item("redundancy", Array1::from(red).into_pyarray(py))?;
    d.set_item("iterations", Array1::from(its).into_pyarray(py))?;
    for (name, v) in [("residuals", res), ("redundancy_numbers", rn), ("w", ws)] {
        d.set_item(
            name,
            Array2::from_shape_vec((rows, 2), v).map_err(shape)?.into_pyarray(py),
        )?;
    }
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(resect_many, m)?)?;
    m.add_function(wrap_pyfunction!(intersect_many, m)?)?;
    m.add_function(wrap_pyfunction!(resect_photo, m)?)?;
    m.add_function(wrap_pyfunction!(intersect_point, m)?)?;
    m.add_function(wrap_pyfunction!(monoplot_points, m)?)?;
    Ok(())
}
