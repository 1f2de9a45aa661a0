//! Closed-form and linear estimators that give approximate values without
//! any starting point: ray intersection (the chapter's two-photo formulas
//! and the linear n-ray solution), the DLT and its decomposition, the
//! planar homography, and the 2D similarity of a near-vertical photo to the
//! ground. The rigorous answer is always the adjustment's; these only start it.

mod dlt;
mod intersection;
mod p3p;
mod relative;
mod similarity;

pub use dlt::{dlt, homography_resection, DltResult};
pub use intersection::{intersect_n_rays, intersect_two_rays, intersection_angle, EstimateError, RayObservation};
pub use p3p::{p3p, p3p_resection};
pub use relative::{relative_orientation, similarity_3d};
pub use similarity::vertical_photo_similarity;
