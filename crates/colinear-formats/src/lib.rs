//! # colinear-formats
//!
//! Readers and writers of colinear's files: the project file (TOML, or JSON
//! of the same structure; `docs/project-file.md`), CSV point lists, and
//! atomic output. Errors name the file, the line and the id.
#![cfg_attr(test, allow(clippy::unwrap_used))]
// Errors here carry file, line, id and field by design; they are cold paths,
// so their size (~128 bytes) costs nothing worth boxing for.
#![allow(clippy::result_large_err)]

mod angle_check;
pub use angle_check::implausible_angles;
pub mod bal;
pub mod camera_files;
pub mod cameras_csv;
pub mod colmap_block;
pub mod colmap_import;
pub mod colmap_model;
pub mod crs;
mod csv_util;
pub mod error;
pub mod esri_grid;
pub mod input_file;
pub mod line_scanner_csv;
pub mod line_scanner_project;
pub mod line_scanner_results;
pub mod line_scanner_writer;
pub mod observations_csv;
pub mod orientations_csv;
pub mod output_file;
pub mod photos_csv;
pub mod points_csv;
pub mod project;
pub mod project_json;
pub mod project_tables;
pub mod project_writer;
pub mod results;
pub mod results_tables;

pub use error::{FormatError, Location};
pub use input_file::{read_input, read_input_text, recorded, recording, InputFile, InputKind};
pub use line_scanner_project::LineScannerProject;
pub use output_file::{Outputs, WRITTEN_BY};
pub use project::{read_any_project, read_project, read_project_with_progress, AnyProject, Project, ProjectSettings};
