//! Bundle adjustment of a BAL problem. [`adjust_bal`] runs the engine's
//! fixed-size bipartite path (camera blocks of nine reduced, point blocks
//! of three eliminated, residuals of two, unit weights, Ceres'
//! Levenberg–Marquardt); [`adjust_bal_general`] runs the same problem
//! through the general dynamic-size path, the reference the fast path is
//! tested against. BAL has no datum (seven gauge freedoms): the damping
//! stays positive, and the redundancy counts the seven.

use colinear_geometry::bal::{bal_project, BalCamera, BalJacobians};
use colinear_geometry::Vector3;
use colinear_lsq::{
    solve, solve_bipartite, BipartiteReport, BipartiteStructure, CostFunction, LinearSolver, LsqError, Manifold,
    Options, PairCost, Problem, Summary,
};
use nalgebra::{DMatrix, SMatrix, SVector};

/// Gauge freedoms of a BAL problem: rotation, translation, scale.
pub const BAL_DATUM_DEFECT: usize = 7;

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

/// All observations of a BAL problem for the bipartite path.
struct BalObservations<'a> {
    observations: &'a [(usize, usize, f64, f64)],
}

impl PairCost<2, 9, 3> for BalObservations<'_> {
    type Camera = BalCamera;
    fn prepare(&self, camera: &[f64; 9]) -> BalCamera {
        BalCamera::new(camera)
    }
    #[inline]
    fn evaluate(
        &self,
        obs: usize,
        camera: &BalCamera,
        point: &[f64; 3],
        jacobians: Option<(&mut SMatrix<f64, 2, 9>, &mut SMatrix<f64, 2, 3>)>,
    ) -> Option<SVector<f64, 2>> {
        let (_, _, u, v) = self.observations[obs];
        let x = Vector3::new(point[0], point[1], point[2]);
        let r = match jacobians {
            Some((jc, jp)) => {
                let mut j = BalJacobians {
                    d_uv_d_camera: SMatrix::zeros(),
                    d_uv_d_point: SMatrix::zeros(),
                };
                let (uv, _) = camera.project(&x, Some(&mut j))?;
                *jc = j.d_uv_d_camera;
                *jp = j.d_uv_d_point;
                uv
            }
            None => camera.project(&x, None)?.0,
        };
        let res = SVector::<f64, 2>::new(r.x - u, r.y - v);
        (res.x.is_finite() && res.y.is_finite()).then_some(res)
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
    /// Observations whose point lies behind its camera at the start.
    pub behind_at_start: usize,
    /// Of those, how many were dropped (see [`BehindCamera`]).
    pub dropped: usize,
    /// The bipartite solver's report (empty for the general path).
    pub report: BipartiteReport,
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
/// parameter 1e-8, initial trust region 1e4 (λ = 1e-4); λ never below
/// 1e-16 on the general path.
pub fn bal_options(max_iterations: usize, solver: LinearSolver) -> Options {
    Options {
        max_iterations,
        function_tolerance: 1e-6,
        parameter_tolerance: 1e-8,
        gradient_tolerance: 1e-10,
        initial_lambda: 1e-4,
        min_lambda: 1e-16,
        linear_solver: solver,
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

/// The observations the adjustment uses, and how many lie behind their
/// camera at these values.
fn kept_observations(
    cameras: &[[f64; 9]],
    points: &[[f64; 3]],
    observations: &[(usize, usize, f64, f64)],
    behind_camera: BehindCamera,
) -> (Vec<(usize, usize, f64, f64)>, usize) {
    let flags = behind(cameras, points, observations);
    let count = flags.iter().filter(|&&b| b).count();
    let kept = match behind_camera {
        BehindCamera::Keep => observations.to_vec(),
        BehindCamera::Drop => observations
            .iter()
            .zip(&flags)
            .filter(|(_, &b)| !b)
            .map(|(o, _)| *o)
            .collect(),
    };
    (kept, count)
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
    let r = |c: &[f64; 9]| BalCamera::new(c).cam_from_world;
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
) -> Result<BalCovariance, LsqError> {
    let datum = bal_datum(cameras).ok_or(LsqError::LinearAlgebra {
        what: "a BAL covariance needs two cameras for its datum".into(),
    })?;
    let (kept, _) = kept_observations(cameras, points, observations, behind_camera);
    let mut seen = vec![0usize; points.len()];
    for &(_, q, _, _) in &kept {
        seen[q] += 1;
    }
    let used: Vec<(usize, usize, f64, f64)> = kept.into_iter().filter(|o| seen[o.1] >= 2).collect();
    let pairs: Vec<(usize, usize)> = used.iter().map(|&(c, q, _, _)| (c, q)).collect();
    let structure = BipartiteStructure::new(cameras.len(), points.len(), &pairs)?;
    let cost = BalObservations { observations: &used };
    let q = colinear_lsq::bipartite_covariance(&structure, &cost, cameras, points, &datum)?;
    let s2 = sigma0.map_or(1.0, |s| s * s);
    Ok(BalCovariance {
        datum,
        sigma0_squared: s2,
        cameras: q.cameras.iter().map(|m| m * s2).collect(),
        points: q.points.iter().map(|m| m.map(|m| m * s2)).collect(),
    })
}

/// Adjusts a BAL problem on the engine's fixed-size bipartite path.
/// Observation indices must be in range (the reader checks them).
pub fn adjust_bal(
    cameras: &[[f64; 9]],
    points: &[[f64; 3]],
    observations: &[(usize, usize, f64, f64)],
    behind_camera: BehindCamera,
    options: &Options,
) -> Result<BalSolution, LsqError> {
    let (kept, behind_at_start) = kept_observations(cameras, points, observations, behind_camera);
    let pairs: Vec<(usize, usize)> = kept.iter().map(|&(c, q, _, _)| (c, q)).collect();
    let structure = BipartiteStructure::new(cameras.len(), points.len(), &pairs)?;
    let mut cams = cameras.to_vec();
    let mut pts = points.to_vec();
    let cost = BalObservations { observations: &kept };
    let (summary, report) = solve_bipartite(&structure, &cost, &mut cams, &mut pts, BAL_DATUM_DEFECT, options)?;
    Ok(BalSolution {
        summary,
        cameras: cams,
        points: pts,
        behind_at_start,
        dropped: observations.len() - kept.len(),
        report,
    })
}

/// Adjusts a BAL problem on the general dynamic-size path (the reference).
pub fn adjust_bal_general(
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
    for &(c, q, u, v) in observations {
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
        behind_at_start: behind(cameras, points, observations).iter().filter(|&&b| b).count(),
        dropped: 0,
        report: BipartiteReport::default(),
    })
}
