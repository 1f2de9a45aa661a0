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
    #[error("residual block {residual:?}: {source}")]
    Evaluation {
        /// The residual block.
        residual: ResidualId,
        /// What its cost function reported.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A residual block couples two eliminated blocks: the Schur complement
    /// cannot handle it.
    #[error("residual block {residual:?} couples two eliminated blocks")]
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
    #[error("eliminated block {block:?} is undetermined")]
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
    /// An observation of a bipartite problem cannot be evaluated (its
    /// point on the camera's plane, or values not finite).
    #[error("observation {observation} cannot be evaluated {when}")]
    ObservationNotEvaluable {
        /// The caller's observation index.
        observation: usize,
        /// At the start or after an accepted step.
        when: &'static str,
    },
    /// An observation of a bipartite problem names a camera or point the
    /// problem does not have.
    #[error("observation {observation} refers to camera {camera} / point {point}, beyond the problem")]
    ObservationOutOfRange {
        /// The caller's observation index.
        observation: usize,
        /// Its camera.
        camera: usize,
        /// Its point.
        point: usize,
    },
    /// The cost became NaN or infinite.
    #[error("cost not finite at iteration {iteration}")]
    NonFiniteCost {
        /// The iteration.
        iteration: usize,
    },
}
