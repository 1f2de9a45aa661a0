//! Gauss–Newton with Levenberg–Marquardt safeguarding: Options (how),
//! Summary (what happened).

use crate::covariance::Covariance;
use crate::linearize::{linearize, Layout, Linearization};
use crate::normal::NormalEquations;
use crate::rank::factor;
use crate::sparse::{self, SparseStructure};
use crate::{LsqError, Problem};
use nalgebra::DVector;

/// How the linear system of each iteration is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinearSolver {
    /// Dense Schur when the reduced system has at most
    /// [`DENSE_LIMIT`] unknowns, sparse Schur above.
    #[default]
    Auto,
    /// Schur complement on the eliminated blocks, dense Cholesky of the
    /// reduced system (with the pivot test of [`rank::factor`](crate::rank)).
    DenseSchur,
    /// Schur complement, faer's supernodal sparse Cholesky of the reduced
    /// system; the symbolic analysis is done once.
    SparseSchur,
    /// The full normal equations by dense Cholesky, no elimination: the
    /// reference every other path is tested against (small problems only).
    DenseNormal,
    /// Preconditioned conjugate gradients on the reduced system with the
    /// Schur–Jacobi preconditioner, stopped at a relative residual of 0.1
    /// as Ceres' inexact steps are: bipartite problems
    /// ([`solve_bipartite`](crate::solve_bipartite)) only; the general
    /// path solves such problems by the direct Schur complement.
    Iterative,
}

/// Largest reduced system [`LinearSolver::Auto`] solves densely.
pub const DENSE_LIMIT: usize = 1000;

impl LinearSolver {
    /// The concrete solver for a reduced system of `nr` unknowns.
    pub fn resolve(self, nr: usize) -> LinearSolver {
        match self {
            LinearSolver::Auto if nr <= DENSE_LIMIT => LinearSolver::DenseSchur,
            LinearSolver::Auto | LinearSolver::Iterative => LinearSolver::SparseSchur,
            s => s,
        }
    }
}

/// A callback told about every iteration as it happens (progress display).
#[derive(Clone)]
pub struct Progress(pub std::sync::Arc<dyn Fn(&Iteration) + Send + Sync>);

impl std::fmt::Debug for Progress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Progress(..)")
    }
}

/// How the adjustment iterates. Defaults in brackets.
#[derive(Debug, Clone)]
pub struct Options {
    /// Called after every iteration [none].
    pub progress: Option<Progress>,
    /// Wall-clock limit: no new iteration starts after it [none].
    pub time_limit: Option<std::time::Duration>,
    /// Iteration limit [50].
    pub max_iterations: usize,
    /// Converged when the relative decrease of vᵀPv in an accepted step is
    /// below this [1e-12].
    pub function_tolerance: f64,
    /// Converged when every correction satisfies
    /// `|δᵢ| ≤ parameter_tolerance · (|xᵢ| + 1)` [1e-10] (xᵢ in internal
    /// units: radians, and object units reduced to the local origin).
    pub parameter_tolerance: f64,
    /// Converged when the largest gradient component `|Jᵀ P r|` is at or
    /// below this (Ceres' gradient tolerance) [0: not used by the general
    /// path, whose stopping rules are the corrections and vᵀPv].
    pub gradient_tolerance: f64,
    /// Initial Levenberg–Marquardt λ [0: a pure Gauss–Newton step, as the
    /// chapter iterates; λ grows only when a step increases the cost].
    pub initial_lambda: f64,
    /// Smallest λ after successful steps [0]. Problems with a gauge
    /// freedom (BAL: no datum) keep it positive, as Ceres' trust region does.
    pub min_lambda: f64,
    /// The linear solver [Auto].
    pub linear_solver: LinearSolver,
    /// Compute the covariance of the unknowns at the solution [true].
    pub compute_covariance: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            progress: None,
            time_limit: None,
            max_iterations: 50,
            function_tolerance: 1e-12,
            parameter_tolerance: 1e-10,
            gradient_tolerance: 0.0,
            initial_lambda: 0.0,
            min_lambda: 0.0,
            linear_solver: LinearSolver::Auto,
            compute_covariance: true,
        }
    }
}

/// One iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct Iteration {
    /// 1-based.
    pub iteration: usize,
    /// vᵀPv after the step (if accepted) or of the rejected trial.
    pub vtpv: f64,
    /// Largest scaled correction `|δᵢ| / (|xᵢ| + 1)`; on the bipartite
    /// path the Euclidean norm of the whole step `|δ|` (Ceres' step norm).
    pub max_correction: f64,
    /// (block, tangent component) of that correction.
    pub max_correction_at: Option<(usize, usize)>,
    /// The damping used.
    pub lambda: f64,
    /// Was the step accepted?
    pub accepted: bool,
}

/// Why the iteration ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// Corrections insignificant (`parameter_tolerance`).
    ParameterTolerance,
    /// vᵀPv no longer decreasing (`function_tolerance`).
    FunctionTolerance,
    /// The gradient vanished (`gradient_tolerance`).
    GradientTolerance,
    /// No unknowns: nothing to iterate.
    NoUnknowns,
    /// `max_iterations` reached.
    MaxIterations,
    /// Damping grew without bound: no step decreases the cost.
    NoDescent,
    /// The wall-clock limit was reached.
    TimeLimit,
}

impl Termination {
    /// Did the iteration converge?
    pub fn converged(self) -> bool {
        matches!(
            self,
            Termination::ParameterTolerance
                | Termination::FunctionTolerance
                | Termination::GradientTolerance
                | Termination::NoUnknowns
        )
    }
}

/// What happened.
#[derive(Debug, Clone)]
pub struct Summary {
    /// Every iteration, accepted or not.
    pub iterations: Vec<Iteration>,
    /// Why it stopped.
    pub termination: Termination,
    /// Observations n (residual components).
    pub observations: usize,
    /// Unknowns u.
    pub unknowns: usize,
    /// Conditions between unknowns.
    pub conditions: usize,
    /// r = n − u + conditions.
    pub redundancy: i64,
    /// vᵀPv at the start.
    pub initial_vtpv: f64,
    /// vᵀPv at the solution.
    pub vtpv: f64,
    /// `sqrt(vᵀPv / r)` when r > 0.
    pub sigma0: Option<f64>,
}

/// The solution: summary and, if asked for, the covariance.
pub struct Solution {
    /// What happened.
    pub summary: Summary,
    /// Cofactors of the unknowns (multiply by σ0² for covariances).
    pub covariance: Option<Covariance>,
}

/// The reduced system's factorisation, whichever solver made it.
pub(crate) enum Factor {
    Dense(nalgebra::Cholesky<f64, nalgebra::Dyn>),
    Sparse(faer::sparse::linalg::solvers::Llt<usize, f64>),
}

impl Factor {
    pub fn solve(&self, rhs: &DVector<f64>) -> DVector<f64> {
        match self {
            Factor::Dense(c) => c.solve(rhs),
            Factor::Sparse(l) => sparse::solve(l, rhs),
        }
    }
    pub fn inverse(&self, n: usize) -> nalgebra::DMatrix<f64> {
        match self {
            Factor::Dense(c) => c.inverse(),
            Factor::Sparse(l) => sparse::inverse(l, n),
        }
    }
}

/// Factors the reduced system with the dense or the sparse solver; the
/// sparse structure is analysed on first use and kept in `structure`.
pub(crate) fn factor_reduced(
    s: &crate::normal::BlockMatrix,
    layout: &Layout,
    solver: LinearSolver,
    structure: &mut Option<SparseStructure>,
) -> Result<Factor, LsqError> {
    match solver {
        LinearSolver::SparseSchur => {
            if !structure.as_ref().is_some_and(|st| st.matches(s)) {
                *structure = Some(SparseStructure::new(s, layout)?);
            }
            let st = structure.as_ref().ok_or(LsqError::LinearAlgebra {
                what: "no sparse structure".into(),
            })?;
            Ok(Factor::Sparse(st.factor(s, layout)?))
        }
        _ => Ok(Factor::Dense(factor(&s.to_dense(layout), &layout.reduced_params)?)),
    }
}

fn solve_step(
    ne: &NormalEquations,
    lambda: f64,
    layout: &Layout,
    solver: LinearSolver,
    structure: &mut Option<SparseStructure>,
) -> Result<(DVector<f64>, Vec<DVector<f64>>), LsqError> {
    match solver {
        LinearSolver::DenseSchur | LinearSolver::SparseSchur | LinearSolver::Auto | LinearSolver::Iterative => {
            let (s, rhs, ys) = ne.schur(lambda, layout)?;
            let chol = factor_reduced(&s, layout, solver, structure)?;
            let dr = chol.solve(&rhs);
            let de = ne.back_substitute(&dr, &ys, layout);
            Ok((dr, de))
        }
        LinearSolver::DenseNormal => {
            let (m, rhs) = ne.full(lambda, layout);
            let params = full_params(layout);
            let chol = factor(&m, &params)?;
            let d = chol.solve(&rhs);
            let dr = d.rows(0, layout.nr).into_owned();
            let mut off = layout.nr;
            let de = layout
                .elim_blocks
                .iter()
                .map(|&b| {
                    let k = layout.tangent[b];
                    let v = d.rows(off, k).into_owned();
                    off += k;
                    v
                })
                .collect();
            Ok((dr, de))
        }
    }
}

pub(crate) fn full_params(layout: &Layout) -> Vec<(usize, usize)> {
    let mut p = layout.reduced_params.clone();
    for &b in &layout.elim_blocks {
        p.extend((0..layout.tangent[b]).map(|c| (b, c)));
    }
    p
}

/// Applies the step to a copy of the values; returns the new values and
/// the largest scaled correction with its location.
fn apply(
    problem: &Problem,
    layout: &Layout,
    dr: &DVector<f64>,
    de: &[DVector<f64>],
) -> (Vec<Vec<f64>>, f64, Option<(usize, usize)>) {
    let mut out = Vec::with_capacity(problem.blocks.len());
    let mut max = 0.0;
    let mut at = None;
    for (i, b) in problem.blocks.iter().enumerate() {
        let delta: Option<Vec<f64>> = if let Some(o) = layout.reduced_offset[i] {
            Some(dr.rows(o, layout.tangent[i]).iter().copied().collect())
        } else {
            layout.elim_index[i].map(|e| de[e].iter().copied().collect())
        };
        match delta {
            Some(d) => {
                let map = b.manifold.tangent_to_ambient();
                for (c, (&di, &a)) in d.iter().zip(&map).enumerate() {
                    let scaled = di.abs() / (b.values[a].abs() + 1.0);
                    if scaled > max || at.is_none() {
                        max = scaled;
                        at = Some((i, c));
                    }
                }
                let mut v = vec![0.0; b.values.len()];
                b.manifold.plus(&b.values, &d, &mut v);
                out.push(v);
            }
            None => out.push(b.values.clone()),
        }
    }
    (out, max, at)
}

/// Iterates the problem to convergence (values are updated in place).
pub fn solve(problem: &mut Problem, options: &Options) -> Result<Solution, LsqError> {
    let layout = Layout::new(problem);
    let solver = options.linear_solver.resolve(layout.nr);
    let mut structure: Option<SparseStructure> = None;
    let observations = problem.num_observations();
    let unknowns = problem.num_unknowns();
    let conditions = problem.num_conditions();
    let redundancy = problem.redundancy();
    let mut lin: Linearization = linearize(problem, &layout, true)?;
    let initial_vtpv = 2.0 * lin.cost;
    if !initial_vtpv.is_finite() {
        return Err(LsqError::NonFiniteCost { iteration: 0 });
    }
    let mut iterations = Vec::new();
    let mut lambda = options.initial_lambda.max(0.0);
    let total_tangent = layout.nr + layout.elim_blocks.iter().map(|&b| layout.tangent[b]).sum::<usize>();
    let mut termination = if total_tangent == 0 {
        Termination::NoUnknowns
    } else {
        Termination::MaxIterations
    };
    let mut it = 0;
    let started = std::time::Instant::now();
    while total_tangent > 0 && it < options.max_iterations {
        if options.time_limit.is_some_and(|t| started.elapsed() >= t) {
            termination = Termination::TimeLimit;
            break;
        }
        it += 1;
        let ne = NormalEquations::build(problem, &layout, &lin)?;
        let (dr, de) = match solve_step(&ne, lambda, &layout, solver, &mut structure) {
            Ok(step) => step,
            // Undamped singularity is a property of the problem: report it.
            Err(e) if lambda == 0.0 => return Err(e),
            Err(_) => {
                lambda *= 10.0;
                continue;
            }
        };
        let (values, max_correction, max_correction_at) = apply(problem, &layout, &dr, &de);
        let old: Vec<Vec<f64>> = problem.blocks.iter().map(|b| b.values.clone()).collect();
        for (b, v) in problem.blocks.iter_mut().zip(values) {
            b.values = v;
        }
        let trial = linearize(problem, &layout, false);
        let new_cost = match &trial {
            // vᵀPv = 2·cost must be finite too.
            Ok(t) if (2.0 * t.cost).is_finite() => t.cost,
            _ => f64::INFINITY,
        };
        // A rise at the level of rounding is no rise: the step is converged.
        let accepted = new_cost <= lin.cost * (1.0 + 1e-13) + 1e-300;
        iterations.push(Iteration {
            iteration: it,
            vtpv: 2.0 * new_cost,
            max_correction,
            max_correction_at,
            lambda,
            accepted,
        });
        // An insignificant correction ends the iteration whether or not
        // rounding made the cost tick up (then the old values stay).
        if max_correction <= options.parameter_tolerance && !accepted && new_cost.is_finite() {
            for (b, v) in problem.blocks.iter_mut().zip(old) {
                b.values = v;
            }
            termination = Termination::ParameterTolerance;
            break;
        }
        if accepted {
            let decrease = (lin.cost - new_cost) / lin.cost.max(f64::MIN_POSITIVE);
            lin = linearize(problem, &layout, true)?;
            if max_correction <= options.parameter_tolerance {
                termination = Termination::ParameterTolerance;
                break;
            }
            if decrease.abs() <= options.function_tolerance {
                termination = Termination::FunctionTolerance;
                break;
            }
            lambda = if lambda < 1e-15 { 0.0 } else { lambda / 10.0 };
            lambda = lambda.max(options.min_lambda);
        } else {
            for (b, v) in problem.blocks.iter_mut().zip(old) {
                b.values = v;
            }
            lambda = if lambda == 0.0 { 1e-4 } else { lambda * 10.0 };
            if lambda > 1e16 {
                termination = Termination::NoDescent;
                break;
            }
        }
    }
    if !(2.0 * lin.cost).is_finite() {
        return Err(LsqError::NonFiniteCost { iteration: it });
    }
    let vtpv = 2.0 * lin.cost;
    let sigma0 = (redundancy > 0).then(|| (vtpv / redundancy as f64).sqrt());
    let summary = Summary {
        iterations,
        termination,
        observations,
        unknowns,
        conditions,
        redundancy,
        initial_vtpv,
        vtpv,
        sigma0,
    };
    let covariance = if options.compute_covariance && total_tangent > 0 {
        let ne = NormalEquations::build(problem, &layout, &lin)?;
        let mut cov = Covariance::compute(&ne, &layout, lin, solver, &mut structure)?;
        cov.bind(problem);
        Some(cov)
    } else {
        None
    };
    Ok(Solution { summary, covariance })
}

/// Linearises the problem at its current values and factors the normal
/// equations, without iterating: `Err(RankDeficient)` names the directions
/// the observations cannot determine, before any solving.
pub fn check_rank(problem: &Problem, solver: LinearSolver) -> Result<(), LsqError> {
    let layout = Layout::new(problem);
    let lin = linearize(problem, &layout, true)?;
    let ne = NormalEquations::build(problem, &layout, &lin)?;
    let mut structure = None;
    solve_step(&ne, 0.0, &layout, solver.resolve(layout.nr), &mut structure).map(|_| ())
}
