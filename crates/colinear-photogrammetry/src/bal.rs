//! Bundle adjustment of a BAL problem on the same engine as every other
//! adjustment: camera blocks of nine (reduced), point blocks of three
//! (eliminated by the Schur complement), unit weights, Levenberg–Marquardt.
//! BAL has no datum (seven gauge freedoms), so λ stays positive.

use colinear_geometry::bal::{bal_project, BalJacobians};
use colinear_geometry::Vector3;
use colinear_lsq::{solve, CostFunction, LinearSolver, LsqError, Manifold, Options, Problem, Summary};
use nalgebra::{DMatrix, SMatrix};

/// One BAL observation: `project(camera, point) − (u, v)`.
struct BalCost {
    uv: [f64; 2],
}

impl CostFunction for BalCost {
    fn num_residuals(&self) -> usize {
        2
    }
    fn evaluate(
        &self,
        params: &[&[f64]],
        residuals: &mut [f64],
        jacobians: &mut [Option<&mut DMatrix<f64>>],
    ) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        let mut cam = [0.0; 9];
        cam.copy_from_slice(params[0]);
        let point = Vector3::new(params[1][0], params[1][1], params[1][2]);
        let want = jacobians.iter().any(|j| j.is_some());
        let mut j = BalJacobians {
            d_uv_d_camera: SMatrix::zeros(),
            d_uv_d_point: SMatrix::zeros(),
        };
        let (uv, _) = bal_project(&cam, &point, want.then_some(&mut j))?;
        residuals[0] = uv.x - self.uv[0];
        residuals[1] = uv.y - self.uv[1];
        if let Some(m) = jacobians[0].as_deref_mut() {
            m.copy_from(&j.d_uv_d_camera);
        }
        if let Some(m) = jacobians[1].as_deref_mut() {
            m.copy_from(&j.d_uv_d_point);
        }
        Ok(())
    }
}

/// The result of a BAL adjustment.
pub struct BalSolution {
    /// The engine's summary (vᵀPv = 2 × Ceres' cost).
    pub summary: Summary,
    /// Adjusted cameras.
    pub cameras: Vec<[f64; 9]>,
    /// Adjusted points.
    pub points: Vec<[f64; 3]>,
    /// Observations whose point lies behind its camera at the start (kept,
    /// as Ceres keeps them).
    pub behind_at_start: usize,
}

/// Options close to Ceres' defaults: function tolerance 1e-6, up to 100
/// iterations, initial λ 1e-4 (trust region 1e4), λ never below 1e-16.
pub fn bal_options(max_iterations: usize, solver: LinearSolver) -> Options {
    Options {
        max_iterations,
        function_tolerance: 1e-6,
        parameter_tolerance: 1e-8,
        initial_lambda: 1e-4,
        min_lambda: 1e-16,
        linear_solver: solver,
        compute_covariance: false,
        ..Options::default()
    }
}

/// Adjusts a BAL problem.
pub fn adjust_bal(
    cameras: &[[f64; 9]],
    points: &[[f64; 3]],
    observations: &[(usize, usize, f64, f64)],
    options: &Options,
) -> Result<BalSolution, LsqError> {
    let mut p = Problem::new();
    let cams: Vec<_> = cameras
        .iter()
        .map(|c| p.add_block(c.to_vec(), Manifold::euclidean(9), false))
        .collect();
    let pts: Vec<_> = points
        .iter()
        .map(|x| p.add_block(x.to_vec(), Manifold::euclidean(3), true))
        .collect();
    let mut behind = 0;
    for &(c, q, u, v) in observations {
        if let Ok((_, b)) = bal_project(&cameras[c], &Vector3::from(points[q]), None) {
            behind += usize::from(b);
        }
        p.add_residual(
            Box::new(BalCost { uv: [u, v] }),
            vec![cams[c], pts[q]],
            DMatrix::identity(2, 2),
        );
    }
    let sol = solve(&mut p, options)?;
    let get = |b: colinear_lsq::BlockId| p.values(b).to_vec();
    Ok(BalSolution {
        summary: sol.summary,
        cameras: cams.iter().map(|&b| get(b).try_into().unwrap_or([0.0; 9])).collect(),
        points: pts.iter().map(|&b| get(b).try_into().unwrap_or([0.0; 3])).collect(),
        behind_at_start: behind,
    })
}
