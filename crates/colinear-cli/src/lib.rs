//! `colinear`: the command-line front end. Thin: it parses arguments, calls
//! the library crates, prints, and maps errors to exit statuses (README.md).
//! A library so that the Python package's `colinear` command runs the very
//! same code ([`run`]).
#![cfg_attr(test, allow(clippy::unwrap_used))]
// The readers' errors carry file, line, id and field (colinear-formats
// allows their size for the same reason): cold paths, nothing to box for.
#![allow(clippy::result_large_err)]

/// `print!` that survives a closed pipe: see [`emit`].
macro_rules! out {
    ($($t:tt)*) => { $crate::emit($crate::Stream::Out, format_args!($($t)*)) };
}

/// `println!` that survives a closed pipe: see [`emit`].
macro_rules! outln {
    ($($t:tt)*) => { $crate::emit($crate::Stream::Out, format_args!("{}\n", format_args!($($t)*))) };
}

/// `eprintln!` that survives a closed pipe: see [`emit`].
macro_rules! errln {
    ($($t:tt)*) => { $crate::emit($crate::Stream::Err, format_args!("{}\n", format_args!($($t)*))) };
}

mod adjust;
mod bal;
mod calibrate;
mod camera;
mod colmap;
pub mod examples;
mod generate;
mod line_scanner;
mod progress;
mod project;
mod summary;
mod tasks;

use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// Where [`emit`] writes.
#[derive(Clone, Copy, PartialEq)]
pub(crate) enum Stream {
    Out,
    Err,
}

/// Writes to standard output or error. When the reader has gone
/// (`colinear bal FILE | head`), the program ends quietly with status 141,
/// as the default SIGPIPE ends other tools (`println!` would panic; the
/// workspace forbids the unsafe code that restores the signal). Any other
/// failure to write standard output is one line on standard error and
/// status 1. Results files are written atomically, so none is left half
/// written.
pub(crate) fn emit(stream: Stream, args: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let written = match stream {
        Stream::Out => std::io::stdout().lock().write_fmt(args),
        Stream::Err => std::io::stderr().lock().write_fmt(args),
    };
    if let Err(e) = written {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(exit::BROKEN_PIPE.into());
        }
        if stream == Stream::Out {
            let _ = writeln!(std::io::stderr(), "colinear: cannot write to standard output: {e}");
        }
        std::process::exit(1);
    }
}

/// Exit statuses, documented in README.md.
pub mod exit {
    /// The reader of standard output went away (128 + SIGPIPE, as the
    /// shell reports a tool the signal ended).
    pub const BROKEN_PIPE: u8 = 141;
    /// Bad input: unreadable or invalid files, unknown ids, bad approximations.
    pub const BAD_INPUT: u8 = 2;
    /// The block is not solvable (counts, structure or rank).
    pub const NOT_SOLVABLE: u8 = 3;
    /// The iteration did not converge.
    pub const NOT_CONVERGED: u8 = 4;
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
    /// Let outputs replace existing files that colinear did not write (an
    /// input of the run is never replaced; docs/reliability.md).
    #[arg(long, global = true)]
    force: bool,
}

/// How each iteration's linear system is solved.
#[derive(Clone, Copy, ValueEnum, Debug)]
pub enum Solver {
    /// Schur complement; dense or sparse reduced solve, whichever the
    /// symbolic analysis finds cheaper (sparse beyond 2000 reduced unknowns).
    Auto,
    /// Schur complement on the object points, dense Cholesky.
    DenseSchur,
    /// Schur complement, sparse Cholesky (faer), symbolic analysis once.
    SparseSchur,
    /// Full normal equations, dense Cholesky (the reference; small blocks).
    DenseNormal,
    /// Conjugate gradients with the Schur–Jacobi preconditioner on the
    /// reduced system (inexact steps, as Ceres' ITERATIVE_SCHUR).
    Iterative,
}

impl From<Solver> for colinear_lsq::LinearSolver {
    fn from(s: Solver) -> Self {
        use colinear_lsq::LinearSolver as L;
        match s {
            Solver::Auto => L::Auto,
            Solver::DenseSchur => L::DenseSchur,
            Solver::SparseSchur => L::SparseSchur,
            Solver::DenseNormal => L::DenseNormal,
            Solver::Iterative => L::Iterative,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Adjust the image block of a project and write the results (JSON).
    Adjust {
        /// Project file (.toml or .json).
        project: PathBuf,
        /// Results file [default: beside the project, NAME.results.json].
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Print the results JSON on stdout instead of the text summary.
        #[arg(long)]
        json: bool,
        /// Print nothing on success (errors still go to stderr).
        #[arg(short, long)]
        quiet: bool,
        /// Iteration limit.
        #[arg(long, default_value_t = 50)]
        max_iterations: usize,
        /// Wall-clock limit in seconds: no new iteration starts after it.
        #[arg(long, value_name = "SECONDS", value_parser = seconds)]
        time_limit: Option<f64>,
        /// Linear solver.
        #[arg(long, value_enum, default_value_t = Solver::Auto)]
        solver: Solver,
        /// Print the effective configuration and exit.
        #[arg(long)]
        show_config: bool,
        /// Add the full covariance matrix of all unknowns to the results
        /// (small blocks: it has u² entries).
        #[arg(long)]
        full_covariance: bool,
        /// HTML report [default: beside the project, NAME.report.html].
        #[arg(long)]
        report: Option<PathBuf>,
        /// Write no HTML report.
        #[arg(long, conflicts_with = "report")]
        no_report: bool,
        /// Print the seconds spent per phase on stderr.
        #[arg(long)]
        timings: bool,
        /// Where the per-photo, per-point and per-observation results go.
        #[arg(long, value_enum, default_value_t = Tables::Auto)]
        tables: Tables,
    },
    /// Bundle adjustment of a BAL problem (Bundle Adjustment in the Large):
    /// Levenberg–Marquardt with the Schur complement, Ceres-like stopping
    /// rules; prints cost, step and time per iteration.
    Bal {
        /// The BAL file: text, or bzip2-compressed text (.bz2, recognised by its content).
        file: PathBuf,
        /// Iteration limit.
        #[arg(long, default_value_t = 100)]
        max_iterations: usize,
        /// Linear solver.
        #[arg(long, value_enum, default_value_t = Solver::Auto)]
        solver: Solver,
        /// Threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Leave out observations whose point lies behind the camera at the
        /// start (default: keep them, as Ceres does).
        #[arg(long)]
        drop_behind: bool,
        /// Wall-clock limit in seconds: no new iteration starts after it
        /// (termination time_limit, exit 4).
        #[arg(long, value_name = "SECONDS", value_parser = seconds)]
        time_limit: Option<f64>,
        /// Write σ0 and the covariance blocks of every camera and point
        /// (minimal-constraint datum: camera 0's pose and one translation
        /// component of camera 1) to this JSON file.
        #[arg(long, value_name = "FILE")]
        covariance: Option<PathBuf>,
    },
    /// Calibrate a camera (OpenCV's, or with --model photogrammetric the
    /// photogrammetric one) from a planar target, as cv2.calibrateCamera
    /// does: Zhang's closed form, then the rigorous bundle; writes the
    /// calibration project, its results and report, and an OpenCV
    /// calibration file (with --width, --height).
    Calibrate(calibrate::CalibrateArgs),
    /// Write a seeded synthetic project (a block of known truth).
    Generate {
        #[command(subcommand)]
        what: GenerateCommand,
    },
    /// Models from other programs as projects: `colinear import colmap DIR -o project.toml`.
    Import {
        #[command(subcommand)]
        what: ImportCommand,
    },
    /// Adjusted values back into other programs' models: `colinear export
    /// colmap RESULTS.json --model DIR -o OUT`.
    Export {
        #[command(subcommand)]
        what: ExportCommand,
    },
    /// Cameras from other programs: `colinear camera convert FILE`.
    Camera {
        #[command(subcommand)]
        what: CameraCommand,
    },
    /// Write a bundled example (its project file and tables) into a
    /// directory; without NAME, list the examples.
    Example {
        /// aerial, pair, projection or line-scanner.
        name: Option<String>,
        /// Directory to write into.
        #[arg(short, long, default_value = ".")]
        output: PathBuf,
    },
    /// Render the HTML report again from saved results.
    Report {
        /// Results file written by `colinear adjust`.
        results: PathBuf,
        /// Report file [default: NAME.report.html for NAME.results.json,
        /// else RESULTS with .html; a file there that colinear did not
        /// write is not overwritten].
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// The verdict before solving: counts of equations and unknowns, and
    /// structural defects.
    Check {
        /// Project file (.toml or .json).
        project: PathBuf,
        /// Print JSON (verdict, equations, unknowns, redundancy, findings).
        #[arg(long)]
        json: bool,
    },
    /// Space resection of every photo in PHOTO_POINTS from the control points
    /// it measures (approximations computed; ≥ 3 points, ≥ 5 with --estimate-io).
    Resect {
        #[command(flatten)]
        common: TaskArgs,
        /// Control points, CSV id,X,Y,Z.
        #[arg(long)]
        control: PathBuf,
        /// Estimate the focal length and principal point too (c, x0, y0, or an
        /// OpenCV camera's fx, fy, cx, cy).
        #[arg(long)]
        estimate_io: bool,
        /// Approximate orientations (a flight plan, GNSS/IMU), CSV
        /// photo,X0,Y0,Z0 and the --rotation parameters in --angle-unit;
        /// photos not in it are approximated from their control.
        #[arg(long, value_name = "FILE")]
        approx: Option<PathBuf>,
    },
    /// Space intersection of every point in PHOTO_POINTS from the oriented
    /// photos that measure it.
    Intersect {
        #[command(flatten)]
        common: TaskArgs,
        /// Orientations, CSV photo,X0,Y0,Z0 and the --rotation parameters.
        #[arg(long)]
        orientations: PathBuf,
        /// The chapter's closed form of two rays only (Z from the base
        /// and the rays, then X, Y; no least squares, no statistics); a
        /// point measured in other than two photos is an error row.
        #[arg(long)]
        closed_form: bool,
    },
    /// Object coordinates of every photo point in PHOTO_POINTS on a height
    /// (--z) or a terrain model (--dtm, ESRI ASCII grid).
    Monoplot {
        #[command(flatten)]
        common: TaskArgs,
        /// Orientations, CSV photo,X0,Y0,Z0 and the --rotation parameters.
        #[arg(long)]
        orientations: PathBuf,
        /// The height of the plane to cut the rays with.
        #[arg(long, allow_hyphen_values = true)]
        z: Option<f64>,
        /// Terrain model (ESRI ASCII grid).
        #[arg(long)]
        dtm: Option<PathBuf>,
        /// Sigma of the terrain heights.
        #[arg(long, default_value_t = 0.0)]
        dtm_sigma: f64,
    },
    /// Photo coordinates of the project's known object points in its
    /// oriented photos (the collinearity equations, photo from object).
    Project {
        /// Project file (.toml or .json).
        project: PathBuf,
        /// Write the result here (atomically) instead of standard output.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = project::OutputFormat::Csv)]
        format: project::OutputFormat,
    },
}

/// Where `adjust` writes the per-photo, per-point and per-observation results.
#[derive(Clone, Copy, ValueEnum, Debug, PartialEq, Eq)]
pub enum Tables {
    /// Parquet tables above 20,000 observations, else everything in the JSON.
    Auto,
    /// Everything in the results JSON.
    Inline,
    /// Parquet tables beside the JSON (NAME.photos/points/observations.parquet).
    Parquet,
}

/// What `colinear camera` does.
#[derive(Subcommand)]
enum CameraCommand {
    /// The cameras of an OpenCV calibration (FileStorage .yml/.json) or of
    /// COLMAP's cameras.txt as colinear [[camera]] tables, each exact where
    /// a relabelling exists, else fitted with its residual in pixels; with
    /// --to opencv, a project's camera as an OpenCV calibration.
    Convert(camera::ConvertArgs),
}

/// What `colinear import` reads.
#[derive(Subcommand)]
enum ImportCommand {
    /// A COLMAP sparse model (text or binary, with rigs and frames or
    /// without) as a project: its cameras as OpenCV cameras, its images as
    /// photos with their poses as approximations, its 3D points as tie
    /// points, an observation per tracked 2D point (pixels, OpenCV's
    /// origin); the free network held by the seven degrees of freedom
    /// COLMAP's bundle adjustment fixes.
    Colmap(colmap::ImportArgs),
}

/// What `colinear export` writes.
#[derive(Subcommand)]
enum ExportCommand {
    /// The adjusted values of an imported COLMAP model written into that
    /// model (poses, cameras, 3D points; the rest as it was), as COLMAP's
    /// text files.
    Colmap(colmap::ExportArgs),
}

/// What `colinear generate` writes.
#[derive(Subcommand)]
enum GenerateCommand {
    /// An aerial block: strips of photos at a photo scale with overlap,
    /// terrain, tie points, control and check points, noisy photo
    /// coordinates, GNSS-grade or no approximations; a project of tables.
    Aerial(generate::AerialArgs),
    /// A three-line scanner flight (ADS40-like): strips with attitude
    /// wobble, GNSS/IMU records with noise and optional IMU drift, terrain,
    /// control, check and tie points; a line scanner project with its truth.
    LineScanner(generate::LineScannerArgs),
}

/// Output format of the task commands.
#[derive(Clone, Copy, ValueEnum)]
pub enum OutputFormat {
    /// One row per result.
    Csv,
    /// A list of objects.
    Json,
}

/// Arguments shared by resect, intersect and monoplot.
#[derive(clap::Args)]
struct TaskArgs {
    /// The camera of every photo: c=…,x0=…,y0=…[,k1=…,k2=…,k3=…,p1=…,p2=…,b1=…,b2=…,aspect=…]
    /// (photo units), model=opencv,fx=…,fy=…,cx=…,cy=…[,skew=…,k1=…,…] (pixels), or
    /// an OpenCV calibration file (.yml/.yaml/.json, pixels); photos in --cameras take
    /// theirs from there.
    #[arg(long, required_unless_present = "cameras")]
    camera: Option<String>,
    /// Interior orientation per photo, CSV photo,c[,x0,y0,k1,k2,k3,p1,p2,b1,b2,aspect].
    #[arg(long)]
    cameras: Option<PathBuf>,
    /// Measured photo points, CSV photo,point,x,y[,sigma].
    #[arg(long)]
    photo_points: PathBuf,
    /// Unit of every angle in and out (rad, deg, gon), radians as
    /// everywhere in colinear.
    #[arg(long, default_value = "rad")]
    angle_unit: String,
    /// Rotation parameters of the orientations file (opk: omega,phi,kappa;
    /// pok: phi,omega,kappa; quaternion: q0,q1,q2,q3).
    #[arg(long, default_value = "opk")]
    rotation: String,
    /// Photo-coordinate sigma where the CSV gives none, in the camera's
    /// units: photo units for the photogrammetric camera [default 0.005],
    /// pixels for an OpenCV camera [default 1].
    #[arg(long)]
    sigma: Option<f64>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = OutputFormat::Csv)]
    format: OutputFormat,
    /// Write here (atomically) instead of standard output.
    #[arg(short, long)]
    output: Option<PathBuf>,
}

impl TaskArgs {
    fn common(self, force: bool) -> Result<tasks::Common, Failure> {
        let camera = self
            .camera
            .as_deref()
            .map(tasks::parse_camera)
            .transpose()
            .map_err(Failure::input)?;
        let cameras = match &self.cameras {
            None => Default::default(),
            Some(p) => colinear_formats::cameras_csv::read_cameras_csv(p)
                .map_err(Failure::input)?
                .into_iter()
                .map(|(_, id, io)| (id, io.into()))
                .collect(),
        };
        let angle_unit = self.angle_unit.parse().map_err(Failure::input)?;
        let rotation = self.rotation.parse().map_err(Failure::input)?;
        if let Some(s) = self.sigma.filter(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(Failure::input(format!("--sigma {s} must be > 0 (the camera's units)")));
        }
        Ok(tasks::Common {
            camera,
            cameras,
            photo_points: self.photo_points,
            angle_unit,
            rotation,
            sigma: self.sigma,
            format: self.format,
            output: self.output,
            force,
        })
    }
}

/// A time limit: finite seconds ≥ 0 (`-1` or `nan` is no limit to read as
/// "none").
fn seconds(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 => Ok(v),
        _ => Err(format!("{s:?} is not a number of seconds >= 0")),
    }
}

/// An image size: finite pixels ≥ 1.
pub(crate) fn pixels(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 1.0 => Ok(v),
        _ => Err(format!("{s:?} is not a size in pixels (>= 1)")),
    }
}

/// A failure with its exit status; the message is one line for stderr.
pub struct Failure {
    /// Exit status.
    pub status: u8,
    /// One-line reason.
    pub message: String,
}

impl Failure {
    /// Bad input.
    pub fn input(e: impl std::fmt::Display) -> Self {
        Failure {
            status: exit::BAD_INPUT,
            message: e.to_string(),
        }
    }
}

/// Runs the command line `args` (program name first) and returns the exit status.
pub fn run(args: Vec<String>) -> u8 {
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { exit::BAD_INPUT } else { 0 };
        }
    };
    let force = cli.force;
    // Every file the command reads is recorded, so that none of its outputs
    // replaces one (colinear_formats::output_file).
    let (result, _) = colinear_formats::recording(|| dispatch(cli.command, force));
    match result {
        Ok(()) => 0,
        Err(f) => {
            errln!("colinear: {}", f.message.replace('\n', " "));
            f.status
        }
    }
}

/// Writes a command's text output to `path` under `outputs`' policy (a CSV
/// marked as colinear's in a comment), or prints it on standard output.
pub(crate) fn emit_output(
    outputs: &colinear_formats::Outputs,
    path: Option<&std::path::Path>,
    text: &str,
    csv: bool,
) -> Result<(), Failure> {
    match path {
        Some(p) if csv => outputs.write_text(p, text).map_err(Failure::input),
        Some(p) => outputs.write(p, text.as_bytes()).map_err(Failure::input),
        None => {
            out!("{text}");
            Ok(())
        }
    }
}

fn dispatch(command: Command, force: bool) -> Result<(), Failure> {
    match command {
        Command::Project {
            project,
            output,
            format,
        } => project::run(project, output, format, force),
        Command::Check { project, json } => adjust::check(project, json),
        Command::Resect {
            common,
            control,
            estimate_io,
            approx,
        } => common
            .common(force)
            .and_then(|c| tasks::run_resect(c, &control, estimate_io, approx.as_deref())),
        Command::Intersect {
            common,
            orientations,
            closed_form,
        } => common
            .common(force)
            .and_then(|c| tasks::run_intersect(c, &orientations, closed_form)),
        Command::Monoplot {
            common,
            orientations,
            z,
            dtm,
            dtm_sigma,
        } => common
            .common(force)
            .and_then(|c| tasks::run_monoplot(c, &orientations, z, dtm, dtm_sigma)),
        Command::Adjust {
            project,
            output,
            json,
            quiet,
            max_iterations,
            time_limit,
            solver,
            show_config,
            full_covariance,
            report,
            no_report,
            timings,
            tables,
        } => adjust::adjust(adjust::AdjustArgs {
            project,
            output,
            json,
            quiet,
            max_iterations,
            time_limit,
            solver,
            show_config,
            full_covariance,
            report: if no_report { None } else { Some(report) },
            timings,
            tables,
            force,
        }),
        Command::Report { results, output } => adjust::report(results, output, force),
        Command::Calibrate(args) => calibrate::run(args, force),
        Command::Example { name, output } => examples::run(name, output, force),
        Command::Camera {
            what: CameraCommand::Convert(args),
        } => camera::convert(args, force),
        Command::Import {
            what: ImportCommand::Colmap(args),
        } => colmap::import(args, force),
        Command::Export {
            what: ExportCommand::Colmap(args),
        } => colmap::export(args, force),
        Command::Generate {
            what: GenerateCommand::Aerial(args),
        } => generate::aerial(args, force),
        Command::Generate {
            what: GenerateCommand::LineScanner(args),
        } => generate::line_scanner(args, force),
        Command::Bal {
            file,
            max_iterations,
            solver,
            threads,
            drop_behind,
            covariance,
            time_limit,
        } => bal::run(bal::BalArgs {
            file,
            max_iterations,
            solver,
            threads,
            drop_behind,
            covariance,
            time_limit,
            force,
        }),
    }
}
