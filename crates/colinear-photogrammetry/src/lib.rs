//! # colinear-photogrammetry
//!
//! The photogrammetric data model (cameras, photos, object points, the
//! image block) and the chapter's tasks, joining the geometry of
//! `colinear-geometry` with the engine of `colinear-lsq`.
//!
//! Conventions: `docs/conventions.md`. Ids are strings in files and the
//! newtypes [`CameraId`], [`PhotoId`], [`PointId`] here.
//!
//! # A block adjustment
//!
//! A seeded synthetic aerial block (two strips, noisy observations, GNSS-grade
//! approximations), the verdict before solving, then the rigorous adjustment
//! with its statistics:
//!
//! ```
//! use colinear_photogrammetry::adjust::{adjust, check, AdjustedRotation, AdjustmentSettings};
//! use colinear_photogrammetry::synthetic::{aerial, AerialConfig};
//! use colinear_lsq::Verdict;
//!
//! let s = aerial(&AerialConfig::default(), 7);
//! let before = check(&s.block, AdjustedRotation::Opk);
//! assert_eq!(before.verdict, Verdict::Controllable);
//!
//! let a = adjust(&s.block, &AdjustmentSettings::default()).unwrap();
//! assert!(a.converged());
//! let sigma0 = a.summary.sigma0.unwrap(); // noise drawn with the a-priori sigma
//! assert!((0.7..1.3).contains(&sigma0), "{sigma0}");
//! let p = &a.photos[0];
//! assert!(p.std().iter().all(|s| *s > 0.0)); // X0, Y0, Z0, omega, phi, kappa
//! ```
#![cfg_attr(test, allow(clippy::unwrap_used))]

pub mod adjust;
pub mod bal;
pub mod block;
pub mod camera_convert;
pub mod error;
pub mod georeference;
pub mod ids;
pub mod line_scanner;
pub mod projection;
pub mod sigma3;
pub mod synthetic;
pub mod tasks;

pub use block::{
    Camera, ExteriorOrientation, ImageBlock, ImageObservation, ObjectPoint, ObservationPrecision, OrientationPrior,
    OrientationState, Photo, PointRole, Treatment, CAMERA_PARAMETERS,
};
pub use error::PhotogrammetryError;
pub use ids::{CameraId, PhotoId, PointId};
pub use projection::{project_block, BlockProjection, ProjectedPoint};
pub use sigma3::Sigma3;
