//! ESRI ASCII grid (`.asc`): a terrain model for monoplotting.
//!
//! ```text
//! ncols 4
//! nrows 3
//! xllcorner 1000.0      (or xllcenter: then the corner is half a cell less)
//! yllcorner 2000.0
//! cellsize 10.0
//! NODATA_value -9999    (optional)
//! h h h h               (rows from the north)
//! ```

use crate::{FormatError, Location};
use colinear_geometry::terrain::GridDtm;
use std::path::Path;

/// Largest grid accepted (cells): a header cannot make colinear allocate
/// more than the file could hold.
const MAX_CELLS: usize = 400_000_000;

/// Reads an ESRI ASCII grid.
pub fn read_esri_grid(path: &Path) -> Result<GridDtm, FormatError> {
    let text = crate::read_input_text(path, crate::InputKind::Grid)?;
    parse_esri_grid(&text, path)
}

/// Parses the text of an ESRI ASCII grid (`path` names it in errors).
pub fn parse_esri_grid(text: &str, path: &Path) -> Result<GridDtm, FormatError> {
    let at = |line: usize| Location {
        path: path.to_path_buf(),
        line: Some(line),
    };
    let syntax = |line: usize, message: String| FormatError::Syntax { at: at(line), message };
    let mut header = std::collections::HashMap::new();
    let mut lines = text.lines().enumerate().peekable();
    while let Some((i, l)) = lines.peek().copied() {
        let mut parts = l.split_whitespace();
        let Some(key) = parts.next() else {
            lines.next();
            continue;
        };
        if key.parse::<f64>().is_ok() || key == "-" {
            break;
        }
        let value = parts
            .next()
            .ok_or_else(|| syntax(i + 1, format!("header {key} has no value")))?;
        let v: f64 = value
            .parse()
            .map_err(|_| syntax(i + 1, format!("header {key}: {value:?} is not a number")))?;
        header.insert(key.to_ascii_lowercase(), (v, i + 1));
        lines.next();
    }
    let get = |k: &str| {
        header
            .get(k)
            .map(|v| v.0)
            .ok_or_else(|| syntax(1, format!("header {k} missing")))
    };
    let (ncols, nrows, cell) = (get("ncols")?, get("nrows")?, get("cellsize")?);
    let valid =
        ncols >= 2.0 && nrows >= 2.0 && ncols.fract() == 0.0 && nrows.fract() == 0.0 && cell > 0.0 && cell.is_finite();
    if !valid {
        return Err(syntax(
            1,
            format!("ncols {ncols}, nrows {nrows} must be integers ≥ 2 and cellsize {cell} > 0"),
        ));
    }
    let (ncols, nrows) = (ncols as usize, nrows as usize);
    let cells = ncols
        .checked_mul(nrows)
        .filter(|&c| c <= MAX_CELLS && c <= text.len())
        .ok_or_else(|| {
            syntax(
                1,
                format!("{ncols} × {nrows} cells do not fit the file ({} bytes)", text.len()),
            )
        })?;
    let half = 0.5 * cell;
    let x_ll = header
        .get("xllcorner")
        .map(|v| v.0)
        .or_else(|| header.get("xllcenter").map(|v| v.0 - half))
        .ok_or_else(|| syntax(1, "header xllcorner missing".into()))?;
    let y_ll = header
        .get("yllcorner")
        .map(|v| v.0)
        .or_else(|| header.get("yllcenter").map(|v| v.0 - half))
        .ok_or_else(|| syntax(1, "header yllcorner missing".into()))?;
    let nodata = header.get("nodata_value").map(|v| v.0);
    let mut heights = Vec::with_capacity(cells);
    for (i, l) in lines {
        for tok in l.split_whitespace() {
            let v: f64 = tok
                .parse()
                .map_err(|_| syntax(i + 1, format!("{tok:?} is not a number")))?;
            if !v.is_finite() {
                return Err(syntax(i + 1, format!("{tok:?} is not finite")));
            }
            heights.push(if Some(v) == nodata { None } else { Some(v) });
            if heights.len() > cells {
                return Err(syntax(i + 1, format!("more than {cells} values")));
            }
        }
    }
    if heights.len() != cells {
        return Err(syntax(
            text.lines().count(),
            format!("{} values, the header announces {cells}", heights.len()),
        ));
    }
    if heights.iter().all(Option::is_none) {
        return Err(syntax(
            text.lines().count(),
            "every cell is NODATA: the grid has no height to monoplot on".to_string(),
        ));
    }
    Ok(GridDtm {
        ncols,
        nrows,
        x_ll,
        y_ll,
        cell,
        heights,
    })
}
