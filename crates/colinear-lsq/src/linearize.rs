//! Evaluation of every residual block at the current values: whitened
//! residuals `L r` and whitened tangent Jacobians `L (∂r/∂x) (∂x/∂δ)`.

use crate::{LsqError, Problem, ResidualId};
use nalgebra::{DMatrix, DVector};

/// Where each block's increments live in the normal equations.
#[derive(Debug, Clone)]
pub(crate) struct Layout {
    /// Per block: offset in the reduced (non-eliminated) vector.
    pub reduced_offset: Vec<Option<usize>>,
    /// Per block: index among the eliminated blocks.
    pub elim_index: Vec<Option<usize>>,
    /// The eliminated blocks, in order.
    pub elim_blocks: Vec<usize>,
    /// Per block: tangent size.
    pub tangent: Vec<usize>,
    /// Size of the reduced system.
    pub nr: usize,
    /// Per reduced tangent component: (block, component).
    pub reduced_params: Vec<(usize, usize)>,
}

impl Layout {
    pub fn new(problem: &Problem) -> Layout {
        let n = problem.blocks.len();
        let mut reduced_offset = vec![None; n];
        let mut elim_index = vec![None; n];
        let mut elim_blocks = Vec::new();
        let mut tangent = vec![0; n];
        let mut reduced_params = Vec::new();
        let mut nr = 0;
        for (i, b) in problem.blocks.iter().enumerate() {
            let t = b.manifold.tangent();
            tangent[i] = t;
            if t == 0 {
                continue;
            }
            if b.eliminate {
                elim_index[i] = Some(elim_blocks.len());
                elim_blocks.push(i);
            } else {
                reduced_offset[i] = Some(nr);
                reduced_params.extend((0..t).map(|c| (i, c)));
                nr += t;
            }
        }
        Layout {
            reduced_offset,
            elim_index,
            elim_blocks,
            tangent,
            nr,
            reduced_params,
        }
    }
}

/// The linearised problem at the current values.
pub(crate) struct Linearization {
    /// Per residual block: `L r`.
    pub residuals: Vec<DVector<f64>>,
    /// Per residual block, per parameter block of it: whitened tangent
    /// Jacobian (None for blocks without free parameters).
    pub jacobians: Vec<Vec<Option<DMatrix<f64>>>>,
    /// `½ Σ |L r|²`.
    pub cost: f64,
}

/// Evaluates residuals (and, if `with_jacobians`, Jacobians), residual
/// blocks in parallel; the cost is summed in block order, so the result does
/// not depend on the number of threads.
pub(crate) fn linearize(problem: &Problem, layout: &Layout, with_jacobians: bool) -> Result<Linearization, LsqError> {
    use rayon::prelude::*;
    type Block = (DVector<f64>, Vec<Option<DMatrix<f64>>>);
    let blocks: Vec<Result<Block, LsqError>> = problem
        .residuals
        .par_iter()
        .enumerate()
        .map(|(ri, rb)| {
            let m = rb.cost.num_residuals();
            let params: Vec<&[f64]> = rb
                .blocks
                .iter()
                .map(|b| problem.blocks[b.0].values.as_slice())
                .collect();
            let mut r = vec![0.0; m];
            let mut amb: Vec<Option<DMatrix<f64>>> = rb
                .blocks
                .iter()
                .map(|b| {
                    (with_jacobians && layout.tangent[b.0] > 0)
                        .then(|| DMatrix::zeros(m, problem.blocks[b.0].manifold.ambient()))
                })
                .collect();
            {
                let mut refs: Vec<Option<&mut DMatrix<f64>>> = amb.iter_mut().map(|j| j.as_mut()).collect();
                rb.cost
                    .evaluate(&params, &mut r, &mut refs)
                    .map_err(|source| LsqError::Evaluation {
                        residual: ResidualId(ri),
                        source,
                    })?;
            }
            let identity_weight = rb.sqrt_information.is_identity(0.0);
            let rv = DVector::from_vec(r);
            let rw = if identity_weight { rv } else { &rb.sqrt_information * rv };
            let jw = amb
                .into_iter()
                .zip(&rb.blocks)
                .map(|(j, b)| {
                    j.map(|j| {
                        let blk = &problem.blocks[b.0];
                        let j = if identity_weight { j } else { &rb.sqrt_information * j };
                        if blk.manifold.is_identity() {
                            j
                        } else {
                            j * blk.manifold.plus_jacobian(&blk.values)
                        }
                    })
                })
                .collect();
            Ok((rw, jw))
        })
        .collect();
    let mut residuals = Vec::with_capacity(blocks.len());
    let mut jacobians = Vec::with_capacity(blocks.len());
    let mut cost = 0.0;
    for b in blocks {
        let (rw, jw) = b?;
        cost += 0.5 * rw.norm_squared();
        residuals.push(rw);
        jacobians.push(jw);
    }
    Ok(Linearization {
        residuals,
        jacobians,
        cost,
    })
}
