//! The one minimiser: Levenberg–Marquardt with Ceres' trust-region step
//! control, for every problem (photogrammetric blocks, BAL, single-photo
//! tasks). Options (how), Summary (what happened).
//!
//! With μ the trust-region radius and `D = max(diag(JᵀJ), 10⁻⁶ (1 +
//! √diag(JᵀJ))²)` (Ceres' Jacobi-scaled diagonal, clamped, mapped back to
//! unscaled unknowns), each step solves `(JᵀJ + D/μ) δ = −Jᵀr` (Moré 1978
//! as implemented in Ceres Solver). The ratio ρ of actual to model decrease
//! accepts the step (ρ > 10⁻³) and sets `μ ← μ / max(1/3, 1 − (2ρ − 1)³)`,
//! or rejects it and sets `μ ← μ/ν, ν ← 2ν`. The default μ₀ = 10¹⁰ makes
//! the steps Gauss–Newton steps to ten digits, as the chapter iterates
//! (quadratic convergence from good approximations), until a step fails;
//! six failures bring λ = 1/μ to 10⁻⁴. BAL starts at Ceres' μ₀ = 10⁴.
//!
//! Stopping rules (one set, checked in Ceres' order): the gradient
//! `max |Jᵀ r| ≤ gradient_tolerance`; the step, component by component,
//! `|δᵢ| ≤ parameter_tolerance · (|xᵢ| + 1)` (not Ceres' norm of the whole
//! step, which a hundred thousand points would loosen for one angle); the
//! cost `|Δ cost| ≤ function_tolerance · cost`. A step that meets a
//! tolerance is applied unless it raises the cost beyond rounding.
//!
//! The linear algebra is the engine's choice, from the structure it finds
//! (`structure.rs`): the Schur complement on the eliminated blocks with a
//! dense, sparse or iterative reduced solver, or the full normal equations
//! (the reference). The first step is undamped (`check_rank`): its
//! factorisation gets the pivot test, so that a rank defect is reported
//! with its null directions as a property of the problem, not hidden by
//! damping.

use crate::cofactor::Cofactors;
use crate::dense::DenseReference;
use crate::evaluate::{cost, linearize, Linearization, Prepared};
use crate::rank::PIVOT_TOLERANCE;
use crate::reduced::{dense, ReducedKind, ReducedSolver};
use crate::schur::{assemble, back_substitute, eliminate, model_terms, Eliminated, Reduced};
use crate::structure::Structure;
use crate::{BlockId, LsqError, NullDirection, Problem};
use std::time::{Duration, Instant};

/// How the linear system of each iteration is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinearSolver {
    /// The Schur complement with the cheaper factorisation of the reduced
    /// system S, from its symbolic analysis: dense up to 200 unknowns and
    /// where the sparse factor would cost over a quarter of the dense
    /// operations (nearly dense S), sparse otherwise and always beyond
    /// [`DENSE_LIMIT`] unknowns.
    #[default]
    Auto,
    /// Schur complement on the eliminated blocks, dense Cholesky of the
    /// reduced system.
    DenseSchur,
    /// Schur complement, faer's supernodal sparse Cholesky of the reduced
    /// system; the symbolic analysis is done once.
    SparseSchur,
    /// The full normal equations by dense Cholesky, no elimination: the
    /// reference every other path is tested against (small problems only).
    DenseNormal,
    /// Conjugate gradients on the reduced system with the Schur–Jacobi
    /// preconditioner, stopped at a relative residual of 0.1 as Ceres'
    /// inexact steps are (covariances still factor S once).
    Iterative,
}

/// Largest reduced system [`LinearSolver::Auto`] may solve densely (faer's
/// blocked dense Cholesky of 2000 unknowns takes milliseconds).
pub const DENSE_LIMIT: usize = 2000;

/// Largest problem (degrees of freedom) [`LinearSolver::DenseNormal`] takes:
/// its matrix has that many squared entries.
pub const DENSE_NORMAL_LIMIT: usize = 8000;

/// Largest reduced system whose rank defect is named by the dense
/// eigen-analysis; beyond it the failing pivot names the unknown.
pub const RANK_NAMING_LIMIT: usize = 4000;

impl LinearSolver {
    /// A name for reports: `dense-schur`, `sparse-schur`, …
    pub fn name(self) -> &'static str {
        match self {
            LinearSolver::Auto => "auto",
            LinearSolver::DenseSchur => "dense-schur",
            LinearSolver::SparseSchur => "sparse-schur",
            LinearSolver::DenseNormal => "dense-normal",
            LinearSolver::Iterative => "iterative",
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

/// A phase's name and the fraction of it done (0..1).
pub type PhaseCallback = dyn Fn(&str, f64) + Send + Sync;

/// Told how far a long phase has come.
#[derive(Clone)]
pub struct PhaseProgress(pub std::sync::Arc<PhaseCallback>);

impl std::fmt::Debug for PhaseProgress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("PhaseProgress(..)")
    }
}

/// Asked between iterations and phases: `true` stops the run (Ctrl-C).
#[derive(Clone)]
pub struct Interrupt(pub std::sync::Arc<dyn Fn() -> bool + Send + Sync>);

impl std::fmt::Debug for Interrupt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Interrupt(..)")
    }
}

/// How the adjustment iterates. Defaults in brackets.
#[derive(Debug, Clone)]
pub struct Options {
    /// Called after every iteration [none].
    pub progress: Option<Progress>,
    /// Told how far the long phases (the statistics) have come [none].
    pub phase: Option<PhaseProgress>,
    /// Asked between iterations and phases; true stops [none].
    pub interrupt: Option<Interrupt>,
    /// Wall-clock limit: no new iteration starts after it [none].
    pub time_limit: Option<Duration>,
    /// Iteration limit [50].
    pub max_iterations: usize,
    /// Converged when `|Δ cost| ≤ function_tolerance · cost` [1e-12].
    pub function_tolerance: f64,
    /// Converged when every correction satisfies
    /// `|δᵢ| ≤ parameter_tolerance · (|xᵢ| + 1)` [1e-10] (xᵢ in internal
    /// units: radians, and object units reduced to the local origin).
    pub parameter_tolerance: f64,
    /// Converged when the largest gradient component `|Jᵀ L r|` is at or
    /// below this [0: not used].
    pub gradient_tolerance: f64,
    /// Initial trust-region radius μ₀ (λ = 1/μ) [1e10: Gauss–Newton steps;
    /// Ceres' default is 1e4].
    pub initial_trust_region_radius: f64,
    /// Largest radius [1e16].
    pub max_trust_region_radius: f64,
    /// Smallest radius: below it no step decreases the cost [1e-32].
    pub min_trust_region_radius: f64,
    /// The linear solver [Auto].
    pub linear_solver: LinearSolver,
    /// Factor the undamped normal equations at the start and report a rank
    /// defect [true]; problems with a gauge freedom (BAL) turn it off.
    pub check_rank: bool,
    /// Compute the cofactors of the unknowns at the solution [true].
    pub compute_covariance: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            progress: None,
            phase: None,
            interrupt: None,
            time_limit: None,
            max_iterations: 50,
            function_tolerance: 1e-12,
            parameter_tolerance: 1e-10,
            gradient_tolerance: 0.0,
            initial_trust_region_radius: 1e10,
            max_trust_region_radius: 1e16,
            min_trust_region_radius: 1e-32,
            linear_solver: LinearSolver::Auto,
            check_rank: true,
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
    /// Largest scaled correction `|δᵢ| / (|xᵢ| + 1)`.
    pub max_correction: f64,
    /// (block, tangent component) of that correction.
    pub max_correction_at: Option<(usize, usize)>,
    /// Euclidean norm of the whole step `|δ|`.
    pub step_norm: f64,
    /// The damping λ = 1/μ used.
    pub lambda: f64,
    /// Was the step applied?
    pub accepted: bool,
    /// Seconds since the start of the run.
    pub seconds: f64,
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
    /// The trust region shrank to nothing: no step decreases the cost.
    NoDescent,
    /// The wall-clock limit was reached.
    TimeLimit,
    /// The caller's interrupt (Ctrl-C) stopped the run.
    Interrupted,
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

    /// A stable name: `parameter_tolerance`, `function_tolerance`, …
    pub fn name(self) -> &'static str {
        match self {
            Termination::ParameterTolerance => "parameter_tolerance",
            Termination::FunctionTolerance => "function_tolerance",
            Termination::GradientTolerance => "gradient_tolerance",
            Termination::NoUnknowns => "no_unknowns",
            Termination::MaxIterations => "max_iterations",
            Termination::NoDescent => "no_descent",
            Termination::TimeLimit => "time_limit",
            Termination::Interrupted => "interrupted",
        }
    }
}

/// Seconds spent in each phase of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timings {
    /// Structure analysis and symbolic factorisation.
    pub analysis: f64,
    /// Linearisations (residuals, Jacobians, point blocks).
    pub linearize: f64,
    /// Elimination and assembly of the reduced system.
    pub schur: f64,
    /// Reduced solves (factorisation included).
    pub solve: f64,
    /// Back-substitution and the model decrease.
    pub back_substitute: f64,
    /// Trial costs.
    pub trial: f64,
    /// Cofactors and residual statistics at the solution.
    pub covariance: f64,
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
    /// r = n − u + conditions + the problem's stated datum defect.
    pub redundancy: i64,
    /// vᵀPv at the start.
    pub initial_vtpv: f64,
    /// vᵀPv at the solution.
    pub vtpv: f64,
    /// `sqrt(vᵀPv / r)` when r > 0.
    pub sigma0: Option<f64>,
    /// The linear solver that ran.
    pub linear_solver: LinearSolver,
    /// Unknowns of the reduced system.
    pub reduced_unknowns: usize,
    /// Blocks in the upper triangle of the reduced system.
    pub reduced_blocks: usize,
    /// Conjugate-gradient iterations in all (iterative solver only).
    pub cg_iterations: usize,
    /// Seconds per phase.
    pub timings: Timings,
}

/// The solution: summary and, if asked for, the cofactors.
pub struct Solution {
    /// What happened.
    pub summary: Summary,
    /// Cofactors of the unknowns and residual statistics (multiply by σ0²
    /// for covariances).
    pub cofactors: Option<Cofactors>,
}

/// The linear algebra of one problem.
pub(crate) enum Backend {
    /// The full normal equations (reference).
    Dense(DenseReference),
    /// The Schur complement with a reduced solver.
    Schur {
        eliminated: Eliminated,
        reduced: Reduced,
        solver: Box<ReducedSolver>,
    },
}

/// Why a step has no solution.
pub(crate) enum StepFailure {
    /// The damped system is not positive definite: shrink the region.
    Indefinite,
    /// Any other failure.
    Error(LsqError),
}

impl Backend {
    pub fn new(st: &Structure, solver: LinearSolver) -> Result<Backend, LsqError> {
        let kind = match solver {
            LinearSolver::Auto => {
                return Ok(Backend::Schur {
                    eliminated: Eliminated::default(),
                    reduced: Reduced::default(),
                    solver: Box::new(ReducedSolver::cheaper(st)?),
                })
            }
            LinearSolver::DenseNormal if st.total_tangent() > DENSE_NORMAL_LIMIT => {
                return Err(LsqError::TooLargeForDense {
                    unknowns: st.total_tangent(),
                    limit: DENSE_NORMAL_LIMIT,
                })
            }
            LinearSolver::DenseNormal => return Ok(Backend::Dense(DenseReference::default())),
            LinearSolver::SparseSchur => ReducedKind::Sparse,
            LinearSolver::Iterative => ReducedKind::Iterative,
            _ => ReducedKind::Dense,
        };
        Ok(Backend::Schur {
            eliminated: Eliminated::default(),
            reduced: Reduced::default(),
            solver: Box::new(ReducedSolver::new(kind, st)?),
        })
    }

    /// The linear solver this backend is.
    pub fn solver(&self) -> LinearSolver {
        match self {
            Backend::Dense(_) => LinearSolver::DenseNormal,
            Backend::Schur { solver, .. } => match solver.kind {
                ReducedKind::Dense => LinearSolver::DenseSchur,
                ReducedKind::Sparse => LinearSolver::SparseSchur,
                ReducedKind::Iterative => LinearSolver::Iterative,
            },
        }
    }

    /// Does the step solve the damped system exactly (a factorisation), or
    /// only to a tolerance (conjugate gradients)?
    pub fn exact(&self) -> bool {
        match self {
            Backend::Dense(_) => true,
            Backend::Schur { solver, .. } => solver.kind != ReducedKind::Iterative,
        }
    }

    /// The step (δr, δe) of the system damped by `lambda · D`.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        problem: &Problem,
        st: &Structure,
        lin: &Linearization,
        d_r: &[f64],
        d_e: &[f64],
        lambda: f64,
        t: &mut Timings,
    ) -> Result<(Vec<f64>, Vec<f64>), StepFailure> {
        match self {
            Backend::Dense(dense) => {
                let t0 = Instant::now();
                let d: Vec<f64> = d_r.iter().chain(d_e).copied().collect();
                let r = dense.step(problem, st, lin, &d, lambda).map_err(|e| match e {
                    LsqError::RankDeficient { .. } if lambda > 0.0 => StepFailure::Indefinite,
                    e => StepFailure::Error(e),
                });
                t.solve += t0.elapsed().as_secs_f64();
                r
            }
            Backend::Schur {
                eliminated,
                reduced,
                solver,
            } => {
                let t0 = Instant::now();
                match eliminate(problem, st, lin, d_e, lambda, false, eliminated) {
                    Ok(()) => {}
                    Err(_) if lambda > 0.0 => return Err(StepFailure::Indefinite),
                    Err(e) => return Err(StepFailure::Error(e)),
                }
                assemble(problem, st, lin, eliminated, d_r, lambda, reduced);
                t.schur += t0.elapsed().as_secs_f64();
                let t1 = Instant::now();
                let dr = solver.solve(st, &reduced.s, &reduced.rhs);
                t.solve += t1.elapsed().as_secs_f64();
                let dr = match dr {
                    Ok(x) => x,
                    Err(_) if lambda > 0.0 => return Err(StepFailure::Indefinite),
                    Err(e) => return Err(StepFailure::Error(rank_defect(st, &reduced.s, e.0))),
                };
                if lambda == 0.0 {
                    if let Some(i) = solver.weak_pivot(st, &reduced.s, PIVOT_TOLERANCE) {
                        return Err(StepFailure::Error(rank_defect(st, &reduced.s, Some(i))));
                    }
                }
                let t2 = Instant::now();
                let mut de = vec![0.0; st.ne() * st.e];
                back_substitute(problem, st, lin, eliminated, &dr, &mut de);
                t.back_substitute += t2.elapsed().as_secs_f64();
                Ok((dr, de))
            }
        }
    }
}

/// The rank defect of S, its directions named by the dense analysis where
/// S is small enough, else by the unknown whose pivot failed.
pub(crate) fn rank_defect(st: &Structure, s: &[f64], pivot: Option<usize>) -> LsqError {
    let params = st.reduced_params();
    if st.nr() <= RANK_NAMING_LIMIT {
        let m = dense(st, s);
        let nm = nalgebra::DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)]);
        if let Err(e @ LsqError::RankDeficient { .. }) = crate::rank::factor(&nm, &params) {
            return e;
        }
    }
    let directions = pivot
        .and_then(|i| params.get(i))
        .map(|&(b, c)| NullDirection {
            parameters: vec![(BlockId(b), c, 1.0)],
        })
        .into_iter()
        .collect();
    LsqError::RankDeficient { directions }
}

/// Ceres' LM diagonal in unscaled unknowns, see the module documentation.
fn lm_diagonal(d: f64) -> f64 {
    let c = d.max(0.0).sqrt();
    d.max(1e-6 * (1.0 + c) * (1.0 + c)).min(1e32)
}

/// The point blocks' diagonals `D_e`.
fn point_diagonal(st: &Structure, lin: &Linearization) -> Vec<f64> {
    let e = st.e;
    (0..st.ne() * e)
        .map(|i| lm_diagonal(lin.v[(i / e) * e * e + (i % e) * e + i % e]))
        .collect()
}

/// Applies the step to a copy of the values; returns the candidate, the
/// largest scaled correction with its location, and the step norm.
fn apply(
    problem: &Problem,
    st: &Structure,
    dr: &[f64],
    de: &[f64],
    out: &mut Vec<f64>,
) -> (f64, Option<(usize, usize)>, f64) {
    out.clear();
    out.extend_from_slice(&problem.values);
    let (mut max, mut at, mut norm2) = (0.0f64, None, 0.0);
    for b in 0..problem.num_blocks() {
        let t = st.tangent[b];
        if t == 0 {
            continue;
        }
        let delta: &[f64] = if st.reduced_of[b] != crate::structure::NONE {
            let o = st.reduced_offset[st.reduced_of[b] as usize];
            &dr[o..o + t]
        } else {
            let g = st.elim_of[b] as usize;
            &de[g * st.e..(g + 1) * st.e]
        };
        let (v0, v1) = (problem.value_start[b], problem.value_start[b + 1]);
        let x = &problem.values[v0..v1];
        let man = &problem.manifolds[b];
        for (c, (&di, &a)) in delta.iter().zip(&st.tangent_to_ambient[b]).enumerate() {
            let scaled = di.abs() / (x[a].abs() + 1.0);
            norm2 += di * di;
            if scaled > max || at.is_none() || !scaled.is_finite() {
                max = if scaled.is_finite() {
                    scaled.max(max)
                } else {
                    f64::INFINITY
                };
                at = Some((b, c));
            }
        }
        man.plus(x, delta, &mut out[v0..v1]);
    }
    (max, at, norm2.sqrt())
}

/// Iterates the problem to convergence (values are updated in place).
pub fn solve(problem: &mut Problem, options: &Options) -> Result<Solution, LsqError> {
    solve_with_datum_defect(problem, options, 0)
}

/// [`solve`] for a problem with `datum_defect` gauge freedoms (7 for BAL),
/// counted into the redundancy.
pub fn solve_with_datum_defect(
    problem: &mut Problem,
    options: &Options,
    datum_defect: usize,
) -> Result<Solution, LsqError> {
    let started = Instant::now();
    let mut t = Timings::default();
    let st = Structure::new(problem)?;
    let requested = match options.linear_solver {
        // Nothing to reduce: the dense Schur path is the whole system.
        s if st.nr() == 0 && s != LinearSolver::DenseNormal => LinearSolver::DenseSchur,
        s => s,
    };
    let mut backend = Backend::new(&st, requested)?;
    let solver = backend.solver();
    t.analysis = started.elapsed().as_secs_f64();
    let observations = problem.num_observations();
    let unknowns = problem.num_unknowns();
    let conditions = problem.num_conditions();
    let redundancy = problem.redundancy() + datum_defect as i64;
    let mut prepared = Prepared::default();
    let mut trial_prepared = Prepared::default();
    let mut lin = Linearization::default();
    let t0 = Instant::now();
    linearize(problem, &st, &problem.values, &mut prepared, &mut lin)?;
    t.linearize += t0.elapsed().as_secs_f64();
    let initial_cost = lin.cost;
    // ½ vᵀPv at the current values (lin's cost unless the last step skipped
    // its linearisation).
    let mut current_cost = initial_cost;
    if !(2.0 * initial_cost).is_finite() {
        return Err(LsqError::NonFiniteCost { iteration: 0 });
    }
    let interrupted = || options.interrupt.as_ref().is_some_and(|i| (i.0)());
    let total_tangent = st.total_tangent();
    let mut termination = if total_tangent == 0 {
        Termination::NoUnknowns
    } else {
        Termination::MaxIterations
    };
    // The rank check is the first step, undamped: the chapter's first
    // Gauss–Newton step, with the pivot test on its factorisation.
    let mut first_step = None;
    if total_tangent > 0 && options.check_rank && options.max_iterations > 0 {
        let d_r = vec![0.0; st.nr()];
        let d_e = vec![0.0; st.ne() * st.e];
        match backend.step(problem, &st, &lin, &d_r, &d_e, 0.0, &mut t) {
            Ok(step) => first_step = Some(step),
            Err(StepFailure::Error(e)) => return Err(e),
            Err(StepFailure::Indefinite) => return Err(LsqError::RankDeficient { directions: Vec::new() }),
        }
    }
    let mut radius = options.initial_trust_region_radius.max(options.min_trust_region_radius);
    let mut decrease_factor = 2.0;
    let mut iterations = Vec::new();
    let mut candidate = Vec::with_capacity(problem.values.len());
    let mut d_r: Vec<f64> = lin.diag_r.iter().map(|&d| lm_diagonal(d)).collect();
    let mut d_e = point_diagonal(&st, &lin);
    let mut it = 0;
    let mut cg = 0;
    loop {
        if total_tangent == 0 {
            break;
        }
        let gmax = lin.gr.iter().chain(&lin.ge).fold(0.0f64, |a, g| a.max(g.abs()));
        if gmax <= options.gradient_tolerance {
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
        if interrupted() {
            termination = Termination::Interrupted;
            break;
        }
        it += 1;
        let undamped = first_step.take();
        let lambda = if undamped.is_some() { 0.0 } else { 1.0 / radius };
        let record = |vtpv, max_correction, max_correction_at, step_norm, accepted| Iteration {
            iteration: it,
            vtpv,
            max_correction,
            max_correction_at,
            step_norm,
            lambda,
            accepted,
            seconds: started.elapsed().as_secs_f64(),
        };
        let step = match undamped {
            Some(step) => Ok(step),
            None => backend.step(problem, &st, &lin, &d_r, &d_e, lambda, &mut t),
        };
        let (dr, de) = match step {
            Ok(step) => step,
            Err(StepFailure::Error(e)) => return Err(e),
            Err(StepFailure::Indefinite) => {
                // An invalid step shrinks the region like a rejected one.
                iterations.push(record(f64::INFINITY, 0.0, None, 0.0, false));
                if let (Some(p), Some(last)) = (&options.progress, iterations.last()) {
                    (p.0)(last);
                }
                radius /= decrease_factor;
                decrease_factor *= 2.0;
                if radius < options.min_trust_region_radius {
                    termination = Termination::NoDescent;
                    break;
                }
                continue;
            }
        };
        if let Backend::Schur { solver, .. } = &backend {
            cg += solver.last_cg;
        }
        let t1 = Instant::now();
        let (g_delta, j_delta2) = if backend.exact() {
            // (JᵀJ + λD) δ = −g solved exactly: |Jδ|² = −gᵀδ − λ δᵀDδ,
            // without another pass over the residuals.
            let g_delta = lin
                .gr
                .iter()
                .zip(&dr)
                .chain(lin.ge.iter().zip(&de))
                .map(|(g, d)| g * d)
                .sum::<f64>();
            let d_delta = d_r
                .iter()
                .zip(&dr)
                .chain(d_e.iter().zip(&de))
                .map(|(d, x)| d * x * x)
                .sum::<f64>();
            (g_delta, -g_delta - lambda * d_delta)
        } else {
            model_terms(problem, &st, &lin, &dr, &de)
        };
        t.back_substitute += t1.elapsed().as_secs_f64();
        let model_decrease = -(g_delta + 0.5 * j_delta2);
        let (max_correction, max_at, step_norm) = apply(problem, &st, &dr, &de, &mut candidate);
        let t2 = Instant::now();
        let new_cost = match cost(problem, &st, &candidate, &mut trial_prepared) {
            // vᵀPv = 2·cost must be finite too.
            Ok(c) if (2.0 * c).is_finite() => c,
            _ => f64::INFINITY,
        };
        t.trial += t2.elapsed().as_secs_f64();
        let change = lin.cost - new_cost;
        // A rise at the level of rounding is no rise: the converged step is
        // applied (so that every linear solver ends on the same values).
        let lowered = new_cost.is_finite() && new_cost <= lin.cost * (1.0 + 1e-13) + 1e-300;
        let converged = if max_correction <= options.parameter_tolerance {
            Some(Termination::ParameterTolerance)
        } else if new_cost.is_finite() && change.abs() <= options.function_tolerance * lin.cost {
            Some(Termination::FunctionTolerance)
        } else {
            None
        };
        let rho = if model_decrease > 0.0 && new_cost.is_finite() {
            change / model_decrease
        } else {
            f64::NEG_INFINITY
        };
        let accepted = if converged.is_some() { lowered } else { rho > 1e-3 };
        iterations.push(record(2.0 * new_cost, max_correction, max_at, step_norm, accepted));
        if let (Some(p), Some(last)) = (&options.progress, iterations.last()) {
            (p.0)(last);
        }
        if accepted {
            std::mem::swap(&mut problem.values, &mut candidate);
            current_cost = new_cost;
            // The last step needs a linearisation only for the statistics:
            // without them it would be a pass over every residual for nothing.
            if converged.is_none() || options.compute_covariance {
                let t3 = Instant::now();
                linearize(problem, &st, &problem.values, &mut prepared, &mut lin)?;
                t.linearize += t3.elapsed().as_secs_f64();
                current_cost = lin.cost;
                d_r = lin.diag_r.iter().map(|&d| lm_diagonal(d)).collect();
                d_e = point_diagonal(&st, &lin);
            }
        }
        if let Some(c) = converged {
            termination = c;
            break;
        }
        if accepted {
            radius =
                (radius / (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3))).min(options.max_trust_region_radius);
            decrease_factor = 2.0;
        } else {
            radius /= decrease_factor;
            decrease_factor *= 2.0;
            if radius < options.min_trust_region_radius {
                termination = Termination::NoDescent;
                break;
            }
        }
    }
    if !(2.0 * current_cost).is_finite() {
        return Err(LsqError::NonFiniteCost { iteration: it });
    }
    let vtpv = 2.0 * current_cost;
    let (reduced_unknowns, reduced_blocks) = (st.nr(), st.block_col.len());
    let cofactors = if options.compute_covariance && total_tangent > 0 && !interrupted() {
        let t4 = Instant::now();
        let c = Cofactors::compute(problem, st, lin, &mut backend, options.phase.as_ref())?;
        t.covariance = t4.elapsed().as_secs_f64();
        Some(c)
    } else {
        None
    };
    let summary = Summary {
        iterations,
        termination,
        observations,
        unknowns,
        conditions,
        redundancy,
        initial_vtpv: 2.0 * initial_cost,
        vtpv,
        sigma0: (redundancy > 0).then(|| (vtpv / redundancy as f64).sqrt()),
        linear_solver: solver,
        reduced_unknowns,
        reduced_blocks,
        cg_iterations: cg,
        timings: t,
    };
    Ok(Solution { summary, cofactors })
}

/// Linearises the problem at its current values and factors the undamped
/// normal equations, without iterating: `Err(RankDeficient)` names the
/// directions the observations cannot determine, before any solving.
pub fn check_rank(problem: &Problem, solver: LinearSolver) -> Result<(), LsqError> {
    let st = Structure::new(problem)?;
    let solver = if st.nr() == 0 && solver != LinearSolver::DenseNormal {
        LinearSolver::DenseSchur
    } else {
        solver
    };
    let mut backend = Backend::new(&st, solver)?;
    let mut lin = Linearization::default();
    let mut prepared = Prepared::default();
    linearize(problem, &st, &problem.values, &mut prepared, &mut lin)?;
    if st.total_tangent() == 0 {
        return Ok(());
    }
    let d_r = vec![0.0; st.nr()];
    let d_e = vec![0.0; st.ne() * st.e];
    match backend.step(problem, &st, &lin, &d_r, &d_e, 0.0, &mut Timings::default()) {
        Ok(_) => Ok(()),
        Err(StepFailure::Error(e)) => Err(e),
        Err(StepFailure::Indefinite) => Err(LsqError::RankDeficient { directions: Vec::new() }),
    }
}
