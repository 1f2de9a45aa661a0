//! `colinear import colmap` and `colinear export colmap`: a COLMAP sparse
//! model as a colinear project, and the adjusted values back into it
//! (docs/formats.md).

use crate::Failure;
use colinear_formats::colmap_block::{apply_results, Datum};
use colinear_formats::colmap_import::{import_colmap, ImportOptions};
use colinear_formats::colmap_model::{read_colmap_model, write_colmap_text};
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
    /// The CRS of the control's coordinates ("EPSG:32632"): written as the
    /// project's crs, so that it adjusts in a local frame and its results
    /// are in the CRS (docs/formats.md; needs the Python package's PROJ).
    #[arg(long, requires = "control")]
    crs: Option<String>,
    /// Hold the cameras fixed (by default their focal length and the
    /// distortion terms of their COLMAP model are unknowns, as COLMAP's
    /// bundle adjustment refines them; the principal point is fixed).
    #[arg(long)]
    fixed_cameras: bool,
}

/// `colinear import colmap`.
pub fn import(args: ImportArgs, force: bool) -> Result<(), Failure> {
    let options = ImportOptions {
        sigma: args.sigma,
        datum: match args.datum {
            DatumArg::Colmap => Datum::Colmap,
            DatumArg::None => Datum::None,
        },
        estimate_cameras: !args.fixed_cameras,
        control: args.control.clone(),
        marks: args.marks.clone(),
        crs: args.crs.clone(),
    };
    let mut outputs = colinear_formats::Outputs::new(colinear_formats::recorded(), force);
    let r = import_colmap(&args.model, &args.output, &options, &mut outputs).map_err(Failure::input)?;
    for (rig, sensors) in &r.rigs_not_kept {
        errln!("warning: rig {rig} has {sensors} sensors: its images are photos of their own, the rig not kept");
    }
    for (id, d) in &r.left_out {
        errln!(
            "warning: control point {id} lies {d:.3} from the similarity of the others: left out of it, \
             and a check point in the project (its check difference will show the error)"
        );
    }
    if r.duplicates > 0 {
        errln!(
            "warning: {} second 2D points of a 3D point in one image left out (one observation per photo)",
            r.duplicates
        );
    }
    for id in &r.unplaced {
        errln!("warning: point {id} of the control is neither a COLMAP point nor marked in 2 photos: left out");
    }
    errln!(
        "{}: {} photos, {} points, {} observations from {}",
        args.output.display(),
        r.block.photos().len(),
        r.block.points().len(),
        r.block.observations().len(),
        args.model.display()
    );
    Ok(())
}

/// The arguments of `colinear export colmap`.
#[derive(clap::Args)]
pub struct ExportArgs {
    /// The results of adjusting an imported model (`colinear adjust`;
    /// inline, or with the Parquet tables beside them).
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
pub fn export(args: ExportArgs, force: bool) -> Result<(), Failure> {
    let text = colinear_formats::read_input_text(&args.results, colinear_formats::InputKind::Results)
        .map_err(Failure::input)?;
    // The schema checked as `report` checks it: an older results file is
    // refused by name, not read into the wrong fields.
    let results = colinear_results::Results::from_json(&text)
        .map_err(|e| Failure::input(format!("{}: not colinear results: {e}", args.results.display())))?;
    let mut model = read_colmap_model(&args.model).map_err(Failure::input)?;
    let kept = apply_results(&mut model, &results, &args.results)
        .map_err(|e| Failure::input(format!("{}: {e}", args.results.display())))?;
    if !kept.is_empty() {
        errln!(
            "warning: {} points are not in the results and keep their COLMAP coordinates (first: {})",
            kept.len(),
            kept[0]
        );
    }
    if let Some((rig, sensors)) = model.rig_sensors.iter().find(|r| r.1 > 1) {
        errln!("warning: rig {rig} has {sensors} sensors: the model is written with one rig per camera");
    }
    let outputs = colinear_formats::Outputs::new(colinear_formats::recorded(), force);
    write_colmap_text(&model, &args.output, &outputs).map_err(Failure::input)?;
    errln!(
        "{}: {} cameras, {} images, {} points adjusted",
        args.output.display(),
        model.cameras.len(),
        model.images.len(),
        model.points.len() - kept.len()
    );
    Ok(())
}
