//! Small aerial strips on a grid of ground points (the tests' block).

use super::{add_points_and_observations, perturbed, Rng, Synthetic, Truth};
use crate::{
    Camera, CameraId, ExteriorOrientation, ImageBlock, ObjectPoint, OrientationState, Photo, PhotoId, PointId,
    PointRole, Sigma3,
};
use colinear_geometry::{InteriorOrientation, Opk, Rotation, RotationMatrix, Vector3};

/// How to make an aerial block.
#[derive(Debug, Clone)]
pub struct AerialConfig {
    /// Number of strips.
    pub strips: usize,
    /// Photos per strip.
    pub photos_per_strip: usize,
    /// Principal distance (mm).
    pub c: f64,
    /// Flying height above ground (m).
    pub height: f64,
    /// Square format side (mm).
    pub format: f64,
    /// Ground point spacing (m).
    pub point_spacing: f64,
    /// Terrain relief amplitude (m).
    pub relief: f64,
    /// Photo-coordinate sigma (mm), used for noise and weights.
    pub sigma: f64,
    /// Scale of the noise added (1 = as sigma, 0 = none).
    pub noise: f64,
    /// Control weighted with these per-axis sigmas (m); None = fixed.
    pub control_sigma: Option<Vector3>,
    /// Make every fourth non-control point a check point.
    pub check_points: bool,
    /// Object coordinate offset (e.g. 1e6 for national grids).
    pub offset: Vector3,
}

impl Default for AerialConfig {
    fn default() -> Self {
        AerialConfig {
            strips: 2,
            photos_per_strip: 4,
            c: 153.0,
            height: 1530.0,
            format: 230.0,
            point_spacing: 250.0,
            relief: 40.0,
            sigma: 0.005,
            noise: 1.0,
            control_sigma: None,
            check_points: false,
            offset: Vector3::zeros(),
        }
    }
}

/// Aerial strips: 60 % forward and 30 % side overlap, near-vertical photos
/// (|omega|, |phi| < 2°, kappa 0 or 180° alternating by strip), a grid of
/// ground points, control at the block's corners and its centre.
pub fn aerial(cfg: &AerialConfig, seed: u64) -> Synthetic {
    let mut rng = Rng::new(seed);
    // Ground metres per photo millimetre: height (m) / c (mm).
    let footprint = cfg.format * cfg.height / cfg.c;
    let base = 0.4 * footprint;
    let spacing = 0.7 * footprint;
    let io = InteriorOrientation::new(cfg.c, 0.0, 0.0).unwrap_or(InteriorOrientation {
        c: 153.0,
        x0: 0.0,
        y0: 0.0,
        distortion: Default::default(),
    });
    let mut block = ImageBlock::new();
    let _ = block.add_camera(Camera::calibrated(CameraId("cam".into()), io));
    let mut truth = Truth {
        photos: Vec::new(),
        points: Vec::new(),
        cameras: vec![io],
    };
    for s in 0..cfg.strips {
        for k in 0..cfg.photos_per_strip {
            let kappa = if s % 2 == 0 { 0.0 } else { std::f64::consts::PI };
            let opk = Opk::new(
                rng.range(-0.035, 0.035),
                rng.range(-0.035, 0.035),
                kappa + rng.range(-0.03, 0.03),
            );
            let centre = cfg.offset
                + Vector3::new(k as f64 * base, s as f64 * spacing, cfg.height)
                + Vector3::new(rng.range(-20.0, 20.0), rng.range(-20.0, 20.0), rng.range(-15.0, 15.0));
            let eo = ExteriorOrientation {
                centre_in_object: centre,
                object_from_photo: RotationMatrix::new(opk.matrix()).unwrap_or(RotationMatrix::identity()),
            };
            truth.photos.push(eo);
            let approx = perturbed(&eo, &mut rng, 20.0, 0.02);
            let photo = Photo {
                id: PhotoId(format!("{}{:02}", s + 1, k + 1)),
                camera: CameraId("cam".into()),
                orientation: Some(OrientationState::Approximate(approx)),
                fixed: Vec::new(),
                prior: None,
            };
            let _ = block.add_photo(photo);
        }
    }
    // Ground points over the area covered by at least two photos.
    let x_max = (cfg.photos_per_strip as f64 - 1.0) * base;
    let y_max = (cfg.strips as f64 - 1.0) * spacing;
    let half = 0.5 * footprint;
    // Points seen by two photos at least: the first stereo model starts at
    // base − half, the last ends at x_max − base + half.
    let margin = 0.05 * footprint;
    let (x0, x1) = (base - half + margin, x_max - base + half - margin);
    let (y0, y1) = (-half * 0.85, y_max + half * 0.85);
    let nx = ((x1 - x0) / cfg.point_spacing).floor() as usize + 1;
    let ny = ((y1 - y0) / cfg.point_spacing).floor() as usize + 1;
    let mut grid = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let x = x0 + (x1 - x0) * i as f64 / (nx - 1).max(1) as f64 + rng.range(-10.0, 10.0);
            let y = y0 + (y1 - y0) * j as f64 / (ny - 1).max(1) as f64 + rng.range(-10.0, 10.0);
            grid.push((
                i,
                j,
                cfg.offset + Vector3::new(x, y, rng.range(-cfg.relief, cfg.relief)),
            ));
        }
    }
    let is_control = |i: usize, j: usize| {
        let edge_i = i == 0 || i == nx - 1;
        let edge_j = j == 0 || j == ny - 1;
        (edge_i && edge_j) || (i == nx / 2 && j == ny / 2) || (edge_j && i == nx / 2)
    };
    let mut candidates = Vec::new();
    for (n, (i, j, x)) in grid.iter().enumerate() {
        let control = is_control(*i, *j);
        let role = if control {
            PointRole::Control
        } else if cfg.check_points && n % 4 == 1 {
            PointRole::Check
        } else {
            PointRole::Tie
        };
        let point = ObjectPoint {
            id: PointId(format!("P{n:03}")),
            point_in_object: (role != PointRole::Tie).then_some(*x),
            role,
            sigma: if control {
                cfg.control_sigma.map(Sigma3::axes)
            } else {
                None
            },
        };
        // Weighted control gets noisy coordinates of its sigma.
        let point = match (role, cfg.control_sigma) {
            (PointRole::Control, Some(s)) => ObjectPoint {
                point_in_object: Some(
                    x + Vector3::new(rng.normal() * s.x, rng.normal() * s.y, rng.normal() * s.z) * cfg.noise,
                ),
                ..point
            },
            _ => point,
        };
        candidates.push((point, *x));
    }
    add_points_and_observations(
        &mut block,
        &mut truth,
        candidates,
        &mut rng,
        cfg.sigma,
        cfg.noise,
        0.5 * cfg.format,
    );
    Synthetic { block, truth }
}
