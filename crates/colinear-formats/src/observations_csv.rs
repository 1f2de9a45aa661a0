//! CSV table of image observations: `photo,point,x,y[,sigma]` or
//! `photo,point,x,y,sxx,sxy,syy` (a 2×2 covariance; any case, any order),
//! one measured photo point a line (photo units, y up).

use crate::csv_util::{parse_finite, Row, Table};
use crate::input_file::{read_input_text, InputKind};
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
    for_each_observation(&read_input_text(path, InputKind::Table)?, path, |r| {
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

/// Streams the rows of an observation table into `f`, in file order (no
/// list of every row is held: a million observations go straight into the
/// image block).
pub fn for_each_observation(
    text: &str,
    path: &Path,
    mut f: impl FnMut(ObservationRow) -> Result<(), FormatError>,
) -> Result<(), FormatError> {
    for_each_located_observation(text, path, &mut (), |_, _| (), |_, row, ()| f(row), &|_| ())
}

/// [`for_each_observation`] with a step `locate(state, row)` that runs on
/// every thread before `f(state, row, located)` runs serially: the text is
/// parsed and located in parts of whole lines, a bounded window of parts
/// at a time. The first bad row in file order is the error, after `f` has
/// seen every row before it, as a serial reader would give.
pub(crate) fn for_each_located_observation<S: Sync, L: Send>(
    text: &str,
    path: &Path,
    state: &mut S,
    locate: impl Fn(&S, &ObservationRow) -> L + Sync,
    mut f: impl FnMut(&mut S, ObservationRow, L) -> Result<(), FormatError>,
    progress: &dyn Fn(f64),
) -> Result<(), FormatError> {
    use rayon::prelude::*;
    const PART_BYTES: usize = 1 << 18;
    let table = Table::open(text, path, &COLUMNS, &["photo", "point", "x", "y"])?;
    let cols = COLUMNS.map(|c| table.col(c));
    let parts = table.split(PART_BYTES);
    let window = 8 * rayon::current_num_threads().max(1);
    let total = parts.len().max(1);
    let mut done = 0;
    let mut parts = parts.into_iter();
    loop {
        let batch: Vec<Table<'_>> = parts.by_ref().take(window).collect();
        if batch.is_empty() {
            return Ok(());
        }
        done += batch.len();
        let shared: &S = state;
        let parsed: Vec<Parsed<L>> = batch
            .into_par_iter()
            .map(|mut t| {
                let mut rows = Vec::new();
                loop {
                    match t
                        .next_row()
                        .and_then(|r| r.map(|row| parse_row(&row, cols)).transpose())
                    {
                        Ok(Some(r)) => {
                            let l = locate(shared, &r);
                            rows.push((r, l));
                        }
                        Ok(None) => return (rows, None),
                        Err(e) => return (rows, Some(e)),
                    }
                }
            })
            .collect();
        for (rows, err) in parsed {
            for (r, l) in rows {
                f(state, r, l)?;
            }
            if let Some(e) = err {
                return Err(e);
            }
        }
        progress(done as f64 / total as f64);
    }
}

/// The rows of one part, each with what was located for it, and the
/// part's first error (its rows end there).
type Parsed<L> = (Vec<(ObservationRow, L)>, Option<FormatError>);

/// One row, checked.
fn parse_row(row: &Row<'_>, cols: [Option<usize>; 8]) -> Result<ObservationRow, FormatError> {
    let [cp, cq, cx, cy, cs, cxx, cxy, cyy] = cols;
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
    Ok(ObservationRow {
        line: row.line,
        photo: photo.to_string(),
        point: point.to_string(),
        xy,
        sigma,
        cov,
    })
}
