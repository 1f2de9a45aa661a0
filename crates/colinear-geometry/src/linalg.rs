//! nalgebra's iterative decompositions with a bounded iteration count.
//!
//! `symmetric_eigen()`, `svd()` and `complex_eigenvalues()` iterate until
//! convergence with no limit (`max_niter = 0`), and a NaN or an infinity
//! never converges: `colinear.resect` on NaN photo coordinates hung in
//! P3P's companion-matrix eigenvalues. These take only finite matrices and
//! stop after [`MAX_ITERATIONS`]; `None` means the decomposition is not
//! available, which every caller turns into an error or a fallback.

use nalgebra::allocator::Allocator;
use nalgebra::{
    Complex, DefaultAllocator, Dim, DimDiff, DimMin, DimMinimum, DimSub, Matrix4, OMatrix, Schur, SymmetricEigen,
    Vector4, SVD, U1,
};

/// Iterations any of these may take. The matrices here are at most 12 × 12
/// (the DLT's normal matrix) and converge in a few dozen; a thousand means
/// the input is not a number.
pub const MAX_ITERATIONS: usize = 1000;

/// The symmetric eigendecomposition of a finite matrix.
pub fn symmetric_eigen<D>(m: OMatrix<f64, D, D>) -> Option<SymmetricEigen<f64, D>>
where
    D: DimSub<U1>,
    DefaultAllocator: Allocator<D, D> + Allocator<DimDiff<D, U1>> + Allocator<D>,
{
    if !m.iter().all(|v| v.is_finite()) {
        return None;
    }
    SymmetricEigen::try_new(m, f64::EPSILON, MAX_ITERATIONS)
}

/// The singular value decomposition (with U and Vᵀ) of a finite matrix.
pub fn svd<R, C>(m: OMatrix<f64, R, C>) -> Option<SVD<f64, R, C>>
where
    R: DimMin<C>,
    C: Dim,
    DimMinimum<R, C>: DimSub<U1>,
    DefaultAllocator: Allocator<R, C>
        + Allocator<C>
        + Allocator<R>
        + Allocator<DimDiff<DimMinimum<R, C>, U1>>
        + Allocator<DimMinimum<R, C>, C>
        + Allocator<R, DimMinimum<R, C>>
        + Allocator<DimMinimum<R, C>>,
{
    if !m.iter().all(|v| v.is_finite()) {
        return None;
    }
    // nalgebra's own `svd()` tolerance, so that finite input decomposes as before.
    SVD::try_new(m, true, true, 5.0 * f64::EPSILON, MAX_ITERATIONS)
}

/// The (complex) eigenvalues of a finite 4 × 4 matrix, by its real Schur form.
pub fn complex_eigenvalues4(m: Matrix4<f64>) -> Option<Vector4<Complex<f64>>> {
    if !m.iter().all(|v| v.is_finite()) {
        return None;
    }
    Schur::try_new(m, f64::EPSILON, MAX_ITERATIONS).map(|s| s.complex_eigenvalues())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Rotation;
    use nalgebra::{DMatrix, Matrix3};

    #[test]
    fn non_finite_matrices_have_no_decomposition_instead_of_a_hang() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut m = Matrix3::new(2.0, 0.5, 0.1, 0.5, 3.0, 0.2, 0.1, 0.2, 1.0);
            m[(1, 2)] = bad;
            assert!(symmetric_eigen(m).is_none());
            assert!(svd(m).is_none());
            let mut d = DMatrix::from_element(9, 9, 1.0);
            d[(4, 4)] = bad;
            assert!(symmetric_eigen(d).is_none());
            let mut q = Matrix4::identity();
            q[(0, 3)] = bad;
            assert!(complex_eigenvalues4(q).is_none());
        }
    }

    #[test]
    fn finite_matrices_decompose_as_nalgebra_does() {
        // Bit for bit: the bound changes nothing on finite input (an
        // approximation one ulp off changed where an adjustment stopped).
        let m = Matrix3::new(2.0, 0.5, 0.1, 0.5, 3.0, 0.2, 0.1, 0.2, 1.0);
        let (a, b) = (symmetric_eigen(m).unwrap(), m.symmetric_eigen());
        assert_eq!((a.eigenvalues, a.eigenvectors), (b.eigenvalues, b.eigenvectors));
        let d = DMatrix::from_fn(9, 9, |i, j| {
            1.0 / (1.0 + i as f64 + j as f64) + if i == j { 0.3 } else { 0.0 }
        });
        let (a, b) = (symmetric_eigen(d.clone()).unwrap(), d.symmetric_eigen());
        assert_eq!((a.eigenvalues, a.eigenvectors), (b.eigenvalues, b.eigenvectors));
        // Near-rotations, as the DLT's polar decomposition meets them, and
        // nearly singular matrices.
        for k in 0..200 {
            let x = |i: usize| ((k * 9 + i) as f64 * 0.618_033_988_75).fract() - 0.5;
            let r = crate::Opk::new(x(0) * 3.0, x(1), x(2) * 3.0).matrix();
            for scale in [1e-9, 1e-3, 0.3] {
                let g = r + Matrix3::from_fn(|i, j| scale * x(3 + 3 * i + j % 3) * (1.0 + j as f64));
                let (s, t) = (svd(g).unwrap(), g.svd(true, true));
                assert_eq!((s.u, s.v_t, s.singular_values), (t.u, t.v_t, t.singular_values), "{g}");
            }
        }
        // x⁴ − 1: roots ±1, ±i.
        let c = Matrix4::new(
            0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0,
        );
        let z = complex_eigenvalues4(c).unwrap();
        assert_eq!(z, c.complex_eigenvalues());
        let mut re: Vec<f64> = z.iter().filter(|z| z.im.abs() < 1e-12).map(|z| z.re).collect();
        re.sort_by(f64::total_cmp);
        assert_eq!(re.len(), 2);
        assert!((re[0] + 1.0).abs() < 1e-12 && (re[1] - 1.0).abs() < 1e-12);
    }
}
