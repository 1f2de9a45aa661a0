//! Block normal equations and the Schur complement.
//!
//! With the parameters split into reduced ones `r` (photos, cameras) and
//! eliminated ones `e` (object points), the Gauss–Newton step solves
//!
//! ```text
//! [ N_rr   W    ] [δr]     [g_r]        N = Jᵀ J,  g = Jᵀ (L r)
//! [ Wᵀ     N_ee ] [δe] = − [g_e]        (whitened J and r)
//! ```
//!
//! `N_ee` is block diagonal: every observation sees one point, so each 3×3
//! point block couples only to the photos and cameras that observe it.
//! Eliminating δe = N_ee⁻¹ (−g_e − Wᵀ δr) leaves the reduced system
//!
//! ```text
//! S δr = −g_r + W N_ee⁻¹ g_e,     S = N_rr − W N_ee⁻¹ Wᵀ
//! ```
//!
//! assembled point by point (`Y = W_p N_pp⁻¹`, `S −= Y W_pᵀ`). Levenberg–
//! Marquardt damping adds `λ D` to every diagonal entry, D the diagonal of N
//! clamped to [1e-6, 1e32] as in Ceres. `solve_dense_normal` solves the full
//! system without elimination: the golden reference every other path is
//! tested against.

use crate::linearize::{Layout, Linearization};
use crate::{BlockId, LsqError, Problem, ResidualId};
use nalgebra::{DMatrix, DVector};
use std::collections::BTreeMap;

/// Normal-equation blocks of one eliminated block.
#[derive(Debug, Clone)]
pub(crate) struct EliminatedBlock {
    pub n_ee: DMatrix<f64>,
    pub g_e: DVector<f64>,
    /// Reduced block index → `W` block (tangent_r × tangent_e).
    pub couplings: BTreeMap<usize, DMatrix<f64>>,
}

/// Per eliminated block: `N_ee⁻¹` and the blocks `Y = W N_ee⁻¹` by reduced block.
pub(crate) type Eliminations = Vec<(DMatrix<f64>, BTreeMap<usize, DMatrix<f64>>)>;

/// A symmetric matrix over the reduced blocks, stored by block pairs
/// `(a, b)` with `a ≤ b` (block indices of the problem).
#[derive(Debug, Clone, Default)]
pub(crate) struct BlockMatrix {
    pub blocks: BTreeMap<(usize, usize), DMatrix<f64>>,
}

impl BlockMatrix {
    /// Adds `m` (tangent_a × tangent_b) at (a, b), keeping only a ≤ b.
    pub fn add(&mut self, a: usize, b: usize, m: &DMatrix<f64>, sign: f64) {
        if a <= b {
            let e = self
                .blocks
                .entry((a, b))
                .or_insert_with(|| DMatrix::zeros(m.nrows(), m.ncols()));
            *e += m * sign;
        }
    }

    /// The dense matrix (reduced tangent order).
    pub fn to_dense(&self, layout: &Layout) -> DMatrix<f64> {
        let mut d = DMatrix::zeros(layout.nr, layout.nr);
        for (&(a, b), m) in &self.blocks {
            let (oa, ob) = (
                layout.reduced_offset[a].unwrap_or(0),
                layout.reduced_offset[b].unwrap_or(0),
            );
            d.view_mut((oa, ob), (m.nrows(), m.ncols())).copy_from(m);
            if a != b {
                d.view_mut((ob, oa), (m.ncols(), m.nrows())).copy_from(&m.transpose());
            }
        }
        d
    }
}

/// The block normal equations of one linearisation.
pub(crate) struct NormalEquations {
    pub n_rr: BlockMatrix,
    pub g_r: DVector<f64>,
    pub elim: Vec<EliminatedBlock>,
}

/// `λ · clamp(d, 1e-6, 1e32)`: the Levenberg–Marquardt diagonal.
fn damping(d: f64, lambda: f64) -> f64 {
    lambda * d.clamp(1e-6, 1e32)
}

fn damp_diagonal(m: &mut DMatrix<f64>, lambda: f64) {
    if lambda > 0.0 {
        for i in 0..m.nrows() {
            m[(i, i)] += damping(m[(i, i)], lambda);
        }
    }
}

impl NormalEquations {
    pub fn build(problem: &Problem, layout: &Layout, lin: &Linearization) -> Result<Self, LsqError> {
        let mut n_rr = BlockMatrix::default();
        let mut g_r = DVector::zeros(layout.nr);
        let mut elim: Vec<EliminatedBlock> = layout
            .elim_blocks
            .iter()
            .map(|&b| EliminatedBlock {
                n_ee: DMatrix::zeros(layout.tangent[b], layout.tangent[b]),
                g_e: DVector::zeros(layout.tangent[b]),
                couplings: BTreeMap::new(),
            })
            .collect();
        // Every reduced block has a diagonal entry, observed or not, so that
        // the sparsity pattern is that of the problem's structure.
        for (i, o) in layout.reduced_offset.iter().enumerate() {
            if o.is_some() {
                let t = layout.tangent[i];
                n_rr.add(i, i, &DMatrix::zeros(t, t), 1.0);
            }
        }
        for (ri, rb) in problem.residuals.iter().enumerate() {
            let jac = &lin.jacobians[ri];
            let r = &lin.residuals[ri];
            let mut elim_in_block: Option<usize> = None;
            for (k, b) in rb.blocks.iter().enumerate() {
                if let (Some(e), Some(_)) = (layout.elim_index[b.0], &jac[k]) {
                    if elim_in_block.is_some_and(|prev| prev != e) {
                        return Err(LsqError::TwoEliminatedBlocks {
                            residual: ResidualId(ri),
                        });
                    }
                    elim_in_block = Some(e);
                }
            }
            for (ka, a) in rb.blocks.iter().enumerate() {
                let Some(ja) = &jac[ka] else { continue };
                let jt = ja.transpose();
                if let Some(oa) = layout.reduced_offset[a.0] {
                    let mut g = g_r.rows_mut(oa, ja.ncols());
                    g += &jt * r;
                    for (kb, b) in rb.blocks.iter().enumerate() {
                        let Some(jb) = &jac[kb] else { continue };
                        if layout.reduced_offset[b.0].is_some() {
                            n_rr.add(a.0, b.0, &(&jt * jb), 1.0);
                        } else if let Some(e) = layout.elim_index[b.0] {
                            let w = elim[e]
                                .couplings
                                .entry(a.0)
                                .or_insert_with(|| DMatrix::zeros(ja.ncols(), jb.ncols()));
                            *w += &jt * jb;
                        }
                    }
                } else if let Some(e) = layout.elim_index[a.0] {
                    elim[e].g_e += &jt * r;
                    elim[e].n_ee += &jt * ja;
                }
            }
        }
        Ok(NormalEquations { n_rr, g_r, elim })
    }

    /// `N_ee⁻¹` (damped) of eliminated block e, or the error naming it.
    pub fn inverse_ee(&self, e: usize, lambda: f64, layout: &Layout) -> Result<DMatrix<f64>, LsqError> {
        let mut n = self.elim[e].n_ee.clone();
        damp_diagonal(&mut n, lambda);
        let singular = || LsqError::EliminatedBlockSingular {
            block: BlockId(layout.elim_blocks[e]),
        };
        let chol = n.clone().cholesky().ok_or_else(singular)?;
        // A pivot below 1e-12 of its diagonal: the point is not determined
        // (its rays are parallel), whatever rounding let through.
        let l = chol.l();
        for i in 0..n.nrows() {
            if l[(i, i)] * l[(i, i)] < 1e-12 * n[(i, i)].abs().max(f64::MIN_POSITIVE) {
                return Err(singular());
            }
        }
        Ok(chol.inverse())
    }

    /// The (damped) reduced system `S` by blocks, right-hand side, and the
    /// per-block `Y = W N_ee⁻¹` used for back-substitution and covariances.
    pub fn schur(&self, lambda: f64, layout: &Layout) -> Result<(BlockMatrix, DVector<f64>, Eliminations), LsqError> {
        let mut s = self.n_rr.clone();
        if lambda > 0.0 {
            for (&(a, b), m) in s.blocks.iter_mut() {
                if a == b {
                    damp_diagonal(m, lambda);
                }
            }
        }
        let mut rhs = -self.g_r.clone();
        let mut ys = Vec::with_capacity(self.elim.len());
        for (e, blk) in self.elim.iter().enumerate() {
            let inv = self.inverse_ee(e, lambda, layout)?;
            let y: BTreeMap<usize, DMatrix<f64>> = blk.couplings.iter().map(|(&a, w)| (a, w * &inv)).collect();
            for (&a, ya) in &y {
                let oa = layout.reduced_offset[a].unwrap_or(0);
                let mut r = rhs.rows_mut(oa, ya.nrows());
                r += ya * &blk.g_e;
                for (&b, wb) in blk.couplings.range(a..) {
                    s.add(a, b, &(ya * wb.transpose()), -1.0);
                }
            }
            ys.push((inv, y));
        }
        Ok((s, rhs, ys))
    }

    /// Back-substitution `δe = N_ee⁻¹ (−g_e − Wᵀ δr)` for every eliminated block.
    pub fn back_substitute(&self, dr: &DVector<f64>, ys: &Eliminations, layout: &Layout) -> Vec<DVector<f64>> {
        self.elim
            .iter()
            .zip(ys)
            .map(|(blk, (inv, _))| {
                let mut rhs = -blk.g_e.clone();
                for (&a, w) in &blk.couplings {
                    let oa = layout.reduced_offset[a].unwrap_or(0);
                    rhs -= w.transpose() * dr.rows(oa, w.nrows());
                }
                inv * rhs
            })
            .collect()
    }

    /// The full (damped) normal matrix and right-hand side `−g`, reduced
    /// blocks first, then the eliminated ones in order.
    pub fn full(&self, lambda: f64, layout: &Layout) -> (DMatrix<f64>, DVector<f64>) {
        let ne: usize = self.elim.iter().map(|b| b.n_ee.nrows()).sum();
        let n = layout.nr + ne;
        let mut m = DMatrix::zeros(n, n);
        let mut g = DVector::zeros(n);
        m.view_mut((0, 0), (layout.nr, layout.nr))
            .copy_from(&self.n_rr.to_dense(layout));
        g.rows_mut(0, layout.nr).copy_from(&self.g_r);
        let mut off = layout.nr;
        for blk in &self.elim {
            let k = blk.n_ee.nrows();
            m.view_mut((off, off), (k, k)).copy_from(&blk.n_ee);
            g.rows_mut(off, k).copy_from(&blk.g_e);
            for (&a, w) in &blk.couplings {
                let oa = layout.reduced_offset[a].unwrap_or(0);
                m.view_mut((oa, off), (w.nrows(), k)).copy_from(w);
                m.view_mut((off, oa), (k, w.nrows())).copy_from(&w.transpose());
            }
            off += k;
        }
        damp_diagonal(&mut m, lambda);
        (m, -g)
    }
}
