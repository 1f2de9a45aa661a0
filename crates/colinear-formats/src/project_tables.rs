//! Writes an image block as a project of tables: a TOML file with the
//! settings and cameras, and the photos, points and observations CSV
//! tables it names (`docs/project-file.md`). It is the inverse of
//! [`read_project`](crate::read_project): numbers are written in their
//! shortest exact form, and every field the reader takes is written. A
//! photo whose GNSS/IMU observation differs from its approximation cannot
//! be said by a table row: then every photo becomes a `[[photo]]` entry of
//! the TOML file, which keeps their order.

use crate::project_json::sigma3_field;
use crate::{FormatError, Location, Outputs, ProjectSettings};
use colinear_geometry::RotationKind;
use colinear_photogrammetry::{ImageBlock, ObjectPoint, ObservationPrecision, OrientationState, Photo, PointRole};
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// The texts of a project of tables.
#[derive(Debug, Clone, PartialEq)]
pub struct ProjectTables {
    /// `NAME.toml`: settings, cameras, photos a row cannot hold.
    pub toml: String,
    /// `NAME.photos.csv`.
    pub photos: String,
    /// `NAME.points.csv`.
    pub points: String,
    /// `NAME.observations.csv`.
    pub observations: String,
}

/// A TOML basic string (JSON's escapes are TOML's).
fn quoted(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| format!("\"{s}\""))
}

/// One CSV field: quoted when it holds a separator, quote or space at an end.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r', '#']) || s.trim() != s {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The file names of a project `NAME.toml`'s tables.
fn table_names(stem: &str) -> [String; 3] {
    [
        format!("{stem}.photos.csv"),
        format!("{stem}.points.csv"),
        format!("{stem}.observations.csv"),
    ]
}

/// The values of a photo's orientation: X0, Y0, Z0 and the rotation's
/// parameters in the project's unit; gimbal lock is an error naming it.
fn orientation_values(photo: &Photo, settings: &ProjectSettings, file: &str) -> Result<Option<Vec<f64>>, FormatError> {
    let Some(state) = photo.orientation else {
        return Ok(None);
    };
    let eo = state.orientation();
    let c = eo.centre_in_object;
    let mut v = vec![c.x, c.y, c.z];
    let params = settings
        .rotation
        .params_from_matrix(eo.object_from_photo.as_matrix(), settings.angle_unit)
        .map_err(|source| FormatError::Geometry {
            at: Location {
                path: PathBuf::from(file),
                line: None,
            },
            entry: "photo",
            id: photo.id.to_string(),
            source,
        })?;
    v.extend(params);
    Ok(Some(v))
}

/// Can a table row hold this photo's priors? They must observe the row's
/// own values (to 1e-12 in the angles, which pass through a matrix).
fn row_holds_priors(photo: &Photo, values: Option<&[f64]>, settings: &ProjectSettings) -> bool {
    let Some(prior) = photo.prior else {
        return true;
    };
    let Some(v) = values else {
        return false;
    };
    if matches!(photo.orientation, Some(OrientationState::Known(_))) {
        return false;
    }
    let centre_ok = prior
        .centre
        .is_none_or(|(c, s)| s.is_diagonal() && c.x == v[0] && c.y == v[1] && c.z == v[2]);
    let angles_ok = prior.angles.is_none_or(|(a, s)| {
        s.is_diagonal()
            && matches!(settings.rotation, RotationKind::Opk | RotationKind::Pok)
            && a.iter()
                .zip(&v[3..])
                .all(|(x, y)| (x - settings.angle_unit.to_rad(*y)).abs() <= 1e-12)
    });
    centre_ok && angles_ok
}

/// The texts of `block` as a project `STEM.toml` with its tables.
pub fn project_tables(
    block: &ImageBlock,
    settings: &ProjectSettings,
    stem: &str,
    comment: &str,
) -> Result<ProjectTables, FormatError> {
    let unit = settings.angle_unit;
    let kind = settings.rotation;
    let rot = kind.param_names();
    let [photos_file, points_file, obs_file] = table_names(stem);
    let mut t = String::new();
    for line in comment.lines() {
        let _ = writeln!(t, "# {line}");
    }
    let _ = writeln!(
        t,
        "[project]\nangle_unit = \"{}\"\nrotation = \"{}\"",
        unit.name(),
        kind.name()
    );
    if let Some(s) = settings.photo_sigma {
        let _ = writeln!(t, "photo_sigma = {s}");
    }
    if let Some(c) = &settings.crs {
        let _ = writeln!(t, "crs = {}", quoted(c));
    }
    let _ = writeln!(
        t,
        "photos = {}\npoints = {}\nobservations = {}",
        quoted(&photos_file),
        quoted(&points_file),
        quoted(&obs_file)
    );
    for c in block.cameras() {
        t.push_str(&crate::project_writer::camera_toml(c)?);
    }

    // Photos: table rows when a row can hold every photo, else all as
    // [[photo]] entries (so that the order of the photos is kept).
    let all_values = block
        .photos()
        .iter()
        .map(|p| orientation_values(p, settings, &photos_file))
        .collect::<Result<Vec<_>, _>>()?;
    let as_rows = block
        .photos()
        .iter()
        .zip(&all_values)
        .all(|(p, v)| row_holds_priors(p, v.as_deref(), settings));
    let mut photos = String::from("id,camera,X0,Y0,Z0");
    for n in rot {
        let _ = write!(photos, ",{n}");
    }
    photos.push_str(",orientation,fixed,sX0,sY0,sZ0");
    let angle_priors = matches!(kind, RotationKind::Opk | RotationKind::Pok);
    if angle_priors {
        for n in rot {
            let _ = write!(photos, ",s{n}");
        }
    }
    photos.push('\n');
    let empty_angles = if angle_priors { ",,," } else { "" };
    for (p, values) in block.photos().iter().zip(&all_values) {
        let known = matches!(p.orientation, Some(OrientationState::Known(_)));
        if !as_rows {
            write_photo_entry(&mut t, p, values.as_deref(), settings);
            continue;
        }
        let _ = write!(photos, "{},{}", field(&p.id.to_string()), field(&p.camera.to_string()));
        match values {
            Some(v) => v.iter().for_each(|x| {
                let _ = write!(photos, ",{x:?}");
            }),
            None => (0..3 + rot.len()).for_each(|_| photos.push(',')),
        }
        let _ = write!(
            photos,
            ",{},{}",
            if known { "known" } else { "" },
            field(&p.fixed.join(" "))
        );
        match p.prior.and_then(|q| q.centre) {
            Some((_, s)) => {
                let s = s.axis_sigmas();
                let _ = write!(photos, ",{:?},{:?},{:?}", s.x, s.y, s.z);
            }
            None => photos.push_str(",,,"),
        }
        match p.prior.and_then(|q| q.angles) {
            Some((_, s)) if angle_priors => {
                for x in s.axis_sigmas().iter().copied() {
                    let _ = write!(photos, ",{:?}", unit.from_rad(x));
                }
            }
            _ => photos.push_str(empty_angles),
        }
        photos.push('\n');
    }

    let weighted = block.points().iter().any(|p| p.sigma.is_some());
    let mut points = String::from(if weighted {
        "id,X,Y,Z,role,sX,sY,sZ\n"
    } else {
        "id,X,Y,Z,role\n"
    });
    // A CSV row holds per-axis sigmas only: with a full covariance among
    // them, every point is a [[point]] entry (so that their order is kept).
    let as_entries = block.points().iter().any(|p| p.sigma.is_some_and(|s| !s.is_diagonal()));
    for p in block.points() {
        if as_entries {
            write_point_entry(&mut t, p);
            continue;
        }
        let _ = write!(points, "{}", field(&p.id.to_string()));
        match p.point_in_object {
            Some(x) => {
                let _ = write!(points, ",{:?},{:?},{:?}", x.x, x.y, x.z);
            }
            None => points.push_str(",,,"),
        }
        let _ = write!(
            points,
            ",{}",
            if p.role == PointRole::Control {
                ""
            } else {
                p.role.name()
            }
        );
        if weighted {
            match p.sigma {
                Some(s) => {
                    let s = s.axis_sigmas();
                    let _ = write!(points, ",{:?},{:?},{:?}", s.x, s.y, s.z);
                }
                None => points.push_str(",,,"),
            }
        }
        points.push('\n');
    }

    let (mut with_sigma, mut with_cov) = (false, false);
    for o in block.observations() {
        match o.precision {
            ObservationPrecision::Sigma(_) => with_sigma = true,
            ObservationPrecision::Covariance(_) => with_cov = true,
            ObservationPrecision::Default => {}
        }
    }
    let mut observations = String::from("photo,point,x,y");
    if with_sigma {
        observations.push_str(",sigma");
    }
    if with_cov {
        observations.push_str(",sxx,sxy,syy");
    }
    observations.push('\n');
    for o in block.observations() {
        let _ = write!(
            observations,
            "{},{},{:?},{:?}",
            field(&o.photo.to_string()),
            field(&o.point.to_string()),
            o.xy_in_photo.x,
            o.xy_in_photo.y
        );
        if with_sigma {
            match o.precision {
                ObservationPrecision::Sigma(s) => {
                    let _ = write!(observations, ",{s:?}");
                }
                _ => observations.push(','),
            }
        }
        if with_cov {
            match o.precision {
                ObservationPrecision::Covariance(c) => {
                    let _ = write!(observations, ",{:?},{:?},{:?}", c[(0, 0)], c[(0, 1)], c[(1, 1)]);
                }
                _ => observations.push_str(",,,"),
            }
        }
        observations.push('\n');
    }
    Ok(ProjectTables {
        toml: t,
        photos,
        points,
        observations,
    })
}

/// A `[[photo]]` entry with `approx`/`known`, `fixed`, `gnss` and `imu`.
fn write_photo_entry(t: &mut String, p: &Photo, values: Option<&[f64]>, settings: &ProjectSettings) {
    let unit = settings.angle_unit;
    let names: Vec<&str> = ["X0", "Y0", "Z0"]
        .into_iter()
        .chain(settings.rotation.param_names().iter().copied())
        .collect();
    let _ = writeln!(
        t,
        "\n[[photo]]\nid = {}\ncamera = {}",
        quoted(&p.id.to_string()),
        quoted(&p.camera.to_string())
    );
    if let (Some(v), Some(state)) = (values, p.orientation) {
        let key = match state {
            OrientationState::Known(_) => "known",
            OrientationState::Approximate(_) => "approx",
        };
        let fields: Vec<String> = names.iter().zip(v).map(|(n, x)| format!("{n} = {x:?}")).collect();
        let _ = writeln!(t, "{key} = {{ {} }}", fields.join(", "));
    }
    if !p.fixed.is_empty() {
        let list: Vec<String> = p.fixed.iter().map(|f| quoted(f)).collect();
        let _ = writeln!(t, "fixed = [{}]", list.join(", "));
    }
    if let Some((c, s)) = p.prior.and_then(|q| q.centre) {
        let (key, values) = sigma3_field(&s, 1.0);
        let _ = writeln!(
            t,
            "gnss = {{ X0 = {:?}, Y0 = {:?}, Z0 = {:?}, {key} = [{}] }}",
            c.x,
            c.y,
            c.z,
            numbers(&values)
        );
    }
    if let Some((a, s)) = p.prior.and_then(|q| q.angles) {
        let rot = settings.rotation.param_names();
        let fields: Vec<String> = rot
            .iter()
            .zip(a)
            .map(|(n, x)| format!("{n} = {:?}", unit.from_rad(x)))
            .collect();
        let (key, values) = sigma3_field(&s, unit.from_rad(1.0));
        let _ = writeln!(t, "imu = {{ {}, {key} = [{}] }}", fields.join(", "), numbers(&values));
    }
}

/// A `[[point]]` entry (for blocks with a full covariance among the points).
fn write_point_entry(t: &mut String, p: &ObjectPoint) {
    let _ = writeln!(
        t,
        "\n[[point]]\nid = {}\nrole = {}",
        quoted(&p.id.to_string()),
        quoted(p.role.name())
    );
    if let Some(x) = p.point_in_object {
        let _ = writeln!(t, "X = {:?}\nY = {:?}\nZ = {:?}", x.x, x.y, x.z);
    }
    if let Some(s) = p.sigma {
        let (key, values) = sigma3_field(&s, 1.0);
        let _ = writeln!(t, "{key} = [{}]", numbers(&values));
    }
}

fn numbers(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", ")
}

/// Writes `block` as `dir/STEM.toml` and its three tables under `outputs`'
/// policy (all four claimed before the first is written); returns the
/// project file's path.
pub fn write_project_tables(
    dir: &Path,
    stem: &str,
    block: &ImageBlock,
    settings: &ProjectSettings,
    comment: &str,
    outputs: &Outputs,
) -> Result<PathBuf, FormatError> {
    let texts = project_tables(block, settings, stem, comment)?;
    let [photos, points, observations] = table_names(stem);
    std::fs::create_dir_all(dir).map_err(|source| FormatError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let project = dir.join(format!("{stem}.toml"));
    let files = [
        (dir.join(photos), &texts.photos),
        (dir.join(points), &texts.points),
        (dir.join(observations), &texts.observations),
        (project.clone(), &texts.toml),
    ];
    for (path, _) in &files {
        outputs.check(path)?;
    }
    for (path, text) in &files {
        outputs.write_text(path, text)?;
    }
    Ok(project)
}
