//! Bundle adjustment of a BAL problem on the one engine: camera blocks of
//! nine reduced unknowns (their rotation and right Jacobian prepared once
//! per evaluation), point blocks of three eliminated, residuals of two,
//! unit weights, Levenberg–Marquardt with Ceres' stopping rules. BAL has no
//! datum (seven gauge freedoms): the rank check is off, and the redundancy
//! counts the seven. `LinearSolver::DenseNormal` is the reference every
//! other solver is tested against.

use colinear_geometry::bal::{BalCamera, BalJacobians};
use colinear_geometry::{Matrix3, Vector3};
use colinear_lsq::{
    solve_with_datum_defect, BlockId, BlockValues, CostFunction, EvaluationError, LinearSolver, LsqError, Manifold,
    Options, Preparation, Problem, Summary, Weight,
};
use nalgebra::SMatrix;
use std::sync::Arc;

/// Gauge freedoms of a BAL problem: rotation, translation, scale.
pub const BAL_DATUM_DEFECT: usize = 7;

/// A camera's `R(ω)` and `J_r(ω)` (column-major), computed once per
/// evaluation for all its observations.
struct BalPreparation;

impl Preparation for BalPreparation {
    fn len(&self) -> usize {
        18
    }
    fn prepare(&self, v: &[f64], out: &mut [f64]) -> Result<(), EvaluationError> {
        let mut c = [0.0; 9];
        c.copy_from_slice(v);
        let cam = BalCamera::new(&c);
        out[..9].copy_from_slice(cam.cam_from_object.as_slice());
        out[9..].copy_from_slice(cam.right_jacobian.as_slice());
        Ok(())
    }
}

/// The point lies in the camera's plane (or values are not finite).
#[derive(Debug)]
struct NotProjectable;

impl std::fmt::Display for NotProjectable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("the point does not project (P.z = 0 or not finite)")
    }
}

impl std::error::Error for NotProjectable {}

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
        blocks: &[BlockValues<'_>],
        residuals: &mut [f64],
        jacobians: &mut [Option<&mut [f64]>],
    ) -> Result<(), EvaluationError> {
        let (c, q) = (blocks[0], blocks[1].values);
        let want = jacobians.iter().any(|j| j.is_some());
        let cam = BalCamera {
            cam_from_object: Matrix3::from_column_slice(&c.prepared[..9]),
            // J_r(ω) enters the Jacobians only.
            right_jacobian: if want {
                Matrix3::from_column_slice(&c.prepared[9..18])
            } else {
                Matrix3::zeros()
            },
            translation: Vector3::new(c.values[3], c.values[4], c.values[5]),
            f: c.values[6],
            k1: c.values[7],
            k2: c.values[8],
        };
        let point = Vector3::new(q[0], q[1], q[2]);
        let not_projectable = || Box::new(NotProjectable) as EvaluationError;
        if !want {
            let (uv, _) = cam.project(&point, None).ok_or_else(not_projectable)?;
            residuals[0] = uv.x - self.uv[0];
            residuals[1] = uv.y - self.uv[1];
            return Ok(());
        }
        let mut j = BalJacobians {
            d_uv_d_camera: SMatrix::zeros(),
            d_uv_d_point: SMatrix::zeros(),
        };
        let (uv, _) = cam.project(&point, Some(&mut j)).ok_or_else(not_projectable)?;
        residuals[0] = uv.x - self.uv[0];
        residuals[1] = uv.y - self.uv[1];
        // Row-major 2 × 9 and 2 × 3 from nalgebra's column-major blocks.
        if let Some(m) = jacobians[0].as_deref_mut() {
            for (k, col) in j.d_uv_d_camera.column_iter().enumerate() {
                m[k] = col[0];
                m[9 + k] = col[1];
            }
        }
        if let Some(m) = jacobians[1].as_deref_mut() {
            for (k, col) in j.d_uv_d_point.column_iter().enumerate() {
                m[k] = col[0];
                m[3 + k] = col[1];
            }
        }
        Ok(())
    }
}

/// Why a BAL adjustment or covariance has no result.
#[derive(Debug, thiserror::Error)]
pub enum BalError {
    /// The minimal-constraint datum holds camera 0 and one translation of camera 1.
    #[error("a BAL covariance needs two cameras for its datum")]
    TooFewCameras,
    /// An observation cannot be evaluated at the start or after a step
    /// (its point in the camera's plane, values not finite).
    #[error("observation {observation} (0-based, in file order) cannot be evaluated: {source}")]
    NotEvaluable {
        /// The caller's observation index.
        observation: usize,
        /// Why.
        source: EvaluationError,
    },
    /// The engine failed (a rank defect beyond the datum, a cost that
    /// overflows).
    #[error(transparent)]
    Engine(#[from] LsqError),
}

/// The result of a BAL adjustment.
pub struct BalSolution {
    /// The engine's summary (vᵀPv = 2 × Ceres' cost).
    pub summary: Summary,
    /// Adjusted cameras.
    pub cameras: Vec<[f64; 9]>,
    /// Adjusted points.
    pub points: Vec<[f64; 3]>,
    /// Observations whose point lies behind its camera at the start.
    pub behind_at_start: usize,
    /// Of those, how many were dropped (see [`BehindCamera`]).
    pub dropped: usize,
    /// Per residual of the adjustment: the caller's observation index.
    pub observation_of_residual: Vec<usize>,
}

/// What to do with observations whose point lies behind the camera at the
/// start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BehindCamera {
    /// Keep them, as Ceres' BAL example does (its cost function projects
    /// them all the same).
    #[default]
    Keep,
    /// Leave them out of the adjustment.
    Drop,
}

/// Ceres' default options: function tolerance 1e-6, gradient 1e-10,
/// parameter 1e-8, initial trust region 1e4; no rank check (the gauge
/// freedoms are the problem's), no covariance.
pub fn bal_options(max_iterations: usize, solver: LinearSolver) -> Options {
    Options {
        max_iterations,
        function_tolerance: 1e-6,
        parameter_tolerance: 1e-8,
        gradient_tolerance: 1e-10,
        initial_trust_region_radius: 1e4,
        linear_solver: solver,
        check_rank: false,
        compute_covariance: false,
        ..Options::default()
    }
}

/// Counts the observations whose point lies behind its camera.
fn behind(cameras: &[[f64; 9]], points: &[[f64; 3]], observations: &[(usize, usize, f64, f64)]) -> Vec<bool> {
    // Each camera's rotation once, not once per observation.
    let prepared: Vec<BalCamera> = cameras.iter().map(BalCamera::new).collect();
    observations
        .iter()
        .map(|&(c, q, _, _)| {
            prepared[c]
                .project(&Vector3::from(points[q]), None)
                .is_some_and(|(_, b)| b)
        })
        .collect()
}

/// The indices of the observations the adjustment uses, and how many lie
/// behind their camera at these values.
fn kept_observations(
    cameras: &[[f64; 9]],
    points: &[[f64; 3]],
    observations: &[(usize, usize, f64, f64)],
    behind_camera: BehindCamera,
) -> (Vec<usize>, usize) {
    let flags = behind(cameras, points, observations);
    let count = flags.iter().filter(|&&b| b).count();
    let mut kept: Vec<usize> = (0..observations.len())
        .filter(|&i| behind_camera == BehindCamera::Keep || !flags[i])
        .collect();
    kept.sort_by_key(|&i| observations[i].1);
    (kept, count)
}

/// The engine problem of the observations `kept`: a camera block each
/// (its parameters `held` fixed), a point block for every point observed.
fn problem(
    cameras: &[[f64; 9]],
    points: &[[f64; 3]],
    observations: &[(usize, usize, f64, f64)],
    kept: &[usize],
    held: &[(usize, usize)],
) -> (Problem, Vec<BlockId>, Vec<Option<BlockId>>) {
    let mut p = Problem::new();
    let preparation: Arc<dyn Preparation> = Arc::new(BalPreparation);
    let cams: Vec<BlockId> = cameras
        .iter()
        .enumerate()
        .map(|(j, c)| {
            let fixed: Vec<bool> = (0..9).map(|k| held.contains(&(j, k))).collect();
            let b = p.add_block(c, Manifold::Euclidean { fixed }, false);
            p.set_preparation(b, preparation.clone());
            b
        })
        .collect();
    let mut observed = vec![false; points.len()];
    for &i in kept {
        observed[observations[i].1] = true;
    }
    let pts: Vec<Option<BlockId>> = points
        .iter()
        .zip(&observed)
        .map(|(x, &o)| o.then(|| p.add_block(x, Manifold::euclidean(3), true)))
        .collect();
    for &i in kept {
        let (c, q, u, v) = observations[i];
        if let Some(qb) = pts[q] {
            p.add_residual(Box::new(BalCost { uv: [u, v] }), &[cams[c], qb], Weight::Identity);
        }
    }
    (p, cams, pts)
}

/// Covariance blocks of an adjusted BAL problem (σ0² × cofactors) in the
/// minimal-constraint datum of [`bal_datum`].
#[derive(Debug, Clone)]
pub struct BalCovariance {
    /// The held parameters: (camera, parameter index 0..9).
    pub datum: Vec<(usize, usize)>,
    /// σ0² used (1 when the redundancy is zero).
    pub sigma0_squared: f64,
    /// Per camera, 9 × 9 over (ω, t, f, k1, k2); zero for held parameters.
    pub cameras: Vec<SMatrix<f64, 9, 9>>,
    /// Per point, 3 × 3; `None` for a point seen by fewer than two
    /// observations (one ray does not determine it; its observation then
    /// says nothing about the cameras either and is left out).
    pub points: Vec<Option<SMatrix<f64, 3, 3>>>,
}

/// The minimal constraints that fix BAL's seven gauge freedoms: camera 0's
/// pose (ω, t: six) and the translation component of camera 1 that a change
/// of scale moves most (with camera 0 held, a scale s moves t₁ by
/// (s − 1)(t₁ − R₁R₀ᵀt₀)). Needs two cameras.
pub fn bal_datum(cameras: &[[f64; 9]]) -> Option<Vec<(usize, usize)>> {
    let (c0, c1) = (cameras.first()?, cameras.get(1)?);
    let r = |c: &[f64; 9]| BalCamera::new(c).cam_from_object;
    let t = |c: &[f64; 9]| Vector3::new(c[3], c[4], c[5]);
    let d = t(c1) - r(c1) * r(c0).transpose() * t(c0);
    let k = d.iamax();
    let mut datum: Vec<(usize, usize)> = (0..6).map(|k| (0, k)).collect();
    datum.push((1, 3 + k));
    Some(datum)
}

/// Covariance blocks at an adjusted solution (`cameras`, `points`, the
/// observations and the behind-camera choice of the adjustment), in the
/// datum of [`bal_datum`], scaled by `sigma0²` (1 when `None`).
pub fn bal_covariance(
    cameras: &[[f64; 9]],
    points: &[[f64; 3]],
    observations: &[(usize, usize, f64, f64)],
    behind_camera: BehindCamera,
    sigma0: Option<f64>,
) -> Result<BalCovariance, BalError> {
    let datum = bal_datum(cameras).ok_or(BalError::TooFewCameras)?;
    let (kept, _) = kept_observations(cameras, points, observations, behind_camera);
    let mut seen = vec![0usize; points.len()];
    for &i in &kept {
        seen[observations[i].1] += 1;
    }
    let used: Vec<usize> = kept.into_iter().filter(|&i| seen[observations[i].1] >= 2).collect();
    let (mut p, cams, pts) = problem(cameras, points, observations, &used, &datum);
    // The cofactors at these values: no iteration.
    let options = Options {
        max_iterations: 0,
        check_rank: false,
        compute_covariance: true,
        linear_solver: LinearSolver::Auto,
        ..Options::default()
    };
    let sol = solve_with_datum_defect(&mut p, &options, 0)?;
    let q = sol
        .cofactors
        .ok_or(LsqError::RankDeficient { directions: Vec::new() })?;
    let s2 = sigma0.map_or(1.0, |s| s * s);
    let fixed = |m: nalgebra::DMatrix<f64>, n: usize| {
        SMatrix::<f64, 9, 9>::from_fn(|r, c| if r < n && c < n { m[(r, c)] * s2 } else { 0.0 })
    };
    Ok(BalCovariance {
        datum,
        sigma0_squared: s2,
        cameras: cams.iter().map(|&b| fixed(q.block(b), 9)).collect(),
        points: pts
            .iter()
            .map(|b| {
                b.map(|b| {
                    let m = q.block(b);
                    SMatrix::<f64, 3, 3>::from_fn(|r, c| m[(r, c)] * s2)
                })
            })
            .collect(),
    })
}

/// Adjusts a BAL problem on the engine (the solver as `options` says;
/// `LinearSolver::DenseNormal` is the reference). Observation indices must
/// be in range (the reader checks them).
pub fn adjust_bal(
    cameras: &[[f64; 9]],
    points: &[[f64; 3]],
    observations: &[(usize, usize, f64, f64)],
    behind_camera: BehindCamera,
    options: &Options,
) -> Result<BalSolution, BalError> {
    let (kept, behind_at_start) = kept_observations(cameras, points, observations, behind_camera);
    let (mut p, cams, pts) = problem(cameras, points, observations, &kept, &[]);
    // Residuals were added in the order of `kept` (unobserved points have none).
    let observation_of_residual: Vec<usize> = kept
        .iter()
        .copied()
        .filter(|&i| pts[observations[i].1].is_some())
        .collect();
    let summary = match solve_with_datum_defect(&mut p, options, BAL_DATUM_DEFECT) {
        Ok(s) => s.summary,
        Err(LsqError::Evaluation { residual, source }) => {
            return Err(BalError::NotEvaluable {
                observation: observation_of_residual.get(residual.0).copied().unwrap_or(residual.0),
                source,
            })
        }
        Err(e) => return Err(e.into()),
    };
    let mut out_c = cameras.to_vec();
    for (o, &b) in out_c.iter_mut().zip(&cams) {
        o.copy_from_slice(p.values(b));
    }
    let mut out_p = points.to_vec();
    for (o, b) in out_p.iter_mut().zip(&pts) {
        if let Some(b) = b {
            o.copy_from_slice(p.values(*b));
        }
    }
    Ok(BalSolution {
        summary,
        cameras: out_c,
        points: out_p,
        behind_at_start,
        dropped: observations.len() - kept.len(),
        observation_of_residual,
    })
}
