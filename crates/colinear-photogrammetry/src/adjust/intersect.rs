//! Approximate object coordinates of tie points: the point closest to all
//! its rays, `Σ (I − dᵢ dᵢᵀ)(X − Cᵢ) = 0` (linear n-ray intersection).

use colinear_geometry::estimate::{intersect_n_rays, EstimateError, RayObservation};
use colinear_geometry::Vector3;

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

/// The least-squares intersection of the rays: the one implementation,
/// `colinear_geometry::estimate::intersect_n_rays`, its failures in the
/// adjustment's terms.
pub fn intersect_rays(rays: &[RayObservation<'_>]) -> Result<Vector3, IntersectionFailure> {
    intersect_n_rays(rays).map_err(|e| match e {
        EstimateError::BehindPhoto { .. } => IntersectionFailure::BehindPhoto,
        EstimateError::NotFinite => IntersectionFailure::NotFinite,
        EstimateError::TooFewPoints { .. } | EstimateError::RaysParallel | EstimateError::Degenerate(_) => {
            IntersectionFailure::RaysParallel
        }
    })
}
