//! Realistic aerial blocks of any size: strips × photos at a photo scale,
//! forward and side overlap, smooth terrain, tie points at a ground
//! density, control along the block's edges and on an interior grid,
//! check points between them, noisy photo coordinates, and approximations
//! of GNSS grade or none at all. Cost is linear in the photos: each ground
//! point is projected into the photos whose footprints can hold it only.

use super::{Rng, Synthetic, Truth};
use crate::{
    Camera, CameraId, ExteriorOrientation, ImageBlock, ImageObservation, ObjectPoint, ObservationPrecision,
    OrientationPrior, OrientationState, Photo, PhotoId, PointId, PointRole, Sigma3, Treatment,
};
use colinear_geometry::{project_with_matrix, InteriorOrientation, Opk, Rotation, RotationMatrix, Vector2, Vector3};
use std::f64::consts::PI;

/// The approximate orientations a synthetic block carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Approximations {
    /// None: colinear computes them (`adjust::approximate`).
    None,
    /// From a GNSS/IMU system: the true centres with normal errors of
    /// `centre_sigma` (object units) and the true angles with normal errors
    /// of `angle_sigma` (radians).
    Gnss {
        /// Per-axis sigma of the centres (m).
        centre_sigma: f64,
        /// Sigma of each angle (rad).
        angle_sigma: f64,
    },
}

/// How to make a realistic aerial block. Defaults in brackets.
#[derive(Debug, Clone)]
pub struct AerialBlockConfig {
    /// Number of strips [20].
    pub strips: usize,
    /// Photos per strip [50].
    pub photos_per_strip: usize,
    /// Principal distance, mm [100].
    pub c: f64,
    /// Photo scale number: flying height above ground = c · scale [10 000:
    /// 1000 m at c = 100 mm].
    pub scale: f64,
    /// Square format side, mm [230].
    pub format: f64,
    /// Forward overlap [0.6].
    pub forward_overlap: f64,
    /// Side overlap [0.3].
    pub side_overlap: f64,
    /// Ground spacing of the tie points, m (a jittered grid) [180].
    pub tie_spacing: f64,
    /// Terrain relief amplitude, m [60].
    pub relief: f64,
    /// Photo-coordinate sigma, mm: the weights and the noise [0.003].
    pub sigma: f64,
    /// Scale of the noise added (1 = as sigma, 0 = none) [1].
    pub noise: f64,
    /// Control along the block's edges every this many bases (and every
    /// strip at the strip ends) [4].
    pub edge_control_every: usize,
    /// An interior control point every this many bases and strips (0: none) [10].
    pub interior_control_every: usize,
    /// Weighted control with these per-axis sigmas (m); None = fixed
    /// [Some(0.03, 0.03, 0.05)].
    pub control_sigma: Option<Vector3>,
    /// A check point every this many bases and strips, between the
    /// control (0: none) [5].
    pub check_every: usize,
    /// The approximations given [GNSS grade: 0.5 m, 0.2°].
    pub approximations: Approximations,
    /// GNSS observations of the centres with these per-axis sigmas (m),
    /// as priors in the adjustment [None].
    pub gnss_prior: Option<Vector3>,
    /// Which camera parameters are unknowns (c, x0, y0, k1, k2, k3, p1, p2) [none].
    pub estimate: [bool; crate::CAMERA_PARAMETERS.len()],
    /// Object coordinate offset (national grids) [(500 000, 4 000 000, 0)].
    pub offset: Vector3,
}

impl Default for AerialBlockConfig {
    fn default() -> Self {
        AerialBlockConfig {
            strips: 20,
            photos_per_strip: 50,
            c: 100.0,
            scale: 10_000.0,
            format: 230.0,
            forward_overlap: 0.6,
            side_overlap: 0.3,
            tie_spacing: 180.0,
            relief: 60.0,
            sigma: 0.003,
            noise: 1.0,
            edge_control_every: 4,
            interior_control_every: 10,
            control_sigma: Some(Vector3::new(0.03, 0.03, 0.05)),
            check_every: 5,
            approximations: Approximations::Gnss {
                centre_sigma: 0.5,
                angle_sigma: 0.2f64.to_radians(),
            },
            gnss_prior: None,
            estimate: [false; crate::CAMERA_PARAMETERS.len()],
            offset: Vector3::new(500_000.0, 4_000_000.0, 0.0),
        }
    }
}

/// A smooth terrain: a few long waves with seeded phases.
struct Terrain {
    relief: f64,
    waves: [(f64, f64, f64, f64); 3],
}

impl Terrain {
    fn new(rng: &mut Rng, relief: f64, extent: f64) -> Self {
        let mut wave = |share: f64, length: f64| {
            let a = rng.range(0.0, PI);
            let (s, c) = a.sin_cos();
            (
                share,
                2.0 * PI * c / length,
                2.0 * PI * s / length,
                rng.range(0.0, 2.0 * PI),
            )
        };
        let e = extent.max(1.0);
        Terrain {
            relief,
            waves: [wave(0.6, 0.8 * e), wave(0.3, 0.25 * e), wave(0.1, 0.07 * e)],
        }
    }
    fn height(&self, x: f64, y: f64) -> f64 {
        self.relief
            * self
                .waves
                .iter()
                .map(|(a, kx, ky, p)| a * (kx * x + ky * y + p).sin())
                .sum::<f64>()
    }
}

/// A realistic aerial block (see [`AerialBlockConfig`]); photo ids are
/// `SSSKKKK` (strip, photo), points `C…` (control), `K…` (check), `T…` (tie).
pub fn aerial_block(cfg: &AerialBlockConfig, seed: u64) -> Synthetic {
    let mut rng = Rng::new(seed);
    let height = cfg.c * cfg.scale / 1000.0;
    let footprint = cfg.format * cfg.scale / 1000.0;
    let base = (1.0 - cfg.forward_overlap) * footprint;
    let spacing = (1.0 - cfg.side_overlap) * footprint;
    let (ns, nk) = (cfg.strips.max(1), cfg.photos_per_strip.max(1));
    let extent = (nk as f64 * base).max(ns as f64 * spacing);
    let terrain = Terrain::new(&mut rng, cfg.relief, extent);
    let io = InteriorOrientation::new(cfg.c, 0.0, 0.0).unwrap_or(InteriorOrientation {
        c: 100.0,
        x0: 0.0,
        y0: 0.0,
        distortion: Default::default(),
    });
    let mut block = ImageBlock::new();
    let mut treatment = [Treatment::Fixed; crate::CAMERA_PARAMETERS.len()];
    for (t, e) in treatment.iter_mut().zip(cfg.estimate) {
        if e {
            *t = Treatment::Free;
        }
    }
    let camera = CameraId("cam".into());
    let _ = block.add_camera(Camera {
        id: camera.clone(),
        model: io.into(),
        treatment: treatment.to_vec(),
    });
    let mut truth = Truth {
        photos: Vec::with_capacity(ns * nk),
        points: Vec::new(),
        cameras: vec![io],
    };
    let mut photo_ids = Vec::with_capacity(ns * nk);
    let deg = PI / 180.0;
    for s in 0..ns {
        // Strips are flown back and forth: kappa 0 or 180°.
        let kappa = if s % 2 == 0 { 0.0 } else { PI };
        for k in 0..nk {
            let x = k as f64 * base + rng.normal() * 3.0;
            let y = s as f64 * spacing + rng.normal() * 5.0;
            let z = height + terrain.height(x, y) * 0.2 + rng.normal() * 3.0;
            let opk = Opk::new(
                (rng.normal() * deg).clamp(-3.0 * deg, 3.0 * deg),
                (rng.normal() * deg).clamp(-3.0 * deg, 3.0 * deg),
                kappa + (rng.normal() * deg).clamp(-3.0 * deg, 3.0 * deg),
            );
            let eo = ExteriorOrientation {
                centre_in_object: cfg.offset + Vector3::new(x, y, z),
                object_from_photo: RotationMatrix::new(opk.matrix()).unwrap_or(RotationMatrix::identity()),
            };
            truth.photos.push(eo);
            let gnss_error = |rng: &mut Rng, s: f64| Vector3::new(rng.normal(), rng.normal(), rng.normal()) * s;
            let orientation = match cfg.approximations {
                Approximations::None => None,
                Approximations::Gnss {
                    centre_sigma,
                    angle_sigma,
                } => {
                    let a = Opk::new(
                        opk.omega + rng.normal() * angle_sigma,
                        opk.phi + rng.normal() * angle_sigma,
                        opk.kappa + rng.normal() * angle_sigma,
                    );
                    Some(OrientationState::Approximate(ExteriorOrientation {
                        centre_in_object: eo.centre_in_object + gnss_error(&mut rng, centre_sigma),
                        object_from_photo: RotationMatrix::new(a.matrix()).unwrap_or(eo.object_from_photo),
                    }))
                }
            };
            // A GNSS observation of the centre; the approximation is then
            // that observation, as a flight's GNSS/IMU file gives it.
            let prior = cfg.gnss_prior.map(|s| OrientationPrior {
                centre: Some((
                    eo.centre_in_object
                        + Vector3::new(rng.normal() * s.x, rng.normal() * s.y, rng.normal() * s.z) * cfg.noise,
                    Sigma3::axes(s),
                )),
                angles: None,
            });
            let orientation = match (orientation, prior) {
                (
                    Some(OrientationState::Approximate(a)),
                    Some(OrientationPrior {
                        centre: Some((c, _)), ..
                    }),
                ) => Some(OrientationState::Approximate(ExteriorOrientation {
                    centre_in_object: c,
                    ..a
                })),
                (o, _) => o,
            };
            let id = PhotoId(format!("{:03}{:04}", s + 1, k + 1));
            photo_ids.push(id.clone());
            let _ = block.add_photo(Photo {
                id,
                camera: camera.clone(),
                orientation,
                fixed: Vec::new(),
                prior,
            });
        }
    }

    // Ground points: control, check and tie, each projected into the
    // photos whose footprints may hold it (a window of strips and bases).
    let half_format = 0.5 * cfg.format * 0.97;
    let half_ground = 0.5 * footprint * 1.1;
    let add_point =
        |block: &mut ImageBlock, truth: &mut Truth, rng: &mut Rng, id: String, role: PointRole, x: f64, y: f64| {
            let ground = cfg.offset + Vector3::new(x, y, terrain.height(x, y));
            let s0 = ((y - half_ground) / spacing).floor().max(0.0) as usize;
            let s1 = (((y + half_ground) / spacing).ceil().max(0.0) as usize).min(ns - 1);
            let k0 = ((x - half_ground) / base).floor().max(0.0) as usize;
            let k1 = (((x + half_ground) / base).ceil().max(0.0) as usize).min(nk - 1);
            let mut seen: Vec<(usize, Vector2<f64>)> = Vec::new();
            for s in s0..=s1 {
                for k in k0..=k1 {
                    let p = s * nk + k;
                    let eo = &truth.photos[p];
                    let Ok(xy) =
                        project_with_matrix(&io, eo.object_from_photo.as_matrix(), &eo.centre_in_object, &ground)
                    else {
                        continue;
                    };
                    if xy.x.abs() <= half_format && xy.y.abs() <= half_format {
                        seen.push((p, xy));
                    }
                }
            }
            if seen.len() < 2 {
                return false;
            }
            let known = match (role, cfg.control_sigma) {
                (PointRole::Tie, _) => None,
                (PointRole::Control, Some(s)) => {
                    Some(ground + Vector3::new(rng.normal() * s.x, rng.normal() * s.y, rng.normal() * s.z) * cfg.noise)
                }
                _ => Some(ground),
            };
            let pid = PointId(id);
            let _ = block.add_point(ObjectPoint {
                id: pid.clone(),
                point_in_object: known,
                role,
                sigma: if role == PointRole::Control {
                    cfg.control_sigma.map(Sigma3::axes)
                } else {
                    None
                },
            });
            truth.points.push(ground);
            for (p, xy) in seen {
                let measured = xy + Vector2::new(rng.normal(), rng.normal()) * (cfg.sigma * cfg.noise);
                let _ = block.add_observation(ImageObservation {
                    photo: photo_ids[p].clone(),
                    point: pid.clone(),
                    xy_in_photo: measured,
                    precision: ObservationPrecision::Sigma(cfg.sigma),
                });
            }
            true
        };
    // The area seen twice: from the first photo's to the last photo's
    // centre along the strips, and the strips' width across them.
    let (x_max, y_max) = ((nk - 1) as f64 * base, (ns - 1) as f64 * spacing);
    let (x_lo, x_hi) = (0.0, x_max);
    let (y_lo, y_hi) = (-0.4 * footprint, y_max + 0.4 * footprint);
    let mut n_control = 0;
    let mut control = |block: &mut ImageBlock, truth: &mut Truth, rng: &mut Rng, x: f64, y: f64| {
        let id = format!("C{n_control:05}");
        if add_point(block, truth, rng, id, PointRole::Control, x, y) {
            n_control += 1;
        }
    };
    if cfg.edge_control_every > 0 {
        let e = cfg.edge_control_every;
        // Along the first and last strip's outer edges.
        for k in (0..nk).step_by(e).chain([nk - 1]) {
            let x = (k as f64 * base).clamp(x_lo + 0.1 * base, x_hi - 0.1 * base);
            control(&mut block, &mut truth, &mut rng, x, y_lo + 0.1 * spacing);
            control(&mut block, &mut truth, &mut rng, x, y_hi - 0.1 * spacing);
        }
        // At the strip ends.
        for s in (0..ns).step_by(e.div_ceil(2).max(1)) {
            let y = s as f64 * spacing;
            control(&mut block, &mut truth, &mut rng, x_lo + 0.1 * base, y);
            control(&mut block, &mut truth, &mut rng, x_hi - 0.1 * base, y);
        }
    }
    if cfg.interior_control_every > 0 {
        let e = cfg.interior_control_every;
        for s in (e..ns.saturating_sub(1)).step_by(e) {
            for k in (e..nk.saturating_sub(1)).step_by(e) {
                let y = (s as f64 - 0.5) * spacing;
                control(&mut block, &mut truth, &mut rng, k as f64 * base, y);
            }
        }
    }
    let mut n_check = 0;
    if cfg.check_every > 0 {
        let e = cfg.check_every;
        for s in (e / 2..ns).step_by(e) {
            for k in (e / 2..nk).step_by(e) {
                let (x, y) = ((k as f64 + 0.5) * base, (s as f64 - 0.5) * spacing);
                if add_point(
                    &mut block,
                    &mut truth,
                    &mut rng,
                    format!("K{n_check:05}"),
                    PointRole::Check,
                    x,
                    y,
                ) {
                    n_check += 1;
                }
            }
        }
    }
    let d = cfg.tie_spacing.max(1.0);
    let (nx, ny) = (
        ((x_hi - x_lo) / d).ceil() as usize + 1,
        ((y_hi - y_lo) / d).ceil() as usize + 1,
    );
    let mut n_tie = 0usize;
    for j in 0..ny {
        for i in 0..nx {
            let x = x_lo + i as f64 * d + rng.range(-0.4, 0.4) * d;
            let y = y_lo + j as f64 * d + rng.range(-0.4, 0.4) * d;
            if add_point(
                &mut block,
                &mut truth,
                &mut rng,
                format!("T{n_tie:07}"),
                PointRole::Tie,
                x,
                y,
            ) {
                n_tie += 1;
            }
        }
    }
    Synthetic { block, truth }
}
