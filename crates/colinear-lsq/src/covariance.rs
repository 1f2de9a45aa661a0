//! Cofactors of the unknowns at the solution, `Qxx = N⁻¹`, by blocks, and
//! the statistics of every residual block that follow from them.
//!
//! With the Schur complement (see `normal.rs`), `Q_rr = S⁻¹` and, for each
//! eliminated block e with `Y_e = W_e N_ee⁻¹`:
//!
//! ```text
//! Q_er = −Y_eᵀ Q_rr,      Q_ee = N_ee⁻¹ + Y_eᵀ Q_rr Y_e = N_ee⁻¹ − Q_er Y_e
//! Q_e f = −Q_er Y_f       (two eliminated blocks)
//! ```
//!
//! Residual block i with whitened tangent Jacobian A_i over its blocks has
//! `Qvv P = I − A_i Q A_iᵀ` in whitened space: its diagonal are the
//! redundancy numbers rᵢ, and the standardised residuals are
//! `wᵢ = (L r)ᵢ / sqrt(rᵢ)` (Baarda's w-test with the a-priori σ0 = 1).

use crate::linearize::{Layout, Linearization};
use crate::normal::NormalEquations;
use crate::rank::factor;
use crate::solve::{factor_reduced, full_params, LinearSolver};
use crate::sparse::SparseStructure;
use crate::{BlockId, LsqError, Problem};
use nalgebra::{DMatrix, DVector};
use std::collections::BTreeMap;

/// Cofactor blocks of the unknowns (tangent space internally).
pub struct Covariance {
    layout: Layout,
    q_rr: DMatrix<f64>,
    /// Per eliminated block: `Q_ee`.
    q_ee: Vec<DMatrix<f64>>,
    /// Per eliminated block: `Q_er` (k × nr).
    q_er: Vec<DMatrix<f64>>,
    /// Per eliminated block: `Y` blocks by reduced block.
    ys: Vec<BTreeMap<usize, DMatrix<f64>>>,
    /// Per block: `∂x/∂δ` at the solution.
    plus_jacobians: Vec<DMatrix<f64>>,
    lin: Linearization,
}

/// Statistics of one residual block at the solution.
#[derive(Debug, Clone, PartialEq)]
pub struct ResidualStatistics {
    /// The residual r = f(x) − observation, in the observation's units.
    pub residual: DVector<f64>,
    /// The whitened residual `L r`.
    pub whitened: DVector<f64>,
    /// Redundancy numbers (diagonal of Qvv·P in whitened space), 0..1.
    pub redundancy: DVector<f64>,
    /// Standardised residuals `(L r)ᵢ / sqrt(rᵢ)`; None where rᵢ ≈ 0 (the
    /// observation is not controlled by the others).
    pub standardized: Vec<Option<f64>>,
}

/// Redundancy numbers below this are "uncontrolled": a standardised
/// residual would divide by ~0.
pub const MIN_REDUNDANCY: f64 = 1e-8;

impl Covariance {
    pub(crate) fn compute(
        ne: &NormalEquations,
        layout: &Layout,
        lin: Linearization,
        solver: LinearSolver,
        structure: &mut Option<SparseStructure>,
    ) -> Result<Self, LsqError> {
        let nr = layout.nr;
        let (q_rr, q_ee, q_er, ys) = match solver {
            LinearSolver::DenseSchur | LinearSolver::SparseSchur | LinearSolver::Auto | LinearSolver::Iterative => {
                let (s, _, yinv) = ne.schur(0.0, layout)?;
                let q_rr = factor_reduced(&s, layout, solver, structure)?.inverse(nr);
                let mut q_ee = Vec::new();
                let mut q_er = Vec::new();
                let mut ys = Vec::new();
                for (inv, y) in yinv {
                    let k = inv.nrows();
                    let mut er = DMatrix::zeros(k, nr);
                    for (&a, ya) in &y {
                        let oa = layout.reduced_offset[a].unwrap_or(0);
                        er -= ya.transpose() * q_rr.rows(oa, ya.nrows());
                    }
                    let mut ee = inv.clone();
                    for (&a, ya) in &y {
                        let oa = layout.reduced_offset[a].unwrap_or(0);
                        ee -= er.columns(oa, ya.nrows()) * ya;
                    }
                    q_ee.push(ee);
                    q_er.push(er);
                    ys.push(y);
                }
                (q_rr, q_ee, q_er, ys)
            }
            LinearSolver::DenseNormal => {
                let (m, _) = ne.full(0.0, layout);
                let params = full_params(layout);
                let chol = factor(&m, &params)?;
                let q = chol.inverse();
                let q_rr = q.view((0, 0), (nr, nr)).into_owned();
                let mut off = nr;
                let mut q_ee = Vec::new();
                let mut q_er = Vec::new();
                let mut ys = Vec::new();
                for (e, &b) in layout.elim_blocks.iter().enumerate() {
                    let k = layout.tangent[b];
                    q_ee.push(q.view((off, off), (k, k)).into_owned());
                    q_er.push(q.view((off, 0), (k, nr)).into_owned());
                    // Y is only needed for eliminated–eliminated cross terms.
                    let inv = ne.inverse_ee(e, 0.0, layout)?;
                    ys.push(ne.elim[e].couplings.iter().map(|(&a, w)| (a, w * &inv)).collect());
                    off += k;
                }
                (q_rr, q_ee, q_er, ys)
            }
        };
        Ok(Covariance {
            layout: layout.clone(),
            q_rr,
            q_ee,
            q_er,
            ys,
            plus_jacobians: Vec::new(),
            lin,
        })
    }

    /// Binds the covariance to the problem's solution values so that ambient
    /// blocks can be returned ([`solve`](crate::solve) does this).
    pub fn bind(&mut self, problem: &Problem) {
        self.plus_jacobians = problem
            .blocks
            .iter()
            .map(|b| b.manifold.plus_jacobian(&b.values))
            .collect();
    }

    /// Cofactors between the tangent spaces of blocks a and b (zero-sized
    /// for blocks without free parameters).
    pub fn tangent_block(&self, a: BlockId, b: BlockId) -> DMatrix<f64> {
        let l = &self.layout;
        let (ta, tb) = (l.tangent[a.0], l.tangent[b.0]);
        if ta == 0 || tb == 0 {
            return DMatrix::zeros(ta, tb);
        }
        match (
            l.reduced_offset[a.0],
            l.reduced_offset[b.0],
            l.elim_index[a.0],
            l.elim_index[b.0],
        ) {
            (Some(oa), Some(ob), _, _) => self.q_rr.view((oa, ob), (ta, tb)).into_owned(),
            (None, Some(ob), Some(ea), _) => self.q_er[ea].columns(ob, tb).into_owned(),
            (Some(oa), None, _, Some(eb)) => self.q_er[eb].columns(oa, ta).transpose(),
            (None, None, Some(ea), Some(eb)) if ea == eb => self.q_ee[ea].clone(),
            (None, None, Some(ea), Some(eb)) => {
                let mut m = DMatrix::zeros(ta, tb);
                for (&f, yf) in &self.ys[eb] {
                    let of = l.reduced_offset[f].unwrap_or(0);
                    m -= self.q_er[ea].columns(of, yf.nrows()) * yf;
                }
                m
            }
            _ => DMatrix::zeros(ta, tb),
        }
    }

    /// Cofactors of block a with block b in ambient coordinates
    /// (`P_a Q P_bᵀ`; fixed components get zero rows).
    pub fn cross(&self, a: BlockId, b: BlockId) -> DMatrix<f64> {
        let q = self.tangent_block(a, b);
        &self.plus_jacobians[a.0] * q * self.plus_jacobians[b.0].transpose()
    }

    /// Cofactors of block a (ambient).
    pub fn block(&self, a: BlockId) -> DMatrix<f64> {
        self.cross(a, a)
    }

    /// The full cofactor matrix of all free unknowns, in the order of
    /// [`parameters`](Self::parameters) (small problems only: n² memory).
    pub fn full(&self) -> DMatrix<f64> {
        let params = full_params(&self.layout);
        let mut blocks: Vec<usize> = params.iter().map(|p| p.0).collect();
        blocks.dedup();
        let n = params.len();
        let mut m = DMatrix::zeros(n, n);
        let mut offs = Vec::new();
        let mut o = 0;
        for &b in &blocks {
            offs.push(o);
            o += self.layout.tangent[b];
        }
        for (i, &a) in blocks.iter().enumerate() {
            for (j, &b) in blocks.iter().enumerate() {
                let q = self.tangent_block(BlockId(a), BlockId(b));
                m.view_mut((offs[i], offs[j]), (q.nrows(), q.ncols())).copy_from(&q);
            }
        }
        m
    }

    /// The free unknowns (block, tangent component), in the order of [`full`](Self::full).
    pub fn parameters(&self) -> Vec<(usize, usize)> {
        full_params(&self.layout)
    }

    /// Residuals, redundancy numbers and standardised residuals of every
    /// residual block, in order.
    pub fn residual_statistics(&self, problem: &Problem) -> Vec<ResidualStatistics> {
        problem
            .residuals
            .iter()
            .enumerate()
            .map(|(ri, rb)| {
                let rw = self.lin.residuals[ri].clone();
                let m = rw.len();
                let jac = &self.lin.jacobians[ri];
                let mut h = DMatrix::<f64>::zeros(m, m);
                for (ka, a) in rb.blocks.iter().enumerate() {
                    let Some(ja) = &jac[ka] else { continue };
                    for (kb, b) in rb.blocks.iter().enumerate() {
                        let Some(jb) = &jac[kb] else { continue };
                        h += ja * self.tangent_block(*a, *b) * jb.transpose();
                    }
                }
                let redundancy = DVector::from_fn(m, |i, _| (1.0 - h[(i, i)]).clamp(0.0, 1.0));
                let standardized = (0..m)
                    .map(|i| (redundancy[i] > MIN_REDUNDANCY).then(|| rw[i] / redundancy[i].sqrt()))
                    .collect();
                let residual = rb
                    .sqrt_information
                    .clone()
                    .try_inverse()
                    .map(|li| &li * &rw)
                    .unwrap_or_else(|| rw.clone());
                ResidualStatistics {
                    residual,
                    whitened: rw,
                    redundancy,
                    standardized,
                }
            })
            .collect()
    }
}
