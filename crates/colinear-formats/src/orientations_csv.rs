//! CSV table of exterior orientations: a header naming `photo`, `X0`, `Y0`,
//! `Z0` and the rotation's parameters (`omega, phi, kappa` for opk; any
//! case), angles in the unit given by the caller.

use crate::angle_check::implausible_angles;
use crate::csv_util::{Table, UniqueIds};
use crate::input_file::{read_input_text, InputKind};
use crate::FormatError;
use colinear_geometry::{AngleUnit, RotationKind, RotationMatrix, Vector3};
use colinear_photogrammetry::ExteriorOrientation;
use std::path::Path;

/// Reads orientations: (line, photo id, orientation) per row.
pub fn read_orientations_csv(
    path: &Path,
    kind: RotationKind,
    unit: AngleUnit,
) -> Result<Vec<(usize, String, ExteriorOrientation)>, FormatError> {
    let text = read_input_text(path, InputKind::Table)?;
    let mut names = vec!["photo", "x0", "y0", "z0"];
    names.extend(kind.param_names());
    let mut table = Table::open(&text, path, &names, &names)?;
    let cols: Vec<Option<usize>> = names.iter().map(|n| table.col(n)).collect();
    let mut out = Vec::new();
    let mut ids = UniqueIds::default();
    while let Some(row) = table.next_row()? {
        let id = row.required(cols[0], "photo")?.to_string();
        ids.insert(&row, "photo", &id)?;
        let mut v = Vec::with_capacity(names.len() - 1);
        for (c, n) in cols.iter().zip(&names).skip(1) {
            v.push(row.required_number(*c, "photo", &id, n)?);
        }
        let geo = |source| FormatError::Geometry {
            at: row.at(),
            entry: "photo",
            id: id.clone(),
            source,
        };
        if let Some((name, problem)) = implausible_angles(kind, unit, &v[3..]) {
            return Err(row.invalid("photo", &id, name, problem));
        }
        let r = kind.matrix_from_params(&v[3..], unit).map_err(geo)?;
        let eo = ExteriorOrientation {
            centre_in_object: Vector3::new(v[0], v[1], v[2]),
            object_from_photo: RotationMatrix::new(r).map_err(geo)?,
        };
        out.push((row.line, id, eo));
    }
    Ok(out)
}
