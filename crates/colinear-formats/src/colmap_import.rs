//! A COLMAP model written as a colinear project (`colinear import colmap`,
//! `colinear.import_colmap`): the model's block ([`crate::colmap_block`]),
//! brought onto ground control where it is given
//! ([`colinear_photogrammetry::georeference`]), written with its
//! observations beside it and a comment that says how the datum is held.

use crate::colmap_block::{block_of_colmap, Datum};
use crate::colmap_model::read_colmap_model;
use crate::project_writer::project_texts;
use crate::{recording, FormatError, Outputs, ProjectSettings};
use colinear_geometry::{AngleUnit, RotationKind, Vector2};
use colinear_photogrammetry::adjust::ResidualFrame;
use colinear_photogrammetry::georeference::{georeference, GroundPoint};
use colinear_photogrammetry::{ImageBlock, ImageObservation, ObservationPrecision, PhotoId, PointId, PointRole};
use std::path::{Path, PathBuf};

/// What an import takes besides the model.
#[derive(Debug, Clone)]
pub struct ImportOptions {
    /// The sigma of an image point, pixels.
    pub sigma: f64,
    /// How the free network is held when no control is given.
    pub datum: Datum,
    /// The cameras' focal length and model terms unknowns (else fixed).
    pub estimate_cameras: bool,
    /// Ground control and check points, CSV `id,X,Y,Z[,role][,sX,sY,sZ]`.
    pub control: Option<PathBuf>,
    /// Their marks, CSV `photo,point,x,y[,sigma]` in COLMAP's pixels.
    pub marks: Option<PathBuf>,
    /// The CRS of the control's coordinates (`[project] crs` of the
    /// project written; docs/formats.md): the model is brought onto the
    /// control in the grid, which serves as approximations, and adjusted
    /// in the local frame. Needs control.
    pub crs: Option<String>,
}

/// What an import did, for its caller to say.
#[derive(Debug, Clone)]
pub struct ImportReport {
    /// The block written.
    pub block: ImageBlock,
    /// The observations file written beside the project.
    pub observations: PathBuf,
    /// How the datum is held, in words (also the project's comment).
    pub datum: String,
    /// Control points left out of the similarity (now check points) and
    /// their distance from the others' similarity.
    pub left_out: Vec<(String, f64)>,
    /// Ground points neither in the model nor marked in two photos.
    pub unplaced: Vec<String>,
    /// Rigs of several sensors whose images are photos of their own.
    pub rigs_not_kept: Vec<(u32, u32)>,
    /// 2D points without a 3D point, left out.
    pub untracked: usize,
    /// Second 2D points of a 3D point in one image, left out.
    pub duplicates: usize,
}

/// The ground points of a control table (tie rows and rows without
/// coordinates are not ground points).
fn ground_points(control: &Path) -> Result<Vec<GroundPoint>, FormatError> {
    Ok(crate::points_csv::read_points_csv(control)?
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
        .collect())
}

/// Marks in COLMAP's pixels as observations in OpenCV's (half a pixel
/// less). A mark on an image the model does not have is refused by file
/// and line (#29: it was dropped, and the warning blamed its point).
fn marks_of(path: &Path, block: &ImageBlock) -> Result<Vec<ImageObservation>, FormatError> {
    let rows = crate::observations_csv::read_observations_csv(path)?;
    if let Some(o) = rows.iter().find(|o| block.photo(&PhotoId(o.photo.clone())).is_none()) {
        return Err(FormatError::InvalidValue {
            at: crate::Location {
                path: path.to_path_buf(),
                line: Some(o.line),
            },
            entry: "mark",
            id: o.point.clone(),
            field: "photo".into(),
            problem: format!("{:?} is no image of the COLMAP model (its NAME in images.txt)", o.photo),
        });
    }
    Ok(rows
        .into_iter()
        .map(|o| ImageObservation {
            photo: PhotoId(o.photo),
            point: PointId(o.point),
            xy_in_photo: o.xy - Vector2::new(0.5, 0.5),
            precision: o
                .sigma
                .map_or(ObservationPrecision::Default, ObservationPrecision::Sigma),
        })
        .collect())
}

/// Reads the COLMAP model in `model_dir` and writes it as the project
/// `output` (its observations as `STEM.observations.csv` beside it) under
/// `outputs`' policy, which learns every file the import read (the
/// model's, the control's, the marks'), so that none is replaced.
pub fn import_colmap(
    model_dir: &Path,
    output: &Path,
    options: &ImportOptions,
    outputs: &mut Outputs,
) -> Result<ImportReport, FormatError> {
    let (prepared, inputs) = recording(|| prepare_import(model_dir, output, options));
    outputs.add_inputs(inputs);
    let (report, toml, csv) = prepared?;
    outputs.check(&report.observations)?;
    outputs.check(output)?;
    outputs.write_text(&report.observations, &csv)?;
    outputs.write_text(output, &toml)?;
    Ok(report)
}

/// Everything [`import_colmap`] does but writing: the report, the project's
/// text and its observations'.
fn prepare_import(
    model_dir: &Path,
    output: &Path,
    options: &ImportOptions,
) -> Result<(ImportReport, String, String), FormatError> {
    if options.crs.is_some() && options.control.is_none() {
        return Err(FormatError::InvalidValue {
            at: crate::Location {
                path: output.to_path_buf(),
                line: None,
            },
            entry: "import",
            id: model_dir.display().to_string(),
            field: "crs".into(),
            problem: "needs control: a COLMAP model's own frame is in no CRS".into(),
        });
    }
    if !(options.sigma.is_finite() && options.sigma > 0.0) {
        return Err(FormatError::InvalidValue {
            at: crate::Location::in_memory(),
            entry: "import",
            id: String::new(),
            field: "sigma".into(),
            problem: format!("{} must be > 0 (pixels)", options.sigma),
        });
    }
    let model = read_colmap_model(model_dir)?;
    let datum = if options.control.is_some() {
        Datum::None
    } else {
        options.datum
    };
    let import = block_of_colmap(&model, model_dir, datum, options.estimate_cameras)?;
    let mut block = import.block;
    let (mut left_out, mut unplaced) = (Vec::new(), Vec::new());
    let held = match (&options.control, &import.datum) {
        (Some(control), _) => {
            let marks = options
                .marks
                .as_deref()
                .map(|m| marks_of(m, &block))
                .transpose()?
                .unwrap_or_default();
            let ground = ground_points(control)?;
            if let (Some(crs), Some(g)) = (&options.crs, ground.first()) {
                // The similarity is fitted in the CRS's own coordinates.
                crate::crs::refuse_geographic(crs, g.point_in_object).map_err(|e| FormatError::InvalidValue {
                    at: crate::Location {
                        path: control.clone(),
                        line: None,
                    },
                    entry: "import",
                    id: model_dir.display().to_string(),
                    field: "crs".into(),
                    problem: e.to_string(),
                })?;
            }
            let g = georeference(&block, &ground, &marks).map_err(|source| FormatError::Georeference {
                    path: control.clone(),
                    source: Box::new(source),
                })?;
            let (r, t) = (&g.rotation, &g.translation);
            let fit: Vec<String> = g.fit.iter().map(|(id, d)| format!("{} {d:.3}", id.0)).collect();
            let mut text = format!(
                "The control holds the datum. Brought onto the control of {} by the similarity X = s R X_colmap + t,\n\
                 s = {:.9}, R = [{:.9} {:.9} {:.9}; {:.9} {:.9} {:.9}; {:.9} {:.9} {:.9}], t = ({:.4}, {:.4}, {:.4});\n\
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
                text.push_str(&format!(
                    "\nControl point {} lies {d:.3} off the others' similarity: a check point here.",
                    id.0
                ));
                left_out.push((id.0.clone(), *d));
            }
            unplaced = g.unplaced.iter().map(|p| p.0.clone()).collect();
            block = g.block;
            text
        }
        (None, Some((first, second, axis))) => format!(
            "The free network is held by the seven degrees of freedom COLMAP's bundle adjustment fixes: photo {} fixed,\n\
             {axis} of photo {} fixed (the scale; COLMAP fixes a component of its translation instead, docs/formats.md);\n\
             the standard deviations refer to this datum.",
            first.0, second.0
        ),
        (None, None) => "Nothing holds the datum: add control points (role = \"control\") before adjusting.".into(),
    };
    let settings = ProjectSettings {
        angle_unit: AngleUnit::Rad,
        rotation: RotationKind::Opk,
        photo_sigma: Some(options.sigma),
        residual_frame: ResidualFrame::Measured,
        crs: options.crs.clone(),
    };
    let stem = output
        .file_stem()
        .map_or("project".into(), |s| s.to_string_lossy().to_string());
    let observations = format!("{stem}.observations.csv");
    let comment = format!(
        "colinear import colmap {}: {} cameras, {} images, {} points, {} observations (pixels, OpenCV's origin:\n\
         COLMAP's minus half a pixel; {} 2D points without a 3D point left out).\n{held}",
        model_dir.display(),
        model.cameras.len(),
        model.images.len(),
        model.points.len(),
        block.observations().len(),
        import.untracked,
    );
    let (toml, csv) = project_texts(&block, &settings, &observations, &comment)?;
    let observations = output.with_file_name(&observations);
    let report = ImportReport {
        block,
        observations,
        datum: held,
        left_out,
        unplaced,
        rigs_not_kept: import.rigs_not_kept,
        untracked: import.untracked,
        duplicates: import.duplicates,
    };
    Ok((report, toml, csv))
}
