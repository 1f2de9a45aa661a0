//! The reduced system by faer's supernodal sparse Cholesky. The pattern of
//! `S` depends only on which photos and cameras share points, so the
//! symbolic analysis (AMD ordering, elimination tree, supernodes) is done
//! once per problem and reused by every iteration's numeric factorisation.

use crate::linearize::Layout;
use crate::normal::BlockMatrix;
use crate::LsqError;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{Argsort, Pair, SparseColMat, SymbolicSparseColMat};
use faer::{Mat, Side};
use nalgebra::{DMatrix, DVector};

/// The symbolic structure of `S` (lower triangle) and its analysis.
pub(crate) struct SparseStructure {
    keys: Vec<(usize, usize)>,
    pattern: SymbolicPattern,
    /// Per reduced tangent index: (block, component), for error reports.
    params: Vec<(usize, usize)>,
}

/// Visits the lower-triangle entries of `s` in a fixed order:
/// `f(row, col, value)`.
fn lower_entries(s: &BlockMatrix, layout: &Layout, mut f: impl FnMut(usize, usize, f64)) {
    for (&(a, b), m) in &s.blocks {
        let (oa, ob) = (
            layout.reduced_offset[a].unwrap_or(0),
            layout.reduced_offset[b].unwrap_or(0),
        );
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                if a == b {
                    if i >= j {
                        f(oa + i, oa + j, m[(i, j)]);
                    }
                } else {
                    // (oa + i, ob + j) is above the diagonal: its mirror.
                    f(ob + j, oa + i, m[(i, j)]);
                }
            }
        }
    }
}

/// A lower-triangle pattern, its argsort and its symbolic Cholesky.
pub(crate) type SymbolicPattern = (SymbolicSparseColMat<usize>, Argsort<usize>, SymbolicLlt<usize>);

/// Analyses the lower-triangle pattern `idx` of an n × n matrix once: the
/// pattern, the order its values come in, and the symbolic Cholesky (AMD).
pub(crate) fn analyse(n: usize, idx: &[Pair<usize, usize>]) -> Result<SymbolicPattern, LsqError> {
    let (symbolic, argsort) =
        SymbolicSparseColMat::try_new_from_indices(n, n, idx).map_err(|e| LsqError::LinearAlgebra {
            what: format!("sparse pattern: {e:?}"),
        })?;
    let llt = SymbolicLlt::try_new(symbolic.as_ref(), Side::Lower).map_err(|e| LsqError::LinearAlgebra {
        what: format!("symbolic Cholesky: {e:?}"),
    })?;
    Ok((symbolic, argsort, llt))
}

/// The numeric Cholesky of the values `vals` (in the order of the pattern's
/// indices) on an analysed pattern; `None` when not positive definite.
pub(crate) fn factor_values(pattern: &SymbolicPattern, vals: &[f64]) -> Result<Option<Llt<usize, f64>>, LsqError> {
    let (symbolic, argsort, llt) = pattern;
    let mat = SparseColMat::new_from_argsort(symbolic.clone(), argsort, vals).map_err(|e| LsqError::LinearAlgebra {
        what: format!("sparse values: {e:?}"),
    })?;
    Ok(Llt::try_new_with_symbolic(llt.clone(), mat.as_ref(), Side::Lower).ok())
}

impl SparseStructure {
    pub fn new(s: &BlockMatrix, layout: &Layout) -> Result<Self, LsqError> {
        let mut idx = Vec::new();
        lower_entries(s, layout, |r, c, _| idx.push(Pair::new(r, c)));
        let pattern = analyse(layout.nr, &idx)?;
        Ok(SparseStructure {
            keys: s.blocks.keys().copied().collect(),
            pattern,
            params: layout.reduced_params.clone(),
        })
    }

    /// Same block pattern as the one analysed?
    pub fn matches(&self, s: &BlockMatrix) -> bool {
        self.keys.len() == s.blocks.len() && self.keys.iter().zip(s.blocks.keys()).all(|(a, b)| a == b)
    }

    /// Numeric factorisation of `s`.
    pub fn factor(&self, s: &BlockMatrix, layout: &Layout) -> Result<Llt<usize, f64>, LsqError> {
        let mut vals = Vec::with_capacity(self.pattern.0.compute_nnz());
        lower_entries(s, layout, |_, _, v| vals.push(v));
        factor_values(&self.pattern, &vals)?.ok_or_else(|| {
            // Name the defect with the dense analysis where that is affordable.
            let directions = if layout.nr <= 4000 {
                match crate::rank::factor(&s.to_dense(layout), &self.params) {
                    Err(LsqError::RankDeficient { directions }) => directions,
                    _ => Vec::new(),
                }
            } else {
                Vec::new()
            };
            LsqError::RankDeficient { directions }
        })
    }
}

/// Solves `L Lᵀ x = rhs`.
pub(crate) fn solve(llt: &Llt<usize, f64>, rhs: &DVector<f64>) -> DVector<f64> {
    let mut b = Mat::<f64>::from_fn(rhs.len(), 1, |i, _| rhs[i]);
    llt.solve_in_place(b.as_mut());
    DVector::from_fn(rhs.len(), |i, _| b[(i, 0)])
}

/// `S⁻¹` by solves with the identity, in column chunks.
pub(crate) fn inverse(llt: &Llt<usize, f64>, n: usize) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(n, n);
    let chunk = 256;
    let mut start = 0;
    while start < n {
        let k = chunk.min(n - start);
        let mut b = Mat::<f64>::from_fn(n, k, |i, j| if i == start + j { 1.0 } else { 0.0 });
        llt.solve_in_place(b.as_mut());
        for j in 0..k {
            for i in 0..n {
                out[(i, start + j)] = b[(i, j)];
            }
        }
        start += k;
    }
    out
}
