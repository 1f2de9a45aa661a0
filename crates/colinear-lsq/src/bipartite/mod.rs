//! The engine's fixed-size path for bipartite problems: every residual
//! couples one reduced block of `C` unknowns ("camera") and one eliminated
//! block of `P` unknowns ("point"), with `R` components and unit weight —
//! the structure of bundle adjustment in the large. The sizes are compile-
//! time constants, the Jacobians are reduced point by point as they are
//! evaluated ([`kernel`]), every phase runs on all threads, and the reduced
//! system is solved densely, sparsely (symbolic analysis once) or by PCG
//! ([`reduced`]). It returns the engine's [`Summary`], and it is checked
//! against the general path ([`solve`](crate::solve)) on the same problems.
//!
//! Step control is Ceres' Levenberg–Marquardt trust region (Moré 1978 as
//! implemented in Ceres Solver): with μ the radius and
//! `D = max(diag(JᵀJ), 10⁻⁶ (1 + √diag(JᵀJ))²)` (Ceres' Jacobi-scaled
//! diagonal, clamped, mapped back to unscaled unknowns), each step solves
//! `(JᵀJ + D/μ) δ = −Jᵀr`; the ratio ρ of actual to model decrease accepts
//! it (ρ > 10⁻³) and sets `μ ← μ / max(1/3, 1 − (2ρ − 1)³)`, or rejects it
//! and sets `μ ← μ/ν, ν ← 2ν`. Stopping rules are Ceres': function
//! tolerance `|Δcost| ≤ ftol · cost`, gradient `max|Jᵀr| ≤ gtol`,
//! parameter `|δ| ≤ ptol (|x| + ptol)` (the last two without moving).

// CSR structures are walked by index: clearer than zipped iterators here.
#![allow(clippy::needless_range_loop)]

mod covariance;
mod kernel;
mod reduced;
mod structure;

pub use covariance::{bipartite_covariance, BipartiteCovariance, COVARIANCE_LIMIT};
pub use structure::BipartiteStructure;

use crate::solve::{Iteration, LinearSolver, Options, Summary, Termination};
use crate::LsqError;
use kernel::Linear;
use nalgebra::{SMatrix, SVector};
use reduced::{Reduced, ReducedSolver};

/// Residuals of a bipartite problem, observation by observation.
pub trait PairCost<const R: usize, const C: usize, const P: usize>: Sync {
    /// What a camera precomputes once per evaluation (rotation matrices).
    type Camera: Send + Sync;
    /// Prepares a camera block.
    fn prepare(&self, camera: &[f64; C]) -> Self::Camera;
    /// The residual of observation `obs` and, if asked, its Jacobians with
    /// respect to the camera and the point; `None` when it cannot be
    /// evaluated there (the step is then rejected).
    fn evaluate(
        &self,
        obs: usize,
        camera: &Self::Camera,
        point: &[f64; P],
        jacobians: Option<(&mut SMatrix<f64, R, C>, &mut SMatrix<f64, R, P>)>,
    ) -> Option<SVector<f64, R>>;
}

/// Largest reduced system (unknowns) that [`LinearSolver::Auto`] solves
/// densely on this path (faer's blocked dense Cholesky).
pub const BIPARTITE_DENSE_LIMIT: usize = 2000;

/// What the bipartite solver did beyond the [`Summary`].
#[derive(Debug, Clone, Default)]
pub struct BipartiteReport {
    /// The reduced solver used.
    pub solver: String,
    /// Blocks in the upper triangle of S.
    pub reduced_blocks: usize,
    /// Conjugate-gradient iterations in all (PCG only).
    pub cg_iterations: usize,
    /// Seconds in: linearisation, Schur complement, reduced solve,
    /// back-substitution, trial evaluations.
    pub seconds: [f64; 5],
}

/// Solves the bipartite problem in place. `datum_defect` is the number of
/// gauge freedoms (7 for BAL) counted into the redundancy.
pub fn solve_bipartite<F, const R: usize, const C: usize, const P: usize>(
    structure: &BipartiteStructure,
    cost: &F,
    cameras: &mut [[f64; C]],
    points: &mut [[f64; P]],
    datum_defect: usize,
    options: &Options,
) -> Result<(Summary, BipartiteReport), LsqError>
where
    F: PairCost<R, C, P>,
{
    let st = structure;
    let nc_unknowns = st.num_cameras * C;
    let kind = match options.linear_solver {
        LinearSolver::DenseSchur | LinearSolver::DenseNormal => Reduced::Dense,
        LinearSolver::SparseSchur => Reduced::Sparse,
        LinearSolver::Iterative => Reduced::Iterative,
        LinearSolver::Auto if nc_unknowns <= BIPARTITE_DENSE_LIMIT => Reduced::Dense,
        LinearSolver::Auto => Reduced::Sparse,
    };
    let mut report = BipartiteReport {
        solver: format!("{kind:?}"),
        reduced_blocks: st.num_blocks(),
        ..Default::default()
    };
    let mut red = ReducedSolver::new::<C>(kind, st)?;
    let threads = rayon::current_num_threads().max(1);
    let point_parts = st.point_partition(threads);
    let row_parts = st.row_partition(threads);
    let observations = st.obs_index.len() * R;
    let unknowns = nc_unknowns + st.num_points * P;
    let redundancy = observations as i64 - unknowns as i64 + datum_defect as i64;

    let started = std::time::Instant::now();
    let tick = std::time::Instant::now;
    let mut lin = Linear::<R, C, P>::new(st);
    let mut t = tick();
    kernel::linearize(st, cost, cameras, points, &point_parts, &mut lin).map_err(|e| {
        LsqError::ObservationNotEvaluable {
            observation: e.0,
            when: "at the initial values",
        }
    })?;
    report.seconds[0] += t.elapsed().as_secs_f64();
    let mut cost_now = lin.cost();
    // vᵀPv = 2·cost must be finite too (a cost near f64::MAX is not).
    if !(2.0 * cost_now).is_finite() {
        return Err(LsqError::NonFiniteCost { iteration: 0 });
    }
    let initial_cost = cost_now;

    let mut radius = if options.initial_lambda > 0.0 {
        1.0 / options.initial_lambda
    } else {
        1e4
    };
    let mut decrease_factor = 2.0;
    let mut iterations = Vec::new();
    let mut termination = Termination::MaxIterations;
    let mut ainv = vec![SMatrix::<f64, P, P>::zeros(); st.num_points];
    let mut s = vec![SMatrix::<f64, C, C>::zeros(); st.num_blocks()];
    let mut b = vec![SVector::<f64, C>::zeros(); st.num_cameras];
    let mut dpt = vec![SVector::<f64, P>::zeros(); st.num_points];
    let mut per_point = vec![(0.0, 0.0); st.num_points];
    let mut new_cams = cameras.to_vec();
    let mut new_pts = points.to_vec();
    let (mut d_c, mut d_p) = diagonals(&lin);
    let mut it = 0;
    loop {
        if gradient_max_norm(&lin) <= options.gradient_tolerance {
            termination = Termination::GradientTolerance;
            break;
        }
        if it >= options.max_iterations {
            break;
        }
        if options.time_limit.is_some_and(|l| started.elapsed() >= l) {
            termination = Termination::TimeLimit;
            break;
        }
        it += 1;
        let lambda = 1.0 / radius;
        t = tick();
        let step = kernel::point_inverses(&lin, lambda, &d_p, &mut ainv)
            .ok()
            .and_then(|()| {
                kernel::schur(st, &lin, lambda, &d_c, &ainv, &row_parts, &mut s, &mut b);
                report.seconds[1] += t.elapsed().as_secs_f64();
                t = tick();
                let x = red.solve::<C>(st, &s, &b).ok();
                report.seconds[2] += t.elapsed().as_secs_f64();
                report.cg_iterations += red.last_cg;
                x
            });
        let Some(dcam) = step else {
            // An invalid step shrinks the region like a rejected one.
            iterations.push(record(it, f64::INFINITY, 0.0, lambda, false));
            if let (Some(p), Some(last)) = (&options.progress, iterations.last()) {
                (p.0)(last);
            }
            radius /= decrease_factor;
            decrease_factor *= 2.0;
            if radius < 1e-32 {
                termination = Termination::NoDescent;
                break;
            }
            continue;
        };
        t = tick();
        let (g_delta, j_delta2) =
            kernel::back_substitute(st, &lin, &ainv, &dcam, &point_parts, &mut dpt, &mut per_point);
        report.seconds[3] += t.elapsed().as_secs_f64();
        let model_decrease = -(g_delta + 0.5 * j_delta2);
        let mut step2 = 0.0;
        let mut x2 = 0.0;
        for (j, c) in cameras.iter().enumerate() {
            for k in 0..C {
                new_cams[j][k] = c[k] + dcam[j][k];
                step2 += dcam[j][k] * dcam[j][k];
                x2 += c[k] * c[k];
            }
        }
        for (i, p) in points.iter().enumerate() {
            for k in 0..P {
                new_pts[i][k] = p[k] + dpt[i][k];
                step2 += dpt[i][k] * dpt[i][k];
                x2 += p[k] * p[k];
            }
        }
        let step_norm = step2.sqrt();
        t = tick();
        let trial = kernel::trial_cost(st, cost, &new_cams, &new_pts, &point_parts);
        report.seconds[4] += t.elapsed().as_secs_f64();
        let new_cost = trial.unwrap_or(f64::INFINITY);
        let tol = options.parameter_tolerance;
        if step_norm <= tol * (x2.sqrt() + tol) {
            iterations.push(record(it, new_cost, step_norm, lambda, false));
            termination = Termination::ParameterTolerance;
            break;
        }
        let change = cost_now - new_cost;
        if new_cost.is_finite() && change.abs() <= options.function_tolerance * cost_now {
            iterations.push(record(it, new_cost, step_norm, lambda, false));
            termination = Termination::FunctionTolerance;
            break;
        }
        let rho = if model_decrease > 0.0 && new_cost.is_finite() {
            change / model_decrease
        } else {
            f64::NEG_INFINITY
        };
        let accepted = rho > 1e-3;
        iterations.push(record(it, new_cost, step_norm, lambda, accepted));
        if let Some(p) = &options.progress {
            if let Some(last) = iterations.last() {
                (p.0)(last);
            }
        }
        if accepted {
            cameras.copy_from_slice(&new_cams);
            points.copy_from_slice(&new_pts);
            t = tick();
            kernel::linearize(st, cost, cameras, points, &point_parts, &mut lin).map_err(|e| {
                LsqError::ObservationNotEvaluable {
                    observation: e.0,
                    when: "after an accepted step",
                }
            })?;
            report.seconds[0] += t.elapsed().as_secs_f64();
            cost_now = lin.cost();
            (d_c, d_p) = diagonals(&lin);
            radius = (radius / (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3))).min(1e16);
            decrease_factor = 2.0;
        } else {
            radius /= decrease_factor;
            decrease_factor *= 2.0;
            if radius < 1e-32 {
                termination = Termination::NoDescent;
                break;
            }
        }
    }
    let vtpv = 2.0 * cost_now;
    Ok((
        Summary {
            iterations,
            termination,
            observations,
            unknowns,
            conditions: 0,
            redundancy,
            initial_vtpv: 2.0 * initial_cost,
            vtpv,
            sigma0: (redundancy > 0).then(|| (vtpv / redundancy as f64).sqrt()),
        },
        report,
    ))
}

fn record(iteration: usize, cost: f64, step_norm: f64, lambda: f64, accepted: bool) -> Iteration {
    Iteration {
        iteration,
        vtpv: 2.0 * cost,
        max_correction: step_norm,
        max_correction_at: None,
        lambda,
        accepted,
    }
}

/// max |Jᵀ r|.
fn gradient_max_norm<const R: usize, const C: usize, const P: usize>(lin: &Linear<R, C, P>) -> f64 {
    let a = lin.gc.iter().map(|g| g.amax()).fold(0.0, f64::max);
    let b = lin.gp.iter().map(|g| g.amax()).fold(0.0, f64::max);
    a.max(b)
}

/// Ceres' LM diagonal in unscaled unknowns, see the module documentation.
#[allow(clippy::type_complexity)]
fn diagonals<const R: usize, const C: usize, const P: usize>(
    lin: &Linear<R, C, P>,
) -> (Vec<SVector<f64, C>>, Vec<SVector<f64, P>>) {
    fn d(c2: f64) -> f64 {
        let c = c2.sqrt();
        c2.max(1e-6 * (1.0 + c) * (1.0 + c))
    }
    (
        lin.u.iter().map(|u| SVector::from_fn(|k, _| d(u[(k, k)]))).collect(),
        lin.v.iter().map(|v| SVector::from_fn(|k, _| d(v[(k, k)]))).collect(),
    )
}

#[cfg(test)]
mod tests;
