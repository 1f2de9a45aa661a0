//! `colinear camera convert FILE`: the cameras of an OpenCV calibration
//! (FileStorage YAML or JSON) or of COLMAP's cameras.txt as colinear
//! `[[camera]]` tables, with how exactly each converts.

use crate::Failure;
use colinear_formats::camera_files::{read_colmap_cameras, read_opencv_storage, CameraRecord};
use colinear_formats::write_atomic;
use colinear_photogrammetry::camera_convert::{photogrammetric_from_opencv, ImageFormat};
use colinear_photogrammetry::CAMERA_PARAMETERS;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// `camera convert` arguments.
#[derive(clap::Args, Debug)]
pub struct ConvertArgs {
    /// An OpenCV calibration (.yml, .yaml, .json, as cv2.FileStorage writes
    /// it) or COLMAP's cameras.txt.
    pub file: PathBuf,
    /// Pixel size in the photo units wanted (e.g. 0.004 for 4 µm pixels in
    /// mm) [default: 1, photo units are pixels].
    #[arg(long)]
    pub pixel_size: Option<f64>,
    /// Write the tables to this file (atomically) instead of stdout.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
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

/// Runs `camera convert`.
pub fn convert(args: ConvertArgs) -> Result<(), Failure> {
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
            write_atomic(p, t.as_bytes()).map_err(Failure::input)?;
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
