//! Evaluation of every residual block: whitened residuals `L r`, whitened
//! tangent Jacobians `L (∂r/∂x) (∂x/∂δ)` in flat stores, and — as each
//! group of residuals of one eliminated block is linearised — its point
//! block `V = Σ J_eᵀ J_e` and gradient `g_e = Σ J_eᵀ L r`. The couplings
//! `W_a = Σ J_aᵀ J_e` are not stored: the Schur complement forms them
//! point by point from the Jacobians ([`for_each_coupling`]), which are
//! fewer numbers than W (a BAL residual: 24 against 27). The reduced gradient
//! `g_r = Σ J_rᵀ L r` and the diagonal of `N_rr` are summed per part in a
//! fixed order (results do not depend on the number of threads).

use crate::problem::{BlockValues, EvaluationError, Problem};
use crate::structure::{Structure, NONE};
use crate::{BlockId, LsqError, ResidualId};
use rayon::prelude::*;

/// Every block's prepared values, in one array.
#[derive(Debug, Clone, Default)]
pub(crate) struct Prepared {
    values: Vec<f64>,
    start: Vec<usize>,
}

impl Prepared {
    /// Prepares every block of `problem` at `values` (flat, the problem's layout).
    pub fn compute(problem: &Problem, values: &[f64], out: &mut Prepared) -> Result<(), LsqError> {
        if out.start.len() != problem.num_blocks() + 1 {
            out.start.clear();
            out.start.push(0);
            for p in &problem.preparations {
                let n = p.as_ref().map(|p| p.len()).unwrap_or(0);
                out.start.push(out.start[out.start.len() - 1] + n);
            }
            out.values = vec![0.0; out.start[out.start.len() - 1]];
        }
        if out.values.is_empty() {
            return Ok(());
        }
        let parts = split_by(&mut out.values, &out.start);
        parts
            .into_par_iter()
            .enumerate()
            .try_for_each(|(b, out)| match &problem.preparations[b] {
                Some(p) if !out.is_empty() => {
                    let v = &values[problem.value_start[b]..problem.value_start[b + 1]];
                    p.prepare(v, out).map_err(|source| LsqError::Preparation {
                        block: BlockId(b),
                        source,
                    })
                }
                _ => Ok(()),
            })
    }

    fn of(&self, b: usize) -> &[f64] {
        &self.values[self.start[b]..self.start[b + 1]]
    }
}

/// Splits `v` at the boundaries `bounds` (ascending, first 0, last len).
pub(crate) fn split_by<'a, T>(mut v: &'a mut [T], bounds: &[usize]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(bounds.len().saturating_sub(1));
    for w in bounds.windows(2) {
        let (a, b) = v.split_at_mut(w[1] - w[0]);
        out.push(a);
        v = b;
    }
    out
}

/// The linearised problem; stores follow the structure's `order`.
#[derive(Debug, Clone, Default)]
pub(crate) struct Linearization {
    /// Whitened residuals `L r`.
    pub residuals: Vec<f64>,
    /// Whitened tangent Jacobians.
    pub jacobians: Vec<f64>,
    /// ½ Σ |L r|².
    pub cost: f64,
    /// Per group: V (e × e, row-major).
    pub v: Vec<f64>,
    /// Per group: g_e.
    pub ge: Vec<f64>,
    /// `g_r` (nr).
    pub gr: Vec<f64>,
    /// The diagonal of `N_rr` (nr).
    pub diag_r: Vec<f64>,
}

/// A residual that could not be evaluated, and why.
pub(crate) struct Failure {
    pub residual: ResidualId,
    pub source: EvaluationError,
}

impl Failure {
    pub fn into_error(self) -> LsqError {
        LsqError::Evaluation {
            residual: self.residual,
            source: self.source,
        }
    }
}

/// A residual's values were not finite.
#[derive(Debug)]
struct NotFinite;

impl std::fmt::Display for NotFinite {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("residual or Jacobian not finite")
    }
}

impl std::error::Error for NotFinite {}

/// Per-thread scratch of one residual's evaluation: its ambient Jacobians.
#[derive(Default)]
struct Scratch {
    ambient: Vec<f64>,
}

/// Evaluates residual `r` at `values` into `res` (whitened) and, when
/// `jac` is given, its whitened tangent Jacobians.
#[allow(clippy::too_many_arguments)]
fn evaluate_one(
    problem: &Problem,
    st: &Structure,
    values: &[f64],
    prepared: &Prepared,
    r: usize,
    res: &mut [f64],
    jac: Option<&mut [f64]>,
    scratch: &mut Scratch,
) -> Result<(), Failure> {
    let blocks = problem.residual_blocks(ResidualId(r));
    let m = res.len();
    let fail = |source| Failure {
        residual: ResidualId(r),
        source,
    };
    // Up to INLINE blocks on the stack: no allocation per residual.
    const INLINE: usize = 4;
    let empty = BlockValues {
        values: &[],
        prepared: &[],
    };
    let mut inline_views = [empty; INLINE];
    let mut heap_views = Vec::new();
    let views: &mut [BlockValues<'_>] = if blocks.len() <= INLINE {
        &mut inline_views[..blocks.len()]
    } else {
        heap_views.resize(blocks.len(), empty);
        &mut heap_views
    };
    for (v, &BlockId(b)) in views.iter_mut().zip(blocks) {
        *v = BlockValues {
            values: &values[problem.value_start[b]..problem.value_start[b + 1]],
            prepared: prepared.of(b),
        };
    }
    let mut inline_refs: [Option<&mut [f64]>; INLINE] = [None, None, None, None];
    let mut heap_refs: Vec<Option<&mut [f64]>> = Vec::new();
    let refs: &mut [Option<&mut [f64]>] = if blocks.len() <= INLINE {
        &mut inline_refs[..blocks.len()]
    } else {
        heap_refs.resize_with(blocks.len(), || None);
        &mut heap_refs
    };
    let Some(jac) = jac else {
        problem.costs[r].evaluate(views, res, refs).map_err(fail)?;
        if !res.iter().sum::<f64>().is_finite() {
            return Err(fail(Box::new(NotFinite)));
        }
        problem.whiten(r, m, res, 1);
        return Ok(());
    };
    if st.direct[r] {
        // Every block's tangent is its ambient space: the cost function
        // writes straight into the Jacobian store.
        let mut rest: &mut [f64] = jac;
        for (rf, &BlockId(b)) in refs.iter_mut().zip(blocks) {
            let t = st.tangent[b];
            if t > 0 {
                let (head, tail) = rest.split_at_mut(m * t);
                *rf = Some(head);
                rest = tail;
            }
        }
        problem.costs[r].evaluate(views, res, refs).map_err(fail)?;
    } else {
        let total_ambient: usize = blocks
            .iter()
            .map(|b| {
                if st.tangent[b.0] > 0 {
                    problem.manifolds[b.0].ambient()
                } else {
                    0
                }
            })
            .sum();
        if scratch.ambient.len() < m * total_ambient {
            scratch.ambient.resize(m * total_ambient, 0.0);
        }
        let mut rest: &mut [f64] = &mut scratch.ambient;
        for (rf, &BlockId(b)) in refs.iter_mut().zip(blocks) {
            if st.tangent[b] > 0 {
                let (head, tail) = rest.split_at_mut(m * problem.manifolds[b].ambient());
                *rf = Some(head);
                rest = tail;
            }
        }
        problem.costs[r].evaluate(views, res, refs).map_err(fail)?;
        let (mut a0, mut j0) = (0, 0);
        for (k, &BlockId(b)) in blocks.iter().enumerate() {
            let t = st.tangent[b];
            if t == 0 {
                continue;
            }
            let man = &problem.manifolds[b];
            let amb = man.ambient();
            let src = &scratch.ambient[a0..a0 + m * amb];
            let dst = &mut jac[j0..j0 + m * t];
            if st.identity[b] {
                dst.copy_from_slice(src);
            } else {
                man.tangent_jacobian(views[k].values, src, m, dst);
            }
            a0 += m * amb;
            j0 += m * t;
        }
    }
    // NaN and infinities survive a sum: one pass checks everything.
    if !(res.iter().sum::<f64>() + jac.iter().sum::<f64>()).is_finite() {
        return Err(fail(Box::new(NotFinite)));
    }
    problem.whiten(r, m, res, 1);
    if !problem.has_identity_weight(r) {
        let mut j0 = 0;
        for &BlockId(b) in blocks {
            let t = st.tangent[b];
            problem.whiten(r, m, &mut jac[j0..j0 + m * t], t);
            j0 += m * t;
        }
    }
    Ok(())
}

pub(crate) use crate::kernels::{add_atb, add_atv};

/// `J_e` (m × e) of residual r of a group: its eliminated block's Jacobian
/// in `jac`, the residual's Jacobians in block order; `None` for a free
/// residual.
#[inline(always)]
pub(crate) fn eliminated_jacobian<'j>(
    problem: &Problem,
    st: &Structure,
    r: usize,
    m: usize,
    jac: &'j [f64],
) -> Option<&'j [f64]> {
    let mut off = 0;
    for &BlockId(b) in problem.residual_blocks(ResidualId(r)) {
        if st.elim_of[b] != NONE {
            return Some(&jac[off..off + m * st.e]);
        }
        off += m * st.tangent[b];
    }
    None
}

/// One residual of a group in a linearisation.
pub(crate) struct GroupResidual<'a> {
    /// Its id.
    pub r: usize,
    /// Its rows.
    pub m: usize,
    /// Its Jacobians, in block order.
    pub jac: &'a [f64],
    /// Its eliminated block's Jacobian (m × e).
    pub je: &'a [f64],
}

/// The residuals of group g with their Jacobians in `lin`, in order. Every
/// residual of a group touches its eliminated block (that is what puts it
/// in the group), so each has a `je`.
pub(crate) fn group_residuals<'a>(
    problem: &'a Problem,
    st: &'a Structure,
    lin: &'a Linearization,
    g: usize,
) -> impl Iterator<Item = GroupResidual<'a>> + 'a {
    (st.group_start[g]..st.group_start[g + 1]).filter_map(move |pos| {
        let r = st.order[pos];
        let m = st.res_offset[pos + 1] - st.res_offset[pos];
        let jac = &lin.jacobians[st.jac_offset[pos]..st.jac_offset[pos + 1]];
        let je = eliminated_jacobian(problem, st, r, m, jac)?;
        Some(GroupResidual { r, m, jac, je })
    })
}

/// Calls `f(l, a, J_a)` for each reduced block `a` of residual r (m rows,
/// Jacobians `jac` in block order), `l` its index among the reduced blocks
/// of r's point (the structure's `gred`): the terms of the couplings
/// `W_a = Σ J_eᵀ J_a` and of the reduced gradient.
#[inline(always)]
pub(crate) fn for_each_coupling(
    problem: &Problem,
    st: &Structure,
    r: usize,
    m: usize,
    jac: &[f64],
    mut f: impl FnMut(usize, usize, &[f64]),
) {
    let base = problem.residual_start[r];
    let mut off = 0;
    for (i, &BlockId(b)) in problem.residual_blocks(ResidualId(r)).iter().enumerate() {
        let t = st.tangent[b];
        let a = st.reduced_of[b];
        if a != NONE {
            f(st.local[base + i] as usize, a as usize, &jac[off..off + m * t]);
        }
        off += m * t;
    }
}

/// The couplings `Wᵀ_a = Σ J_eᵀ J_a` (e × t_a, row-major, at the
/// structure's `w_offset` less that of the group's first) of group g,
/// formed from its residuals' Jacobians into `w` (zeroed here).
pub(crate) fn group_couplings(problem: &Problem, st: &Structure, lin: &Linearization, g: usize, w: &mut Vec<f64>) {
    let e = st.e;
    let (k0, k1) = (st.gred_start[g], st.gred_start[g + 1]);
    let w_base = st.w_offset[k0];
    w.clear();
    w.resize(st.w_offset[k1] - w_base, 0.0);
    for GroupResidual { r, m, jac, je: jev } in group_residuals(problem, st, lin, g) {
        for_each_coupling(problem, st, r, m, jac, |l, a, ja| {
            let t = st.t_red(a);
            let wo = st.w_offset[k0 + l] - w_base;
            add_atb(&mut w[wo..wo + e * t], jev, ja, m, e, t);
        });
    }
}

/// Linearises the problem at `values` into `lin` (allocated on first use).
pub(crate) fn linearize(
    problem: &Problem,
    st: &Structure,
    values: &[f64],
    prepared: &mut Prepared,
    lin: &mut Linearization,
) -> Result<(), LsqError> {
    Prepared::compute(problem, values, prepared)?;
    let prepared = &*prepared;
    let (ne, nr, e) = (st.ne(), st.nr(), st.e);
    lin.residuals.resize(st.num_residual_values, 0.0);
    lin.jacobians.resize(st.jac_offset[st.order.len()], 0.0);
    // Zeroed group by group below, while the group is in cache.
    lin.v.resize(ne * e * e, 0.0);
    lin.ge.resize(ne * e, 0.0);
    let parts = &st.group_parts;
    let pos_bounds: Vec<usize> = parts.iter().map(|&g| st.group_start[g]).collect();
    let res_bounds: Vec<usize> = pos_bounds.iter().map(|&p| st.res_offset[p]).collect();
    let jac_bounds: Vec<usize> = pos_bounds.iter().map(|&p| st.jac_offset[p]).collect();
    let v_bounds: Vec<usize> = parts.iter().map(|&g| g * e * e).collect();
    let ge_bounds: Vec<usize> = parts.iter().map(|&g| g * e).collect();
    let free_pos = st.group_start[ne];
    let (res_groups, res_free) = lin.residuals.split_at_mut(st.res_offset[free_pos]);
    let (jac_groups, jac_free) = lin.jacobians.split_at_mut(st.jac_offset[free_pos]);
    let jobs: Vec<_> = split_by(res_groups, &res_bounds)
        .into_iter()
        .zip(split_by(jac_groups, &jac_bounds))
        .zip(split_by(&mut lin.v, &v_bounds))
        .zip(split_by(&mut lin.ge, &ge_bounds))
        .enumerate()
        .collect();
    type Part = (f64, Vec<f64>, Vec<f64>);
    let group_results: Vec<Result<Part, Failure>> = jobs
        .into_par_iter()
        .map(|(p, (((res, jac), v), ge))| {
            let mut scratch = Scratch::default();
            let mut gr = vec![0.0; nr];
            let mut diag = vec![0.0; nr];
            let mut cost = 0.0;
            let (g0, g1) = (parts[p], parts[p + 1]);
            let (r_base, j_base) = (st.res_offset[pos_bounds[p]], st.jac_offset[pos_bounds[p]]);
            for g in g0..g1 {
                let vg = &mut v[(g - g0) * e * e..(g - g0 + 1) * e * e];
                let geg = &mut ge[(g - g0) * e..(g - g0 + 1) * e];
                vg.fill(0.0);
                geg.fill(0.0);
                for pos in st.group_start[g]..st.group_start[g + 1] {
                    let r = st.order[pos];
                    let (ra, rb) = (st.res_offset[pos] - r_base, st.res_offset[pos + 1] - r_base);
                    let (ja, jb) = (st.jac_offset[pos] - j_base, st.jac_offset[pos + 1] - j_base);
                    let m = rb - ra;
                    let rr = &mut res[ra..rb];
                    let jj = &mut jac[ja..jb];
                    evaluate_one(problem, st, values, prepared, r, rr, Some(jj), &mut scratch)?;
                    cost += 0.5 * rr.iter().map(|x| x * x).sum::<f64>();
                    let jj = &*jj;
                    if let Some(u) = &st.uniform {
                        // One reduced block and the point, at known places.
                        let (ja_, jev) = u.split(jj, m * u.t);
                        add_atb(vg, jev, jev, m, e, e);
                        add_atv(geg, jev, rr, m, e);
                        let o = st.reduced_offset[u.reduced[pos] as usize];
                        add_atv(&mut gr[o..o + u.t], ja_, rr, m, u.t);
                        crate::kernels::add_column_squares(&mut diag[o..o + u.t], ja_, m, u.t);
                        continue;
                    }
                    let Some(jev) = eliminated_jacobian(problem, st, r, m, jj) else {
                        continue;
                    };
                    add_atb(vg, jev, jev, m, e, e);
                    add_atv(geg, jev, rr, m, e);
                    for_each_coupling(problem, st, r, m, jj, |_, a, ja_| {
                        let t = st.t_red(a);
                        let o = st.reduced_offset[a];
                        add_atv(&mut gr[o..o + t], ja_, rr, m, t);
                        crate::kernels::add_column_squares(&mut diag[o..o + t], ja_, m, t);
                    });
                }
            }
            Ok((cost, gr, diag))
        })
        .collect();
    // Free residuals: fixed chunks, partial sums in chunk order.
    let free = st.free();
    let chunk = free.len().div_ceil(crate::structure::PARTS).max(1);
    let free_bounds: Vec<usize> = (0..=free.len()).step_by(chunk).chain([free.len()]).collect::<Vec<_>>();
    let mut free_bounds = free_bounds;
    free_bounds.dedup();
    let fres_bounds: Vec<usize> = free_bounds
        .iter()
        .map(|&i| st.res_offset[free_pos + i] - st.res_offset[free_pos])
        .collect();
    let fjac_bounds: Vec<usize> = free_bounds
        .iter()
        .map(|&i| st.jac_offset[free_pos + i] - st.jac_offset[free_pos])
        .collect();
    let free_jobs: Vec<_> = split_by(res_free, &fres_bounds)
        .into_iter()
        .zip(split_by(jac_free, &fjac_bounds))
        .enumerate()
        .collect();
    let free_results: Vec<Result<Part, Failure>> = free_jobs
        .into_par_iter()
        .map(|(c, (res, jac))| {
            let mut scratch = Scratch::default();
            let mut gr = vec![0.0; nr];
            let mut diag = vec![0.0; nr];
            let mut cost = 0.0;
            let (rb0, jb0) = (
                st.res_offset[free_pos + free_bounds[c]],
                st.jac_offset[free_pos + free_bounds[c]],
            );
            for i in free_bounds[c]..free_bounds[c + 1] {
                let pos = free_pos + i;
                let r = st.order[pos];
                let rr = &mut res[st.res_offset[pos] - rb0..st.res_offset[pos + 1] - rb0];
                let jj = &mut jac[st.jac_offset[pos] - jb0..st.jac_offset[pos + 1] - jb0];
                let m = rr.len();
                evaluate_one(problem, st, values, prepared, r, rr, Some(jj), &mut scratch)?;
                cost += 0.5 * rr.iter().map(|x| x * x).sum::<f64>();
                let mut off = 0;
                for &BlockId(b) in problem.residual_blocks(ResidualId(r)) {
                    let t = st.tangent[b];
                    let a = st.reduced_of[b];
                    if a != NONE {
                        let ja_ = &jj[off..off + m * t];
                        let o = st.reduced_offset[a as usize];
                        add_atv(&mut gr[o..o + t], ja_, rr, m, t);
                        crate::kernels::add_column_squares(&mut diag[o..o + t], ja_, m, t);
                    }
                    off += m * t;
                }
            }
            Ok((cost, gr, diag))
        })
        .collect();
    lin.gr.clear();
    lin.gr.resize(nr, 0.0);
    lin.diag_r.clear();
    lin.diag_r.resize(nr, 0.0);
    let mut cost = 0.0;
    for part in group_results.into_iter().chain(free_results) {
        let (c, gr, diag) = part.map_err(Failure::into_error)?;
        cost += c;
        for (a, b) in lin.gr.iter_mut().zip(&gr) {
            *a += b;
        }
        for (a, b) in lin.diag_r.iter_mut().zip(&diag) {
            *a += b;
        }
    }
    lin.cost = cost;
    Ok(())
}

/// ½ Σ |L r|² at `values` (a trial step): no Jacobians, nothing stored.
pub(crate) fn cost(
    problem: &Problem,
    st: &Structure,
    values: &[f64],
    prepared: &mut Prepared,
) -> Result<f64, LsqError> {
    Prepared::compute(problem, values, prepared)?;
    let prepared = &*prepared;
    let n = st.order.len();
    let chunk = n.div_ceil(crate::structure::PARTS).max(1);
    let costs: Vec<Result<f64, Failure>> = (0..n.div_ceil(chunk))
        .into_par_iter()
        .map(|c| {
            let mut scratch = Scratch::default();
            let mut res = Vec::new();
            let mut sum = 0.0;
            for pos in c * chunk..((c + 1) * chunk).min(n) {
                let r = st.order[pos];
                res.clear();
                res.resize(st.res_offset[pos + 1] - st.res_offset[pos], 0.0);
                evaluate_one(problem, st, values, prepared, r, &mut res, None, &mut scratch)?;
                sum += 0.5 * res.iter().map(|x| x * x).sum::<f64>();
            }
            Ok(sum)
        })
        .collect();
    let mut total = 0.0;
    for c in costs {
        total += c.map_err(Failure::into_error)?;
    }
    Ok(total)
}
