//! `colinear generate aerial`: a seeded synthetic aerial block of any size,
//! written as a project of tables with its truth beside it.

use crate::Failure;
use colinear_formats::project_tables::write_project_tables;
use colinear_formats::{Outputs, ProjectSettings};
use colinear_geometry::{AngleUnit, RotationKind, Vector3};
use colinear_photogrammetry::synthetic::{aerial_block, AerialBlockConfig, Approximations};
use std::fmt::Write;
use std::path::PathBuf;

/// Which approximations the generated block carries.
#[derive(Clone, Copy, clap::ValueEnum, Debug, PartialEq, Eq)]
pub enum GeneratedApproximations {
    /// GNSS/IMU grade: the true orientations with normal errors
    /// (--centre-error, --angle-error).
    Gnss,
    /// None: colinear computes them.
    None,
}

/// `colinear generate aerial`.
#[derive(clap::Args, Debug)]
pub struct AerialArgs {
    /// Output directory.
    #[arg(short, long)]
    pub output: PathBuf,
    /// File stem: DIR/STEM.toml and its tables.
    #[arg(long, default_value = "block")]
    pub name: String,
    /// Number of strips.
    #[arg(long, default_value_t = 20)]
    pub strips: usize,
    /// Photos per strip.
    #[arg(long, default_value_t = 50)]
    pub photos: usize,
    /// Principal distance (mm).
    #[arg(long, default_value_t = 100.0)]
    pub c: f64,
    /// Photo scale number (flying height = c · scale).
    #[arg(long, default_value_t = 10_000.0)]
    pub scale: f64,
    /// Square format side (mm).
    #[arg(long, default_value_t = 230.0)]
    pub format: f64,
    /// Forward overlap (0..1).
    #[arg(long, default_value_t = 0.6)]
    pub forward_overlap: f64,
    /// Side overlap (0..1).
    #[arg(long, default_value_t = 0.3)]
    pub side_overlap: f64,
    /// Ground spacing of the tie points (m).
    #[arg(long, default_value_t = 180.0)]
    pub tie_spacing: f64,
    /// Terrain relief amplitude (m).
    #[arg(long, default_value_t = 60.0)]
    pub relief: f64,
    /// Photo-coordinate sigma (mm), for the weights and the noise.
    #[arg(long, default_value_t = 0.003)]
    pub sigma: f64,
    /// Control along the block's edges every N bases.
    #[arg(long, default_value_t = 4)]
    pub edge_control: usize,
    /// An interior control point every N bases and strips (0: none).
    #[arg(long, default_value_t = 10)]
    pub interior_control: usize,
    /// A check point every N bases and strips (0: none).
    #[arg(long, default_value_t = 5)]
    pub check: usize,
    /// Sigma of the weighted control, per axis X,Y,Z (m); 0 = fixed control.
    #[arg(long, value_delimiter = ',', default_values_t = [0.03, 0.03, 0.05])]
    pub control_sigma: Vec<f64>,
    /// The approximations the block carries.
    #[arg(long, value_enum, default_value_t = GeneratedApproximations::Gnss)]
    pub approximations: GeneratedApproximations,
    /// Error of the GNSS centres (m, per axis).
    #[arg(long, default_value_t = 0.5)]
    pub centre_error: f64,
    /// Error of the IMU angles (degrees).
    #[arg(long, default_value_t = 0.2)]
    pub angle_error: f64,
    /// Also observe the centres by GNSS with this sigma (m) as priors.
    #[arg(long)]
    pub gnss_prior: Option<f64>,
    /// Seed of the generator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

fn positive(name: &str, v: f64) -> Result<f64, Failure> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Failure::input(format!("--{name} {v} must be finite and > 0")))
    }
}

/// The outputs of a generator writing into `dir` (created), with its
/// truth file `dir/NAME.truth.csv` claimed before the project is written.
fn truth_claimed(dir: &std::path::Path, name: &str, force: bool) -> Result<(Outputs, std::path::PathBuf), Failure> {
    std::fs::create_dir_all(dir).map_err(|e| Failure::input(format!("{}: {e}", dir.display())))?;
    let outputs = Outputs::new(colinear_formats::recorded(), force);
    let truth = dir.join(format!("{name}.truth.csv"));
    outputs.claim(&truth).map_err(Failure::input)?;
    Ok((outputs, truth))
}

pub fn aerial(args: AerialArgs, force: bool) -> Result<(), Failure> {
    for (n, v) in [
        ("forward-overlap", args.forward_overlap),
        ("side-overlap", args.side_overlap),
    ] {
        if !(0.0..0.95).contains(&v) {
            return Err(Failure::input(format!("--{n} {v} must be in [0, 0.95)")));
        }
    }
    if args.strips == 0 || args.photos < 2 {
        return Err(Failure::input("--strips must be ≥ 1 and --photos ≥ 2"));
    }
    if args.strips.saturating_mul(args.photos) > 1_000_000 {
        return Err(Failure::input("more than a million photos: refused"));
    }
    let control_sigma = match args.control_sigma.as_slice() {
        [0.0] | [0.0, 0.0, 0.0] => None,
        [x, y, z] => Some(Vector3::new(
            positive("control-sigma", *x)?,
            positive("control-sigma", *y)?,
            positive("control-sigma", *z)?,
        )),
        other => return Err(Failure::input(format!("--control-sigma {other:?}: give X,Y,Z or 0"))),
    };
    let cfg = AerialBlockConfig {
        strips: args.strips,
        photos_per_strip: args.photos,
        c: positive("c", args.c)?,
        scale: positive("scale", args.scale)?,
        format: positive("format", args.format)?,
        forward_overlap: args.forward_overlap,
        side_overlap: args.side_overlap,
        tie_spacing: positive("tie-spacing", args.tie_spacing)?,
        relief: args.relief.abs(),
        sigma: positive("sigma", args.sigma)?,
        noise: 1.0,
        edge_control_every: args.edge_control,
        interior_control_every: args.interior_control,
        control_sigma,
        check_every: args.check,
        approximations: match args.approximations {
            GeneratedApproximations::None => Approximations::None,
            GeneratedApproximations::Gnss => Approximations::Gnss {
                centre_sigma: args.centre_error.abs(),
                angle_sigma: args.angle_error.abs().to_radians(),
            },
        },
        gnss_prior: args
            .gnss_prior
            .map(|s| positive("gnss-prior", s).map(|s| Vector3::new(s, s, s)))
            .transpose()?,
        ..AerialBlockConfig::default()
    };
    let s = aerial_block(&cfg, args.seed);
    let settings = ProjectSettings {
        angle_unit: AngleUnit::Rad,
        rotation: RotationKind::Opk,
        photo_sigma: Some(cfg.sigma),
        residual_frame: colinear_photogrammetry::adjust::ResidualFrame::Measured,
        crs: None,
    };
    let comment = format!(
        "A synthetic aerial block written by `colinear generate aerial` (seed {}):\n\
         {} strips x {} photos, c = {} mm, 1:{}, {} % / {} % overlap, {} photos, {} points, {} observations.",
        args.seed,
        cfg.strips,
        cfg.photos_per_strip,
        cfg.c,
        cfg.scale,
        cfg.forward_overlap * 100.0,
        cfg.side_overlap * 100.0,
        s.block.photos().len(),
        s.block.points().len(),
        s.block.observations().len()
    );
    let (outputs, truth_path) = truth_claimed(&args.output, &args.name, force)?;
    let project = write_project_tables(&args.output, &args.name, &s.block, &settings, &comment, &outputs)
        .map_err(Failure::input)?;
    let mut truth =
        String::from("# the true orientations and points behind the block\nkind,id,X,Y,Z,omega,phi,kappa\n");
    for (p, t) in s.block.photos().iter().zip(&s.truth.photos) {
        let c = t.centre_in_object;
        let a = RotationKind::Opk
            .params_from_matrix(t.object_from_photo.as_matrix(), AngleUnit::Rad)
            .map_err(|e| Failure::input(format!("photo {}: {e}", p.id)))?;
        let _ = writeln!(
            truth,
            "photo,{},{:?},{:?},{:?},{:?},{:?},{:?}",
            p.id, c.x, c.y, c.z, a[0], a[1], a[2]
        );
    }
    for (p, x) in s.block.points().iter().zip(&s.truth.points) {
        let _ = writeln!(truth, "point,{},{:?},{:?},{:?},,,", p.id, x.x, x.y, x.z);
    }
    outputs.write_text(&truth_path, &truth).map_err(Failure::input)?;
    outln!(
        "wrote {} ({} photos, {} points, {} observations) and {}",
        project.display(),
        s.block.photos().len(),
        s.block.points().len(),
        s.block.observations().len(),
        truth_path.display()
    );
    Ok(())
}

/// `colinear generate line-scanner`.
#[derive(clap::Args, Debug)]
pub struct LineScannerArgs {
    /// Output directory.
    #[arg(short, long)]
    pub output: PathBuf,
    /// File stem: DIR/STEM.toml and its tables.
    #[arg(long, default_value = "flight")]
    pub name: String,
    /// Number of strips.
    #[arg(long, default_value_t = 2)]
    pub strips: usize,
    /// Seconds per strip.
    #[arg(long, default_value_t = 60.0)]
    pub seconds: f64,
    /// Seconds between orientation fixes.
    #[arg(long, default_value_t = 2.0)]
    pub fix_spacing: f64,
    /// Ground spacing of the points (m).
    #[arg(long, default_value_t = 150.0)]
    pub point_spacing: f64,
    /// IMU drift (degrees per second).
    #[arg(long, default_value_t = 0.0)]
    pub imu_drift: f64,
    /// Control at every N-th point in X and Y (0: none).
    #[arg(long, default_value_t = 8)]
    pub control_every: usize,
    /// Seed of the generator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// A seeded three-line scanner flight (the simulator of
/// `colinear_photogrammetry::line_scanner::synthetic`), written as a
/// project with its truth beside it.
pub fn line_scanner(args: LineScannerArgs, force: bool) -> Result<(), Failure> {
    use colinear_photogrammetry::line_scanner::synthetic::{line_scanner_flight, LineScannerConfig};
    if args.strips == 0 || args.strips > 200 {
        return Err(Failure::input("--strips must be in 1..=200"));
    }
    let seconds = positive("seconds", args.seconds)?;
    let fix_spacing = positive("fix-spacing", args.fix_spacing)?;
    if seconds / fix_spacing > 100_000.0 || seconds > 36_000.0 {
        return Err(Failure::input(
            "more than 100,000 fixes a strip, or over 10 hours: refused",
        ));
    }
    if !args.imu_drift.is_finite() {
        return Err(Failure::input("--imu-drift must be finite"));
    }
    let cfg = LineScannerConfig {
        strips: args.strips,
        seconds,
        fix_spacing,
        point_spacing: positive("point-spacing", args.point_spacing)?,
        imu_drift: args.imu_drift.to_radians(),
        control_every: args.control_every,
        ..LineScannerConfig::default()
    };
    if cfg.grid_points().is_nan() || cfg.grid_points() > 5e6 {
        return Err(Failure::input(format!(
            "--point-spacing {} gives {:.0} terrain points: more than 5 million, refused",
            cfg.point_spacing,
            cfg.grid_points()
        )));
    }
    let (block, truth) = line_scanner_flight(&cfg, args.seed).map_err(Failure::input)?;
    let comment = format!(
        "A synthetic three-line scanner flight written by `colinear generate line-scanner` (seed {}):\n\
         {} strips of {} s at {} m/s, {} m above ground, fixes every {} s; {} points, {} observations.\n\
         The trajectory files hold the GNSS/IMU records (noisy); {}.truth.csv the true fixes and points.",
        args.seed,
        cfg.strips,
        cfg.seconds,
        cfg.speed,
        cfg.height,
        cfg.fix_spacing,
        block.points.len(),
        block.observations.len(),
        args.name
    );
    let (outputs, truth_path) = truth_claimed(&args.output, &args.name, force)?;
    let project = colinear_formats::line_scanner_writer::write_line_scanner_project(
        &block,
        "ads40_like",
        Some(cfg.fix_spacing),
        &args.output,
        &args.name,
        &comment,
        &outputs,
    )
    .map_err(Failure::input)?;
    let mut text = String::from(
        "# the true orientation fixes (omega, phi, kappa in degrees) and points behind the flight\nkind,id,time,X,Y,Z,omega,phi,kappa\n",
    );
    for (s, fixes) in block.strips.iter().zip(&truth.fixes) {
        for f in fixes {
            let c = f.centre_in_object;
            let a = RotationKind::Opk
                .params_from_matrix(f.object_from_sensor.as_matrix(), AngleUnit::Deg)
                .map_err(|e| Failure::input(format!("strip {}: {e}", s.id)))?;
            let _ = writeln!(
                text,
                "fix,{},{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
                s.id, f.time, c.x, c.y, c.z, a[0], a[1], a[2]
            );
        }
    }
    for (p, x) in block.points.iter().zip(&truth.points) {
        let _ = writeln!(text, "point,{},,{:?},{:?},{:?},,,", p.id, x.x, x.y, x.z);
    }
    outputs.write_text(&truth_path, &text).map_err(Failure::input)?;
    outln!(
        "wrote {} ({} strips, {} fixes, {} points, {} observations) and {}",
        project.display(),
        block.strips.len(),
        block.strips.iter().map(|s| s.trajectory.fixes().len()).sum::<usize>(),
        block.points.len(),
        block.observations.len(),
        truth_path.display()
    );
    Ok(())
}
