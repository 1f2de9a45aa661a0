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
//!
//! # The collinearity equations both ways
//!
//! A vertical photo 1,520 m above the ground with c = 152 mm: project a
//! ground point into the photo, then intersect its ray with the ground plane
//! again (the chapter's second form), and check the analytic Jacobian against
//! numerical differentiation, as every derivative of colinear is.
//!
//! ```
//! use colinear_geometry::rotation::{Opk, Rotation};
//! use colinear_geometry::{numdiff, object_from_photo_at_z, project, InteriorOrientation, ProjectionJacobians, Vector3};
//!
//! let io = InteriorOrientation::new(152.0, 0.01, -0.02).unwrap();
//! let rotation = Opk::new(0.01, -0.02, 1.2); // radians
//! let centre = Vector3::new(500.0, 400.0, 1520.0);
//! let ground = Vector3::new(610.0, 350.0, 12.0);
//!
//! let mut jac = ProjectionJacobians::<3>::default();
//! let xy = project(&io, &rotation, &centre, &ground, Some(&mut jac)).unwrap();
//! let back = object_from_photo_at_z(&io, &rotation.matrix(), &centre, &xy, 12.0).unwrap();
//! assert!((back - ground).norm() < 1e-9);
//!
//! // ∂(x, y)/∂(X, Y, Z) of the object point, analytic against central
//! // differences of the increment δ.
//! let f = |d: &nalgebra::Vector3<f64>| {
//!     let q = project(&io, &rotation, &centre, &(ground + d), None).unwrap();
//!     nalgebra::Vector2::new(q.x, q.y)
//! };
//! let numeric = numdiff::jacobian(f, 1e-2);
//! assert!(numdiff::max_relative_error(&jac.d_xy_d_point, &numeric, 1e-6) < 1e-8);
//! ```
#![cfg_attr(test, allow(clippy::unwrap_used))]

pub mod angle;
pub mod bal;
pub mod camera_model;
pub mod collinearity;
pub mod distortion;
pub mod error;
pub mod estimate;
pub mod interior;
pub mod limits;
pub mod linalg;
pub mod line_scanner;
pub mod numdiff;
pub mod opencv;
pub mod rotation;
pub mod terrain;

pub use angle::AngleUnit;
pub use camera_model::{CameraModel, CameraModelKind, PHOTOGRAMMETRIC_PARAMETERS};
pub use collinearity::{
    object_from_photo_at_z, photo_from_photo_space, photo_ray, project, project_with_derivatives, project_with_matrix,
    ProjectionJacobians, Ray,
};
pub use distortion::BrownDistortion;
pub use error::GeometryError;
pub use interior::{InteriorOrientation, PixelGrid};
pub use nalgebra::Vector2;
pub use opencv::OpenCvCamera;
pub use rotation::{
    AngleAxis, Matrix3, Opk, Pok, Rotation, RotationKind, RotationMatrix, RotationParameterisation, UnitQuaternion,
    Vector3,
};
