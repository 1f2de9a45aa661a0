//! Triangulation of line scanner strips (docs/line-scanner.md): the
//! trajectory's orientation fixes as unknowns, GNSS/IMU observations of
//! them as weighted priors, control, check and tie points, and image
//! observations `(strip, line, point, time, x)`.
//!
//! Each fix is one parameter block `[X0, Y0, Z0, q0, q1, q2, q3]`: the
//! centre and a unit quaternion (the chapter's matrix R(q), sensor →
//! object), with its unit-norm condition counted as the chapter counts it
//! and solved on the quaternion's tangent space (the engine's
//! `EuclideanQuaternion` manifold). A quaternion rather than three angles
//! because the attitude is interpolated (SLERP) between fixes, and angles
//! interpolate badly where they wrap; the update on the tangent space needs
//! no condition equation in the normal equations.
//!
//! An observation's residual touches the two to four fixes its time
//! interpolates and its point: the engine's sparse structure, points
//! eliminated by the Schur complement as for frames.

mod adjust;
mod check;
mod cost;
pub mod synthetic;

pub use adjust::{
    adjust_line_scanner, FixResult, LineObservationResult, LinePointResult, LineScannerAdjustError,
    LineScannerAdjustment,
};
pub use check::check_line_scanner;

use crate::{ObjectPoint, PointId, Sigma3};
use colinear_geometry::line_scanner::{LineScannerCamera, Trajectory};
use colinear_geometry::{RotationMatrix, Vector3};

/// One strip: its trajectory (the fixes' approximate values) and the GNSS
/// and IMU observations of its fixes.
#[derive(Debug, Clone, PartialEq)]
pub struct Strip {
    /// Its id.
    pub id: String,
    /// The orientation fixes, at their approximate values.
    pub trajectory: Trajectory,
    /// Per fix: a GNSS observation of its centre, with its precision.
    pub gnss: Vec<Option<(Vector3, Sigma3)>>,
    /// Per fix: an IMU observation of its attitude (sensor → object), with
    /// the precision of the small rotation between it and the fix's
    /// attitude about the object axes (radians).
    pub imu: Vec<Option<(RotationMatrix, Sigma3)>>,
}

/// An image observation of a line scanner: a point seen by one line of a
/// strip at a time, at focal-plane x (through the pixel's calibration).
#[derive(Debug, Clone, PartialEq)]
pub struct LineObservation {
    /// The strip (index into the block's strips).
    pub strip: usize,
    /// The line (index into the camera's lines).
    pub line: usize,
    /// The point.
    pub point: PointId,
    /// The time of the image line (seconds).
    pub time: f64,
    /// The measured focal-plane x (photo units).
    pub x: f64,
    /// The sigma of x, and of y across the line (photo units).
    pub sigma: f64,
}

/// A line scanner block: the camera, its strips, the object points and
/// the observations.
#[derive(Debug, Clone, PartialEq)]
pub struct LineScannerBlock {
    /// The camera (its calibration held fixed).
    pub camera: LineScannerCamera,
    /// The strips.
    pub strips: Vec<Strip>,
    /// Control, check and tie points (as for frames).
    pub points: Vec<ObjectPoint>,
    /// The observations.
    pub observations: Vec<LineObservation>,
}
