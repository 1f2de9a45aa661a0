//! Approximate object coordinates of tie points: the point closest to all
//! its rays, `Σ (I − dᵢ dᵢᵀ)(X − Cᵢ) = 0` (linear n-ray intersection).

use colinear_geometry::{photo_ray, InteriorOrientation, Matrix3, Vector2, Vector3};

/// Why a point could not be intersected.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum IntersectionFailure {
    /// Fewer than two rays, or all rays (nearly) parallel.
    #[error("fewer than two rays, or the rays are parallel")]
    RaysParallel,
    /// The intersection lies behind one of the photos.
    #[error("the rays meet behind a photo")]
    BehindPhoto,
    /// A ray's numbers are NaN or infinite.
    #[error("a ray is not finite")]
    NotFinite,
}

/// One ray: the photo's interior orientation, R, projection centre, and the
/// measured point.
pub struct RayInput<'a> {
    /// Interior orientation.
    pub io: &'a InteriorOrientation,
    /// R (photo → object).
    pub cam_to_object: &'a Matrix3,
    /// Projection centre.
    pub centre: Vector3,
    /// Measured photo coordinates.
    pub xy: Vector2<f64>,
}

/// The least-squares intersection of the rays.
pub fn intersect_rays(rays: &[RayInput<'_>]) -> Result<Vector3, IntersectionFailure> {
    if rays.len() < 2 {
        return Err(IntersectionFailure::RaysParallel);
    }
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    let mut dirs = Vec::with_capacity(rays.len());
    for r in rays {
        let ray = photo_ray(r.io, r.cam_to_object, &r.centre, &r.xy);
        let p = Matrix3::identity() - ray.direction * ray.direction.transpose();
        a += p;
        b += p * r.centre;
        dirs.push((ray.origin, ray.direction));
    }
    let eig = colinear_geometry::linalg::symmetric_eigen(a).ok_or(IntersectionFailure::NotFinite)?;
    let (min, max) = eig
        .eigenvalues
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    // Eigenvalues of Σ(I − ddᵀ) are ~ n·sin²(angle between rays): below
    // 1e-8 the rays meet at less than ~0.006°.
    if min < 1e-8 * max.max(1.0) {
        return Err(IntersectionFailure::RaysParallel);
    }
    let x = a.try_inverse().ok_or(IntersectionFailure::RaysParallel)? * b;
    if dirs.iter().any(|(o, d)| (x - o).dot(d) <= 0.0) {
        return Err(IntersectionFailure::BehindPhoto);
    }
    Ok(x)
}
