//! The one numerical differentiator of colinear, used by every derivative
//! test (and available to users checking their own models, like Ceres'
//! gradient checker).

use nalgebra::{SMatrix, SVector};

/// Jacobian of `f` at δ = 0 by central differences with one Richardson
/// extrapolation: `J = (4 D(h/2) − D(h)) / 3`, `D(h) = (f(h) − f(−h)) / 2h`.
///
/// Truncation error is O(h⁴) and rounding O(ε |f| / h), so with h ≈ 1e-3 of
/// the scale over which f changes both stay near 1e-12 relative. Pass `f` as
/// a function of the *increment* through the parameter's own update rule.
pub fn jacobian<const M: usize, const N: usize>(
    f: impl Fn(&SVector<f64, N>) -> SVector<f64, M>,
    step: f64,
) -> SMatrix<f64, M, N> {
    let central = |h: f64, i: usize| {
        let mut e = SVector::<f64, N>::zeros();
        e[i] = h;
        (f(&e) - f(&-e)) / (2.0 * h)
    };
    let mut j = SMatrix::<f64, M, N>::zeros();
    for i in 0..N {
        let col = (central(0.5 * step, i) * 4.0 - central(step, i)) / 3.0;
        j.set_column(i, &col);
    }
    j
}

/// Largest `|a − b| / max(floor, |b|)` over the entries: the error measure of
/// derivative tests (the floor keeps zero entries from demanding 0 exactly).
pub fn max_relative_error<const M: usize, const N: usize>(
    a: &SMatrix<f64, M, N>,
    b: &SMatrix<f64, M, N>,
    floor: f64,
) -> f64 {
    a.iter()
        .zip(b.iter())
        .map(|(x, y)| (x - y).abs() / y.abs().max(floor))
        .fold(0.0, f64::max)
}
