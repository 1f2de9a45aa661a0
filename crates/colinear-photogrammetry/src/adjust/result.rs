//! What an adjustment returns: estimates with covariances, residuals with
//! their statistics, the global test, check-point differences.
//! Internal units: radians, object units (world frame), photo units.

use super::AdjustedRotation;
use super::{check::participation, AdjustmentSettings, Built, CheckReport, ResidualOwner};
use crate::{CameraId, ImageBlock, PhotoId, PointId, PointRole};
use colinear_geometry::CameraModelKind;
use colinear_geometry::{Vector2, Vector3};
use colinear_lsq::stats::{chi2_quantile, normal_quantile};
use colinear_lsq::{BlockId, Cofactors, ResidualId, Solution, Summary};
use nalgebra::DMatrix;

/// An adjusted photo.
#[derive(Debug, Clone)]
pub struct PhotoResult {
    /// Its id.
    pub id: PhotoId,
    /// Projection centre (world frame).
    pub centre_in_object: Vector3,
    /// Rotation parameters of the adjustment's kind (radians for angles).
    pub rotation: Vec<f64>,
    /// Covariance of `[X0, Y0, Z0, rotation…]` (σ0²·Qxx; zero rows for fixed).
    pub covariance: DMatrix<f64>,
}

impl PhotoResult {
    /// Standard deviations of `[X0, Y0, Z0, rotation…]`.
    pub fn std(&self) -> Vec<f64> {
        (0..self.covariance.nrows())
            .map(|i| self.covariance[(i, i)].max(0.0).sqrt())
            .collect()
    }

    /// Correlation matrix of `[X0, Y0, Z0, rotation…]` (0 for fixed components).
    pub fn correlation(&self) -> DMatrix<f64> {
        correlation(&self.covariance)
    }
}

/// Correlations of a covariance matrix; 0 where a variance is 0 (fixed).
pub fn correlation(c: &DMatrix<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(c.nrows(), c.ncols(), |i, j| {
        let d = (c[(i, i)] * c[(j, j)]).sqrt();
        if d > 0.0 {
            c[(i, j)] / d
        } else {
            0.0
        }
    })
}

/// An adjusted camera.
#[derive(Debug, Clone)]
pub struct CameraResult {
    /// Its id.
    pub id: CameraId,
    /// Its model, which names the values.
    pub model: CameraModelKind,
    /// The values in the order of the model's parameter names.
    pub values: Vec<f64>,
    /// Which of them were unknowns.
    pub estimated: Vec<bool>,
    /// Their covariance (n × n, zero rows for fixed).
    pub covariance: DMatrix<f64>,
}

/// An adjusted object point.
#[derive(Debug, Clone)]
pub struct PointResult {
    /// Its id.
    pub id: PointId,
    /// Its role.
    pub role: PointRole,
    /// Adjusted coordinates (world frame).
    pub point_in_object: Vector3,
    /// Covariance (3 × 3; zero for fixed control).
    pub covariance: DMatrix<f64>,
    /// Check points: adjusted minus known coordinates.
    pub check_difference: Option<Vector3>,
    /// Number of photos measuring it.
    pub rays: usize,
}

/// The RMSE per axis of the check points' differences; None without
/// check points.
pub fn check_rmse(points: &[PointResult]) -> Option<Vector3> {
    rms_per_axis(points.iter().filter_map(|p| p.check_difference))
}

/// Per-axis RMS of differences; None for none.
pub fn rms_per_axis(diffs: impl Iterator<Item = Vector3>) -> Option<Vector3> {
    let diffs: Vec<Vector3> = diffs.collect();
    (!diffs.is_empty())
        .then(|| (diffs.iter().map(|d| d.component_mul(d)).sum::<Vector3>() / diffs.len() as f64).map(f64::sqrt))
}

/// Residual and statistics of one image observation.
#[derive(Debug, Clone)]
pub struct ObservationResult {
    /// The photo.
    pub photo: PhotoId,
    /// The point.
    pub point: PointId,
    /// The measured photo coordinates.
    pub xy_in_photo: Vector2<f64>,
    /// Residual v = computed − measured (photo units, y up).
    pub v: Vector2<f64>,
    /// Redundancy numbers of x and y (diagonal of Qvv·P).
    pub redundancy: [f64; 2],
    /// Standardised residuals (Baarda's w, a-priori σ0 = 1); None where the
    /// observation is uncontrolled (redundancy ≈ 0).
    pub standardized: [Option<f64>; 2],
    /// |w| above the critical value in x or y: a suspected blunder.
    pub flagged: bool,
}

/// The global test of the variance factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chi2Test {
    /// vᵀPv (χ²-distributed with r degrees of freedom if the a-priori
    /// sigmas are right).
    pub statistic: f64,
    /// Degrees of freedom r.
    pub dof: f64,
    /// Lower critical value χ²(α/2, r).
    pub lower: f64,
    /// Upper critical value χ²(1 − α/2, r).
    pub upper: f64,
    /// α.
    pub alpha: f64,
    /// lower ≤ statistic ≤ upper.
    pub passed: bool,
}

impl Chi2Test {
    /// The two-sided test of vᵀPv at level α; None where r = 0.
    pub(crate) fn of(summary: &Summary, alpha: f64) -> Option<Chi2Test> {
        (summary.redundancy > 0).then(|| {
            let dof = summary.redundancy as f64;
            let (lower, upper) = (chi2_quantile(alpha / 2.0, dof), chi2_quantile(1.0 - alpha / 2.0, dof));
            Chi2Test {
                statistic: summary.vtpv,
                dof,
                lower,
                upper,
                alpha,
                passed: summary.vtpv >= lower && summary.vtpv <= upper,
            }
        })
    }
}

/// Seconds spent in the phases of an adjustment (the engine's own phases
/// are in [`Summary::timings`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AdjustmentTimings {
    /// The structural check (twice: before and after the approximations).
    pub check: f64,
    /// Computing missing approximate orientations.
    pub approximations: f64,
    /// Building the engine problem (tie points intersected).
    pub build: f64,
    /// The engine: iterations and statistics.
    pub solve: f64,
    /// Assembling the results.
    pub assemble: f64,
}

/// The result of an adjustment.
pub struct Adjustment {
    /// Seconds per phase.
    pub timings: AdjustmentTimings,
    /// The verdict and counts.
    pub check: CheckReport,
    /// Iterations, termination, n, u, r, vᵀPv, sigma0.
    pub summary: Summary,
    /// The rotation parameterisation.
    pub rotation: AdjustedRotation,
    /// Factor applied to the cofactors: σ0² when r > 0, else 1 (a priori).
    pub covariance_scale: f64,
    /// Adjusted photos (those that took part), input order.
    pub photos: Vec<PhotoResult>,
    /// Cameras that took part.
    pub cameras: Vec<CameraResult>,
    /// Object points that took part.
    pub points: Vec<PointResult>,
    /// Image observations, input order.
    pub observations: Vec<ObservationResult>,
    /// The global χ² test (when r > 0).
    pub chi2: Option<Chi2Test>,
    /// Critical |w| of data snooping.
    pub snooping_critical: f64,
    /// Significance level of data snooping.
    pub snooping_alpha: f64,
    /// Check points: RMSE of the differences per axis.
    pub check_rmse: Option<Vector3>,
    /// Local origin used internally.
    pub origin: Vector3,
    /// With `full_covariance`: the names of all unknowns (tangent order)
    /// and their covariance matrix (σ0²·Qxx, internal units: radians,
    /// object units, photo units).
    pub full_covariance: Option<(Vec<String>, DMatrix<f64>)>,
    covariance: Option<Cofactors>,
    photo_blocks: Vec<Option<BlockId>>,
    camera_blocks: Vec<Option<BlockId>>,
}

impl Adjustment {
    /// Did it converge?
    pub fn converged(&self) -> bool {
        self.summary.termination.converged()
    }

    /// Correlation matrix between camera `camera`'s parameters and photo
    /// `photo`'s exterior orientation (8 × (3 + k)); None if either did not
    /// take part. Entries for fixed parameters are 0.
    pub fn camera_photo_correlation(&self, camera: usize, photo: usize) -> Option<DMatrix<f64>> {
        let cov = self.covariance.as_ref()?;
        let (cb, pb) = (
            self.camera_blocks.get(camera).copied()??,
            self.photo_blocks.get(photo).copied()??,
        );
        let cross = cov.cross(cb, pb)?;
        let (qc, qp) = (cov.block(cb), cov.block(pb));
        Some(DMatrix::from_fn(cross.nrows(), cross.ncols(), |i, j| {
            let d = (qc[(i, i)] * qp[(j, j)]).sqrt();
            if d > 0.0 {
                cross[(i, j)] / d
            } else {
                0.0
            }
        }))
    }
}

pub(crate) fn assemble(
    block: &ImageBlock,
    settings: &AdjustmentSettings,
    built: &Built,
    check: CheckReport,
    solution: Solution,
) -> Adjustment {
    let summary = solution.summary;
    let scale = summary.sigma0.map(|s| s * s).unwrap_or(1.0);
    let cov = solution.cofactors;
    let problem = &built.problem;
    let o = built.origin;
    let block_cov = |b: BlockId, n: usize| {
        cov.as_ref()
            .map(|c| c.block(b) * scale)
            .unwrap_or_else(|| DMatrix::zeros(n, n))
    };

    let photos = block
        .photos()
        .iter()
        .zip(&built.photo_blocks)
        .filter_map(|(ph, b)| {
            let b = (*b)?;
            let v = problem.values(b);
            Some(PhotoResult {
                id: ph.id.clone(),
                centre_in_object: Vector3::new(v[0], v[1], v[2]) + o,
                rotation: v[3..].to_vec(),
                covariance: block_cov(b, v.len()),
            })
        })
        .collect();
    let cameras = block
        .cameras()
        .iter()
        .zip(&built.camera_blocks)
        .filter_map(|(cam, b)| {
            let b = (*b)?;
            let values = problem.values(b).to_vec();
            Some(CameraResult {
                id: cam.id.clone(),
                model: cam.model.kind(),
                estimated: cam.treatment.iter().map(|t| t.is_unknown()).collect(),
                covariance: block_cov(b, values.len()),
                values,
            })
        })
        .collect();
    let part = participation(block);
    let points: Vec<PointResult> = block
        .points()
        .iter()
        .enumerate()
        .zip(&built.point_blocks)
        .filter_map(|((i, pt), b)| {
            let b = (*b)?;
            let v = problem.values(b);
            let x = Vector3::new(v[0], v[1], v[2]) + o;
            let check_difference = match (pt.role, pt.point_in_object) {
                (PointRole::Check, Some(k)) => Some(x - k),
                _ => None,
            };
            Some(PointResult {
                id: pt.id.clone(),
                role: pt.role,
                point_in_object: x,
                covariance: block_cov(b, 3),
                check_difference,
                rays: part.point_rays[i],
            })
        })
        .collect();
    let check_rmse = check_rmse(&points);

    let critical = normal_quantile(1.0 - settings.snooping_alpha / 2.0);
    let mut observations = Vec::with_capacity(block.observations().len());
    for (ri, owner) in built.residual_owners.iter().enumerate() {
        let ResidualOwner::Observation(oi) = *owner else {
            continue;
        };
        let obs = &block.observations()[oi];
        let (v, redundancy, standardized) = match &cov {
            Some(c) => {
                let s = c.residual(ResidualId(ri));
                (
                    Vector2::new(s.residual[0], s.residual[1]),
                    [s.redundancy[0], s.redundancy[1]],
                    [s.standardized(0), s.standardized(1)],
                )
            }
            None => (Vector2::zeros(), [0.0; 2], [None; 2]),
        };
        let flagged = standardized.iter().flatten().any(|w| w.abs() > critical);
        observations.push(ObservationResult {
            photo: obs.photo.clone(),
            point: obs.point.clone(),
            xy_in_photo: obs.xy_in_photo,
            v,
            redundancy,
            standardized,
            flagged,
        });
    }
    let chi2 = Chi2Test::of(&summary, settings.test_alpha);
    let full_covariance = match (&cov, settings.full_covariance) {
        (Some(c), true) => c.full().map(|f| {
            let names = c
                .parameters()
                .iter()
                .map(|&(b, t)| super::parameter_name(block, built, BlockId(b), t, settings.rotation))
                .collect();
            (names, f * scale)
        }),
        _ => None,
    };
    Adjustment {
        timings: AdjustmentTimings::default(),
        full_covariance,
        check,
        summary,
        rotation: settings.rotation,
        covariance_scale: scale,
        photos,
        cameras,
        points,
        observations,
        chi2,
        snooping_critical: critical,
        snooping_alpha: settings.snooping_alpha,
        check_rmse,
        origin: o,
        covariance: cov,
        photo_blocks: built.photo_blocks.clone(),
        camera_blocks: built.camera_blocks.clone(),
    }
}
