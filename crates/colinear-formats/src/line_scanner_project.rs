//! A line scanner project (docs/project-file.md, "Line scanners"): one
//! `[[camera]]` of `model = "line_scanner"` with its CCD lines, a
//! `[[strip]]` per flight line with its trajectory file and fix spacing,
//! points as for frames, and a line observation table.
//!
//! A strip's orientation fixes are placed at equal intervals of at most
//! `fix_spacing` seconds over its trajectory's span (both ends included),
//! or at the trajectory's records when no spacing is given. Each fix's
//! approximation is the recorded trajectory interpolated at its time
//! (Lagrange cubic, SLERP: the same interpolation as the fixes', docs/
//! line-scanner.md); where sigmas are given, that value is also the fix's
//! GNSS and IMU observation, with the sigmas of the record nearest in time.

use crate::input_file::{read_input_text, InputKind};
use crate::line_scanner_csv::{parse_line_observations_csv, read_trajectory_csv, LineTime, LineX, TrajectoryRow};
use crate::project::{Entry, ProjectSettings, RawCamera, RawHeader, RawId, TableLines};
use crate::{FormatError, Location};
use colinear_geometry::limits;
use colinear_geometry::line_scanner::{CcdLine, LineScannerCamera, LineScannerError, OrientationFix, Trajectory};
use colinear_geometry::rotation::{rot_x, rot_y};
use colinear_geometry::{AngleUnit, Matrix3, RotationKind, RotationMatrix, Vector3};
use colinear_photogrammetry::line_scanner::{LineObservation, LineScannerBlock, Strip};
use colinear_photogrammetry::{ObjectPoint, PointId, Sigma3};
use serde::Deserialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The most orientation fixes a project's strips may have in all (a fix
/// spacing far below the trajectories' spans is refused, not allocated).
pub const MAX_FIXES_PER_STRIP: usize = 1_000_000;

/// One CCD line of a line scanner camera.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawLine {
    name: String,
    y: f64,
    x: Vec<f64>,
    pixels: usize,
}

/// One `[[strip]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawStrip {
    id: RawId,
    camera: RawId,
    trajectory: String,
    fix_spacing: Option<f64>,
    gnss_sigma: Option<Vec<f64>>,
    imu_sigma: Option<Vec<f64>>,
    line_rate: Option<f64>,
    first_line_time: Option<f64>,
}

/// What the project reader hands over: the tables, the points read.
pub(crate) struct RawParts {
    pub(crate) header: RawHeader,
    pub(crate) camera: Vec<RawCamera>,
    pub(crate) strip: Vec<RawStrip>,
    pub(crate) points: Vec<(ObjectPoint, Location)>,
}

/// A line scanner project read and validated.
#[derive(Debug, Clone)]
pub struct LineScannerProject {
    /// The file it came from.
    pub path: PathBuf,
    /// `[project]` settings (angle unit and rotation of the trajectory
    /// files and the results, photo_sigma).
    pub settings: ProjectSettings,
    /// The camera's id.
    pub camera_id: String,
    /// Camera, strips, points and observations.
    pub block: LineScannerBlock,
}

/// The covariance about the object axes of the small rotation `δR Rᵀ` of
/// angles with sigmas σ (radians): `M diag(σ²) Mᵀ`, M's columns the axes
/// each angle turns about (opk, R = R_x(ω) R_y(φ) R_z(κ): e_x, R_x e_y,
/// R_x R_y e_z; pok, R = R_y(φ) R_x(ω) R_z(κ): e_y, R_y e_x, R_y R_x e_z).
pub fn angle_sigmas_about_object_axes(kind: RotationKind, angles: [f64; 3], sigma: Vector3) -> Option<Sigma3> {
    let (e1, e2, e3) = (Vector3::x(), Vector3::y(), Vector3::z());
    let columns = match kind {
        RotationKind::Opk => {
            let rx = rot_x(angles[0]);
            [e1, rx * e2, rx * rot_y(angles[1]) * e3]
        }
        RotationKind::Pok => {
            let ry = rot_y(angles[0]);
            [e2, ry * e1, ry * rot_x(angles[1]) * e3]
        }
        _ => return None,
    };
    let m = Matrix3::from_columns(&columns);
    Sigma3::covariance(m * Matrix3::from_diagonal(&sigma.component_mul(&sigma)) * m.transpose())
}

/// Three positive numbers of a strip (`gnss_sigma`, `imu_sigma`), times
/// `unit`.
fn three_positive(e: &Entry<'_>, key: &str, v: Option<&[f64]>, unit: f64) -> Result<Option<Vector3>, FormatError> {
    let Some(v) = v else { return Ok(None) };
    if v.len() != 3 {
        return Err(e.invalid(key, format!("{v:?} must be three positive numbers")));
    }
    let mut out = Vector3::zeros();
    for k in 0..3 {
        out[k] = e.positive(key, v[k])? * unit;
    }
    Ok(Some(out))
}

fn line_scanner_error(at: Location, entry: &'static str, id: &str, source: LineScannerError) -> FormatError {
    FormatError::LineScanner {
        at,
        entry,
        id: id.to_string(),
        source,
    }
}

pub(crate) fn validate(
    parts: RawParts,
    settings: ProjectSettings,
    table_lines: &TableLines,
    path: &Path,
    dir: &Path,
) -> Result<LineScannerProject, FormatError> {
    let at = |line: Option<usize>| Location {
        path: path.to_path_buf(),
        line,
    };
    let project_entry = Entry {
        at: at(table_lines.project),
        entry: "project",
        id: "",
    };
    if settings.crs.is_some() {
        return Err(project_entry.invalid(
            "crs",
            "is not offered for line scanner projects yet: give the trajectories and points in a Cartesian frame",
        ));
    }
    if parts.header.residual_frame.is_some() {
        return Err(project_entry.invalid(
            "residual_frame",
            "is a frame camera's option (a line scanner's residuals are formed at the measurement)",
        ));
    }
    let camera = match parts.camera.len() {
        1 => parts
            .camera
            .into_iter()
            .next()
            .ok_or_else(|| project_entry.invalid("camera", "is missing"))?,
        n => {
            return Err(project_entry.invalid(
                "camera",
                format!("entries: {n} given; a line scanner project has one, of model = \"line_scanner\""),
            ))
        }
    };
    let camera_id = camera.id.clone().into_string();
    let e = Entry {
        at: at(table_lines.camera.first().copied()),
        entry: "camera",
        id: &camera_id,
    };
    if camera.model.as_deref() != Some("line_scanner") {
        return Err(e.invalid(
            "model",
            "must be \"line_scanner\" in a project with strips (frame cameras and strips do not mix)",
        ));
    }
    if let Some(f) = camera.frame_field() {
        return Err(e.invalid(f, "is not a line scanner camera's field (it has c and lines)"));
    }
    let c = e.positive("c", camera.c.ok_or_else(|| e.invalid("c", "is required"))?)?;
    let raw_lines = camera.lines.unwrap_or_default();
    let mut lines = Vec::with_capacity(raw_lines.len());
    for l in raw_lines {
        lines.push(
            CcdLine::new(&l.name, l.y, l.x, l.pixels)
                .map_err(|s| line_scanner_error(e.at.clone(), "camera", &camera_id, s))?,
        );
    }
    let camera =
        LineScannerCamera::new(c, lines).map_err(|s| line_scanner_error(e.at.clone(), "camera", &camera_id, s))?;

    let kind = settings.rotation;
    let unit = settings.angle_unit;
    let mut strips = Vec::with_capacity(parts.strip.len());
    let mut strip_index: HashMap<String, usize> = HashMap::new();
    // Per strip: line rate and the time of line 0, when given.
    let mut clocks: Vec<Option<(f64, f64)>> = Vec::new();
    let mut total_fixes = 0usize;
    for (i, raw) in parts.strip.into_iter().enumerate() {
        let id = raw.id.into_string();
        let e = Entry {
            at: at(table_lines.strip.get(i).copied()),
            entry: "strip",
            id: &id,
        };
        if strip_index.insert(id.clone(), i).is_some() {
            return Err(e.invalid("id", "is given to two strips"));
        }
        let cam = raw.camera.into_string();
        if cam != camera_id {
            return Err(e.invalid("camera", format!("{cam:?} is not the project's camera {camera_id:?}")));
        }
        let gnss_sigma = three_positive(&e, "gnss_sigma", raw.gnss_sigma.as_deref(), 1.0)?;
        if raw.imu_sigma.is_some() && !matches!(kind, RotationKind::Opk | RotationKind::Pok) {
            return Err(e.invalid(
                "imu_sigma",
                format!("is sigmas of angles: IMU priors need rotation = \"opk\" or \"pok\" (the project's is {kind})"),
            ));
        }
        let imu_sigma = three_positive(&e, "imu_sigma", raw.imu_sigma.as_deref(), unit.to_rad(1.0))?;
        clocks.push(match (raw.line_rate, raw.first_line_time) {
            (None, None) => None,
            (Some(r), Some(t0)) if t0.is_finite() => Some((e.positive("line_rate", r)?, t0)),
            _ => {
                return Err(e.invalid(
                    "line_rate",
                    "and first_line_time go together (finite; the time of line 0, seconds)",
                ))
            }
        });
        let file = dir.join(&raw.trajectory);
        let rows = read_trajectory_csv(&file, &settings)?;
        let records = Trajectory::new(
            rows.iter()
                .map(|r| {
                    Ok(OrientationFix {
                        time: r.time,
                        centre_in_object: r.centre_in_object,
                        object_from_sensor: RotationMatrix::new(r.object_from_sensor)?,
                    })
                })
                .collect::<Result<Vec<_>, colinear_geometry::GeometryError>>()
                .map_err(|g| {
                    line_scanner_error(
                        Location {
                            path: file.clone(),
                            line: None,
                        },
                        "strip",
                        &id,
                        g.into(),
                    )
                })?,
        )
        .map_err(|s| match s {
            // Records' times and centres are checked as they are read; a
            // turn too fast for the records is named at its record.
            LineScannerError::AttitudeStep { index, angle, max } => FormatError::InvalidValue {
                at: Location {
                    path: file.clone(),
                    line: rows.get(index + 1).map(|r| r.line),
                },
                entry: "trajectory record",
                id: id.clone(),
                field: "attitude".into(),
                problem: format!(
                    "turns by {angle:.3} rad from the previous record's (at most {max}: records closer in time are needed)"
                ),
            },
            s => line_scanner_error(
                Location {
                    path: file.clone(),
                    line: None,
                },
                "strip",
                &id,
                s,
            ),
        })?;
        let times = fix_times(&records, raw.fix_spacing, &e)?;
        total_fixes += times.len();
        if total_fixes > MAX_FIXES_PER_STRIP {
            return Err(e.invalid(
                "fix_spacing",
                format!("gives the strips more than {MAX_FIXES_PER_STRIP} orientation fixes in all"),
            ));
        }
        strips.push(strip_of(
            id.clone(),
            &records,
            &rows,
            &times,
            gnss_sigma,
            imu_sigma,
            kind,
            &file,
            &e,
        )?);
    }
    if strips.is_empty() {
        return Err(project_entry.invalid("strip", "entries are missing: a line scanner project has one or more"));
    }

    let mut points = Vec::with_capacity(parts.points.len());
    let mut point_ids: HashMap<String, ()> = HashMap::with_capacity(parts.points.len());
    for (p, at) in parts.points {
        if point_ids.insert(p.id.0.clone(), ()).is_some() {
            return Err(FormatError::InvalidValue {
                at,
                entry: "point",
                id: p.id.0.clone(),
                field: "id".into(),
                problem: "is given to two points".into(),
            });
        }
        points.push(p);
    }

    let Some(file) = &parts.header.observations else {
        return Err(project_entry.invalid(
            "observations",
            "is missing: a line scanner project names its line observation table (strip, line, point, time, x)",
        ));
    };
    let obs_path = dir.join(file);
    let text = read_input_text(&obs_path, InputKind::Table)?;
    let mut observations = Vec::new();
    for row in parse_line_observations_csv(&text, &obs_path)? {
        let id = format!("{}/{}/{}", row.strip, row.ccd_line, row.point);
        let e = Entry {
            at: Location {
                path: obs_path.clone(),
                line: Some(row.line),
            },
            entry: "observation",
            id: &id,
        };
        let &s = strip_index
            .get(&row.strip)
            .ok_or_else(|| e.invalid("strip", format!("{:?} is not a [[strip]]", row.strip)))?;
        let l = camera
            .lines
            .iter()
            .position(|l| l.name == row.ccd_line)
            .ok_or_else(|| {
                let names: Vec<&str> = camera.lines.iter().map(|l| l.name.as_str()).collect();
                e.invalid(
                    "line",
                    format!(
                        "{:?} is not one of the camera's lines ({})",
                        row.ccd_line,
                        names.join(", ")
                    ),
                )
            })?;
        if !point_ids.contains_key(&row.point) {
            return Err(e.invalid("point", format!("{:?} is not a point of the project", row.point)));
        }
        let (time, field) = match row.when {
            LineTime::Time(t) => (t, "time"),
            LineTime::LineNumber(n) => {
                let (rate, t0) = clocks[s]
                    .ok_or_else(|| e.invalid("line_number", "needs the strip's line_rate and first_line_time"))?;
                (t0 + n / rate, "line_number")
            }
        };
        let (first, last) = strips[s].trajectory.span();
        if !(time >= first && time <= last) {
            let span = format!("strip {}'s trajectory [{first:?}, {last:?}]", row.strip);
            return Err(e.invalid(
                field,
                if field == "time" {
                    format!("{time:?} s is outside {span}")
                } else {
                    format!("gives {time:?} s, outside {span}")
                },
            ));
        }
        let line = &camera.lines[l];
        let x = match row.along {
            LineX::X(x) => x,
            LineX::Pixel(p) => {
                if !(-0.5..=line.pixels as f64 - 0.5).contains(&p) {
                    return Err(e.invalid(
                        "pixel",
                        format!("{p} is outside line {}'s {} pixels", line.name, line.pixels),
                    ));
                }
                line.x(p)
            }
        };
        let sigma = row
            .sigma
            .or(settings.photo_sigma)
            .ok_or_else(|| e.invalid("sigma", "is missing: give a sigma column or [project] photo_sigma"))?;
        // Beyond the geometry's limits a cost overflows: refused by name.
        limits::within("x", x, limits::MAX_PHOTO_COORDINATE).map_err(|g| e.geometry(g))?;
        let sigma = limits::sigma("sigma", sigma).map_err(|g| e.geometry(g))?;
        observations.push(LineObservation {
            strip: s,
            line: l,
            point: PointId(row.point),
            time,
            x,
            sigma,
        });
    }
    Ok(LineScannerProject {
        path: path.to_path_buf(),
        settings,
        camera_id,
        block: LineScannerBlock {
            camera,
            strips,
            points,
            observations,
        },
    })
}

/// The index among `n` increasing times (`time_of(i)`) nearest to `t`.
fn nearest(n: usize, time_of: impl Fn(usize) -> f64, t: f64) -> usize {
    let mut lo = 0;
    let mut hi = n;
    // The first index whose time is not below t (a bounded bisection).
    while lo < hi {
        let mid = (lo + hi) / 2;
        if time_of(mid) < t {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    let k = lo.min(n - 1);
    if k > 0 && (time_of(k - 1) - t).abs() <= (time_of(k) - t).abs() {
        k - 1
    } else {
        k
    }
}

/// The fix times: n equal intervals of at most `spacing` over the span,
/// or the records' own times.
fn fix_times(records: &Trajectory, spacing: Option<f64>, e: &Entry<'_>) -> Result<Vec<f64>, FormatError> {
    let Some(spacing) = spacing else {
        return Ok(records.fixes().iter().map(|f| f.time).collect());
    };
    let spacing = e.positive("fix_spacing", spacing)?;
    let (t0, t1) = records.span();
    let intervals = ((t1 - t0) / spacing * (1.0 - 1e-12)).ceil().max(1.0);
    if intervals >= MAX_FIXES_PER_STRIP as f64 {
        return Err(e.invalid(
            "fix_spacing",
            format!(
                "{spacing} s over the trajectory's {} s gives more than {MAX_FIXES_PER_STRIP} fixes",
                t1 - t0
            ),
        ));
    }
    let n = intervals as usize;
    Ok((0..=n)
        .map(|k| {
            if k == n {
                t1
            } else {
                t0 + (t1 - t0) * k as f64 / n as f64
            }
        })
        .collect())
}

/// A strip's fixes at `times`, from its records, with their GNSS and IMU
/// observations where sigmas are given.
#[allow(clippy::too_many_arguments)]
fn strip_of(
    id: String,
    records: &Trajectory,
    rows: &[TrajectoryRow],
    times: &[f64],
    gnss_sigma: Option<Vector3>,
    imu_sigma: Option<Vector3>,
    kind: RotationKind,
    file: &Path,
    e: &Entry<'_>,
) -> Result<Strip, FormatError> {
    let geometry = |s: LineScannerError| line_scanner_error(e.at.clone(), "strip", e.id, s);
    // A fix is informed by the records nearest to it: each record informs
    // one fix, so that fixes denser than the records do not count a record
    // twice (their other fixes get no prior; the images hold them).
    let mut informed = vec![false; times.len()];
    for r in rows {
        informed[nearest(times.len(), |k| times[k], r.time)] = true;
    }
    let mut fixes = Vec::with_capacity(times.len());
    let mut gnss = Vec::with_capacity(times.len());
    let mut imu = Vec::with_capacity(times.len());
    for (k, &t) in times.iter().enumerate() {
        let pose = records.pose(t).map_err(geometry)?;
        let r = RotationMatrix::new(pose.object_from_sensor).map_err(|g| geometry(g.into()))?;
        // The record nearest in time gives the sigmas, and is named in errors.
        let near = &rows[nearest(rows.len(), |i| rows[i].time, t)];
        let record = Entry {
            at: Location {
                path: file.to_path_buf(),
                line: Some(near.line),
            },
            entry: "trajectory record",
            id: e.id,
        };
        let (centre_sigma, angle_sigma) = if informed[k] {
            (near.centre_sigma.or(gnss_sigma), near.angle_sigma.or(imu_sigma))
        } else {
            (None, None)
        };
        gnss.push(centre_sigma.map(|s| (pose.centre_in_object, Sigma3::axes(s))));
        let imu_prior = match angle_sigma {
            None => None,
            Some(s) => {
                let a = kind
                    .params_from_matrix(r.as_matrix(), AngleUnit::Rad)
                    .map_err(|g| record.geometry(g))?;
                // Of the record's own sigmas, or of the strip's imu_sigma.
                let named = if near.angle_sigma.is_some() { &record } else { e };
                let sigma = angle_sigmas_about_object_axes(kind, [a[0], a[1], a[2]], s).ok_or_else(|| {
                    named.invalid(
                        "imu sigmas",
                        format!("{s:?} (rad) give no positive-definite covariance at the fix of t = {t:?} s"),
                    )
                })?;
                Some((r, sigma))
            }
        };
        imu.push(imu_prior);
        fixes.push(OrientationFix {
            time: t,
            centre_in_object: pose.centre_in_object,
            object_from_sensor: r,
        });
    }
    Ok(Strip {
        id,
        trajectory: Trajectory::new(fixes).map_err(geometry)?,
        gnss,
        imu,
    })
}
