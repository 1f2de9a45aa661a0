//! # colinear-lsq
//!
//! The generic iterated least-squares engine of colinear: parameter blocks
//! with update rules ([`Manifold`]) and optional shared preparations
//! ([`Preparation`]), residual blocks with weights ([`CostFunction`]), and
//! one minimiser ([`solve`]: Levenberg–Marquardt with Ceres' trust region)
//! over the linear algebra the engine picks from the problem's structure
//! (`structure.rs`): the Schur complement on the eliminated blocks
//! (`schur.rs`) with a dense, sparse (faer, supernodal) or iterative
//! reduced solver (`reduced.rs`), or the full normal equations, the
//! reference (`dense.rs`). At the solution it gives the statistics of the
//! adjustment without a dense inverse ([`Cofactors`]: selected inversion
//! of the sparse factor, cofactor blocks, redundancy numbers, standardised
//! residuals), and χ² and normal quantiles ([`stats`]).
//!
//! It knows nothing of cameras or photos: `colinear-photogrammetry` maps
//! the collinearity equations onto it. Residuals are `r = f(x) − observation`
//! (the correction v that, added to the observation, gives the adjusted one);
//! the engine minimises `vᵀPv = Σ |L r|²` with `Lᵀ L = P`.
#![cfg_attr(test, allow(clippy::unwrap_used))]
// Block kernels walk several flat arrays with one index: clearer than zips.
#![allow(clippy::needless_range_loop)]

mod cofactor;
mod dense;
mod error;
mod evaluate;
mod kernels;
mod manifold;
mod minimize;
mod problem;
pub mod rank;
mod reduced;
mod schur;
mod sparse;
pub mod stats;
mod structure;
mod verdict;

pub use cofactor::{Cofactors, ResidualStatistics, MIN_REDUNDANCY};
pub use error::{LsqError, NullDirection};
pub use manifold::Manifold;
pub use minimize::{
    check_rank, solve, solve_with_datum_defect, Interrupt, Iteration, LinearSolver, Options, PhaseProgress, Progress,
    Solution, Summary, Termination, Timings, DENSE_LIMIT, DENSE_NORMAL_LIMIT, RANK_NAMING_LIMIT,
};
pub use problem::{BlockId, BlockValues, CostFunction, EvaluationError, Preparation, Problem, ResidualId, Weight};
pub use structure::MAX_ELIMINATED;
pub use verdict::Verdict;
