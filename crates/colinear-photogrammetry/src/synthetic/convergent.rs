//! Convergent close-range networks (self-calibration).

use super::{add_points_and_observations, perturbed, Rng, Synthetic, Truth};
use crate::{
    Camera, CameraId, ExteriorOrientation, ImageBlock, ObjectPoint, OrientationState, Photo, PhotoId, PointId,
    PointRole, Treatment,
};
use colinear_geometry::{InteriorOrientation, RotationMatrix, Vector3};

/// How to make a convergent close-range network.
#[derive(Debug, Clone)]
pub struct ConvergentConfig {
    /// Number of photos on a ring around the target field.
    pub photos: usize,
    /// Number of targets (in a 3D field of 2 m × 2 m × 0.6 m).
    pub targets: usize,
    /// Interior orientation of the camera (with distortion).
    pub io: InteriorOrientation,
    /// Which camera parameters the block estimates.
    pub estimate: [bool; crate::CAMERA_PARAMETERS.len()],
    /// Photo-coordinate sigma (mm).
    pub sigma: f64,
    /// Noise scale.
    pub noise: f64,
    /// Number of fixed control points.
    pub control: usize,
}

impl Default for ConvergentConfig {
    fn default() -> Self {
        ConvergentConfig {
            photos: 8,
            targets: 40,
            io: InteriorOrientation {
                c: 24.0,
                x0: 0.05,
                y0: -0.03,
                distortion: colinear_geometry::BrownDistortion {
                    k1: -2e-4,
                    k2: 1e-7,
                    k3: 0.0,
                    p1: 1e-5,
                    p2: -2e-5,
                    ..Default::default()
                },
            },
            estimate: [false; crate::CAMERA_PARAMETERS.len()],
            sigma: 0.0005,
            noise: 1.0,
            control: 5,
        }
    }
}

/// Photos on a ring at 4 m, 30° above the field, rolled by ±90° alternately
/// (which separates the principal point from the orientation), looking at
/// the field's centre.
pub fn convergent(cfg: &ConvergentConfig, seed: u64) -> Synthetic {
    let mut rng = Rng::new(seed);
    let mut block = ImageBlock::new();
    let mut treatment = [Treatment::Fixed; crate::CAMERA_PARAMETERS.len()];
    for (t, e) in treatment.iter_mut().zip(cfg.estimate) {
        if e {
            *t = Treatment::Free;
        }
    }
    // The block starts from a distortion-free, slightly wrong camera when
    // the parameters are unknowns.
    let mut start = cfg.io;
    if cfg.estimate[0] {
        start.c *= 1.01;
    }
    if cfg.estimate[1] {
        start.x0 = 0.0;
    }
    if cfg.estimate[2] {
        start.y0 = 0.0;
    }
    let mut d = start.distortion.to_array();
    for (dk, &e) in d.iter_mut().zip(&cfg.estimate[3..]) {
        if e {
            *dk = 0.0;
        }
    }
    start.distortion = colinear_geometry::BrownDistortion::from_array(d);
    let _ = block.add_camera(Camera {
        id: CameraId("cam".into()),
        model: start.into(),
        treatment: treatment.to_vec(),
    });
    let mut truth = Truth {
        photos: Vec::new(),
        points: Vec::new(),
        cameras: vec![cfg.io],
    };
    for k in 0..cfg.photos {
        let az = 2.0 * std::f64::consts::PI * k as f64 / cfg.photos as f64;
        let centre = Vector3::new(4.0 * az.cos(), 4.0 * az.sin(), 2.3 + rng.range(-0.2, 0.2));
        let target = Vector3::new(rng.range(-0.1, 0.1), rng.range(-0.1, 0.1), 0.3);
        // Photo −z looks from the centre to the target; x roughly horizontal.
        let back = (centre - target).normalize();
        let x = Vector3::z().cross(&back).normalize();
        let y = back.cross(&x);
        let roll = if k % 2 == 0 { 0.0 } else { std::f64::consts::FRAC_PI_2 };
        let (s, c) = f64::sin_cos(roll + rng.range(-0.05, 0.05));
        let (xr, yr) = (x * c + y * s, -x * s + y * c);
        let r = colinear_geometry::Matrix3::from_columns(&[xr, yr, back]);
        let eo = ExteriorOrientation {
            centre_in_object: centre,
            object_from_photo: RotationMatrix::new(r).unwrap_or(RotationMatrix::identity()),
        };
        truth.photos.push(eo);
        let approx = perturbed(&eo, &mut rng, 0.05, 0.02);
        let _ = block.add_photo(Photo {
            id: PhotoId(format!("{}", k + 1)),
            camera: CameraId("cam".into()),
            orientation: Some(OrientationState::Approximate(approx)),
            fixed: Vec::new(),
            prior: None,
        });
    }
    let mut candidates = Vec::new();
    for n in 0..cfg.targets {
        let x = Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(0.0, 0.6));
        let control = n < cfg.control;
        let point = ObjectPoint {
            id: PointId(format!("T{n:02}")),
            point_in_object: control.then_some(x),
            role: if control { PointRole::Control } else { PointRole::Tie },
            sigma: None,
        };
        candidates.push((point, x));
    }
    add_points_and_observations(&mut block, &mut truth, candidates, &mut rng, cfg.sigma, cfg.noise, 18.0);
    Synthetic { block, truth }
}
