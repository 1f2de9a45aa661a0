//! Seeded synthetic image blocks with known truth, for tests, benchmarks
//! and examples: small aerial strips (`aerial`), realistic aerial blocks
//! of any size (`aerial_block`) and convergent close-range networks
//! (`convergent`). Deterministic for a given seed (own generator, no
//! platform dependence).

mod aerial;
mod aerial_block;
mod convergent;
mod planar_target;

pub use aerial::{aerial, AerialConfig};
pub use aerial_block::{aerial_block, AerialBlockConfig, Approximations};
pub use convergent::{convergent, ConvergentConfig};
pub use planar_target::{planar_target, PlanarTargetConfig};

use crate::{ExteriorOrientation, ImageBlock, ImageObservation, ObjectPoint, ObservationPrecision, PhotoId};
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
    /// Per camera: the true interior orientation (photogrammetric cameras;
    /// [`planar_target`] returns its OpenCV camera beside the truth).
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

/// Adds the candidate points that at least two photos see (inside the
/// format), with their noisy observations; others are dropped.
pub(crate) fn add_points_and_observations(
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
                    eo.object_from_photo.as_matrix(),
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

pub(crate) fn perturbed(eo: &ExteriorOrientation, rng: &mut Rng, metres: f64, radians: f64) -> ExteriorOrientation {
    let opk = Opk::try_from_matrix(eo.object_from_photo.as_matrix()).unwrap_or(Opk::new(0.0, 0.0, 0.0));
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
        object_from_photo: RotationMatrix::new(o.matrix()).unwrap_or(eo.object_from_photo),
    }
}
