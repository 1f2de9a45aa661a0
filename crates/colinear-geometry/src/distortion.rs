//! Brown's lens distortion, in the photogrammetric *correction* form.

use crate::GeometryError;
use nalgebra::{Matrix2, SMatrix, Vector2};

/// Largest residual (photo units, e.g. mm) accepted when inverting the
/// correction in [`BrownDistortion::distort`]: 1e-12 mm is 1 pm, far below
/// any measurement.
pub const DISTORT_TOLERANCE: f64 = 1e-12;
/// Iteration limit of the inversion (Newton converges in 2–5 on real lenses).
pub const DISTORT_MAX_ITERATIONS: usize = 50;

/// Brown's radial (k1, k2, k3) and decentring (p1, p2) distortion with
/// Fraser's affinity and shear (b1, b2) and the aspect of DBAT and
/// PhotoModeler, in photo units (k1 in 1/mm², k2 in 1/mm⁴, k3 in 1/mm⁶,
/// p1, p2 in 1/mm when photo coordinates are in mm; b1, b2 and the aspect
/// have no unit), acting on coordinates reduced to the principal point,
/// y up.
///
/// The formula gives the **correction** that turns a measured (distorted)
/// reduced point `x_d = x_measured − (x0, y0)` into the ideal one that
/// obeys collinearity, as in PhotoModeler, Australis and DBAT. The aspect
/// scales the reduced x before the lens correction (DBAT's backward model 3,
/// whose pixel is `(1 + aspect)` times as wide as it is said to be); Brown's
/// terms and Fraser's b1, b2 act on that point `a`:
///
/// ```text
/// a   = ((1 + aspect) x_d, y_d),   r² = a_x² + a_y²
/// x_u = a_x + a_x (k1 r² + k2 r⁴ + k3 r⁶) + p1 (r² + 2 a_x²) + 2 p2 a_x a_y + b1 a_x + b2 a_y
/// y_u = a_y + a_y (k1 r² + k2 r⁴ + k3 r⁶) + p2 (r² + 2 a_y²) + 2 p1 a_x a_y
/// ```
///
/// With the aspect zero, `a = x_d` and this is Fraser's (1997) model. The
/// aspect and b1 both stretch x and differ only in whether the lens sees
/// the stretched point: a network hardly separates them (the adjustment's
/// findings say so), and one of the two is estimated.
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
    /// Fraser's affinity: `b1 a_x` added to x.
    pub b1: f64,
    /// Fraser's shear: `b2 a_y` added to x.
    pub b2: f64,
    /// DBAT's and PhotoModeler's aspect: the reduced x scaled by
    /// `1 + aspect` before the correction.
    pub aspect: f64,
}

/// The names of [`BrownDistortion::to_array`]'s entries, in order.
pub const DISTORTION_PARAMETERS: [&str; 8] = ["k1", "k2", "k3", "p1", "p2", "b1", "b2", "aspect"];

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

/// The correction `Δ(x_d) = x_u − x_d` at the reduced distorted point
/// (x, y) and `∂x_u/∂x_d = [jxx, jxy, jyx, jyy]` (row-major), for the
/// coefficients `k = [k1, k2, k3, p1, p2, b1, b2, aspect]`
/// ([`BrownDistortion`]'s formula). With `a = ((1 + aspect) x, y)` and
/// Brown's terms at a:
///
/// ```text
/// r² = a_x² + a_y²,  ρ = r² (k1 + r² (k2 + r² k3)),  ρ' = dρ/d(r²) = k1 + r² (2 k2 + 3 k3 r²)
/// dx = aspect x + a_x ρ + p1 (r² + 2a_x²) + 2 p2 a_x a_y + b1 a_x + b2 a_y
/// dy = a_y ρ + p2 (r² + 2a_y²) + 2 p1 a_x a_y
/// ∂x_u/∂a:  bxx = 1 + ρ + 2a_x² ρ' + 6 p1 a_x + 2 p2 a_y + b1    bxy = 2a_x a_y ρ' + 2 (p1 a_y + p2 a_x) + b2
///           byx = 2a_x a_y ρ' + 2 (p2 a_x + p1 a_y)              byy = 1 + ρ + 2a_y² ρ' + 6 p2 a_y + 2 p1 a_x
/// jxx = (1 + aspect) bxx,  jxy = bxy,  jyx = (1 + aspect) byx,  jyy = byy
/// ```
#[inline(always)]
pub fn brown_correction<T: BrownArithmetic>(k: [T; 8], x: T, y: T) -> (T, T, [T; 4]) {
    let [k1, k2, k3, p1, p2, b1, b2, aspect] = k;
    let c = |v: f64| x.lit(v);
    let stretch = c(1.0).add(aspect);
    let (ax, ay) = (x.mul(stretch), y);
    let (xx, yy, xy) = (ax.mul(ax), ay.mul(ay), ax.mul(ay));
    let r2 = xx.add(yy);
    let radial = r2.mul(r2.mul_add(r2.mul_add(k3, k2), k1));
    let d_radial = r2.mul_add(c(3.0).mul_add(k3.mul(r2), c(2.0).mul(k2)), k1);
    let two_p2_xy = c(2.0).mul(p2.mul(xy));
    let two_p1_xy = c(2.0).mul(p1.mul(xy));
    let affine = b1.mul_add(ax, b2.mul(ay));
    let lens_x = ax.mul(radial).add(p1.mul_add(c(2.0).mul_add(xx, r2), two_p2_xy));
    let dx = aspect.mul_add(x, lens_x.add(affine));
    let dy = ay.mul(radial).add(p2.mul_add(c(2.0).mul_add(yy, r2), two_p1_xy));
    let base = c(1.0).add(radial);
    let bxx = c(2.0)
        .mul(xx)
        .mul_add(d_radial, base)
        .add(c(6.0).mul(p1.mul(ax)).add(c(2.0).mul(p2.mul(ay))))
        .add(b1);
    let cross = c(2.0).mul(xy).mul(d_radial);
    let bxy = cross.add(c(2.0).mul(p1.mul_add(ay, p2.mul(ax)))).add(b2);
    let byx = cross.add(c(2.0).mul(p2.mul_add(ax, p1.mul(ay))));
    let byy = c(2.0)
        .mul(yy)
        .mul_add(d_radial, base)
        .add(c(6.0).mul(p2.mul(ay)).add(c(2.0).mul(p1.mul(ax))));
    (dx, dy, [bxx.mul(stretch), bxy, byx.mul(stretch), byy])
}

/// The correction `Δ(x_d)` and its derivatives.
#[derive(Debug, Clone, Copy)]
pub struct DistortionCorrection {
    /// `x_u − x_d`.
    pub delta: Vector2<f64>,
    /// `∂x_u/∂x_d = I + ∂Δ/∂x_d`.
    pub d_undistorted_d_distorted: Matrix2<f64>,
    /// `∂x_u/∂(k1, k2, k3, p1, p2, b1, b2, aspect)`.
    pub d_undistorted_d_params: SMatrix<f64, 2, 8>,
}

impl BrownDistortion {
    /// No distortion.
    pub fn none() -> Self {
        Self::default()
    }

    /// Brown's terms alone, `[k1, k2, k3, p1, p2]` (b1, b2 and the
    /// aspect zero).
    pub fn brown(a: [f64; 5]) -> Self {
        Self::from_array([a[0], a[1], a[2], a[3], a[4], 0.0, 0.0, 0.0])
    }

    /// From the values in the order of [`DISTORTION_PARAMETERS`].
    pub fn from_array(a: [f64; 8]) -> Self {
        BrownDistortion {
            k1: a[0],
            k2: a[1],
            k3: a[2],
            p1: a[3],
            p2: a[4],
            b1: a[5],
            b2: a[6],
            aspect: a[7],
        }
    }

    /// The values in the order of [`DISTORTION_PARAMETERS`].
    pub fn to_array(&self) -> [f64; 8] {
        [
            self.k1,
            self.k2,
            self.k3,
            self.p1,
            self.p2,
            self.b1,
            self.b2,
            self.aspect,
        ]
    }

    /// True when every coefficient is zero.
    pub fn is_zero(&self) -> bool {
        self.to_array().iter().all(|&v| v == 0.0)
    }

    /// The correction at a distorted reduced point, with its derivatives
    /// (the formula is [`brown_correction`], written once for this and for
    /// the four-lane kernels of the fast resection).
    pub fn correction(&self, xd: &Vector2<f64>) -> DistortionCorrection {
        let (dx, dy, [jxx, jxy, jyx, jyy]) = brown_correction(self.to_array(), xd.x, xd.y);
        let stretch = 1.0 + self.aspect;
        let (x, y) = (stretch * xd.x, xd.y);
        let r2 = x * x + y * y;
        let (r4, r6) = (r2 * r2, r2 * r2 * r2);
        // ∂x_u/∂aspect = ∂x_u/∂a_x · x_d = (jxx, jyx) x_d / (1 + aspect).
        let along = xd.x / stretch;
        let d_params = SMatrix::<f64, 2, 8>::from_row_slice(&[
            x * r2,
            x * r4,
            x * r6,
            r2 + 2.0 * x * x,
            2.0 * x * y,
            x,
            y,
            jxx * along,
            y * r2,
            y * r4,
            y * r6,
            2.0 * x * y,
            r2 + 2.0 * y * y,
            0.0,
            0.0,
            jyx * along,
        ]);
        DistortionCorrection {
            delta: Vector2::new(dx, dy),
            d_undistorted_d_distorted: Matrix2::new(jxx, jxy, jyx, jyy),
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
                // One more Newton step, free at quadratic convergence: the
                // root to rounding, not to the tolerance (derivatives taken
                // by differences of this function would read the tolerance).
                if let Some(s) = corr.d_undistorted_d_distorted.try_inverse().map(|inv| inv * residual) {
                    if s.iter().all(|v| v.is_finite()) {
                        xd -= s;
                    }
                }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The documented formula, term by term: the aspect stretches the
    /// reduced x before Brown's terms see it; b1 and b2 add to x.
    #[test]
    fn the_aspect_acts_before_the_lens_and_b1_b2_after() {
        let brown = BrownDistortion::brown([2e-4, -3e-7, 1e-10, 1e-5, -2e-5]);
        let (b1, b2, aspect) = (4e-4, -3e-4, 5e-4);
        let full = BrownDistortion {
            b1,
            b2,
            aspect,
            ..brown
        };
        let xd = Vector2::new(7.3, -4.1);
        let a = Vector2::new((1.0 + aspect) * xd.x, xd.y);
        let expected = brown.undistort(&a) + Vector2::new(b1 * a.x + b2 * a.y, 0.0);
        assert!(
            (full.undistort(&xd) - expected).norm() < 1e-14,
            "{}",
            full.undistort(&xd) - expected
        );
        // Its parameter and point derivatives against central differences.
        let corr = full.correction(&xd);
        for i in 0..8 {
            let h = 1e-7;
            let at = |s: f64| {
                let mut v = full.to_array();
                v[i] += s;
                BrownDistortion::from_array(v).undistort(&xd)
            };
            let n = (at(h) - at(-h)) / (2.0 * h);
            let d = corr.d_undistorted_d_params.column(i);
            assert!(
                (n - d).norm() < 1e-6 * (1.0 + n.norm()),
                "{}: {n} {d}",
                DISTORTION_PARAMETERS[i]
            );
        }
        for i in 0..2 {
            let h = 1e-6;
            let mut e = Vector2::zeros();
            e[i] = h;
            let n = (full.undistort(&(xd + e)) - full.undistort(&(xd - e))) / (2.0 * h);
            let d = corr.d_undistorted_d_distorted.column(i);
            assert!((n - d).norm() < 1e-8, "x_d {i}: {n} {d}");
        }
    }
}
