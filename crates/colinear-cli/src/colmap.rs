//! `colinear import colmap` and `colinear export colmap`: a COLMAP sparse
//! model as a colinear project, and the adjusted values back into it
//! (docs/formats.md).

use crate::Failure;
use colinear_formats::colmap_block::{apply_results, block_of_colmap, Datum};
use colinear_formats::colmap_model::{read_colmap_model, write_colmap_text};
use colinear_formats::project_writer::project_texts;
use colinear_formats::{write_atomic, ProjectSettings};
use colinear_geometry::{AngleUnit, RotationKind};
use colinear_photogrammetry::adjust::ResidualFrame;
use std::path::PathBuf;

/// How an imported model is held without control.
#[derive(Clone, Copy, clap::ValueEnum, Debug, PartialEq, Eq)]
pub enum DatumArg {
    /// As COLMAP's bundle adjustment: the first image's pose fixed, the
    /// scale by one centre coordinate of the second.
    Colmap,
    /// Nothing fixed (add control to the project).
    None,
}

/// The arguments of `colinear import colmap`.
#[derive(clap::Args)]
pub struct ImportArgs {
    /// The model's directory: cameras, images and points3D as .txt or .bin
    /// (with rigs and frames, or the older layout without).
    model: PathBuf,
    /// The project file to write; its observations go beside it
    /// (NAME.observations.csv).
    #[arg(short, long)]
    output: PathBuf,
    /// The sigma of an image point, pixels.
    #[arg(long, default_value_t = 1.0)]
    sigma: f64,
    /// How the free network is held.
    #[arg(long, value_enum, default_value_t = DatumArg::Colmap)]
    datum: DatumArg,
    /// Hold the cameras fixed (by default their focal length and the
    /// distortion terms of their COLMAP model are unknowns, as COLMAP's
    /// bundle adjustment refines them; the principal point is fixed).
    #[arg(long)]
    fixed_cameras: bool,
}

/// `colinear import colmap`.
pub fn import(args: ImportArgs) -> Result<(), Failure> {
    if !(args.sigma.is_finite() && args.sigma > 0.0) {
        return Err(Failure::input(format!("--sigma {} must be > 0", args.sigma)));
    }
    let model = read_colmap_model(&args.model).map_err(Failure::input)?;
    let datum = match args.datum {
        DatumArg::Colmap => Datum::Colmap,
        DatumArg::None => Datum::None,
    };
    let import = block_of_colmap(&model, &args.model, datum, !args.fixed_cameras).map_err(Failure::input)?;
    for (rig, sensors) in &import.rigs_not_kept {
        errln!("warning: rig {rig} has {sensors} sensors: its images are photos of their own, the rig not kept");
    }
    let settings = ProjectSettings {
        angle_unit: AngleUnit::Rad,
        rotation: RotationKind::Opk,
        photo_sigma: Some(args.sigma),
        residual_frame: ResidualFrame::Measured,
    };
    let stem = args
        .output
        .file_stem()
        .map_or("project".into(), |s| s.to_string_lossy().to_string());
    let observations = format!("{stem}.observations.csv");
    let held = match &import.datum {
        Some((first, second, axis)) => format!(
            "The free network is held as COLMAP holds it: photo {} fixed, {axis} of photo {} fixed (the scale);\n\
             the standard deviations refer to that datum.",
            first.0, second.0
        ),
        None => "Nothing holds the datum: add control points (role = \"control\") before adjusting.".to_string(),
    };
    let comment = format!(
        "colinear import colmap {}: {} cameras, {} images, {} points, {} observations (pixels, OpenCV's origin:\n\
         COLMAP's minus half a pixel; {} 2D points without a 3D point left out).\n{held}",
        args.model.display(),
        model.cameras.len(),
        model.images.len(),
        model.points.len(),
        import.block.observations().len(),
        import.untracked,
    );
    let (toml, csv) = project_texts(&import.block, &settings, &observations, &comment).map_err(Failure::input)?;
    write_atomic(&args.output.with_file_name(&observations), csv.as_bytes()).map_err(Failure::input)?;
    write_atomic(&args.output, toml.as_bytes()).map_err(Failure::input)?;
    errln!(
        "{}: {} photos, {} points, {} observations from {}",
        args.output.display(),
        import.block.photos().len(),
        import.block.points().len(),
        import.block.observations().len(),
        args.model.display()
    );
    Ok(())
}

/// The arguments of `colinear export colmap`.
#[derive(clap::Args)]
pub struct ExportArgs {
    /// The results of adjusting an imported model (`colinear adjust`,
    /// inline tables).
    results: PathBuf,
    /// The COLMAP model it was imported from: what colinear does not hold
    /// (image sizes, colours, 2D points without a 3D point) is kept from it.
    #[arg(long)]
    model: PathBuf,
    /// The directory to write the adjusted model to (text files).
    #[arg(short, long)]
    output: PathBuf,
}

/// `colinear export colmap`.
pub fn export(args: ExportArgs) -> Result<(), Failure> {
    let text = std::fs::read_to_string(&args.results)
        .map_err(|e| Failure::input(format!("{}: {e}", args.results.display())))?;
    let results: colinear_results::Results = serde_json::from_str(&text)
        .map_err(|e| Failure::input(format!("{}: not colinear results: {e}", args.results.display())))?;
    let mut model = read_colmap_model(&args.model).map_err(Failure::input)?;
    let kept =
        apply_results(&mut model, &results).map_err(|e| Failure::input(format!("{}: {e}", args.results.display())))?;
    if !kept.is_empty() {
        errln!(
            "warning: {} points are not in the results and keep their COLMAP coordinates (first: {})",
            kept.len(),
            kept[0]
        );
    }
    write_colmap_text(&model, &args.output).map_err(Failure::input)?;
    errln!(
        "{}: {} cameras, {} images, {} points adjusted",
        args.output.display(),
        model.cameras.len(),
        model.images.len(),
        model.points.len() - kept.len()
    );
    Ok(())
}
