//! The precision of three known values: control coordinates, a GNSS
//! centre, IMU angles.

use colinear_geometry::Vector3;
use colinear_lsq::Weight;
use nalgebra::Matrix3;

/// A 3 × 3 covariance, symmetric positive definite; per-axis sigmas are
/// its diagonal case. A full one arises when known values are carried from
/// another frame (a CRS into the local frame, docs/formats.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sigma3 {
    covariance: Matrix3<f64>,
    /// `L` with `Lᵀ L = Σ⁻¹`, formed once the covariance is accepted.
    root: Matrix3<f64>,
}

impl Sigma3 {
    /// Per-axis sigmas. The readers check each > 0 and finite; a value that
    /// is not gives infinite or NaN weights, which the engine refuses.
    pub fn axes(sigmas: Vector3) -> Self {
        Sigma3 {
            covariance: Matrix3::from_diagonal(&sigmas.component_mul(&sigmas)),
            root: Matrix3::from_diagonal(&sigmas.map(|s| 1.0 / s)),
        }
    }

    /// A full covariance; None unless finite, symmetric (to 1e-9 of its
    /// diagonal) and positive definite, with a finite weight.
    pub fn covariance(c: Matrix3<f64>) -> Option<Self> {
        let scale = c.diagonal().amax();
        let symmetric = (c - c.transpose()).amax() <= 1e-9 * scale;
        if !(c.iter().all(|v| v.is_finite()) && symmetric && scale > 0.0) {
            return None;
        }
        let c = (c + c.transpose()) * 0.5;
        // Σ = G Gᵀ (Cholesky): L = G⁻¹ gives Lᵀ L = G⁻ᵀ G⁻¹ = Σ⁻¹.
        let root = c.cholesky()?.l().try_inverse()?;
        root.iter()
            .all(|v| v.is_finite())
            .then_some(Sigma3 { covariance: c, root })
    }

    /// The covariance matrix.
    pub fn matrix(&self) -> Matrix3<f64> {
        self.covariance
    }

    /// The standard deviation of each value (square roots of the diagonal).
    pub fn axis_sigmas(&self) -> Vector3 {
        self.covariance.diagonal().map(f64::sqrt)
    }

    /// True when the values are uncorrelated (per-axis sigmas).
    pub fn is_diagonal(&self) -> bool {
        let c = &self.covariance;
        c[(0, 1)] == 0.0 && c[(0, 2)] == 0.0 && c[(1, 2)] == 0.0
    }

    /// The engine's weight `L` with `Lᵀ L = Σ⁻¹` (row-major when full).
    pub fn weight(&self) -> Weight {
        if self.is_diagonal() {
            return Weight::Diagonal(self.root.diagonal().iter().copied().collect());
        }
        Weight::Full(self.root.transpose().iter().copied().collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_weight_whitens_the_covariance() {
        let c = Matrix3::new(4.0, 1.0, 0.5, 1.0, 9.0, -2.0, 0.5, -2.0, 16.0);
        let s = Sigma3::covariance(c).unwrap();
        let Weight::Full(l) = s.weight() else {
            panic!("a full weight")
        };
        let l = Matrix3::from_row_slice(&l);
        assert!((l * c * l.transpose() - Matrix3::identity()).amax() < 1e-12);
        assert_eq!(s.axis_sigmas(), Vector3::new(2.0, 3.0, 4.0));
        let d = Sigma3::axes(Vector3::new(0.1, 0.2, 0.4));
        assert!(d.is_diagonal());
        assert_eq!(d.weight(), Weight::Diagonal(vec![10.0, 5.0, 2.5]));
    }

    #[test]
    fn a_covariance_not_positive_definite_is_refused() {
        assert!(Sigma3::covariance(Matrix3::new(1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0)).is_none());
        assert!(Sigma3::covariance(Matrix3::new(1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)).is_none());
        assert!(Sigma3::covariance(Matrix3::from_element(f64::NAN)).is_none());
    }
}
