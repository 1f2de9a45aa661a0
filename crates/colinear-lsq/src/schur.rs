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

use crate::evaluate::{split_by, Linearization};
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
    st: &Structure,
    lin: &Linearization,
    d_e: &[f64],
    lambda: f64,
    keep_t: bool,
    out: &mut Eliminated,
) -> Result<(), LsqError> {
    let (ne, e) = (st.ne(), st.e);
    out.ainv.resize(ne * e * e, 0.0);
    out.t.resize(if keep_t { lin.w.len() } else { 0 }, 0.0);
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
            for k in st.gred_start[g]..st.gred_start[g + 1] {
                let tt = st.t_red(st.gred[k] as usize);
                let (w0, w1) = (st.w_offset[k], st.w_offset[k + 1]);
                let w = &lin.w[w0..w1];
                crate::kernels::mul_left(&mut t[w0 - t_base..w1 - t_base], inv, w, e, tt);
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
            // N_rr: the products of the point's own residuals.
            for pos in st.group_start[g]..st.group_start[g + 1] {
                let r = st.order[pos];
                let m = st.res_offset[pos + 1] - st.res_offset[pos];
                let jac = &lin.jacobians[st.jac_offset[pos]..st.jac_offset[pos + 1]];
                add_residual_products(problem, st, r, m, jac, slots, k, rows, s, s_base);
            }
            // −T_a W_bᵀ and the right-hand side T_a g_e.
            let ge = &lin.ge[g * e..(g + 1) * e];
            let k0 = st.gred_start[g];
            let ainv = &el.ainv[g * e * e..(g + 1) * e * e];
            for la in lo..hi {
                let a = gr[la] as usize;
                let ta = st.t_red(a);
                let (w0, w1) = (st.w_offset[k0 + la], st.w_offset[k0 + la + 1]);
                let t_a: &[f64] = if !el.t.is_empty() {
                    &el.t[w0..w1]
                } else if e * ta <= t_buf.len() {
                    crate::kernels::mul_left(&mut t_buf, ainv, &lin.w[w0..w1], e, ta);
                    &t_buf[..e * ta]
                } else {
                    t_heap.resize(e * ta, 0.0);
                    crate::kernels::mul_left(&mut t_heap, ainv, &lin.w[w0..w1], e, ta);
                    &t_heap
                };
                let o = st.reduced_offset[a] - b_base;
                crate::kernels::add_atv(&mut rhs[o..o + ta], t_a, ge, e, ta);
                for lb in la..k {
                    let tb = st.t_red(gr[lb] as usize);
                    let w_b = &lin.w[st.w_offset[k0 + lb]..st.w_offset[k0 + lb + 1]];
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
pub(crate) fn back_substitute(st: &Structure, lin: &Linearization, el: &Eliminated, dr: &[f64], de: &mut [f64]) {
    let e = st.e;
    let parts = &st.group_parts;
    let bounds: Vec<usize> = parts.iter().map(|&g| g * e).collect();
    split_by(de, &bounds).into_par_iter().enumerate().for_each(|(p, de)| {
        let (g0, g1) = (parts[p], parts[p + 1]);
        let mut rhs = [0.0f64; 3];
        for g in g0..g1 {
            for c in 0..e {
                rhs[c] = -lin.ge[g * e + c];
            }
            let k0 = st.gred_start[g];
            for (l, &a) in st.gred[k0..st.gred_start[g + 1]].iter().enumerate() {
                let t = st.t_red(a as usize);
                let w = &lin.w[st.w_offset[k0 + l]..st.w_offset[k0 + l + 1]];
                let d = &dr[st.reduced_offset[a as usize]..st.reduced_offset[a as usize] + t];
                crate::kernels::sub_av(&mut rhs[..e], w, d, e, t);
            }
            let inv = &el.ainv[g * e * e..(g + 1) * e * e];
            for c in 0..e {
                de[(g - g0) * e + c] = (0..e).map(|x| inv[c * e + x] * rhs[x]).sum();
            }
        }
    });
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
