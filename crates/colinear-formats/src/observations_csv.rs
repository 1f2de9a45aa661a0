//! CSV list of image observations: a header naming `photo`, `point`, `x`,
//! `y` and optionally `sigma` or `sxx, sxy, syy` (a 2×2 covariance; any case, any order, extra columns ignored),
//! then one measured photo point a line (photo units, y up).

use crate::{FormatError, Location};
use colinear_geometry::Vector2;
use std::path::Path;

/// One row of an observation list.
#[derive(Debug, Clone, PartialEq)]
pub struct ObservationRow {
    /// 1-based line in the file.
    pub line: usize,
    /// Photo id.
    pub photo: String,
    /// Point id.
    pub point: String,
    /// Measured photo coordinates.
    pub xy: Vector2<f64>,
    /// Its sigma, if given.
    pub sigma: Option<f64>,
    /// Its covariance `[sxx, sxy, syy]`, if given (columns sxx, sxy, syy).
    pub cov: Option<[f64; 3]>,
}

/// Reads an observation list; every bad row is an error with its line.
pub fn read_observations_csv(path: &Path) -> Result<Vec<ObservationRow>, FormatError> {
    let text = std::fs::read_to_string(path).map_err(|source| FormatError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_observations_csv(&text, path)
}

/// Parses the text of an observation list (`path` names it in errors).
pub fn parse_observations_csv(text: &str, path: &Path) -> Result<Vec<ObservationRow>, FormatError> {
    let at = |line: Option<usize>| Location {
        path: path.to_path_buf(),
        line,
    };
    let (mut reader, headers) = crate::csv_util::csv_with_header(text, path)?;
    let col = |name: &str| headers.iter().position(|h| h == name);
    let (Some(cp), Some(cq), Some(cx), Some(cy)) = (col("photo"), col("point"), col("x"), col("y")) else {
        return Err(FormatError::Syntax {
            at: at(Some(1)),
            message: format!("header must name the columns photo, point, x, y (found {headers:?})"),
        });
    };
    let cs = col("sigma");
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| FormatError::Syntax {
            at: at(e.position().map(|p| p.line() as usize)),
            message: e.to_string(),
        })?;
        let line = record.position().map(|p| p.line() as usize).unwrap_or(0);
        let get = |c: usize, name: &str| {
            record
                .get(c)
                .filter(|s| !s.is_empty())
                .ok_or_else(|| FormatError::Syntax {
                    at: at(Some(line)),
                    message: format!("missing column {name}"),
                })
        };
        let photo = get(cp, "photo")?.to_string();
        let point = get(cq, "point")?.to_string();
        let id = format!("{photo}/{point}");
        let num = |c: usize, name: &str| -> Result<f64, FormatError> {
            let raw = get(c, name)?;
            crate::project::parse_finite(raw).ok_or_else(|| FormatError::InvalidValue {
                at: at(Some(line)),
                entry: "observation",
                id: id.clone(),
                field: name.into(),
                problem: format!("{raw:?} is not a finite number"),
            })
        };
        let xy = Vector2::new(num(cx, "x")?, num(cy, "y")?);
        let sigma = match cs.and_then(|c| record.get(c)).filter(|s| !s.is_empty()) {
            None => None,
            Some(_) => {
                let s = num(cs.unwrap_or(0), "sigma")?;
                if s <= 0.0 {
                    return Err(FormatError::InvalidValue {
                        at: at(Some(line)),
                        entry: "observation",
                        id,
                        field: "sigma".into(),
                        problem: format!("{s} must be > 0"),
                    });
                }
                Some(s)
            }
        };
        let cov = match (col("sxx"), col("sxy"), col("syy")) {
            (Some(a), Some(b), Some(c)) if record.get(a).is_some_and(|v| !v.is_empty()) => {
                Some([num(a, "sxx")?, num(b, "sxy")?, num(c, "syy")?])
            }
            _ => None,
        };
        rows.push(ObservationRow {
            line,
            photo,
            point,
            xy,
            sigma,
            cov,
        });
    }
    Ok(rows)
}
