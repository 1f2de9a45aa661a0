//! Calibration of an OpenCV camera from a planar target (a chessboard),
//! as `cv2.calibrateCamera` is used: the target's corners on the plane
//! Z = 0 of the object frame, seen from a few tilted views.

use super::{Rng, Synthetic, Truth};
use crate::{
    Camera, CameraId, ExteriorOrientation, ImageBlock, ImageObservation, ObjectPoint, ObservationPrecision, Photo,
    PhotoId, PointId, PointRole, Treatment,
};
use colinear_geometry::collinearity::point_in_photo_space;
use colinear_geometry::{CameraModel, OpenCvCamera, RotationMatrix, Vector2, Vector3};

/// How to make a planar-target calibration.
#[derive(Debug, Clone)]
pub struct PlanarTargetConfig {
    /// The true camera.
    pub camera: OpenCvCamera,
    /// Image width and height, pixels.
    pub size: (f64, f64),
    /// Number of views.
    pub views: usize,
    /// Corners per row and per column.
    pub corners: (usize, usize),
    /// Corner spacing (object units, metres).
    pub spacing: f64,
    /// Which camera parameters are unknowns (names of the OpenCV model).
    pub estimate: Vec<&'static str>,
    /// Pixel sigma of the marks.
    pub sigma_px: f64,
}

impl Default for PlanarTargetConfig {
    fn default() -> Self {
        let mut v = [0.0; 17];
        v[..4].copy_from_slice(&[1500.0, 1500.0, 639.5, 479.5]);
        v[5] = -0.21;
        v[6] = 0.08;
        v[11] = 6e-4;
        v[12] = -4e-4;
        PlanarTargetConfig {
            camera: OpenCvCamera::from_values(&v).expect("the default camera is valid"),
            size: (1280.0, 960.0),
            views: 12,
            corners: (9, 6),
            spacing: 0.03,
            estimate: vec!["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"],
            sigma_px: 0.2,
        }
    }
}

/// The views from 0.45..0.65 m, tilted 15..40° off the target's normal in
/// every direction and rolled ±20°, each seeing all corners inside its
/// image; the photos carry no orientation (the adjustment approximates
/// them) and the camera starts as a pinhole with fx, fy 3 % long and the
/// principal point at the image centre, where those are unknowns.
pub fn planar_target(
    cfg: &PlanarTargetConfig,
    seed: u64,
) -> Result<(Synthetic, OpenCvCamera), crate::PhotogrammetryError> {
    let mut rng = Rng::new(seed);
    let mut block = ImageBlock::new();
    let names = colinear_geometry::CameraModelKind::OpenCv.parameter_names();
    let treatment: Vec<Treatment> = names
        .iter()
        .map(|n| {
            if cfg.estimate.contains(n) {
                Treatment::Free
            } else {
                Treatment::Fixed
            }
        })
        .collect();
    // The start: the true camera with the unknowns moved (fields set from
    // a valid camera: fx, fy stay > 0).
    let mut start = cfg.camera;
    let free = |n: &str| cfg.estimate.contains(&n);
    if free("fx") {
        start.fx *= 1.03;
    }
    if free("fy") {
        start.fy *= 1.03;
    }
    if free("cx") {
        start.cx = 0.5 * cfg.size.0 - 0.5;
    }
    if free("cy") {
        start.cy = 0.5 * cfg.size.1 - 0.5;
    }
    if free("skew") {
        start.skew = 0.0;
    }
    for (i, k) in start.k.iter_mut().enumerate() {
        if free(names[5 + i]) {
            *k = 0.0;
        }
    }
    for (i, p) in start.p.iter_mut().enumerate() {
        if free(names[11 + i]) {
            *p = 0.0;
        }
    }
    for (i, s) in start.s.iter_mut().enumerate() {
        if free(names[13 + i]) {
            *s = 0.0;
        }
    }
    let id = CameraId("phone".into());
    block.add_camera(Camera {
        id: id.clone(),
        model: CameraModel::OpenCv(start),
        treatment,
    })?;
    let (nx, ny) = cfg.corners;
    let mut points = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let x = Vector3::new(i as f64 * cfg.spacing, j as f64 * cfg.spacing, 0.0);
            block.add_point(ObjectPoint {
                id: PointId(format!("c{}", points.len())),
                point_in_object: Some(x),
                role: PointRole::Control,
                sigma: None,
            })?;
            points.push(x);
        }
    }
    let centre = Vector3::new((nx - 1) as f64, (ny - 1) as f64, 0.0) * (0.5 * cfg.spacing);
    let mut truth = Vec::with_capacity(cfg.views);
    let truth_model = CameraModel::OpenCv(cfg.camera);
    let mut k = 0;
    for _ in 0..20 * cfg.views.max(1) {
        if truth.len() == cfg.views {
            break;
        }
        let tilt = rng.range(15.0, 40.0).to_radians();
        let azimuth = rng.range(0.0, std::f64::consts::TAU);
        let dist = rng.range(0.45, 0.65);
        let back = Vector3::new(tilt.sin() * azimuth.cos(), tilt.sin() * azimuth.sin(), tilt.cos());
        let aim = centre + Vector3::new(rng.range(-0.02, 0.02), rng.range(-0.02, 0.02), 0.0);
        let c = aim + back * dist;
        // Photo z points back to the centre; x along the target's x, rolled.
        let z = back;
        let roll = rng.range(-20.0, 20.0).to_radians();
        let x0 = (Vector3::x() - z * z.x).normalize();
        let y0 = z.cross(&x0);
        let x = x0 * roll.cos() + y0 * roll.sin();
        let y = z.cross(&x);
        let r = colinear_geometry::Matrix3::from_columns(&[x, y, z]);
        let Ok(rot) = RotationMatrix::new(r) else { continue };
        let eo = ExteriorOrientation {
            centre_in_object: c,
            object_from_photo: rot,
        };
        let mut marks = Vec::with_capacity(points.len());
        for p in &points {
            let q = point_in_photo_space(rot.as_matrix(), &c, p);
            match truth_model.project_photo_space(&q) {
                Ok(uv) if uv.x >= 0.0 && uv.y >= 0.0 && uv.x <= cfg.size.0 - 1.0 && uv.y <= cfg.size.1 - 1.0 => {
                    marks.push(uv)
                }
                _ => break,
            }
        }
        if marks.len() < points.len() {
            continue;
        }
        let photo = PhotoId(format!("view{k:02}"));
        k += 1;
        block.add_photo(Photo {
            id: photo.clone(),
            camera: id.clone(),
            orientation: None,
            fixed: Vec::new(),
            prior: None,
        })?;
        for (i, uv) in marks.into_iter().enumerate() {
            let noise = Vector2::new(rng.normal(), rng.normal()) * cfg.sigma_px;
            block.add_observation(ImageObservation {
                photo: photo.clone(),
                point: PointId(format!("c{i}")),
                xy_in_photo: uv + noise,
                precision: ObservationPrecision::Sigma(cfg.sigma_px),
            })?;
        }
        truth.push(eo);
    }
    Ok((
        Synthetic {
            block,
            truth: Truth {
                photos: truth,
                points,
                cameras: Vec::new(),
            },
        },
        cfg.camera,
    ))
}
