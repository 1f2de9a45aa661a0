//! Writes an image block as a project: the TOML file and its observation
//! CSV, the inverse of [`read_project`](crate::read_project). Both are
//! rendered from the one structure of the project,
//! [`project_json`](crate::project_json::project_json): cameras with their
//! unknowns and priors, photos with their orientation (every digit), `fixed`
//! components and GNSS/IMU priors, points with roles and sigmas, and the
//! observations' sigmas or covariances. Ids are written as TOML strings and
//! CSV fields with the quoting they need.

use crate::{FormatError, Location, ProjectSettings};
use colinear_geometry::opencv::OPENCV_PARAMETERS;
use colinear_photogrammetry::{ExteriorOrientation, ImageBlock, ObservationPrecision, Photo, CAMERA_PARAMETERS};
use serde_json::Value;
use std::fmt::Write;

/// The TOML text of a project whose observations are in `observations_file`,
/// and the text of that CSV file; an orientation that cannot be written in
/// the project's rotation (gimbal lock) is an error naming the photo.
pub fn project_texts(
    block: &ImageBlock,
    settings: &ProjectSettings,
    observations_file: &str,
    comment: &str,
) -> Result<(String, String), FormatError> {
    // The observations go to the CSV file, from the block itself.
    let mut project = crate::project_json::project_json(block, settings)?;
    if let Some(m) = project.as_object_mut() {
        m.shift_remove("observation");
    }
    let mut t = String::new();
    for line in comment.lines() {
        let _ = writeln!(t, "# {line}");
    }
    t.push_str("[project]\n");
    entries(&mut t, &project["project"], &[]);
    let _ = writeln!(t, "observations = {}", string(observations_file));
    for c in block.cameras() {
        t.push_str(&camera_toml(c)?);
    }
    for table in ["photo", "point"] {
        for entry in project[table].as_array().into_iter().flatten() {
            let _ = write!(t, "\n[[{table}]]\n");
            entries(&mut t, entry, &[]);
        }
    }
    Ok((t, observations_csv(block)))
}

/// One camera as a `[[camera]]` table (after a blank line), from
/// [`camera_json`](crate::project_json::camera_json): distortion terms and
/// skew default to zero, so a camera without them lists none.
pub(crate) fn camera_toml(c: &colinear_photogrammetry::Camera) -> Result<String, FormatError> {
    let zero_default: Vec<&str> = CAMERA_PARAMETERS[3..]
        .iter()
        .chain(&OPENCV_PARAMETERS[4..])
        .copied()
        .collect();
    let mut t = String::from("\n[[camera]]\n");
    entries(&mut t, &crate::project_json::camera_json(c)?, &zero_default);
    Ok(t)
}

/// `key = value` lines of a table, values inline; empty lists and tables
/// (no unknowns, nothing fixed) and the `zero_default` keys at zero are
/// left out, as a user would.
fn entries(t: &mut String, table: &Value, zero_default: &[&str]) {
    for (k, v) in table.as_object().into_iter().flatten() {
        let empty = match v {
            Value::Array(a) => a.is_empty(),
            Value::Object(m) => m.is_empty(),
            Value::Number(n) => zero_default.contains(&k.as_str()) && n.as_f64() == Some(0.0),
            _ => false,
        };
        if !empty {
            let _ = writeln!(t, "{} = {}", key(k), inline(v));
        }
    }
}

/// A TOML string: quoted, with the escapes TOML needs.
fn string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// A bare key where TOML allows one, else a quoted key.
fn key(k: &str) -> String {
    if !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        k.to_string()
    } else {
        string(k)
    }
}

/// A value in TOML's inline form. Numbers keep every digit (Rust's shortest
/// round-trip form; floats always with a point or an exponent, so that they
/// read back as floats).
fn inline(v: &Value) -> String {
    match v {
        Value::String(s) => string(s),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) if !n.is_f64() => i.to_string(),
            (_, Some(f)) => format!("{f:?}"),
            _ => n.to_string(),
        },
        Value::Array(a) => format!("[{}]", a.iter().map(inline).collect::<Vec<_>>().join(", ")),
        Value::Object(m) => format!(
            "{{ {} }}",
            m.iter()
                .map(|(k, v)| format!("{} = {}", key(k), inline(v)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        // The project's structure holds no nulls (its values are checked
        // finite); were one there, `nan` is refused when read back.
        Value::Null => "nan".into(),
    }
}

/// A CSV field, quoted where it holds a comma, a quote or a line break.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) || s.trim() != s || s.starts_with('#') {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The observations as CSV: `photo,point,x,y`, then `sigma` and/or
/// `sxx,sxy,syy` where any observation has one (empty where another has not).
fn observations_csv(block: &ImageBlock) -> String {
    let rows = block.observations();
    let sigma = rows
        .iter()
        .any(|o| matches!(o.precision, ObservationPrecision::Sigma(_)));
    let cov = rows
        .iter()
        .any(|o| matches!(o.precision, ObservationPrecision::Covariance(_)));
    let mut csv = String::from("photo,point,x,y");
    if sigma {
        csv.push_str(",sigma");
    }
    if cov {
        csv.push_str(",sxx,sxy,syy");
    }
    csv.push('\n');
    for o in rows {
        let _ = write!(
            csv,
            "{},{},{:?},{:?}",
            field(o.photo.as_str()),
            field(o.point.as_str()),
            o.xy_in_photo.x,
            o.xy_in_photo.y
        );
        match o.precision {
            ObservationPrecision::Sigma(s) => {
                let _ = write!(csv, ",{s:?}{}", if cov { ",,," } else { "" });
            }
            ObservationPrecision::Covariance(c) => {
                let _ = write!(
                    csv,
                    "{},{:?},{:?},{:?}",
                    if sigma { "," } else { "" },
                    c[(0, 0)],
                    c[(0, 1)],
                    c[(1, 1)]
                );
            }
            ObservationPrecision::Default => csv.push_str(match (sigma, cov) {
                (true, true) => ",,,,",
                (true, false) => ",",
                (false, true) => ",,,",
                (false, false) => "",
            }),
        }
        csv.push('\n');
    }
    csv
}

/// The rotation parameters of a photo's orientation in the project's
/// rotation and unit, for both writers. An orientation the rotation cannot
/// express (gimbal lock) is an error naming the photo, never one written
/// without its angles.
pub(crate) fn orientation_params(
    photo: &Photo,
    eo: &ExteriorOrientation,
    settings: &ProjectSettings,
) -> Result<Vec<f64>, FormatError> {
    settings
        .rotation
        .params_from_matrix(eo.object_from_photo.as_matrix(), settings.angle_unit)
        .map_err(|source| FormatError::Geometry {
            at: Location::in_memory(),
            entry: "photo",
            id: photo.id.to_string(),
            source,
        })
}
