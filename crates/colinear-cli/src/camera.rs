//! `colinear camera convert FILE`: the cameras of an OpenCV calibration
//! (FileStorage YAML or JSON) or of COLMAP's cameras.txt as colinear
//! `[[camera]]` tables, with how exactly each converts; with `--to opencv`,
//! a project's camera as an OpenCV calibration.

use crate::Failure;
use colinear_formats::camera_files::{opencv_storage_yaml, read_colmap_cameras, read_opencv_storage, CameraRecord};
use colinear_formats::Outputs;
use colinear_geometry::CameraModel;
use colinear_photogrammetry::camera_convert::{opencv_from_photogrammetric, photogrammetric_from_opencv, ImageFormat};
use colinear_photogrammetry::CAMERA_PARAMETERS;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Which description `camera convert` writes.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Target {
    /// colinear [[camera]] tables, from an OpenCV or COLMAP file.
    #[default]
    Colinear,
    /// An OpenCV calibration (FileStorage YAML), from a project's camera.
    Opencv,
}

/// `camera convert` arguments.
#[derive(clap::Args, Debug)]
pub struct ConvertArgs {
    /// An OpenCV calibration (.yml, .yaml, .json, as cv2.FileStorage writes
    /// it) or COLMAP's cameras.txt; with --to opencv, a project file.
    pub file: PathBuf,
    /// What to write.
    #[arg(long, value_enum, default_value_t = Target::Colinear)]
    pub to: Target,
    /// With --to opencv: the project's camera [default: its only one].
    #[arg(long)]
    pub camera: Option<String>,
    /// With --to opencv: the image width in pixels.
    #[arg(long, value_parser = crate::pixels)]
    pub width: Option<f64>,
    /// With --to opencv: the image height in pixels.
    #[arg(long, value_parser = crate::pixels)]
    pub height: Option<f64>,
    /// Pixel size in the photo units wanted (e.g. 0.004 for 4 µm pixels in
    /// mm) [default: 1, photo units are pixels].
    #[arg(long)]
    pub pixel_size: Option<f64>,
    /// Write the tables to this file (atomically) instead of stdout.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// The largest residual in pixels a fitted conversion may leave (the
    /// tolerance of a project's `[[camera]] file =`); above it the
    /// conversion is refused, naming the camera.
    #[arg(long, value_name = "PX", default_value_t = 0.1)]
    pub max_residual: f64,
}

/// A fitted conversion's residual checked against `--max-residual`.
fn within_tolerance(args: &ConvertArgs, camera: &str, max_px: f64, rms_px: f64) -> Result<(), Failure> {
    if max_px > args.max_residual {
        return Err(Failure::input(format!(
            "{}: camera {camera}: the converted camera leaves residuals up to {} px (RMS {} px), more than \
             --max-residual {} px: the other model cannot express this lens (raise --max-residual to accept it)",
            args.file.display(),
            px(max_px),
            px(rms_px),
            args.max_residual
        )));
    }
    Ok(())
}

fn records(path: &Path) -> Result<Vec<CameraRecord>, Failure> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("yml" | "yaml" | "json") => Ok(vec![read_opencv_storage(path).map_err(Failure::input)?]),
        Some("txt") => read_colmap_cameras(path).map_err(Failure::input),
        _ => Err(Failure::input(format!(
            "{}: unknown camera file (expected an OpenCV .yml/.yaml/.json or COLMAP's cameras.txt)",
            path.display()
        ))),
    }
}

/// A project's camera as an OpenCV calibration over `--width` x `--height`
/// pixels of `--pixel-size`.
fn to_opencv(args: &ConvertArgs) -> Result<String, Failure> {
    let (Some(width), Some(height), Some(ps)) = (args.width, args.height, args.pixel_size) else {
        return Err(Failure::input(
            "--to opencv needs the image: --width, --height (pixels) and --pixel-size (photo units)",
        ));
    };
    let project = colinear_formats::read_project(&args.file).map_err(Failure::input)?;
    let cameras = project.block.cameras();
    let camera = match &args.camera {
        Some(id) => cameras
            .iter()
            .find(|c| c.id.as_str() == id)
            .ok_or_else(|| Failure::input(format!("{}: no camera {id}", args.file.display())))?,
        None if cameras.len() == 1 => &cameras[0],
        None => {
            return Err(Failure::input(format!(
                "{}: {} cameras; name one with --camera",
                args.file.display(),
                cameras.len()
            )))
        }
    };
    let format = ImageFormat {
        width,
        height,
        pixel_size: ps,
    };
    let io = match camera.model {
        CameraModel::Photogrammetric(io) => io,
        CameraModel::OpenCv(cam) => {
            let comment = format!(
                "colinear camera convert --to opencv {} (camera {}, an opencv camera already): exact",
                args.file.display(),
                camera.id
            );
            return Ok(opencv_storage_yaml(&cam, width, height, &comment));
        }
    };
    let c = opencv_from_photogrammetric(&io, &format)
        .map_err(|e| Failure::input(format!("{}: camera {}: {e}", args.file.display(), camera.id)))?;
    within_tolerance(args, camera.id.as_str(), c.max_residual_px, c.rms_residual_px)?;
    let how = if c.exact {
        "exact (a relabelling)".to_string()
    } else {
        format!(
            "fitted: largest residual {}, RMS {} px",
            px(c.max_residual_px),
            px(c.rms_residual_px)
        )
    };
    let comment = format!(
        "colinear camera convert --to opencv {} (camera {}, {width} x {height} px of {ps}): {how}",
        args.file.display(),
        camera.id
    );
    Ok(opencv_storage_yaml(&c.camera, width, height, &comment))
}

/// A residual in pixels, with the digits it has.
fn px(v: f64) -> String {
    if v < 1e-3 {
        format!("{v:.1e}")
    } else {
        format!("{v:.4}")
    }
}

/// Runs `camera convert`.
pub fn convert(args: ConvertArgs, force: bool) -> Result<(), Failure> {
    if !(args.max_residual.is_finite() && args.max_residual >= 0.0) {
        return Err(Failure::input(format!(
            "--max-residual {} must be finite and >= 0 (pixels)",
            args.max_residual
        )));
    }
    if args.to == Target::Opencv {
        let text = to_opencv(&args)?;
        return match &args.output {
            Some(p) => {
                let outputs = Outputs::new(colinear_formats::recorded(), force);
                outputs.write(p, text.as_bytes()).map_err(Failure::input)?;
                outln!("calibration written to {}", p.display());
                Ok(())
            }
            None => {
                out!("{text}");
                Ok(())
            }
        };
    }
    if args.camera.is_some() || args.width.is_some() || args.height.is_some() {
        return Err(Failure::input(
            "--camera, --width and --height go with --to opencv (an OpenCV or COLMAP file gives its own image size)",
        ));
    }
    let ps = args.pixel_size.unwrap_or(1.0);
    if !(ps.is_finite() && ps > 0.0) {
        return Err(Failure::input(format!("--pixel-size {ps} must be finite and > 0")));
    }
    let units = if args.pixel_size.is_some() {
        format!("photo units: {ps} per pixel")
    } else {
        "photo units: pixels (give --pixel-size for mm)".to_string()
    };
    let mut t = String::new();
    let _ = writeln!(t, "# colinear camera convert {} ({units})", args.file.display());
    for r in records(&args.file)? {
        let format = ImageFormat {
            width: r.width,
            height: r.height,
            pixel_size: ps,
        };
        let c = photogrammetric_from_opencv(&r.camera, &format)
            .map_err(|e| Failure::input(format!("{}: camera {}: {e}", args.file.display(), r.id)))?;
        within_tolerance(&args, &r.id, c.max_residual_px, c.rms_residual_px)?;
        let how = if c.exact {
            "exact (a relabelling)".to_string()
        } else {
            let px = |v: f64| {
                if v < 1e-3 {
                    format!("{v:.1e}")
                } else {
                    format!("{v:.4}")
                }
            };
            format!(
                "fitted: largest residual {} px, RMS {} px over a {} x {} px format",
                px(c.max_residual_px),
                px(c.rms_residual_px),
                r.width,
                r.height
            )
        };
        let _ = writeln!(t, "\n# camera {}: {how}\n[[camera]]\nid = {}", r.id, toml_string(&r.id));
        let io = c.camera;
        let mut values = vec![io.c, io.x0, io.y0];
        values.extend(io.distortion.to_array());
        for (i, (n, v)) in CAMERA_PARAMETERS.iter().zip(values).enumerate() {
            if i < 3 || v != 0.0 {
                let _ = writeln!(t, "{n} = {v:?}");
            }
        }
    }
    match &args.output {
        Some(p) => {
            let outputs = Outputs::new(colinear_formats::recorded(), force);
            outputs.write_text(p, &t).map_err(Failure::input)?;
            outln!("cameras written to {}", p.display());
        }
        None => out!("{t}"),
    }
    Ok(())
}

/// A TOML string, quoted with the escapes it needs.
fn toml_string(s: &str) -> String {
    let mut q = String::from("\"");
    for ch in s.chars() {
        match ch {
            '"' => q.push_str("\\\""),
            '\\' => q.push_str("\\\\"),
            c if c.is_control() => {
                let _ = write!(q, "\\u{:04X}", c as u32);
            }
            c => q.push(c),
        }
    }
    q.push('"');
    q
}
