//! Rotation vectors (Rodrigues), for interchange with BAL, COLMAP, OpenCV.

use super::{check_finite, check_rotation, skew, Matrix3, Rotation, Vector3};
use crate::GeometryError;

/// Below this angle (rad) `exp` and `log` use Taylor series: the closed forms
/// divide 0 by 0 at θ = 0 and lose digits in `1 − cos θ` near it. At 1e-4 the
/// truncated terms are < θ⁶/5040 ≈ 2e-28.
const SMALL_ANGLE: f64 = 1e-4;

/// A rotation vector `v = θ a` (unit axis a, angle θ in radians), meaning the
/// matrix `R = exp([v]×) = I + (sin θ/θ) [v]× + ((1 − cos θ)/θ²) [v]×²`.
///
/// Like every rotation in colinear it stands for R (photo → object) unless a
/// name says otherwise. BAL stores `Rᵀ` (its camera frame is the photo
/// frame: looking down −z); OpenCV and COLMAP store `diag(1, −1, −1) · Rᵀ`
/// (z forward, y down). See `docs/conventions.md`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AngleAxis {
    /// The rotation vector θ a (radians).
    pub vector: Vector3,
}

impl AngleAxis {
    /// From a rotation vector (radians).
    pub fn from_vector(vector: Vector3) -> Self {
        AngleAxis { vector }
    }

    /// Checks that the components are finite.
    pub fn try_from_vector(vector: Vector3) -> Result<Self, GeometryError> {
        check_finite("rotation vector component", vector.as_slice())?;
        Ok(AngleAxis { vector })
    }

    /// The angle θ = |v| (radians).
    pub fn angle(&self) -> f64 {
        self.vector.norm()
    }
}

impl Rotation for AngleAxis {
    fn matrix(&self) -> Matrix3 {
        let t2 = self.vector.norm_squared();
        let t = t2.sqrt();
        let (a, b) = if t < SMALL_ANGLE {
            (1.0 - t2 / 6.0 + t2 * t2 / 120.0, 0.5 - t2 / 24.0 + t2 * t2 / 720.0)
        } else {
            (t.sin() / t, (1.0 - t.cos()) / t2)
        };
        let k = skew(&self.vector);
        Matrix3::identity() + k * a + k * k * b
    }

    /// The logarithm, θ in [0, π]. Near θ = π, where `R − Rᵀ` vanishes, the
    /// axis comes from the symmetric part `R + Rᵀ = 2 cos θ I + 2(1 − cos θ) a aᵀ`.
    fn try_from_matrix(r: &Matrix3) -> Result<Self, GeometryError> {
        check_rotation(r)?;
        let w = Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]);
        let sin_t = 0.5 * w.norm();
        let cos_t = (0.5 * (r.trace() - 1.0)).clamp(-1.0, 1.0);
        let t = sin_t.atan2(cos_t);
        if t < SMALL_ANGLE {
            return Ok(AngleAxis::from_vector(w * (0.5 * (1.0 + t * t / 6.0))));
        }
        if cos_t > -0.9 {
            return Ok(AngleAxis::from_vector(w * (0.5 * t / sin_t)));
        }
        let s = (r + r.transpose() - Matrix3::identity() * (2.0 * cos_t)) / (2.0 * (1.0 - cos_t));
        let i = (0..3).max_by(|&a, &b| s[(a, a)].total_cmp(&s[(b, b)])).unwrap_or(0);
        let mut axis: Vector3 = s.column(i).into_owned() / s[(i, i)].max(f64::MIN_POSITIVE).sqrt();
        axis.normalize_mut();
        if axis.dot(&w) < 0.0 {
            axis = -axis;
        }
        Ok(AngleAxis::from_vector(axis * t))
    }
}

/// The right Jacobian of SO(3) at φ: `Exp(φ + δ) ≈ Exp(φ) Exp(J_r(φ) δ)`,
///
/// `J_r(φ) = I − ((1 − cos θ)/θ²) [φ]× + ((θ − sin θ)/θ³) [φ]×²`, θ = |φ|.
/// The left Jacobian is `J_l(φ) = J_r(−φ) = J_r(φ)ᵀ`: `Exp(φ + δ) ≈
/// Exp(J_l(φ) δ) Exp(φ)` (Sola, Deray, Atchuthan 2018, eqs. 143–146).
pub fn right_jacobian(phi: &Vector3) -> Matrix3 {
    let t2 = phi.norm_squared();
    let t = t2.sqrt();
    let k = skew(phi);
    let (a, b) = if t < SMALL_ANGLE {
        (0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0)
    } else {
        ((1.0 - t.cos()) / t2, (t - t.sin()) / (t2 * t))
    };
    Matrix3::identity() - k * a + k * k * b
}

/// The inverse of [`right_jacobian`]:
/// `J_r⁻¹(φ) = I + ½ [φ]× + (1/θ² − (1 + cos θ)/(2 θ sin θ)) [φ]×²`,
/// for θ < π (at π the rotation's logarithm is not differentiable).
pub fn right_jacobian_inverse(phi: &Vector3) -> Matrix3 {
    let t2 = phi.norm_squared();
    let t = t2.sqrt();
    let k = skew(phi);
    let b = if t < SMALL_ANGLE {
        1.0 / 12.0 + t2 / 720.0
    } else {
        1.0 / t2 - (1.0 + t.cos()) / (2.0 * t * t.sin())
    };
    Matrix3::identity() + k * 0.5 + k * k * b
}
