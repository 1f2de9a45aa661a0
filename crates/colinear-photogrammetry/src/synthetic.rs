//! Seeded synthetic image blocks with known truth, for tests, benchmarks
//! and examples: aerial strips (near-vertical) and convergent close-range
//! networks. Deterministic for a given seed (own generator, no platform
//! dependence).

use crate::{
    Camera, CameraId, ExteriorOrientation, ImageBlock, ImageObservation, ObjectPoint, ObservationPrecision,
    OrientationState, Photo, PhotoId, PointId, PointRole, Treatment,
};
use colinear_geometry::{project_with_matrix, InteriorOrientation, Opk, Rotation, RotationMatrix, Vector2, Vector3};

/// SplitMix64 with Box–Muller normals.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// From a seed.
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

/// The truth behind a synthetic block.
#[derive(Debug, Clone)]
pub struct Truth {
    /// Per photo (block order): the true orientation.
    pub photos: Vec<ExteriorOrientation>,
    /// Per point (block order): the true coordinates.
    pub points: Vec<Vector3>,
    /// Per camera: the true interior orientation.
    pub cameras: Vec<InteriorOrientation>,
}

/// A synthetic block and its truth.
#[derive(Debug, Clone)]
pub struct Synthetic {
    /// The block as a user would give it (approximations perturbed, tie
    /// points without coordinates, noisy observations).
    pub block: ImageBlock,
    /// The truth.
    pub truth: Truth,
}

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

/// Adds the candidate points that at least two photos see (inside the
/// format), with their noisy observations; others are dropped.
fn add_points_and_observations(
    block: &mut ImageBlock,
    truth: &mut Truth,
    candidates: Vec<(ObjectPoint, Vector3)>,
    rng: &mut Rng,
    sigma: f64,
    noise: f64,
    half_format: f64,
) {
    let photos: Vec<(PhotoId, usize)> = block
        .photos()
        .iter()
        .map(|p| (p.id.clone(), block.camera_index(&p.camera).unwrap_or(0)))
        .collect();
    for (point, x) in candidates {
        let seen: Vec<(PhotoId, Vector2<f64>)> = photos
            .iter()
            .enumerate()
            .filter_map(|(pi, (id, ci))| {
                let eo = truth.photos[pi];
                let xy = project_with_matrix(
                    &truth.cameras[*ci],
                    eo.cam_to_object.as_matrix(),
                    &eo.centre_in_object,
                    &x,
                )
                .ok()?;
                (xy.x.abs() <= half_format && xy.y.abs() <= half_format).then(|| (id.clone(), xy))
            })
            .collect();
        if seen.len() < 2 {
            continue;
        }
        let pid = point.id.clone();
        // Ids are unique by construction.
        let _ = block.add_point(point);
        truth.points.push(x);
        for (photo, xy) in seen {
            let measured = xy + Vector2::new(rng.normal(), rng.normal()) * (sigma * noise);
            let _ = block.add_observation(ImageObservation {
                photo,
                point: pid.clone(),
                xy_in_photo: measured,
                precision: ObservationPrecision::Sigma(sigma),
            });
        }
    }
}

fn perturbed(eo: &ExteriorOrientation, rng: &mut Rng, metres: f64, radians: f64) -> ExteriorOrientation {
    let opk = Opk::try_from_matrix(eo.cam_to_object.as_matrix()).unwrap_or(Opk::new(0.0, 0.0, 0.0));
    let o = Opk::new(
        opk.omega + rng.range(-radians, radians),
        opk.phi + rng.range(-radians, radians),
        opk.kappa + rng.range(-radians, radians),
    );
    let c = eo.centre_in_object
        + Vector3::new(
            rng.range(-metres, metres),
            rng.range(-metres, metres),
            rng.range(-metres, metres),
        );
    ExteriorOrientation {
        centre_in_object: c,
        cam_to_object: RotationMatrix::new(o.matrix()).unwrap_or(eo.cam_to_object),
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
                cam_to_object: RotationMatrix::new(opk.matrix()).unwrap_or(RotationMatrix::identity()),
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
            sigma: if control { cfg.control_sigma } else { None },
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
    pub estimate: [bool; 8],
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
                },
            },
            estimate: [false; 8],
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
    let mut treatment = [Treatment::Fixed; 8];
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
        io: start,
        treatment,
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
            cam_to_object: RotationMatrix::new(r).unwrap_or(RotationMatrix::identity()),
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
