//! A least-squares problem: parameter blocks and residual blocks.

use crate::Manifold;
use nalgebra::DMatrix;

/// Index of a parameter block in its [`Problem`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BlockId(pub usize);

/// Index of a residual block in its [`Problem`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ResidualId(pub usize);

/// A residual function `r(x₁, …, x_k) = f(x) − observation`.
///
/// The engine whitens r with the block's square-root information and
/// chains the Jacobians through each block's [`Manifold`].
pub trait CostFunction: Send + Sync {
    /// Number of residual components m.
    fn num_residuals(&self) -> usize;

    /// Evaluates r (length m) at the ambient values `params` (one slice per
    /// parameter block of the residual, in order) and, where
    /// `jacobians[i]` is given, `∂r/∂xᵢ` (m × ambient size of block i).
    fn evaluate(
        &self,
        params: &[&[f64]],
        residuals: &mut [f64],
        jacobians: &mut [Option<&mut DMatrix<f64>>],
    ) -> Result<(), Box<dyn std::error::Error + Send + Sync>>;
}

/// A block of parameters: values, update rule, and whether the Schur
/// complement eliminates it (object points).
#[derive(Debug, Clone)]
pub struct ParameterBlock {
    /// Ambient values.
    pub values: Vec<f64>,
    /// Update rule and fixed components.
    pub manifold: Manifold,
    /// Eliminated by the Schur complement (small, only coupled to
    /// non-eliminated blocks through residuals)?
    pub eliminate: bool,
}

/// A residual block: a cost function over some parameter blocks and the
/// square root of its weight matrix (`Lᵀ L = P`, m × m).
pub struct ResidualBlock {
    /// The residual function.
    pub cost: Box<dyn CostFunction>,
    /// Its parameter blocks, in the order the cost function expects.
    pub blocks: Vec<BlockId>,
    /// `L` with `Lᵀ L = P` (the inverse covariance of the observations).
    pub sqrt_information: DMatrix<f64>,
}

/// Parameter blocks and residual blocks.
#[derive(Default)]
pub struct Problem {
    pub(crate) blocks: Vec<ParameterBlock>,
    pub(crate) residuals: Vec<ResidualBlock>,
}

impl Problem {
    /// An empty problem.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a parameter block and returns its id.
    pub fn add_block(&mut self, values: Vec<f64>, manifold: Manifold, eliminate: bool) -> BlockId {
        debug_assert_eq!(values.len(), manifold.ambient());
        self.blocks.push(ParameterBlock {
            values,
            manifold,
            eliminate,
        });
        BlockId(self.blocks.len() - 1)
    }

    /// Adds a residual block and returns its id.
    pub fn add_residual(
        &mut self,
        cost: Box<dyn CostFunction>,
        blocks: Vec<BlockId>,
        sqrt_information: DMatrix<f64>,
    ) -> ResidualId {
        self.residuals.push(ResidualBlock {
            cost,
            blocks,
            sqrt_information,
        });
        ResidualId(self.residuals.len() - 1)
    }

    /// The parameter blocks.
    pub fn blocks(&self) -> &[ParameterBlock] {
        &self.blocks
    }

    /// Current values of a block.
    pub fn values(&self, id: BlockId) -> &[f64] {
        &self.blocks[id.0].values
    }

    /// The residual blocks.
    pub fn residual_blocks(&self) -> &[ResidualBlock] {
        &self.residuals
    }

    /// Number of observations n (residual components).
    pub fn num_observations(&self) -> usize {
        self.residuals.iter().map(|r| r.cost.num_residuals()).sum()
    }

    /// Number of unknowns u as the chapter counts them.
    pub fn num_unknowns(&self) -> usize {
        self.blocks.iter().map(|b| b.manifold.unknowns()).sum()
    }

    /// Number of conditions between unknowns (unit quaternions).
    pub fn num_conditions(&self) -> usize {
        self.blocks.iter().map(|b| b.manifold.conditions()).sum()
    }

    /// Redundancy `r = n − u + conditions`.
    pub fn redundancy(&self) -> i64 {
        self.num_observations() as i64 - self.num_unknowns() as i64 + self.num_conditions() as i64
    }
}
