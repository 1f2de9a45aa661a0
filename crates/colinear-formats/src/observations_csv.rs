//! CSV table of image observations: `photo,point,x,y[,sigma]` or
//! `photo,point,x,y,sxx,sxy,syy` (a 2×2 covariance; any case, any order),
//! one measured photo point a line (photo units, y up).

use crate::csv_util::{parse_finite, read_text, Table};
use crate::FormatError;
use colinear_geometry::Vector2;
use std::path::Path;

/// One row of an observation table.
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

/// The columns an observation table may have.
const COLUMNS: [&str; 8] = ["photo", "point", "x", "y", "sigma", "sxx", "sxy", "syy"];

/// Reads an observation table; every bad row is an error with its line.
pub fn read_observations_csv(path: &Path) -> Result<Vec<ObservationRow>, FormatError> {
    let mut rows = Vec::new();
    for_each_observation(&read_text(path)?, path, |r| {
        rows.push(r);
        Ok(())
    })?;
    Ok(rows)
}

/// Parses the text of an observation table (`path` names it in errors).
pub fn parse_observations_csv(text: &str, path: &Path) -> Result<Vec<ObservationRow>, FormatError> {
    let mut rows = Vec::new();
    for_each_observation(text, path, |r| {
        rows.push(r);
        Ok(())
    })?;
    Ok(rows)
}

/// Streams the rows of an observation table into `f` (no list of rows is
/// held: a million observations go straight into the image block).
pub fn for_each_observation(
    text: &str,
    path: &Path,
    mut f: impl FnMut(ObservationRow) -> Result<(), FormatError>,
) -> Result<(), FormatError> {
    let mut table = Table::open(text, path, &COLUMNS, &["photo", "point", "x", "y"])?;
    let [cp, cq, cx, cy, cs, cxx, cxy, cyy] = COLUMNS.map(|c| table.col(c));
    while let Some(row) = table.next_row()? {
        let photo = row.required(cp, "photo")?;
        let point = row.required(cq, "point")?;
        // The entry's id is formatted only for an error (a million rows).
        let id = || format!("{photo}/{point}");
        let fast = |c: Option<usize>| row.text(c).and_then(parse_finite);
        let xy = match (fast(cx), fast(cy)) {
            (Some(x), Some(y)) => Vector2::new(x, y),
            _ => Vector2::new(
                row.required_number(cx, "observation", &id(), "x")?,
                row.required_number(cy, "observation", &id(), "y")?,
            ),
        };
        let sigma = match row.text(cs) {
            None => None,
            Some(_) => Some(row.required_number(cs, "observation", &id(), "sigma")?),
        };
        if let Some(s) = sigma {
            if s <= 0.0 {
                return Err(row.invalid("observation", &id(), "sigma", format!("{s} must be > 0")));
            }
        }
        let cov = if cxx.is_some() || cxy.is_some() || cyy.is_some() {
            row.all_or_none([cxx, cxy, cyy], ["sxx", "sxy", "syy"], "observation", &id())?
        } else {
            None
        };
        let r = ObservationRow {
            line: row.line,
            photo: photo.to_string(),
            point: point.to_string(),
            xy,
            sigma,
            cov,
        };
        f(r)?;
    }
    Ok(())
}
