//! The chapter's unit quaternion.

use super::{check_finite, check_rotation, Matrix3, Rotation, RotationParameterisation};
use crate::GeometryError;
use nalgebra::SVector;
use std::ops::Mul;

/// Unit quaternion (q0 scalar; q1, q2, q3 vector) with the chapter's matrix
///
/// ```text
/// R(q) = [[q0²+q1²−q2²−q3²,  2(q1q2+q0q3),     2(q1q3−q0q2)],
///         [2(q1q2−q0q3),     q0²−q1²+q2²−q3²,  2(q2q3+q0q1)],
///         [2(q1q3+q0q2),     2(q2q3−q0q1),     q0²−q1²−q2²+q3²]]
/// ```
///
/// R maps photo space into object space. This is the Hamilton matrix of the
/// *conjugate* quaternion: `R(q) = H(q)ᵀ`, the matrix whose derivatives are
/// the chapter's coefficients k14..k27 (see `docs/conventions.md`). The
/// algebraic matrix equals `|q|² ·` a rotation, so the projection is
/// invariant to the scale of q; colinear stores q normalised, with q0 ≥ 0
/// after conversions from a matrix.
///
/// Composition: `(a * b).matrix() == a.matrix() * b.matrix()`, which is the
/// Hamilton product `b ⊗ a` of the stored components.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitQuaternion {
    q: [f64; 4],
}

impl UnitQuaternion {
    /// The identity rotation (1, 0, 0, 0).
    pub fn identity() -> Self {
        UnitQuaternion {
            q: [1.0, 0.0, 0.0, 0.0],
        }
    }

    /// Normalises (q0, q1, q2, q3). Fails on zero norm or non-finite input.
    pub fn new(q0: f64, q1: f64, q2: f64, q3: f64) -> Result<Self, GeometryError> {
        check_finite("quaternion component", &[q0, q1, q2, q3])?;
        let n = (q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3).sqrt();
        if n < 1e-300 || !n.is_finite() {
            return Err(GeometryError::ZeroQuaternion);
        }
        Ok(UnitQuaternion {
            q: [q0 / n, q1 / n, q2 / n, q3 / n],
        })
    }

    /// The components (q0, q1, q2, q3).
    pub fn as_array(&self) -> [f64; 4] {
        self.q
    }

    /// The chapter's algebraic matrix of any (not necessarily unit) q.
    pub fn algebraic_matrix(q: &[f64; 4]) -> Matrix3 {
        let [q0, q1, q2, q3] = *q;
        Matrix3::new(
            q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3,
            2.0 * (q1 * q2 + q0 * q3),
            2.0 * (q1 * q3 - q0 * q2),
            2.0 * (q1 * q2 - q0 * q3),
            q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3,
            2.0 * (q2 * q3 + q0 * q1),
            2.0 * (q1 * q3 + q0 * q2),
            2.0 * (q2 * q3 - q0 * q1),
            q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3,
        )
    }

    /// `∂R/∂qᵢ` of the algebraic matrix (the chapter's linearisation).
    pub fn d_algebraic_matrix_d_q(q: &[f64; 4]) -> [Matrix3; 4] {
        let [q0, q1, q2, q3] = *q;
        let m = |a: [f64; 9]| Matrix3::from_row_slice(&a) * 2.0;
        [
            m([q0, q3, -q2, -q3, q0, q1, q2, -q1, q0]),
            m([q1, q2, q3, q2, -q1, q0, q3, -q0, -q1]),
            m([-q2, q1, -q0, q1, q2, q3, q0, q3, -q2]),
            m([-q3, q0, q1, -q0, -q3, q2, q1, q2, q3]),
        ]
    }

    /// The conjugate (inverse rotation).
    pub fn conjugate(&self) -> Self {
        let [a, b, c, d] = self.q;
        UnitQuaternion { q: [a, -b, -c, -d] }
    }
}

fn hamilton(a: &[f64; 4], b: &[f64; 4]) -> [f64; 4] {
    let [a0, a1, a2, a3] = *a;
    let [b0, b1, b2, b3] = *b;
    [
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
        a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
        a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
    ]
}

impl Mul for UnitQuaternion {
    type Output = UnitQuaternion;
    /// `R(a * b) = R(a) R(b)`.
    fn mul(self, rhs: UnitQuaternion) -> UnitQuaternion {
        let [a, b, c, d] = hamilton(&rhs.q, &self.q);
        // Renormalise: products drift from unit norm by rounding.
        UnitQuaternion::new(a, b, c, d).unwrap_or_else(|_| UnitQuaternion::identity())
    }
}

impl Rotation for UnitQuaternion {
    fn matrix(&self) -> Matrix3 {
        UnitQuaternion::algebraic_matrix(&self.q)
    }

    /// Shepperd's method on `Rᵀ` (the Hamilton matrix of q), choosing the
    /// largest pivot for accuracy; the result has q0 ≥ 0.
    fn try_from_matrix(r: &Matrix3) -> Result<Self, GeometryError> {
        check_rotation(r)?;
        let m = r.transpose();
        let tr = m.trace();
        let q = if tr > 0.0 {
            let s = 2.0 * (tr + 1.0).sqrt();
            [
                0.25 * s,
                (m[(2, 1)] - m[(1, 2)]) / s,
                (m[(0, 2)] - m[(2, 0)]) / s,
                (m[(1, 0)] - m[(0, 1)]) / s,
            ]
        } else if m[(0, 0)] > m[(1, 1)] && m[(0, 0)] > m[(2, 2)] {
            let s = 2.0 * (1.0 + m[(0, 0)] - m[(1, 1)] - m[(2, 2)]).sqrt();
            [
                (m[(2, 1)] - m[(1, 2)]) / s,
                0.25 * s,
                (m[(0, 1)] + m[(1, 0)]) / s,
                (m[(0, 2)] + m[(2, 0)]) / s,
            ]
        } else if m[(1, 1)] > m[(2, 2)] {
            let s = 2.0 * (1.0 + m[(1, 1)] - m[(0, 0)] - m[(2, 2)]).sqrt();
            [
                (m[(0, 2)] - m[(2, 0)]) / s,
                (m[(0, 1)] + m[(1, 0)]) / s,
                0.25 * s,
                (m[(1, 2)] + m[(2, 1)]) / s,
            ]
        } else {
            let s = 2.0 * (1.0 + m[(2, 2)] - m[(0, 0)] - m[(1, 1)]).sqrt();
            [
                (m[(1, 0)] - m[(0, 1)]) / s,
                (m[(0, 2)] + m[(2, 0)]) / s,
                (m[(1, 2)] + m[(2, 1)]) / s,
                0.25 * s,
            ]
        };
        let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
        UnitQuaternion::new(sign * q[0], sign * q[1], sign * q[2], sign * q[3])
    }
}

impl RotationParameterisation<4> for UnitQuaternion {
    /// Derivatives of the normalised matrix `R(q)/|q|²` under the additive
    /// update: `∂R/∂qᵢ (algebraic) − 2 qᵢ R`. The extra term is along R
    /// itself, to which the collinearity equations are blind, so projection
    /// derivatives equal the chapter's k14..k27. The four are rank 3: the
    /// adjustment adds the condition `q · dq = 0`.
    fn d_matrix_d_params(&self) -> [Matrix3; 4] {
        let r = self.matrix();
        let d = UnitQuaternion::d_algebraic_matrix_d_q(&self.q);
        [0, 1, 2, 3].map(|i| d[i] - r * (2.0 * self.q[i]))
    }

    /// Additive on the four components, then renormalised.
    fn plus(&self, d: &SVector<f64, 4>) -> Self {
        let [a, b, c, e] = self.q;
        UnitQuaternion::new(a + d[0], b + d[1], c + d[2], e + d[3]).unwrap_or(*self)
    }

    fn params(&self) -> SVector<f64, 4> {
        SVector::from(self.q)
    }
}
