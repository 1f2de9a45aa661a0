//! The camera model of Bundle Adjustment in the Large (Agarwal et al. 2010):
//! nine parameters per camera — rotation vector ω (world → camera), t, f,
//! k1, k2 — looking down −z:
//!
//! ```text
//! P = R(ω) X + t,   p = −(P.x, P.y) / P.z,   r² = |p|²,
//! u = f · (1 + k1 r² + k2 r⁴) · p
//! ```
//!
//! (`R(ω) = exp([ω]×)`; BAL's rotation is colinear's Rᵀ, see
//! `docs/conventions.md`.) Jacobians with respect to the nine camera
//! parameters and the point, from one function; the rotation-vector
//! derivative is `∂(R v)/∂ω = −R [v]× J_r(ω)` with the right Jacobian of
//! SO(3), `J_r(ω) = I − ((1 − cos θ)/θ²) [ω]× + ((θ − sin θ)/θ³) [ω]×²`.

use crate::rotation::{skew, AngleAxis, Matrix3, Rotation, Vector3};
use crate::{GeometryError, Vector2};
use nalgebra::SMatrix;

pub use crate::rotation::right_jacobian;

/// Jacobians of a BAL projection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalJacobians {
    /// `∂u/∂(ω, t, f, k1, k2)` (2 × 9).
    pub d_uv_d_camera: SMatrix<f64, 2, 9>,
    /// `∂u/∂X` (2 × 3).
    pub d_uv_d_point: SMatrix<f64, 2, 3>,
}

/// A BAL camera prepared for projecting many points: `R(ω)` and `J_r(ω)`
/// are computed once (they cost two transcendental pairs), so each
/// observation is a handful of fixed-size products.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BalCamera {
    /// `R(ω)`, world → camera.
    pub cam_from_object: Matrix3,
    /// `J_r(ω)`.
    pub right_jacobian: Matrix3,
    /// t.
    pub translation: Vector3,
    /// f, k1, k2.
    pub f: f64,
    /// Radial distortion coefficients.
    pub k1: f64,
    /// Radial distortion coefficients.
    pub k2: f64,
}

impl BalCamera {
    /// Prepares `camera` = [ω, t, f, k1, k2].
    pub fn new(camera: &[f64; 9]) -> Self {
        let w = Vector3::new(camera[0], camera[1], camera[2]);
        BalCamera {
            cam_from_object: AngleAxis::from_vector(w).matrix(),
            right_jacobian: right_jacobian(&w),
            translation: Vector3::new(camera[3], camera[4], camera[5]),
            f: camera[6],
            k1: camera[7],
            k2: camera[8],
        }
    }

    /// The projection of `point_in_world` and whether it lies behind the
    /// camera (P.z ≥ 0, projected all the same as Ceres' BAL example does);
    /// `None` when P.z is 0 or not finite.
    #[inline]
    pub fn project(&self, point_in_world: &Vector3, jac: Option<&mut BalJacobians>) -> Option<(Vector2<f64>, bool)> {
        let r = &self.cam_from_object;
        let p3 = r * point_in_world + self.translation;
        let (f, k1, k2) = (self.f, self.k1, self.k2);
        if p3.z == 0.0 || !p3.z.is_finite() {
            return None;
        }
        let iz = 1.0 / p3.z;
        let p = Vector2::new(-p3.x * iz, -p3.y * iz);
        let r2 = p.norm_squared();
        let d = 1.0 + r2 * (k1 + k2 * r2);
        let uv = p * (f * d);
        if let Some(j) = jac {
            // ∂p/∂P3
            let dp_dp3 = SMatrix::<f64, 2, 3>::new(-iz, 0.0, p3.x * iz * iz, 0.0, -iz, p3.y * iz * iz);
            // ∂u/∂p = f (d I + p ∂d/∂p),  ∂d/∂p = (k1 + 2 k2 r²) 2 pᵀ
            let dd = 2.0 * (k1 + 2.0 * k2 * r2);
            let du_dp = nalgebra::Matrix2::identity() * (f * d) + (p * p.transpose()) * (f * dd);
            let du_dp3 = du_dp * dp_dp3;
            let du_dx = du_dp3 * r;
            let d_rot = -(du_dx * skew(point_in_world) * self.right_jacobian);
            j.d_uv_d_camera.fixed_view_mut::<2, 3>(0, 0).copy_from(&d_rot);
            j.d_uv_d_camera.fixed_view_mut::<2, 3>(0, 3).copy_from(&du_dp3);
            j.d_uv_d_camera.set_column(6, &(p * d));
            j.d_uv_d_camera.set_column(7, &(p * (f * r2)));
            j.d_uv_d_camera.set_column(8, &(p * (f * r2 * r2)));
            j.d_uv_d_point = du_dx;
        }
        Some((uv, p3.z >= 0.0))
    }
}

/// The BAL projection of `point` by `camera` = [ω, t, f, k1, k2] (see
/// [`BalCamera::project`]); `behind` tells the caller whether P.z ≥ 0.
pub fn bal_project(
    camera: &[f64; 9],
    point: &Vector3,
    jac: Option<&mut BalJacobians>,
) -> Result<(Vector2<f64>, bool), GeometryError> {
    let cam = BalCamera::new(camera);
    cam.project(point, jac).ok_or_else(|| GeometryError::PointBehindCamera {
        depth: (cam.cam_from_object * point + cam.translation).z,
    })
}
