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
//!
//! # A first problem: a straight line
//!
//! Heights `h = a + b·d` observed at five distances, σ = 0.01: one
//! parameter block `[a, b]`, one residual block per observation.
//!
//! ```
//! use colinear_lsq::{solve, BlockValues, CostFunction, EvaluationError, Manifold, Options, Problem, Weight};
//!
//! struct Height { d: f64, h: f64 }
//!
//! impl CostFunction for Height {
//!     fn num_residuals(&self) -> usize { 1 }
//!     fn evaluate(
//!         &self,
//!         blocks: &[BlockValues<'_>],
//!         residuals: &mut [f64],
//!         jacobians: &mut [Option<&mut [f64]>],
//!     ) -> Result<(), EvaluationError> {
//!         let (a, b) = (blocks[0].values[0], blocks[0].values[1]);
//!         residuals[0] = a + b * self.d - self.h; // computed − observed
//!         if let Some(j) = jacobians[0].as_deref_mut() {
//!             j.copy_from_slice(&[1.0, self.d]); // ∂r/∂a, ∂r/∂b
//!         }
//!         Ok(())
//!     }
//! }
//!
//! let mut problem = Problem::new();
//! let line = problem.add_block(&[0.0, 0.0], Manifold::Euclidean { fixed: vec![false; 2] }, false);
//! for (d, h) in [(0.0, 10.01), (1.0, 11.99), (2.0, 14.0), (3.0, 16.02), (4.0, 17.98)] {
//!     problem.add_residual(Box::new(Height { d, h }), &[line], Weight::Diagonal(vec![1.0 / 0.01]));
//! }
//! let solution = solve(&mut problem, &Options::default()).unwrap();
//! let [a, b] = [problem.values(line)[0], problem.values(line)[1]];
//! assert!((a - 10.0).abs() < 0.02 && (b - 2.0).abs() < 0.01);
//! let s = &solution.summary;
//! assert!(s.termination.converged() && s.redundancy == 3);
//! // σ0 = sqrt(vᵀPv / r); the cofactors give the standard deviations.
//! assert!(s.sigma0.unwrap() < 3.0);
//! let qxx = solution.cofactors.as_ref().unwrap().block(line);
//! assert!(qxx[(1, 1)] > 0.0);
//! ```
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
