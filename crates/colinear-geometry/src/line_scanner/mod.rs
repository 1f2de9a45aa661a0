//! A line scanner (pushbroom) sensor: CCD lines in the focal plane of one
//! lens, and an exterior orientation that is a function of time
//! (docs/line-scanner.md).
//!
//! The chapter introduces the quaternion rotation for such a sensor (the
//! ADS40): each image line has its own orientation, and the attitude moves
//! a little from one line to the next. Here:
//!
//! - [`LineScannerCamera`]: principal distance c and the lines ([`CcdLine`]),
//!   each at its focal-plane offset y with a polynomial x(pixel);
//! - [`Trajectory`]: orientation fixes (time, centre, attitude), the centre
//!   interpolated by Lagrange's cubic through the four nearest fixes and the
//!   attitude by SLERP between the two around t, with the Jacobians of the
//!   interpolated pose with respect to each fix;
//! - [`project_at`]: collinearity of a point seen at time t (the frame
//!   equations with the pose at t), with its Jacobians;
//! - [`sightings`]: object → image, the times at which a line sees a point
//!   (a one-dimensional root search in time).
//!
//! Attitudes are rotation matrices R (sensor → object, as every rotation in
//! colinear) updated by a left 3-parameter increment `R ← Exp(δ) R`; files
//! give them as quaternions or angles.

mod camera;
mod error;
mod projection;
mod trajectory;

pub use camera::{CcdLine, LineScannerCamera};
pub use error::LineScannerError;
pub use projection::{project_at, sightings, LineJacobians, Sighting};
pub use trajectory::{InterpolatedPose, OrientationFix, Trajectory};
