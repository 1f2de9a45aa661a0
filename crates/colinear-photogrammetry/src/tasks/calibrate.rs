//! Calibration of an OpenCV camera from a planar target, the task
//! `cv2.calibrateCamera` performs: Zhang's closed form from the views'
//! homographies starts the camera, the homographies' resections start the
//! views, and the rigorous bundle (target fixed, photos and camera unknown)
//! gives the camera with its full statistics. The results speak OpenCV's
//! terms too: the camera matrix, `distCoeffs`, `rvec, tvec` per view and
//! the RMS reprojection error in pixels.

use super::TaskError;
use crate::adjust::{adjust, Adjustment, AdjustmentSettings};
use crate::camera_convert::{
    opencv_from_photogrammetric, photogrammetric_from_opencv, relabelled_photogrammetric, ImageFormat,
};
use crate::{
    Camera, CameraId, ImageBlock, ImageObservation, ObjectPoint, ObservationPrecision, Photo, PhotoId, PointId,
    PointRole, Treatment,
};
use colinear_geometry::estimate::{flatness, plane_to_image_homography, zhang_camera_matrix, EstimateError};
use colinear_geometry::{
    AngleAxis, CameraModel, CameraModelKind, Matrix3, OpenCvCamera, Rotation, RotationMatrix, Vector2, Vector3,
};
use std::collections::HashMap;

/// The parameters `cv2.calibrateCamera` estimates by default.
pub const OPENCV_DEFAULT_ESTIMATE: [&str; 9] = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"];

/// The same for the photogrammetric camera: all of it.
pub const PHOTOGRAMMETRIC_DEFAULT_ESTIMATE: [&str; 8] = ["c", "x0", "y0", "k1", "k2", "k3", "p1", "p2"];

/// Target points farther off their plane than this fraction of the
/// target's extent are no planar target.
pub const PLANAR_TARGET_FLATNESS: f64 = 1e-6;

/// One mark: a target point measured in a view (pixels, OpenCV's origin).
#[derive(Debug, Clone, PartialEq)]
pub struct Mark {
    /// The view.
    pub photo: PhotoId,
    /// The target point.
    pub point: PointId,
    /// Its pixel, u right, v down, from the centre of the top-left pixel.
    pub uv: Vector2<f64>,
    /// Its own sigma (pixels); `None`: the settings' `sigma_px`.
    pub sigma: Option<f64>,
}

/// The camera a calibration estimates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CalibratedModel {
    /// OpenCV's, in pixels.
    OpenCv,
    /// The photogrammetric camera (c, x0, y0, k1..p2 in photo units) over
    /// this format: the marks become photo coordinates (origin at the image
    /// centre, y up) and their sigmas are times the pixel size.
    Photogrammetric(ImageFormat),
}

/// What the calibration estimates and how it weighs the marks.
#[derive(Debug, Clone)]
pub struct CalibrationSettings {
    /// The camera estimated [OpenCV's].
    pub model: CalibratedModel,
    /// The parameters that are unknowns, by the model's names (the rest
    /// held at the start camera's values): [`OPENCV_DEFAULT_ESTIMATE`] by
    /// default; [`PHOTOGRAMMETRIC_DEFAULT_ESTIMATE`] is the photogrammetric
    /// camera's.
    pub estimate: Vec<String>,
    /// A start camera (OpenCV's `CALIB_USE_INTRINSIC_GUESS`); `None`: from
    /// Zhang's closed form, without distortion.
    pub start: Option<OpenCvCamera>,
    /// OpenCV's `CALIB_FIX_ASPECT_RATIO`: fy moves with fx at the start's
    /// ratio (Zhang's start then has fy = fx).
    pub fix_aspect_ratio: bool,
    /// The sigma of marks that give none, pixels [1].
    pub sigma_px: f64,
    /// The adjustment's settings (iterations, significance levels).
    pub adjustment: AdjustmentSettings,
}

impl Default for CalibrationSettings {
    fn default() -> Self {
        CalibrationSettings {
            model: CalibratedModel::OpenCv,
            estimate: OPENCV_DEFAULT_ESTIMATE.iter().map(|s| s.to_string()).collect(),
            start: None,
            fix_aspect_ratio: false,
            sigma_px: 1.0,
            adjustment: AdjustmentSettings::default(),
        }
    }
}

/// One view in OpenCV's terms: `x_cv = R(rvec) X + tvec`, X in the target's
/// frame.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationView {
    /// The view.
    pub photo: PhotoId,
    /// The rotation vector of `R_cv = diag(1, −1, −1) Rᵀ` (radians).
    pub rvec: Vector3,
    /// `tvec = −R_cv X0` (target units).
    pub tvec: Vector3,
}

/// A calibration: the block it adjusted, Zhang's start, the adjustment, and
/// the camera and views in OpenCV's terms.
pub struct Calibration {
    /// The block: the camera (start values), the views, the target as fixed
    /// control, the marks.
    pub block: ImageBlock,
    /// The start camera (Zhang's, or the one given), in the model estimated.
    pub start: CameraModel,
    /// The rigorous adjustment.
    pub adjustment: Adjustment,
    /// The adjusted camera, in the model estimated.
    pub camera: CameraModel,
    /// It in OpenCV's terms: itself, or the photogrammetric camera
    /// converted over its format (`camera_convert`).
    pub opencv: OpenCvCamera,
    /// The largest residual of that conversion, pixels (0: the same).
    pub opencv_residual_px: f64,
    /// Per view, in the block's order.
    pub views: Vec<CalibrationView>,
    /// `sqrt(Σ |uv − uv_measured|² / marks)`: OpenCV's RMS reprojection
    /// error (pixels).
    pub rms_px: f64,
}

impl std::fmt::Debug for Calibration {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Calibration")
            .field("start", &self.start)
            .field("camera", &self.camera)
            .field("opencv", &self.opencv)
            .field("views", &self.views)
            .field("rms_px", &self.rms_px)
            .finish_non_exhaustive()
    }
}

/// A view's marks: (target point index, pixel).
type ViewMarks = Vec<(usize, Vector2<f64>)>;

/// The id of the camera a calibration block holds.
pub const CALIBRATED_CAMERA: &str = "calibrated";

/// The calibration block: the target's points as fixed control, one photo
/// per view (in the order of the marks), their marks, and the camera
/// started by Zhang's closed form over the views' homographies (skew zero
/// unless estimated), distortion zero — or `settings.start`.
pub fn calibration_block(
    target: &[(PointId, Vector3)],
    marks: &[Mark],
    settings: &CalibrationSettings,
) -> Result<(ImageBlock, CameraModel), TaskError> {
    let kind = match settings.model {
        CalibratedModel::OpenCv => CameraModelKind::OpenCv,
        CalibratedModel::Photogrammetric(_) => CameraModelKind::Photogrammetric,
    };
    let names = kind.parameter_names();
    for n in &settings.estimate {
        if !names.contains(&n.as_str()) {
            return Err(TaskError::UnknownParameter {
                name: n.clone(),
                model: kind.name(),
            });
        }
    }
    let estimated = |n: &str| settings.estimate.iter().any(|e| e == n);
    if settings.fix_aspect_ratio && (kind != CameraModelKind::OpenCv || !estimated("fx") || estimated("fy")) {
        return Err(TaskError::AspectRatio);
    }
    if !(settings.sigma_px.is_finite() && settings.sigma_px > 0.0) {
        return Err(TaskError::MarkSigma(settings.sigma_px));
    }
    let points: Vec<Vector3> = target.iter().map(|t| t.1).collect();
    for (i, p) in points.iter().enumerate() {
        if !p.iter().all(|v| v.is_finite()) {
            return Err(TaskError::BadValue {
                item: "target point",
                index: i,
                source: colinear_geometry::GeometryError::NonFinite {
                    what: "target coordinate",
                    value: p.iter().copied().find(|v| !v.is_finite()).unwrap_or(f64::NAN),
                },
            });
        }
    }
    if points.len() < 4 {
        return Err(TaskError::TooFewPoints {
            got: points.len(),
            needed: 4,
        });
    }
    let (off_plane, off_line) = flatness(&points).map_err(TaskError::NoApproximation)?;
    if off_plane > PLANAR_TARGET_FLATNESS {
        return Err(TaskError::TargetNotPlanar { flatness: off_plane });
    }
    if off_line < 1e-3 {
        return Err(TaskError::CollinearControl);
    }
    let frame = plane_frame(&points)?;
    let index: HashMap<&PointId, usize> = target.iter().enumerate().map(|(i, t)| (&t.0, i)).collect();
    // The views in the order of their first mark.
    let mut views: Vec<(PhotoId, ViewMarks)> = Vec::new();
    let mut view_of: HashMap<&PhotoId, usize> = HashMap::new();
    for m in marks {
        let Some(&q) = index.get(&m.point) else {
            return Err(TaskError::UnknownTargetPoint {
                photo: m.photo.clone(),
                point: m.point.clone(),
            });
        };
        let v = *view_of.entry(&m.photo).or_insert_with(|| {
            views.push((m.photo.clone(), Vec::new()));
            views.len() - 1
        });
        views[v].1.push((q, m.uv));
    }
    let start = match settings.start {
        Some(s) => s,
        None => {
            let needed = if estimated("skew") { 3 } else { 2 };
            if views.len() < needed {
                return Err(TaskError::TooFewViews {
                    got: views.len(),
                    needed,
                });
            }
            let mut hs = Vec::with_capacity(views.len());
            for (photo, obs) in &views {
                let plane: Vec<Vector2<f64>> = obs.iter().map(|(q, _)| frame.coordinates(&points[*q])).collect();
                let px: Vec<Vector2<f64>> = obs.iter().map(|(_, uv)| *uv).collect();
                let h = plane_to_image_homography(&plane, &px).map_err(|source| TaskError::View {
                    photo: photo.clone(),
                    source,
                })?;
                hs.push(h);
            }
            let skew_free = settings.estimate.iter().any(|n| n == "skew");
            let k = zhang_camera_matrix(&hs, !skew_free).map_err(TaskError::NoApproximation)?;
            // With the aspect fixed, fy = fx: OpenCV's start too.
            let fy = if settings.fix_aspect_ratio {
                k[(0, 0)]
            } else {
                k[(1, 1)]
            };
            let mut pinhole = OpenCvCamera::pinhole(k[(0, 0)], fy, k[(0, 2)], k[(1, 2)])?;
            // Finite: Zhang's matrix is checked.
            pinhole.skew = k[(0, 1)];
            pinhole
        }
    };
    // The start in the model estimated, and the marks in its units.
    let (start, format) = match settings.model {
        CalibratedModel::OpenCv => (CameraModel::OpenCv(start), None),
        CalibratedModel::Photogrammetric(f) => {
            let mut io = if settings.start.is_some() {
                photogrammetric_from_opencv(&start, &f)
                    .map_err(|_| TaskError::Internal("the start camera does not convert"))?
                    .camera
            } else {
                // Zhang's pinhole relabelled.
                relabelled_photogrammetric(&start, &f).map_err(TaskError::Conversion)?
            };
            // fx ≠ fy and skew relabel to b1, b2: a start for them where
            // they are unknowns, else the camera has none.
            let d = &mut io.distortion;
            for (name, v) in [("b1", &mut d.b1), ("b2", &mut d.b2)] {
                if !estimated(name) {
                    *v = 0.0;
                }
            }
            (CameraModel::Photogrammetric(io), Some(f))
        }
    };
    let mut block = ImageBlock::new();
    let camera = CameraId(CALIBRATED_CAMERA.into());
    let internal = TaskError::Block;
    block
        .add_camera(Camera {
            id: camera.clone(),
            model: start,
            treatment: names
                .iter()
                .map(|n| {
                    if estimated(n) {
                        Treatment::Free
                    } else if *n == "fy" && settings.fix_aspect_ratio {
                        Treatment::Tied { leader: 0 }
                    } else {
                        Treatment::Fixed
                    }
                })
                .collect(),
        })
        .map_err(internal)?;
    for (id, x) in target {
        block
            .add_point(ObjectPoint {
                id: id.clone(),
                point_in_object: Some(*x),
                role: PointRole::Control,
                sigma: None,
            })
            .map_err(|e| TaskError::Target(Box::new(e)))?;
    }
    for (photo, _) in &views {
        block
            .add_photo(Photo {
                id: photo.clone(),
                camera: camera.clone(),
                orientation: None,
                fixed: Vec::new(),
                prior: None,
            })
            .map_err(internal)?;
    }
    for m in marks {
        let sigma = m.sigma.unwrap_or(settings.sigma_px);
        let (xy, sigma) = match format {
            None => (m.uv, sigma),
            Some(f) => (f.photo(&m.uv), sigma * f.pixel_size),
        };
        block
            .add_observation(ImageObservation {
                photo: m.photo.clone(),
                point: m.point.clone(),
                xy_in_photo: xy,
                precision: ObservationPrecision::Sigma(sigma),
            })
            .map_err(|e| TaskError::Target(Box::new(e)))?;
    }
    Ok((block, start))
}

/// Calibrates: [`calibration_block`], then the adjustment.
pub fn calibrate(
    target: &[(PointId, Vector3)],
    marks: &[Mark],
    settings: &CalibrationSettings,
) -> Result<Calibration, TaskError> {
    let (block, start) = calibration_block(target, marks, settings)?;
    let adjustment = adjust(&block, &settings.adjustment).map_err(TaskError::Adjust)?;
    calibration_of(block, start, adjustment, settings.model)
}

/// The OpenCV terms of an adjusted calibration block.
pub fn calibration_of(
    block: ImageBlock,
    start: CameraModel,
    adjustment: Adjustment,
    model: CalibratedModel,
) -> Result<Calibration, TaskError> {
    let cam = adjustment
        .cameras
        .first()
        .ok_or(TaskError::Internal("the adjustment returned no camera"))?;
    let camera = CameraModel::from_values(cam.model, &cam.values)?;
    // OpenCV's terms, and the pixel size that turns residuals into pixels.
    let (opencv, opencv_residual_px, pixel) = match (camera, model) {
        (CameraModel::OpenCv(cv), _) => (cv, 0.0, 1.0),
        (CameraModel::Photogrammetric(io), CalibratedModel::Photogrammetric(f)) => {
            let c = opencv_from_photogrammetric(&io, &f).map_err(TaskError::Conversion)?;
            (c.camera, c.max_residual_px, f.pixel_size)
        }
        (CameraModel::Photogrammetric(_), CalibratedModel::OpenCv) => {
            return Err(TaskError::Internal(
                "a photogrammetric camera from an OpenCV calibration",
            ));
        }
    };
    let flip = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    let mut views = Vec::with_capacity(adjustment.photos.len());
    for p in &adjustment.photos {
        let r = adjustment.rotation.matrix(&p.rotation)?;
        let r_cv = flip * r.transpose();
        let rvec = AngleAxis::try_from_matrix(RotationMatrix::new(r_cv)?.as_matrix())?.vector;
        views.push(CalibrationView {
            photo: p.id.clone(),
            rvec,
            tvec: -(r_cv * p.centre_in_object),
        });
    }
    let n = adjustment.observations.len().max(1);
    let sum: f64 = adjustment.observations.iter().map(|o| o.v.norm_squared()).sum();
    Ok(Calibration {
        block,
        start,
        camera,
        opencv,
        opencv_residual_px,
        views,
        rms_px: (sum / n as f64).sqrt() / pixel,
        adjustment,
    })
}

/// Orthonormal coordinates in the target's plane: its centroid and two
/// principal axes.
struct PlaneFrame {
    centroid: Vector3,
    e1: Vector3,
    e2: Vector3,
}

impl PlaneFrame {
    fn coordinates(&self, p: &Vector3) -> Vector2<f64> {
        let d = p - self.centroid;
        Vector2::new(d.dot(&self.e1), d.dot(&self.e2))
    }
}

fn plane_frame(points: &[Vector3]) -> Result<PlaneFrame, TaskError> {
    let centroid = points.iter().sum::<Vector3>() / points.len() as f64;
    let mut c = Matrix3::zeros();
    for p in points {
        c += (p - centroid) * (p - centroid).transpose();
    }
    let eig =
        colinear_geometry::linalg::symmetric_eigen(c).ok_or(TaskError::NoApproximation(EstimateError::NotFinite))?;
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    Ok(PlaneFrame {
        centroid,
        e1: eig.eigenvectors.column(idx[0]).into_owned(),
        e2: eig.eigenvectors.column(idx[1]).into_owned(),
    })
}
