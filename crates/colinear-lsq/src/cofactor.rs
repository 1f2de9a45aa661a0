//! Cofactors of the unknowns at the solution, `Q = N⁻¹` (multiply by σ0²
//! for covariances), by blocks, and the statistics of every residual that
//! follow from them — without forming the inverse of N.
//!
//! With the Schur complement (`schur.rs`), `Q_rr = S⁻¹` and, for each
//! eliminated block e with `T_ae = W_ae A_e⁻¹`:
//!
//! ```text
//! Q_ea = −Σ_b T_beᵀ Q_ba,      Q_ee = A_e⁻¹ − Σ_a Q_ea T_ae
//! ```
//!
//! where a and b run over the reduced blocks of e's residuals only — pairs
//! that share a point, so `Q_ba` lies on the pattern of S, where the
//! selected inverse of the sparse factor (`sparse.rs`) gives it. A residual
//! block i with whitened tangent Jacobians `J_p` over its blocks has
//! `Qvv P = I − J Q Jᵀ` in whitened space; its diagonal are the redundancy
//! numbers rᵢ (their pairs of blocks again share a point or the residual),
//! and the standardised residuals are `wᵢ = (L r)ᵢ / sqrt(rᵢ)` (Baarda's
//! w-test with the a-priori σ0 = 1). Everything here is linear in the
//! observations, whatever the size of the block.

use crate::dense::{full_offset, full_params};
use crate::evaluate::{split_by, Linearization};
use crate::minimize::{rank_defect, Backend};
use crate::rank::PIVOT_TOLERANCE;
use crate::reduced::{ReducedKind, ReducedSolver};
use crate::schur::{assemble, eliminate, Eliminated, Reduced};
use crate::structure::{pair_index, Structure, NONE, PARTS};
use crate::{BlockId, LsqError, Problem, ResidualId};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Redundancy numbers below this are "uncontrolled": a standardised
/// residual would divide by ~0.
pub const MIN_REDUNDANCY: f64 = 1e-8;

/// Cofactor blocks of the unknowns and the statistics of every residual.
pub struct Cofactors {
    st: Structure,
    /// Per block: `∂x/∂δ` at the solution, None for identity manifolds.
    plus: Vec<Option<DMatrix<f64>>>,
    /// `Q_rr` on the slots of S.
    q_slots: Vec<f64>,
    /// The whole `Q_rr`, when the reduced system was factored densely.
    q_rr: Option<faer::Mat<f64>>,
    /// The whole Q (full layout), from the dense reference.
    full: Option<DMatrix<f64>>,
    /// Per group: `Q_ee` (e × e).
    q_ee: Vec<f64>,
    /// Per entry of `gred`: `Tᵀ = A⁻¹ Wᵀ` (e × t), for cross blocks on demand.
    t: Vec<f64>,
    /// Residual store layout: whitened residuals, residuals, redundancy numbers.
    whitened: Vec<f64>,
    residuals: Vec<f64>,
    redundancy: Vec<f64>,
}

/// The statistics of one residual block at the solution.
#[derive(Debug, Clone, Copy)]
pub struct ResidualStatistics<'a> {
    /// The residual r = f(x) − observation, in the observation's units.
    pub residual: &'a [f64],
    /// The whitened residual `L r`.
    pub whitened: &'a [f64],
    /// Redundancy numbers (diagonal of Qvv·P in whitened space), 0..1.
    pub redundancy: &'a [f64],
}

impl ResidualStatistics<'_> {
    /// Standardised residual `(L r)ᵢ / sqrt(rᵢ)` of component i; None where
    /// rᵢ ≈ 0 (the observation is not controlled by the others).
    pub fn standardized(&self, i: usize) -> Option<f64> {
        let r = self.redundancy[i];
        (r > MIN_REDUNDANCY).then(|| self.whitened[i] / r.sqrt())
    }
}

/// Q_ba of reduced local indices (la, lb) of a group or free residual from
/// the slots (a slot holds the pair in ascending order, row-major).
#[inline]
fn q_pair<'a>(st: &Structure, q: &'a [f64], slots: &[u32], k: usize, la: usize, lb: usize) -> (&'a [f64], bool) {
    let (lo, hi) = if la <= lb { (la, lb) } else { (lb, la) };
    let slot = slots[pair_index(lo, hi, k)] as usize;
    (&q[st.slot_offset[slot]..st.slot_offset[slot + 1]], la > lb)
}

impl Cofactors {
    /// The cofactors at the problem's current values, from its final
    /// linearisation: undamped elimination, S factored (with the pivot
    /// test: a rank defect is an error), its inverse on the pattern of S.
    pub(crate) fn compute(
        problem: &Problem,
        structure: Structure,
        linearization: Linearization,
        backend: &mut Backend,
        phase: Option<&crate::PhaseProgress>,
    ) -> Result<Self, LsqError> {
        let (st, lin) = (&structure, &linearization);
        let report = |fraction: f64| {
            if let Some(p) = phase {
                (p.0)("statistics", fraction);
            }
        };
        report(0.0);
        let (ne, e) = (st.ne(), st.e);
        let zeros_r = vec![0.0; st.nr()];
        let zeros_e = vec![0.0; ne * e];
        let mut el = Eliminated::default();
        eliminate(problem, st, lin, &zeros_e, 0.0, true, &mut el)?;
        let (q_slots, q_rr, full) = match backend {
            Backend::Dense(dense) => {
                dense
                    .step(problem, st, lin, &vec![0.0; st.total_tangent()], 0.0)
                    .map(|_| ())?;
                let inv = dense
                    .inverse()
                    .ok_or(LsqError::RankDeficient { directions: Vec::new() })?;
                let mut q = vec![0.0; st.slot_offset[st.block_col.len()]];
                for a in 0..st.reduced.len() {
                    let (oa, ta) = (st.reduced_offset[a], st.t_red(a));
                    for slot in st.row_start[a]..st.row_start[a + 1] {
                        let b = st.block_col[slot] as usize;
                        let (ob, tb) = (st.reduced_offset[b], st.t_red(b));
                        for i in 0..ta {
                            for j in 0..tb {
                                q[st.slot_offset[slot] + i * tb + j] = inv[(oa + i, ob + j)];
                            }
                        }
                    }
                }
                (q, None, Some(inv))
            }
            Backend::Schur { solver, .. } => {
                let mut red = Reduced::default();
                assemble(problem, st, lin, &el, &zeros_r, 0.0, &mut red);
                // The iterative solver factors S once here: densely when
                // small, else sparsely (analysed now).
                let mut own;
                let solver: &mut ReducedSolver =
                    if solver.kind == ReducedKind::Iterative && st.nr() > crate::DENSE_LIMIT {
                        own = ReducedSolver::new(ReducedKind::Sparse, st)?;
                        &mut own
                    } else {
                        solver
                    };
                solver.factor(st, &red.s).map_err(|p| rank_defect(st, &red.s, p.0))?;
                if let Some(i) = solver.weak_pivot(st, &red.s, PIVOT_TOLERANCE) {
                    return Err(rank_defect(st, &red.s, Some(i)));
                }
                report(0.3);
                let (q, dense) = solver.inverse_on_pattern(st)?;
                report(0.65);
                (q, dense, None)
            }
        };
        // Point blocks and residual statistics, group by group.
        let mut q_ee = vec![0.0; ne * e * e];
        let nres = st.num_residual_values;
        let mut redundancy = vec![0.0; nres];
        let parts = &st.group_parts;
        let qe_bounds: Vec<usize> = parts.iter().map(|&g| g * e * e).collect();
        let red_bounds: Vec<usize> = parts.iter().map(|&g| st.res_offset[st.group_start[g]]).collect();
        let free_pos = st.group_start[ne];
        let (red_groups, red_free) = redundancy.split_at_mut(st.res_offset[free_pos]);
        let jobs: Vec<_> = split_by(&mut q_ee, &qe_bounds)
            .into_iter()
            .zip(split_by(red_groups, &red_bounds))
            .enumerate()
            .collect();
        let q = &q_slots;
        jobs.into_par_iter().for_each(|(p, (qee, red))| {
            let (g0, g1) = (parts[p], parts[p + 1]);
            let r_base = red_bounds[p];
            let mut qea: Vec<f64> = Vec::new();
            let mut scratch = Vec::new();
            for g in g0..g1 {
                let k0 = st.gred_start[g];
                let gr = &st.gred[k0..st.gred_start[g + 1]];
                let k = gr.len();
                let slots = &st.pair_slot[st.pair_start[g]..st.pair_start[g + 1]];
                // Q_ea = −Σ_b T_bᵀ Q_ba for every a, stored e × t_a.
                let qea_off: Vec<usize> = std::iter::once(0)
                    .chain(gr.iter().scan(0, |acc, &a| {
                        *acc += e * st.t_red(a as usize);
                        Some(*acc)
                    }))
                    .collect();
                qea.clear();
                qea.resize(qea_off[k], 0.0);
                for la in 0..k {
                    let ta = st.t_red(gr[la] as usize);
                    let out = &mut qea[qea_off[la]..qea_off[la + 1]];
                    for lb in 0..k {
                        let tb = st.t_red(gr[lb] as usize);
                        let t_b = &el.t[st.w_offset[k0 + lb]..st.w_offset[k0 + lb + 1]];
                        let (qb, transposed) = q_pair(st, q, slots, k, lb, la);
                        // Q_ba (t_b × t_a): the slot, or its transpose
                        // (Q_ab, t_a × t_b); each case with a contiguous
                        // inner loop.
                        for c in 0..e {
                            let tc = &t_b[c * tb..(c + 1) * tb];
                            let oc = &mut out[c * ta..(c + 1) * ta];
                            if transposed {
                                for (j, o) in oc.iter_mut().enumerate() {
                                    *o -= tc
                                        .iter()
                                        .zip(&qb[j * tb..(j + 1) * tb])
                                        .map(|(u, v)| u * v)
                                        .sum::<f64>();
                                }
                            } else {
                                for (i, &ti) in tc.iter().enumerate() {
                                    for (o, &qv) in oc.iter_mut().zip(&qb[i * ta..(i + 1) * ta]) {
                                        *o -= ti * qv;
                                    }
                                }
                            }
                        }
                    }
                }
                let qe = &mut qee[(g - g0) * e * e..(g - g0 + 1) * e * e];
                qe.copy_from_slice(&el.ainv[g * e * e..(g + 1) * e * e]);
                for la in 0..k {
                    let ta = st.t_red(gr[la] as usize);
                    let t_a = &el.t[st.w_offset[k0 + la]..st.w_offset[k0 + la + 1]];
                    let qa = &qea[qea_off[la]..qea_off[la + 1]];
                    for c in 0..e {
                        for d in 0..e {
                            qe[c * e + d] -= (0..ta).map(|j| qa[c * ta + j] * t_a[d * ta + j]).sum::<f64>();
                        }
                    }
                }
                // Redundancy numbers of the group's residuals.
                for pos in st.group_start[g]..st.group_start[g + 1] {
                    let r = st.order[pos];
                    let (ra, rb) = (st.res_offset[pos], st.res_offset[pos + 1]);
                    let jac = &lin.jacobians[st.jac_offset[pos]..st.jac_offset[pos + 1]];
                    let lookup = |bp: usize, lp: u32, bq: usize, lq: u32, tp: usize, tq: usize, out: &mut [f64]| {
                        // Q_pq (t_p × t_q) row-major into out.
                        let (pe, qe_) = (st.elim_of[bp] != NONE, st.elim_of[bq] != NONE);
                        match (pe, qe_) {
                            (true, true) => out.copy_from_slice(qe),
                            (true, false) => {
                                out.copy_from_slice(&qea[qea_off[lq as usize]..qea_off[lq as usize + 1]]);
                            }
                            (false, true) => {
                                let qa = &qea[qea_off[lp as usize]..qea_off[lp as usize + 1]];
                                for i in 0..tp {
                                    for c in 0..tq {
                                        out[i * tq + c] = qa[c * tp + i];
                                    }
                                }
                            }
                            (false, false) => {
                                let (qb, transposed) = q_pair(st, q, slots, k, lp as usize, lq as usize);
                                for i in 0..tp {
                                    for j in 0..tq {
                                        out[i * tq + j] = if transposed { qb[j * tp + i] } else { qb[i * tq + j] };
                                    }
                                }
                            }
                        }
                    };
                    residual_redundancy(
                        problem,
                        st,
                        r,
                        jac,
                        &mut red[ra - r_base..rb - r_base],
                        &mut scratch,
                        &lookup,
                    );
                }
            }
        });
        // Free residuals: pairs of reduced blocks on the pattern.
        let free = st.free();
        let chunk = free.len().div_ceil(PARTS).max(1);
        let mut fb: Vec<usize> = (0..=free.len()).step_by(chunk).chain([free.len()]).collect();
        fb.dedup();
        let fred_bounds: Vec<usize> = fb
            .iter()
            .map(|&i| st.res_offset[free_pos + i] - st.res_offset[free_pos])
            .collect();
        split_by(red_free, &fred_bounds)
            .into_par_iter()
            .enumerate()
            .for_each(|(c, red)| {
                let base = st.res_offset[free_pos + fb[c]];
                let mut scratch = Vec::new();
                for f in fb[c]..fb[c + 1] {
                    let pos = free_pos + f;
                    let r = st.order[pos];
                    let jac = &lin.jacobians[st.jac_offset[pos]..st.jac_offset[pos + 1]];
                    let slots = &st.free_pair_slot[st.free_pair_start[f]..st.free_pair_start[f + 1]];
                    let k = st.free_red_start[f + 1] - st.free_red_start[f];
                    let lookup = |_bp: usize, lp: u32, _bq: usize, lq: u32, tp: usize, tq: usize, out: &mut [f64]| {
                        let (qb, transposed) = q_pair(st, q, slots, k, lp as usize, lq as usize);
                        for i in 0..tp {
                            for j in 0..tq {
                                out[i * tq + j] = if transposed { qb[j * tp + i] } else { qb[i * tq + j] };
                            }
                        }
                    };
                    let (ra, rb) = (st.res_offset[pos] - base, st.res_offset[pos + 1] - base);
                    residual_redundancy(problem, st, r, jac, &mut red[ra..rb], &mut scratch, &lookup);
                }
            });
        report(0.95);
        // Residuals in the observations' units.
        let mut residuals = vec![0.0; nres];
        for (pos, &r) in st.order.iter().enumerate() {
            let (a, b) = (st.res_offset[pos], st.res_offset[pos + 1]);
            let w = &lin.residuals[a..b];
            if problem.has_identity_weight(r) || problem.unwhiten(r, w, &mut residuals[a..b]).is_none() {
                residuals[a..b].copy_from_slice(w);
            }
        }
        let plus = (0..problem.num_blocks())
            .map(|b| {
                (!st.identity[b]).then(|| {
                    let x = &problem.values[problem.value_start[b]..problem.value_start[b + 1]];
                    problem.manifolds[b].plus_jacobian(x)
                })
            })
            .collect();
        report(1.0);
        Ok(Cofactors {
            plus,
            q_slots,
            q_rr,
            full,
            q_ee,
            t: el.t,
            whitened: linearization.residuals,
            st: structure,
            residuals,
            redundancy,
        })
    }

    /// `P_a Q P_bᵀ` from the tangent block Q (P = ∂x/∂δ, the identity
    /// for most blocks).
    fn to_ambient(&self, a: usize, b: usize, q: DMatrix<f64>) -> DMatrix<f64> {
        let left = match &self.plus[a] {
            Some(p) => p * q,
            None => q,
        };
        match &self.plus[b] {
            Some(p) => left * p.transpose(),
            None => left,
        }
    }

    /// Cofactors between the tangent spaces of blocks a and b, where they
    /// are known: any pair from the dense paths; else a block with itself,
    /// reduced blocks that share a point or a residual, and a point with
    /// the reduced blocks of its residuals. Blocks without unknowns give an
    /// empty matrix.
    pub fn tangent_block(&self, a: BlockId, b: BlockId) -> Option<DMatrix<f64>> {
        let st = &self.st;
        let (ta, tb) = (st.tangent[a.0], st.tangent[b.0]);
        if ta == 0 || tb == 0 {
            return Some(DMatrix::zeros(ta, tb));
        }
        if let Some(f) = &self.full {
            let (oa, ob) = (full_offset(st, a.0)?, full_offset(st, b.0)?);
            return Some(f.view((oa, ob), (ta, tb)).into_owned());
        }
        let (ra, rb) = (st.reduced_of[a.0], st.reduced_of[b.0]);
        let (ea, eb) = (st.elim_of[a.0], st.elim_of[b.0]);
        let e = st.e;
        if ra != NONE && rb != NONE {
            if let Some(q) = &self.q_rr {
                let (oa, ob) = (st.reduced_offset[ra as usize], st.reduced_offset[rb as usize]);
                return Some(DMatrix::from_fn(ta, tb, |i, j| q[(oa + i, ob + j)]));
            }
            let (lo, hi, swap) = if ra <= rb { (ra, rb, false) } else { (rb, ra, true) };
            let cols = &st.block_col[st.row_start[lo as usize]..st.row_start[lo as usize + 1]];
            let pos = cols.binary_search(&hi).ok()?;
            let slot = st.row_start[lo as usize] + pos;
            let v = &self.q_slots[st.slot_offset[slot]..st.slot_offset[slot + 1]];
            return Some(if swap {
                DMatrix::from_fn(ta, tb, |i, j| v[j * ta + i])
            } else {
                DMatrix::from_fn(ta, tb, |i, j| v[i * tb + j])
            });
        }
        if ea != NONE && ea == eb {
            let g = ea as usize;
            return Some(DMatrix::from_row_slice(e, e, &self.q_ee[g * e * e..(g + 1) * e * e]));
        }
        // A point with a reduced block of its residuals: Q_ea = −Σ_c T_cᵀ Q_ca.
        let (g, red, swap) = match (ea, rb, eb, ra) {
            (g, r, _, _) if g != NONE && r != NONE => (g as usize, r, false),
            (_, _, g, r) if g != NONE && r != NONE => (g as usize, r, true),
            _ => return None,
        };
        let k0 = st.gred_start[g];
        let gr = &st.gred[k0..st.gred_start[g + 1]];
        gr.binary_search(&red).ok()?;
        let tr = st.t_red(red as usize);
        let mut q_er = DMatrix::<f64>::zeros(e, tr);
        for (lc, &c) in gr.iter().enumerate() {
            let tc = st.t_red(c as usize);
            let t_c =
                DMatrix::from_row_slice(e, tc, &self.t[st.w_offset[k0 + lc]..st.w_offset[k0 + lc + 1]]).transpose();
            let q_cr = self.tangent_block(BlockId(st.reduced[c as usize]), BlockId(st.reduced[red as usize]))?;
            q_er -= t_c.transpose() * q_cr;
        }
        Some(if swap { q_er.transpose() } else { q_er })
    }

    /// Cofactors of block a with block b in ambient coordinates
    /// (`P_a Q P_bᵀ`; fixed components get zero rows), where known.
    pub fn cross(&self, a: BlockId, b: BlockId) -> Option<DMatrix<f64>> {
        let q = self.tangent_block(a, b)?;
        Some(self.to_ambient(a.0, b.0, q))
    }

    /// Cofactors of block a (ambient).
    pub fn block(&self, a: BlockId) -> DMatrix<f64> {
        self.cross(a, a).unwrap_or_else(|| {
            let n = self.plus[a.0].as_ref().map_or(self.st.tangent[a.0], |p| p.nrows());
            DMatrix::zeros(n, n)
        })
    }

    /// The full cofactor matrix of all free unknowns in the order of
    /// [`parameters`](Self::parameters), when the reduced system was solved
    /// densely (n² memory: small problems only); else None.
    pub fn full(&self) -> Option<DMatrix<f64>> {
        if let Some(f) = &self.full {
            return Some(f.clone());
        }
        self.q_rr.as_ref()?;
        let st = &self.st;
        let params = full_params(st);
        let mut blocks: Vec<usize> = params.iter().map(|p| p.0).collect();
        blocks.dedup();
        let n = params.len();
        let mut m = DMatrix::zeros(n, n);
        let offs: Vec<usize> = blocks.iter().filter_map(|&b| full_offset(st, b)).collect();
        for (i, &a) in blocks.iter().enumerate() {
            for (j, &b) in blocks.iter().enumerate().skip(i) {
                let q = match self.tangent_block(BlockId(a), BlockId(b)) {
                    Some(q) => q,
                    None => self.point_point(a, b)?,
                };
                m.view_mut((offs[i], offs[j]), (q.nrows(), q.ncols())).copy_from(&q);
                m.view_mut((offs[j], offs[i]), (q.ncols(), q.nrows()))
                    .copy_from(&q.transpose());
            }
        }
        Some(m)
    }

    /// `Q_ef = −Σ_{c ∈ f's reduced blocks} Q_ec T_c` for two points, and the
    /// cross blocks of a point with a reduced block it has no residual with
    /// (`Q_er = −Σ_c T_cᵀ Q_cr`), from the whole `Q_rr`.
    fn point_point(&self, a: usize, b: usize) -> Option<DMatrix<f64>> {
        let st = &self.st;
        let e = st.e;
        let q_rr = self.q_rr.as_ref()?;
        let q_er = |g: usize| -> DMatrix<f64> {
            let k0 = st.gred_start[g];
            let mut m = DMatrix::<f64>::zeros(e, st.nr());
            for (lc, &c) in st.gred[k0..st.gred_start[g + 1]].iter().enumerate() {
                let (oc, tc) = (st.reduced_offset[c as usize], st.t_red(c as usize));
                let t_c =
                    DMatrix::from_row_slice(e, tc, &self.t[st.w_offset[k0 + lc]..st.w_offset[k0 + lc + 1]]).transpose();
                let rows = DMatrix::from_fn(tc, st.nr(), |i, j| q_rr[(oc + i, j)]);
                m -= t_c.transpose() * rows;
            }
            m
        };
        match (st.elim_of[a], st.elim_of[b], st.reduced_of[a], st.reduced_of[b]) {
            (ga, gb, _, _) if ga != NONE && gb != NONE => {
                let qa = q_er(ga as usize);
                let gb = gb as usize;
                let k0 = st.gred_start[gb];
                let mut m = DMatrix::<f64>::zeros(e, e);
                for (lc, &c) in st.gred[k0..st.gred_start[gb + 1]].iter().enumerate() {
                    let (oc, tc) = (st.reduced_offset[c as usize], st.t_red(c as usize));
                    let t_c = DMatrix::from_row_slice(e, tc, &self.t[st.w_offset[k0 + lc]..st.w_offset[k0 + lc + 1]])
                        .transpose();
                    m -= qa.columns(oc, tc) * t_c;
                }
                Some(m)
            }
            (ga, _, _, rb) if ga != NONE && rb != NONE => {
                let (o, t) = (st.reduced_offset[rb as usize], st.t_red(rb as usize));
                Some(q_er(ga as usize).columns(o, t).into_owned())
            }
            (_, gb, ra, _) if gb != NONE && ra != NONE => {
                let (o, t) = (st.reduced_offset[ra as usize], st.t_red(ra as usize));
                Some(q_er(gb as usize).columns(o, t).transpose())
            }
            _ => None,
        }
    }

    /// The free unknowns (block, tangent component), in the order of [`full`](Self::full).
    pub fn parameters(&self) -> Vec<(usize, usize)> {
        full_params(&self.st)
    }

    /// The statistics of residual block r.
    pub fn residual(&self, r: ResidualId) -> ResidualStatistics<'_> {
        let pos = self.st.position[r.0];
        let (a, b) = (self.st.res_offset[pos], self.st.res_offset[pos + 1]);
        ResidualStatistics {
            residual: &self.residuals[a..b],
            whitened: &self.whitened[a..b],
            redundancy: &self.redundancy[a..b],
        }
    }

    /// Σ rᵢ over every observation: the redundancy r (a check).
    pub fn total_redundancy(&self) -> f64 {
        self.redundancy.iter().sum()
    }
}

/// The redundancy numbers `1 − (J Q Jᵀ)_ii` of residual r into `out`,
/// `lookup(bp, lp, bq, lq, tp, tq, out)` giving `Q_pq` of its blocks p, q.
/// Q is symmetric, so each pair of blocks is visited once:
/// `(J Q Jᵀ)_ii = Σ_p J_p Q_pp J_pᵀ + 2 Σ_{p<q} J_p Q_pq J_qᵀ` (row i).
/// `scratch` is reused between calls (no allocation per residual).
#[allow(clippy::type_complexity, clippy::too_many_arguments)]
fn residual_redundancy(
    problem: &Problem,
    st: &Structure,
    r: usize,
    jac: &[f64],
    out: &mut [f64],
    scratch: &mut Vec<f64>,
    lookup: &dyn Fn(usize, u32, usize, u32, usize, usize, &mut [f64]),
) {
    let m = out.len();
    let blocks = problem.residual_blocks(ResidualId(r));
    let base = problem.residual_start[r];
    out.fill(0.0);
    let mut op = 0;
    for (p, &BlockId(bp)) in blocks.iter().enumerate() {
        let tp = st.tangent[bp];
        if tp == 0 {
            continue;
        }
        let jp = &jac[op..op + m * tp];
        let mut oq = op;
        for (q, &BlockId(bq)) in blocks.iter().enumerate().skip(p) {
            let tq = st.tangent[bq];
            if tq == 0 {
                continue;
            }
            let jq = &jac[oq..oq + m * tq];
            scratch.resize(tp * tq, 0.0);
            let qpq = &mut scratch[..tp * tq];
            lookup(bp, st.local[base + p], bq, st.local[base + q], tp, tq, qpq);
            let twice = if q == p { 1.0 } else { 2.0 };
            for i in 0..m {
                let (ji, jqi) = (&jp[i * tp..(i + 1) * tp], &jq[i * tq..(i + 1) * tq]);
                let mut s = 0.0;
                for (a, &ja) in ji.iter().enumerate() {
                    let row = &qpq[a * tq..(a + 1) * tq];
                    s += ja * row.iter().zip(jqi).map(|(u, v)| u * v).sum::<f64>();
                }
                out[i] += twice * s;
            }
            oq += m * tq;
        }
        op += m * tp;
    }
    for h in out.iter_mut() {
        *h = (1.0 - *h).clamp(0.0, 1.0);
    }
}
