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
mod zhang;

pub use dlt::{flatness, DltResult};
pub use intersection::{intersection_angle, EstimateError, RayObservation};
pub use zhang::{plane_to_image_homography, zhang_camera_matrix};

use crate::{InteriorOrientation, Matrix3, Vector2, Vector3};

/// Every estimator takes finite numbers only and gives finite numbers
/// only: a NaN, an infinity, or an overflow on the way (coordinates near
/// 1e308) is [`EstimateError::NotFinite`], never an orientation with NaN in it.
fn finite<'a>(values: impl IntoIterator<Item = &'a f64>) -> Result<(), EstimateError> {
    if values.into_iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(EstimateError::NotFinite)
    }
}

fn finite_points(points: &[Vector3]) -> Result<(), EstimateError> {
    finite(points.iter().flat_map(|p| p.iter()))
}

fn finite_xy(xy: &[Vector2<f64>]) -> Result<(), EstimateError> {
    finite(xy.iter().flat_map(|p| p.iter()))
}

fn finite_pose((r, c): (Matrix3, Vector3)) -> Result<(Matrix3, Vector3), EstimateError> {
    finite(r.iter().chain(c.iter()))?;
    Ok((r, c))
}

fn finite_rays(rays: &[&RayObservation<'_>]) -> Result<(), EstimateError> {
    finite(
        rays.iter()
            .flat_map(|r| r.centre.iter().chain(r.xy.iter()).chain(r.object_from_photo.iter())),
    )
}

/// The DLT from n ≥ 6 non-coplanar control points; the method is documented at `dlt::dlt`.
pub fn dlt(points: &[Vector3], xy: &[Vector2<f64>]) -> Result<DltResult, EstimateError> {
    finite_points(points)?;
    finite_xy(xy)?;
    let d = dlt::dlt(points, xy)?;
    finite(
        [d.c, d.x0, d.y0]
            .iter()
            .chain(d.object_from_photo.iter())
            .chain(d.centre.iter()),
    )?;
    Ok(d)
}

/// Resection of coplanar control by the plane-to-photo homography; see
/// [`dlt::homography_resection`].
pub fn homography_resection(
    points: &[Vector3],
    xy: &[Vector2<f64>],
    io: &InteriorOrientation,
) -> Result<(Matrix3, Vector3), EstimateError> {
    finite_points(points)?;
    finite_xy(xy)?;
    finite_pose(dlt::homography_resection(points, xy, io)?)
}

/// Resection from n ≥ 3 points by P3P; the method is documented at `p3p::p3p_resection`.
pub fn p3p_resection(
    io: &InteriorOrientation,
    points: &[Vector3],
    xy: &[Vector2<f64>],
) -> Result<(Matrix3, Vector3), EstimateError> {
    finite_points(points)?;
    finite_xy(xy)?;
    finite_pose(p3p::p3p_resection(io, points, xy)?)
}

/// The (up to four) P3P solutions of three points; the method is documented at `p3p::p3p`.
/// Non-finite input has none.
pub fn p3p(io: &InteriorOrientation, points: &[Vector3; 3], xy: &[Vector2<f64>; 3]) -> Vec<(Matrix3, Vector3)> {
    if finite_points(points).is_err() || finite_xy(xy).is_err() {
        return Vec::new();
    }
    p3p::p3p(io, points, xy)
        .into_iter()
        .filter_map(|pose| finite_pose(pose).ok())
        .collect()
}

/// The relative orientation of a pair; the method is documented at `relative::relative_orientation`.
pub fn relative_orientation(
    io1: &InteriorOrientation,
    xy1: &[Vector2<f64>],
    io2: &InteriorOrientation,
    xy2: &[Vector2<f64>],
) -> Result<(Matrix3, Vector3), EstimateError> {
    finite_xy(xy1)?;
    finite_xy(xy2)?;
    finite_pose(relative::relative_orientation(io1, xy1, io2, xy2)?)
}

/// The 3D similarity `to ≈ s R from + t`; the method is documented at `relative::similarity_3d`.
pub fn similarity_3d(from: &[Vector3], to: &[Vector3]) -> Result<(f64, Matrix3, Vector3), EstimateError> {
    finite_points(from)?;
    finite_points(to)?;
    let (s, r, t) = relative::similarity_3d(from, to)?;
    finite(std::iter::once(&s).chain(r.iter()).chain(t.iter()))?;
    Ok((s, r, t))
}

/// The similarity of a near-vertical photo to the ground; see
/// [`similarity::vertical_photo_similarity`].
pub fn vertical_photo_similarity(
    points: &[Vector3],
    xy: &[Vector2<f64>],
    io: &InteriorOrientation,
) -> Result<(Matrix3, Vector3), EstimateError> {
    finite_points(points)?;
    finite_xy(xy)?;
    finite_pose(similarity::vertical_photo_similarity(points, xy, io)?)
}

/// The chapter's two-ray intersection; the method is documented at `intersection::intersect_two_rays`.
pub fn intersect_two_rays(a: &RayObservation<'_>, b: &RayObservation<'_>) -> Result<Vector3, EstimateError> {
    finite_rays(&[a, b])?;
    let x = intersection::intersect_two_rays(a, b)?;
    finite(x.iter())?;
    Ok(x)
}

/// The point nearest to n ≥ 2 rays; the method is documented at `intersection::intersect_n_rays`.
pub fn intersect_n_rays(rays: &[RayObservation<'_>]) -> Result<Vector3, EstimateError> {
    finite_rays(&rays.iter().collect::<Vec<_>>())?;
    let x = intersection::intersect_n_rays(rays)?;
    finite(x.iter())?;
    Ok(x)
}

/// The centre of a photo of known rotation from n ≥ 2 known points; the
/// method is documented at `intersection::centre_from_rotation`.
pub fn centre_from_rotation(
    io: &InteriorOrientation,
    object_from_photo: &Matrix3,
    points: &[Vector3],
    xy: &[Vector2<f64>],
) -> Result<Vector3, EstimateError> {
    finite_points(points)?;
    finite_xy(xy)?;
    finite(object_from_photo.iter())?;
    let c = intersection::centre_from_rotation(io, object_from_photo, points, xy)?;
    finite(c.iter())?;
    Ok(c)
}
