//! The rigorous adjustment of an image block: every task of the chapter is
//! this one model with different knowns and unknowns (`docs/adjustment.md`).
//!
//! The block is mapped onto the generic engine of `colinear-lsq`: one
//! parameter block per photo (`X0, Y0, Z0` and the rotation), per camera
//! (`c, x0, y0, k1, k2, k3, p1, p2`) and per object point (`X, Y, Z`,
//! eliminated by the Schur complement); one residual block per measured
//! photo point (the collinearity equations) and per prior (weighted control,
//! GNSS/IMU, calibration). Object coordinates are reduced to a local origin
//! (the centroid of the control) so that 1e6 m coordinates lose no digits.

pub mod approximate;
pub mod check;
pub mod correlations;
pub mod cost;
pub mod flat_field;
pub mod intersect;
mod result;
mod rotation;

pub use check::{check, CheckReport, Finding, Severity};
pub use rotation::{AdjustedRotation, NotAdjustable};

pub use result::{
    check_rmse, correlation, rms_per_axis, Adjustment, AdjustmentTimings, CameraResult, Chi2Test, ObservationResult,
    PhotoResult, PointResult,
};

use crate::{CameraId, ImageBlock, ObservationPrecision, OrientationState, PhotoId, PointId, PointRole, Treatment};
use check::participation;
use colinear_geometry::estimate::RayObservation;
use colinear_geometry::{CameraModelKind, GeometryError, Matrix3, Vector3};
use colinear_lsq::{solve, BlockId, LsqError, Manifold, NullDirection, Options, Problem, Weight};
use cost::{ImageObservationCost, PhotoPreparation, PriorCost};
use intersect::{intersect_rays, IntersectionFailure};
use rayon::prelude::*;
use thiserror::Error;

/// What varies between adjustments of the same block (defaults in brackets).
#[derive(Debug, Clone)]
pub struct AdjustmentSettings {
    /// Rotation parameterisation of the photos [opk].
    pub rotation: AdjustedRotation,
    /// A-priori sigma of photo coordinates where an observation gives none.
    pub photo_sigma: Option<f64>,
    /// How the engine iterates.
    pub options: Options,
    /// Significance level of Baarda's data snooping per observation
    /// component [0.001: critical |w| = 3.29].
    pub snooping_alpha: f64,
    /// Significance level of the two-sided global χ² test of sigma0 [0.05].
    pub test_alpha: f64,
    /// Also return the full covariance matrix of all unknowns [false]
    /// (n² memory: small blocks only).
    pub full_covariance: bool,
    /// Where a photo observation's residual is formed [measured]
    /// (docs/adjustment.md, "The residual frame").
    pub residual_frame: ResidualFrame,
}

/// Where the residual of a photo observation is formed, once lens
/// distortion is in the model (without distortion the two are the same).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ResidualFrame {
    /// `v = (x0, y0) + x_d − x_measured`, with `x_d + Δ(x_d) = x_u` the
    /// distorted image of the ideal projection `x_u = −c (Nx, Ny)/D`: the
    /// residual of the observation itself (the default).
    #[default]
    Measured,
    /// `v = (x0, y0) + x_u − (x_measured + Δ(x_measured − (x0, y0)))`: the
    /// measurement corrected for distortion against the ideal projection, as
    /// DBAT and PhotoModeler form it.
    Corrected,
}

impl ResidualFrame {
    /// `measured` or `corrected`.
    pub fn name(self) -> &'static str {
        match self {
            ResidualFrame::Measured => "measured",
            ResidualFrame::Corrected => "corrected",
        }
    }
}

impl std::str::FromStr for ResidualFrame {
    type Err = String;

    /// Exactly `measured` or `corrected`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "measured" => Ok(ResidualFrame::Measured),
            "corrected" => Ok(ResidualFrame::Corrected),
            _ => Err(format!("residual_frame {s:?} is not measured or corrected")),
        }
    }
}

impl Default for AdjustmentSettings {
    fn default() -> Self {
        AdjustmentSettings {
            rotation: AdjustedRotation::Opk,
            photo_sigma: None,
            options: Options::default(),
            snooping_alpha: 0.001,
            test_alpha: 0.05,
            full_covariance: false,
            residual_frame: ResidualFrame::Measured,
        }
    }
}

/// Why an adjustment produced no result.
#[derive(Debug, Error)]
pub enum AdjustError {
    /// The check (or the factorisation) found the block not solvable.
    #[error("not solvable: {}", .0.findings.iter().filter(|f| f.severity() == Severity::Error).map(|f| f.to_string()).collect::<Vec<_>>().join("; "))]
    NotSolvable(Box<CheckReport>),
    /// A tied camera parameter whose leader is no unknown, or whose ratio
    /// to it is not finite (a leader of zero).
    #[error("camera {camera}: {parameter} is tied to {leader}, which must be an unknown with a non-zero value")]
    Tie {
        /// The camera.
        camera: CameraId,
        /// The tied parameter.
        parameter: &'static str,
        /// The parameter it follows.
        leader: &'static str,
    },
    /// An observation has no sigma and the project sets no `photo_sigma`.
    #[error("photo {photo}, point {point}: observation has no sigma and the project sets no photo_sigma")]
    NoPhotoSigma {
        /// The photo.
        photo: PhotoId,
        /// The point.
        point: PointId,
    },
    /// A 2×2 observation covariance that is not positive definite.
    #[error("photo {photo}, point {point}: observation covariance is not positive definite")]
    BadCovariance {
        /// The photo.
        photo: PhotoId,
        /// The point.
        point: PointId,
    },
    /// Geometry failed for a photo (and point).
    #[error("{}{}: {source}", photo.as_ref().map(|p| format!("photo {p}")).unwrap_or_default(), point.as_ref().map(|p| format!(", point {p}")).unwrap_or_default())]
    Geometry {
        /// The photo.
        photo: Option<PhotoId>,
        /// The point.
        point: Option<PointId>,
        /// What failed.
        source: GeometryError,
    },
    /// A tie point could not be intersected from the approximate orientations.
    #[error("point {point}: cannot be intersected from the approximate orientations ({failure})")]
    TiePoint {
        /// The point.
        point: PointId,
        /// Why.
        failure: IntersectionFailure,
    },
    /// A photo's approximate orientation could not be computed: it sees
    /// too few points of known or intersectable coordinates.
    #[error("photo {photo}: no approximate orientation given and none computable (it needs 3 or more control or intersected points; give approx = {{...}})")]
    NoApproximation {
        /// The photo.
        photo: PhotoId,
    },
    /// Only some quaternion components are fixed.
    #[error("photo {0}: fix all four quaternion components or none")]
    PartlyFixedQuaternion(PhotoId),
    /// The block with the computed approximations could not be formed
    /// (a bug: it is the given block with orientations filled in).
    #[error("the block with its approximations: {0}")]
    Block(crate::PhotogrammetryError),
    /// The engine failed: a rank defect found while factorising, a cost that
    /// is not finite, or a limit of the chosen solver.
    #[error("adjustment engine: {0}")]
    Engine(LsqError),
}

/// What each parameter block of the engine stands for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Owner {
    Photo(usize),
    Camera(usize),
    Point(usize),
}

/// What each residual block of the engine stands for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum ResidualOwner {
    Observation(usize),
    PointPrior(usize),
    CentrePrior(usize),
    AnglePrior(usize),
    CameraPrior(usize),
}

/// The engine problem built from a block, with its bookkeeping.
pub(crate) struct Built {
    pub problem: Problem,
    pub owners: Vec<Owner>,
    pub residual_owners: Vec<ResidualOwner>,
    pub photo_blocks: Vec<Option<BlockId>>,
    pub camera_blocks: Vec<Option<BlockId>>,
    pub point_blocks: Vec<Option<BlockId>>,
    pub origin: Vector3,
}

fn sqrt_information(
    precision: ObservationPrecision,
    default: Option<f64>,
    photo: &PhotoId,
    point: &PointId,
) -> Result<Weight, AdjustError> {
    let diag = |s: f64| Weight::Diagonal(vec![1.0 / s, 1.0 / s]);
    match precision {
        ObservationPrecision::Sigma(s) => Ok(diag(s)),
        ObservationPrecision::Default => default.map(diag).ok_or_else(|| AdjustError::NoPhotoSigma {
            photo: photo.clone(),
            point: point.clone(),
        }),
        ObservationPrecision::Covariance(c) => {
            let bad = || AdjustError::BadCovariance {
                photo: photo.clone(),
                point: point.clone(),
            };
            let p = c.try_inverse().ok_or_else(bad)?;
            // P = G Gᵀ (Cholesky): L = Gᵀ satisfies Lᵀ L = P.
            let g = p.cholesky().ok_or_else(bad)?.l();
            let l = g.transpose();
            Ok(Weight::Full(vec![l[(0, 0)], l[(0, 1)], l[(1, 0)], l[(1, 1)]]))
        }
    }
}

/// `1/σ` per component.
fn inverse_sigmas(s: &[f64]) -> Weight {
    Weight::Diagonal(s.iter().map(|v| 1.0 / v).collect())
}

/// The local origin: centroid of the known coordinates of measured points,
/// else of the approximate projection centres.
fn local_origin(block: &ImageBlock, point_rays: &[usize]) -> Vector3 {
    let known: Vec<Vector3> = block
        .points()
        .iter()
        .zip(point_rays)
        .filter(|(p, &n)| n > 0 && p.role != PointRole::Tie)
        .filter_map(|(p, _)| p.point_in_object)
        .collect();
    let centres: Vec<Vector3> = block
        .photos()
        .iter()
        .filter_map(|p| p.orientation.map(|o| o.orientation().centre_in_object))
        .collect();
    let pick = if known.is_empty() { centres } else { known };
    if pick.is_empty() {
        return Vector3::zeros();
    }
    // Rounded to whole units: the offset is then exact in the output.
    (pick.iter().sum::<Vector3>() / pick.len() as f64).map(f64::round)
}

pub(crate) fn build(block: &ImageBlock, settings: &AdjustmentSettings) -> Result<Built, AdjustError> {
    let kind = settings.rotation;
    let part = participation(block);
    let origin = local_origin(block, &part.point_rays);
    let mut problem = Problem::new();
    let mut owners = Vec::new();
    let mut residual_owners = Vec::new();

    let photo_camera = &part.photo_camera;
    let mut camera_blocks = vec![None; block.cameras().len()];
    for (ci, cam) in block.cameras().iter().enumerate() {
        if !part.camera_used[ci] {
            continue;
        }
        let fixed: Vec<bool> = cam.treatment.iter().map(|t| !t.is_unknown()).collect();
        let values = cam.values();
        let ties: Vec<(usize, usize, f64)> = cam
            .treatment
            .iter()
            .enumerate()
            .filter_map(|(i, t)| match *t {
                Treatment::Tied { leader } => Some((i, leader, values[i] / values[leader])),
                _ => None,
            })
            .collect();
        for &(i, leader, ratio) in &ties {
            if !(ratio.is_finite() && fixed.get(leader) == Some(&false)) {
                return Err(AdjustError::Tie {
                    camera: cam.id.clone(),
                    parameter: cam.parameter_names()[i],
                    leader: cam.parameter_names().get(leader).copied().unwrap_or("?"),
                });
            }
        }
        let manifold = if ties.is_empty() {
            Manifold::Euclidean { fixed }
        } else {
            Manifold::Tied { fixed, ties }
        };
        camera_blocks[ci] = Some(problem.add_block(&values, manifold, false));
        owners.push(Owner::Camera(ci));
    }

    let mut photo_blocks = vec![None; block.photos().len()];
    let preparation: std::sync::Arc<dyn colinear_lsq::Preparation> = std::sync::Arc::new(PhotoPreparation { kind });
    for (pi, ph) in block.photos().iter().enumerate() {
        if part.photo_points[pi] == 0 {
            continue;
        }
        let Some(state) = ph.orientation else { continue };
        let eo = state.orientation();
        let geo = |source| AdjustError::Geometry {
            photo: Some(ph.id.clone()),
            point: None,
            source,
        };
        let rot = kind.values(eo.object_from_photo.as_matrix()).map_err(geo)?;
        let c = eo.centre_in_object - origin;
        let mut values = vec![c.x, c.y, c.z];
        values.extend(&rot);
        let known = matches!(state, OrientationState::Known(_));
        let is_fixed = |name: &str| known || ph.fixed.iter().any(|f| f == name);
        let centre_fixed: Vec<bool> = ["X0", "Y0", "Z0"].iter().map(|n| is_fixed(n)).collect();
        let rot_fixed: Vec<bool> = kind.param_names().iter().map(|n| is_fixed(n)).collect();
        let manifold = if kind == AdjustedRotation::Quaternion {
            let n = rot_fixed.iter().filter(|f| **f).count();
            if n != 0 && n != 4 {
                return Err(AdjustError::PartlyFixedQuaternion(ph.id.clone()));
            }
            Manifold::EuclideanQuaternion {
                fixed: centre_fixed,
                quaternion_fixed: n == 4,
            }
        } else {
            Manifold::Euclidean {
                fixed: centre_fixed.into_iter().chain(rot_fixed).collect(),
            }
        };
        let pb = problem.add_block(&values, manifold, false);
        problem.set_preparation(pb, preparation.clone());
        photo_blocks[pi] = Some(pb);
        owners.push(Owner::Photo(pi));
    }

    // Observations per point, for the intersection of tie points.
    let mut per_point: Vec<Vec<usize>> = vec![Vec::new(); block.points().len()];
    for (oi, &(_, p)) in block.observation_links().iter().enumerate() {
        per_point[p].push(oi);
    }
    // Tie points without coordinates are intersected from the photos'
    // approximations, every point on its own (in parallel); each photo's
    // rotation is formed once.
    let photo_frames: Vec<Option<(Matrix3, Vector3)>> = photo_blocks
        .iter()
        .zip(block.photos())
        .map(|(pb, photo)| {
            pb.map(|pb| {
                let v = problem.values(pb);
                let r = kind.matrix(&v[3..]).map_err(|source| AdjustError::Geometry {
                    photo: Some(photo.id.clone()),
                    point: None,
                    source,
                })?;
                Ok((r, Vector3::new(v[0], v[1], v[2])))
            })
            .transpose()
        })
        .collect::<Result<_, AdjustError>>()?;
    let ray_cameras: Vec<_> = block
        .cameras()
        .iter()
        .map(|c| c.model.approximation_interior())
        .collect();
    let approximations: Vec<Result<Vector3, AdjustError>> = block
        .points()
        .par_iter()
        .enumerate()
        .map(|(qi, pt)| match pt.point_in_object {
            Some(x) => Ok(x - origin),
            None if part.point_rays[qi] == 0 => Ok(Vector3::zeros()),
            None => {
                let inputs: Vec<RayObservation<'_>> = per_point[qi]
                    .iter()
                    .filter_map(|&oi| {
                        let pi = block.observation_links()[oi].0;
                        let ((r, c), ci) = (photo_frames[pi].as_ref()?, photo_camera[pi]?);
                        let xy = block.cameras()[ci]
                            .model
                            .ideal_photo_coordinates(&block.observations()[oi].xy_in_photo);
                        Some(RayObservation {
                            io: &ray_cameras[ci],
                            object_from_photo: r,
                            centre: *c,
                            xy: xy.ok()?,
                        })
                    })
                    .collect();
                intersect_rays(&inputs).map_err(|failure| AdjustError::TiePoint {
                    point: pt.id.clone(),
                    failure,
                })
            }
        })
        .collect();
    let mut point_blocks = vec![None; block.points().len()];
    for ((qi, pt), approx) in block.points().iter().enumerate().zip(approximations) {
        if part.point_rays[qi] == 0 {
            continue;
        }
        let fixed = pt.role == PointRole::Control && pt.sigma.is_none();
        let approx = approx?;
        let manifold = Manifold::Euclidean { fixed: vec![fixed; 3] };
        let b = problem.add_block(&[approx.x, approx.y, approx.z], manifold, true);
        point_blocks[qi] = Some(b);
        owners.push(Owner::Point(qi));
        if let (PointRole::Control, Some(s), Some(x)) = (pt.role, pt.sigma, pt.point_in_object) {
            let cost = PriorCost::xyz(x - origin, 3);
            problem.add_residual(Box::new(cost), &[b], s.weight());
            residual_owners.push(ResidualOwner::PointPrior(qi));
        }
    }

    let camera_kinds: Vec<CameraModelKind> = photo_camera
        .iter()
        .map(|c| c.map_or(CameraModelKind::Photogrammetric, |c| block.cameras()[c].model.kind()))
        .collect();
    for (oi, (o, &(pi, qi))) in block.observations().iter().zip(block.observation_links()).enumerate() {
        let (Some(pb), Some(qb)) = (photo_blocks[pi], point_blocks[qi]) else {
            continue;
        };
        let Some(cb) = photo_camera[pi].and_then(|ci| camera_blocks[ci]) else {
            continue;
        };
        let info = sqrt_information(o.precision, settings.photo_sigma, &o.photo, &o.point)?;
        let cost = ImageObservationCost {
            measured: o.xy_in_photo,
            kind,
            frame: settings.residual_frame,
            model: camera_kinds[pi],
        };
        problem.add_residual(Box::new(cost), &[pb, cb, qb], info);
        residual_owners.push(ResidualOwner::Observation(oi));
    }

    for (pi, ph) in block.photos().iter().enumerate() {
        let (Some(pb), Some(prior)) = (photo_blocks[pi], ph.prior) else {
            continue;
        };
        let n = 3 + kind.len();
        if let Some((c, s)) = prior.centre {
            let cost = PriorCost::xyz(c - origin, n);
            problem.add_residual(Box::new(cost), &[pb], s.weight());
            residual_owners.push(ResidualOwner::CentrePrior(pi));
        }
        if let Some((a, s)) = prior.angles {
            let cost = PriorCost {
                components: vec![3, 4, 5],
                values: a.to_vec(),
                angle: vec![true; 3],
                block_len: n,
            };
            problem.add_residual(Box::new(cost), &[pb], s.weight());
            residual_owners.push(ResidualOwner::AnglePrior(pi));
        }
    }
    for (ci, cam) in block.cameras().iter().enumerate() {
        let Some(cb) = camera_blocks[ci] else { continue };
        let observed: Vec<(usize, f64)> = cam
            .treatment
            .iter()
            .enumerate()
            .filter_map(|(i, t)| match t {
                Treatment::Observed { sigma } => Some((i, *sigma)),
                _ => None,
            })
            .collect();
        if observed.is_empty() {
            continue;
        }
        let values = cam.values();
        let cost = PriorCost {
            components: observed.iter().map(|o| o.0).collect(),
            values: observed.iter().map(|o| values[o.0]).collect(),
            angle: vec![false; observed.len()],
            block_len: values.len(),
        };
        let sigmas: Vec<f64> = observed.iter().map(|o| o.1).collect();
        problem.add_residual(Box::new(cost), &[cb], inverse_sigmas(&sigmas));
        residual_owners.push(ResidualOwner::CameraPrior(ci));
    }
    Ok(Built {
        problem,
        owners,
        residual_owners,
        photo_blocks,
        camera_blocks,
        point_blocks,
        origin,
    })
}

/// The name of one unknown: `photo 12 kappa`, `camera rmk c`, `point A Z`.
pub(crate) fn parameter_name(
    block: &ImageBlock,
    built: &Built,
    b: BlockId,
    tangent: usize,
    kind: AdjustedRotation,
) -> String {
    let ambient = built
        .problem
        .manifold(b)
        .tangent_to_ambient()
        .get(tangent)
        .copied()
        .unwrap_or(0);
    match built.owners[b.0] {
        Owner::Photo(i) => {
            let names: Vec<&str> = ["X0", "Y0", "Z0"]
                .into_iter()
                .chain(kind.param_names().iter().copied())
                .collect();
            let name = if kind == AdjustedRotation::Quaternion && ambient >= 3 {
                "rotation"
            } else {
                names[ambient]
            };
            format!("photo {} {name}", block.photos()[i].id)
        }
        Owner::Camera(i) => {
            let cam = &block.cameras()[i];
            let name = cam.parameter_names().get(ambient).copied().unwrap_or("?");
            format!("camera {} {name}", cam.id)
        }
        Owner::Point(i) => format!("point {} {}", block.points()[i].id, ["X", "Y", "Z"][ambient]),
    }
}

/// Explains a null direction in photogrammetric terms.
fn explain(block: &ImageBlock, built: &Built, dir: &NullDirection, kind: AdjustedRotation) -> Finding {
    let parameters: Vec<String> = dir
        .parameters
        .iter()
        .map(|(b, t, _)| parameter_name(block, built, *b, *t, kind))
        .collect();
    let owners: Vec<Owner> = dir.parameters.iter().map(|(b, _, _)| built.owners[b.0]).collect();
    let cameras: Vec<&CameraId> = owners
        .iter()
        .filter_map(|o| {
            if let Owner::Camera(i) = o {
                Some(&block.cameras()[*i].id)
            } else {
                None
            }
        })
        .collect();
    let photos: Vec<&PhotoId> = owners
        .iter()
        .filter_map(|o| {
            if let Owner::Photo(i) = o {
                Some(&block.photos()[*i].id)
            } else {
                None
            }
        })
        .collect();
    let mut photos = photos;
    photos.sort();
    photos.dedup();
    let points = owners.iter().filter(|o| matches!(o, Owner::Point(_))).count();
    let explanation = if !cameras.is_empty() && !photos.is_empty() {
        format!(
            "interior orientation of camera {} not separable from the exterior orientation of photo {} ({})",
            cameras[0],
            photos[0],
            interior_defect_cause(block)
        )
    } else if !cameras.is_empty() {
        format!("interior orientation of camera {} undetermined", cameras[0])
    } else if photos.len() > 1 || (points > 0 && !photos.is_empty()) {
        "datum defect: the block is not fixed in object space (too few, or collinear, control points)".to_string()
    } else if let Some(p) = photos.first() {
        format!("exterior orientation of photo {p} undetermined (its control points are too few or collinear)")
    } else {
        "object point coordinates undetermined (rays parallel)".to_string()
    };
    Finding::RankDefect {
        parameters,
        explanation,
    }
}

/// The full verdict before solving: [`check`]'s counts and structure and,
/// when those pass, the rank of the normal equations at the approximate
/// values (one linearisation and factorisation, no iteration).
pub fn check_with_rank(block: &ImageBlock, settings: &AdjustmentSettings) -> Result<CheckReport, AdjustError> {
    let mut report = check(block, settings.rotation);
    if report.findings.iter().any(|f| f.severity() == Severity::Error) {
        return Ok(report);
    }
    // Where no approximations can be computed or used the verdict still
    // comes, with the reason, as a finding (`check` printed nothing).
    let unapproximated = |e: AdjustError, mut report: CheckReport| match e {
        AdjustError::NoApproximation { .. } | AdjustError::TiePoint { .. } | AdjustError::Geometry { .. } => {
            report.findings.push(Finding::NoApproximations { why: e.to_string() });
            report.settle();
            Ok(report)
        }
        other => Err(other),
    };
    let completed;
    let block = if block.photos().iter().any(|p| p.orientation.is_none()) {
        match approximate::complete_approximations(block) {
            Ok(c) => completed = c.0,
            Err(e) => return unapproximated(e, report),
        }
        &completed
    } else {
        block
    };
    let built = match build(block, settings) {
        Ok(b) => b,
        Err(e) => return unapproximated(e, report),
    };
    let flat = flat_field::flat_field_findings(block, &built, settings.rotation);
    if !flat.is_empty() {
        report.findings.extend(flat);
        report.settle();
        return Ok(report);
    }
    match colinear_lsq::check_rank(&built.problem, settings.options.linear_solver) {
        Ok(()) => {}
        Err(e) => {
            if let Some(f) = rank_findings(block, &built, &e, settings.rotation) {
                report.findings.extend(f);
                report.settle();
            } else {
                return Err(map_engine_error(block, &built, e));
            }
        }
    }
    Ok(report)
}

/// The findings of a rank-defect error, or None for other errors.
fn rank_findings(block: &ImageBlock, built: &Built, e: &LsqError, kind: AdjustedRotation) -> Option<Vec<Finding>> {
    match e {
        LsqError::RankDeficient { directions } => {
            Some(directions.iter().map(|d| explain(block, built, d, kind)).collect())
        }
        LsqError::EliminatedBlockSingular { block: b } => {
            let Owner::Point(i) = built.owners[b.0] else {
                return Some(Vec::new());
            };
            let id = &block.points()[i].id;
            Some(vec![Finding::RankDefect {
                parameters: vec![format!("point {id}")],
                explanation: format!("point {id} undetermined: its rays are (nearly) parallel"),
            }])
        }
        _ => None,
    }
}

/// An engine error in photogrammetric terms.
fn map_engine_error(block: &ImageBlock, built: &Built, e: LsqError) -> AdjustError {
    match e {
        LsqError::Evaluation { residual, source } => {
            // The residual named by what it belongs to, never by the
            // engine's number (#29: "ResidualId(89)").
            let (photo, point) = match built.residual_owners.get(residual.0) {
                Some(&ResidualOwner::Observation(o)) => {
                    let o = &block.observations()[o];
                    (Some(o.photo.clone()), Some(o.point.clone()))
                }
                Some(&ResidualOwner::PointPrior(q)) => (None, block.points().get(q).map(|p| p.id.clone())),
                Some(&ResidualOwner::CentrePrior(p) | &ResidualOwner::AnglePrior(p)) => {
                    (block.photos().get(p).map(|p| p.id.clone()), None)
                }
                _ => (None, None),
            };
            match source.downcast::<GeometryError>() {
                Ok(g) => AdjustError::Geometry {
                    photo,
                    point,
                    source: *g,
                },
                Err(other) => AdjustError::Engine(LsqError::Evaluation {
                    residual,
                    source: other,
                }),
            }
        }
        e => AdjustError::Engine(e),
    }
}

/// Why interior unknowns cannot be separated from the exterior orientation,
/// as far as the object points tell: the cause that holds, not a guess.
fn interior_defect_cause(block: &ImageBlock) -> String {
    let known: Vec<Vector3> = block
        .points()
        .iter()
        .filter(|p| p.role == PointRole::Control)
        .filter_map(|p| p.point_in_object)
        .collect();
    let flat = colinear_geometry::estimate::flatness(&known)
        .map(|f| f.0)
        .unwrap_or(0.0);
    if known.len() >= 4 && flat < 1e-3 {
        "object points coplanar: interior orientation not determinable".to_string()
    } else if known.len() < 4 {
        format!(
            "{} control point(s) with coordinates: the photos' interior unknowns take what the \
             exterior orientation would need",
            known.len()
        )
    } else {
        "the rays' geometry does not separate them: a flat object field or parallel optical axes".to_string()
    }
}

/// Checks, builds and solves the block; see the module docs.
///
/// Approximations a user gives can be poor (a rough flight plan, angles in
/// the wrong unit). Where they cannot intersect the tie points, or no step
/// from them decreases vᵀPv, the block is adjusted once more
/// from colinear's own approximations; if that converges it is the result,
/// with a finding that says so, else the first outcome stands.
pub fn adjust(block: &ImageBlock, settings: &AdjustmentSettings) -> Result<Adjustment, AdjustError> {
    let first = adjust_from_given(block, settings);
    // A limit the caller set (iterations, time, Ctrl-C) is no reason to
    // start again; no descent from the given values is.
    let why = match &first {
        Err(e @ (AdjustError::TiePoint { .. } | AdjustError::Engine(_))) => e.to_string(),
        Ok(a) if a.summary.termination == colinear_lsq::Termination::NoDescent => {
            "no step from them decreased vTPv".to_string()
        }
        _ => return first,
    };
    let (own, replaced) = block.without_approximations();
    if replaced.is_empty() {
        return first;
    }
    match adjust_from_given(&own, settings) {
        Ok(mut a) if a.converged() => {
            a.check.findings.push(Finding::ApproximationsReplaced {
                photos: replaced.len(),
                why,
            });
            Ok(a)
        }
        _ => first,
    }
}

fn adjust_from_given(block: &ImageBlock, settings: &AdjustmentSettings) -> Result<Adjustment, AdjustError> {
    let started = std::time::Instant::now();
    let mut timings = result::AdjustmentTimings::default();
    let mut lap = {
        let mut last = started;
        move || {
            let now = std::time::Instant::now();
            let s = (now - last).as_secs_f64();
            last = now;
            s
        }
    };
    // Structure first: a block without datum is not solvable whatever the
    // approximations.
    let first = check(block, settings.rotation);
    if first.findings.iter().any(|f| f.severity() == Severity::Error) {
        return Err(AdjustError::NotSolvable(Box::new(first)));
    }
    let completed;
    let block = if block.photos().iter().any(|p| p.orientation.is_none()) {
        completed = approximate::complete_approximations(block)?.0;
        &completed
    } else {
        block
    };
    timings.approximations = lap();
    let mut report = check(block, settings.rotation);
    if report.findings.iter().any(|f| f.severity() == Severity::Error) {
        return Err(AdjustError::NotSolvable(Box::new(report)));
    }
    timings.check = lap();
    let mut built = build(block, settings)?;
    debug_assert_eq!(built.problem.num_observations(), report.equations);
    debug_assert_eq!(built.problem.num_unknowns(), report.unknowns);
    let flat = flat_field::flat_field_findings(block, &built, settings.rotation);
    if !flat.is_empty() {
        report.findings.extend(flat);
        report.settle();
        return Err(AdjustError::NotSolvable(Box::new(report)));
    }
    timings.build = lap();
    let solution = match solve(&mut built.problem, &settings.options) {
        Ok(s) => s,
        Err(e) => {
            if let Some(f) = rank_findings(block, &built, &e, settings.rotation) {
                report.findings.extend(f);
                report.settle();
                return Err(AdjustError::NotSolvable(Box::new(report)));
            }
            return Err(map_engine_error(block, &built, e));
        }
    };
    timings.solve = lap();
    let mut a = result::assemble(block, settings, &built, report, solution);
    let correlated = correlations::high_correlations(block, &a);
    a.check.findings.extend(correlated);
    timings.assemble = lap();
    a.timings = timings;
    Ok(a)
}
