//! The CSV tables of a line scanner project (docs/project-file.md):
//!
//! - a strip's trajectory, `time,X0,Y0,Z0,<rotation>[,sX0,sY0,sZ0]
//!   [,s<angles>]` (any case, any order), one GNSS/IMU record a line, times
//!   strictly increasing: the rotation (sensor → object) in the project's
//!   parameterisation and angle unit, the sigmas as in a photo table;
//! - the observations, `strip,line,point,time|line_number,x|pixel[,sigma]`:
//!   the time of the image line (seconds), or its number with the strip's
//!   `line_rate`; the focal-plane x (photo units), or the pixel position
//!   the line's `x(pixel)` turns into x.

use crate::csv_util::{Table, UniqueIds};
use crate::input_file::{read_input_text, InputKind};
use crate::project::ProjectSettings;
use crate::FormatError;
use colinear_geometry::{RotationKind, Vector3};
use std::path::Path;

/// One record of a trajectory file, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryRow {
    /// 1-based line in the file.
    pub line: usize,
    /// Time (seconds).
    pub time: f64,
    /// The centre X0, Y0, Z0.
    pub centre_in_object: Vector3,
    /// R (sensor → object).
    pub object_from_sensor: colinear_geometry::Matrix3,
    /// sX0, sY0, sZ0, if given.
    pub centre_sigma: Option<Vector3>,
    /// The angles' sigmas (radians), if given.
    pub angle_sigma: Option<Vector3>,
}

/// Reads a trajectory file; every bad row is an error with its line.
pub fn read_trajectory_csv(path: &Path, settings: &ProjectSettings) -> Result<Vec<TrajectoryRow>, FormatError> {
    parse_trajectory_csv(&read_input_text(path, InputKind::Table)?, path, settings)
}

/// Parses the text of a trajectory file (`path` names it in errors).
pub fn parse_trajectory_csv(
    text: &str,
    path: &Path,
    settings: &ProjectSettings,
) -> Result<Vec<TrajectoryRow>, FormatError> {
    let kind = settings.rotation;
    let unit = settings.angle_unit;
    if kind == RotationKind::AngleAxis {
        return Err(crate::error::syntax(
            path,
            None,
            "a trajectory's rotation is opk, pok or quaternion (the project's rotation is angle_axis)",
        ));
    }
    let rot = kind.param_names();
    let mut names: Vec<String> = ["time", "x0", "y0", "z0"].iter().map(|s| s.to_string()).collect();
    names.extend(rot.iter().map(|s| s.to_string()));
    names.extend(["sx0", "sy0", "sz0"].iter().map(|s| s.to_string()));
    let angled = kind != RotationKind::Quaternion;
    if angled {
        names.extend(rot.iter().map(|s| format!("s{s}")));
    }
    let known: Vec<&str> = names.iter().map(String::as_str).collect();
    let required: Vec<&str> = known[..4 + rot.len()].to_vec();
    let mut table = Table::open(text, path, &known, &required)?;
    let cols: Vec<Option<usize>> = names.iter().map(|n| table.col(n)).collect();
    let mut rows: Vec<TrajectoryRow> = Vec::new();
    while let Some(row) = table.next_row()? {
        let id = format!("at line {}", row.line);
        let entry = "trajectory record";
        let time = row.required_number(cols[0], entry, &id, "time")?;
        let id = format!("t = {time}");
        if let Some(prev) = rows.last() {
            if time <= prev.time {
                return Err(row.invalid(
                    entry,
                    &id,
                    "time",
                    format!("is not after the previous record's {} (times must increase)", prev.time),
                ));
            }
        }
        let mut v = [0.0; 7];
        for k in 0..3 + rot.len() {
            let name = if k < 3 { ["X0", "Y0", "Z0"][k] } else { rot[k - 3] };
            v[k] = row.required_number(cols[1 + k], entry, &id, name)?;
        }
        let params = &v[3..3 + rot.len()];
        let r = kind
            .matrix_from_params(params, unit)
            .map_err(|source| FormatError::Geometry {
                at: row.at(),
                entry,
                id: id.clone(),
                source,
            })?;
        let positive = |s: [f64; 3], what: &str| -> Result<Vector3, FormatError> {
            if s.iter().all(|x| *x > 0.0) {
                Ok(Vector3::from(s))
            } else {
                Err(row.invalid(entry, &id, what, "must be > 0"))
            }
        };
        let centre_sigma = row
            .all_or_none(
                [cols[4 + rot.len()], cols[5 + rot.len()], cols[6 + rot.len()]],
                ["sX0", "sY0", "sZ0"],
                entry,
                &id,
            )?
            .map(|s| positive(s, "sX0, sY0, sZ0"))
            .transpose()?;
        let angle_sigma = if angled {
            let c = 7 + rot.len();
            let sn: Vec<String> = rot.iter().map(|n| format!("s{n}")).collect();
            row.all_or_none(
                [cols[c], cols[c + 1], cols[c + 2]],
                [sn[0].as_str(), sn[1].as_str(), sn[2].as_str()],
                entry,
                &id,
            )?
            .map(|s| positive(s.map(|x| unit.to_rad(x)), &sn.join(", ")))
            .transpose()?
        } else {
            None
        };
        rows.push(TrajectoryRow {
            line: row.line,
            time,
            centre_in_object: Vector3::new(v[0], v[1], v[2]),
            object_from_sensor: r,
            centre_sigma,
            angle_sigma,
        });
    }
    if rows.len() < 2 {
        return Err(crate::error::syntax(
            path,
            None,
            format!("a trajectory needs two records or more ({} given)", rows.len()),
        ));
    }
    Ok(rows)
}

/// When an observation was made: a time, or a line number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LineTime {
    /// Seconds.
    Time(f64),
    /// The image line's number (its strip's `line_rate` makes it a time).
    LineNumber(f64),
}

/// Where along the line: focal-plane x or a pixel position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LineX {
    /// Photo units.
    X(f64),
    /// Pixel position (0 the centre of the first pixel).
    Pixel(f64),
}

/// One row of a line observation table.
#[derive(Debug, Clone, PartialEq)]
pub struct LineObservationRow {
    /// 1-based line in the file.
    pub line: usize,
    /// The strip's id.
    pub strip: String,
    /// The CCD line's name.
    pub ccd_line: String,
    /// The point's id.
    pub point: String,
    /// When.
    pub when: LineTime,
    /// Where along the line.
    pub along: LineX,
    /// Its sigma (photo units), if given.
    pub sigma: Option<f64>,
}

const OBSERVATION_COLUMNS: [&str; 8] = ["strip", "line", "point", "time", "line_number", "x", "pixel", "sigma"];

/// Reads a line observation table; every bad row is an error with its line.
pub fn read_line_observations_csv(path: &Path) -> Result<Vec<LineObservationRow>, FormatError> {
    parse_line_observations_csv(&read_input_text(path, InputKind::Table)?, path)
}

/// Parses the text of a line observation table (`path` names it in errors).
pub fn parse_line_observations_csv(text: &str, path: &Path) -> Result<Vec<LineObservationRow>, FormatError> {
    let mut table = Table::open(text, path, &OBSERVATION_COLUMNS, &["strip", "line", "point"])?;
    let [cs, cl, cp, ct, cn, cx, cpx, csig] = OBSERVATION_COLUMNS.map(|c| table.col(c));
    let entry = "observation";
    let mut rows = Vec::new();
    // A row repeated (the same strip, line, point and time) would count
    // one measurement twice, as a frame photo's point measured twice.
    let mut ids = UniqueIds::default();
    while let Some(row) = table.next_row()? {
        let strip = row.required(cs, "strip")?.to_string();
        let ccd_line = row.required(cl, "line")?.to_string();
        let point = row.required(cp, "point")?.to_string();
        let id = format!("{strip}/{ccd_line}/{point}");
        let one_of = |a: Option<f64>, b: Option<f64>, names: &str| match (a, b) {
            (Some(a), None) => Ok((Some(a), None)),
            (None, Some(b)) => Ok((None, Some(b))),
            _ => Err(row.invalid(entry, &id, names, "give one of the two")),
        };
        let when = match one_of(
            row.number(ct, entry, &id, "time")?,
            row.number(cn, entry, &id, "line_number")?,
            "time, line_number",
        )? {
            (Some(t), _) => LineTime::Time(t),
            (_, n) => LineTime::LineNumber(n.unwrap_or_default()),
        };
        let along = match one_of(
            row.number(cx, entry, &id, "x")?,
            row.number(cpx, entry, &id, "pixel")?,
            "x, pixel",
        )? {
            (Some(x), _) => LineX::X(x),
            (_, p) => LineX::Pixel(p.unwrap_or_default()),
        };
        let sigma = row.number(csig, entry, &id, "sigma")?;
        if let Some(s) = sigma {
            if s <= 0.0 {
                return Err(row.invalid(entry, &id, "sigma", format!("{s} must be > 0")));
            }
        }
        let at = match when {
            LineTime::Time(t) => format!("time {t:?}"),
            LineTime::LineNumber(n) => format!("line_number {n:?}"),
        };
        ids.insert(&row, entry, &format!("{id} at {at}"))?;
        rows.push(LineObservationRow {
            line: row.line,
            strip,
            ccd_line,
            point,
            when,
            along,
            sigma,
        });
    }
    Ok(rows)
}
