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
    let eig = s.symmetric_eigen();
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
