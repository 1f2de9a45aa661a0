//! The Schur complement on the eliminated blocks.
//!
//! With the unknowns split into reduced ones `r` (photos, cameras) and
//! eliminated ones `e` (object points), the damped Gauss–Newton step solves
//!
//! ```text
//! [ N_rr + λD_r   W          ] [δr]     [g_r]        N = Jᵀ J,  g = Jᵀ (L r)
//! [ Wᵀ            N_ee + λD_e] [δe] = − [g_e]        (whitened J and r)
//! ```
//!
//! `N_ee` is block diagonal: every residual touches at most one eliminated
//! block, so each point block `V_e` couples only to the reduced blocks of
//! its own residuals, through `W_ae = Σ J_aᵀ J_e`. Eliminating
//! `δe = A_e⁻¹ (−g_e − Σ_a W_aeᵀ δr_a)` with `A_e = V_e + λ D_e` leaves
//!
//! ```text
//! S δr = −g_r + Σ_e T_e g_e,   S = N_rr + λ D_r − Σ_e T_e W_eᵀ,   T_ae = W_ae A_e⁻¹
//! ```
//!
//! assembled block by block: each thread owns a range of block rows of S and
//! adds, for every point whose reduced blocks reach into its rows, the
//! products `J_aᵀ J_b` of the point's residuals and `−T_a W_bᵀ` for every
//! pair (a ≤ b) — into slots found once by the structure analysis. λ = 0
//! is the undamped system (rank tests, covariances). `dense::full` solves
//! the same system without elimination: the reference every path here is
//! tested against.

use crate::evaluate::{for_each_coupling, group_couplings, group_residuals, split_by, GroupResidual, Linearization};
use crate::problem::Problem;
use crate::structure::{pair_index, Structure, NONE};
use crate::{BlockId, LsqError, ResidualId};
use rayon::prelude::*;

/// A pivot below this share of its diagonal entry makes a point undetermined
/// (its rays are parallel, or it has one ray), whatever rounding let through.
pub(crate) const POINT_PIVOT_TOLERANCE: f64 = 1e-12;

/// The eliminations of one step: per group `A⁻¹` and `T = W A⁻¹`.
#[derive(Debug, Clone, Default)]
pub(crate) struct Eliminated {
    /// Per group: `A⁻¹` (e × e, row-major).
    pub ainv: Vec<f64>,
    /// Per entry of the structure's `gred`: `Tᵀ = A⁻¹ Wᵀ` (e × t, row-major);
    /// empty when the assembly forms each T as it goes (an iteration's step:
    /// storing them would stream the whole store through memory twice).
    pub t: Vec<f64>,
}

/// The reduced system: S by slots (each t_a × t_b, row-major) and its
/// right-hand side.
#[derive(Debug, Clone, Default)]
pub(crate) struct Reduced {
    pub s: Vec<f64>,
    pub rhs: Vec<f64>,
}

/// Cholesky of the n × n row-major `a` (lower triangle used) and its
/// inverse into `inv`; false when a pivot is not positive or below `tol`
/// of its diagonal entry. Point blocks (n ≤ 3) stay on the stack.
pub(crate) fn small_cholesky_inverse(a: &[f64], n: usize, tol: f64, inv: &mut [f64]) -> bool {
    match n {
        1 => cholesky_inverse_fixed::<1>(a, tol, inv),
        2 => cholesky_inverse_fixed::<2>(a, tol, inv),
        3 => cholesky_inverse_fixed::<3>(a, tol, inv),
        _ => {
            let mut l = vec![0.0; n * n];
            let mut m = vec![0.0; n * n];
            cholesky_inverse(a, n, tol, inv, &mut l, &mut m)
        }
    }
}

#[inline(always)]
fn cholesky_inverse_fixed<const N: usize>(a: &[f64], tol: f64, inv: &mut [f64]) -> bool {
    let mut l = [[0.0f64; N]; N];
    let mut m = [[0.0f64; N]; N];
    let (l, m) = (l.as_flattened_mut(), m.as_flattened_mut());
    cholesky_inverse(a, N, tol, inv, l, m)
}

/// The factorisation and inverse with the scratch `l` and `m` (n × n, zero).
#[inline(always)]
fn cholesky_inverse(a: &[f64], n: usize, tol: f64, inv: &mut [f64], l: &mut [f64], m: &mut [f64]) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= l[j * n + k] * l[j * n + k];
        }
        let aj = a[j * n + j];
        if d.is_nan() || d <= 0.0 || d <= tol * aj.abs() || !d.is_finite() {
            return false;
        }
        let dj = d.sqrt();
        l[j * n + j] = dj;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            l[i * n + j] = s / dj;
        }
    }
    // inv = L⁻ᵀ L⁻¹: first M = L⁻¹ (lower), then inv = Mᵀ M.
    for j in 0..n {
        m[j * n + j] = 1.0 / l[j * n + j];
        for i in j + 1..n {
            let mut s = 0.0;
            for k in j..i {
                s -= l[i * n + k] * m[k * n + j];
            }
            m[i * n + j] = s / l[i * n + i];
        }
    }
    for i in 0..n {
        for j in 0..n {
            let mut s = 0.0;
            for k in i.max(j)..n {
                s += m[k * n + i] * m[k * n + j];
            }
            inv[i * n + j] = s;
        }
    }
    true
}

/// `A_e⁻¹ = (V_e + λ D_e)⁻¹` for every group and `T = W A⁻¹`; an error
/// names the first point that is not determined.
pub(crate) fn eliminate(
    problem: &Problem,
    st: &Structure,
    lin: &Linearization,
    d_e: &[f64],
    lambda: f64,
    keep_t: bool,
    out: &mut Eliminated,
) -> Result<(), LsqError> {
    let (ne, e) = (st.ne(), st.e);
    out.ainv.resize(ne * e * e, 0.0);
    out.t.resize(if keep_t { st.w_offset[st.gred.len()] } else { 0 }, 0.0);
    let parts = &st.group_parts;
    let ainv_bounds: Vec<usize> = parts.iter().map(|&g| g * e * e).collect();
    let t_bounds: Vec<usize> = parts
        .iter()
        .map(|&g| if keep_t { st.w_offset[st.gred_start[g]] } else { 0 })
        .collect();
    let jobs: Vec<_> = split_by(&mut out.ainv, &ainv_bounds)
        .into_iter()
        .zip(split_by(&mut out.t, &t_bounds))
        .enumerate()
        .collect();
    jobs.into_par_iter().try_for_each(|(p, (ainv, t))| {
        let (g0, g1) = (parts[p], parts[p + 1]);
        let t_base = t_bounds[p];
        let mut a = [0.0f64; 9];
        let mut w = Vec::new();
        for g in g0..g1 {
            a[..e * e].copy_from_slice(&lin.v[g * e * e..(g + 1) * e * e]);
            for k in 0..e {
                a[k * e + k] += lambda * d_e[g * e + k];
            }
            let inv = &mut ainv[(g - g0) * e * e..(g - g0 + 1) * e * e];
            if !small_cholesky_inverse(&a[..e * e], e, POINT_PIVOT_TOLERANCE, inv) {
                return Err(LsqError::EliminatedBlockSingular {
                    block: BlockId(st.elim[g]),
                });
            }
            if !keep_t {
                continue;
            }
            group_couplings(problem, st, lin, g, &mut w);
            let w_base = st.w_offset[st.gred_start[g]];
            for k in st.gred_start[g]..st.gred_start[g + 1] {
                let tt = st.t_red(st.gred[k] as usize);
                let (w0, w1) = (st.w_offset[k], st.w_offset[k + 1]);
                let wk = &w[w0 - w_base..w1 - w_base];
                crate::kernels::mul_left(&mut t[w0 - t_base..w1 - t_base], inv, wk, e, tt);
            }
        }
        Ok(())
    })
}

/// `s += aᵀ b` into a slot of t_a × t_b (a: m × t_a, b: m × t_b, row-major),
/// or `aᵀb + bᵀa` into a diagonal slot when `both` (the same block twice).
#[inline]
fn add_jtj(s: &mut [f64], a: &[f64], b: &[f64], m: usize, ta: usize, tb: usize, both: bool) {
    crate::evaluate::add_atb(s, a, b, m, ta, tb);
    if both {
        crate::evaluate::add_atb(s, b, a, m, tb, ta);
    }
}

/// The reduced system S (damped by `lambda · d_r` on the diagonal) and its
/// right-hand side; see the module documentation.
pub(crate) fn assemble(
    problem: &Problem,
    st: &Structure,
    lin: &Linearization,
    el: &Eliminated,
    d_r: &[f64],
    lambda: f64,
    out: &mut Reduced,
) {
    out.s.resize(st.slot_offset[st.block_col.len()], 0.0);
    out.rhs.resize(st.nr(), 0.0);
    let rows = &st.row_parts;
    let s_bounds: Vec<usize> = rows.iter().map(|&a| st.slot_offset[st.row_start[a]]).collect();
    let b_bounds: Vec<usize> = rows.iter().map(|&a| st.reduced_offset[a]).collect();
    let jobs: Vec<_> = split_by(&mut out.s, &s_bounds)
        .into_iter()
        .zip(split_by(&mut out.rhs, &b_bounds))
        .enumerate()
        .collect();
    let arch = pulp::Arch::new();
    jobs.into_par_iter().for_each(|(p, (s, rhs))| {
        arch.dispatch(AssembleRows {
            problem,
            st,
            lin,
            el,
            d_r,
            lambda,
            rows: (rows[p], rows[p + 1]),
            bases: (s_bounds[p], b_bounds[p]),
            s,
            rhs,
        })
    });
}

/// One thread's block rows of S, for [`pulp::Arch::dispatch`]: the loops
/// are compiled for the processor's vector unit (no fused multiply-add, so
/// the results are the same bits on every processor).
struct AssembleRows<'a> {
    problem: &'a Problem,
    st: &'a Structure,
    lin: &'a Linearization,
    el: &'a Eliminated,
    d_r: &'a [f64],
    lambda: f64,
    rows: (usize, usize),
    bases: (usize, usize),
    s: &'a mut [f64],
    rhs: &'a mut [f64],
}

impl pulp::WithSimd for AssembleRows<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let AssembleRows {
            problem,
            st,
            lin,
            el,
            d_r,
            lambda,
            rows: (r0, r1),
            bases: (s_base, b_base),
            s,
            rhs,
        } = self;
        let (ne, e) = (st.ne(), st.e);
        let free_pos = st.group_start[ne];
        let mut t_buf = [0.0f64; 3 * 16];
        let mut t_heap = Vec::new();
        let mut w = Vec::new();
        s.fill(0.0);
        for a in r0..r1 {
            let t = st.t_red(a);
            let d = st.slot_offset[st.row_start[a]] - s_base;
            let o = st.reduced_offset[a];
            for k in 0..t {
                s[d + k * t + k] += lambda * d_r[o + k];
                rhs[o - b_base + k] = -lin.gr[o + k];
            }
        }
        let rows = (r0 as u32, r1 as u32);
        for g in 0..ne {
            let gr = &st.gred[st.gred_start[g]..st.gred_start[g + 1]];
            let k = gr.len();
            if k == 0 || gr[0] as usize >= r1 || (gr[k - 1] as usize) < r0 {
                continue;
            }
            let lo = gr.partition_point(|&a| (a as usize) < r0);
            let hi = gr.partition_point(|&a| (a as usize) < r1);
            let slots = &st.pair_slot[st.pair_start[g]..st.pair_start[g + 1]];
            // N_rr: the products of the point's own residuals; the
            // couplings W of its reduced blocks from la = lo on (the pairs
            // (la, lb ≥ la) of this thread's rows need no others), formed
            // while the residuals' Jacobians are in cache.
            let k0 = st.gred_start[g];
            let w_base = st.w_offset[k0 + lo];
            w.clear();
            w.resize(st.w_offset[k0 + k] - w_base, 0.0);
            let uniform = st.uniform.as_ref().map(|u| (u, u.m, u.t, e));
            let terms = GroupTerms {
                st,
                lin,
                g,
                lo,
                slots,
                k,
                rows,
                s_base,
            };
            match uniform {
                Some((u, 2, 9, 3)) => terms.uniform::<2, 9, 3>(u, s, &mut w),
                Some((u, 2, 6, 3)) => terms.uniform::<2, 6, 3>(u, s, &mut w),
                Some((u, 2, 3, 3)) => terms.uniform::<2, 3, 3>(u, s, &mut w),
                _ => {
                    for GroupResidual { r, m, jac, je: jev } in group_residuals(problem, st, lin, g) {
                        add_residual_products(problem, st, r, m, jac, slots, k, rows, s, s_base);
                        for_each_coupling(problem, st, r, m, jac, |l, a, ja| {
                            if l >= lo {
                                let t = st.t_red(a);
                                let wo = st.w_offset[k0 + l] - w_base;
                                crate::kernels::add_atb(&mut w[wo..wo + e * t], jev, ja, m, e, t);
                            }
                        });
                    }
                }
            }
            // −T_a W_bᵀ and the right-hand side T_a g_e.
            let ge = &lin.ge[g * e..(g + 1) * e];
            let ainv = &el.ainv[g * e * e..(g + 1) * e * e];
            for la in lo..hi {
                let a = gr[la] as usize;
                let ta = st.t_red(a);
                let (w0, w1) = (st.w_offset[k0 + la], st.w_offset[k0 + la + 1]);
                let w_a = &w[w0 - w_base..w1 - w_base];
                let t_a: &[f64] = if !el.t.is_empty() {
                    &el.t[w0..w1]
                } else if e * ta <= t_buf.len() {
                    crate::kernels::mul_left(&mut t_buf, ainv, w_a, e, ta);
                    &t_buf[..e * ta]
                } else {
                    t_heap.resize(e * ta, 0.0);
                    crate::kernels::mul_left(&mut t_heap, ainv, w_a, e, ta);
                    &t_heap
                };
                let o = st.reduced_offset[a] - b_base;
                crate::kernels::add_atv(&mut rhs[o..o + ta], t_a, ge, e, ta);
                for lb in la..k {
                    let tb = st.t_red(gr[lb] as usize);
                    let w_b = &w[st.w_offset[k0 + lb] - w_base..st.w_offset[k0 + lb + 1] - w_base];
                    let so = st.slot_offset[slots[pair_index(la, lb, k)] as usize] - s_base;
                    crate::kernels::sub_atb(&mut s[so..so + ta * tb], t_a, w_b, e, ta, tb);
                }
            }
        }
        // The free residuals (priors on reduced blocks, control in known photos).
        for (f, &r) in st.free().iter().enumerate() {
            let pos = free_pos + f;
            let fr = &st.free_red[st.free_red_start[f]..st.free_red_start[f + 1]];
            if !fr.iter().any(|&a| a >= rows.0 && a < rows.1) {
                continue;
            }
            let m = st.res_offset[pos + 1] - st.res_offset[pos];
            let jac = &lin.jacobians[st.jac_offset[pos]..st.jac_offset[pos + 1]];
            let slots = &st.free_pair_slot[st.free_pair_start[f]..st.free_pair_start[f + 1]];
            add_residual_products(problem, st, r, m, jac, slots, fr.len(), rows, s, s_base);
        }
    }
}

/// One group's residuals in one thread's rows of S, for the products of
/// its residuals (`N_rr`) and its couplings W.
struct GroupTerms<'a> {
    st: &'a Structure,
    lin: &'a Linearization,
    g: usize,
    /// The first of the group's reduced blocks (in `gred`) in these rows.
    lo: usize,
    slots: &'a [u32],
    k: usize,
    rows: (u32, u32),
    s_base: usize,
}

impl GroupTerms<'_> {
    /// The residual terms when every residual has the [`Uniform`] shape
    /// (M rows, T reduced and E eliminated unknowns): `J_aᵀ J_a` into a's
    /// diagonal slot when a lies in these rows, and `Wᵀ_a += J_eᵀ J_a` for
    /// the blocks from `lo` on into `w` (as the general loop, without
    /// looking at the residual's blocks).
    ///
    /// [`Uniform`]: crate::structure::Uniform
    #[inline(always)]
    fn uniform<const M: usize, const T: usize, const E: usize>(
        &self,
        u: &crate::structure::Uniform,
        s: &mut [f64],
        w: &mut [f64],
    ) {
        let GroupTerms {
            st,
            lin,
            g,
            lo,
            slots,
            k,
            rows: (r0, r1),
            s_base,
        } = *self;
        for pos in st.group_start[g]..st.group_start[g + 1] {
            let j0 = st.jac_offset[pos];
            let jac = &lin.jacobians[j0..j0 + M * (T + E)];
            let (ja, je) = u.split(jac, M * T);
            let a = u.reduced[pos];
            let l = u.local[pos] as usize;
            if a >= r0 && a < r1 {
                let so = st.slot_offset[slots[pair_index(l, l, k)] as usize] - s_base;
                crate::kernels::add_atb(&mut s[so..so + T * T], ja, ja, M, T, T);
            }
            if l >= lo {
                let wo = (l - lo) * E * T;
                crate::kernels::add_atb(&mut w[wo..wo + E * T], je, ja, M, E, T);
            }
        }
    }
}

/// Adds `J_pᵀ J_q` of residual r's reduced blocks (p, q) whose row lies in
/// this thread's rows to their slots; `slots` are the pair slots of the
/// local indices the structure gave the residual's blocks (k of them).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn add_residual_products(
    problem: &Problem,
    st: &Structure,
    r: usize,
    m: usize,
    jac: &[f64],
    slots: &[u32],
    k: usize,
    (r0, r1): (u32, u32),
    s: &mut [f64],
    s_base: usize,
) {
    let blocks = problem.residual_blocks(ResidualId(r));
    let base = problem.residual_start[r];
    let mut off_p = 0;
    for (p, &BlockId(bp)) in blocks.iter().enumerate() {
        let tp = st.tangent[bp];
        let ap = st.reduced_of[bp];
        let lp = st.local[base + p];
        if ap != NONE && ap >= r0 && ap < r1 {
            let jp = &jac[off_p..off_p + m * tp];
            let mut off_q = 0;
            for (q, &BlockId(bq)) in blocks.iter().enumerate() {
                let tq = st.tangent[bq];
                let lq = st.local[base + q];
                if st.reduced_of[bq] != NONE && (lq > lp || (lq == lp && q >= p)) {
                    let jq = &jac[off_q..off_q + m * tq];
                    let so = st.slot_offset[slots[pair_index(lp as usize, lq as usize, k)] as usize] - s_base;
                    add_jtj(&mut s[so..so + tp * tq], jp, jq, m, tp, tq, lq == lp && q != p);
                }
                off_q += m * tq;
            }
        }
        off_p += m * tp;
    }
}

/// `δe = A⁻¹ (−g_e − Σ_a W_aᵀ δr_a)` for every group.
/// `Σ_a W_aᵀ δr_a` is formed residual by residual as `J_eᵀ (Σ_a J_a δr_a)`,
/// from the Jacobians (W is not stored).
pub(crate) fn back_substitute(
    problem: &Problem,
    st: &Structure,
    lin: &Linearization,
    el: &Eliminated,
    dr: &[f64],
    de: &mut [f64],
) {
    let e = st.e;
    let parts = &st.group_parts;
    let bounds: Vec<usize> = parts.iter().map(|&g| g * e).collect();
    split_by(de, &bounds).into_par_iter().enumerate().for_each(|(p, de)| {
        let (g0, g1) = (parts[p], parts[p + 1]);
        let mut rhs = [0.0f64; 3];
        let mut jd_buf = [0.0f64; 16];
        let mut jd_heap = Vec::new();
        for g in g0..g1 {
            for c in 0..e {
                rhs[c] = -lin.ge[g * e + c];
            }
            match st.uniform.as_ref().map(|u| (u, u.m, u.t, e)) {
                Some((u, 2, 9, 3)) => uniform_back::<2, 9, 3>(st, lin, u, g, dr, &mut rhs),
                Some((u, 2, 6, 3)) => uniform_back::<2, 6, 3>(st, lin, u, g, dr, &mut rhs),
                Some((u, 2, 3, 3)) => uniform_back::<2, 3, 3>(st, lin, u, g, dr, &mut rhs),
                _ => general_back(problem, st, lin, g, dr, &mut rhs[..e], &mut jd_buf, &mut jd_heap),
            }
            let inv = &el.ainv[g * e * e..(g + 1) * e * e];
            for c in 0..e {
                de[(g - g0) * e + c] = (0..e).map(|x| inv[c * e + x] * rhs[x]).sum();
            }
        }
    });
}

/// `rhs −= Σ J_eᵀ J_a δr_a` over group g's residuals of the [`Uniform`]
/// shape.
///
/// [`Uniform`]: crate::structure::Uniform
#[inline(always)]
fn uniform_back<const M: usize, const T: usize, const E: usize>(
    st: &Structure,
    lin: &Linearization,
    u: &crate::structure::Uniform,
    g: usize,
    dr: &[f64],
    rhs: &mut [f64],
) {
    for pos in st.group_start[g]..st.group_start[g + 1] {
        let j0 = st.jac_offset[pos];
        let jac = &lin.jacobians[j0..j0 + M * (T + E)];
        let (ja, je) = u.split(jac, M * T);
        let o = st.reduced_offset[u.reduced[pos] as usize];
        let mut jd = [0.0f64; M];
        crate::kernels::sub_av(&mut jd, ja, &dr[o..o + T], M, T);
        crate::kernels::add_atv(&mut rhs[..E], je, &jd, M, E);
    }
}

/// `rhs −= Σ J_eᵀ J_a δr_a` over group g's residuals, any shape.
#[allow(clippy::too_many_arguments)]
fn general_back(
    problem: &Problem,
    st: &Structure,
    lin: &Linearization,
    g: usize,
    dr: &[f64],
    rhs: &mut [f64],
    jd_buf: &mut [f64; 16],
    jd_heap: &mut Vec<f64>,
) {
    let e = st.e;
    for GroupResidual { r, m, jac, je: jev } in group_residuals(problem, st, lin, g) {
        let jd: &mut [f64] = if m <= jd_buf.len() {
            &mut jd_buf[..m]
        } else {
            jd_heap.resize(m, 0.0);
            &mut jd_heap[..m]
        };
        jd.fill(0.0);
        for_each_coupling(problem, st, r, m, jac, |_, a, ja| {
            let t = st.t_red(a);
            let d = &dr[st.reduced_offset[a]..st.reduced_offset[a] + t];
            crate::kernels::sub_av(jd, ja, d, m, t);
        });
        // rhs −= J_eᵀ (J_a δr_a), with jd holding −J_a δr_a.
        crate::kernels::add_atv(&mut rhs[..e], jev, jd, m, e);
    }
}

/// `(gᵀδ, |Jδ|²)` of the step (δr, δe), for the model decrease
/// `−(gᵀδ + ½ |Jδ|²)`; summed part by part in a fixed order.
pub(crate) fn model_terms(
    problem: &Problem,
    st: &Structure,
    lin: &Linearization,
    dr: &[f64],
    de: &[f64],
) -> (f64, f64) {
    let e = st.e;
    let n = st.order.len();
    let chunk = n.div_ceil(crate::structure::PARTS).max(1);
    let parts: Vec<f64> = (0..n.div_ceil(chunk))
        .into_par_iter()
        .map(|c| {
            let mut sum = 0.0;
            let mut jd = [0.0f64; 16];
            let mut jd_vec = Vec::new();
            for pos in c * chunk..((c + 1) * chunk).min(n) {
                let r = st.order[pos];
                let m = st.res_offset[pos + 1] - st.res_offset[pos];
                let acc: &mut [f64] = if m <= jd.len() {
                    &mut jd[..m]
                } else {
                    jd_vec.resize(m, 0.0);
                    &mut jd_vec[..]
                };
                acc.fill(0.0);
                let jac = &lin.jacobians[st.jac_offset[pos]..st.jac_offset[pos + 1]];
                let mut off = 0;
                for &BlockId(b) in problem.residual_blocks(ResidualId(r)) {
                    let t = st.tangent[b];
                    if t == 0 {
                        continue;
                    }
                    let d: &[f64] = if st.reduced_of[b] != NONE {
                        let o = st.reduced_offset[st.reduced_of[b] as usize];
                        &dr[o..o + t]
                    } else {
                        let g = st.elim_of[b] as usize;
                        &de[g * e..(g + 1) * e]
                    };
                    let jb = &jac[off..off + m * t];
                    for i in 0..m {
                        acc[i] += (0..t).map(|c| jb[i * t + c] * d[c]).sum::<f64>();
                    }
                    off += m * t;
                }
                sum += acc.iter().map(|x| x * x).sum::<f64>();
            }
            sum
        })
        .collect();
    let jd2: f64 = parts.iter().sum();
    let g_dr: f64 = lin.gr.iter().zip(dr).map(|(a, b)| a * b).sum();
    let g_de: f64 = lin.ge.iter().zip(de).map(|(a, b)| a * b).sum();
    (g_dr + g_de, jd2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::{linearize, Prepared};
    use crate::problem::{BlockValues, CostFunction, EvaluationError, Weight};
    use crate::Manifold;

    /// A smooth two-row residual of a t-block `c` and a point `p`, its
    /// blocks in either order.
    struct Toy {
        t: usize,
        point_first: bool,
        uv: [f64; 2],
    }

    impl CostFunction for Toy {
        fn num_residuals(&self) -> usize {
            2
        }
        fn evaluate(
            &self,
            blocks: &[BlockValues<'_>],
            res: &mut [f64],
            jac: &mut [Option<&mut [f64]>],
        ) -> Result<(), EvaluationError> {
            let (ic, ip) = if self.point_first { (1, 0) } else { (0, 1) };
            let (c, p) = (blocks[ic].values, blocks[ip].values);
            let t = self.t;
            // r_i = Σ_k c_k sin((k + i + 1) p_{k mod 3}) + p_i p_{i+1} − uv_i
            for i in 0..2 {
                let mut r = p[i] * p[i + 1] - self.uv[i];
                for k in 0..t {
                    r += c[k] * ((k + i + 1) as f64 * p[k % 3]).sin();
                }
                res[i] = r;
            }
            if let Some(jc) = jac[ic].as_deref_mut() {
                for i in 0..2 {
                    for k in 0..t {
                        jc[i * t + k] = ((k + i + 1) as f64 * p[k % 3]).sin();
                    }
                }
            }
            if let Some(jp) = jac[ip].as_deref_mut() {
                jp.fill(0.0);
                for i in 0..2 {
                    jp[i * 3 + i] += p[i + 1];
                    jp[i * 3 + i + 1] += p[i];
                    for k in 0..t {
                        let f = (k + i + 1) as f64;
                        jp[i * 3 + k % 3] += c[k] * f * (f * p[k % 3]).cos();
                    }
                }
            }
            Ok(())
        }
    }

    /// 5 blocks of t unknowns, 12 points, each seen by 2..5 blocks (one of
    /// them twice by the same block), and a prior on block 0.
    fn toy_problem(t: usize, point_first: bool) -> Problem {
        let mut p = Problem::new();
        let cams: Vec<BlockId> = (0..5)
            .map(|j| {
                let v: Vec<f64> = (0..t).map(|k| 0.3 + 0.1 * (j * t + k) as f64).collect();
                p.add_block(&v, Manifold::euclidean(t), false)
            })
            .collect();
        for q in 0..12 {
            let x = [0.2 + 0.05 * q as f64, -0.4 + 0.03 * q as f64, 0.7 - 0.02 * q as f64];
            let pb = p.add_block(&x, Manifold::euclidean(3), true);
            let seen = 2 + q % 4;
            for s in 0..seen {
                let c = cams[(q + 2 * s) % 5];
                let blocks = if point_first { [pb, c] } else { [c, pb] };
                let uv = [0.1 * s as f64, -0.2 * q as f64];
                p.add_residual(Box::new(Toy { t, point_first, uv }), &blocks, Weight::Identity);
            }
            if q == 3 {
                let blocks = if point_first { [pb, cams[3]] } else { [cams[3], pb] };
                p.add_residual(
                    Box::new(Toy {
                        t,
                        point_first,
                        uv: [0.5, 0.5],
                    }),
                    &blocks,
                    Weight::Identity,
                );
            }
        }
        struct Prior(usize);
        impl CostFunction for Prior {
            fn num_residuals(&self) -> usize {
                self.0
            }
            fn evaluate(
                &self,
                blocks: &[BlockValues<'_>],
                res: &mut [f64],
                jac: &mut [Option<&mut [f64]>],
            ) -> Result<(), EvaluationError> {
                res.copy_from_slice(blocks[0].values);
                if let Some(j) = jac[0].as_deref_mut() {
                    j.fill(0.0);
                    for k in 0..self.0 {
                        j[k * self.0 + k] = 1.0;
                    }
                }
                Ok(())
            }
        }
        p.add_residual(Box::new(Prior(t)), &[cams[0]], Weight::Identity);
        p
    }

    /// The fixed-size kernels of a uniform structure against the general
    /// loops on the same linearisation: S, its right-hand side, the
    /// statistics' T and the back-substitution, damped and undamped.
    #[test]
    fn uniform_kernels_equal_the_general_loops() {
        for (t, point_first) in [(9, false), (6, true), (3, false), (6, false)] {
            let problem = toy_problem(t, point_first);
            let fast = Structure::new(&problem).unwrap();
            let u = fast.uniform.as_ref().expect("a uniform structure");
            assert_eq!((u.m, u.t, u.reduced_first), (2, t, !point_first));
            let mut general = fast.clone();
            general.uniform = None;
            let mut lin = Linearization::default();
            linearize(&problem, &fast, &problem.values, &mut Prepared::default(), &mut lin).unwrap();
            let d_r: Vec<f64> = (0..fast.nr()).map(|i| 1.0 + 0.1 * i as f64).collect();
            let d_e: Vec<f64> = (0..fast.ne() * 3).map(|i| 2.0 + 0.01 * i as f64).collect();
            for (lambda, keep_t) in [(0.0, true), (0.3, false)] {
                let run = |st: &Structure| {
                    let (mut el, mut red) = (Eliminated::default(), Reduced::default());
                    eliminate(&problem, st, &lin, &d_e, lambda, keep_t, &mut el).unwrap();
                    assemble(&problem, st, &lin, &el, &d_r, lambda, &mut red);
                    let dr: Vec<f64> = (0..st.nr()).map(|i| (i as f64 * 0.7).sin()).collect();
                    let mut de = vec![0.0; st.ne() * 3];
                    back_substitute(&problem, st, &lin, &el, &dr, &mut de);
                    (el.t, red.s, red.rhs, de)
                };
                let (a, b) = (run(&fast), run(&general));
                for (what, x, y) in [
                    ("T", &a.0, &b.0),
                    ("S", &a.1, &b.1),
                    ("rhs", &a.2, &b.2),
                    ("δe", &a.3, &b.3),
                ] {
                    assert_eq!(x.len(), y.len(), "t = {t}: {what}");
                    let scale = y.iter().fold(1e-300f64, |m, v| m.max(v.abs()));
                    for (p, q) in x.iter().zip(y) {
                        assert!(
                            (p - q).abs() <= 1e-14 * scale,
                            "t = {t}, λ = {lambda}: {what} {p} vs {q}"
                        );
                    }
                }
                assert!(a.1.iter().any(|&v| v != 0.0));
            }
        }
    }

    #[test]
    fn a_residual_on_two_reduced_blocks_is_not_uniform() {
        let mut problem = toy_problem(6, false);
        let a = problem.add_block(&[0.1; 6], Manifold::euclidean(6), false);
        let p = problem.add_block(&[0.1, 0.2, 0.3], Manifold::euclidean(3), true);
        struct Three;
        impl CostFunction for Three {
            fn num_residuals(&self) -> usize {
                2
            }
            fn evaluate(
                &self,
                _: &[BlockValues<'_>],
                res: &mut [f64],
                jac: &mut [Option<&mut [f64]>],
            ) -> Result<(), EvaluationError> {
                res.fill(0.0);
                for j in jac.iter_mut().flatten() {
                    j.fill(0.5);
                }
                Ok(())
            }
        }
        problem.add_residual(Box::new(Three), &[a, BlockId(1), p], Weight::Identity);
        problem.add_residual(Box::new(Three), &[a, BlockId(2), p], Weight::Identity);
        assert!(Structure::new(&problem).unwrap().uniform.is_none());
    }
}
