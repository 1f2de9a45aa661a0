//! # colinear-geometry
//!
//! Rotations, interior orientation, lens distortion and the collinearity
//! equations of photogrammetry, with analytic Jacobians. This crate knows no
//! solver: the adjustment engine (`colinear-lsq`) and the photogrammetric
//! tasks (`colinear-photogrammetry`) build on it.
//!
//! Conventions (the one authority is `docs/conventions.md`):
//! - R maps photo-space vectors into object space; `(Nx, Ny, D) = Rᵀ (X − X0)`;
//! - photo coordinates: origin at the fiducial centre, x right, y up, z back
//!   towards the projection centre, c > 0;
//! - angles are radians inside; [`AngleUnit`] converts at the edges.
#![cfg_attr(test, allow(clippy::unwrap_used))]

pub mod angle;
pub mod bal;
pub mod collinearity;
pub mod distortion;
pub mod error;
pub mod estimate;
pub mod interior;
pub mod limits;
pub mod linalg;
pub mod numdiff;
pub mod rotation;
pub mod terrain;

pub use angle::AngleUnit;
pub use collinearity::{
    object_from_photo_at_z, photo_from_photo_space, photo_ray, project, project_with_derivatives, project_with_matrix,
    ProjectionJacobians, Ray,
};
pub use distortion::BrownDistortion;
pub use error::GeometryError;
pub use interior::{InteriorOrientation, PixelGrid};
pub use nalgebra::Vector2;
pub use rotation::{
    AngleAxis, Matrix3, Opk, Pok, Rotation, RotationKind, RotationMatrix, RotationParameterisation, UnitQuaternion,
    Vector3,
};
