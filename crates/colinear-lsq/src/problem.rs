//! A least-squares problem: parameter blocks and residual blocks.
//!
//! The values of all parameter blocks live in one flat array (a trial step
//! is one copy), and the residual blocks' parameter lists in another, so
//! that a problem of a million observations costs a few allocations per
//! observation at most (its cost function), not a dozen.

use crate::Manifold;
use std::sync::Arc;

/// Index of a parameter block in its [`Problem`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BlockId(pub usize);

/// Index of a residual block in its [`Problem`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ResidualId(pub usize);

/// What a cost function reports when it cannot be evaluated (a point
/// behind the camera, values outside the model's domain).
pub type EvaluationError = Box<dyn std::error::Error + Send + Sync>;

/// One parameter block as a cost function sees it: its ambient values and
/// what its [`Preparation`] computed from them (empty without one).
#[derive(Debug, Clone, Copy)]
pub struct BlockValues<'a> {
    /// Ambient values.
    pub values: &'a [f64],
    /// The block's prepared quantities (e.g. a rotation matrix and its
    /// derivatives), computed once per evaluation of the problem.
    pub prepared: &'a [f64],
}

/// A residual function `r(x₁, …, x_k) = f(x) − observation`.
///
/// The engine whitens r with the block's square-root information and
/// chains the Jacobians through each block's [`Manifold`].
pub trait CostFunction: Send + Sync {
    /// Number of residual components m.
    fn num_residuals(&self) -> usize;

    /// Evaluates r (length m) at the blocks' values (one per parameter
    /// block of the residual, in order) and, where `jacobians[i]` is given,
    /// `∂r/∂xᵢ` row-major (m × ambient size of block i).
    fn evaluate(
        &self,
        blocks: &[BlockValues<'_>],
        residuals: &mut [f64],
        jacobians: &mut [Option<&mut [f64]>],
    ) -> Result<(), EvaluationError>;
}

/// Quantities derived from a parameter block's values that many residuals
/// share: computed once per evaluation of the problem and handed to every
/// cost function of the block ([`BlockValues::prepared`]) — a camera's
/// rotation matrix and its derivatives, instead of the trigonometry once
/// per observation.
pub trait Preparation: Send + Sync {
    /// Number of prepared values.
    fn len(&self) -> usize;
    /// Whether there is nothing to prepare.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Computes the prepared values of `values` into `out` (length [`len`](Self::len)).
    fn prepare(&self, values: &[f64], out: &mut [f64]) -> Result<(), EvaluationError>;
}

/// The square root `L` of a residual block's weight matrix, `Lᵀ L = P`
/// (the inverse covariance of its observations).
#[derive(Debug, Clone, PartialEq)]
pub enum Weight {
    /// Unit weight: `L = I`.
    Identity,
    /// `L = diag(l)` (e.g. `1/σᵢ`).
    Diagonal(Vec<f64>),
    /// A full m × m `L`, row-major.
    Full(Vec<f64>),
}

/// How a residual's weight is stored (flat, offsets into one array).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum WeightKind {
    Identity,
    Diagonal,
    Full,
}

/// Parameter blocks and residual blocks.
#[derive(Default)]
pub struct Problem {
    pub(crate) values: Vec<f64>,
    /// Per block: start in `values` (one more entry: the end).
    pub(crate) value_start: Vec<usize>,
    pub(crate) manifolds: Vec<Manifold>,
    pub(crate) eliminate: Vec<bool>,
    pub(crate) preparations: Vec<Option<Arc<dyn Preparation>>>,
    pub(crate) costs: Vec<Box<dyn CostFunction>>,
    /// Per residual: its blocks are `residual_blocks[residual_start[r]..residual_start[r+1]]`.
    pub(crate) residual_start: Vec<usize>,
    pub(crate) residual_blocks: Vec<BlockId>,
    pub(crate) weight_kind: Vec<WeightKind>,
    /// Per residual: start of its weight values in `weights`.
    pub(crate) weight_start: Vec<usize>,
    pub(crate) weights: Vec<f64>,
    /// Residual components in all.
    pub(crate) observations: usize,
}

impl Problem {
    /// An empty problem.
    pub fn new() -> Self {
        Problem {
            value_start: vec![0],
            residual_start: vec![0],
            ..Default::default()
        }
    }

    /// Adds a parameter block with its ambient `values`, update rule and
    /// whether the Schur complement eliminates it (object points), and
    /// returns its id.
    pub fn add_block(&mut self, values: &[f64], manifold: Manifold, eliminate: bool) -> BlockId {
        debug_assert_eq!(values.len(), manifold.ambient());
        if self.value_start.is_empty() {
            self.value_start.push(0);
        }
        self.values.extend_from_slice(values);
        self.value_start.push(self.values.len());
        self.manifolds.push(manifold);
        self.eliminate.push(eliminate);
        self.preparations.push(None);
        BlockId(self.manifolds.len() - 1)
    }

    /// Gives a block a [`Preparation`] (shared by all its residuals).
    pub fn set_preparation(&mut self, block: BlockId, preparation: Arc<dyn Preparation>) {
        self.preparations[block.0] = Some(preparation);
    }

    /// Adds a residual block over `blocks` (in the order its cost function
    /// expects) with the square root of its weight, and returns its id.
    pub fn add_residual(&mut self, cost: Box<dyn CostFunction>, blocks: &[BlockId], weight: Weight) -> ResidualId {
        if self.residual_start.is_empty() {
            self.residual_start.push(0);
        }
        let m = cost.num_residuals();
        self.observations += m;
        self.residual_blocks.extend_from_slice(blocks);
        self.residual_start.push(self.residual_blocks.len());
        self.weight_start.push(self.weights.len());
        let kind = match weight {
            Weight::Identity => WeightKind::Identity,
            Weight::Diagonal(d) => {
                debug_assert_eq!(d.len(), m);
                self.weights.extend(d);
                WeightKind::Diagonal
            }
            Weight::Full(l) => {
                debug_assert_eq!(l.len(), m * m);
                self.weights.extend(l);
                WeightKind::Full
            }
        };
        self.weight_kind.push(kind);
        self.costs.push(cost);
        ResidualId(self.costs.len() - 1)
    }

    /// Number of parameter blocks.
    pub fn num_blocks(&self) -> usize {
        self.manifolds.len()
    }

    /// Number of residual blocks.
    pub fn num_residual_blocks(&self) -> usize {
        self.costs.len()
    }

    /// Current ambient values of a block.
    pub fn values(&self, id: BlockId) -> &[f64] {
        &self.values[self.value_start[id.0]..self.value_start[id.0 + 1]]
    }

    /// The update rule of a block.
    pub fn manifold(&self, id: BlockId) -> &Manifold {
        &self.manifolds[id.0]
    }

    /// Is the block eliminated by the Schur complement?
    pub fn is_eliminated(&self, id: BlockId) -> bool {
        self.eliminate[id.0]
    }

    /// The parameter blocks of a residual block.
    pub fn residual_blocks(&self, id: ResidualId) -> &[BlockId] {
        &self.residual_blocks[self.residual_start[id.0]..self.residual_start[id.0 + 1]]
    }

    /// Number of components of a residual block.
    pub fn residual_len(&self, id: ResidualId) -> usize {
        self.costs[id.0].num_residuals()
    }

    /// Number of observations n (residual components).
    pub fn num_observations(&self) -> usize {
        self.observations
    }

    /// Number of unknowns u as the chapter counts them.
    pub fn num_unknowns(&self) -> usize {
        self.manifolds.iter().map(|m| m.unknowns()).sum()
    }

    /// Number of conditions between unknowns (unit quaternions).
    pub fn num_conditions(&self) -> usize {
        self.manifolds.iter().map(|m| m.conditions()).sum()
    }

    /// Redundancy `r = n − u + conditions`.
    pub fn redundancy(&self) -> i64 {
        self.num_observations() as i64 - self.num_unknowns() as i64 + self.num_conditions() as i64
    }

    /// Is residual r's weight the identity?
    #[inline]
    pub(crate) fn has_identity_weight(&self, r: usize) -> bool {
        self.weight_kind[r] == WeightKind::Identity
    }

    /// `data ← L data` for residual r's `L`, `data` row-major m × cols (a
    /// residual vector: cols = 1; a Jacobian: cols = its columns).
    pub(crate) fn whiten(&self, r: usize, m: usize, data: &mut [f64], cols: usize) {
        let w = &self.weights[self.weight_start[r]..];
        match self.weight_kind[r] {
            WeightKind::Identity => {}
            WeightKind::Diagonal => {
                for i in 0..m {
                    for v in &mut data[i * cols..(i + 1) * cols] {
                        *v *= w[i];
                    }
                }
            }
            WeightKind::Full => {
                let mut column = vec![0.0; m];
                for j in 0..cols {
                    for (i, c) in column.iter_mut().enumerate() {
                        *c = (0..m).map(|k| w[i * m + k] * data[k * cols + j]).sum();
                    }
                    for (i, c) in column.iter().enumerate() {
                        data[i * cols + j] = *c;
                    }
                }
            }
        }
    }

    /// `L⁻¹ y` of residual r (the residual in the observation's units from
    /// a whitened one); `None` when L is singular.
    pub(crate) fn unwhiten(&self, r: usize, y: &[f64], out: &mut [f64]) -> Option<()> {
        let m = y.len();
        let w = &self.weights[self.weight_start[r]..];
        match self.weight_kind[r] {
            WeightKind::Identity => out.copy_from_slice(y),
            WeightKind::Diagonal => {
                for i in 0..m {
                    if w[i] == 0.0 {
                        return None;
                    }
                    out[i] = y[i] / w[i];
                }
            }
            WeightKind::Full => {
                let l = nalgebra::DMatrix::from_row_slice(m, m, &w[..m * m]);
                let x = l.lu().solve(&nalgebra::DVector::from_column_slice(y))?;
                out.copy_from_slice(x.as_slice());
            }
        }
        Some(())
    }
}
