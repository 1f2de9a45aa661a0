//! The collinearity equations: photo from object (with Jacobians), object
//! from photo at a given height, and the ray of a photo point.
//!
//! Chapter 4 (`../shared/reference/seed-notes.md`, §1, §2, §4):
//!
//! ```text
//! (Nx, Ny, D) = Rᵀ (X − X0)
//! x = x0 − c · Nx / D,     y = y0 − c · Ny / D
//! ```
//!
//! extended by lens distortion: `−c (Nx, Ny)/D` are the *ideal* reduced
//! coordinates `x_u`; the predicted measurement is `(x0, y0) + x_d` with
//! `x_d + Δ(x_d) = x_u` ([`BrownDistortion`](crate::BrownDistortion)). With
//! zero distortion this is the chapter's formula exactly. The derivation of
//! every Jacobian is in `docs/derivations/collinearity.md`.

use crate::distortion::DistortionCorrection;
use crate::rotation::{Matrix3, RotationParameterisation, Vector3};
use crate::{GeometryError, InteriorOrientation};
use nalgebra::{Matrix2, SMatrix, Vector2};

/// Jacobians of the predicted photo point `(x, y)` of [`project`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionJacobians<const N: usize> {
    /// `∂(x, y)/∂(c, x0, y0)`.
    pub d_xy_d_io: SMatrix<f64, 2, 3>,
    /// `∂(x, y)/∂(k1, k2, k3, p1, p2, b1, b2, aspect)`.
    pub d_xy_d_distortion: SMatrix<f64, 2, 8>,
    /// `∂(x, y)/∂δ` of the rotation's update rule (e.g. omega, phi, kappa).
    pub d_xy_d_rotation: SMatrix<f64, 2, N>,
    /// `∂(x, y)/∂(X0, Y0, Z0)`.
    pub d_xy_d_centre: SMatrix<f64, 2, 3>,
    /// `∂(x, y)/∂(X, Y, Z)` (= −`d_xy_d_centre`).
    pub d_xy_d_point: SMatrix<f64, 2, 3>,
}

impl<const N: usize> Default for ProjectionJacobians<N> {
    fn default() -> Self {
        ProjectionJacobians {
            d_xy_d_io: SMatrix::zeros(),
            d_xy_d_distortion: SMatrix::zeros(),
            d_xy_d_rotation: SMatrix::zeros(),
            d_xy_d_centre: SMatrix::zeros(),
            d_xy_d_point: SMatrix::zeros(),
        }
    }
}

/// The point in photo space, `p = (Nx, Ny, D) = Rᵀ (X − X0)`; the depth D is
/// negative in front of the camera (photo z points back to the centre).
pub fn point_in_photo_space(
    object_from_photo: &Matrix3,
    centre_in_object: &Vector3,
    point_in_object: &Vector3,
) -> Vector3 {
    object_from_photo.transpose() * (point_in_object - centre_in_object)
}

/// Photo coordinates of an object point, given the rotation matrix only (no
/// Jacobians). See [`project`].
pub fn project_with_matrix(
    io: &InteriorOrientation,
    object_from_photo: &Matrix3,
    centre_in_object: &Vector3,
    point_in_object: &Vector3,
) -> Result<Vector2<f64>, GeometryError> {
    let p = point_in_photo_space(object_from_photo, centre_in_object, point_in_object);
    let (xy, _, _) = project_photo_space(io, &p)?;
    Ok(xy)
}

/// `(x, y)`, `∂(x, y)/∂p` and `∂(x, y)/∂(c, x0, y0, k1..p2, b1, b2, aspect)`.
type PhotoSpaceProjection = (Vector2<f64>, SMatrix<f64, 2, 3>, SMatrix<f64, 2, 11>);

/// Projection of the photo-space point p, with its derivatives.
fn project_photo_space(io: &InteriorOrientation, p: &Vector3) -> Result<PhotoSpaceProjection, GeometryError> {
    // A NaN, an infinity or a finite absurdity (1e308) is bad input, not a
    // point behind the camera (the orientation is checked where it enters;
    // what is left is the point).
    const LIMIT: f64 = 2.0 * crate::limits::MAX_OBJECT_COORDINATE;
    if let Some(&value) = p.iter().find(|v| v.is_nan() || v.abs() > LIMIT) {
        return Err(if value.is_finite() {
            GeometryError::OutOfRange {
                what: "object point relative to the projection centre",
                value,
                min: -LIMIT,
                max: LIMIT,
            }
        } else {
            GeometryError::NonFinite {
                what: "object point coordinate",
                value,
            }
        });
    }
    let d = p.z;
    if d >= 0.0 {
        return Err(GeometryError::PointBehindCamera { depth: d });
    }
    let c = io.c;
    let xu = Vector2::new(-c * p.x / d, -c * p.y / d);
    let du_dp = SMatrix::<f64, 2, 3>::new(-c / d, 0.0, c * p.x / (d * d), 0.0, -c / d, c * p.y / (d * d));
    let du_dc = Vector2::new(-p.x / d, -p.y / d);
    let (xd, dxy_du, dxy_dk) = if io.distortion.is_zero() {
        // Zero coefficients still have derivatives (they may be unknowns).
        let dk = io.distortion.correction(&xu).d_undistorted_d_params;
        (xu, Matrix2::identity(), -dk)
    } else {
        let (xd, inv, corr) = distort_with_derivative(io, &xu)?;
        (xd, inv, -(inv * corr.d_undistorted_d_params))
    };
    let mut d_io = SMatrix::<f64, 2, 11>::zeros();
    d_io.fixed_view_mut::<2, 1>(0, 0).copy_from(&(dxy_du * du_dc));
    d_io[(0, 1)] = 1.0;
    d_io[(1, 2)] = 1.0;
    d_io.fixed_view_mut::<2, 8>(0, 3).copy_from(&dxy_dk);
    Ok((Vector2::new(io.x0, io.y0) + xd, dxy_du * du_dp, d_io))
}

/// Photo coordinates of the photo-space point `p` and `∂(x, y)/∂p`, without
/// the interior-orientation derivatives: the lean form for tasks that hold
/// the camera fixed (resection, intersection) and call it per point.
#[inline]
pub fn photo_from_photo_space(
    io: &InteriorOrientation,
    p: &Vector3,
) -> Result<(Vector2<f64>, SMatrix<f64, 2, 3>), GeometryError> {
    let d = p.z;
    if d.is_nan() || d >= 0.0 || !d.is_finite() {
        return Err(GeometryError::PointBehindCamera { depth: d });
    }
    let c = io.c;
    let id = 1.0 / d;
    let xu = Vector2::new(-c * p.x * id, -c * p.y * id);
    let du_dp = SMatrix::<f64, 2, 3>::new(-c * id, 0.0, -xu.x * id, 0.0, -c * id, -xu.y * id);
    if io.distortion.is_zero() {
        return Ok((Vector2::new(io.x0 + xu.x, io.y0 + xu.y), du_dp));
    }
    let (xd, inv, _) = distort_with_derivative(io, &xu)?;
    Ok((Vector2::new(io.x0, io.y0) + xd, inv * du_dp))
}

/// The distorted reduced coordinates `x_d` of the ideal `x_u`, with
/// `∂x_d/∂x_u` by implicit differentiation of `x_d + Δ(x_d; k) = x_u`, and
/// the correction at `x_d` (its parameter derivatives).
fn distort_with_derivative(
    io: &InteriorOrientation,
    xu: &Vector2<f64>,
) -> Result<(Vector2<f64>, Matrix2<f64>, DistortionCorrection), GeometryError> {
    let xd = io.distortion.distort(xu)?;
    let corr = io.distortion.correction(&xd);
    let inv = corr
        .d_undistorted_d_distorted
        .try_inverse()
        .ok_or(GeometryError::DistortionNotInvertible {
            x: xu.x,
            y: xu.y,
            iterations: 0,
        })?;
    Ok((xd, inv, corr))
}

/// Photo coordinates `(x, y)` of `point_in_object` seen from a photo with
/// interior orientation `io`, rotation `rotation` (photo → object) and
/// projection centre `centre_in_object`; optionally all Jacobians, from the
/// same computation so that value and derivatives cannot drift apart.
///
/// `x = x0 + x_d`, `x_d + Δ(x_d) = −c (Nx, Ny)/D`, `(Nx, Ny, D) = Rᵀ (X − X0)`.
/// Rotation Jacobians: `∂p/∂δᵢ = (∂R/∂δᵢ)ᵀ (X − X0)`, chained through
/// `∂(x, y)/∂p`. A point with `D ≥ 0` (behind the camera or in its principal
/// plane) is [`GeometryError::PointBehindCamera`].
///
/// ```
/// use colinear_geometry::{project, InteriorOrientation, rotation::Opk, Vector3};
/// let io = InteriorOrientation::new(152.0, 0.0, 0.0).unwrap();
/// let xy = project(&io, &Opk::new(0.0, 0.0, 0.0), &Vector3::new(0.0, 0.0, 1520.0),
///                  &Vector3::new(100.0, 50.0, 0.0), None).unwrap();
/// assert!((xy.x - 10.0).abs() < 1e-12 && (xy.y - 5.0).abs() < 1e-12);
/// ```
pub fn project<const N: usize, R: RotationParameterisation<N>>(
    io: &InteriorOrientation,
    rotation: &R,
    centre_in_object: &Vector3,
    point_in_object: &Vector3,
    jac: Option<&mut ProjectionJacobians<N>>,
) -> Result<Vector2<f64>, GeometryError> {
    let d_r = if jac.is_some() {
        rotation.d_matrix_d_params()
    } else {
        [Matrix3::zeros(); N]
    };
    project_with_derivatives(io, &rotation.matrix(), &d_r, centre_in_object, point_in_object, jac)
}

/// [`project`] from the rotation matrix R and its derivatives `∂R/∂δᵢ`
/// already computed — a photo's rotation prepared once for all its
/// observations (the adjustment's photo blocks). The same formula:
/// `(x, y) = (x0, y0) + x_d(−c (Nx, Ny)/D)`, `(Nx, Ny, D) = Rᵀ (X − X0)`,
/// rotation Jacobians `∂(x, y)/∂p · (∂R/∂δᵢ)ᵀ (X − X0)`.
pub fn project_with_derivatives<const N: usize>(
    io: &InteriorOrientation,
    object_from_photo: &Matrix3,
    d_cam_to_object: &[Matrix3; N],
    centre_in_object: &Vector3,
    point_in_object: &Vector3,
    jac: Option<&mut ProjectionJacobians<N>>,
) -> Result<Vector2<f64>, GeometryError> {
    let r = object_from_photo;
    let d_object = point_in_object - centre_in_object;
    let p = r.transpose() * d_object;
    let (xy, dxy_dp, d_io) = project_photo_space(io, &p)?;
    if let Some(j) = jac {
        let d_point = dxy_dp * r.transpose();
        j.d_xy_d_point = d_point;
        j.d_xy_d_centre = -d_point;
        j.d_xy_d_io = d_io.fixed_view::<2, 3>(0, 0).into_owned();
        j.d_xy_d_distortion = d_io.fixed_view::<2, 8>(0, 3).into_owned();
        for (i, dr) in d_cam_to_object.iter().enumerate() {
            let dp = dr.transpose() * d_object;
            j.d_xy_d_rotation.set_column(i, &(dxy_dp * dp));
        }
    }
    Ok(xy)
}

/// A ray in object space: `origin + t · direction`, t ≥ 0 in front of the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// The projection centre.
    pub origin: Vector3,
    /// Unit direction in object space.
    pub direction: Vector3,
}

impl Ray {
    /// The point at parameter t.
    pub fn at(&self, t: f64) -> Vector3 {
        self.origin + self.direction * t
    }
}

/// The object-space ray of a measured photo point: direction
/// `R · (x', y', −c)` normalised, `(x', y')` the reduced ideal coordinates
/// (principal point subtracted, distortion corrected).
pub fn photo_ray(
    io: &InteriorOrientation,
    object_from_photo: &Matrix3,
    centre_in_object: &Vector3,
    xy_in_photo: &Vector2<f64>,
) -> Ray {
    let red = io.reduced_ideal_from_photo(xy_in_photo);
    let dir = object_from_photo * Vector3::new(red.x, red.y, -io.c);
    Ray {
        origin: *centre_in_object,
        direction: dir.normalize(),
    }
}

/// Object point of a photo point at a given height Z: the chapter's second
/// form of the collinearity equations (§2),
///
/// ```text
/// X = X0 + (Z − Z0) (r11 x' + r12 y' − r13 c) / (r31 x' + r32 y' − r33 c)
/// Y = Y0 + (Z − Z0) (r21 x' + r22 y' − r23 c) / (r31 x' + r32 y' − r33 c)
/// ```
///
/// Fails if the ray is parallel to the plane or meets it behind the camera.
pub fn object_from_photo_at_z(
    io: &InteriorOrientation,
    object_from_photo: &Matrix3,
    centre_in_object: &Vector3,
    xy_in_photo: &Vector2<f64>,
    z: f64,
) -> Result<Vector3, GeometryError> {
    if !z.is_finite() {
        return Err(GeometryError::NonFinite {
            what: "height Z",
            value: z,
        });
    }
    let red = io.reduced_ideal_from_photo(xy_in_photo);
    let dir = object_from_photo * Vector3::new(red.x, red.y, -io.c);
    if dir.z.abs() <= 1e-12 * dir.norm() {
        return Err(GeometryError::RayParallelToPlane { z });
    }
    let m = (z - centre_in_object.z) / dir.z;
    if m <= 0.0 {
        return Err(GeometryError::IntersectionBehindCamera { z });
    }
    Ok(Vector3::new(
        centre_in_object.x + m * dir.x,
        centre_in_object.y + m * dir.y,
        z,
    ))
}
