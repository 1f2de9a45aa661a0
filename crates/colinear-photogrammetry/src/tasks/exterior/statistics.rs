//! The statistics of the fast resection at its solution: the residuals to
//! first order in the last step, the redundancy numbers from the leverages
//! of the camera-frame rows, Baarda's w, σ0 and the covariance.

use super::layout::*;
use super::{Matrix6, Vector6};
use crate::tasks::TaskError;
use colinear_geometry::estimate::EstimateError;
use colinear_geometry::Vector2;

/// The last step's first-order update of the residuals, v += A δ = B (T δ)
/// (`delta` = T δ, the camera-frame step),
/// and the diagonal of A N⁻¹ Aᵀ = B (Σ bᵢᵀbᵢ)⁻¹ Bᵀ per block and row,
/// ‖L⁻¹ bᵢᵀ‖² with Σ bᵢᵀbᵢ = L Lᵀ (`l_inv` = L⁻¹); dispatched like
/// [`Step`](super::kernels::Step).
pub(super) struct Finish<'a> {
    pub(super) rows: &'a mut [RowBlock],
    pub(super) delta: &'a Vector6,
    pub(super) l_inv: &'a [[f64; 6]; 6],
    pub(super) leverage: &'a mut Vec<[Lanes; 2]>,
}

impl pulp::WithSimd for Finish<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        four_lanes!(simd, finish(self.rows, self.delta, self.l_inv, self.leverage));
    }
}

/// [`Finish`] for an `S` with four f64 lanes.
#[inline(always)]
pub(super) fn finish<S: pulp::Simd>(
    simd: S,
    rows: &mut [RowBlock],
    delta: &Vector6,
    l_inv: &[[f64; 6]; 6],
    leverage: &mut Vec<[Lanes; 2]>,
) {
    let (ld, st) = (to_simd::<S>, from_simd::<S>);
    let k = |v: f64| simd.splat_f64s(v);
    let dk: [S::f64s; 6] = std::array::from_fn(|j| k(delta[j]));
    let li: [[S::f64s; 6]; 6] = std::array::from_fn(|r| std::array::from_fn(|j| k(l_inv[r][j])));
    leverage.clear();
    for o in rows.iter_mut() {
        let mut h = [[0.0; L]; 2];
        for row in 0..2 {
            let b: [S::f64s; 6] = std::array::from_fn(|j| ld(&o.b[row][j]));
            let mut v = ld(&o.v[row]);
            for j in 0..6 {
                v = simd.mul_add_f64s(b[j], dk[j], v);
            }
            o.v[row] = st(v);
            let mut hr = k(0.0);
            for r in 0..6 {
                let mut u = simd.mul_f64s(li[r][0], b[0]);
                for j in 1..=r {
                    u = simd.mul_add_f64s(li[r][j], b[j], u);
                }
                hr = simd.mul_add_f64s(u, u, hr);
            }
            h[row] = st(hr);
        }
        leverage.push(h);
    }
}

/// σ0, the covariance and, per point, the residuals, redundancy numbers and
/// Baarda's w of the converged resection, from its last linearisation
/// (`chol` of `Σ bᵢᵀbᵢ`, `t_inv` = T⁻¹, `step` its last camera-frame step).
#[allow(clippy::too_many_arguments)]
pub(super) fn statistics(
    arch: &pulp::Arch,
    rows: &mut [RowBlock],
    leverage: &mut Vec<[Lanes; 2]>,
    chol: &nalgebra::Cholesky<f64, nalgebra::Const<6>>,
    t_inv: &Matrix6,
    step: &Vector6,
    sigma: f64,
    n: usize,
) -> Result<Statistics, TaskError> {
    let singular = || {
        TaskError::NoApproximation(EstimateError::Degenerate(
            "normal equations of the resection are singular (collinear control?)",
        ))
    };
    // Unweighted N = AᵀA; with P = I/σ²: Qxx = σ² N⁻¹ and
    // Qvv = σ² I − A Qxx Aᵀ. In the camera frame (Σ bᵢᵀbᵢ = L Lᵀ):
    // N⁻¹ = T⁻¹ L⁻ᵀ L⁻¹ T⁻ᵀ and aᵢ N⁻¹ aᵢᵀ = ‖L⁻¹ bᵢᵀ‖².
    let l_inv = chol
        .l()
        .solve_lower_triangular(&Matrix6::identity())
        .ok_or_else(singular)?;
    let l_inv_t = l_inv * t_inv.transpose();
    let n_inv = l_inv_t.transpose() * l_inv_t;
    let li: [[f64; 6]; 6] = std::array::from_fn(|k| std::array::from_fn(|j| l_inv[(k, j)]));
    // v at the solution, to first order in the last (negligible) step.
    arch.dispatch(Finish {
        rows,
        delta: step,
        l_inv: &li,
        leverage,
    });
    let redundancy = 2 * n as i64 - 6;
    let vtpv: f64 = rows
        .iter()
        .map(|o| {
            (0..L)
                .map(|l| o.v[0][l] * o.v[0][l] + o.v[1][l] * o.v[1][l])
                .sum::<f64>()
        })
        .sum::<f64>()
        / (sigma * sigma);
    let sigma0 = (redundancy > 0).then(|| (vtpv / redundancy as f64).sqrt());
    let s0sq = sigma0.map_or(1.0, |s| s * s);
    let covariance = n_inv * (s0sq * sigma * sigma);
    let mut residuals = Vec::with_capacity(n);
    let mut redundancy_numbers = Vec::with_capacity(n);
    let mut w = Vec::with_capacity(n);
    for (b, (o, h)) in rows.iter().zip(leverage.iter()).enumerate() {
        for l in 0..L.min(n - b * L) {
            let v = Vector2::new(o.v[0][l], o.v[1][l]);
            let r = [(1.0 - h[0][l]).max(0.0), (1.0 - h[1][l]).max(0.0)];
            // An uncontrolled coordinate (r ≈ 0) has no w (the block's
            // results write null), never a made-up 0.
            let wi = |k: usize| (r[k] > 1e-10).then(|| v[k] / (sigma * r[k].sqrt()));
            residuals.push(v);
            redundancy_numbers.push(r);
            w.push([wi(0), wi(1)]);
        }
    }
    Ok(Statistics {
        covariance,
        sigma0,
        redundancy,
        residuals,
        redundancy_numbers,
        w,
    })
}

/// What [`statistics`] returns.
pub(super) struct Statistics {
    pub(super) covariance: Matrix6,
    pub(super) sigma0: Option<f64>,
    pub(super) redundancy: i64,
    pub(super) residuals: Vec<Vector2<f64>>,
    pub(super) redundancy_numbers: Vec<[f64; 2]>,
    pub(super) w: Vec<[Option<f64>; 2]>,
}
