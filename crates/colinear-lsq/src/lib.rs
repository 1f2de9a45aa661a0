//! # colinear-lsq
//!
//! The generic iterated least-squares engine of colinear: parameter blocks
//! with update rules ([`Manifold`]), residual blocks with weights
//! ([`CostFunction`]), block normal equations with the Schur complement
//! (`normal.rs` derives it), Gauss–Newton with Levenberg–Marquardt
//! safeguarding ([`solve`]), and the statistics of the adjustment: sigma0,
//! cofactor blocks, redundancy numbers, standardised residuals
//! ([`Covariance`]), χ² and normal quantiles ([`stats`]).
//!
//! It knows nothing of cameras or photos: `colinear-photogrammetry` maps
//! the collinearity equations onto it. Residuals are `r = f(x) − observation`
//! (the correction v that, added to the observation, gives the adjusted one);
//! the engine minimises `vᵀPv = Σ |L r|²` with `Lᵀ L = P`.
#![cfg_attr(test, allow(clippy::unwrap_used))]

mod bipartite;
mod covariance;
mod error;
mod linearize;
mod manifold;
mod normal;
mod problem;
pub mod rank;
mod solve;
mod sparse;
pub mod stats;
mod verdict;

pub use bipartite::{
    bipartite_covariance, solve_bipartite, BipartiteCovariance, BipartiteReport, BipartiteStructure, PairCost,
    BIPARTITE_DENSE_LIMIT, COVARIANCE_LIMIT,
};
pub use covariance::{Covariance, ResidualStatistics, MIN_REDUNDANCY};
pub use error::{LsqError, NullDirection};
pub use manifold::Manifold;
pub use problem::{BlockId, CostFunction, ParameterBlock, Problem, ResidualBlock, ResidualId};
pub use solve::{
    check_rank, solve, Iteration, LinearSolver, Options, Progress, Solution, Summary, Termination, DENSE_LIMIT,
};
pub use verdict::Verdict;
