//! The chapter's applications as named operations, each starting from
//! nothing (approximate values computed) and ending with the rigorous
//! adjustment and its statistics: space resection (with or without
//! interior orientation), space intersection, monoplotting.

pub mod calibrate;
mod exterior;
mod intersection;
mod monoplot;
mod resection;

pub use exterior::{resect_exterior, resect_exterior_batch, ExteriorResection};
pub use intersection::{
    intersect, intersect_closed_form, intersect_general, Intersection, IntersectionRay, GLANCING_ANGLE,
};
pub use monoplot::{monoplot, monoplot_many, Monoplot, MonoplotSurface};
pub use resection::{other_p3p_solutions, resect, Resection, ResectionOptions};

use crate::adjust::AdjustError;
use colinear_geometry::estimate::EstimateError;
use colinear_geometry::GeometryError;
use colinear_geometry::{CameraModel, Vector2, Vector3};
use rayon::prelude::*;
use thiserror::Error;

/// One photo of a batch resection: its camera, control points and their
/// measured photo coordinates.
pub struct ResectionInput<'a> {
    /// The camera.
    pub camera: &'a CameraModel,
    /// Control points.
    pub points: &'a [Vector3],
    /// Their measured photo coordinates.
    pub xy: &'a [Vector2<f64>],
}

/// The checks every resection makes before any geometry: as many photo
/// points as control points, at least `needed`, a positive finite sigma,
/// and finite coordinates (an error names the first row that is not).
fn check_control(points: &[Vector3], xy: &[Vector2<f64>], sigma: f64, needed: usize) -> Result<(), TaskError> {
    let n = points.len();
    if n != xy.len() {
        return Err(TaskError::LengthMismatch {
            points: n,
            photo_points: xy.len(),
        });
    }
    if n < needed {
        return Err(TaskError::TooFewPoints { got: n, needed });
    }
    colinear_geometry::limits::sigma("sigma", sigma)?;
    for i in 0..n {
        colinear_geometry::limits::object_point(&points[i])
            .and_then(|()| colinear_geometry::limits::photo_point(&xy[i]))
            .map_err(|source| TaskError::BadValue {
                item: "point",
                index: i,
                source,
            })?;
    }
    Ok(())
}

/// Resects many photos in one call, in parallel (rayon); results in input order.
pub fn resect_batch(inputs: &[ResectionInput<'_>], options: &ResectionOptions) -> Vec<Result<Resection, TaskError>> {
    inputs
        .par_iter()
        .map(|i| resect(i.camera, i.points, i.xy, options))
        .collect()
}

/// Rows grouped by a dense index `0..n` (a counting sort, linear, no
/// allocation per group): group `g` owns the rows
/// `order[start[g]..start[g + 1]]`, in their given order. The batch tasks
/// group photo points by photo and rays by point so.
pub struct Groups {
    /// Where each group begins in `order`; `n + 1` entries.
    pub start: Vec<usize>,
    /// The rows, group by group.
    pub order: Vec<usize>,
}

/// Groups the rows by `index` (every value below `n`; larger ones are a
/// caller's bug and panic on the slice).
pub fn group_rows(index: &[usize], n: usize) -> Groups {
    let mut start = vec![0usize; n + 1];
    for &g in index {
        start[g + 1] += 1;
    }
    for g in 0..n {
        start[g + 1] += start[g];
    }
    let mut fill = start.clone();
    let mut order = vec![0usize; index.len()];
    for (row, &g) in index.iter().enumerate() {
        order[fill[g]] = row;
        fill[g] += 1;
    }
    Groups { start, order }
}

/// Intersects many points whose rays lie in one array, point `i` owning
/// `rays[start[i]..start[i + 1]]` (no allocation per point), in parallel.
pub fn intersect_grouped(rays: &[IntersectionRay], start: &[usize]) -> Vec<Result<Intersection, TaskError>> {
    start.par_windows(2).map(|w| intersect(&rays[w[0]..w[1]])).collect()
}

/// Intersects many points in one call, in parallel (rayon); results in input order.
pub fn intersect_batch(points: &[Vec<IntersectionRay>]) -> Vec<Result<Intersection, TaskError>> {
    points.par_iter().map(|rays| intersect(rays)).collect()
}

/// Why a task has no result.
#[derive(Debug, Error)]
pub enum TaskError {
    /// Too few points for the task (`needed` at least).
    #[error("too few points: {got} given, {needed} needed")]
    TooFewPoints {
        /// How many points (or rays) were given.
        got: usize,
        /// The least number the task works with (3 for a resection, 5 with
        /// interior unknowns, 2 for an intersection).
        needed: usize,
    },
    /// Resection with interior orientation over coplanar control: c, x0, y0
    /// cannot be separated from the exterior orientation.
    #[error(
        "control points coplanar: interior orientation undeterminable (use non-coplanar control, or fix c, x0, y0)"
    )]
    CoplanarControl,
    /// The control points lie (nearly) on a line.
    #[error("control points collinear: the photo can rotate about their line")]
    CollinearControl,
    /// No approximate value could be found.
    #[error("no approximate orientation could be computed: {0}")]
    NoApproximation(EstimateError),
    /// Ray intersection failed.
    #[error("intersection: {0}")]
    Intersection(EstimateError),
    /// The point and photo-point arrays differ in length.
    #[error("{points} points but {photo_points} photo points")]
    LengthMismatch {
        /// Object points given.
        points: usize,
        /// Photo points given.
        photo_points: usize,
    },
    /// A value of one input row (a control point, a ray) that cannot be
    /// used: not finite, or outside the documented range.
    #[error("{item} {index}: {source}")]
    BadValue {
        /// `point` or `ray`.
        item: &'static str,
        /// Its row.
        index: usize,
        /// What is wrong with it.
        source: GeometryError,
    },
    /// A value of the task as a whole (sigma, the orientation) that cannot
    /// be used.
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// A point lies behind the photo at the current orientation.
    #[error("{item} {index} lies behind the photo")]
    Behind {
        /// `control point` or `ray`.
        item: &'static str,
        /// Its row.
        index: usize,
    },
    /// The iteration did not settle.
    #[error("the {task} did not converge ({why})")]
    NotConverged {
        /// `resection`, `intersection`.
        task: &'static str,
        /// The likely cause.
        why: &'static str,
    },
    /// The one-photo block of a task could not be formed (a bug: its ids
    /// are the task's own).
    #[error("internal: {0}")]
    Block(crate::PhotogrammetryError),
    /// A state the task's code rules out (a bug).
    #[error("internal: {0}")]
    Internal(&'static str),
    /// A calibration names a parameter its camera does not have.
    #[error("{name:?} is not a parameter of the {model} camera")]
    UnknownParameter {
        /// The name given.
        name: String,
        /// The model's name.
        model: &'static str,
    },
    /// The calibrated camera in OpenCV's terms failed.
    #[error("the calibrated camera in OpenCV's terms: {0}")]
    Conversion(crate::camera_convert::ConvertError),
    /// The marks' sigma is not a positive number.
    #[error("the marks' sigma = {0} px must be a number > 0")]
    MarkSigma(f64),
    /// Too few views of the target for Zhang's closed form.
    #[error(
        "{got} view(s) of the target: Zhang's closed form needs {needed} or more in different tilts (3 with skew)"
    )]
    TooFewViews {
        /// Views given.
        got: usize,
        /// Views needed.
        needed: usize,
    },
    /// A fixed aspect ratio without fx among the unknowns, or with fy too,
    /// or for a camera without fy.
    #[error("a fixed aspect ratio ties an opencv camera's fy to fx: estimate fx, not fy")]
    AspectRatio,
    /// A calibration target whose points are not on a plane.
    #[error("the target's points are off their plane by {flatness:.1e} of its extent: a planar target is needed")]
    TargetNotPlanar {
        /// The spread off the plane over the largest spread.
        flatness: f64,
    },
    /// A mark of a point the target does not have.
    #[error("photo {photo}: point {point} is not a target point")]
    UnknownTargetPoint {
        /// The view.
        photo: crate::PhotoId,
        /// The point.
        point: crate::PointId,
    },
    /// A view whose marks give no homography.
    #[error("photo {photo}: {source}")]
    View {
        /// The view.
        photo: crate::PhotoId,
        /// Why.
        source: EstimateError,
    },
    /// The target or the marks cannot form a block (a duplicate id, a
    /// duplicate mark).
    #[error("{0}")]
    Target(Box<crate::PhotogrammetryError>),
    /// A path written for the photogrammetric camera was given another
    /// (the fixed-size resection's four-lane kernels).
    #[error(
        "the {task} takes the photogrammetric camera; a {model} camera is resected by the general resection (resect)"
    )]
    PhotogrammetricOnly {
        /// The path.
        task: &'static str,
        /// The camera's model.
        model: &'static str,
    },
    /// The closed-form intersection was given other than two rays.
    #[error("the closed form takes exactly two rays, {got} given (the least-squares intersection takes any number)")]
    TwoRaysOnly {
        /// Rays given.
        got: usize,
    },
    /// The omega-phi-kappa resection at phi = ±90°.
    #[error("phi at ±90°: omega and kappa are not separable (use a quaternion rotation)")]
    GimbalLock,
    /// The monoplot iteration did not settle on the surface.
    #[error("ray and terrain did not converge after {iterations} iterations (last height change {last_change} m)")]
    MonoplotNotConverged {
        /// Iterations spent.
        iterations: usize,
        /// The last change of height.
        last_change: f64,
    },
    /// The ray leaves the terrain model.
    #[error("the ray leaves the terrain model at ({x}, {y})")]
    OutsideTerrain {
        /// Object X where the ray leaves the model (object units).
        x: f64,
        /// Object Y where the ray leaves the model (object units).
        y: f64,
    },
    /// The rigorous adjustment failed.
    #[error(transparent)]
    Adjust(#[from] AdjustError),
}

#[cfg(test)]
mod group_tests {
    use super::*;

    #[test]
    fn rows_are_grouped_in_their_given_order() {
        let g = group_rows(&[2, 0, 2, 1, 0, 2], 4);
        assert_eq!(g.start, vec![0, 2, 3, 6, 6]);
        assert_eq!(g.order, vec![1, 4, 3, 0, 2, 5]);
        let empty = group_rows(&[], 0);
        assert_eq!((empty.start, empty.order), (vec![0], vec![]));
    }
}
