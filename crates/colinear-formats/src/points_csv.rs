//! CSV list of object points: a header `id,X,Y,Z` (case-insensitive, any
//! extra columns ignored), then one point a line. Ids may be any text.

use crate::{FormatError, Location};
use colinear_geometry::Vector3;
use std::path::Path;

/// One row of a point list.
#[derive(Debug, Clone, PartialEq)]
pub struct PointRow {
    /// 1-based line in the file.
    pub line: usize,
    /// The point's id.
    pub id: String,
    /// Object coordinates.
    pub point_in_object: Vector3,
}

/// Reads a point list; every bad row is an error with its line.
pub fn read_points_csv(path: &Path) -> Result<Vec<PointRow>, FormatError> {
    let text = std::fs::read_to_string(path).map_err(|source| FormatError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_points_csv(&text, path)
}

/// Parses the text of a point list (`path` only names it in errors).
pub fn parse_points_csv(text: &str, path: &Path) -> Result<Vec<PointRow>, FormatError> {
    let at = |line: Option<usize>| Location {
        path: path.to_path_buf(),
        line,
    };
    let (mut reader, headers) = crate::csv_util::csv_with_header(text, path)?;
    let col = |name: &str| headers.iter().position(|h| h == name);
    let (Some(ci), Some(cx), Some(cy), Some(cz)) = (col("id"), col("x"), col("y"), col("z")) else {
        return Err(FormatError::Syntax {
            at: at(Some(1)),
            message: format!("header must name the columns id, X, Y, Z (found {headers:?})"),
        });
    };
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map(|p| p.line() as usize);
            FormatError::Syntax {
                at: at(line),
                message: e.to_string(),
            }
        })?;
        let line = record.position().map(|p| p.line() as usize).unwrap_or(0);
        let id = record.get(ci).unwrap_or("").to_string();
        if id.is_empty() {
            return Err(FormatError::Syntax {
                at: at(Some(line)),
                message: "empty point id".into(),
            });
        }
        let mut xyz = [0.0; 3];
        for (k, (&c, name)) in [cx, cy, cz].iter().zip(["X", "Y", "Z"]).enumerate() {
            let raw = record.get(c).ok_or_else(|| FormatError::Syntax {
                at: at(Some(line)),
                message: format!("point {id}: missing column {name}"),
            })?;
            xyz[k] = crate::project::parse_finite(raw).ok_or_else(|| FormatError::InvalidValue {
                at: at(Some(line)),
                entry: "point",
                id: id.clone(),
                field: name.into(),
                problem: format!("{raw:?} is not a finite number"),
            })?;
        }
        rows.push(PointRow {
            line,
            id,
            point_in_object: Vector3::from(xyz),
        });
    }
    Ok(rows)
}
