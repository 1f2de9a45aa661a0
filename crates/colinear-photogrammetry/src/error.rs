//! Errors of the photogrammetric layer: geometry errors with the photo and
//! point they concern, and inconsistencies of the image block.

use crate::{CameraId, PhotoId, PointId};
use colinear_geometry::GeometryError;
use thiserror::Error;

/// What went wrong, naming the cameras, photos and points involved.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PhotogrammetryError {
    /// Two cameras share an id.
    #[error("duplicate camera id {0}")]
    DuplicateCamera(CameraId),
    /// A camera's treatments do not match its model's parameters.
    #[error("camera {camera}: {got} parameter treatments for the {expected} parameters of its model")]
    CameraTreatments {
        /// The camera.
        camera: CameraId,
        /// The model's parameter count.
        expected: usize,
        /// The treatments given.
        got: usize,
    },
    /// Two photos share an id.
    #[error("duplicate photo id {0}")]
    DuplicatePhoto(PhotoId),
    /// Two object points share an id.
    #[error("duplicate point id {0}")]
    DuplicatePoint(PointId),
    /// A photo names a camera that does not exist.
    #[error("photo {photo}: unknown camera {camera}")]
    UnknownCamera {
        /// The photo.
        photo: PhotoId,
        /// The camera it names.
        camera: CameraId,
    },
    /// An observation names a photo that does not exist.
    #[error("observation of point {point}: unknown photo {photo}")]
    UnknownPhoto {
        /// The photo named.
        photo: PhotoId,
        /// The point.
        point: PointId,
    },
    /// An observation names a point that does not exist.
    #[error("observation in photo {photo}: unknown point {point}")]
    UnknownPoint {
        /// The photo.
        photo: PhotoId,
        /// The point named.
        point: PointId,
    },
    /// The same point is measured twice in the same photo.
    #[error("point {point} is measured twice in photo {photo}")]
    DuplicateObservation {
        /// The photo.
        photo: PhotoId,
        /// The point.
        point: PointId,
    },
    /// A task needs the exterior orientation of a photo that has none.
    #[error("photo {0} has no exterior orientation: give it known = {{X0 = …, …}} (or approx), or adjust the block and project with its results")]
    PhotoNotOriented(PhotoId),
    /// A geometric failure for one photo and point.
    #[error("photo {photo}, point {point}: {source}")]
    Geometry {
        /// The photo.
        photo: PhotoId,
        /// The point.
        point: PointId,
        /// What failed.
        source: GeometryError,
    },
}
