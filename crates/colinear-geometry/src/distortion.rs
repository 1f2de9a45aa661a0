//! Brown's lens distortion, in the photogrammetric *correction* form.

use crate::GeometryError;
use nalgebra::{Matrix2, SMatrix, Vector2};

/// Largest residual (photo units, e.g. mm) accepted when inverting the
/// correction in [`BrownDistortion::distort`]: 1e-12 mm is 1 pm, far below
/// any measurement.
pub const DISTORT_TOLERANCE: f64 = 1e-12;
/// Iteration limit of the inversion (Newton converges in 2–5 on real lenses).
pub const DISTORT_MAX_ITERATIONS: usize = 50;

/// Brown's radial (k1, k2, k3) and decentring (p1, p2) distortion, in photo
/// units (k1 in 1/mm², k2 in 1/mm⁴, k3 in 1/mm⁶, p1, p2 in 1/mm when photo
/// coordinates are in mm), acting on coordinates reduced to the principal
/// point, y up.
///
/// The formula gives the **correction** that turns a measured (distorted)
/// reduced point `x_d` into the ideal one that obeys collinearity, as in
/// PhotoModeler, Australis and DBAT:
///
/// ```text
/// r² = x_d² + y_d²
/// x_u = x_d + x_d (k1 r² + k2 r⁴ + k3 r⁶) + p1 (r² + 2 x_d²) + 2 p2 x_d y_d
/// y_u = y_d + y_d (k1 r² + k2 r⁴ + k3 r⁶) + p2 (r² + 2 y_d²) + 2 p1 x_d y_d
/// ```
///
/// [`undistort`](Self::undistort) evaluates it; [`distort`](Self::distort)
/// inverts it by Newton's method to [`DISTORT_TOLERANCE`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BrownDistortion {
    /// Radial, r² term.
    pub k1: f64,
    /// Radial, r⁴ term.
    pub k2: f64,
    /// Radial, r⁶ term.
    pub k3: f64,
    /// Decentring, first.
    pub p1: f64,
    /// Decentring, second.
    pub p2: f64,
}

/// The arithmetic the Brown formula needs, so that [`brown_correction`] is
/// written once for one number (`f64`) and for the lanes of a vector unit
/// (`colinear-photogrammetry`'s fast resection implements it on pulp's
/// registers, with fused multiply-adds).
pub trait BrownArithmetic: Copy {
    /// The constant `v` in this arithmetic.
    fn lit(self, v: f64) -> Self;
    /// `self + o`.
    fn add(self, o: Self) -> Self;
    /// `self · o`.
    fn mul(self, o: Self) -> Self;
    /// `self · a + b` (fused where the arithmetic is).
    fn mul_add(self, a: Self, b: Self) -> Self;
}

/// One number: plain (unfused) multiply and add.
impl BrownArithmetic for f64 {
    #[inline(always)]
    fn lit(self, v: f64) -> f64 {
        v
    }
    #[inline(always)]
    fn add(self, o: f64) -> f64 {
        self + o
    }
    #[inline(always)]
    fn mul(self, o: f64) -> f64 {
        self * o
    }
    #[inline(always)]
    fn mul_add(self, a: f64, b: f64) -> f64 {
        self * a + b
    }
}

/// Brown's correction `Δ(x_d) = (dx, dy)` at the reduced distorted point
/// (x, y) and `∂x_u/∂x_d = [jxx, jxy, jyx, jyy]` (row-major), for the
/// coefficients `k = [k1, k2, k3, p1, p2]`:
///
/// ```text
/// r² = x² + y²,  ρ = r² (k1 + r² (k2 + r² k3)),  ρ' = dρ/d(r²) = k1 + r² (2 k2 + 3 k3 r²)
/// dx = x ρ + p1 (r² + 2x²) + 2 p2 x y        dy = y ρ + p2 (r² + 2y²) + 2 p1 x y
/// jxx = 1 + ρ + 2x² ρ' + 6 p1 x + 2 p2 y      jxy = 2xy ρ' + 2 (p1 y + p2 x)
/// jyx = 2xy ρ' + 2 (p2 x + p1 y)              jyy = 1 + ρ + 2y² ρ' + 6 p2 y + 2 p1 x
/// ```
#[inline(always)]
pub fn brown_correction<T: BrownArithmetic>(k: [T; 5], x: T, y: T) -> (T, T, [T; 4]) {
    let [k1, k2, k3, p1, p2] = k;
    let c = |v: f64| x.lit(v);
    let (xx, yy, xy) = (x.mul(x), y.mul(y), x.mul(y));
    let r2 = xx.add(yy);
    let radial = r2.mul(r2.mul_add(r2.mul_add(k3, k2), k1));
    let d_radial = r2.mul_add(c(3.0).mul_add(k3.mul(r2), c(2.0).mul(k2)), k1);
    let two_p2_xy = c(2.0).mul(p2.mul(xy));
    let two_p1_xy = c(2.0).mul(p1.mul(xy));
    let dx = x.mul(radial).add(p1.mul_add(c(2.0).mul_add(xx, r2), two_p2_xy));
    let dy = y.mul(radial).add(p2.mul_add(c(2.0).mul_add(yy, r2), two_p1_xy));
    let base = c(1.0).add(radial);
    let jxx = c(2.0)
        .mul(xx)
        .mul_add(d_radial, base)
        .add(c(6.0).mul(p1.mul(x)).add(c(2.0).mul(p2.mul(y))));
    let cross = c(2.0).mul(xy).mul(d_radial);
    let jxy = cross.add(c(2.0).mul(p1.mul_add(y, p2.mul(x))));
    let jyx = cross.add(c(2.0).mul(p2.mul_add(x, p1.mul(y))));
    let jyy = c(2.0)
        .mul(yy)
        .mul_add(d_radial, base)
        .add(c(6.0).mul(p2.mul(y)).add(c(2.0).mul(p1.mul(x))));
    (dx, dy, [jxx, jxy, jyx, jyy])
}

/// The correction `Δ(x_d)` and its derivatives.
#[derive(Debug, Clone, Copy)]
pub struct DistortionCorrection {
    /// `x_u − x_d`.
    pub delta: Vector2<f64>,
    /// `∂x_u/∂x_d = I + ∂Δ/∂x_d`.
    pub d_undistorted_d_distorted: Matrix2<f64>,
    /// `∂x_u/∂(k1, k2, k3, p1, p2)`.
    pub d_undistorted_d_params: SMatrix<f64, 2, 5>,
}

impl BrownDistortion {
    /// No distortion.
    pub fn none() -> Self {
        Self::default()
    }

    /// From (k1, k2, k3, p1, p2).
    pub fn from_array(a: [f64; 5]) -> Self {
        BrownDistortion {
            k1: a[0],
            k2: a[1],
            k3: a[2],
            p1: a[3],
            p2: a[4],
        }
    }

    /// (k1, k2, k3, p1, p2).
    pub fn to_array(&self) -> [f64; 5] {
        [self.k1, self.k2, self.k3, self.p1, self.p2]
    }

    /// True when every coefficient is zero.
    pub fn is_zero(&self) -> bool {
        self.to_array().iter().all(|&v| v == 0.0)
    }

    /// The correction at a distorted reduced point, with its derivatives
    /// (the formula is [`brown_correction`], written once for this and for
    /// the four-lane kernels of the fast resection).
    pub fn correction(&self, xd: &Vector2<f64>) -> DistortionCorrection {
        let (x, y) = (xd.x, xd.y);
        let (dx, dy, [dxx, dxy, dyx, dyy]) = brown_correction(self.to_array(), x, y);
        let delta = Vector2::new(dx, dy);
        let r2 = x * x + y * y;
        let (r4, r6) = (r2 * r2, r2 * r2 * r2);
        let d_params = SMatrix::<f64, 2, 5>::new(
            x * r2,
            x * r4,
            x * r6,
            r2 + 2.0 * x * x,
            2.0 * x * y,
            y * r2,
            y * r4,
            y * r6,
            2.0 * x * y,
            r2 + 2.0 * y * y,
        );
        DistortionCorrection {
            delta,
            d_undistorted_d_distorted: Matrix2::new(dxx, dxy, dyx, dyy),
            d_undistorted_d_params: d_params,
        }
    }

    /// Ideal reduced point from a measured (distorted) one: `x_d + Δ(x_d)`.
    pub fn undistort(&self, xd: &Vector2<f64>) -> Vector2<f64> {
        xd + self.correction(xd).delta
    }

    /// Measured (distorted) reduced point whose correction gives `xu`: solves
    /// `x_d + Δ(x_d) = x_u` by Newton's method from `x_d = x_u`, to a residual
    /// of [`DISTORT_TOLERANCE`]` · (1 + |x_u|)`. A root where the lens folds
    /// over (`det ∂x_u/∂x_d ≤ 0`) or that moves the point by more than its
    /// own radius is refused as [`GeometryError::DistortionNotInvertible`].
    pub fn distort(&self, xu: &Vector2<f64>) -> Result<Vector2<f64>, GeometryError> {
        if self.is_zero() {
            return Ok(*xu);
        }
        let mut xd = *xu;
        let mut iterations = 0;
        while iterations < DISTORT_MAX_ITERATIONS {
            iterations += 1;
            let corr = self.correction(&xd);
            let residual = xd + corr.delta - xu;
            if residual.norm() <= DISTORT_TOLERANCE * (1.0 + xu.norm()) {
                // Only the root on the lens' monotone branch is the image:
                // beyond the fold radius (det ≤ 0) lie spurious roots of the
                // polynomial, as do "corrections" larger than the point (the
                // principal point itself is its own image: no correction).
                let shift = (xd - xu).norm();
                if corr.d_undistorted_d_distorted.determinant() > 0.0 && (shift < xu.norm() || shift == 0.0) {
                    return Ok(xd);
                }
                break;
            }
            let step = corr.d_undistorted_d_distorted.try_inverse().map(|inv| inv * residual);
            match step {
                Some(s) if s.iter().all(|v| v.is_finite()) => xd -= s,
                _ => break,
            }
        }
        Err(GeometryError::DistortionNotInvertible {
            x: xu.x,
            y: xu.y,
            iterations,
        })
    }
}
