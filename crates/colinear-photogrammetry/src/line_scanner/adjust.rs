//! The adjustment of a line scanner block.

use super::check::check_line_scanner;
use super::cost::{attitude, AttitudePriorCost, LineCost, FIX};
use super::LineScannerBlock;
use crate::adjust::cost::PriorCost;
use crate::adjust::rms_per_axis;
use crate::adjust::{AdjustmentSettings, CheckReport, Chi2Test};
use crate::{PointId, PointRole};
use colinear_geometry::estimate::{intersect_n_rays, RayObservation};
use colinear_geometry::line_scanner::{project_at, LineScannerCamera, LineScannerError, OrientationFix, Trajectory};
use colinear_geometry::rotation::{rotation_vector_between, Rotation, RotationMatrix, UnitQuaternion};
use colinear_geometry::{Matrix3, Vector2, Vector3};
use colinear_lsq::stats::normal_quantile;
use colinear_lsq::{solve, BlockId, LsqError, Manifold, Options, Problem, Summary, Verdict, Weight};
use nalgebra::{DMatrix, SMatrix};
use std::collections::HashMap;
use std::sync::Arc;
use thiserror::Error;

/// Why a line scanner block cannot be adjusted.
#[derive(Debug, Error)]
pub enum LineScannerAdjustError {
    /// An observation names a strip, line or point the block lacks, or a
    /// time outside its strip's trajectory, or a bad sigma.
    #[error("observation {index} (point {point}): {problem}")]
    Observation {
        /// Its index.
        index: usize,
        /// Its point.
        point: PointId,
        /// What is wrong.
        problem: String,
    },
    /// A strip's GNSS or IMU list does not have one entry per fix.
    #[error("strip {strip}: {what} has {got} entries for {fixes} fixes")]
    Priors {
        /// The strip.
        strip: String,
        /// `gnss` or `imu`.
        what: &'static str,
        /// Entries given.
        got: usize,
        /// Fixes.
        fixes: usize,
    },
    /// A tie point without coordinates that fewer than two rays see, or
    /// whose rays do not meet.
    #[error("point {point}: no approximation: {problem}")]
    TiePoint {
        /// The point.
        point: PointId,
        /// Why.
        problem: String,
    },
    /// Two points with one id.
    #[error("point {0}: two points have this id")]
    DuplicatePoint(PointId),
    /// An adjusted fix's quaternion has no norm (the iteration diverged).
    #[error("strip {strip}, fix {fix}: the adjusted quaternion has no norm")]
    Quaternion {
        /// The strip.
        strip: String,
        /// The fix.
        fix: usize,
    },
    /// The sensor geometry failed.
    #[error(transparent)]
    Geometry(#[from] LineScannerError),
    /// The check found the block not solvable (its report says why).
    #[error("not solvable: {}", .0.errors_in_words())]
    NotSolvable(Box<CheckReport>),
    /// The normal equations are singular in directions the check's
    /// counting cannot see (a datum defect of the geometry): the fixes'
    /// and points' parameters each direction moves, in words.
    #[error(
        "not solvable: the observations and priors leave undetermined: {} (control points or priors fix such a direction)",
        .directions.join("; ")
    )]
    RankDefect {
        /// Per undetermined direction, the parameters it moves (the
        /// largest first).
        directions: Vec<String>,
    },
    /// The engine failed (no convergence, a residual that cannot be
    /// evaluated).
    #[error(transparent)]
    Engine(#[from] LsqError),
}

/// At most this many parameters are named per undetermined direction, and
/// this many directions: a block-wide defect moves every fix.
const NAMED_IN_A_DEFECT: usize = 4;

/// What a parameter block of the problem is, in words.
enum Owner {
    /// `strip S1, fix 3 (t = 6.0 s)`: centre, then the quaternion's tangent.
    Fix(String),
    /// `point P1`: X, Y, Z.
    Point(String),
}

/// An engine error in the block's terms: a rank defect's directions by
/// fix and point (block ids mean nothing to a user).
fn name_engine_error(e: LsqError, owners: &HashMap<BlockId, Owner>) -> LineScannerAdjustError {
    let directions: Vec<Vec<(BlockId, usize)>> = match &e {
        LsqError::RankDeficient { directions } => directions
            .iter()
            .map(|d| d.parameters.iter().map(|&(b, c, _)| (b, c)).collect())
            .collect(),
        LsqError::EliminatedBlockSingular { block } => vec![vec![(*block, 0)]],
        _ => return LineScannerAdjustError::Engine(e),
    };
    let words = |params: &[(BlockId, usize)]| -> String {
        let mut named: Vec<String> = Vec::new();
        for &(b, c) in params {
            let w = match owners.get(&b) {
                None => continue,
                Some(Owner::Point(p)) => format!("{p} {}", ["X", "Y", "Z"].get(c).copied().unwrap_or("coordinates")),
                Some(Owner::Fix(f)) => format!("{f} {}", if c < 3 { "centre" } else { "attitude" }),
            };
            if !named.contains(&w) {
                named.push(w);
            }
        }
        let more = named.len().saturating_sub(NAMED_IN_A_DEFECT);
        named.truncate(NAMED_IN_A_DEFECT);
        if more > 0 {
            named.push(format!("and {more} more"));
        }
        if named.is_empty() {
            "a direction of the block as a whole".into()
        } else {
            named.join(", ")
        }
    };
    let mut out: Vec<String> = directions.iter().take(NAMED_IN_A_DEFECT).map(|d| words(d)).collect();
    if directions.len() > NAMED_IN_A_DEFECT {
        out.push(format!(
            "and {} more direction(s)",
            directions.len() - NAMED_IN_A_DEFECT
        ));
    }
    if out.is_empty() {
        out.push("the engine found no pivot to name".into());
    }
    LineScannerAdjustError::RankDefect { directions: out }
}

/// The residuals of one line observation and their statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct LineObservationResult {
    /// Residual v = computed − measured: x along the line, y across it
    /// (photo units).
    pub v: Vector2<f64>,
    /// Redundancy numbers of x and y (diagonal of Qvv·P); 0 without
    /// covariances.
    pub redundancy: [f64; 2],
    /// Baarda's w (a-priori σ0 = 1); None where uncontrolled or without
    /// covariances.
    pub standardized: [Option<f64>; 2],
    /// |w| above the critical value: a suspected blunder.
    pub flagged: bool,
}

/// An adjusted orientation fix.
#[derive(Debug, Clone, PartialEq)]
pub struct FixResult {
    /// Its time.
    pub time: f64,
    /// The adjusted centre.
    pub centre_in_object: Vector3,
    /// The adjusted attitude (sensor → object).
    pub object_from_sensor: RotationMatrix,
    /// Adjusted minus approximate centre.
    pub centre_correction: Vector3,
    /// The attitude correction `Log(R R_approxᵀ)` (object axes, radians).
    pub attitude_correction: Vector3,
    /// Covariance (6 × 6) of the centre and of the attitude's left
    /// increment about the object axes (radians); None when the options
    /// asked for no covariances.
    pub covariance: Option<SMatrix<f64, 6, 6>>,
}

impl FixResult {
    /// Standard deviations of X0, Y0, Z0 and of the attitude about X, Y, Z.
    pub fn std(&self) -> Option<[f64; 6]> {
        self.covariance
            .map(|c| std::array::from_fn(|i| c[(i, i)].max(0.0).sqrt()))
    }
}

/// An adjusted object point of a line scanner block.
#[derive(Debug, Clone, PartialEq)]
pub struct LinePointResult {
    /// Its id.
    pub id: PointId,
    /// Its role.
    pub role: PointRole,
    /// Adjusted coordinates.
    pub point_in_object: Vector3,
    /// Covariance; None when the options asked for no covariances.
    pub covariance: Option<Matrix3>,
    /// Check points: adjusted minus known.
    pub check_difference: Option<Vector3>,
}

/// The adjustment of a line scanner block.
#[derive(Debug)]
pub struct LineScannerAdjustment {
    /// n, u, conditions, r, vᵀPv, σ0, iterations.
    pub summary: Summary,
    /// Per strip, per fix.
    pub fixes: Vec<Vec<FixResult>>,
    /// The points that took part, block order.
    pub points: Vec<LinePointResult>,
    /// Per observation, in block order: residuals and their statistics.
    pub observations: Vec<LineObservationResult>,
    /// The check before solving.
    pub check: CheckReport,
    /// The global test of σ0² (r > 0).
    pub chi2: Option<Chi2Test>,
    /// Data snooping's level α and critical |w|.
    pub snooping: (f64, f64),
    /// Check points: per-axis RMS of adjusted minus known.
    pub check_rmse: Option<Vector3>,
}

impl LineScannerAdjustment {
    /// Whether the iteration converged.
    pub fn converged(&self) -> bool {
        self.summary.termination.converged()
    }
}

/// Adjusts a line scanner block by least squares: the fixes' centres and
/// attitudes, the points; GNSS/IMU priors and weighted control as
/// observations. Covariances are σ0²·Qxx (Qxx where r = 0).
pub fn adjust_line_scanner(
    block: &LineScannerBlock,
    options: &Options,
) -> Result<LineScannerAdjustment, LineScannerAdjustError> {
    let check = check_line_scanner(block);
    if check.verdict == Verdict::NotSolvable {
        return Err(LineScannerAdjustError::NotSolvable(Box::new(check)));
    }
    let camera = Arc::new(block.camera.clone());
    let io = camera.interior().map_err(LineScannerError::from)?;
    // Coordinates are reduced to the first fix's centre: the engine's
    // tolerances are relative to |x| + 1.
    let origin = block
        .strips
        .first()
        .map_or(Vector3::zeros(), |s| s.trajectory.fixes()[0].centre_in_object);
    let mut point_index: HashMap<&PointId, usize> = HashMap::with_capacity(block.points.len());
    for (i, p) in block.points.iter().enumerate() {
        if point_index.insert(&p.id, i).is_some() {
            return Err(LineScannerAdjustError::DuplicatePoint(p.id.clone()));
        }
    }
    for s in &block.strips {
        let fixes = s.trajectory.fixes().len();
        for (what, got) in [("gnss", s.gnss.len()), ("imu", s.imu.len())] {
            if got != fixes {
                return Err(LineScannerAdjustError::Priors {
                    strip: s.id.clone(),
                    what,
                    got,
                    fixes,
                });
            }
        }
    }
    let bad = |index: usize, point: &PointId, problem: String| LineScannerAdjustError::Observation {
        index,
        point: point.clone(),
        problem,
    };
    let mut rays: Vec<Vec<(usize, usize, f64, f64)>> = vec![Vec::new(); block.points.len()];
    for (i, o) in block.observations.iter().enumerate() {
        let strip = block
            .strips
            .get(o.strip)
            .ok_or_else(|| bad(i, &o.point, format!("no strip {}", o.strip)))?;
        if o.line >= camera.lines.len() {
            return Err(bad(i, &o.point, format!("no line {}", o.line)));
        }
        let &p = point_index
            .get(&o.point)
            .ok_or_else(|| bad(i, &o.point, "no such point".into()))?;
        let (first, last) = strip.trajectory.span();
        if !(o.time >= first && o.time <= last) {
            return Err(bad(
                i,
                &o.point,
                format!(
                    "time {} is outside strip {}'s trajectory [{first}, {last}]",
                    o.time, strip.id
                ),
            ));
        }
        if !(o.sigma.is_finite() && o.sigma > 0.0 && o.x.is_finite()) {
            return Err(bad(i, &o.point, "x and sigma must be finite, sigma > 0".into()));
        }
        rays[p].push((i, o.strip, o.time, o.x));
    }

    // A tie or check point needs two rays (or it is undetermined).
    for (pt, r) in block.points.iter().zip(&rays) {
        if pt.role != PointRole::Control && r.len() == 1 {
            return Err(LineScannerAdjustError::TiePoint {
                point: pt.id.clone(),
                problem: "seen by one ray: two are needed".into(),
            });
        }
    }

    let mut problem = Problem::new();
    let mut fix_blocks: Vec<Vec<BlockId>> = Vec::new();
    for s in &block.strips {
        let mut ids = Vec::new();
        for (k, f) in s.trajectory.fixes().iter().enumerate() {
            let c = f.centre_in_object - origin;
            let q = UnitQuaternion::try_from_matrix(f.object_from_sensor.as_matrix())
                .map_err(LineScannerError::from)?
                .as_array();
            let b = problem.add_block(
                &[c.x, c.y, c.z, q[0], q[1], q[2], q[3]],
                Manifold::EuclideanQuaternion {
                    fixed: vec![false; 3],
                    quaternion_fixed: false,
                },
                false,
            );
            if let Some((x, s)) = s.gnss[k] {
                let cost = PriorCost::xyz(x - origin, FIX);
                problem.add_residual(Box::new(cost), &[b], s.weight());
            }
            if let Some((r, s)) = s.imu[k] {
                let cost = AttitudePriorCost {
                    observed: *r.as_matrix(),
                };
                problem.add_residual(Box::new(cost), &[b], s.weight());
            }
            ids.push(b);
        }
        fix_blocks.push(ids);
    }

    // Points: given coordinates, else intersected from their rays.
    let mut point_blocks: Vec<Option<BlockId>> = vec![None; block.points.len()];
    for (pi, pt) in block.points.iter().enumerate() {
        if rays[pi].is_empty() {
            continue;
        }
        let approx = match pt.point_in_object {
            Some(x) => x,
            None => {
                let poses: Vec<_> = rays[pi]
                    .iter()
                    .map(|&(_, s, t, _)| block.strips[s].trajectory.pose(t))
                    .collect::<Result<_, _>>()?;
                let obs: Vec<RayObservation<'_>> = rays[pi]
                    .iter()
                    .zip(&poses)
                    .map(|(&(i, _, _, x), pose)| RayObservation {
                        io: &io,
                        object_from_photo: &pose.object_from_sensor,
                        centre: pose.centre_in_object,
                        xy: Vector2::new(x, camera.lines[block.observations[i].line].y),
                    })
                    .collect();
                intersect_n_rays(&obs).map_err(|e| LineScannerAdjustError::TiePoint {
                    point: pt.id.clone(),
                    problem: e.to_string(),
                })?
            }
        };
        let fixed = pt.role == PointRole::Control && pt.sigma.is_none();
        let a = approx - origin;
        let b = problem.add_block(&[a.x, a.y, a.z], Manifold::Euclidean { fixed: vec![fixed; 3] }, true);
        if let (PointRole::Control, Some(s), Some(x)) = (pt.role, pt.sigma, pt.point_in_object) {
            let cost = PriorCost::xyz(x - origin, 3);
            problem.add_residual(Box::new(cost), &[b], s.weight());
        }
        point_blocks[pi] = Some(b);
    }

    let mut residual_ids = Vec::with_capacity(block.observations.len());
    for (i, o) in block.observations.iter().enumerate() {
        let strip = &block.strips[o.strip];
        let pose = strip.trajectory.pose(o.time)?;
        let window: Vec<usize> = pose.position_weights.iter().map(|&(k, _)| k).collect();
        let times: Vec<f64> = window.iter().map(|&k| strip.trajectory.fixes()[k].time).collect();
        let mut blocks: Vec<BlockId> = window.iter().map(|&k| fix_blocks[o.strip][k]).collect();
        let Some(pb) = point_blocks[point_index[&o.point]] else {
            return Err(bad(i, &o.point, "its point takes no part".into()));
        };
        blocks.push(pb);
        // The centre is reduced to the origin; so is the point: the
        // collinearity equations depend on differences only.
        let cost = LineCost {
            camera: Arc::clone(&camera),
            line_y: camera.lines[o.line].y,
            x: o.x,
            time: o.time,
            times,
        };
        residual_ids.push(problem.add_residual(Box::new(cost), &blocks, Weight::Diagonal(vec![1.0 / o.sigma; 2])));
    }

    let mut owners: HashMap<BlockId, Owner> = HashMap::new();
    for (s, ids) in block.strips.iter().zip(&fix_blocks) {
        for (k, (b, f)) in ids.iter().zip(s.trajectory.fixes()).enumerate() {
            owners.insert(*b, Owner::Fix(format!("strip {}, fix {k} (t = {:?} s)", s.id, f.time)));
        }
    }
    for (pt, b) in block.points.iter().zip(&point_blocks) {
        if let Some(b) = b {
            owners.insert(*b, Owner::Point(format!("point {}", pt.id)));
        }
    }
    let solution = solve(&mut problem, options).map_err(|e| name_engine_error(e, &owners))?;
    let s0 = solution.summary.sigma0;
    let scale = s0.map_or(1.0, |s| s * s);
    let cov = |b: BlockId| -> Option<DMatrix<f64>> { solution.cofactors.as_ref().map(|c| c.block(b) * scale) };

    let mut fixes = Vec::new();
    for (si, s) in block.strips.iter().enumerate() {
        let mut out = Vec::new();
        for (k, f) in s.trajectory.fixes().iter().enumerate() {
            let b = fix_blocks[si][k];
            let v = problem.values(b);
            let (r, g) = attitude(v).map_err(|_| LineScannerAdjustError::Quaternion {
                strip: s.id.clone(),
                fix: k,
            })?;
            // blockdiag(I₃, G) Σ blockdiag(I₃, G)ᵀ: the attitude's covariance
            // about the object axes.
            let mut t = SMatrix::<f64, 6, 7>::zeros();
            t.fixed_view_mut::<3, 3>(0, 0).copy_from(&Matrix3::identity());
            t.fixed_view_mut::<3, 4>(3, 3).copy_from(&g);
            let covariance = cov(b).map(|c7| {
                let c7 = SMatrix::<f64, 7, 7>::from_fn(|i, j| c7[(i, j)]);
                t * c7 * t.transpose()
            });
            let centre = Vector3::new(v[0], v[1], v[2]) + origin;
            out.push(FixResult {
                time: f.time,
                centre_in_object: centre,
                object_from_sensor: RotationMatrix::new(r).map_err(LineScannerError::from)?,
                centre_correction: centre - f.centre_in_object,
                attitude_correction: rotation_vector_between(f.object_from_sensor.as_matrix(), &r)
                    .map_err(LineScannerError::from)?,
                covariance,
            });
        }
        fixes.push(out);
    }
    let mut points = Vec::new();
    for (pi, pt) in block.points.iter().enumerate() {
        let Some(b) = point_blocks[pi] else { continue };
        let v = problem.values(b);
        let x = Vector3::new(v[0], v[1], v[2]) + origin;
        points.push(LinePointResult {
            id: pt.id.clone(),
            role: pt.role,
            point_in_object: x,
            covariance: cov(b).map(|c| Matrix3::from_fn(|i, j| c[(i, j)])),
            check_difference: (pt.role == PointRole::Check)
                .then_some(pt.point_in_object)
                .flatten()
                .map(|k| x - k),
        });
    }
    let defaults = AdjustmentSettings::default();
    let critical = normal_quantile(1.0 - defaults.snooping_alpha / 2.0);
    let observations = match &solution.cofactors {
        Some(c) => residual_ids
            .iter()
            .map(|&r| {
                let s = c.residual(r);
                let standardized = [s.standardized(0), s.standardized(1)];
                LineObservationResult {
                    v: Vector2::new(s.residual[0], s.residual[1]),
                    redundancy: [s.redundancy[0], s.redundancy[1]],
                    standardized,
                    flagged: standardized.iter().flatten().any(|w| w.abs() > critical),
                }
            })
            .collect(),
        None => adjusted_residuals(block, &camera, &fixes, &points)?
            .into_iter()
            .map(|v| LineObservationResult {
                v,
                redundancy: [0.0; 2],
                standardized: [None; 2],
                flagged: false,
            })
            .collect(),
    };
    Ok(LineScannerAdjustment {
        chi2: Chi2Test::of(&solution.summary, defaults.test_alpha),
        summary: solution.summary,
        check_rmse: rms_per_axis(points.iter().filter_map(|p| p.check_difference)),
        fixes,
        points,
        observations,
        check,
        snooping: (defaults.snooping_alpha, critical),
    })
}

/// The residuals at the adjusted values, without the engine's statistics.
fn adjusted_residuals(
    block: &LineScannerBlock,
    camera: &LineScannerCamera,
    fixes: &[Vec<FixResult>],
    points: &[LinePointResult],
) -> Result<Vec<Vector2<f64>>, LineScannerAdjustError> {
    let adjusted: Vec<Trajectory> = fixes
        .iter()
        .map(|fs| {
            Trajectory::new(
                fs.iter()
                    .map(|f| OrientationFix {
                        time: f.time,
                        centre_in_object: f.centre_in_object,
                        object_from_sensor: f.object_from_sensor,
                    })
                    .collect(),
            )
        })
        .collect::<Result<_, _>>()?;
    let adjusted_point: HashMap<&PointId, Vector3> = points.iter().map(|p| (&p.id, p.point_in_object)).collect();
    let mut residuals = Vec::with_capacity(block.observations.len());
    for o in &block.observations {
        let p = adjusted_point[&o.point];
        let (xy, _) = project_at(camera, &adjusted[o.strip], o.time, &p, false)?;
        residuals.push(Vector2::new(xy.x - o.x, xy.y - camera.lines[o.line].y));
    }
    Ok(residuals)
}
