//! Space intersection: object coordinates of a new point from 2..n oriented
//! photos (chapter §6): the closed-form first approximation (two photos) or
//! the linear n-ray solution, then least squares in dX, dY, dZ.
//! [`intersect`] runs the least squares in fixed size (3 unknowns, no
//! allocation per iteration); [`intersect_general`] runs the same problem
//! through the general engine, the reference it is tested against.

use super::TaskError;
use crate::adjust::cost::ImageObservationCost;
use crate::ExteriorOrientation;
use colinear_geometry::estimate::{
    intersect_n_rays, intersect_two_rays, intersection_angle, EstimateError, RayObservation,
};
use colinear_geometry::{CameraModel, InteriorOrientation, Rotation, UnitQuaternion, Vector2, Vector3};
use colinear_lsq::{solve, Manifold, Options, Problem};
use nalgebra::{DMatrix, Matrix3};

/// Below this intersection angle the point is reported as glancing: its
/// depth is poorly determined (3°: depth sigma ≈ 20 × lateral sigma).
pub const GLANCING_ANGLE: f64 = 3.0 * std::f64::consts::PI / 180.0;

/// One measured photo point of an oriented photo.
#[derive(Debug, Clone, Copy)]
pub struct IntersectionRay {
    /// The camera: photogrammetric (photo coordinates) or OpenCV (pixels).
    pub camera: CameraModel,
    /// Exterior orientation (held fixed).
    pub eo: ExteriorOrientation,
    /// Measured coordinates, in the camera's units.
    pub xy: Vector2<f64>,
    /// Their sigma (the camera's units: photo units or pixels).
    pub sigma: f64,
}

/// An intersected point.
#[derive(Debug, Clone)]
pub struct Intersection {
    /// The adjusted point.
    pub point_in_object: Vector3,
    /// Its covariance (σ0² Qxx when r > 0, a priori when r = 0).
    pub covariance: Matrix3<f64>,
    /// sigma0 when r > 0.
    pub sigma0: Option<f64>,
    /// Redundancy r = 2n − 3.
    pub redundancy: i64,
    /// The chapter's verdict by the counts (2n equations, 3 unknowns).
    pub verdict: colinear_lsq::Verdict,
    /// Largest angle between two of its rays (radians).
    pub angle: f64,
    /// `angle < GLANCING_ANGLE`.
    pub glancing: bool,
    /// The first approximation.
    pub approximation: Vector3,
    /// Residuals v = computed − measured per ray.
    pub residuals: Vec<Vector2<f64>>,
    /// Iterations of the adjustment.
    pub iterations: usize,
}

/// Iteration limit of the fixed-size intersection.
const MAX_ITERATIONS: usize = 30;

/// Intersects one point from its rays: the closed form (two rays) or the
/// linear n-ray solution, then fixed-size Gauss–Newton in X, Y, Z with
/// weights 1/σ², and the covariance σ0² Qxx (a priori Qxx when r = 0).
pub fn intersect(rays: &[IntersectionRay]) -> Result<Intersection, TaskError> {
    let approximation = approximate(rays)?;
    let mut x = approximation;
    let mut iterations = 0;
    let mut residuals = Vec::with_capacity(rays.len());
    let n_inv = loop {
        iterations += 1;
        let mut n = Matrix3::<f64>::zeros();
        let mut g = Vector3::zeros();
        residuals.clear();
        for (i, r) in rays.iter().enumerate() {
            let r_t = r.eo.object_from_photo.as_matrix().transpose();
            let p = r_t * (x - r.eo.centre_in_object);
            let (q, dq_dp) = r
                .camera
                .observed_from_photo_space(&p)
                .map_err(|_| TaskError::Behind { item: "ray", index: i })?;
            let a = dq_dp * r_t;
            let v = q - r.xy;
            let w = 1.0 / (r.sigma * r.sigma);
            n += a.tr_mul(&a) * w;
            g += a.tr_mul(&v) * w;
            residuals.push(v);
        }
        let chol = nalgebra::Cholesky::new(n).ok_or(TaskError::Intersection(EstimateError::Degenerate(
            "normal equations of the intersection are singular (parallel rays?)",
        )))?;
        let delta = -chol.solve(&g);
        if !delta.iter().all(|d| d.is_finite()) {
            return Err(TaskError::NotConverged {
                task: "intersection",
                why: "rays nearly parallel?",
            });
        }
        x += delta;
        // Converged below 1e-8 of the distance to the first photo: the error
        // left after such a Gauss–Newton step is of its square.
        let reach = (x - rays[0].eo.centre_in_object).norm();
        if delta.iter().all(|d| d.abs() <= 1e-8 * (reach + 1.0)) {
            // v at the solution, to first order in the last (negligible) step.
            for (v, r) in residuals.iter_mut().zip(rays) {
                let r_t = r.eo.object_from_photo.as_matrix().transpose();
                let p = r_t * (x - r.eo.centre_in_object);
                if let Ok((_, dq_dp)) = r.camera.observed_from_photo_space(&p) {
                    *v += dq_dp * r_t * delta;
                }
            }
            break chol.inverse();
        }
        if iterations >= MAX_ITERATIONS {
            return Err(TaskError::NotConverged {
                task: "intersection",
                why: "rays nearly parallel?",
            });
        }
    };
    let redundancy = 2 * rays.len() as i64 - 3;
    let vtpv: f64 = residuals
        .iter()
        .zip(rays)
        .map(|(v, r)| v.norm_squared() / (r.sigma * r.sigma))
        .sum();
    let sigma0 = (redundancy > 0).then(|| (vtpv / redundancy as f64).sqrt());
    let angle = max_ray_angle(&x, rays);
    Ok(Intersection {
        point_in_object: x,
        covariance: n_inv * sigma0.map_or(1.0, |s| s * s),
        sigma0,
        redundancy,
        verdict: colinear_lsq::Verdict::from_counts(2 * rays.len(), 3),
        angle,
        glancing: angle < GLANCING_ANGLE,
        approximation,
        residuals,
        iterations,
    })
}

/// Largest angle between two rays to `x`, without allocating.
/// The largest angle between two rays at `x`.
fn max_ray_angle(x: &Vector3, rays: &[IntersectionRay]) -> f64 {
    let centres: Vec<Vector3> = rays.iter().map(|r| r.eo.centre_in_object).collect();
    intersection_angle(x, &centres)
}

/// Checks the rays and computes the first approximation.
fn approximate(rays: &[IntersectionRay]) -> Result<Vector3, TaskError> {
    if rays.len() < 2 {
        return Err(TaskError::TooFewPoints {
            got: rays.len(),
            needed: 2,
        });
    }
    for (i, r) in rays.iter().enumerate() {
        colinear_geometry::limits::sigma("sigma", r.sigma).map_err(|source| TaskError::BadValue {
            item: "ray",
            index: i,
            source,
        })?;
        // Else a NaN would surface as "rays parallel", which it is not.
        colinear_geometry::limits::photo_point(&r.xy)
            .and_then(|()| colinear_geometry::limits::object_point(&r.eo.centre_in_object))
            .map_err(|source| TaskError::BadValue {
                item: "ray",
                index: i,
                source,
            })?;
    }
    // The closed forms see each ray through its camera's photogrammetric
    // equivalent (an OpenCV pixel undistorted to the camera c = 1).
    let ideal: Vec<(InteriorOrientation, Vector2<f64>)> = rays
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let xy = r
                .camera
                .ideal_photo_coordinates(&r.xy)
                .map_err(|source| TaskError::BadValue {
                    item: "ray",
                    index: i,
                    source,
                })?;
            Ok((r.camera.approximation_interior(), xy))
        })
        .collect::<Result<_, TaskError>>()?;
    let observations: Vec<RayObservation<'_>> = rays
        .iter()
        .zip(&ideal)
        .map(|(r, (io, xy))| RayObservation {
            io,
            object_from_photo: r.eo.object_from_photo.as_matrix(),
            centre: r.eo.centre_in_object,
            xy: *xy,
        })
        .collect();
    if rays.len() == 2 {
        intersect_two_rays(&observations[0], &observations[1])
    } else {
        intersect_n_rays(&observations)
    }
    .map_err(TaskError::Intersection)
}

/// The chapter's closed-form intersection of exactly two rays (Z from the
/// base components and the two rays, then X and Y; the formula at
/// `colinear_geometry::estimate::intersect_two_rays`), without the least
/// squares that [`intersect`] goes on to: no statistics.
pub fn intersect_closed_form(rays: &[IntersectionRay]) -> Result<Vector3, TaskError> {
    match rays.len() {
        2 => approximate(rays),
        got @ 0..=1 => Err(TaskError::TooFewPoints { got, needed: 2 }),
        got => Err(TaskError::TwoRaysOnly { got }),
    }
}

/// [`intersect`] through the general engine (quaternion photos held fixed,
/// the point eliminated): the reference the fixed-size path is tested
/// against.
pub fn intersect_general(rays: &[IntersectionRay]) -> Result<Intersection, TaskError> {
    let approximation = approximate(rays)?;
    // The point's neighbourhood as local origin keeps digits at 1e6 m.
    let origin = approximation.map(f64::round);
    let mut p = Problem::new();
    let point = p.add_block((approximation - origin).as_slice(), Manifold::euclidean(3), true);
    let preparation: std::sync::Arc<dyn colinear_lsq::Preparation> =
        std::sync::Arc::new(crate::adjust::cost::PhotoPreparation {
            kind: crate::adjust::AdjustedRotation::Quaternion,
        });
    for r in rays {
        // Quaternions: held fixed, and free of gimbal lock whatever the attitude.
        let q = UnitQuaternion::try_from_matrix(r.eo.object_from_photo.as_matrix())?;
        let [q0, q1, q2, q3] = q.as_array();
        let c = r.eo.centre_in_object - origin;
        let photo = p.add_block(
            &[c.x, c.y, c.z, q0, q1, q2, q3],
            Manifold::EuclideanQuaternion {
                fixed: vec![true; 3],
                quaternion_fixed: true,
            },
            false,
        );
        p.set_preparation(photo, preparation.clone());
        let values = r.camera.values();
        let cam = p.add_block(
            &values,
            Manifold::Euclidean {
                fixed: vec![true; values.len()],
            },
            false,
        );
        p.add_residual(
            Box::new(ImageObservationCost {
                measured: r.xy,
                kind: crate::adjust::AdjustedRotation::Quaternion,
                frame: crate::adjust::ResidualFrame::Measured,
                model: r.camera.kind(),
            }),
            &[photo, cam, point],
            colinear_lsq::Weight::Diagonal(vec![1.0 / r.sigma; 2]),
        );
    }
    let sol =
        solve(&mut p, &Options::default()).map_err(|e| TaskError::Adjust(crate::adjust::AdjustError::Engine(e)))?;
    let v = p.values(point);
    let x = Vector3::new(v[0], v[1], v[2]) + origin;
    let scale = sol.summary.sigma0.map(|s| s * s).unwrap_or(1.0);
    let cov = sol
        .cofactors
        .as_ref()
        .map(|c| c.block(point) * scale)
        .unwrap_or_else(|| DMatrix::zeros(3, 3));
    let residuals = sol
        .cofactors
        .as_ref()
        .map(|c| {
            (0..p.num_residual_blocks())
                .map(|r| {
                    let s = c.residual(colinear_lsq::ResidualId(r));
                    Vector2::new(s.residual[0], s.residual[1])
                })
                .collect()
        })
        .unwrap_or_default();
    let centres: Vec<Vector3> = rays.iter().map(|r| r.eo.centre_in_object).collect();
    let angle = intersection_angle(&x, &centres);
    Ok(Intersection {
        point_in_object: x,
        covariance: Matrix3::from_fn(|i, j| cov[(i, j)]),
        sigma0: sol.summary.sigma0,
        redundancy: sol.summary.redundancy,
        verdict: colinear_lsq::Verdict::from_counts(2 * rays.len(), 3),
        angle,
        glancing: angle < GLANCING_ANGLE,
        approximation,
        residuals,
        iterations: sol.summary.iterations.iter().filter(|i| i.accepted).count(),
    })
}
