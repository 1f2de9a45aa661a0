//! Why a line scanner's geometry has no answer.

use crate::GeometryError;
use thiserror::Error;

/// Why a line scanner's geometry has no (trustworthy) answer.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum LineScannerError {
    /// A trajectory needs two fixes or more.
    #[error("a trajectory needs at least 2 orientation fixes, got {fixes}")]
    TooFewFixes {
        /// The number given.
        fixes: usize,
    },
    /// Fix times must be finite and strictly increasing.
    #[error("orientation fix {index}: time {time} is not finite and after the previous fix's {previous}")]
    FixTime {
        /// The fix (0-based).
        index: usize,
        /// Its time.
        time: f64,
        /// The previous fix's time.
        previous: f64,
    },
    /// A fix's centre is not finite.
    #[error("orientation fix {index}: the centre is not finite")]
    FixCentre {
        /// The fix (0-based).
        index: usize,
    },
    /// Two neighbouring fixes' attitudes differ by more than SLERP can
    /// interpolate unambiguously.
    #[error("orientation fixes {index} and {}: attitudes differ by {angle} rad (at most {max} between fixes)", .index + 1)]
    AttitudeStep {
        /// The first of the two fixes.
        index: usize,
        /// The angle between them (rad).
        angle: f64,
        /// The largest accepted (rad).
        max: f64,
    },
    /// A time outside the trajectory: its pose would be extrapolated.
    #[error("time {time} is outside the trajectory [{first}, {last}]")]
    OutsideTrajectory {
        /// The time asked.
        time: f64,
        /// The first fix's time.
        first: f64,
        /// The last fix's time.
        last: f64,
    },
    /// A line's x(pixel) polynomial is empty, not finite, or not monotone
    /// over its pixels.
    #[error("line {line}: {problem}")]
    PixelPolynomial {
        /// The line's name.
        line: String,
        /// What is wrong.
        problem: &'static str,
    },
    /// The camera has no lines, or two with one name.
    #[error("line scanner camera: {0}")]
    Lines(&'static str),
    /// A frame-geometry failure (the point behind the sensor, a bad c).
    #[error(transparent)]
    Geometry(#[from] GeometryError),
}
