//! Solvers of the reduced camera system `S δc = b` held as upper blocks:
//! faer's dense Cholesky (small systems), faer's supernodal sparse
//! Cholesky with the AMD ordering analysed once (large systems), and
//! preconditioned conjugate gradients with the Schur–Jacobi preconditioner
//! (the inverted diagonal blocks of S) for the largest.

use super::structure::BipartiteStructure;
use crate::{sparse, LsqError};
use faer::linalg::solvers::Solve;
use faer::sparse::Pair;
use faer::{Mat, Side};
use nalgebra::{SMatrix, SVector};

/// Which reduced solver; see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Reduced {
    Dense,
    Sparse,
    Iterative,
}

/// Symbolic state kept across iterations.
pub(crate) struct ReducedSolver {
    kind: Reduced,
    sparse: Option<sparse::SymbolicPattern>,
    /// Relative residual at which CG stops (Ceres' η).
    pub eta: f64,
    /// CG iteration cap.
    pub max_cg: usize,
    /// CG iterations of the last solve.
    pub last_cg: usize,
}

/// Visits the lower-triangle scalar entries of S in a fixed order.
pub(crate) fn lower_entries<const C: usize>(
    st: &BipartiteStructure,
    s: &[SMatrix<f64, C, C>],
    mut f: impl FnMut(usize, usize, f64),
) {
    for j in 0..st.num_cameras {
        for slot in st.row_start[j]..st.row_start[j + 1] {
            let c = st.block_col[slot] as usize;
            let m = &s[slot];
            for q in 0..C {
                for r in 0..C {
                    if c == j {
                        if r >= q {
                            f(j * C + r, j * C + q, m[(r, q)]);
                        }
                    } else {
                        // (j·C + r, c·C + q) is above the diagonal: its mirror.
                        f(c * C + q, j * C + r, m[(r, q)]);
                    }
                }
            }
        }
    }
}

fn not_pd() -> LsqError {
    LsqError::RankDeficient { directions: Vec::new() }
}

impl ReducedSolver {
    pub fn new<const C: usize>(kind: Reduced, st: &BipartiteStructure) -> Result<Self, LsqError> {
        let sparse = if kind == Reduced::Sparse {
            let mut idx = Vec::new();
            let zeros = vec![SMatrix::<f64, C, C>::zeros(); st.num_blocks()];
            lower_entries(st, &zeros, |r, c, _| idx.push(Pair::new(r, c)));
            Some(sparse::analyse(st.num_cameras * C, &idx)?)
        } else {
            None
        };
        Ok(ReducedSolver {
            kind,
            sparse,
            eta: 0.1,
            max_cg: 500,
            last_cg: 0,
        })
    }

    /// Solves `S x = b`; `Err` when S is not positive definite.
    pub fn solve<const C: usize>(
        &mut self,
        st: &BipartiteStructure,
        s: &[SMatrix<f64, C, C>],
        b: &[SVector<f64, C>],
    ) -> Result<Vec<SVector<f64, C>>, LsqError> {
        let n = st.num_cameras * C;
        let mut rhs = Mat::<f64>::from_fn(n, 1, |i, _| b[i / C][i % C]);
        match self.kind {
            Reduced::Dense => {
                let mut m = Mat::<f64>::zeros(n, n);
                lower_entries(st, s, |r, c, v| m[(r, c)] = v);
                let llt = m.as_ref().llt(Side::Lower).map_err(|_| not_pd())?;
                llt.solve_in_place(rhs.as_mut());
            }
            Reduced::Sparse => {
                let pattern = self.sparse.as_ref().ok_or_else(not_pd)?;
                let mut vals = Vec::with_capacity(pattern.0.compute_nnz());
                lower_entries(st, s, |_, _, v| vals.push(v));
                let llt = sparse::factor_values(pattern, &vals)?.ok_or_else(not_pd)?;
                llt.solve_in_place(rhs.as_mut());
            }
            Reduced::Iterative => {
                let (x, its) = pcg(st, s, b, self.eta, self.max_cg)?;
                self.last_cg = its;
                return Ok(x);
            }
        }
        let out: Vec<SVector<f64, C>> = (0..st.num_cameras)
            .map(|j| SVector::<f64, C>::from_fn(|k, _| rhs[(j * C + k, 0)]))
            .collect();
        if out.iter().all(|x| x.iter().all(|v| v.is_finite())) {
            Ok(out)
        } else {
            Err(not_pd())
        }
    }
}

/// `y = S x` from the upper blocks.
fn mul<const C: usize>(
    st: &BipartiteStructure,
    s: &[SMatrix<f64, C, C>],
    x: &[SVector<f64, C>],
    y: &mut [SVector<f64, C>],
) {
    for v in y.iter_mut() {
        *v = SVector::zeros();
    }
    for j in 0..st.num_cameras {
        for slot in st.row_start[j]..st.row_start[j + 1] {
            let c = st.block_col[slot] as usize;
            y[j] += s[slot] * x[c];
            if c != j {
                y[c] += s[slot].tr_mul(&x[j]);
            }
        }
    }
}

fn dot<const C: usize>(a: &[SVector<f64, C>], b: &[SVector<f64, C>]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x.dot(y)).sum()
}

/// Conjugate gradients on S preconditioned by its inverted diagonal blocks
/// (Schur–Jacobi), from x = 0, until `|r| ≤ η |b|`.
fn pcg<const C: usize>(
    st: &BipartiteStructure,
    s: &[SMatrix<f64, C, C>],
    b: &[SVector<f64, C>],
    eta: f64,
    max_iterations: usize,
) -> Result<(Vec<SVector<f64, C>>, usize), LsqError> {
    let nc = st.num_cameras;
    let pre: Vec<SMatrix<f64, C, C>> = (0..nc)
        .map(|j| {
            nalgebra::Cholesky::new(s[st.row_start[j]])
                .map(|ch| ch.inverse())
                .ok_or_else(not_pd)
        })
        .collect::<Result<_, _>>()?;
    let mut x = vec![SVector::<f64, C>::zeros(); nc];
    let mut r = b.to_vec();
    let mut z: Vec<SVector<f64, C>> = r.iter().zip(&pre).map(|(r, m)| m * r).collect();
    let mut p = z.clone();
    let mut q = vec![SVector::<f64, C>::zeros(); nc];
    let bnorm = dot(b, b).sqrt();
    let mut rz = dot(&r, &z);
    if bnorm == 0.0 {
        return Ok((x, 0));
    }
    for it in 1..=max_iterations {
        mul(st, s, &p, &mut q);
        let pq = dot(&p, &q);
        if pq <= 0.0 || !pq.is_finite() {
            return Err(not_pd());
        }
        let alpha = rz / pq;
        for j in 0..nc {
            x[j] += p[j] * alpha;
            r[j] -= q[j] * alpha;
        }
        if dot(&r, &r).sqrt() <= eta * bnorm {
            return Ok((x, it));
        }
        for j in 0..nc {
            z[j] = pre[j] * r[j];
        }
        let rz_new = dot(&r, &z);
        let beta = rz_new / rz;
        rz = rz_new;
        for j in 0..nc {
            p[j] = z[j] + p[j] * beta;
        }
    }
    Ok((x, max_iterations))
}
