//! `colinear`: the command-line front end. Thin: it parses arguments, calls
//! the library crates, prints, and maps errors to exit statuses.

use clap::{Parser, Subcommand, ValueEnum};
use colinear_formats::{read_project, write_atomic, FormatError};
use colinear_photogrammetry::{project_block, PhotogrammetryError};
use std::path::PathBuf;
use std::process::ExitCode;

/// Exit statuses, documented in README.md.
mod exit {
    /// Bad input: unreadable or invalid files, unknown ids.
    pub const BAD_INPUT: u8 = 2;
}

#[derive(Parser)]
#[command(
    name = "colinear",
    version,
    about = "Photogrammetric adjustment on the collinearity equations"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Photo coordinates of the project's known object points in its
    /// oriented photos (the collinearity equations, photo from object).
    Project {
        /// Project file (.toml or .json).
        project: PathBuf,
        /// Write the result here (atomically) instead of standard output.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = OutputFormat::Csv)]
        format: OutputFormat,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum OutputFormat {
    /// `photo,point,x,y`, photo units, y up.
    Csv,
    /// `{"projected": [...], "behind": [...]}`.
    Json,
}

#[derive(Debug)]
enum CliError {
    Format(Box<FormatError>),
    Photogrammetry(PhotogrammetryError),
}

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CliError::Format(e) => write!(f, "{e}"),
            CliError::Photogrammetry(e) => write!(f, "{e}"),
        }
    }
}

fn run_project(project: PathBuf, output: Option<PathBuf>, format: OutputFormat) -> Result<(), CliError> {
    let project = read_project(&project).map_err(|e| CliError::Format(Box::new(e)))?;
    let result = project_block(&project.block).map_err(CliError::Photogrammetry)?;
    for (photo, point) in &result.behind {
        eprintln!("warning: point {point} lies behind photo {photo}; not projected");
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
    match output {
        Some(path) => write_atomic(&path, text.as_bytes()).map_err(|e| CliError::Format(Box::new(e))),
        None => {
            print!("{text}");
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Project {
            project,
            output,
            format,
        } => run_project(project, output, format),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("colinear: error: {e}");
            ExitCode::from(exit::BAD_INPUT)
        }
    }
}
