//! CSV table of interior orientations per photo, for the task commands
//! (`resect`, `intersect`, `monoplot --cameras FILE`): a header naming
//! `photo`, `c` and optionally `x0, y0, k1, k2, k3, p1, p2, b1, b2, aspect` (any case, any
//! order; missing or empty values are 0), photo units. Every value is
//! checked as a project file's camera is.

use crate::csv_util::{Table, UniqueIds};
use crate::input_file::{read_input_text, InputKind};
use crate::FormatError;
use colinear_geometry::{BrownDistortion, InteriorOrientation};
use std::path::Path;

const COLUMNS: [&str; 12] = [
    "photo", "c", "x0", "y0", "k1", "k2", "k3", "p1", "p2", "b1", "b2", "aspect",
];

/// Reads a camera table: (line, photo id, interior orientation) per row.
pub fn read_cameras_csv(path: &Path) -> Result<Vec<(usize, String, InteriorOrientation)>, FormatError> {
    let text = read_input_text(path, InputKind::Table)?;
    let mut table = Table::open(&text, path, &COLUMNS, &["photo", "c"])?;
    let cols: Vec<Option<usize>> = COLUMNS.iter().map(|n| table.col(n)).collect();
    let mut out = Vec::new();
    let mut ids = UniqueIds::default();
    while let Some(row) = table.next_row()? {
        let id = row.required(cols[0], "photo")?.to_string();
        ids.insert(&row, "photo", &id)?;
        let mut v = [0.0; 11];
        for (k, name) in COLUMNS.iter().enumerate().skip(1) {
            v[k - 1] = row.number(cols[k], "photo", &id, name)?.unwrap_or(0.0);
        }
        let distortion = BrownDistortion::from_array(std::array::from_fn(|i| v[3 + i]));
        let io = InteriorOrientation::with_distortion(v[0], v[1], v[2], distortion).map_err(|source| {
            FormatError::Geometry {
                at: row.at(),
                entry: "photo",
                id: id.clone(),
                source,
            }
        })?;
        out.push((row.line, id, io));
    }
    Ok(out)
}
