//! Mirror of `colinear_geometry::opencv` and
//! `colinear_photogrammetry::camera_convert`: OpenCV's camera model and the
//! conversion between it and the photogrammetric camera.

use crate::errors::{class, geometry_error, input_error, raise};
use crate::geometry::interior;
use colinear_geometry::opencv::OpenCvCamera;
use colinear_geometry::Vector3;
use colinear_photogrammetry::camera_convert::{
    opencv_from_photogrammetric, photogrammetric_from_opencv, ConvertError, Converted, ImageFormat,
};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

fn opencv(py: Python<'_>, v: &[f64]) -> PyResult<OpenCvCamera> {
    let v: [f64; 17] = v.try_into().map_err(|_| {
        input_error(
            py,
            format!(
                "an OpenCV camera takes 17 values (fx, fy, cx, cy, skew, k1..k6, p1, p2, s1..s4), got {}",
                v.len()
            ),
        )
    })?;
    OpenCvCamera::from_values(&v).map_err(|e| geometry_error(py, &e, None))
}

fn format(f: (f64, f64, f64)) -> ImageFormat {
    ImageFormat {
        width: f.0,
        height: f.1,
        pixel_size: f.2,
    }
}

fn convert_error(py: Python<'_>, e: ConvertError) -> PyErr {
    match e {
        ConvertError::Format { .. } => input_error(py, e.to_string()),
        ConvertError::Geometry(g) => geometry_error(py, &g, None),
        ConvertError::Singular => raise::<class::NotSolvableError>(py, e.to_string(), &[]),
        ConvertError::NotConverged(_) => raise::<class::NotConvergedError>(py, e.to_string(), &[]),
    }
}

type Report = (Vec<f64>, bool, f64, f64);

fn report<T>(c: Converted<T>, values: impl Fn(&T) -> Vec<f64>) -> Report {
    (values(&c.camera), c.exact, c.max_residual_px, c.rms_residual_px)
}

/// Pixels (N, 2) of points (N, 3) of the OpenCV camera frame.
#[pyfunction]
fn opencv_project<'py>(
    py: Python<'py>,
    camera: PyReadonlyArray1<'py, f64>,
    points: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let cam = opencv(py, camera.as_slice()?)?;
    if points.shape()[1] != 3 {
        return Err(input_error(
            py,
            format!("points must have shape (N, 3), got {:?}", points.shape()),
        ));
    }
    let p = points
        .as_slice()
        .map_err(|_| input_error(py, "points must be C-contiguous".into()))?;
    let n = p.len() / 3;
    let out: Result<Vec<f64>, (usize, colinear_geometry::GeometryError)> = py.detach(|| {
        let mut out = Vec::with_capacity(2 * n);
        for i in 0..n {
            let (uv, _) = cam
                .project(&Vector3::new(p[3 * i], p[3 * i + 1], p[3 * i + 2]))
                .map_err(|e| (i, e))?;
            out.extend([uv.x, uv.y]);
        }
        Ok(out)
    });
    let out = out.map_err(|(i, e)| geometry_error(py, &e, Some(i)))?;
    Ok(Array2::from_shape_vec((n, 2), out)
        .map_err(|e| input_error(py, e.to_string()))?
        .into_pyarray(py))
}

/// The OpenCV camera (17 values) of a photogrammetric one (11 values), with
/// whether it is exact and the largest and RMS residual in pixels.
#[pyfunction]
fn opencv_from_camera(py: Python<'_>, io: PyReadonlyArray1<'_, f64>, fmt: (f64, f64, f64)) -> PyResult<Report> {
    let io = interior(py, io.as_slice()?)?;
    let f = format(fmt);
    let c = py
        .detach(|| opencv_from_photogrammetric(&io, &f))
        .map_err(|e| convert_error(py, e))?;
    Ok(report(c, |cam| cam.values().to_vec()))
}

/// The photogrammetric camera (11 values) of an OpenCV one (17 values).
#[pyfunction]
fn camera_from_opencv(py: Python<'_>, camera: PyReadonlyArray1<'_, f64>, fmt: (f64, f64, f64)) -> PyResult<Report> {
    let cam = opencv(py, camera.as_slice()?)?;
    let f = format(fmt);
    let c = py
        .detach(|| photogrammetric_from_opencv(&cam, &f))
        .map_err(|e| convert_error(py, e))?;
    Ok(report(c, |io| {
        let mut v = vec![io.c, io.x0, io.y0];
        v.extend(io.distortion.to_array());
        v
    }))
}

/// id, the 17 values of an OpenCV camera, width, height.
type CameraRow = (String, Vec<f64>, f64, f64);

/// The cameras of an OpenCV calibration (.yml/.yaml/.json) or COLMAP's
/// cameras.txt: (id, 17 values, width, height) each.
#[pyfunction]
fn read_camera_file(py: Python<'_>, path: &str) -> PyResult<Vec<CameraRow>> {
    use colinear_formats::camera_files::{read_colmap_cameras, read_opencv_storage};
    let p = std::path::Path::new(path);
    let ext = p.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    let records = match ext.as_deref() {
        Some("yml" | "yaml" | "json") => read_opencv_storage(p).map(|r| vec![r]),
        Some("txt") => read_colmap_cameras(p),
        _ => {
            return Err(input_error(
                py,
                format!("{path}: unknown camera file (expected an OpenCV .yml/.yaml/.json or COLMAP's cameras.txt)"),
            ))
        }
    }
    .map_err(|e| input_error(py, e.to_string()))?;
    Ok(records
        .into_iter()
        .map(|r| (r.id, r.camera.values().to_vec(), r.width, r.height))
        .collect())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_camera_file, m)?)?;
    m.add_function(wrap_pyfunction!(opencv_project, m)?)?;
    m.add_function(wrap_pyfunction!(opencv_from_camera, m)?)?;
    m.add_function(wrap_pyfunction!(camera_from_opencv, m)?)?;
    Ok(())
}
