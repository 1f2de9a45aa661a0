//! The project file (`docs/project-file.md`): TOML, or JSON of the same
//! structure. Reading is two steps: serde into raw tables (syntax, unknown
//! fields), then validation into the image block (values, ids), every error
//! naming file, line and id.

use crate::points_csv::read_points_csv;
use crate::{FormatError, Location};
use colinear_geometry::{AngleUnit, BrownDistortion, InteriorOrientation, RotationKind, RotationMatrix, Vector3};
use colinear_photogrammetry::{
    Camera, CameraId, ExteriorOrientation, ImageBlock, ObjectPoint, Photo, PhotoId, PointId, PointRole,
};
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
}

/// A project read and validated.
#[derive(Debug, Clone)]
pub struct Project {
    /// The file it came from.
    pub path: PathBuf,
    /// `[project]` settings.
    pub settings: ProjectSettings,
    /// Cameras, photos and points.
    pub block: ImageBlock,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum RawId {
    Text(String),
    Integer(i64),
}

impl RawId {
    fn into_string(self) -> String {
        match self {
            RawId::Text(s) => s,
            RawId::Integer(i) => i.to_string(),
        }
    }
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawHeader {
    angle_unit: Option<String>,
    rotation: Option<String>,
    photo_sigma: Option<f64>,
    #[allow(dead_code)] // read by the adjustment, accepted here so one file serves every command
    observations: Option<String>,
    points: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    id: RawId,
    c: f64,
    #[serde(default)]
    x0: f64,
    #[serde(default)]
    y0: f64,
    #[serde(default)]
    k1: f64,
    #[serde(default)]
    k2: f64,
    #[serde(default)]
    k3: f64,
    #[serde(default)]
    p1: f64,
    #[serde(default)]
    p2: f64,
    #[serde(default)]
    estimate: Vec<String>,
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
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObservation {
    #[allow(dead_code)]
    photo: RawId,
    #[allow(dead_code)]
    point: RawId,
    #[allow(dead_code)]
    x: f64,
    #[allow(dead_code)]
    y: f64,
    #[allow(dead_code)]
    sigma: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProject {
    #[serde(default)]
    project: RawHeader,
    #[serde(default)]
    camera: Vec<RawCamera>,
    #[serde(default)]
    photo: Vec<RawPhoto>,
    #[serde(default)]
    point: Vec<RawPoint>,
    #[serde(default)]
    #[allow(dead_code)]
    observation: Vec<RawObservation>,
}

/// Parses a decimal number, refusing NaN and infinities.
pub(crate) fn parse_finite(s: &str) -> Option<f64> {
    s.trim().parse::<f64>().ok().filter(|v| v.is_finite())
}

/// 1-based lines of the `[[name]]` headers of a TOML text, in order.
fn table_lines(text: &str, name: &str) -> Vec<usize> {
    let header = format!("[[{name}]]");
    text.lines()
        .enumerate()
        .filter(|(_, l)| l.trim_start().starts_with(&header))
        .map(|(i, _)| i + 1)
        .collect()
}

fn line_of_offset(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Reads and validates a project file (`.toml` or `.json`).
pub fn read_project(path: &Path) -> Result<Project, FormatError> {
    let text = std::fs::read_to_string(path).map_err(|source| FormatError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_project(&text, path)
}

/// Parses the text of a project file; `path` names it in errors and
/// anchors relative file names in it.
pub fn parse_project(text: &str, path: &Path) -> Result<Project, FormatError> {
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
    let lines = |name: &str, i: usize| {
        if is_toml {
            table_lines(text, name).get(i).copied()
        } else {
            None
        }
    };

    let header = &raw.project;
    let angle_unit = match &header.angle_unit {
        None => AngleUnit::Rad,
        Some(s) => s.parse().map_err(|source| FormatError::Geometry {
            at: at(None),
            entry: "project",
            id: "angle_unit".into(),
            source,
        })?,
    };
    let rotation = match &header.rotation {
        None => RotationKind::Opk,
        Some(s) => s.parse().map_err(|source| FormatError::Geometry {
            at: at(None),
            entry: "project",
            id: "rotation".into(),
            source,
        })?,
    };
    if let Some(s) = header.photo_sigma {
        if !(s.is_finite() && s > 0.0) {
            return Err(FormatError::InvalidValue {
                at: at(None),
                entry: "project",
                id: String::new(),
                field: "photo_sigma".into(),
                problem: format!("{s} must be > 0"),
            });
        }
    }
    let settings = ProjectSettings {
        angle_unit,
        rotation,
        photo_sigma: header.photo_sigma,
    };

    let mut block = ImageBlock::new();
    for (i, cam) in raw.camera.into_iter().enumerate() {
        let line = lines("camera", i);
        let id = cam.id.into_string();
        let distortion = BrownDistortion {
            k1: cam.k1,
            k2: cam.k2,
            k3: cam.k3,
            p1: cam.p1,
            p2: cam.p2,
        };
        let io = InteriorOrientation::with_distortion(cam.c, cam.x0, cam.y0, distortion).map_err(|source| {
            FormatError::Geometry {
                at: at(line),
                entry: "camera",
                id: id.clone(),
                source,
            }
        })?;
        for e in &cam.estimate {
            if !["c", "x0", "y0", "k1", "k2", "k3", "p1", "p2"].contains(&e.as_str()) {
                return Err(FormatError::InvalidValue {
                    at: at(line),
                    entry: "camera",
                    id,
                    field: "estimate".into(),
                    problem: format!("names {e:?}, not one of c, x0, y0, k1, k2, k3, p1, p2"),
                });
            }
        }
        block
            .add_camera(Camera { id: CameraId(id), io })
            .map_err(|source| FormatError::Block {
                at: at(line),
                source: Box::new(source),
            })?;
    }
    for (i, ph) in raw.photo.into_iter().enumerate() {
        let line = lines("photo", i);
        let id = ph.id.into_string();
        let orientation = match (&ph.known, &ph.approx) {
            (Some(_), Some(_)) => {
                return Err(FormatError::InvalidValue {
                    at: at(line),
                    entry: "photo",
                    id,
                    field: "known".into(),
                    problem: "and approx are both given; give one".into(),
                })
            }
            (Some(t), None) | (None, Some(t)) => Some(orientation_from_table(t, &settings, &at(line), &id)?),
            (None, None) => None,
        };
        for f in &ph.fixed {
            let allowed =
                ["X0", "Y0", "Z0"].contains(&f.as_str()) || settings.rotation.param_names().contains(&f.as_str());
            if !allowed {
                return Err(FormatError::InvalidValue {
                    at: at(line),
                    entry: "photo",
                    id,
                    field: "fixed".into(),
                    problem: format!("names {f:?}, not a parameter of a {} orientation", settings.rotation),
                });
            }
        }
        block
            .add_photo(Photo {
                id: PhotoId(id),
                camera: CameraId(ph.camera.into_string()),
                orientation,
            })
            .map_err(|source| FormatError::Block {
                at: at(line),
                source: Box::new(source),
            })?;
    }
    for (i, pt) in raw.point.into_iter().enumerate() {
        let line = lines("point", i);
        let id = pt.id.into_string();
        let role = match pt.role.as_deref() {
            None | Some("control") => PointRole::Control,
            Some("check") => PointRole::Check,
            Some("tie") => PointRole::Tie,
            Some(other) => {
                return Err(FormatError::InvalidValue {
                    at: at(line),
                    entry: "point",
                    id,
                    field: "role".into(),
                    problem: format!("{other:?} is not control, check or tie"),
                })
            }
        };
        let coords = match (pt.X, pt.Y, pt.Z) {
            (Some(x), Some(y), Some(z)) => Some(Vector3::new(x, y, z)),
            (None, None, None) => None,
            _ => {
                return Err(FormatError::InvalidValue {
                    at: at(line),
                    entry: "point",
                    id,
                    field: "X, Y, Z".into(),
                    problem: "must be given all three or none".into(),
                })
            }
        };
        if let Some(c) = coords {
            if let Some((k, v)) = c.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(FormatError::InvalidValue {
                    at: at(line),
                    entry: "point",
                    id,
                    field: ["X", "Y", "Z"][k].into(),
                    problem: format!("{v} is not finite"),
                });
            }
        } else if role != PointRole::Tie {
            return Err(FormatError::InvalidValue {
                at: at(line),
                entry: "point",
                id,
                field: "X, Y, Z".into(),
                problem: "are required for control and check points".into(),
            });
        }
        if let Some(s) = &pt.sigma {
            if s.len() != 3 || s.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(FormatError::InvalidValue {
                    at: at(line),
                    entry: "point",
                    id,
                    field: "sigma".into(),
                    problem: format!("{s:?} must be three positive numbers"),
                });
            }
        }
        block
            .add_point(ObjectPoint {
                id: PointId(id),
                point_in_object: coords,
                role,
            })
            .map_err(|source| FormatError::Block {
                at: at(line),
                source: Box::new(source),
            })?;
    }
    if let Some(file) = &header.points {
        let csv_path = path.parent().unwrap_or(Path::new(".")).join(file);
        for row in read_points_csv(&csv_path)? {
            block
                .add_point(ObjectPoint {
                    id: PointId(row.id),
                    point_in_object: Some(row.point_in_object),
                    role: PointRole::Control,
                })
                .map_err(|source| FormatError::Block {
                    at: Location {
                        path: csv_path.clone(),
                        line: Some(row.line),
                    },
                    source: Box::new(source),
                })?;
        }
    }
    Ok(Project {
        path: path.to_path_buf(),
        settings,
        block,
    })
}

/// X0, Y0, Z0 and the rotation parameters of `settings.rotation`, in
/// `settings.angle_unit`; unknown or missing keys are errors.
fn orientation_from_table(
    t: &BTreeMap<String, f64>,
    settings: &ProjectSettings,
    at: &Location,
    id: &str,
) -> Result<ExteriorOrientation, FormatError> {
    let names = settings.rotation.param_names();
    if let Some(k) = t
        .keys()
        .find(|k| !["X0", "Y0", "Z0"].contains(&k.as_str()) && !names.contains(&k.as_str()))
    {
        return Err(FormatError::InvalidValue {
            at: at.clone(),
            entry: "photo",
            id: id.into(),
            field: k.clone(),
            problem: format!(
                "is not a parameter of a {} orientation (X0, Y0, Z0, {})",
                settings.rotation,
                names.join(", ")
            ),
        });
    }
    let get = |k: &str| -> Result<f64, FormatError> {
        let v = *t.get(k).ok_or_else(|| FormatError::InvalidValue {
            at: at.clone(),
            entry: "photo",
            id: id.into(),
            field: k.into(),
            problem: "is missing".into(),
        })?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(FormatError::InvalidValue {
                at: at.clone(),
                entry: "photo",
                id: id.into(),
                field: k.into(),
                problem: format!("{v} is not finite"),
            })
        }
    };
    let centre = Vector3::new(get("X0")?, get("Y0")?, get("Z0")?);
    let params = names.iter().map(|n| get(n)).collect::<Result<Vec<_>, _>>()?;
    let geo = |source| FormatError::Geometry {
        at: at.clone(),
        entry: "photo",
        id: id.into(),
        source,
    };
    let r = settings
        .rotation
        .matrix_from_params(&params, settings.angle_unit)
        .map_err(geo)?;
    let cam_to_object = RotationMatrix::new(r).map_err(geo)?;
    Ok(ExteriorOrientation {
        centre_in_object: centre,
        cam_to_object,
    })
}
