//! The project file (`docs/project-file.md`): TOML, or JSON of the same
//! structure. Reading is two steps: serde into raw tables (syntax, unknown
//! fields), then validation into the image block (values, ids), every error
//! naming file, line and id.

use crate::angle_check::implausible_angles;
use crate::input_file::{read_input_text, InputKind};
use crate::observations_csv::{for_each_located_observation, ObservationRow};
use crate::photos_csv::read_photos_csv;
use crate::points_csv::read_points_csv;
use crate::{FormatError, Location};
use colinear_geometry::limits;
use colinear_geometry::opencv::OPENCV_PARAMETERS;
use colinear_geometry::{
    AngleUnit, BrownDistortion, CameraModel, CameraModelKind, InteriorOrientation, RotationKind, RotationMatrix,
    Vector2, Vector3,
};
use colinear_photogrammetry::adjust::ResidualFrame;
use colinear_photogrammetry::{
    Camera, CameraId, ExteriorOrientation, ImageBlock, ImageObservation, ObjectPoint, ObservationPrecision,
    OrientationPrior, OrientationState, Photo, PhotoId, PointId, PointRole, Sigma3, Treatment, CAMERA_PARAMETERS,
};
use nalgebra::Matrix3;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Settings of the `[project]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct ProjectSettings {
    /// Unit of every angle in the file and in the results.
    pub angle_unit: AngleUnit,
    /// Rotation parameterisation of every orientation in the file.
    pub rotation: RotationKind,
    /// A-priori sigma of photo coordinates (photo units) where none is given.
    pub photo_sigma: Option<f64>,
    /// Where photo residuals are formed (`residual_frame`, [measured]).
    pub residual_frame: ResidualFrame,
    /// The CRS of the object coordinates (`crs`, as PROJ reads it:
    /// "EPSG:32632"); None: a Cartesian frame of the user's.
    pub crs: Option<String>,
}

/// A project read and validated.
#[derive(Debug, Clone)]
pub struct Project {
    /// The file it came from.
    pub path: PathBuf,
    /// `[project]` settings.
    pub settings: ProjectSettings,
    /// Cameras, photos, points and observations.
    pub block: ImageBlock,
    /// Set when the block's coordinates are those of the local frame of
    /// `settings.crs` ([`crate::crs::local_project`]); None: as in the file.
    pub frame: Option<crate::crs::LocalFrame>,
}

#[derive(Debug, Clone)]
pub(crate) enum RawId {
    Text(String),
    Integer(i64),
}

/// An id is text or a whole number; anything else is named for what it
/// is (#29: serde's untagged enum said "did not match any variant of
/// untagged enum RawId" for `id = 1.5`).
impl<'de> Deserialize<'de> for RawId {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = RawId;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("an id: text or a whole number")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<RawId, E> {
                Ok(RawId::Text(v.to_string()))
            }
            fn visit_string<E: serde::de::Error>(self, v: String) -> Result<RawId, E> {
                Ok(RawId::Text(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<RawId, E> {
                Ok(RawId::Integer(v))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<RawId, E> {
                i64::try_from(v)
                    .map(RawId::Integer)
                    .map_err(|_| E::custom(format!("id {v} is too large a number (give it as text)")))
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<RawId, E> {
                Err(E::custom(format!(
                    "id {v} is not a whole number: an id is text or a whole number (quote it: \"{v}\")"
                )))
            }
        }
        d.deserialize_any(Visitor)
    }
}

impl RawId {
    pub(crate) fn into_string(self) -> String {
        match self {
            RawId::Text(s) => s,
            RawId::Integer(i) => i.to_string(),
        }
    }
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawHeader {
    angle_unit: Option<String>,
    rotation: Option<String>,
    photo_sigma: Option<f64>,
    pub(crate) residual_frame: Option<String>,
    crs: Option<String>,
    pub(crate) observations: Option<String>,
    points: Option<String>,
    photos: Option<String>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCamera {
    pub(crate) id: RawId,
    pub(crate) c: Option<f64>,
    x0: Option<f64>,
    y0: Option<f64>,
    k1: Option<f64>,
    k2: Option<f64>,
    k3: Option<f64>,
    p1: Option<f64>,
    p2: Option<f64>,
    /// Fraser's affinity (photogrammetric).
    b1: Option<f64>,
    /// Fraser's shear (photogrammetric).
    b2: Option<f64>,
    /// DBAT's and PhotoModeler's aspect (photogrammetric).
    aspect: Option<f64>,
    /// `photogrammetric` (the default), `opencv`, `colmap:NAME` or
    /// `line_scanner`.
    pub(crate) model: Option<String>,
    /// A line scanner's CCD lines.
    pub(crate) lines: Option<Vec<crate::line_scanner_project::RawLine>>,
    /// OpenCV's `CALIB_FIX_ASPECT_RATIO`: fy moves with fx at their given
    /// ratio (an opencv camera whose fx is an unknown).
    #[serde(default)]
    fix_aspect_ratio: bool,
    fx: Option<f64>,
    fy: Option<f64>,
    cx: Option<f64>,
    cy: Option<f64>,
    skew: Option<f64>,
    k4: Option<f64>,
    k5: Option<f64>,
    k6: Option<f64>,
    s1: Option<f64>,
    s2: Option<f64>,
    s3: Option<f64>,
    s4: Option<f64>,
    /// COLMAP's one focal length (SIMPLE_PINHOLE, SIMPLE_RADIAL, RADIAL).
    f: Option<f64>,
    /// COLMAP's one radial coefficient (SIMPLE_RADIAL).
    k: Option<f64>,
    /// An OpenCV calibration (FileStorage .yml/.yaml/.json) to convert.
    file: Option<String>,
    /// Its pixel size in photo units (with `file`).
    pixel_size: Option<f64>,
    /// The largest residual of the conversion accepted, pixels [0.1].
    file_tolerance_px: Option<f64>,
    #[serde(default)]
    estimate: Vec<String>,
    #[serde(default)]
    sigma: BTreeMap<String, f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
struct RawGnss {
    X0: f64,
    Y0: f64,
    Z0: f64,
    sigma: Option<Vec<f64>>,
    cov: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPhoto {
    id: RawId,
    camera: RawId,
    approx: Option<BTreeMap<String, f64>>,
    known: Option<BTreeMap<String, f64>>,
    #[serde(default)]
    fixed: Vec<String>,
    gnss: Option<RawGnss>,
    imu: Option<BTreeMap<String, toml::Value>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
struct RawPoint {
    id: RawId,
    X: Option<f64>,
    Y: Option<f64>,
    Z: Option<f64>,
    role: Option<String>,
    sigma: Option<Vec<f64>>,
    cov: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObservation {
    photo: RawId,
    point: RawId,
    x: f64,
    y: f64,
    sigma: Option<f64>,
    cov: Option<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawProject {
    #[serde(default)]
    pub(crate) project: RawHeader,
    #[serde(default)]
    pub(crate) camera: Vec<RawCamera>,
    #[serde(default)]
    photo: Vec<RawPhoto>,
    #[serde(default)]
    point: Vec<RawPoint>,
    #[serde(default)]
    observation: Vec<RawObservation>,
    /// A line scanner's strips.
    #[serde(default)]
    pub(crate) strip: Vec<crate::line_scanner_project::RawStrip>,
}

impl RawCamera {
    /// The first field given that a line scanner camera does not have
    /// (it has id, model, c and lines).
    pub(crate) fn frame_field(&self) -> Option<&'static str> {
        let numbers = [
            ("x0", self.x0),
            ("y0", self.y0),
            ("k1", self.k1),
            ("k2", self.k2),
            ("k3", self.k3),
            ("p1", self.p1),
            ("p2", self.p2),
            ("b1", self.b1),
            ("b2", self.b2),
            ("aspect", self.aspect),
            ("fx", self.fx),
            ("fy", self.fy),
            ("cx", self.cx),
            ("cy", self.cy),
            ("skew", self.skew),
            ("k4", self.k4),
            ("k5", self.k5),
            ("k6", self.k6),
            ("s1", self.s1),
            ("s2", self.s2),
            ("s3", self.s3),
            ("s4", self.s4),
            ("f", self.f),
            ("k", self.k),
            ("pixel_size", self.pixel_size),
            ("file_tolerance_px", self.file_tolerance_px),
        ];
        numbers
            .iter()
            .find(|(_, v)| v.is_some())
            .map(|(n, _)| *n)
            .or(self.file.as_ref().map(|_| "file"))
            .or(self.fix_aspect_ratio.then_some("fix_aspect_ratio"))
            .or((!self.estimate.is_empty()).then_some("estimate"))
            .or((!self.sigma.is_empty()).then_some("sigma"))
    }
}

impl RawProject {
    /// A line scanner project: strips, or a camera of that model.
    fn is_line_scanner(&self) -> bool {
        !self.strip.is_empty() || self.camera.iter().any(|c| c.model.as_deref() == Some("line_scanner"))
    }
}

/// 1-based lines of the `[[camera]]`, `[[photo]]`, `[[point]]` and
/// `[[observation]]` headers of a TOML text, in order, found in one pass
/// (searching the text once per entry made reading quadratic).
#[derive(Default)]
pub(crate) struct TableLines {
    pub(crate) project: Option<usize>,
    pub(crate) camera: Vec<usize>,
    photo: Vec<usize>,
    point: Vec<usize>,
    observation: Vec<usize>,
    pub(crate) strip: Vec<usize>,
}

impl TableLines {
    fn of(text: &str) -> Self {
        let mut t = TableLines::default();
        for (i, l) in text.lines().enumerate() {
            if t.project.is_none() && l.trim_start().starts_with("[project]") {
                t.project = Some(i + 1);
            }
            let Some(rest) = l.trim_start().strip_prefix("[[") else {
                continue;
            };
            let name = rest.split("]]").next().unwrap_or("").trim();
            let list = match name {
                "camera" => &mut t.camera,
                "photo" => &mut t.photo,
                "point" => &mut t.point,
                "observation" => &mut t.observation,
                "strip" => &mut t.strip,
                _ => continue,
            };
            list.push(i + 1);
        }
        t
    }
}

fn line_of_offset(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Reads and validates a project file of frame photos (`.toml` or
/// `.json`); a line scanner project is refused by name
/// ([`read_any_project`] reads both).
pub fn read_project(path: &Path) -> Result<Project, FormatError> {
    read_project_with_progress(path, &|_| ())
}

/// [`read_project`], telling `progress` how far the observation table has
/// come (0..1; the long part of reading a large block).
pub fn read_project_with_progress(path: &Path, progress: &dyn Fn(f64)) -> Result<Project, FormatError> {
    parse_with(&read_input_text(path, InputKind::Project)?, path, progress)?.frames()
}

/// Reads and validates a project file of frame photos or of a line scanner.
pub fn read_any_project(path: &Path, progress: &dyn Fn(f64)) -> Result<AnyProject, FormatError> {
    parse_with(&read_input_text(path, InputKind::Project)?, path, progress)
}

/// Why `fixed` needs a given orientation (#29: a component held at
/// colinear's own approximation had σ 0 and no finding).
pub(crate) const FIXED_WITHOUT_VALUE: &str =
    "holds components at their given value, and this photo gives none (give approx = {…}, or leave fixed out)";

/// A project of frame photos, or of a line scanner's strips.
#[derive(Debug, Clone)]
pub enum AnyProject {
    /// Frame photos.
    Frames(Box<Project>),
    /// A line scanner (docs/line-scanner.md).
    LineScanner(crate::line_scanner_project::LineScannerProject),
}

impl AnyProject {
    /// The frame project; a line scanner project is refused by name.
    pub fn frames(self) -> Result<Project, FormatError> {
        match self {
            AnyProject::Frames(p) => Ok(*p),
            AnyProject::LineScanner(p) => Err(FormatError::LineScannerProject(p.path)),
        }
    }
}

/// The context of one entry being validated: where it is, what it is.
pub(crate) struct Entry<'a> {
    pub(crate) at: Location,
    pub(crate) entry: &'static str,
    pub(crate) id: &'a str,
}

impl Entry<'_> {
    pub(crate) fn invalid(&self, field: impl Into<String>, problem: impl Into<String>) -> FormatError {
        FormatError::InvalidValue {
            at: self.at.clone(),
            entry: self.entry,
            id: self.id.to_string(),
            field: field.into(),
            problem: problem.into(),
        }
    }
    pub(crate) fn geometry(&self, source: colinear_geometry::GeometryError) -> FormatError {
        FormatError::Geometry {
            at: self.at.clone(),
            entry: self.entry,
            id: self.id.to_string(),
            source,
        }
    }
    pub(crate) fn positive(&self, field: &str, v: f64) -> Result<f64, FormatError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.invalid(field, format!("{v} must be finite and > 0")))
        }
    }
}

/// Parses the text of a project file; `path` names it in errors and
/// anchors relative file names in it.
pub fn parse_project(text: &str, path: &Path) -> Result<Project, FormatError> {
    parse_with(text, path, &|_| ())?.frames()
}

/// [`parse_project`] for frame or line scanner projects.
pub fn parse_any_project(text: &str, path: &Path) -> Result<AnyProject, FormatError> {
    parse_with(text, path, &|_| ())
}

fn parse_with(text: &str, path: &Path, progress: &dyn Fn(f64)) -> Result<AnyProject, FormatError> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let is_toml = match ext.as_deref() {
        Some("toml") => true,
        Some("json") => false,
        _ => return Err(FormatError::UnknownFileType(path.to_path_buf())),
    };
    let at = |line: Option<usize>| Location {
        path: path.to_path_buf(),
        line,
    };
    let raw: RawProject = if is_toml {
        toml::from_str(text).map_err(|e| FormatError::Syntax {
            at: at(e.span().map(|s| line_of_offset(text, s.start))),
            message: e.message().to_string(),
        })?
    } else {
        serde_json::from_str(text).map_err(|e| FormatError::Syntax {
            at: at(Some(e.line())),
            message: e.to_string(),
        })?
    };
    let table_lines = if is_toml {
        TableLines::of(text)
    } else {
        TableLines::default()
    };
    validate(
        raw,
        &table_lines,
        path,
        path.parent().unwrap_or(Path::new(".")),
        progress,
    )
}

/// A project given as a tree of values, not text (the Python `Block`
/// crosses into the core so): the same validation as a file, each entry
/// read on its own so that every error names the entry and its id; there
/// is no file and no line. CSV files it names are found from `dir`.
pub fn project_from_value(value: toml::Value, dir: &Path) -> Result<Project, FormatError> {
    any_project_from_value(value, dir)?.frames()
}

/// [`project_from_value`] for frame or line scanner projects.
pub fn any_project_from_value(value: toml::Value, dir: &Path) -> Result<AnyProject, FormatError> {
    let raw = raw_from_value(value)?;
    validate(raw, &TableLines::default(), Path::new(""), dir, &|_| ())
}

/// The name of entry `i` of a list for an error: its id, or its place.
fn entry_name(v: &toml::Value, list: &str, i: usize) -> String {
    let id = |k: &str| match v.get(k) {
        Some(toml::Value::String(s)) => Some(s.clone()),
        Some(toml::Value::Integer(n)) => Some(n.to_string()),
        _ => None,
    };
    let name = if list == "observation" {
        id("photo").zip(id("point")).map(|(a, b)| format!("{a}/{b}"))
    } else {
        id("id")
    };
    name.unwrap_or_else(|| format!("number {} of the list", i + 1))
}

fn raw_from_value(value: toml::Value) -> Result<RawProject, FormatError> {
    let syntax = |message: String| FormatError::Syntax {
        at: Location::in_memory(),
        message,
    };
    const TABLES: [&str; 6] = ["project", "camera", "photo", "point", "observation", "strip"];
    let toml::Value::Table(mut top) = value else {
        return Err(syntax(format!("a project is a table of {}", TABLES.join(", "))));
    };
    if let Some(k) = top.keys().find(|k| !TABLES.contains(&k.as_str())) {
        return Err(syntax(format!("unknown table {k:?}, not one of {}", TABLES.join(", "))));
    }
    fn entries<T: serde::de::DeserializeOwned>(
        top: &mut toml::Table,
        list: &'static str,
    ) -> Result<Vec<T>, FormatError> {
        let syntax = |message: String| FormatError::Syntax {
            at: Location::in_memory(),
            message,
        };
        match top.remove(list) {
            None => Ok(Vec::new()),
            Some(toml::Value::Array(a)) => a
                .into_iter()
                .enumerate()
                .map(|(i, v)| {
                    let name = entry_name(&v, list, i);
                    T::deserialize(v).map_err(|e| syntax(format!("{list} {name}: {}", e.message().trim())))
                })
                .collect(),
            Some(_) => Err(syntax(format!("{list} must be a list of entries"))),
        }
    }
    let project = match top.remove("project") {
        None => RawHeader::default(),
        Some(v) => RawHeader::deserialize(v).map_err(|e| syntax(format!("project: {}", e.message().trim())))?,
    };
    Ok(RawProject {
        project,
        camera: entries(&mut top, "camera")?,
        photo: entries(&mut top, "photo")?,
        point: entries(&mut top, "point")?,
        observation: entries(&mut top, "observation")?,
        strip: entries(&mut top, "strip")?,
    })
}

/// Validates the raw tables into the image block. `path` names the file in
/// errors (empty: in memory), `dir` anchors the CSV files the header names.
fn validate(
    raw: RawProject,
    table_lines: &TableLines,
    path: &Path,
    dir: &Path,
    progress: &dyn Fn(f64),
) -> Result<AnyProject, FormatError> {
    let at = |line: Option<usize>| Location {
        path: path.to_path_buf(),
        line,
    };
    let lines = |list: &Vec<usize>, i: usize| list.get(i).copied();
    let block_err = |line: Option<usize>| {
        move |source| FormatError::Block {
            at: Location {
                path: path.to_path_buf(),
                line,
            },
            source: Box::new(source),
        }
    };

    let header = &raw.project;
    let project_entry = Entry {
        at: at(table_lines.project),
        entry: "project",
        id: "",
    };
    let angle_unit = match &header.angle_unit {
        None => AngleUnit::Rad,
        Some(s) => s.parse().map_err(|e| project_entry.geometry(e))?,
    };
    let rotation = match &header.rotation {
        None => RotationKind::Opk,
        Some(s) => s.parse().map_err(|e| project_entry.geometry(e))?,
    };
    let photo_sigma = header
        .photo_sigma
        .map(|s| {
            project_entry.positive("photo_sigma", s)?;
            limits::sigma("photo_sigma", s).map_err(|g| project_entry.geometry(g))
        })
        .transpose()?;
    let residual_frame = match &header.residual_frame {
        None => ResidualFrame::Measured,
        Some(f) => f
            .parse()
            .map_err(|_| project_entry.invalid("residual_frame", format!("{f:?} is not measured or corrected")))?,
    };
    let crs = match &header.crs {
        Some(c) if c.trim().is_empty() => return Err(project_entry.invalid("crs", "is empty")),
        c => c.clone(),
    };
    let settings = ProjectSettings {
        angle_unit,
        rotation,
        photo_sigma,
        residual_frame,
        crs,
    };
    if raw.is_line_scanner() {
        if let Some(k) = raw
            .photo
            .first()
            .map(|_| "photo")
            .or(raw.observation.first().map(|_| "observation"))
        {
            return Err(project_entry.invalid(
                k,
                "entries are frame photos': a line scanner project has strips and a line observation table",
            ));
        }
        if header.photos.is_some() {
            return Err(project_entry.invalid("photos", "is a frame table: a line scanner project has strips"));
        }
        let points = object_points(raw.point, header, table_lines, path, dir)?;
        let (header, camera, strip) = (raw.project, raw.camera, raw.strip);
        return crate::line_scanner_project::validate(
            crate::line_scanner_project::RawParts {
                header,
                camera,
                strip,
                points,
            },
            settings,
            table_lines,
            path,
            dir,
        )
        .map(AnyProject::LineScanner);
    }

    let mut block = ImageBlock::new();
    for (i, cam) in raw.camera.into_iter().enumerate() {
        let line = lines(&table_lines.camera, i);
        let id = cam.id.clone().into_string();
        let e = Entry {
            at: at(line),
            entry: "camera",
            id: &id,
        };
        if cam.lines.is_some() {
            return Err(e.invalid("lines", "are a line scanner camera's (model = \"line_scanner\")"));
        }
        let cam = colmap_subset(cam, &e)?;
        let model = camera_model(&cam, &e, dir)?;
        let names = model.parameter_names();
        let mut treatment = vec![Treatment::Fixed; names.len()];
        let index = |name: &str, field: &str| {
            names.iter().position(|p| *p == name).ok_or_else(|| {
                e.invalid(
                    field,
                    format!(
                        "names {name:?}, not a parameter of the {} camera ({})",
                        model.kind().name(),
                        names.join(", ")
                    ),
                )
            })
        };
        for name in &cam.estimate {
            treatment[index(name, "estimate")?] = Treatment::Free;
        }
        for (name, &s) in &cam.sigma {
            let k = index(name, "sigma")?;
            treatment[k] = Treatment::Observed {
                sigma: e.positive(&format!("sigma.{name}"), s)?,
            };
        }
        if cam.fix_aspect_ratio {
            if model.kind() != CameraModelKind::OpenCv {
                return Err(e.invalid(
                    "fix_aspect_ratio",
                    "is an opencv camera's (the photogrammetric camera has one c)",
                ));
            }
            if !treatment[0].is_unknown() {
                return Err(e.invalid("fix_aspect_ratio", "needs fx among the unknowns (estimate or sigma)"));
            }
            if treatment[1] != Treatment::Fixed {
                return Err(e.invalid(
                    "fix_aspect_ratio",
                    "and fy in estimate or sigma are both given: fy follows fx",
                ));
            }
            treatment[1] = Treatment::Tied { leader: 0 };
        }
        block
            .add_camera(Camera {
                id: CameraId(id.clone()),
                model,
                treatment,
            })
            .map_err(block_err(line))?;
    }
    for (i, ph) in raw.photo.into_iter().enumerate() {
        let line = lines(&table_lines.photo, i);
        let id = ph.id.into_string();
        let e = Entry {
            at: at(line),
            entry: "photo",
            id: &id,
        };
        let orientation = match (&ph.known, &ph.approx) {
            (Some(_), Some(_)) => return Err(e.invalid("known", "and approx are both given; give one")),
            (Some(t), None) => Some(OrientationState::Known(orientation_from_table(t, &settings, &e)?)),
            (None, Some(t)) => Some(OrientationState::Approximate(orientation_from_table(t, &settings, &e)?)),
            (None, None) => None,
        };
        for f in &ph.fixed {
            if !["X0", "Y0", "Z0"].contains(&f.as_str()) && !settings.rotation.param_names().contains(&f.as_str()) {
                return Err(e.invalid(
                    "fixed",
                    format!("names {f:?}, not a parameter of a {} orientation", settings.rotation),
                ));
            }
        }
        if !ph.fixed.is_empty() && orientation.is_none() {
            return Err(e.invalid("fixed", FIXED_WITHOUT_VALUE));
        }
        let mut prior = OrientationPrior {
            centre: None,
            angles: None,
        };
        if let Some(g) = &ph.gnss {
            let s = sigma3(&e, "gnss", g.sigma.as_deref(), g.cov.as_deref(), 1.0)?
                .ok_or_else(|| e.invalid("gnss", "needs sigma = [sX0, sY0, sZ0] or cov = [six numbers]"))?;
            let c = Vector3::new(g.X0, g.Y0, g.Z0);
            if c.iter().any(|v| !v.is_finite()) {
                return Err(e.invalid("gnss", "coordinates must be finite"));
            }
            prior.centre = Some((c, s));
        }
        if let Some(imu) = &ph.imu {
            prior.angles = Some(imu_prior(imu, &settings, &e)?);
        }
        let prior = (prior.centre.is_some() || prior.angles.is_some()).then_some(prior);
        let photo = Photo {
            id: PhotoId(id.clone()),
            camera: CameraId(ph.camera.into_string()),
            orientation,
            fixed: ph.fixed,
            prior,
        };
        block.add_photo(photo).map_err(block_err(line))?;
    }
    if let Some(file) = &header.photos {
        let csv_path = dir.join(file);
        for row in read_photos_csv(&csv_path, &settings)? {
            let photo = Photo {
                id: PhotoId(row.id),
                camera: CameraId(row.camera),
                orientation: row.orientation,
                fixed: row.fixed,
                prior: row.prior,
            };
            block.add_photo(photo).map_err(|source| FormatError::Block {
                at: Location {
                    path: csv_path.clone(),
                    line: Some(row.line),
                },
                source: Box::new(source),
            })?;
        }
    }
    for (point, at) in object_points(raw.point, header, table_lines, path, dir)? {
        block.add_point(point).map_err(|source| FormatError::Block {
            at,
            source: Box::new(source),
        })?;
    }
    for (i, o) in raw.observation.into_iter().enumerate() {
        let line = lines(&table_lines.observation, i);
        let (photo, point) = (o.photo.into_string(), o.point.into_string());
        let id = format!("{photo}/{point}");
        let e = Entry {
            at: at(line),
            entry: "observation",
            id: &id,
        };
        let cov = match &o.cov {
            None => None,
            Some(c) if c.len() == 3 => Some([c[0], c[1], c[2]]),
            Some(_) => return Err(e.invalid("cov", "must be three numbers [sxx, sxy, syy]")),
        };
        let xy = Vector2::new(o.x, o.y);
        let precision = observation_precision(xy, o.sigma, cov).map_err(|p| p.at(&e))?;
        add_observation(&mut block, None, photo, point, xy, precision).map_err(|p| p.at(&e))?;
    }
    if let Some(file) = &header.observations {
        let csv_path = dir.join(file);
        let text = read_input_text(&csv_path, InputKind::Table)?;
        // Rows are a line each (a few comment lines aside).
        block.reserve_observations(text.bytes().filter(|&b| b == b'\n').count());
        let locate = |block: &ImageBlock, row: &ObservationRow| {
            (block.photo_index_of(&row.photo), block.point_index_of(&row.point))
        };
        for_each_located_observation(
            &text,
            &csv_path,
            &mut block,
            locate,
            |block, row, link| {
                let entry = |id: &str, p: ObservationProblem| {
                    p.at(&Entry {
                        at: Location {
                            path: csv_path.clone(),
                            line: Some(row.line),
                        },
                        entry: "observation",
                        id,
                    })
                };
                let precision = observation_precision(row.xy, row.sigma, row.cov)
                    .map_err(|p| entry(&format!("{}/{}", row.photo, row.point), p))?;
                let line = row.line;
                add_observation(block, Some(link), row.photo, row.point, row.xy, precision).map_err(|p| {
                    p.at(&Entry {
                        at: Location {
                            path: csv_path.clone(),
                            line: Some(line),
                        },
                        entry: "observation",
                        id: "",
                    })
                })
            },
            progress,
        )?;
    }
    Ok(AnyProject::Frames(Box::new(Project {
        path: path.to_path_buf(),
        settings,
        block,
        frame: None,
    })))
}

/// The `[[point]]` entries and the points table, validated, each with
/// where it was given (ids are checked by the block they go into).
fn object_points(
    raw: Vec<RawPoint>,
    header: &RawHeader,
    table_lines: &TableLines,
    path: &Path,
    dir: &Path,
) -> Result<Vec<(ObjectPoint, Location)>, FormatError> {
    let at = |line: Option<usize>| Location {
        path: path.to_path_buf(),
        line,
    };
    let mut out = Vec::with_capacity(raw.len());
    for (i, pt) in raw.into_iter().enumerate() {
        let line = table_lines.point.get(i).copied();
        let id = pt.id.into_string();
        let e = Entry {
            at: at(line),
            entry: "point",
            id: &id,
        };
        let role = match pt.role.as_deref() {
            None | Some("control") => PointRole::Control,
            Some("check") => PointRole::Check,
            Some("tie") => PointRole::Tie,
            Some(other) => return Err(e.invalid("role", format!("{other:?} is not control, check or tie"))),
        };
        let coords = match (pt.X, pt.Y, pt.Z) {
            (Some(x), Some(y), Some(z)) => Some(Vector3::new(x, y, z)),
            (None, None, None) => None,
            _ => return Err(e.invalid("X, Y, Z", "must be given all three or none")),
        };
        if let Some(c) = coords {
            if let Some((k, v)) = c.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(e.invalid(["X", "Y", "Z"][k], format!("{v} is not finite")));
            }
        } else if role != PointRole::Tie {
            return Err(e.invalid("X, Y, Z", "are required for control and check points"));
        }
        let sigma = sigma3(&e, "", pt.sigma.as_deref(), pt.cov.as_deref(), 1.0)?;
        if sigma.is_some() && role != PointRole::Control {
            let key = if pt.cov.is_some() { "cov" } else { "sigma" };
            return Err(e.invalid(key, "applies to control points only"));
        }
        let axes = sigma.as_ref().map(Sigma3::axis_sigmas);
        if let Some((field, problem)) = crate::points_csv::point_out_of_range(coords.as_ref(), axes.as_ref()) {
            return Err(e.invalid(field, problem));
        }
        out.push((
            ObjectPoint {
                id: PointId(id.clone()),
                point_in_object: coords,
                role,
                sigma,
            },
            at(line),
        ));
    }
    if let Some(file) = &header.points {
        let csv_path = dir.join(file);
        for row in read_points_csv(&csv_path)? {
            out.push((
                ObjectPoint {
                    id: PointId(row.id),
                    point_in_object: row.point_in_object,
                    role: row.role,
                    sigma: row.sigma.map(Sigma3::axes),
                },
                Location {
                    path: csv_path.clone(),
                    line: Some(row.line),
                },
            ));
        }
    }
    Ok(out)
}

/// What is wrong with an observation, before its entry is named (the
/// entry's id and place are only formatted for an error).
enum ObservationProblem {
    Invalid(&'static str, String),
    Block(colinear_photogrammetry::PhotogrammetryError),
}

impl ObservationProblem {
    fn at(self, e: &Entry<'_>) -> FormatError {
        match self {
            ObservationProblem::Invalid(field, problem) => e.invalid(field, problem),
            ObservationProblem::Block(source) => FormatError::Block {
                at: e.at.clone(),
                source: Box::new(source),
            },
        }
    }
}

/// `model = "colmap:NAME"` rewritten as the opencv camera it is: `f` as
/// fx = fy (an unknown f ties fy to fx), `k` as k1, every other parameter
/// zero and fixed; a value or an unknown outside the subset is an error
/// naming it. Pixels are OpenCV's, as for any opencv camera
/// (`colinear camera convert` moves COLMAP's half pixel).
fn colmap_subset(mut cam: RawCamera, e: &Entry<'_>) -> Result<RawCamera, FormatError> {
    let Some(name) = cam.model.as_deref().and_then(|m| m.strip_prefix("colmap:")) else {
        if cam.f.is_some() || cam.k.is_some() {
            return Err(e.invalid(
                if cam.f.is_some() { "f" } else { "k" },
                "is a COLMAP model's parameter: set model = \"colmap:SIMPLE_RADIAL\" (or another with it)",
            ));
        }
        return Ok(cam);
    };
    let Some((_, _, allowed)) = crate::colmap_model::COLMAP_CAMERA_MODELS.iter().find(|m| m.1 == name) else {
        let names: Vec<&str> = crate::colmap_model::COLMAP_CAMERA_MODELS.iter().map(|m| m.1).collect();
        return Err(e.invalid(
            "model",
            format!("colmap:{name} is not one of colmap:{}", names.join(", colmap:")),
        ));
    };
    let given = [
        ("f", cam.f),
        ("k", cam.k),
        ("fx", cam.fx),
        ("fy", cam.fy),
        ("cx", cam.cx),
        ("cy", cam.cy),
        ("skew", cam.skew),
        ("k1", cam.k1),
        ("k2", cam.k2),
        ("k3", cam.k3),
        ("k4", cam.k4),
        ("k5", cam.k5),
        ("k6", cam.k6),
        ("p1", cam.p1),
        ("p2", cam.p2),
        ("s1", cam.s1),
        ("s2", cam.s2),
        ("s3", cam.s3),
        ("s4", cam.s4),
    ];
    let outside = format!("is not a parameter of colmap:{name} ({})", allowed.join(", "));
    if let Some((n, _)) = given.iter().find(|(n, v)| v.is_some() && !allowed.contains(n)) {
        return Err(e.invalid(*n, outside));
    }
    for n in cam.estimate.iter().chain(cam.sigma.keys()) {
        if !allowed.contains(&n.as_str()) {
            return Err(e.invalid(n, outside));
        }
    }
    if cam.fix_aspect_ratio {
        return Err(e.invalid("fix_aspect_ratio", format!("is not an option of colmap:{name}")));
    }
    let rename = |n: &String| match n.as_str() {
        "k" => "k1".to_string(),
        "f" => "fx".to_string(),
        _ => n.clone(),
    };
    if allowed.contains(&"f") {
        let Some(f) = cam.f.take() else {
            return Err(e.invalid("f", format!("is missing (colmap:{name}: {})", allowed.join(", "))));
        };
        cam.fx = Some(f);
        cam.fy = Some(f);
        cam.fix_aspect_ratio = cam.estimate.iter().any(|n| n == "f") || cam.sigma.contains_key("f");
    }
    cam.k1 = cam.k1.or(cam.k.take());
    cam.estimate = cam.estimate.iter().map(rename).collect();
    cam.sigma = cam.sigma.iter().map(|(n, s)| (rename(n), *s)).collect();
    cam.model = Some("opencv".into());
    Ok(cam)
}

/// A camera's model and values. `model = "photogrammetric"` (the default):
/// c, x0, y0, k1..p2, b1, b2, aspect, or an OpenCV calibration `file` converted over the
/// file's image size with `pixel_size` (refused when the conversion leaves
/// more than `file_tolerance_px`, 0.1 px by default: the photogrammetric
/// camera cannot express that lens). `model = "opencv"`: fx, fy, cx, cy,
/// skew, k1..k6, p1, p2, s1..s4 in pixels, or a `file` taken as it is.
fn camera_model(cam: &RawCamera, e: &Entry<'_>, dir: &Path) -> Result<CameraModel, FormatError> {
    let kind = match cam.model.as_deref() {
        None | Some("photogrammetric") => CameraModelKind::Photogrammetric,
        Some("opencv") => CameraModelKind::OpenCv,
        Some(other) => {
            return Err(e.invalid(
                "model",
                format!("{other:?} is not photogrammetric, opencv or colmap:NAME (SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV, FULL_OPENCV)"),
            ));
        }
    };
    match kind {
        CameraModelKind::Photogrammetric => {
            let opencv_only = [
                ("fx", cam.fx),
                ("fy", cam.fy),
                ("cx", cam.cx),
                ("cy", cam.cy),
                ("skew", cam.skew),
                ("k4", cam.k4),
                ("k5", cam.k5),
                ("k6", cam.k6),
                ("s1", cam.s1),
                ("s2", cam.s2),
                ("s3", cam.s3),
                ("s4", cam.s4),
            ];
            if let Some((name, _)) = opencv_only.iter().find(|(_, v)| v.is_some()) {
                return Err(e.invalid(
                    *name,
                    "is a parameter of the opencv camera: set model = \"opencv\" (the photogrammetric camera has c, x0, y0, k1, k2, k3, p1, p2, b1, b2, aspect)",
                ));
            }
            Ok(camera_io(cam, e, dir)?.into())
        }
        CameraModelKind::OpenCv => {
            for (name, v) in [
                ("c", cam.c),
                ("x0", cam.x0),
                ("y0", cam.y0),
                ("b1", cam.b1),
                ("b2", cam.b2),
                ("aspect", cam.aspect),
                ("pixel_size", cam.pixel_size),
            ] {
                if v.is_some() {
                    return Err(e.invalid(
                        name,
                        "is not a parameter of the opencv camera (fx, fy, cx, cy, skew, k1..k6, p1, p2, s1..s4, in pixels)",
                    ));
                }
            }
            let values = [
                cam.fx, cam.fy, cam.cx, cam.cy, cam.skew, cam.k1, cam.k2, cam.k3, cam.k4, cam.k5, cam.k6, cam.p1,
                cam.p2, cam.s1, cam.s2, cam.s3, cam.s4,
            ];
            if let Some(file) = &cam.file {
                if let Some(i) = values.iter().position(Option::is_some) {
                    return Err(e.invalid(
                        OPENCV_PARAMETERS[i],
                        format!("and file = {file:?} are both given; give one"),
                    ));
                }
                let record = crate::camera_files::read_opencv_storage(&dir.join(file))?;
                return Ok(record.camera.into());
            }
            for name in ["fx", "fy", "cx", "cy"] {
                let i = OPENCV_PARAMETERS.iter().position(|n| *n == name).unwrap_or(0);
                if values[i].is_none() {
                    return Err(e.invalid(
                        name,
                        "is missing (give fx, fy, cx, cy in pixels, or file = an OpenCV calibration)",
                    ));
                }
            }
            let v: Vec<f64> = values.iter().map(|v| v.unwrap_or(0.0)).collect();
            CameraModel::from_values(kind, &v).map_err(|x| e.geometry(x))
        }
    }
}

fn camera_io(cam: &RawCamera, e: &Entry<'_>, dir: &Path) -> Result<InteriorOrientation, FormatError> {
    let values = [
        cam.c, cam.x0, cam.y0, cam.k1, cam.k2, cam.k3, cam.p1, cam.p2, cam.b1, cam.b2, cam.aspect,
    ];
    let Some(file) = &cam.file else {
        let Some(c) = cam.c else {
            return Err(e.invalid("c", "is missing (give c, or file = an OpenCV calibration)"));
        };
        if cam.pixel_size.is_some() || cam.file_tolerance_px.is_some() {
            return Err(e.invalid("pixel_size", "goes with file = an OpenCV calibration"));
        }
        let v = |x: Option<f64>| x.unwrap_or(0.0);
        let distortion = BrownDistortion::from_array(std::array::from_fn(|i| v(values[3 + i])));
        return InteriorOrientation::with_distortion(c, v(cam.x0), v(cam.y0), distortion).map_err(|x| e.geometry(x));
    };
    if let Some(i) = values.iter().position(Option::is_some) {
        return Err(e.invalid(
            CAMERA_PARAMETERS[i],
            format!("and file = {file:?} are both given; give one"),
        ));
    }
    let Some(ps) = cam.pixel_size else {
        return Err(e.invalid(
            "pixel_size",
            format!("is needed with file = {file:?} (the pixel size in photo units, e.g. 0.004 mm)"),
        ));
    };
    let ps = e.positive("pixel_size", ps)?;
    let tolerance = cam
        .file_tolerance_px
        .map(|t| e.positive("file_tolerance_px", t))
        .transpose()?
        .unwrap_or(0.1);
    let record = crate::camera_files::read_opencv_storage(&dir.join(file))?;
    let format = colinear_photogrammetry::camera_convert::ImageFormat {
        width: record.width,
        height: record.height,
        pixel_size: ps,
    };
    let converted = colinear_photogrammetry::camera_convert::photogrammetric_from_opencv(&record.camera, &format)
        .map_err(|x| e.invalid("file", format!("{file}: {x}")))?;
    if converted.max_residual_px > tolerance {
        return Err(e.invalid(
            "file",
            format!(
                "{file} converts to the photogrammetric camera with {:.3} px at most, more than file_tolerance_px = {tolerance} (k4..k6 or s1..s4 it cannot express?)",
                converted.max_residual_px
            ),
        ));
    }
    Ok(converted.camera)
}

/// The precision of an observation from its sigma or covariance, checked.
fn observation_precision(
    xy: Vector2<f64>,
    sigma: Option<f64>,
    cov: Option<[f64; 3]>,
) -> Result<ObservationPrecision, ObservationProblem> {
    let invalid = |field, problem: String| Err(ObservationProblem::Invalid(field, problem));
    if !(xy.x.is_finite() && xy.y.is_finite()) {
        return invalid("x, y", "must be finite".into());
    }
    // The documented range (docs/reliability.md): beyond it a weight or a
    // coordinate overflows the normal equations.
    let max = limits::MAX_PHOTO_COORDINATE;
    if xy.x.abs() > max || xy.y.abs() > max {
        return invalid(
            "x, y",
            format!("({:?}, {:?}) is beyond ±{max:e} photo units", xy.x, xy.y),
        );
    }
    let (lo, hi) = limits::SIGMA_RANGE;
    let out_of_range = |s: f64| !(lo..=hi).contains(&s);
    match (sigma, cov) {
        (Some(_), Some(_)) => invalid("sigma", "and cov are both given; give one".into()),
        (None, None) => Ok(ObservationPrecision::Default),
        (Some(s), None) if s.is_finite() && s > 0.0 && out_of_range(s) => {
            invalid("sigma", format!("{s:?} is outside [{lo:e}, {hi:e}] photo units"))
        }
        (Some(s), None) if s.is_finite() && s > 0.0 => Ok(ObservationPrecision::Sigma(s)),
        (Some(s), None) => invalid("sigma", format!("{s} must be finite and > 0")),
        (None, Some([sxx, sxy, syy])) => {
            let ok = [sxx, sxy, syy].iter().all(|v| v.is_finite()) && sxx > 0.0 && syy > 0.0 && sxx * syy > sxy * sxy;
            if !ok {
                return invalid(
                    "cov",
                    format!("[{sxx}, {sxy}, {syy}] is not a positive definite covariance"),
                );
            }
            if out_of_range(sxx.sqrt()) || out_of_range(syy.sqrt()) {
                return invalid(
                    "cov",
                    format!("[{sxx:?}, {sxy:?}, {syy:?}]: its sigmas are outside [{lo:e}, {hi:e}] photo units"),
                );
            }
            Ok(ObservationPrecision::Covariance(nalgebra::Matrix2::new(
                sxx, sxy, sxy, syy,
            )))
        }
    }
}

/// Adds an observation; `link` the photo's and point's indices when
/// already looked up (the CSV reader does so in parallel), else looked up.
fn add_observation(
    block: &mut ImageBlock,
    link: Option<(Option<usize>, Option<usize>)>,
    photo: String,
    point: String,
    xy: Vector2<f64>,
    precision: ObservationPrecision,
) -> Result<(), ObservationProblem> {
    let link = link.unwrap_or_else(|| (block.photo_index_of(&photo), block.point_index_of(&point)));
    let obs = ImageObservation {
        photo: PhotoId(photo),
        point: PointId(point),
        xy_in_photo: xy,
        precision,
    };
    block
        .add_located_observation(link, obs)
        .map_err(ObservationProblem::Block)
}

/// `imu = { omega = …, phi = …, kappa = …, sigma = [sω, sφ, sκ] }` (angle
/// unit of the file; opk or pok rotations only).
fn imu_prior(
    t: &BTreeMap<String, toml::Value>,
    settings: &ProjectSettings,
    e: &Entry<'_>,
) -> Result<([f64; 3], Sigma3), FormatError> {
    if !matches!(settings.rotation, RotationKind::Opk | RotationKind::Pok) {
        return Err(e.invalid(
            "imu",
            format!(
                "priors on {} rotations are not supported; use opk or pok",
                settings.rotation
            ),
        ));
    }
    let names = settings.rotation.param_names();
    let num = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    let mut angles = [0.0; 3];
    for (k, n) in names.iter().enumerate() {
        let v = t
            .get(*n)
            .and_then(num)
            .ok_or_else(|| e.invalid(format!("imu.{n}"), "is missing or not a number"))?;
        if !v.is_finite() {
            return Err(e.invalid(format!("imu.{n}"), "is not finite"));
        }
        angles[k] = settings.angle_unit.to_rad(v);
    }
    if let Some((name, problem)) = implausible_angles(settings.rotation, settings.angle_unit, &angles) {
        return Err(e.invalid(format!("imu.{name}"), problem));
    }
    let list = |key: &str| -> Result<Option<Vec<f64>>, FormatError> {
        let Some(v) = t.get(key) else { return Ok(None) };
        let a = v
            .as_array()
            .ok_or_else(|| e.invalid(format!("imu.{key}"), "must be a list of numbers"))?;
        a.iter()
            .map(|x| num(x).ok_or_else(|| e.invalid(format!("imu.{key}"), "must be a list of numbers")))
            .collect::<Result<Vec<f64>, _>>()
            .map(Some)
    };
    let s = sigma3(
        e,
        "imu",
        list("sigma")?.as_deref(),
        list("cov")?.as_deref(),
        settings.angle_unit.to_rad(1.0),
    )?
    .ok_or_else(|| e.invalid("imu", "needs sigma = [three angles] or cov = [six numbers]"))?;
    if let Some(k) = t
        .keys()
        .find(|k| !["sigma", "cov"].contains(&k.as_str()) && !names.contains(&k.as_str()))
    {
        return Err(e.invalid(
            format!("imu.{k}"),
            format!("is not one of {}, sigma, cov", names.join(", ")),
        ));
    }
    Ok((angles, s))
}

/// The precision of three values: `sigma = [s1, s2, s3]` (each > 0) or
/// `cov = [c11, c12, c13, c22, c23, c33]` (the upper triangle, positive
/// definite), in the file's unit; `unit` converts one file unit to the
/// internal one. `prefix` names the table (`gnss`, `imu`, or "" for a point).
pub(crate) fn sigma3(
    e: &Entry<'_>,
    prefix: &str,
    sigma: Option<&[f64]>,
    cov: Option<&[f64]>,
    unit: f64,
) -> Result<Option<Sigma3>, FormatError> {
    let key = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    match (sigma, cov) {
        (None, None) => Ok(None),
        (Some(_), Some(_)) => Err(e.invalid(key("cov"), "and sigma are both given; give one")),
        (Some(s), None) => {
            if s.len() != 3 {
                return Err(e.invalid(key("sigma"), format!("{s:?} must be three positive numbers")));
            }
            let mut v = Vector3::zeros();
            for k in 0..3 {
                v[k] = e.positive(&key("sigma"), s[k])? * unit;
            }
            Ok(Some(Sigma3::axes(v)))
        }
        (None, Some(c)) => {
            let bad = || {
                e.invalid(
                    key("cov"),
                    format!(
                        "{c:?} must be six numbers [c11, c12, c13, c22, c23, c33] of a positive definite covariance"
                    ),
                )
            };
            if c.len() != 6 {
                return Err(bad());
            }
            let u = unit * unit;
            let m = Matrix3::new(c[0], c[1], c[2], c[1], c[3], c[4], c[2], c[4], c[5]) * u;
            Sigma3::covariance(m).map(Some).ok_or_else(bad)
        }
    }
}

/// X0, Y0, Z0 and the rotation parameters of `settings.rotation`, in
/// `settings.angle_unit`; unknown or missing keys are errors.
fn orientation_from_table(
    t: &BTreeMap<String, f64>,
    settings: &ProjectSettings,
    e: &Entry<'_>,
) -> Result<ExteriorOrientation, FormatError> {
    let names = settings.rotation.param_names();
    if let Some(k) = t
        .keys()
        .find(|k| !["X0", "Y0", "Z0"].contains(&k.as_str()) && !names.contains(&k.as_str()))
    {
        return Err(e.invalid(
            k.clone(),
            format!(
                "is not a parameter of a {} orientation (X0, Y0, Z0, {})",
                settings.rotation,
                names.join(", ")
            ),
        ));
    }
    let get = |k: &str| -> Result<f64, FormatError> {
        let v = *t.get(k).ok_or_else(|| e.invalid(k, "is missing"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(e.invalid(k, format!("{v} is not finite")))
        }
    };
    let centre = Vector3::new(get("X0")?, get("Y0")?, get("Z0")?);
    let params = names.iter().map(|n| get(n)).collect::<Result<Vec<_>, _>>()?;
    if let Some((name, problem)) = implausible_angles(settings.rotation, settings.angle_unit, &params) {
        return Err(e.invalid(name, problem));
    }
    let r = settings
        .rotation
        .matrix_from_params(&params, settings.angle_unit)
        .map_err(|x| e.geometry(x))?;
    let object_from_photo = RotationMatrix::new(r).map_err(|x| e.geometry(x))?;
    Ok(ExteriorOrientation {
        centre_in_object: centre,
        object_from_photo,
    })
}
