//! CSV table of object points: `id,X,Y,Z[,role][,sX,sY,sZ]` (any case, any
//! order), one point a line. `role` is `control` (the default when the
//! column or the field is empty), `check` or `tie`; `sX, sY, sZ` make a
//! control point weighted (object units, all three or none); a tie point
//! may leave X, Y, Z empty (it is intersected) or give them as
//! approximations. The same rules as `[[point]]` in the project file.

use crate::csv_util::{Table, UniqueIds};
use crate::input_file::{read_input_text, InputKind};
use crate::FormatError;
use colinear_geometry::Vector3;
use colinear_photogrammetry::PointRole;
use std::path::Path;

/// One row of a point table.
#[derive(Debug, Clone, PartialEq)]
pub struct PointRow {
    /// 1-based line in the file.
    pub line: usize,
    /// The point's id.
    pub id: String,
    /// Object coordinates (None: a tie point without approximation).
    pub point_in_object: Option<Vector3>,
    /// Its role.
    pub role: PointRole,
    /// Per-axis sigmas of a weighted control point.
    pub sigma: Option<Vector3>,
}

/// What is out of the documented range (docs/reliability.md) in a point's
/// coordinates or its control sigmas: the field and the problem, for the
/// caller to name with the file, line and id (#29: X = 1e300 was blamed on
/// another point's intersection, a sigma of 1e-300 on parallel rays).
pub(crate) fn point_out_of_range(
    point_in_object: Option<&Vector3>,
    axis_sigmas: Option<&Vector3>,
) -> Option<(&'static str, String)> {
    use colinear_geometry::limits::{sigma, within, MAX_OBJECT_COORDINATE};
    for (k, name) in ["X", "Y", "Z"].into_iter().enumerate() {
        if let Some(v) = point_in_object.map(|p| p[k]) {
            if let Err(e) = within("object coordinate", v, MAX_OBJECT_COORDINATE) {
                return Some((name, e.to_string()));
            }
        }
        if let Some(s) = axis_sigmas.map(|s| s[k]) {
            if let Err(e) = sigma("control point sigma", s) {
                return Some((["sX", "sY", "sZ"][k], e.to_string()));
            }
        }
    }
    None
}

/// The columns a point table may have.
const COLUMNS: [&str; 8] = ["id", "x", "y", "z", "role", "sx", "sy", "sz"];

/// Reads a point table; every bad row is an error with its line and id.
pub fn read_points_csv(path: &Path) -> Result<Vec<PointRow>, FormatError> {
    parse_points_csv(&read_input_text(path, InputKind::Table)?, path)
}

/// Parses the text of a point table (`path` only names it in errors).
pub fn parse_points_csv(text: &str, path: &Path) -> Result<Vec<PointRow>, FormatError> {
    let mut table = Table::open(text, path, &COLUMNS, &["id", "x", "y", "z"])?;
    let [ci, cx, cy, cz, cr, csx, csy, csz] = COLUMNS.map(|c| table.col(c));
    let mut rows = Vec::new();
    let mut ids = UniqueIds::default();
    while let Some(row) = table.next_row()? {
        let id = row.required(ci, "id")?.to_string();
        ids.insert(&row, "point", &id)?;
        let role = match row.text(cr) {
            None | Some("control") => PointRole::Control,
            Some("check") => PointRole::Check,
            Some("tie") => PointRole::Tie,
            Some(other) => {
                return Err(row.invalid("point", &id, "role", format!("{other:?} is not control, check or tie")))
            }
        };
        let point_in_object = row
            .all_or_none([cx, cy, cz], ["X", "Y", "Z"], "point", &id)?
            .map(Vector3::from);
        if point_in_object.is_none() && role != PointRole::Tie {
            return Err(row.invalid("point", &id, "X, Y, Z", "are required for control and check points"));
        }
        let sigma = row.all_or_none([csx, csy, csz], ["sX", "sY", "sZ"], "point", &id)?;
        if let Some(s) = sigma {
            if role != PointRole::Control {
                return Err(row.invalid("point", &id, "sX, sY, sZ", "apply to control points only"));
            }
            if let Some((k, v)) = s.iter().enumerate().find(|(_, v)| **v <= 0.0) {
                return Err(row.invalid("point", &id, ["sX", "sY", "sZ"][k], format!("{v} must be > 0")));
            }
        }
        let sigma = sigma.map(Vector3::from);
        if let Some((field, problem)) = point_out_of_range(point_in_object.as_ref(), sigma.as_ref()) {
            return Err(row.invalid("point", &id, field, problem));
        }
        rows.push(PointRow {
            line: row.line,
            id,
            point_in_object,
            role,
            sigma,
        });
    }
    Ok(rows)
}
