//! # colinear-photogrammetry
//!
//! The photogrammetric data model (cameras, photos, object points, the
//! image block) and the chapter's tasks, joining the geometry of
//! `colinear-geometry` with the engine of `colinear-lsq`.
//!
//! Conventions: `docs/conventions.md`. Ids are strings in files and the
//! newtypes [`CameraId`], [`PhotoId`], [`PointId`] here.
#![cfg_attr(test, allow(clippy::unwrap_used))]

pub mod adjust;
pub mod bal;
pub mod block;
pub mod error;
pub mod ids;
pub mod projection;
pub mod synthetic;
pub mod tasks;

pub use block::{
    Camera, ExteriorOrientation, ImageBlock, ImageObservation, ObjectPoint, ObservationPrecision, OrientationPrior,
    OrientationState, Photo, PointRole, Treatment, CAMERA_PARAMETERS,
};
pub use error::PhotogrammetryError;
pub use ids::{CameraId, PhotoId, PointId};
pub use projection::{project_block, BlockProjection, ProjectedPoint};
