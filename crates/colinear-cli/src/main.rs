//! `colinear`: the command-line front end. Thin: it parses arguments, calls
//! the library crates, prints, and maps errors to exit statuses (README.md).

mod adjust;
mod project;
mod summary;

use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;

/// Exit statuses, documented in README.md.
pub mod exit {
    /// Bad input: unreadable or invalid files, unknown ids, bad approximations.
    pub const BAD_INPUT: u8 = 2;
    /// The block is not solvable (counts, structure or rank).
    pub const NOT_SOLVABLE: u8 = 3;
    /// The iteration did not converge.
    pub const NOT_CONVERGED: u8 = 4;
}

#[derive(Parser)]
#[command(
    name = "colinear",
    version,
    about = "Photogrammetric adjustment on the collinearity equations"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// How each iteration's linear system is solved.
#[derive(Clone, Copy, ValueEnum, Debug)]
pub enum Solver {
    /// Dense Schur up to 1000 reduced unknowns, sparse above.
    Auto,
    /// Schur complement on the object points, dense Cholesky.
    DenseSchur,
    /// Schur complement, sparse Cholesky (faer), symbolic analysis once.
    SparseSchur,
    /// Full normal equations, dense Cholesky (the reference; small blocks).
    DenseNormal,
}

#[derive(Subcommand)]
enum Command {
    /// Adjust the image block of a project and write the results (JSON).
    Adjust {
        /// Project file (.toml or .json).
        project: PathBuf,
        /// Results file [default: beside the project, NAME.results.json].
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Print the results JSON on stdout instead of the text summary.
        #[arg(long)]
        json: bool,
        /// Print nothing on success (errors still go to stderr).
        #[arg(short, long)]
        quiet: bool,
        /// Iteration limit.
        #[arg(long, default_value_t = 50)]
        max_iterations: usize,
        /// Linear solver.
        #[arg(long, value_enum, default_value_t = Solver::Auto)]
        solver: Solver,
        /// Print the effective configuration and exit.
        #[arg(long)]
        show_config: bool,
        /// Add the full covariance matrix of all unknowns to the results
        /// (small blocks: it has u² entries).
        #[arg(long)]
        full_covariance: bool,
    },
    /// The verdict before solving: counts of equations and unknowns, and
    /// structural defects.
    Check {
        /// Project file (.toml or .json).
        project: PathBuf,
        /// Print JSON (verdict, equations, unknowns, redundancy, findings).
        #[arg(long)]
        json: bool,
    },
    /// Photo coordinates of the project's known object points in its
    /// oriented photos (the collinearity equations, photo from object).
    Project {
        /// Project file (.toml or .json).
        project: PathBuf,
        /// Write the result here (atomically) instead of standard output.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = project::OutputFormat::Csv)]
        format: project::OutputFormat,
    },
}

/// A failure with its exit status; the message is one line for stderr.
pub struct Failure {
    /// Exit status.
    pub status: u8,
    /// One-line reason.
    pub message: String,
}

impl Failure {
    /// Bad input.
    pub fn input(e: impl std::fmt::Display) -> Self {
        Failure {
            status: exit::BAD_INPUT,
            message: e.to_string(),
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Project {
            project,
            output,
            format,
        } => project::run(project, output, format),
        Command::Check { project, json } => adjust::check(project, json),
        Command::Adjust {
            project,
            output,
            json,
            quiet,
            max_iterations,
            solver,
            show_config,
            full_covariance,
        } => adjust::adjust(adjust::AdjustArgs {
            project,
            output,
            json,
            quiet,
            max_iterations,
            solver,
            show_config,
            full_covariance,
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("colinear: {}", f.message.replace('\n', " "));
            ExitCode::from(f.status)
        }
    }
}
