//! Errors of the engine. They name parameter blocks and residual blocks by
//! index; the layer above maps them to photos, points and parameters.

use crate::{BlockId, ResidualId};
use thiserror::Error;

/// One direction in which the normal equations are (numerically) singular:
/// the parameters it moves, as (block, tangent component, weight), largest
/// weight first.
#[derive(Debug, Clone, PartialEq)]
pub struct NullDirection {
    /// Involved parameters and their share of the direction (|weight| ≤ 1).
    pub parameters: Vec<(BlockId, usize, f64)>,
}

/// Why the engine could not produce a solution.
#[derive(Debug, Error)]
pub enum LsqError {
    /// A residual block's cost function failed (e.g. a point behind a photo).
    #[error("residual block {}: {source}", residual.0)]
    Evaluation {
        /// The residual block.
        residual: ResidualId,
        /// What its cost function reported.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A residual block couples two eliminated blocks: the Schur complement
    /// cannot handle it.
    #[error("residual block {} couples two eliminated blocks", residual.0)]
    TwoEliminatedBlocks {
        /// The residual block.
        residual: ResidualId,
    },
    /// The normal equations are singular: the unknowns are not determined
    /// by the observations. `directions` lists what cannot be separated.
    #[error("normal equations singular ({} undetermined direction(s))", directions.len())]
    RankDeficient {
        /// The null directions found.
        directions: Vec<NullDirection>,
    },
    /// An eliminated block (object point) is not determined by its
    /// observations alone (e.g. rays all parallel, a single ray).
    #[error("eliminated block {} is undetermined", block.0)]
    EliminatedBlockSingular {
        /// The block.
        block: BlockId,
    },
    /// The sparse linear algebra failed for a reason other than the matrix.
    #[error("linear algebra: {what}")]
    LinearAlgebra {
        /// What failed.
        what: String,
    },
    /// A residual block names a parameter block the problem does not have.
    #[error("residual block {} refers to parameter block {}, beyond the problem", residual.0, block.0)]
    UnknownBlock {
        /// The residual block.
        residual: ResidualId,
        /// The block it names.
        block: BlockId,
    },
    /// The eliminated blocks must all have one tangent size of at most 3
    /// (the Schur complement's point blocks).
    #[error("eliminated block {} has {size} unknowns, the others {expected} (at most 3)", block.0)]
    EliminatedBlockSizes {
        /// The block.
        block: BlockId,
        /// Its tangent size.
        size: usize,
        /// The size of the first eliminated block.
        expected: usize,
    },
    /// More than 2³² reduced or eliminated blocks.
    #[error("more than 2^32 parameter blocks")]
    TooLarge,
    /// The dense reference (full normal equations) is for small problems.
    #[error(
        "the dense normal equations of {unknowns} unknowns exceed the reference's limit of {limit}: use a Schur solver"
    )]
    TooLargeForDense {
        /// The problem's degrees of freedom.
        unknowns: usize,
        /// [`DENSE_NORMAL_LIMIT`](crate::DENSE_NORMAL_LIMIT).
        limit: usize,
    },
    /// A block's preparation failed (its values outside the model's domain).
    #[error("parameter block {}: {source}", block.0)]
    Preparation {
        /// The block.
        block: BlockId,
        /// What its preparation reported.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The cost became NaN or infinite.
    #[error("cost not finite at iteration {iteration}")]
    NonFiniteCost {
        /// The iteration.
        iteration: usize,
    },
}
