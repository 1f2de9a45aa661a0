//! `colinear adjust` and `colinear check`.

use crate::{exit, summary, Failure, Solver};
use colinear_formats::results::{check_json, results_json};
use colinear_formats::{read_project, write_atomic, Project};
use colinear_lsq::{LinearSolver, Options, Verdict};
use colinear_photogrammetry::adjust::{
    adjust as run_adjustment, check_with_rank, AdjustError, AdjustmentSettings, Severity,
};
use std::path::PathBuf;

pub struct AdjustArgs {
    pub project: PathBuf,
    pub output: Option<PathBuf>,
    pub json: bool,
    pub quiet: bool,
    pub max_iterations: usize,
    pub solver: Solver,
    pub show_config: bool,
    pub full_covariance: bool,
}

fn settings(project: &Project, args: &AdjustArgs) -> AdjustmentSettings {
    AdjustmentSettings {
        rotation: project.settings.rotation,
        photo_sigma: project.settings.photo_sigma,
        options: Options {
            max_iterations: args.max_iterations,
            linear_solver: match args.solver {
                Solver::Auto => LinearSolver::Auto,
                Solver::DenseSchur => LinearSolver::DenseSchur,
                Solver::SparseSchur => LinearSolver::SparseSchur,
                Solver::DenseNormal => LinearSolver::DenseNormal,
            },
            ..Options::default()
        },
        full_covariance: args.full_covariance,
        ..AdjustmentSettings::default()
    }
}

/// NAME.toml → NAME.results.json beside it.
fn default_output(project: &std::path::Path) -> PathBuf {
    let stem = project
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "project".into());
    project.with_file_name(format!("{stem}.results.json"))
}

fn first_error(report: &colinear_photogrammetry::adjust::CheckReport) -> String {
    report
        .findings
        .iter()
        .filter(|f| f.severity() == Severity::Error)
        .map(|f| f.to_string())
        .collect::<Vec<_>>()
        .join("; ")
}

pub fn check(path: PathBuf, json: bool) -> Result<(), Failure> {
    let project = read_project(&path).map_err(Failure::input)?;
    let st = AdjustmentSettings {
        rotation: project.settings.rotation,
        photo_sigma: project.settings.photo_sigma,
        ..AdjustmentSettings::default()
    };
    let report = check_with_rank(&project.block, &st).map_err(Failure::input)?;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&check_json(&report)).unwrap_or_default()
        );
    } else {
        print!("{}", summary::check_text(&report));
    }
    if report.verdict == Verdict::NotSolvable {
        return Err(Failure {
            status: exit::NOT_SOLVABLE,
            message: format!("not solvable: {}", first_error(&report)),
        });
    }
    Ok(())
}

pub fn adjust(args: AdjustArgs) -> Result<(), Failure> {
    let project = read_project(&args.project).map_err(Failure::input)?;
    let st = settings(&project, &args);
    if args.show_config {
        println!("{}", summary::config_text(&project, &st));
        return Ok(());
    }
    let adjustment = match run_adjustment(&project.block, &st) {
        Ok(a) => a,
        Err(AdjustError::NotSolvable(report)) => {
            if !args.quiet && !args.json {
                print!("{}", summary::check_text(&report));
            }
            return Err(Failure {
                status: exit::NOT_SOLVABLE,
                message: format!("not solvable: {}", first_error(&report)),
            });
        }
        Err(AdjustError::Engine(e)) => {
            return Err(Failure {
                status: exit::NOT_CONVERGED,
                message: e.to_string(),
            })
        }
        Err(e @ AdjustError::NoApproximation { .. }) => {
            return Err(Failure {
                status: exit::NOT_SOLVABLE,
                message: format!("not solvable: {e}"),
            })
        }
        Err(e) => return Err(Failure::input(e)),
    };
    let json = results_json(&project, &adjustment);
    let mut text = serde_json::to_string_pretty(&json).unwrap_or_default();
    text.push('\n');
    let out = args.output.clone().unwrap_or_else(|| default_output(&args.project));
    write_atomic(&out, text.as_bytes()).map_err(Failure::input)?;
    if args.json {
        print!("{text}");
    } else if !args.quiet {
        print!("{}", summary::adjustment_text(&project, &adjustment));
        println!("results written to {}", out.display());
    }
    if !adjustment.converged() {
        return Err(Failure {
            status: exit::NOT_CONVERGED,
            message: format!(
                "not converged after {} iterations ({:?}); history in {}",
                adjustment.summary.iterations.len(),
                adjustment.summary.termination,
                out.display()
            ),
        });
    }
    Ok(())
}
