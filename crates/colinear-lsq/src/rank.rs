//! Numerical rank analysis of a normal matrix: the directions in which the
//! observations do not determine the unknowns, in terms of parameters.

use crate::{BlockId, NullDirection};
use nalgebra::DMatrix;

/// Relative eigenvalue (of the Jacobi-scaled matrix, whose diagonal is 1)
/// below which a direction counts as undetermined. Well-posed photogrammetric
/// blocks have scaled eigenvalues above 1e-8; exact defects come out at 1e-16.
pub const RANK_TOLERANCE: f64 = 1e-11;

/// Null directions of the symmetric matrix `m`, whose rows/columns are the
/// parameters `params` (block, tangent component). Scaling by the diagonal
/// first makes the test independent of units (m vs rad vs mm).
pub fn null_directions(m: &DMatrix<f64>, params: &[(usize, usize)]) -> Vec<NullDirection> {
    let n = m.nrows();
    let d: Vec<f64> = (0..n).map(|i| m[(i, i)]).collect();
    let mut out = Vec::new();
    // Parameters no observation touches at all.
    for (i, &di) in d.iter().enumerate() {
        if di.is_nan() || di <= 0.0 {
            out.push(NullDirection {
                parameters: vec![(BlockId(params[i].0), params[i].1, 1.0)],
            });
        }
    }
    let keep: Vec<usize> = (0..n).filter(|&i| d[i] > 0.0).collect();
    if keep.is_empty() {
        return out;
    }
    let k = keep.len();
    let s = DMatrix::from_fn(k, k, |a, b| m[(keep[a], keep[b])] / (d[keep[a]] * d[keep[b]]).sqrt());
    let Some(eig) = bounded_eigen(s) else {
        return out;
    };
    for (j, &lambda) in eig.eigenvalues.iter().enumerate() {
        if lambda > RANK_TOLERANCE {
            continue;
        }
        let v = eig.eigenvectors.column(j);
        let max = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let mut parameters: Vec<(BlockId, usize, f64)> = (0..k)
            .filter(|&a| v[a].abs() >= 0.1 * max)
            .map(|a| (BlockId(params[keep[a]].0), params[keep[a]].1, v[a] / max))
            .collect();
        parameters.sort_by(|a, b| b.2.abs().total_cmp(&a.2.abs()));
        out.push(NullDirection { parameters });
    }
    out
}

/// Smallest accepted Cholesky pivot relative to its diagonal entry,
/// `L_ii² / M_ii = 1 − R²` of parameter i regressed on the earlier ones.
/// Below 1e-10 a parameter is a combination of others to ~10 digits:
/// whatever the rounding let through, it is not determined.
pub const PIVOT_TOLERANCE: f64 = 1e-10;

/// Cholesky factor of a normal matrix, or the rank defect explained.
pub(crate) fn factor(
    m: &DMatrix<f64>,
    params: &[(usize, usize)],
) -> Result<nalgebra::Cholesky<f64, nalgebra::Dyn>, crate::LsqError> {
    let defect = || {
        let mut directions = null_directions(m, params);
        if directions.is_empty() {
            directions = weakest_direction(m, params).into_iter().collect();
        }
        crate::LsqError::RankDeficient { directions }
    };
    let chol = m.clone().cholesky().ok_or_else(defect)?;
    let l = chol.l_dirty();
    for i in 0..m.nrows() {
        if l[(i, i)] * l[(i, i)] < PIVOT_TOLERANCE * m[(i, i)] {
            return Err(defect());
        }
    }
    Ok(chol)
}

/// The direction of the smallest scaled eigenvalue, whatever its size.
fn weakest_direction(m: &DMatrix<f64>, params: &[(usize, usize)]) -> Option<NullDirection> {
    let n = m.nrows();
    let d: Vec<f64> = (0..n).map(|i| m[(i, i)].max(f64::MIN_POSITIVE)).collect();
    let s = DMatrix::from_fn(n, n, |a, b| m[(a, b)] / (d[a] * d[b]).sqrt());
    let eig = bounded_eigen(s)?;
    let j = (0..n).min_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))?;
    let v = eig.eigenvectors.column(j);
    let max = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let mut parameters: Vec<(BlockId, usize, f64)> = (0..n)
        .filter(|&a| v[a].abs() >= 0.1 * max)
        .map(|a| (BlockId(params[a].0), params[a].1, v[a] / max))
        .collect();
    parameters.sort_by(|a, b| b.2.abs().total_cmp(&a.2.abs()));
    Some(NullDirection { parameters })
}

/// nalgebra's symmetric eigendecomposition with a bounded number of QR
/// sweeps: its own has no limit, and a NaN never converges. A finite
/// n × n matrix needs a few sweeps per row; `None` when it does not
/// finish (the directions then go unnamed, the defect is still reported).
fn bounded_eigen(s: DMatrix<f64>) -> Option<nalgebra::SymmetricEigen<f64, nalgebra::Dyn>> {
    if !s.iter().all(|v| v.is_finite()) {
        return None;
    }
    let sweeps = 30 * s.nrows() + 100;
    nalgebra::SymmetricEigen::try_new(s, f64::EPSILON, sweeps)
}
