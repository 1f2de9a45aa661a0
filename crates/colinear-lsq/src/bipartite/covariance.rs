//! Cofactor blocks of a bipartite problem at its solution (multiply by σ0²
//! for covariances): `Q_cc = S⁻¹` for the cameras and, per point,
//! `Q_pp = A⁻¹ + A⁻¹ Σ_ab W_aᵀ Q_{c_a c_b} W_b A⁻¹` with `A = V`, from the
//! undamped system. Problems with a gauge freedom (BAL) need a datum:
//! `fixed` camera parameters are held (their rows and columns removed), the
//! minimal-constraint datum of classical free-network adjustment. The
//! reduced system is inverted densely, so this is for systems of up to
//! [`COVARIANCE_LIMIT`] camera unknowns.

use super::kernel::{self, Linear};
use super::reduced::lower_entries;
use super::structure::BipartiteStructure;
use super::PairCost;
use crate::LsqError;
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use nalgebra::{SMatrix, SVector};

/// Largest reduced system whose inverse [`bipartite_covariance`] forms.
pub const COVARIANCE_LIMIT: usize = 6000;

/// Cofactor blocks (unit-weight observations).
#[derive(Debug, Clone)]
pub struct BipartiteCovariance<const C: usize, const P: usize> {
    /// Per camera (zero rows and columns for fixed parameters).
    pub cameras: Vec<SMatrix<f64, C, C>>,
    /// Per point; `None` for a point without observations (not part of the
    /// problem's structure).
    pub points: Vec<Option<SMatrix<f64, P, P>>>,
}

/// See the module documentation; `fixed` lists (camera, parameter).
pub fn bipartite_covariance<F, const R: usize, const C: usize, const P: usize>(
    st: &BipartiteStructure,
    cost: &F,
    cameras: &[[f64; C]],
    points: &[[f64; P]],
    fixed: &[(usize, usize)],
) -> Result<BipartiteCovariance<C, P>, LsqError>
where
    F: PairCost<R, C, P>,
{
    let n = st.num_cameras * C;
    if n > COVARIANCE_LIMIT {
        return Err(LsqError::LinearAlgebra {
            what: format!("covariance of {n} camera unknowns: beyond the dense limit of {COVARIANCE_LIMIT}"),
        });
    }
    let threads = rayon::current_num_threads().max(1);
    let point_parts = st.point_partition(threads);
    let mut lin = Linear::<R, C, P>::new(st);
    kernel::linearize(st, cost, cameras, points, &point_parts, &mut lin).map_err(|e| {
        LsqError::ObservationNotEvaluable {
            observation: e.0,
            when: "at the solution",
        }
    })?;
    let observed = |i: usize| st.point_start[i + 1] > st.point_start[i];
    let mut ainv = vec![SMatrix::<f64, P, P>::zeros(); st.num_points];
    for (i, a) in ainv.iter_mut().enumerate() {
        if !observed(i) {
            continue;
        }
        let v = lin.v[i];
        let undetermined = || LsqError::LinearAlgebra {
            what: format!("point {i} is not determined by its observations (one ray, or rays all parallel)"),
        };
        let ch = nalgebra::Cholesky::new(v).ok_or_else(undetermined)?;
        let l = ch.l_dirty();
        if (0..P).any(|k| l[(k, k)] * l[(k, k)] < 1e-10 * v[(k, k)]) {
            return Err(undetermined());
        }
        *a = ch.inverse();
    }
    let zeros_c = vec![SVector::<f64, C>::zeros(); st.num_cameras];
    let mut s = vec![SMatrix::<f64, C, C>::zeros(); st.num_blocks()];
    let mut b = vec![SVector::<f64, C>::zeros(); st.num_cameras];
    kernel::schur(
        st,
        &lin,
        0.0,
        &zeros_c,
        &ainv,
        &st.row_partition(threads),
        &mut s,
        &mut b,
    );
    let mut m = Mat::<f64>::zeros(n, n);
    lower_entries(st, &s, |r, c, v| m[(r, c)] = v);
    let mut is_fixed = vec![false; n];
    for &(j, k) in fixed {
        if j >= st.num_cameras || k >= C {
            return Err(LsqError::LinearAlgebra {
                what: format!("fixed parameter {k} of camera {j} does not exist"),
            });
        }
        is_fixed[j * C + k] = true;
    }
    for i in 0..n {
        if is_fixed[i] {
            for c in 0..n {
                m[(i, c)] = 0.0;
                m[(c, i)] = 0.0;
            }
            m[(i, i)] = 1.0;
        }
    }
    let llt = m
        .as_ref()
        .llt(Side::Lower)
        .map_err(|_| LsqError::RankDeficient { directions: Vec::new() })?;
    // The engine's pivot test (rank.rs): a pivot below 1e-10 of its
    // diagonal is a direction the observations (and the datum) leave free.
    let l = llt.L();
    if (0..n).any(|i| l[(i, i)] * l[(i, i)] < 1e-10 * m[(i, i)]) {
        return Err(LsqError::RankDeficient { directions: Vec::new() });
    }
    let mut q = Mat::<f64>::identity(n, n);
    llt.solve_in_place(q.as_mut());
    for i in 0..n {
        if is_fixed[i] {
            for c in 0..n {
                q[(i, c)] = 0.0;
                q[(c, i)] = 0.0;
            }
        }
    }
    let block = |a: usize, b: usize| SMatrix::<f64, C, C>::from_fn(|r, c| q[(a * C + r, b * C + c)]);
    let cams = (0..st.num_cameras).map(|j| block(j, j)).collect();
    let mut pts = Vec::with_capacity(st.num_points);
    for i in 0..st.num_points {
        let (o0, o1) = (st.point_start[i], st.point_start[i + 1]);
        // T_a = A⁻¹ W_aᵀ (P × C).
        let t: Vec<SMatrix<f64, P, C>> = (o0..o1).map(|pos| ainv[i] * lin.jp[pos].tr_mul(&lin.jc[pos])).collect();
        if !observed(i) {
            pts.push(None);
            continue;
        }
        let mut qp = ainv[i];
        for (a, ta) in t.iter().enumerate() {
            for (bb, tb) in t.iter().enumerate() {
                let qab = block(st.obs_camera[o0 + a] as usize, st.obs_camera[o0 + bb] as usize);
                qp += ta * qab * tb.transpose();
            }
        }
        pts.push(Some(qp));
    }
    if pts.iter().flatten().any(|m| m.iter().any(|v| !v.is_finite())) {
        return Err(LsqError::RankDeficient { directions: Vec::new() });
    }
    Ok(BipartiteCovariance {
        cameras: cams,
        points: pts,
    })
}
