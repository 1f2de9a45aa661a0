//! The fused, fixed-size kernels of a bipartite problem, each run point by
//! point on contiguous ranges (one per thread) so that a point's residuals,
//! Jacobians and its 3×3 block stay in cache while they are reduced:
//!
//! * [`linearize`]: residuals `r`, Jacobians `J_c` (camera) and `J_p`
//!   (point) per observation; per point `V = Σ J_pᵀ J_p`, `g_p = Σ J_pᵀ r`;
//!   per camera `U = Σ J_cᵀ J_c`, `g_c = Σ J_cᵀ r` (camera by camera, so no
//!   thread writes another's block and the sums do not depend on threads).
//! * [`schur`]: with `A = V + λ D_p`, `W = J_cᵀ J_p`,
//!   `S = U + λ D_c − Σ W A⁻¹ Wᵀ`, `b = −g_c + Σ W A⁻¹ g_p`, each thread
//!   owning a range of rows of S.
//! * [`back_substitute`]: `δp = A⁻¹ (−g_p − Σ Wᵀ δc)`, and `Jδ` for the
//!   model decrease `−(gᵀδ + ½|Jδ|²)`.

use super::structure::BipartiteStructure;
use super::PairCost;
use nalgebra::{SMatrix, SVector};
use rayon::prelude::*;

/// The linearisation at the current values.
pub(crate) struct Linear<const R: usize, const C: usize, const P: usize> {
    pub res: Vec<SVector<f64, R>>,
    pub jc: Vec<SMatrix<f64, R, C>>,
    pub jp: Vec<SMatrix<f64, R, P>>,
    pub v: Vec<SMatrix<f64, P, P>>,
    pub gp: Vec<SVector<f64, P>>,
    pub u: Vec<SMatrix<f64, C, C>>,
    pub gc: Vec<SVector<f64, C>>,
    /// Cost per point (summed in point order: no dependence on threads).
    pub point_cost: Vec<f64>,
    /// Per point range: its share of `u` and `gc`.
    pub part_u: Vec<Vec<SMatrix<f64, C, C>>>,
    pub part_g: Vec<Vec<SVector<f64, C>>>,
}

impl<const R: usize, const C: usize, const P: usize> Linear<R, C, P> {
    pub fn new(st: &BipartiteStructure) -> Self {
        let n = st.obs_index.len();
        Linear {
            res: vec![SVector::zeros(); n],
            jc: vec![SMatrix::zeros(); n],
            jp: vec![SMatrix::zeros(); n],
            v: vec![SMatrix::zeros(); st.num_points],
            gp: vec![SVector::zeros(); st.num_points],
            u: vec![SMatrix::zeros(); st.num_cameras],
            gc: vec![SVector::zeros(); st.num_cameras],
            point_cost: vec![0.0; st.num_points],
            part_u: Vec::new(),
            part_g: Vec::new(),
        }
    }

    /// ½ Σ |r|².
    pub fn cost(&self) -> f64 {
        self.point_cost.iter().sum()
    }
}

/// Splits `v` at the given boundaries (ascending, first 0, last len).
pub(crate) fn split_mut<'a, T>(mut v: &'a mut [T], bounds: &[usize]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(bounds.len().saturating_sub(1));
    for w in bounds.windows(2) {
        let (a, b) = v.split_at_mut(w[1] - w[0]);
        out.push(a);
        v = b;
    }
    out
}

/// An observation that could not be evaluated (caller's index).
#[derive(Debug, Clone, Copy)]
pub(crate) struct NotEvaluable(pub usize);

/// Residuals, Jacobians and the per-block normal-equation terms.
pub(crate) fn linearize<F, const R: usize, const C: usize, const P: usize>(
    st: &BipartiteStructure,
    cost: &F,
    cameras: &[[f64; C]],
    points: &[[f64; P]],
    point_parts: &[usize],
    lin: &mut Linear<R, C, P>,
) -> Result<(), NotEvaluable>
where
    F: PairCost<R, C, P>,
{
    let prepared: Vec<F::Camera> = cameras.par_iter().map(|c| cost.prepare(c)).collect();
    let obs_bounds: Vec<usize> = point_parts.iter().map(|&p| st.point_start[p]).collect();
    let res = split_mut(&mut lin.res, &obs_bounds);
    let jc = split_mut(&mut lin.jc, &obs_bounds);
    let jp = split_mut(&mut lin.jp, &obs_bounds);
    let v = split_mut(&mut lin.v, point_parts);
    let gp = split_mut(&mut lin.gp, point_parts);
    let pc = split_mut(&mut lin.point_cost, point_parts);
    // Camera blocks accumulate per part as the observations stream by (a
    // camera-major second pass would re-read every Jacobian at random);
    // the parts are summed in a fixed order.
    let parts = point_parts.len() - 1;
    lin.part_u.resize_with(parts, Vec::new);
    lin.part_g.resize_with(parts, Vec::new);
    let jobs: Vec<_> = res
        .into_iter()
        .zip(jc)
        .zip(jp)
        .zip(v)
        .zip(gp)
        .zip(pc)
        .zip(lin.part_u.iter_mut().zip(lin.part_g.iter_mut()))
        .enumerate()
        .collect();
    let nc = st.num_cameras;
    jobs.into_par_iter()
        .try_for_each(|(t, ((((((res, jc), jp), v), gp), pc), (pu, pg)))| {
            pu.clear();
            pu.resize(nc, SMatrix::zeros());
            pg.clear();
            pg.resize(nc, SVector::zeros());
            let (p0, p1) = (point_parts[t], point_parts[t + 1]);
            let base = st.point_start[p0];
            for i in p0..p1 {
                let mut vi = SMatrix::<f64, P, P>::zeros();
                let mut gi = SVector::<f64, P>::zeros();
                let mut ci = 0.0;
                for pos in st.point_start[i]..st.point_start[i + 1] {
                    let l = pos - base;
                    let cam = st.obs_camera[pos] as usize;
                    let r = cost
                        .evaluate(
                            st.obs_index[pos],
                            &prepared[cam],
                            &points[i],
                            Some((&mut jc[l], &mut jp[l])),
                        )
                        .ok_or(NotEvaluable(st.obs_index[pos]))?;
                    res[l] = r;
                    vi += jp[l].tr_mul(&jp[l]);
                    gi += jp[l].tr_mul(&r);
                    ci += 0.5 * r.norm_squared();
                    let jt = jc[l].transpose();
                    add_abt(&mut pu[cam], &jt, &jt);
                    pg[cam] += jt * r;
                }
                v[i - p0] = vi;
                gp[i - p0] = gi;
                pc[i - p0] = ci;
            }
            Ok(())
        })?;
    let (part_u, part_g) = (&lin.part_u, &lin.part_g);
    lin.u
        .par_iter_mut()
        .zip(lin.gc.par_iter_mut())
        .enumerate()
        .for_each(|(j, (u, g))| {
            *u = part_u.iter().map(|p| p[j]).sum();
            *g = part_g.iter().map(|p| p[j]).sum();
        });
    Ok(())
}

/// The cost ½ Σ |r|² at trial values; `None` if an observation cannot be
/// evaluated there or the cost is not finite.
pub(crate) fn trial_cost<F, const R: usize, const C: usize, const P: usize>(
    st: &BipartiteStructure,
    cost: &F,
    cameras: &[[f64; C]],
    points: &[[f64; P]],
    point_parts: &[usize],
) -> Option<f64>
where
    F: PairCost<R, C, P>,
{
    let prepared: Vec<F::Camera> = cameras.par_iter().map(|c| cost.prepare(c)).collect();
    let mut pc = vec![0.0; st.num_points];
    let parts = split_mut(&mut pc, point_parts);
    let ok = parts.into_par_iter().enumerate().all(|(t, pc)| {
        let p0 = point_parts[t];
        for i in p0..point_parts[t + 1] {
            let mut ci = 0.0;
            for pos in st.point_start[i]..st.point_start[i + 1] {
                let cam = st.obs_camera[pos] as usize;
                match cost.evaluate(st.obs_index[pos], &prepared[cam], &points[i], None) {
                    Some(r) => ci += 0.5 * r.norm_squared(),
                    None => return false,
                }
            }
            pc[i - p0] = ci;
        }
        true
    });
    let total: f64 = pc.iter().sum();
    // 2·cost (vᵀPv) must stay finite as well.
    (ok && (2.0 * total).is_finite()).then_some(total)
}

/// `m −= a bᵀ` column by column on plain slices: with the sizes known at
/// compile time this unrolls into straight vector code, where the generic
/// product builds a temporary and walks it twice.
#[inline(always)]
fn sub_abt<const C: usize, const P: usize>(m: &mut SMatrix<f64, C, C>, a: &SMatrix<f64, C, P>, b: &SMatrix<f64, C, P>) {
    update_abt::<C, P, true>(m, a, b)
}

/// `m += a bᵀ`, see [`sub_abt`].
#[inline(always)]
fn add_abt<const C: usize, const P: usize>(m: &mut SMatrix<f64, C, C>, a: &SMatrix<f64, C, P>, b: &SMatrix<f64, C, P>) {
    update_abt::<C, P, false>(m, a, b)
}

#[inline(always)]
fn update_abt<const C: usize, const P: usize, const SUB: bool>(
    m: &mut SMatrix<f64, C, C>,
    a: &SMatrix<f64, C, P>,
    b: &SMatrix<f64, C, P>,
) {
    let (a, b) = (a.as_slice(), b.as_slice());
    for (c, col) in m.as_mut_slice().chunks_exact_mut(C).enumerate() {
        for k in 0..P {
            let f = if SUB { -b[k * C + c] } else { b[k * C + c] };
            let ak = &a[k * C..k * C + C];
            for (x, y) in col.iter_mut().zip(ak) {
                *x += y * f;
            }
        }
    }
}

/// Offset of pair (a, b ≥ a) among a point's k(k+1)/2 pairs.
#[inline]
fn pair_index(a: usize, b: usize, k: usize) -> usize {
    a * (2 * k - a + 1) / 2 + (b - a)
}

/// `A⁻¹ = (V + λ D_p)⁻¹` per point; `Err(point)` if one is not positive
/// definite.
pub(crate) fn point_inverses<const R: usize, const C: usize, const P: usize>(
    lin: &Linear<R, C, P>,
    lambda: f64,
    dp: &[SVector<f64, P>],
    ainv: &mut [SMatrix<f64, P, P>],
) -> Result<(), usize> {
    ainv.par_iter_mut().enumerate().try_for_each(|(i, out)| {
        let mut a = lin.v[i];
        for k in 0..P {
            a[(k, k)] += lambda * dp[i][k];
        }
        match nalgebra::Cholesky::new(a) {
            Some(ch) => {
                *out = ch.inverse();
                Ok(())
            }
            None => Err(i),
        }
    })
}

/// The reduced camera system `S` (upper blocks, see [`BipartiteStructure`])
/// and its right-hand side.
#[allow(clippy::too_many_arguments)]
pub(crate) fn schur<const R: usize, const C: usize, const P: usize>(
    st: &BipartiteStructure,
    lin: &Linear<R, C, P>,
    lambda: f64,
    dc: &[SVector<f64, C>],
    ainv: &[SMatrix<f64, P, P>],
    row_parts: &[usize],
    s: &mut [SMatrix<f64, C, C>],
    rhs: &mut [SVector<f64, C>],
) {
    let slot_bounds: Vec<usize> = row_parts.iter().map(|&r| st.row_start[r]).collect();
    let s_parts = split_mut(s, &slot_bounds);
    let b_parts = split_mut(rhs, row_parts);
    s_parts
        .into_par_iter()
        .zip(b_parts)
        .enumerate()
        .for_each(|(t, (s, b))| {
            let (r0, r1) = (row_parts[t], row_parts[t + 1]);
            let base = st.row_start[r0];
            for j in r0..r1 {
                let d = st.row_start[j] - base;
                let mut diag = lin.u[j];
                for k in 0..C {
                    diag[(k, k)] += lambda * dc[j][k];
                }
                s[d] = diag;
                for x in &mut s[d + 1..st.row_start[j + 1] - base] {
                    *x = SMatrix::zeros();
                }
                b[j - r0] = -lin.gc[j];
            }
            let mut w: Vec<SMatrix<f64, C, P>> = Vec::new();
            for i in 0..st.num_points {
                let (o0, o1) = (st.point_start[i], st.point_start[i + 1]);
                let cams = &st.obs_camera[o0..o1];
                let k = cams.len();
                if k == 0 || cams[0] as usize >= r1 || (cams[k - 1] as usize) < r0 {
                    continue;
                }
                let a0 = cams.partition_point(|&c| (c as usize) < r0);
                let a1 = cams.partition_point(|&c| (c as usize) < r1);
                w.clear();
                w.extend((o0..o1).map(|pos| lin.jc[pos].tr_mul(&lin.jp[pos])));
                let slots = &st.pair_slot[st.pair_start[i]..st.pair_start[i + 1]];
                for a in a0..a1 {
                    let ta = w[a] * ainv[i];
                    let ca = cams[a] as usize;
                    b[ca - r0] += ta * lin.gp[i];
                    for bb in a..k {
                        let block = &mut s[slots[pair_index(a, bb, k)] as usize - base];
                        if bb != a && cams[bb] as usize == ca {
                            // Two observations of one point by one camera.
                            let m = ta * w[bb].transpose();
                            *block -= m + m.transpose();
                        } else {
                            sub_abt(block, &ta, &w[bb]);
                        }
                    }
                }
            }
        });
}

/// Back-substitution and the pieces of the model decrease: returns
/// (gᵀδ, |Jδ|²), summed point by point in order (no dependence on threads).
pub(crate) fn back_substitute<const R: usize, const C: usize, const P: usize>(
    st: &BipartiteStructure,
    lin: &Linear<R, C, P>,
    ainv: &[SMatrix<f64, P, P>],
    delta_c: &[SVector<f64, C>],
    point_parts: &[usize],
    delta_p: &mut [SVector<f64, P>],
    per_point: &mut [(f64, f64)],
) -> (f64, f64) {
    let parts = split_mut(delta_p, point_parts);
    let sums = split_mut(per_point, point_parts);
    parts.into_par_iter().zip(sums).enumerate().for_each(|(t, (dp, sums))| {
        let p0 = point_parts[t];
        let mut jdc: Vec<SVector<f64, R>> = Vec::new();
        for i in p0..point_parts[t + 1] {
            let (o0, o1) = (st.point_start[i], st.point_start[i + 1]);
            jdc.clear();
            let mut rhs = -lin.gp[i];
            for pos in o0..o1 {
                let x = lin.jc[pos] * delta_c[st.obs_camera[pos] as usize];
                rhs -= lin.jp[pos].tr_mul(&x);
                jdc.push(x);
            }
            let d = ainv[i] * rhs;
            let mut jd2 = 0.0;
            for (l, pos) in (o0..o1).enumerate() {
                jd2 += (jdc[l] + lin.jp[pos] * d).norm_squared();
            }
            sums[i - p0] = (lin.gp[i].dot(&d), jd2);
            dp[i - p0] = d;
        }
    });
    let gd_c: f64 = lin.gc.iter().zip(delta_c).map(|(g, d)| g.dot(d)).sum();
    per_point.iter().fold((gd_c, 0.0), |(a, b), (x, y)| (a + x, b + y))
}
