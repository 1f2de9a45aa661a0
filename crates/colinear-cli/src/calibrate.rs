//! `colinear calibrate`: a camera (OpenCV's or the photogrammetric one)
//! from a planar target, as `cv2.calibrateCamera` computes it, with the
//! adjustment's statistics.
//!
//! The calibration is written as a project (NAME.toml and its observation
//! table), adjusted as `colinear adjust` adjusts any project (results JSON
//! and report beside it), and summarised in OpenCV's terms: the camera
//! matrix, `distCoeffs`, `rvec`/`tvec` per view, the RMS reprojection
//! error, and an OpenCV calibration file that `cv2.FileStorage` reads.

use crate::adjust::{adjusted, AdjustArgs};
use crate::{Failure, Solver};
use colinear_formats::camera_files::opencv_storage_yaml;
use colinear_formats::observations_csv::read_observations_csv;
use colinear_formats::points_csv::read_points_csv;
use colinear_formats::project_writer::project_texts;
use colinear_formats::{Outputs, ProjectSettings};
use colinear_geometry::CameraModel;
use colinear_geometry::{AngleUnit, RotationKind};
use colinear_photogrammetry::adjust::ResidualFrame;
use colinear_photogrammetry::camera_convert::ImageFormat;
use colinear_photogrammetry::tasks::calibrate::{
    calibration_block, calibration_of, CalibratedModel, Calibration, CalibrationSettings, Mark,
    OPENCV_DEFAULT_ESTIMATE, PHOTOGRAMMETRIC_DEFAULT_ESTIMATE,
};
use colinear_photogrammetry::{PhotoId, PointId};
use serde_json::json;
use std::path::PathBuf;

/// The arguments of `colinear calibrate`.
#[derive(clap::Args)]
pub struct CalibrateArgs {
    /// The target's points, CSV id,X,Y,Z (on a plane; Z = 0 as OpenCV's).
    #[arg(long)]
    target: PathBuf,
    /// The marks, CSV photo,point,x,y[,sigma]: pixels, u right, v down,
    /// from the centre of the top-left pixel (OpenCV's origin).
    #[arg(long)]
    marks: PathBuf,
    /// The image width in pixels (for the OpenCV calibration file).
    #[arg(long, value_parser = crate::pixels)]
    width: Option<f64>,
    /// The image height in pixels.
    #[arg(long, value_parser = crate::pixels)]
    height: Option<f64>,
    /// The unknowns, comma-separated OpenCV names [fx,fy,cx,cy,k1,k2,p1,p2,k3:
    /// what cv2.calibrateCamera estimates by default].
    #[arg(long, value_delimiter = ',')]
    estimate: Option<Vec<String>>,
    /// The camera to estimate: opencv (pixels), or photogrammetric (c, x0,
    /// y0, k1..p2 in photo units over --width x --height pixels of
    /// --pixel-size, photo origin at the image centre).
    #[arg(long, value_enum, default_value_t = ModelArg::Opencv)]
    model: ModelArg,
    /// The pixel size in photo units (mm), with --model photogrammetric.
    #[arg(long)]
    pixel_size: Option<f64>,
    /// fy moves with fx (OpenCV's CALIB_FIX_ASPECT_RATIO; with --estimate,
    /// list fx and not fy).
    #[arg(long)]
    fix_aspect_ratio: bool,
    /// The marks' sigma in pixels where a row gives none.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    sigma: f64,
    /// The calibration project to write [default: calibration.toml beside
    /// the marks]; its results, report and OpenCV file go beside it.
    #[arg(long)]
    project: Option<PathBuf>,
    /// Iteration limit.
    #[arg(long, default_value_t = 50)]
    max_iterations: usize,
    /// Print the OpenCV values as JSON on stdout instead of the summaries.
    #[arg(long)]
    json: bool,
    /// Print nothing on success.
    #[arg(short, long)]
    quiet: bool,
    /// Write no HTML report.
    #[arg(long)]
    no_report: bool,
}

/// The camera `calibrate` estimates.
#[derive(Clone, Copy, clap::ValueEnum)]
enum ModelArg {
    /// OpenCV's, in pixels.
    Opencv,
    /// c, x0, y0, k1..p2 in photo units.
    Photogrammetric,
}

/// Runs `calibrate`.
pub fn run(args: CalibrateArgs, force: bool) -> Result<(), Failure> {
    let target: Vec<(PointId, colinear_geometry::Vector3)> = read_points_csv(&args.target)
        .map_err(Failure::input)?
        .into_iter()
        .map(|r| {
            r.point_in_object.map(|x| (PointId(r.id.clone()), x)).ok_or_else(|| {
                Failure::input(format!(
                    "{}:{}: target point {} has no coordinates",
                    args.target.display(),
                    r.line,
                    r.id
                ))
            })
        })
        .collect::<Result<_, _>>()?;
    let rows = read_observations_csv(&args.marks).map_err(Failure::input)?;
    if let Some(r) = rows.iter().find(|r| r.cov.is_some()) {
        return Err(Failure::input(format!(
            "{}:{}: a mark's covariance is not taken by calibrate; give sigma",
            args.marks.display(),
            r.line
        )));
    }
    let marks: Vec<Mark> = rows
        .iter()
        .map(|r| Mark {
            photo: PhotoId(r.photo.clone()),
            point: PointId(r.point.clone()),
            uv: r.xy,
            sigma: r.sigma,
        })
        .collect();
    let (model, defaults): (CalibratedModel, &[&str]) = match args.model {
        ModelArg::Opencv => {
            if args.pixel_size.is_some() {
                return Err(Failure::input("--pixel-size goes with --model photogrammetric"));
            }
            (CalibratedModel::OpenCv, &OPENCV_DEFAULT_ESTIMATE)
        }
        ModelArg::Photogrammetric => {
            let (Some(width), Some(height), Some(pixel_size)) = (args.width, args.height, args.pixel_size) else {
                return Err(Failure::input(
                    "--model photogrammetric needs the image: --width, --height (pixels) and --pixel-size (photo units)",
                ));
            };
            (
                CalibratedModel::Photogrammetric(ImageFormat {
                    width,
                    height,
                    pixel_size,
                }),
                &PHOTOGRAMMETRIC_DEFAULT_ESTIMATE,
            )
        }
    };
    let settings = CalibrationSettings {
        model,
        estimate: args.estimate.clone().unwrap_or_else(|| {
            defaults
                .iter()
                .filter(|n| !(args.fix_aspect_ratio && **n == "fy"))
                .map(|s| s.to_string())
                .collect()
        }),
        fix_aspect_ratio: args.fix_aspect_ratio,
        sigma_px: args.sigma,
        ..CalibrationSettings::default()
    };
    let (block, start) = calibration_block(&target, &marks, &settings)
        .map_err(|e| Failure::input(format!("{} and {}: {e}", args.target.display(), args.marks.display())))?;
    let project = args.project.clone().unwrap_or_else(|| {
        args.marks
            .parent()
            .unwrap_or_else(|| std::path::Path::new("."))
            .join("calibration.toml")
    });
    let stem = project
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "calibration".into());
    let observations = format!("{stem}.observations.csv");
    let project_settings = ProjectSettings {
        angle_unit: AngleUnit::Deg,
        rotation: RotationKind::Opk,
        photo_sigma: None,
        residual_frame: ResidualFrame::Measured,
        crs: None,
    };
    let comment = format!(
        "colinear calibrate --target {} --marks {}: the camera starts from Zhang's closed form\n{} (distortion zero); adjust it again with colinear adjust",
        args.target.display(),
        args.marks.display(),
        named_values(&start)
    );
    let (toml, csv) = project_texts(&block, &project_settings, &observations, &comment).map_err(Failure::input)?;
    // Every output refused before the first is written: the project and its
    // observations, the results and report `adjust` writes, the OpenCV file.
    let outputs = Outputs::new(colinear_formats::recorded(), force);
    let yaml_path = project.with_file_name(format!("{stem}.opencv.yml"));
    let mut planned = vec![
        project.with_file_name(&observations),
        project.clone(),
        crate::adjust::default_output(&project),
    ];
    if !args.no_report {
        planned.push(crate::adjust::with_suffix(&project, "report.html"));
    }
    if args.width.is_some() && args.height.is_some() {
        planned.push(yaml_path.clone());
    }
    for p in &planned {
        outputs.claim(p).map_err(Failure::input)?;
    }
    outputs
        .write_text(&project.with_file_name(&observations), &csv)
        .map_err(Failure::input)?;
    outputs.write_text(&project, &toml).map_err(Failure::input)?;
    let Some((project_read, adjustment)) = adjusted(AdjustArgs {
        project: project.clone(),
        output: None,
        json: false,
        quiet: args.quiet || args.json,
        max_iterations: args.max_iterations,
        time_limit: None,
        solver: Solver::Auto,
        show_config: false,
        full_covariance: false,
        report: if args.no_report { None } else { Some(None) },
        timings: false,
        tables: crate::Tables::Inline,
        force,
    })?
    else {
        return Ok(());
    };
    let c = calibration_of(project_read.block, start, adjustment, settings.model).map_err(Failure::input)?;
    let yaml = match (args.width, args.height) {
        (Some(w), Some(h)) => {
            let path = yaml_path;
            let mut comment = format!(
                "colinear calibrate: RMS reprojection error {:.6} px over {} marks in {} views",
                c.rms_px,
                c.adjustment.observations.len(),
                c.views.len()
            );
            if c.opencv_residual_px > 0.0 {
                comment.push_str(&format!(
                    "\nthe photogrammetric camera converted: largest residual {:.4} px",
                    c.opencv_residual_px
                ));
            }
            outputs
                .write(&path, opencv_storage_yaml(&c.opencv, w, h, &comment).as_bytes())
                .map_err(Failure::input)?;
            Some(path)
        }
        _ => None,
    };
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&opencv_json(&c)).unwrap_or_default());
    } else if !args.quiet {
        out!("{}", opencv_text(&c));
        outln!("project written to {}", project.display());
        if let Some(p) = yaml {
            outln!("OpenCV calibration written to {}", p.display());
        }
    }
    Ok(())
}

/// A camera's values by name, as JSON.
fn named(m: &CameraModel) -> serde_json::Value {
    let names = m.parameter_names();
    serde_json::Value::Object(
        names
            .iter()
            .zip(m.values())
            .map(|(n, v)| (n.to_string(), json!(v)))
            .collect(),
    )
}

/// The non-zero values of a camera (the first four always), as text.
fn named_values(m: &CameraModel) -> String {
    m.parameter_names()
        .iter()
        .zip(m.values())
        .enumerate()
        .filter(|(i, (_, v))| *i < 4 || *v != 0.0)
        .map(|(_, (n, v))| format!("{n} = {v:.6}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn opencv_json(c: &Calibration) -> serde_json::Value {
    json!({
        "camera_matrix": c.opencv.camera_matrix().chunks(3).map(|r| r.to_vec()).collect::<Vec<_>>(),
        "dist_coeffs": c.opencv.dist_coeffs(),
        "opencv_residual_px": c.opencv_residual_px,
        "camera": named(&c.camera),
        "rms_px": c.rms_px,
        "sigma0": c.adjustment.summary.sigma0,
        "start": named(&c.start),
        "views": c.views.iter().map(|v| json!({
            "photo": v.photo.as_str(),
            "rvec": [v.rvec.x, v.rvec.y, v.rvec.z],
            "tvec": [v.tvec.x, v.tvec.y, v.tvec.z],
        })).collect::<Vec<_>>(),
    })
}

fn opencv_text(c: &Calibration) -> String {
    use std::fmt::Write;
    let mut t = String::new();
    let _ = writeln!(t, "\nIN OPENCV'S TERMS");
    let _ = writeln!(t, "  start (Zhang)     {}", named_values(&c.start));
    if c.opencv_residual_px > 0.0 {
        let _ = writeln!(
            t,
            "  (the photogrammetric camera converted: largest residual {:.4} px)",
            c.opencv_residual_px
        );
    }
    for row in c.opencv.camera_matrix().chunks(3) {
        let _ = writeln!(
            t,
            "  camera matrix     [{:>14.6} {:>14.6} {:>14.6}]",
            row[0], row[1], row[2]
        );
    }
    let d: Vec<String> = c.opencv.dist_coeffs().iter().map(|v| format!("{v:.6e}")).collect();
    let _ = writeln!(t, "  distCoeffs        [{}]", d.join(", "));
    let _ = writeln!(t, "  RMS reprojection  {:.6} px", c.rms_px);
    let _ = writeln!(t, "  view      rvec (rad)                              tvec");
    for v in &c.views {
        let _ = writeln!(
            t,
            "  {:<8}  {:>11.7} {:>11.7} {:>11.7}   {:>11.6} {:>11.6} {:>11.6}",
            v.photo.as_str(),
            v.rvec.x,
            v.rvec.y,
            v.rvec.z,
            v.tvec.x,
            v.tvec.y,
            v.tvec.z
        );
    }
    t
}
