//! CSV table of photos: `id,camera[,X0,Y0,Z0,<rotation>][,orientation][,fixed]
//! [,sX0,sY0,sZ0][,s<rotation>]` (any case, any order), one photo a line —
//! the form in which GNSS/IMU orientations of a flight come.
//!
//! - `<rotation>` are the project's rotation parameters (`omega, phi, kappa`
//!   for opk, `phi, omega, kappa` for pok, `q0, q1, q2, q3` for the
//!   quaternion) in the project's angle unit; with X0, Y0, Z0 all or none.
//! - `orientation` is `approx` (the default: starting values) or `known`
//!   (held fixed), as `approx = {…}` / `known = {…}` in the project file.
//! - `fixed` lists components held at their approximation, separated by
//!   spaces (`Z0`, `omega phi`).
//! - `sX0, sY0, sZ0` make the row's X0, Y0, Z0 a GNSS observation of the
//!   centre with those sigmas (object units); `somega, sphi, skappa` (opk/pok)
//!   make the row's angles an IMU observation (angle unit of the project).

use crate::angle_check::implausible_angles;
use crate::csv_util::{Row, Table};
use crate::input_file::{read_input_text, InputKind};
use crate::project::ProjectSettings;
use crate::FormatError;
use colinear_geometry::{RotationKind, RotationMatrix, Vector3};
use colinear_photogrammetry::{ExteriorOrientation, OrientationPrior, OrientationState, Sigma3};
use std::path::Path;

/// One row of a photo table, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoRow {
    /// 1-based line in the file.
    pub line: usize,
    /// The photo's id.
    pub id: String,
    /// Its camera's id.
    pub camera: String,
    /// Its orientation, approximate or known, if given.
    pub orientation: Option<OrientationState>,
    /// Components held fixed.
    pub fixed: Vec<String>,
    /// GNSS/IMU observations of the orientation.
    pub prior: Option<OrientationPrior>,
}

/// The column names of a photo table for a rotation kind.
fn columns(kind: RotationKind) -> Vec<String> {
    let rot = kind.param_names();
    let mut c: Vec<String> = ["id", "camera", "x0", "y0", "z0"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    c.extend(rot.iter().map(|s| s.to_string()));
    c.extend(
        ["orientation", "fixed", "sx0", "sy0", "sz0"]
            .iter()
            .map(|s| s.to_string()),
    );
    c.extend(rot.iter().map(|s| format!("s{s}")));
    c
}

/// Reads a photo table; every bad row is an error with its line and id.
pub fn read_photos_csv(path: &Path, settings: &ProjectSettings) -> Result<Vec<PhotoRow>, FormatError> {
    parse_photos_csv(&read_input_text(path, InputKind::Table)?, path, settings)
}

/// Parses the text of a photo table (`path` names it in errors).
pub fn parse_photos_csv(text: &str, path: &Path, settings: &ProjectSettings) -> Result<Vec<PhotoRow>, FormatError> {
    let kind = settings.rotation;
    let names = columns(kind);
    let known: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut table = Table::open(text, path, &known, &["id", "camera"])?;
    let cols: Vec<Option<usize>> = names.iter().map(|n| table.col(n)).collect();
    let rot_len = kind.len();
    let mut rows = Vec::new();
    while let Some(row) = table.next_row()? {
        rows.push(photo_row(&row, &cols, rot_len, settings)?);
    }
    Ok(rows)
}

fn photo_row(
    row: &Row<'_>,
    cols: &[Option<usize>],
    rot_len: usize,
    settings: &ProjectSettings,
) -> Result<PhotoRow, FormatError> {
    let kind = settings.rotation;
    let rot_names = kind.param_names();
    let id = row.required(cols[0], "id")?.to_string();
    let camera = row.required(cols[1], "camera")?.to_string();
    // X0, Y0, Z0 and the rotation parameters: all or none.
    let value_cols = &cols[2..5 + rot_len];
    let given = value_cols.iter().filter(|c| row.text(**c).is_some()).count();
    let mut field_names = vec!["X0", "Y0", "Z0"];
    field_names.extend(rot_names);
    let values = if given == 0 {
        None
    } else if given != value_cols.len() {
        return Err(row.invalid("photo", &id, &field_names.join(", "), "must be given all or none"));
    } else {
        let mut v = Vec::with_capacity(value_cols.len());
        for (c, n) in value_cols.iter().zip(&field_names) {
            v.push(row.required_number(*c, "photo", &id, n)?);
        }
        Some(v)
    };
    let flag = 5 + rot_len;
    let known = match row.text(cols[flag]) {
        None | Some("approx") => false,
        Some("known") => true,
        Some(other) => {
            return Err(row.invalid("photo", &id, "orientation", format!("{other:?} is not approx or known")))
        }
    };
    let geometry = |source| FormatError::Geometry {
        at: row.at(),
        entry: "photo",
        id: id.clone(),
        source,
    };
    let orientation = match &values {
        None if known => {
            return Err(row.invalid("photo", &id, "orientation", "known needs X0, Y0, Z0 and the rotation"))
        }
        None => None,
        Some(v) => {
            if let Some((name, problem)) = implausible_angles(kind, settings.angle_unit, &v[3..]) {
                return Err(row.invalid("photo", &id, name, problem));
            }
            let r = kind
                .matrix_from_params(&v[3..], settings.angle_unit)
                .map_err(geometry)?;
            let eo = ExteriorOrientation {
                centre_in_object: Vector3::new(v[0], v[1], v[2]),
                object_from_photo: RotationMatrix::new(r).map_err(geometry)?,
            };
            Some(if known {
                OrientationState::Known(eo)
            } else {
                OrientationState::Approximate(eo)
            })
        }
    };
    let fixed: Vec<String> = row
        .text(cols[flag + 1])
        .map(|s| s.split_whitespace().map(str::to_string).collect())
        .unwrap_or_default();
    for f in &fixed {
        if !["X0", "Y0", "Z0"].contains(&f.as_str()) && !rot_names.contains(&f.as_str()) {
            return Err(row.invalid(
                "photo",
                &id,
                "fixed",
                format!("names {f:?}, not a parameter of a {kind} orientation"),
            ));
        }
    }
    if !fixed.is_empty() && orientation.is_none() {
        return Err(row.invalid("photo", &id, "fixed", crate::project::FIXED_WITHOUT_VALUE));
    }
    let positive = |v: [f64; 3], names: [&str; 3]| -> Result<Vector3, FormatError> {
        match v.iter().zip(names).find(|(x, _)| **x <= 0.0) {
            Some((x, n)) => Err(row.invalid("photo", &id, n, format!("{x} must be > 0"))),
            None => Ok(Vector3::from(v)),
        }
    };
    let s = flag + 2;
    let centre_sigma = row.all_or_none([cols[s], cols[s + 1], cols[s + 2]], ["sX0", "sY0", "sZ0"], "photo", &id)?;
    let mut prior = OrientationPrior {
        centre: None,
        angles: None,
    };
    let need_values = |what: &str| {
        row.invalid(
            "photo",
            &id,
            what,
            "needs the row's X0, Y0, Z0 and rotation: it observes them",
        )
    };
    if let Some(sig) = centre_sigma {
        let v = values.as_ref().ok_or_else(|| need_values("sX0, sY0, sZ0"))?;
        prior.centre = Some((
            Vector3::new(v[0], v[1], v[2]),
            Sigma3::axes(positive(sig, ["sX0", "sY0", "sZ0"])?),
        ));
    }
    let angle_sigma_cols: Vec<Option<usize>> = cols[s + 3..].to_vec();
    if angle_sigma_cols.iter().any(|c| row.text(*c).is_some()) {
        if !matches!(kind, RotationKind::Opk | RotationKind::Pok) {
            return Err(row.invalid(
                "photo",
                &id,
                "s<rotation>",
                format!("priors on {kind} rotations are not supported; use opk or pok"),
            ));
        }
        let sn: Vec<String> = rot_names.iter().map(|n| format!("s{n}")).collect();
        let names = [sn[0].as_str(), sn[1].as_str(), sn[2].as_str()];
        let sig = row
            .all_or_none(
                [angle_sigma_cols[0], angle_sigma_cols[1], angle_sigma_cols[2]],
                names,
                "photo",
                &id,
            )?
            .unwrap_or([0.0; 3]);
        let v = values.as_ref().ok_or_else(|| need_values("angle sigmas"))?;
        let u = settings.angle_unit;
        let sig = positive(sig, names)?;
        prior.angles = Some((
            [u.to_rad(v[3]), u.to_rad(v[4]), u.to_rad(v[5])],
            Sigma3::axes(sig.map(|s| u.to_rad(s))),
        ));
    }
    if known && (prior.centre.is_some() || prior.angles.is_some()) {
        return Err(row.invalid(
            "photo",
            &id,
            "orientation",
            "known orientations take no sigmas (nothing to observe)",
        ));
    }
    let prior = (prior.centre.is_some() || prior.angles.is_some()).then_some(prior);
    Ok(PhotoRow {
        line: row.line,
        id,
        camera,
        orientation,
        fixed,
        prior,
    })
}
