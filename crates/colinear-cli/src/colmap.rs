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
    /// Ground control and check points, CSV id,X,Y,Z[,role][,sX,sY,sZ]
    /// (role control or check; sigmas make control weighted): the network
    /// is brought onto them by a 7-parameter similarity and the control
    /// holds the datum. A point is placed in the network by its COLMAP
    /// POINT3D_ID or by its marks.
    #[arg(long)]
    control: Option<PathBuf>,
    /// Marks of the ground points, CSV photo,point,x,y: photo the COLMAP
    /// image NAME, x, y in COLMAP's pixels (the centre of the top-left
    /// pixel at 0.5, 0.5).
    #[arg(long, requires = "control")]
    marks: Option<PathBuf>,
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
    let datum = match (args.datum, &args.control) {
        (_, Some(_)) | (DatumArg::None, None) => Datum::None,
        (DatumArg::Colmap, None) => Datum::Colmap,
    };
    let mut import = block_of_colmap(&model, &args.model, datum, !args.fixed_cameras).map_err(Failure::input)?;
    let mut georeferenced = String::new();
    if let Some(control) = &args.control {
        let g = georeferenced_block(&import.block, control, args.marks.as_deref())?;
        let fit: Vec<String> = g.fit.iter().map(|(id, d)| format!("{} {d:.3}", id.0)).collect();
        let (r, t) = (&g.rotation, &g.translation);
        georeferenced = format!(
            "\nBrought onto the control of {} by the similarity X = s R X_colmap + t, s = {:.9},\n\
             R = [{:.9} {:.9} {:.9}; {:.9} {:.9} {:.9}; {:.9} {:.9} {:.9}], t = ({:.4}, {:.4}, {:.4});\n\
             its control points and their distances from it: {}.",
            control.display(),
            g.scale,
            r[(0, 0)],
            r[(0, 1)],
            r[(0, 2)],
            r[(1, 0)],
            r[(1, 1)],
            r[(1, 2)],
            r[(2, 0)],
            r[(2, 1)],
            r[(2, 2)],
            t.x,
            t.y,
            t.z,
            fit.join(", ")
        );
        for (id, d) in &g.left_out {
            errln!(
                "warning: control point {} lies {d:.3} from the similarity of the others: left out of it, \
                 and a check point in the project (its check difference will show the error)",
                id.0
            );
            georeferenced.push_str(&format!(
                "\nControl point {} lies {d:.3} off the others' similarity: a check point here.",
                id.0
            ));
        }
        for id in &g.unplaced {
            errln!(
                "warning: point {} of {} is neither a COLMAP point nor marked in 2 photos: left out",
                id.0,
                control.display()
            );
        }
        import.block = g.block;
    }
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
        None if args.control.is_some() => "The control holds the datum.".to_string(),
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
    ) + &georeferenced;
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

/// The imported network on its control: the ground points of `control`,
/// their marks from `marks` (COLMAP's pixels moved by half a pixel to
/// OpenCV's, as the observations are).
fn georeferenced_block(
    free: &colinear_photogrammetry::ImageBlock,
    control: &std::path::Path,
    marks: Option<&std::path::Path>,
) -> Result<colinear_photogrammetry::georeference::Georeferenced, Failure> {
    use colinear_photogrammetry::georeference::{georeference, GroundPoint};
    use colinear_photogrammetry::{ImageObservation, ObservationPrecision, PhotoId, PointId, PointRole};
    let ground: Vec<GroundPoint> = colinear_formats::points_csv::read_points_csv(control)
        .map_err(Failure::input)?
        .into_iter()
        .filter(|r| r.role != PointRole::Tie)
        .filter_map(|r| {
            Some(GroundPoint {
                id: PointId(r.id),
                point_in_object: r.point_in_object?,
                role: r.role,
                sigma: r.sigma,
            })
        })
        .collect();
    let marks: Vec<ImageObservation> = match marks {
        None => Vec::new(),
        Some(p) => colinear_formats::observations_csv::read_observations_csv(p)
            .map_err(Failure::input)?
            .into_iter()
            .map(|o| ImageObservation {
                photo: PhotoId(o.photo),
                point: PointId(o.point),
                xy_in_photo: o.xy - colinear_geometry::Vector2::new(0.5, 0.5),
                precision: o
                    .sigma
                    .map_or(ObservationPrecision::Default, ObservationPrecision::Sigma),
            })
            .collect(),
    };
    georeference(free, &ground, &marks).map_err(|e| Failure::input(format!("{}: {e}", control.display())))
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
