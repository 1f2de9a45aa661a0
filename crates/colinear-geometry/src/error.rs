//! Errors of the geometry layer. Variants carry the values that caused them;
//! higher layers attach photo and point ids.

use thiserror::Error;

/// Why a geometric computation has no (trustworthy) answer.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GeometryError {
    /// The object point lies behind the camera or in its principal plane:
    /// the photo-space depth `D` (third component of `Rᵀ (X − X0)`) must be negative.
    #[error("point behind the camera (photo-space depth D = {depth} must be < 0)")]
    PointBehindCamera {
        /// The photo-space depth D.
        depth: f64,
    },
    /// The middle angle of a Cardan sequence is at ±90°: the first and third
    /// angles are not separable.
    #[error("gimbal lock: {parameterisation} middle angle at ±90° (cos = {cos_middle:e})")]
    GimbalLock {
        /// `"opk"` (phi at ±90°) or `"pok"` (omega at ±90°).
        parameterisation: &'static str,
        /// Cosine of the middle angle.
        cos_middle: f64,
    },
    /// The principal distance c must be finite and positive.
    #[error("principal distance c = {c} must be finite and > 0")]
    InvalidPrincipalDistance {
        /// The offending value.
        c: f64,
    },
    /// A value that must be finite is NaN or infinite.
    #[error("{what} is not finite ({value})")]
    NonFinite {
        /// Which quantity.
        what: &'static str,
        /// The value as given (NaN or ±inf).
        value: f64,
    },
    /// A finite value beyond the documented range of inputs (`limits`).
    #[error("{what} = {value:e} is outside the range colinear accepts [{min:e}, {max:e}]")]
    OutOfRange {
        /// Which quantity.
        what: &'static str,
        /// The value as given, in the unit of the quantity.
        value: f64,
        /// The lower bound.
        min: f64,
        /// The upper bound.
        max: f64,
    },
    /// A quaternion of (near) zero norm cannot represent a rotation.
    #[error("quaternion has zero norm")]
    ZeroQuaternion,
    /// A matrix that should be a rotation is not orthonormal with det = +1.
    #[error("not a rotation matrix (|R Rᵀ − I| = {orthogonality_error:e}, det = {det})")]
    NotARotation {
        /// Largest entry of `|R Rᵀ − I|`.
        orthogonality_error: f64,
        /// Determinant.
        det: f64,
    },
    /// The iterative inversion of the lens distortion did not converge
    /// (the point lies beyond the radius where the model folds over).
    #[error("lens distortion not invertible at ({x}, {y}) after {iterations} iterations")]
    DistortionNotInvertible {
        /// Reduced ideal x (photo units).
        x: f64,
        /// Reduced ideal y (photo units).
        y: f64,
        /// Iterations spent.
        iterations: usize,
    },
    /// The denominator `1 + k4 r² + k5 r⁴ + k6 r⁶` of OpenCV's rational
    /// distortion vanishes at this normalised point: the model has a pole.
    #[error("rational distortion has a pole at the normalised point ({x}, {y})")]
    DistortionPole {
        /// Normalised x' = X/Z.
        x: f64,
        /// Normalised y' = Y/Z.
        y: f64,
    },
    /// The photo ray is parallel to the plane Z = const it should meet.
    #[error("photo ray parallel to the plane Z = {z}")]
    RayParallelToPlane {
        /// The plane's height.
        z: f64,
    },
    /// The photo ray meets the plane Z = const behind the camera.
    #[error("photo ray meets the plane Z = {z} behind the camera")]
    IntersectionBehindCamera {
        /// The plane's height.
        z: f64,
    },
    /// Pixel sizes must be finite and positive.
    #[error("pixel size ({x}, {y}) must be finite and > 0")]
    InvalidPixelSize {
        /// Pixel width (photo units).
        x: f64,
        /// Pixel height (photo units).
        y: f64,
    },
    /// An angle unit name that is none of rad, deg, gon.
    #[error("unknown angle unit {0:?} (expected rad, deg or gon)")]
    UnknownAngleUnit(String),
    /// A rotation kind name that is none of opk, pok, quaternion, angle_axis.
    #[error("unknown rotation {0:?} (expected opk, pok, quaternion or angle_axis)")]
    UnknownRotationKind(String),
    /// A rotation given with the wrong number of parameters.
    #[error("{kind} rotation takes {expected} parameters, got {got}")]
    WrongParameterCount {
        /// The rotation kind.
        kind: &'static str,
        /// Its number of parameters.
        expected: usize,
        /// The number given.
        got: usize,
    },
    /// OpenCV's distCoeffs of a length OpenCV does not define.
    #[error("OpenCV distCoeffs has 4, 5, 8, 12 or 14 values, got {0}")]
    DistortionCount(usize),
}
