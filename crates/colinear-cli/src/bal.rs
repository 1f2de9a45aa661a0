//! `colinear bal FILE`: bundle adjustment of a BAL problem, printing per
//! iteration the cost, the step and the time, and at the end the initial
//! and final cost ½Σ|r|², iterations, wall time and peak memory.

use crate::{exit, Failure, Solver};
use colinear_lsq::{Iteration, LinearSolver, Progress};
use colinear_photogrammetry::bal::{adjust_bal, bal_covariance, bal_options, BehindCamera};
use std::path::PathBuf;
use std::sync::Arc;

pub struct BalArgs {
    pub file: PathBuf,
    pub max_iterations: usize,
    pub solver: Solver,
    pub threads: Option<usize>,
    pub drop_behind: bool,
    pub covariance: Option<PathBuf>,
    pub time_limit: Option<f64>,
    /// Replace an existing covariance file colinear did not write.
    pub force: bool,
}

/// Peak resident memory of this process (Linux), in MiB.
fn peak_memory_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

fn print_iteration(it: &Iteration, seconds: f64, label: &str) {
    if it.vtpv.is_finite() {
        outln!(
            "{:>4}  cost {:>16.9e}  |step| {:>10.3e}  1/radius {:>9.2e}  {seconds:>8.3} s{label}",
            it.iteration,
            0.5 * it.vtpv,
            it.step_norm,
            it.lambda,
        );
    } else {
        outln!(
            "{:>4}  invalid step (damped system not positive definite, or the trial not evaluable)  1/radius {:>9.2e}  {seconds:>8.3} s",
            it.iteration, it.lambda,
        );
    }
}

pub fn run(args: BalArgs) -> Result<(), Failure> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .map_err(|e| Failure {
            status: exit::BAD_INPUT,
            message: format!("cannot start {} threads: {e}", args.threads.unwrap_or(0)),
        })?;
    pool.install(|| solve(&args))
}

fn solve(args: &BalArgs) -> Result<(), Failure> {
    let start = std::time::Instant::now();
    // Read on a pool thread: the file is recorded here, and the covariance
    // output refused before the solve, not after it.
    let (p, inputs) = colinear_formats::recording(|| colinear_formats::bal::read_bal(&args.file));
    let p = p.map_err(Failure::input)?;
    let outputs = colinear_formats::Outputs::new(inputs, args.force);
    if let Some(out) = &args.covariance {
        outputs.claim(out).map_err(Failure::input)?;
    }
    let read = start.elapsed().as_secs_f64();
    let mut options = bal_options(args.max_iterations, LinearSolver::from(args.solver));
    options.time_limit = args
        .time_limit
        .filter(|t| t.is_finite() && *t >= 0.0)
        .map(std::time::Duration::from_secs_f64);
    let t0 = std::time::Instant::now();
    options.progress = Some(Progress(Arc::new(move |it: &Iteration| {
        print_iteration(
            it,
            t0.elapsed().as_secs_f64(),
            if it.accepted { "" } else { "  rejected" },
        );
    })));
    outln!(
        "{}: {} cameras, {} points, {} observations (read in {read:.3} s), {} threads",
        args.file.display(),
        p.cameras.len(),
        p.points.len(),
        p.observations.len(),
        rayon::current_num_threads()
    );
    let behind = if args.drop_behind {
        BehindCamera::Drop
    } else {
        BehindCamera::Keep
    };
    let result = adjust_bal(&p.cameras, &p.points, &p.observations, behind, &options);
    let sol = result.map_err(|e| Failure {
        status: exit::NOT_CONVERGED,
        message: e.to_string(),
    })?;
    let s = &sol.summary;
    let wall = t0.elapsed().as_secs_f64();
    // The step that met a tolerance ends the run, applied when it lowered
    // the cost.
    if s.termination.converged() {
        if let Some(last) = s.iterations.last().filter(|i| !i.accepted) {
            print_iteration(last, wall, "  tolerance met, step not applied");
        }
    }
    let t = &s.timings;
    outln!(
        "initial cost {:.9e}\nfinal cost   {:.9e}\niterations   {} ({} accepted)\ntermination  {}\nwall time    {wall:.3} s (solve; reading {read:.3} s)\npeak memory  {} MiB",
        0.5 * s.initial_vtpv,
        0.5 * s.vtpv,
        s.iterations.len(),
        s.iterations.iter().filter(|i| i.accepted).count(),
        s.termination.name(),
        peak_memory_mib().map(|m| format!("{m:.1}")).unwrap_or_else(|| "?".into()),
    );
    outln!(
        "solver       {} (reduced system: {} unknowns, {} blocks{})\nphases       linearise {:.3} s, Schur {:.3} s, reduced solve {:.3} s, back-substitution {:.3} s, trial costs {:.3} s",
        s.linear_solver.name(),
        s.reduced_unknowns,
        s.reduced_blocks,
        if s.cg_iterations > 0 {
            format!(", {} CG iterations", s.cg_iterations)
        } else {
            String::new()
        },
        t.linearize,
        t.schur,
        t.solve,
        t.back_substitute,
        t.trial,
    );
    if let Some(s0) = s.sigma0 {
        outln!(
            "sigma0       {s0:.6} px (redundancy {} = {} observations − {} unknowns + 7 gauge freedoms)",
            s.redundancy,
            s.observations,
            s.unknowns
        );
    }
    if let Some(out) = &args.covariance {
        write_covariance(out, &p.observations, &sol, behind, &outputs)?;
    }
    outln!(
        "behind       {} observations with the point behind the camera at the start, {}",
        sol.behind_at_start,
        if args.drop_behind {
            format!("{} dropped", sol.dropped)
        } else {
            "kept (as Ceres does)".to_string()
        }
    );
    if !s.termination.converged() {
        return Err(Failure {
            status: exit::NOT_CONVERGED,
            message: format!(
                "not converged after {} iterations ({}); the last values are those summarised above",
                s.iterations.len(),
                s.termination.name()
            ),
        });
    }
    Ok(())
}

/// σ0 and the covariance blocks as JSON (`colinear.bal-covariance/1`),
/// written atomically; prints the median standard deviations.
fn write_covariance(
    out: &std::path::Path,
    observations: &[(usize, usize, f64, f64)],
    sol: &colinear_photogrammetry::bal::BalSolution,
    behind: BehindCamera,
    outputs: &colinear_formats::Outputs,
) -> Result<(), Failure> {
    let cov =
        bal_covariance(&sol.cameras, &sol.points, observations, behind, sol.summary.sigma0).map_err(|e| Failure {
            status: exit::NOT_SOLVABLE,
            message: format!("covariance: {e}"),
        })?;
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };
    let sf = median(cov.cameras.iter().skip(2).map(|m| m[(6, 6)].sqrt()).collect());
    let sp = median(cov.points.iter().flatten().map(|m| (m.trace() / 3.0).sqrt()).collect());
    let single = cov.points.iter().filter(|m| m.is_none()).count();
    outln!(
        "covariance   median sigma: f {sf:.4e}, point {sp:.4e} (RMS of X, Y, Z); {single} points seen once have none (null); written to {}",
        out.display()
    );
    let doc = serde_json::json!({
        "schema": "colinear.bal-covariance/1",
        "datum": cov.datum.iter().map(|&(c, k)| [c, k]).collect::<Vec<_>>(),
        "sigma0": sol.summary.sigma0,
        "redundancy": sol.summary.redundancy,
        "camera_parameters": ["w1", "w2", "w3", "t1", "t2", "t3", "f", "k1", "k2"],
        "cameras": cov.cameras.iter().map(|m| m.as_slice().to_vec()).collect::<Vec<_>>(),
        "points": cov.points.iter().map(|m| m.map(|m| m.as_slice().to_vec())).collect::<Vec<_>>(),
    });
    let text = serde_json::to_string(&doc).map_err(|e| Failure {
        status: exit::BAD_INPUT,
        message: e.to_string(),
    })?;
    outputs.write(out, text.as_bytes()).map_err(Failure::input)
}
