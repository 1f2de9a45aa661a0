//! `colinear project`: photo coordinates of known points in oriented photos.

use crate::Failure;
use clap::ValueEnum;
use colinear_formats::{read_any_project, recording, AnyProject, Outputs};
use colinear_photogrammetry::project_block;
use std::path::PathBuf;

/// Output format of `colinear project`.
#[derive(Clone, Copy, ValueEnum)]
pub enum OutputFormat {
    /// `photo,point,x,y`, photo units, y up (a line scanner's:
    /// `strip,line,point,time,x,pixel`).
    Csv,
    /// `{"projected": [...], "behind": [...]}`.
    Json,
}

pub fn run(path: PathBuf, output: Option<PathBuf>, format: OutputFormat, force: bool) -> Result<(), Failure> {
    let (project, inputs) = recording(|| read_any_project(&path, &|_| ()));
    let project = project.map_err(Failure::input)?;
    let outputs = Outputs::new(inputs, force);
    if let Some(o) = &output {
        outputs.claim(o).map_err(Failure::input)?;
    }
    let project = match project {
        AnyProject::Frames(p) => *p,
        AnyProject::LineScanner(p) => return crate::line_scanner::project(&p, output, format, &outputs),
    };
    let project = crate::adjust::in_local_frame(project)?;
    let result = project_block(&project.block).map_err(|e| Failure::input(format!("{}: {e}", path.display())))?;
    for (photo, point) in &result.behind {
        errln!("warning: point {point} lies behind photo {photo}; not projected");
    }
    let text = match format {
        OutputFormat::Csv => {
            let mut s = String::from("photo,point,x,y\n");
            for p in &result.projected {
                s.push_str(&format!(
                    "{},{},{:.6},{:.6}\n",
                    p.photo, p.point, p.xy_in_photo.x, p.xy_in_photo.y
                ));
            }
            s
        }
        OutputFormat::Json => {
            let projected: Vec<_> = result
                .projected
                .iter()
                .map(|p| serde_json::json!({"photo": p.photo.as_str(), "point": p.point.as_str(), "x": p.xy_in_photo.x, "y": p.xy_in_photo.y}))
                .collect();
            let behind: Vec<_> = result
                .behind
                .iter()
                .map(|(ph, pt)| serde_json::json!({"photo": ph.as_str(), "point": pt.as_str()}))
                .collect();
            let mut s = serde_json::to_string_pretty(&serde_json::json!({"projected": projected, "behind": behind}))
                .unwrap_or_default();
            s.push('\n');
            s
        }
    };
    crate::emit_output(&outputs, output.as_deref(), &text, matches!(format, OutputFormat::Csv))
}
