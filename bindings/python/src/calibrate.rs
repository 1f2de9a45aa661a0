//! Mirror of `colinear_photogrammetry::tasks::calibrate`: an OpenCV camera
//! from a planar target, with the results model the Python `Result` wraps.

use crate::block::model_to_python;
use crate::errors::input_error;
use crate::signals::watching_signals;
use crate::tasks::task_error;
use colinear_formats::results::{results_model, Layout};
use colinear_formats::{Project, ProjectSettings};
use colinear_geometry::{AngleUnit, OpenCvCamera, RotationKind, Vector2, Vector3};
use colinear_lsq::Interrupt;
use colinear_photogrammetry::adjust::ResidualFrame;
use colinear_photogrammetry::camera_convert::ImageFormat;
use colinear_photogrammetry::tasks::calibrate::{calibrate as run, CalibratedModel, CalibrationSettings, Mark};
use colinear_photogrammetry::{PhotoId, PointId};
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// One view: id, rvec, tvec.
type View = (String, [f64; 3], [f64; 3]);

/// (results model, camera values, start values (in the model estimated),
/// the camera in OpenCV's terms, that conversion's largest residual, views,
/// RMS px).
type Calibrated = (Py<PyAny>, Vec<f64>, Vec<f64>, Vec<f64>, f64, Vec<View>, f64);

/// Calibrates: target ids and (n, 3) coordinates, marks as photo and
/// point ids with (m, 2) pixels and optional (m,) sigmas, the unknowns'
/// names, the aspect tie, an optional start camera (17 values) and the
/// sigma of marks without one.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (target_ids, target, photos, points, uv, sigma, estimate, fix_aspect_ratio, start, default_sigma, photogrammetric))]
fn calibrate(
    py: Python<'_>,
    target_ids: Vec<String>,
    target: PyReadonlyArray2<'_, f64>,
    photos: Vec<String>,
    points: Vec<String>,
    uv: PyReadonlyArray2<'_, f64>,
    sigma: Option<PyReadonlyArray1<'_, f64>>,
    estimate: Vec<String>,
    fix_aspect_ratio: bool,
    start: Option<PyReadonlyArray1<'_, f64>>,
    default_sigma: f64,
    photogrammetric: Option<(f64, f64, f64)>,
) -> PyResult<Calibrated> {
    let (t, u) = (target.as_array(), uv.as_array());
    if t.shape() != [target_ids.len(), 3] {
        return Err(input_error(
            py,
            format!("target must have shape ({}, 3)", target_ids.len()),
        ));
    }
    if u.shape() != [photos.len(), 2] || points.len() != photos.len() {
        return Err(input_error(
            py,
            "marks: photo, point and (x, y) must have one row each".into(),
        ));
    }
    let sigmas = sigma.map(|s| s.as_array().to_vec());
    if sigmas.as_ref().is_some_and(|s| s.len() != photos.len()) {
        return Err(input_error(py, "marks: sigma must have one value per mark".into()));
    }
    let target: Vec<(PointId, Vector3)> = target_ids
        .into_iter()
        .enumerate()
        .map(|(i, id)| (PointId(id), Vector3::new(t[(i, 0)], t[(i, 1)], t[(i, 2)])))
        .collect();
    let marks: Vec<Mark> = photos
        .into_iter()
        .zip(points)
        .enumerate()
        .map(|(i, (ph, pt))| Mark {
            photo: PhotoId(ph),
            point: PointId(pt),
            uv: Vector2::new(u[(i, 0)], u[(i, 1)]),
            sigma: sigmas.as_ref().map(|s| s[i]),
        })
        .collect();
    let start = match start {
        None => None,
        Some(s) => {
            let v: Vec<f64> = s.as_array().to_vec();
            let a: [f64; 17] = v
                .try_into()
                .map_err(|_| input_error(py, "start must be an OpenCvCamera".into()))?;
            Some(OpenCvCamera::from_values(&a).map_err(|e| input_error(py, format!("start: {e}")))?)
        }
    };
    // Ctrl-C raises KeyboardInterrupt at once and stops the adjustment at
    // its next iteration or phase, as Block.adjust does.
    let stop = Arc::new(AtomicBool::new(false));
    let asked = Arc::clone(&stop);
    let model = match photogrammetric {
        None => CalibratedModel::OpenCv,
        Some((width, height, pixel_size)) => CalibratedModel::Photogrammetric(ImageFormat {
            width,
            height,
            pixel_size,
        }),
    };
    let mut settings = CalibrationSettings {
        model,
        estimate,
        start,
        fix_aspect_ratio,
        sigma_px: default_sigma,
        ..CalibrationSettings::default()
    };
    settings.adjustment.options.interrupt = Some(Interrupt(Arc::new(move || asked.load(Ordering::Relaxed))));
    let r = watching_signals(py, Some(stop), move || {
        run(&target, &marks, &settings).map(|c| {
            let views: Vec<View> = c
                .views
                .iter()
                .map(|v| (v.photo.to_string(), v.rvec.into(), v.tvec.into()))
                .collect();
            let (camera, start, rms) = (c.camera.values(), c.start.values(), c.rms_px);
            let (opencv, residual) = (c.opencv.values().to_vec(), c.opencv_residual_px);
            let project = Project {
                path: "calibration".into(),
                settings: ProjectSettings {
                    angle_unit: AngleUnit::Rad,
                    rotation: RotationKind::Opk,
                    photo_sigma: None,
                    residual_frame: ResidualFrame::Measured,
                    crs: None,
                },
                block: c.block,
                frame: None,
            };
            let results = results_model(&project, &c.adjustment, Layout::Inline);
            (results, camera, start, opencv, residual, views, rms)
        })
    })?;
    let (results, camera, start, opencv, residual, views, rms) = r.map_err(|e| task_error(py, e))?;
    Ok((
        model_to_python(py, &results)?,
        camera,
        start,
        opencv,
        residual,
        views,
        rms,
    ))
}

/// Registers the function.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    Ok(())
}
