//! # colinear-formats
//!
//! Readers and writers of colinear's files: the project file (TOML, or JSON
//! of the same structure; `docs/project-file.md`), CSV point lists, and
//! atomic output. Errors name the file, the line and the id.
#![cfg_attr(test, allow(clippy::unwrap_used))]

pub mod atomic;
pub mod error;
pub mod project;
pub mod points_csv;

pub use atomic::write_atomic;
pub use error::{FormatError, Location};
pub use project::{read_project, Project, ProjectSettings};
