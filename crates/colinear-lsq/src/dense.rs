//! The golden reference: the full normal equations `N = Jᵀ J` of every
//! unknown, assembled from the same Jacobians and solved by dense Cholesky
//! without elimination. Every fast path (Schur complement with dense,
//! sparse or iterative reduced solvers; selected inversion) is tested
//! against it. Small problems only: N has (unknowns)² entries.

use crate::evaluate::{add_atb, add_atv, Linearization};
use crate::problem::Problem;
use crate::rank::factor;
use crate::structure::{Structure, NONE};
use crate::{BlockId, LsqError, ResidualId};
use nalgebra::{DMatrix, DVector};

/// Offset of block b's tangent in the full layout: reduced blocks first,
/// then the eliminated ones in order.
pub(crate) fn full_offset(st: &Structure, b: usize) -> Option<usize> {
    if st.reduced_of[b] != NONE {
        Some(st.reduced_offset[st.reduced_of[b] as usize])
    } else if st.elim_of[b] != NONE {
        Some(st.nr() + st.elim_of[b] as usize * st.e)
    } else {
        None
    }
}

/// The (block, tangent component) of every unknown in the full layout.
pub(crate) fn full_params(st: &Structure) -> Vec<(usize, usize)> {
    let mut p = st.reduced_params();
    for &b in &st.elim {
        p.extend((0..st.e).map(|c| (b, c)));
    }
    p
}

/// `N` and `g = Jᵀ L r` in the full layout.
pub(crate) fn normal_equations(problem: &Problem, st: &Structure, lin: &Linearization) -> (DMatrix<f64>, DVector<f64>) {
    let n = st.total_tangent();
    let mut nm = vec![0.0; n * n];
    let mut g = vec![0.0; n];
    for (pos, &r) in st.order.iter().enumerate() {
        let m = st.res_offset[pos + 1] - st.res_offset[pos];
        let res = &lin.residuals[st.res_offset[pos]..st.res_offset[pos + 1]];
        let jac = &lin.jacobians[st.jac_offset[pos]..st.jac_offset[pos + 1]];
        let blocks = problem.residual_blocks(ResidualId(r));
        let mut op = 0;
        for &BlockId(bp) in blocks {
            let tp = st.tangent[bp];
            let Some(fp) = full_offset(st, bp) else {
                op += m * tp;
                continue;
            };
            let jp = &jac[op..op + m * tp];
            add_atv(&mut g[fp..fp + tp], jp, res, m, tp);
            let mut oq = 0;
            for &BlockId(bq) in blocks {
                let tq = st.tangent[bq];
                if let Some(fq) = full_offset(st, bq) {
                    let jq = &jac[oq..oq + m * tq];
                    let mut blk = vec![0.0; tp * tq];
                    add_atb(&mut blk, jp, jq, m, tp, tq);
                    for i in 0..tp {
                        for j in 0..tq {
                            nm[(fp + i) * n + fq + j] += blk[i * tq + j];
                        }
                    }
                }
                oq += m * tq;
            }
            op += m * tp;
        }
    }
    (DMatrix::from_row_slice(n, n, &nm), DVector::from_vec(g))
}

/// The dense reference's state: the last factorisation.
#[derive(Default)]
pub(crate) struct DenseReference {
    chol: Option<nalgebra::Cholesky<f64, nalgebra::Dyn>>,
}

impl DenseReference {
    /// The step `(N + λD) δ = −g` split into (δr, δe); the undamped system
    /// (λ = 0) gets the pivot test and names its null directions.
    pub fn step(
        &mut self,
        problem: &Problem,
        st: &Structure,
        lin: &Linearization,
        d: &[f64],
        lambda: f64,
    ) -> Result<(Vec<f64>, Vec<f64>), LsqError> {
        let (mut nm, g) = normal_equations(problem, st, lin);
        for (i, di) in d.iter().enumerate() {
            nm[(i, i)] += lambda * di;
        }
        let chol = if lambda == 0.0 {
            factor(&nm, &full_params(st))?
        } else {
            nm.clone()
                .cholesky()
                .ok_or(LsqError::RankDeficient { directions: Vec::new() })?
        };
        let x = chol.solve(&(-g));
        self.chol = Some(chol);
        let nr = st.nr();
        Ok((x.as_slice()[..nr].to_vec(), x.as_slice()[nr..].to_vec()))
    }

    /// `N⁻¹` of the last (undamped) factorisation.
    pub fn inverse(&self) -> Option<DMatrix<f64>> {
        self.chol.as_ref().map(|c| c.inverse())
    }
}
