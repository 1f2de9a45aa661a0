//! CSV list of exterior orientations: a header naming `photo`, `X0`, `Y0`,
//! `Z0` and the rotation's parameters (`omega, phi, kappa` for opk; any
//! case), angles in the unit given by the caller.

use crate::{FormatError, Location};
use colinear_geometry::{AngleUnit, RotationKind, RotationMatrix, Vector3};
use colinear_photogrammetry::ExteriorOrientation;
use std::path::Path;

/// Reads orientations: (line, photo id, orientation) per row.
pub fn read_orientations_csv(
    path: &Path,
    kind: RotationKind,
    unit: AngleUnit,
) -> Result<Vec<(usize, String, ExteriorOrientation)>, FormatError> {
    let text = std::fs::read_to_string(path).map_err(|source| FormatError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let at = |line: Option<usize>| Location {
        path: path.to_path_buf(),
        line,
    };
    let (mut reader, headers) = crate::csv_util::csv_with_header(&text, path)?;
    let mut names = vec!["photo", "x0", "y0", "z0"];
    names.extend(kind.param_names());
    let cols: Vec<Option<usize>> = names.iter().map(|n| headers.iter().position(|h| h == n)).collect();
    if cols.iter().any(|c| c.is_none()) {
        return Err(FormatError::Syntax {
            at: at(Some(1)),
            message: format!("header must name the columns {} (found {headers:?})", names.join(", ")),
        });
    }
    let cols: Vec<usize> = cols.into_iter().flatten().collect();
    let mut out = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| FormatError::Syntax {
            at: at(e.position().map(|p| p.line() as usize)),
            message: e.to_string(),
        })?;
        let line = record.position().map(|p| p.line() as usize).unwrap_or(0);
        let id = record.get(cols[0]).unwrap_or("").to_string();
        if id.is_empty() {
            return Err(FormatError::Syntax {
                at: at(Some(line)),
                message: "empty photo id".into(),
            });
        }
        let mut v = Vec::new();
        for (k, &c) in cols.iter().enumerate().skip(1) {
            let raw = record.get(c).unwrap_or("");
            v.push(
                crate::project::parse_finite(raw).ok_or_else(|| FormatError::InvalidValue {
                    at: at(Some(line)),
                    entry: "photo",
                    id: id.clone(),
                    field: names[k].into(),
                    problem: format!("{raw:?} is not a finite number"),
                })?,
            );
        }
        let geo = |source| FormatError::Geometry {
            at: at(Some(line)),
            entry: "photo",
            id: id.clone(),
            source,
        };
        let r = kind.matrix_from_params(&v[3..], unit).map_err(geo)?;
        let eo = ExteriorOrientation {
            centre_in_object: Vector3::new(v[0], v[1], v[2]),
            cam_to_object: RotationMatrix::new(r).map_err(geo)?,
        };
        out.push((line, id, eo));
    }
    Ok(out)
}
