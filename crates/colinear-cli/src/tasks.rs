//! `colinear resect`, `colinear intersect`, `colinear monoplot`: the
//! chapter's tasks on CSV inputs, CSV or JSON out.

use crate::summary::decimals_for;
use crate::{Failure, OutputFormat};
use colinear_formats::esri_grid::read_esri_grid;
use colinear_formats::observations_csv::{read_observations_csv, ObservationRow};
use colinear_formats::orientations_csv::read_orientations_csv;
use colinear_formats::points_csv::read_points_csv;
use colinear_geometry::{AngleUnit, CameraModel, CameraModelKind, Opk, Rotation, RotationKind, Vector3};
use colinear_photogrammetry::tasks::{
    intersect, intersect_closed_form, monoplot, resect, IntersectionRay, MonoplotSurface, ResectionOptions,
};
use colinear_photogrammetry::ExteriorOrientation;
use serde_json::{json, Value};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// A camera for every photo, in one of three forms:
/// `c=152.9,x0=0,y0=0[,k1=…,…,aspect=…]` (the photogrammetric camera, photo
/// units), `model=opencv,fx=…,fy=…,cx=…,cy=…[,skew=…,k1=…,…,s4=…]` (OpenCV's,
/// pixels), or the path of an OpenCV calibration file (`cv2.FileStorage`
/// .yml/.yaml/.json), whose camera is OpenCV's.
pub fn parse_camera(s: &str) -> Result<CameraModel, String> {
    if !s.contains('=') {
        let path = Path::new(s.trim());
        return colinear_formats::camera_files::read_opencv_storage(path)
            .map(|r| r.camera.into())
            .map_err(|e| format!("--camera: {e}"));
    }
    let mut v: HashMap<&str, f64> = HashMap::new();
    let mut kind = CameraModelKind::Photogrammetric;
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (k, x) = part
            .split_once('=')
            .ok_or_else(|| format!("--camera: {part:?} is not name=value"))?;
        let (k, x) = (k.trim(), x.trim());
        if k == "model" {
            kind = match x {
                "photogrammetric" => CameraModelKind::Photogrammetric,
                "opencv" => CameraModelKind::OpenCv,
                other => return Err(format!("--camera: model = {other:?} is not photogrammetric or opencv")),
            };
            continue;
        }
        let x: f64 = x
            .parse()
            .map_err(|_| format!("--camera: {k} = {x:?} is not a number"))?;
        if v.insert(k, x).is_some() {
            return Err(format!("--camera: {k} is given twice"));
        }
    }
    let names = kind.parameter_names();
    if let Some(k) = v.keys().find(|k| !names.contains(k)) {
        return Err(format!(
            "--camera: unknown parameter {k:?} of the {} camera ({})",
            kind.name(),
            names.join(", ")
        ));
    }
    let required: &[&str] = match kind {
        CameraModelKind::Photogrammetric => &["c"],
        CameraModelKind::OpenCv => &["fx", "fy", "cx", "cy"],
    };
    if let Some(k) = required.iter().find(|k| !v.contains_key(**k)) {
        return Err(format!("--camera needs {k}=… (the {} camera)", kind.name()));
    }
    let values: Vec<f64> = names.iter().map(|n| v.get(n).copied().unwrap_or(0.0)).collect();
    CameraModel::from_values(kind, &values).map_err(|e| format!("--camera: {e}"))
}

/// The columns of the focal length(s) and principal point's standard
/// deviations, of either camera.
const STD_COLUMNS: [(&str, &str); 7] = [
    ("c", "sc"),
    ("x0", "sx0"),
    ("y0", "sy0"),
    ("fx", "sfx"),
    ("fy", "sfy"),
    ("cx", "scx"),
    ("cy", "scy"),
];

/// The column of a parameter's standard deviation.
fn std_column(name: &str) -> &'static str {
    STD_COLUMNS.iter().find(|(n, _)| *n == name).map_or("std", |(_, s)| s)
}

fn write(
    rows: Vec<BTreeMap<&'static str, Value>>,
    columns: &[&'static str],
    format: OutputFormat,
    output: Option<PathBuf>,
    force: bool,
) -> Result<(), Failure> {
    let text = match format {
        OutputFormat::Json => {
            let mut s = serde_json::to_string_pretty(&rows).unwrap_or_default();
            s.push('\n');
            s
        }
        OutputFormat::Csv => {
            let mut s = columns.join(",");
            s.push('\n');
            for r in &rows {
                let cells: Vec<String> = columns
                    .iter()
                    .map(|c| match r.get(c) {
                        Some(Value::String(t)) => csv_cell(t),
                        Some(Value::Null) | None => String::new(),
                        Some(v) => number_cell(r, c, v),
                    })
                    .collect();
                s.push_str(&cells.join(","));
                s.push('\n');
            }
            s
        }
    };
    // The run's inputs: every file the command read so far (`run`
    // records the whole command).
    let outputs = colinear_formats::Outputs::new(colinear_formats::recorded(), force);
    crate::emit_output(&outputs, output.as_deref(), &text, matches!(format, OutputFormat::Csv))
}

/// A number of a CSV row: a value with its standard deviation in column
/// `s<name>` (and that standard deviation itself, and sigma0) to the digits
/// it supports; counts and values without one as they are.
fn number_cell(row: &BTreeMap<&'static str, Value>, column: &str, v: &Value) -> String {
    let Some(x) = v.as_f64().filter(|_| !v.is_i64() && !v.is_u64()) else {
        return v.to_string();
    };
    let std = row.get(format!("s{column}").as_str()).and_then(Value::as_f64);
    let is_std = column.len() > 1 && column.starts_with('s') && row.contains_key(&column[1..]);
    let own = (is_std || column == "sigma0").then_some(x);
    match std.or(own).and_then(decimals_for) {
        Some(d) => format!("{x:.d$}"),
        None => v.to_string(),
    }
}

/// A text cell of a CSV row, quoted where it holds a comma, a quote or a
/// line break (RFC 4180), so that an error message keeps the columns.
fn csv_cell(t: &str) -> String {
    if t.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", t.replace('"', "\"\""))
    } else {
        t.to_string()
    }
}

fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

fn group_by_photo(rows: Vec<ObservationRow>) -> BTreeMap<String, Vec<ObservationRow>> {
    let mut m: BTreeMap<String, Vec<ObservationRow>> = BTreeMap::new();
    for r in rows {
        m.entry(r.photo.clone()).or_default().push(r);
    }
    m
}

/// Arguments shared by the tasks.
pub struct Common {
    /// The camera of photos not in `cameras`.
    pub camera: Option<CameraModel>,
    /// Per photo (`--cameras`).
    pub cameras: HashMap<String, CameraModel>,
    pub photo_points: PathBuf,
    pub angle_unit: AngleUnit,
    pub rotation: RotationKind,
    /// `--sigma`, in the camera's units; `None`: [`Common::sigma_of`]'s
    /// default.
    pub sigma: Option<f64>,
    pub format: OutputFormat,
    pub output: Option<PathBuf>,
    /// Replace an existing output colinear did not write.
    pub force: bool,
}

impl Common {
    /// The camera of `photo`: its row in `--cameras`, else `--camera`.
    /// The photo-coordinate sigma of `camera`'s rows that give none:
    /// `--sigma`, else 0.005 photo units (5 µm in mm) for the
    /// photogrammetric camera and 1 px for an OpenCV camera, whose
    /// coordinates are pixels (as `calibrate` and `import colmap`).
    pub fn sigma_of(&self, camera: &CameraModel) -> f64 {
        self.sigma.unwrap_or(match camera {
            CameraModel::Photogrammetric(_) => 0.005,
            CameraModel::OpenCv(_) => 1.0,
        })
    }

    fn camera_of(&self, photo: &str) -> Result<CameraModel, Failure> {
        self.cameras.get(photo).copied().or(self.camera).ok_or_else(|| {
            Failure::input(format!(
                "photo {photo} has no interior orientation: add it to --cameras, or give --camera for all photos"
            ))
        })
    }
}

fn opk_row(eo: &ExteriorOrientation, unit: AngleUnit) -> [f64; 6] {
    let o = Opk::try_from_matrix(eo.object_from_photo.as_matrix()).unwrap_or(Opk::new(f64::NAN, f64::NAN, f64::NAN));
    let c = eo.centre_in_object;
    [
        c.x,
        c.y,
        c.z,
        unit.from_rad(o.omega),
        unit.from_rad(o.phi),
        unit.from_rad(o.kappa),
    ]
}

pub fn run_resect(common: Common, control: &Path, estimate_io: bool, approx: Option<&Path>) -> Result<(), Failure> {
    let approximations = match approx {
        Some(p) => orientations(p, common.rotation, common.angle_unit)?,
        None => HashMap::new(),
    };
    let pts: HashMap<String, Vector3> = read_points_csv(control)
        .map_err(Failure::input)?
        .into_iter()
        .filter_map(|r| Some((r.id, r.point_in_object?)))
        .collect();
    let obs = read_observations_csv(&common.photo_points).map_err(Failure::input)?;
    let unit = common.angle_unit;
    let mut rows = Vec::new();
    let mut failed = 0;
    // The interior's columns: c, x0, y0 and/or fx, fy, cx, cy.
    let mut io_columns: Vec<&'static str> = Vec::new();
    for (photo, list) in group_by_photo(obs) {
        let used: Vec<&ObservationRow> = list.iter().filter(|o| pts.contains_key(&o.point)).collect();
        let missing: Vec<&str> = list
            .iter()
            .filter(|o| !pts.contains_key(&o.point))
            .map(|o| o.point.as_str())
            .collect();
        if !missing.is_empty() {
            let more = if missing.len() > 5 {
                format!(", and {} more", missing.len() - 5)
            } else {
                String::new()
            };
            errln!(
                "warning: photo {photo}: {} of its {} points are not in {} with coordinates ({}{more}); left out",
                missing.len(),
                list.len(),
                control.display(),
                missing[..missing.len().min(5)].join(", "),
            );
        }
        let x: Vec<Vector3> = used.iter().map(|o| pts[&o.point]).collect();
        let xy: Vec<_> = used.iter().map(|o| o.xy).collect();
        // Each row weighted by its own sigma (the first row's weighted
        // every point of the photo before).
        let camera = common.camera_of(&photo)?;
        let sigma = common.sigma_of(&camera);
        let point_sigmas: Vec<f64> = used.iter().map(|o| o.sigma.unwrap_or(sigma)).collect();
        let opts = ResectionOptions {
            estimate_io,
            sigma,
            point_sigmas: Some(point_sigmas),
            approx: approximations.get(&photo).copied(),
            photo: Some(photo.clone()),
            ..Default::default()
        };
        let mut row: BTreeMap<&'static str, Value> = BTreeMap::new();
        row.insert("photo", json!(photo));
        row.insert("points", json!(x.len()));
        match resect(&camera, &x, &xy, &opts) {
            Ok(r) => {
                let v = opk_row(&r.eo, unit);
                let std = r.adjustment.photos[0].std();
                for (k, name) in ["X0", "Y0", "Z0", "omega", "phi", "kappa"].iter().enumerate() {
                    row.insert(name, num(v[k]));
                }
                for (k, name) in ["sX0", "sY0", "sZ0", "somega", "sphi", "skappa"].iter().enumerate() {
                    row.insert(name, num(if k < 3 { std[k] } else { unit.from_rad(std[k]) }));
                }
                if estimate_io {
                    let cam = &r.adjustment.cameras[0];
                    let kind = r.camera.kind();
                    for k in kind.focal_and_principal_point() {
                        let n = kind.parameter_names()[k];
                        row.insert(n, num(cam.values[k]));
                        row.insert(std_column(n), num(cam.covariance[(k, k)].sqrt()));
                        if !io_columns.contains(&n) {
                            io_columns.push(n);
                        }
                    }
                }
                row.insert("sigma0", r.adjustment.summary.sigma0.map(num).unwrap_or(Value::Null));
                row.insert("redundancy", json!(r.adjustment.summary.redundancy));
                row.insert("verdict", json!(r.adjustment.check.verdict.name()));
                let mut method = format!("{:?}", r.method).to_lowercase();
                if r.given_replaced {
                    errln!(
                        "warning: photo {photo}: the approximation given in --approx led to no solution or a poor \
                         one; replaced by colinear's own ({method})"
                    );
                    method = format!("{method}, replacing the given one");
                }
                if r.alternatives.is_empty() {
                    row.insert("approximation", json!(method));
                } else {
                    let n = r.alternatives.len() + 1;
                    errln!(
                        "warning: photo {photo}: 3 control points admit {n} exact solutions; the one nearest a \
                         vertical photo is given (give a fourth point to choose)"
                    );
                    row.insert(
                        "approximation",
                        json!(format!("{method}, ambiguous: 1 of {n} exact solutions")),
                    );
                }
            }
            Err(e) => {
                failed += 1;
                errln!("photo {photo}: {e}");
                row.insert("verdict", json!("not_solvable"));
                row.insert("error", json!(e.to_string()));
            }
        }
        rows.push(row);
    }
    let total = rows.len();
    let mut cols = vec![
        "photo", "points", "X0", "Y0", "Z0", "omega", "phi", "kappa", "sX0", "sY0", "sZ0", "somega", "sphi", "skappa",
    ];
    for n in io_columns {
        cols.extend([n, std_column(n)]);
    }
    cols.extend(["sigma0", "redundancy", "verdict", "approximation", "error"]);
    write(rows, &cols, common.format, common.output, common.force)?;
    // The photos that could be resected are written; the status says that
    // some could not (README: 3, not solvable).
    if failed > 0 {
        return Err(Failure {
            status: crate::exit::NOT_SOLVABLE,
            message: format!(
                "{failed} of {total} photo(s) not resected (the reasons are above and in the error column)"
            ),
        });
    }
    Ok(())
}

fn orientations(
    path: &Path,
    kind: RotationKind,
    unit: AngleUnit,
) -> Result<HashMap<String, ExteriorOrientation>, Failure> {
    Ok(read_orientations_csv(path, kind, unit)
        .map_err(Failure::input)?
        .into_iter()
        .map(|(_, id, eo)| (id, eo))
        .collect())
}

pub fn run_intersect(common: Common, orient: &Path, closed_form: bool) -> Result<(), Failure> {
    let eos = orientations(orient, common.rotation, common.angle_unit)?;
    let obs = read_observations_csv(&common.photo_points).map_err(Failure::input)?;
    let mut by_point: BTreeMap<String, Vec<ObservationRow>> = BTreeMap::new();
    for o in obs {
        if !eos.contains_key(&o.photo) {
            return Err(Failure::input(format!(
                "{}:{}: photo {} has no orientation in {}",
                common.photo_points.display(),
                o.line,
                o.photo,
                orient.display()
            )));
        }
        by_point.entry(o.point.clone()).or_default().push(o);
    }
    let mut rows = Vec::new();
    let mut failed = 0;
    for (point, list) in by_point {
        let rays: Vec<IntersectionRay> = list
            .iter()
            .map(|o| {
                let camera = common.camera_of(&o.photo)?;
                Ok(IntersectionRay {
                    camera,
                    eo: eos[&o.photo],
                    xy: o.xy,
                    sigma: o.sigma.unwrap_or(common.sigma_of(&camera)),
                })
            })
            .collect::<Result<_, Failure>>()?;
        let mut row: BTreeMap<&'static str, Value> = BTreeMap::new();
        row.insert("point", json!(point));
        row.insert("rays", json!(rays.len()));
        if closed_form {
            match intersect_closed_form(&rays) {
                Ok(x) => {
                    for (k, n) in ["X", "Y", "Z"].iter().enumerate() {
                        row.insert(n, num(x[k]));
                    }
                }
                Err(e) => {
                    let e = ray_error(&e, &list);
                    errln!("point {point}: {e}");
                    failed += 1;
                    row.insert("error", json!(e));
                }
            }
            rows.push(row);
            continue;
        }
        match intersect(&rays) {
            Ok(i) => {
                let x = i.point_in_object;
                for (k, n) in ["X", "Y", "Z"].iter().enumerate() {
                    row.insert(n, num(x[k]));
                }
                for (k, n) in ["sX", "sY", "sZ"].iter().enumerate() {
                    row.insert(n, num(i.covariance[(k, k)].sqrt()));
                }
                row.insert("sigma0", i.sigma0.map(num).unwrap_or(Value::Null));
                row.insert("redundancy", json!(i.redundancy));
                row.insert("angle", num(common.angle_unit.from_rad(i.angle)));
                row.insert("glancing", json!(i.glancing));
            }
            Err(e) => {
                let e = ray_error(&e, &list);
                errln!("point {point}: {e}");
                failed += 1;
                row.insert("error", json!(e));
            }
        }
        rows.push(row);
    }
    let total = rows.len();
    let cols = [
        "point",
        "rays",
        "X",
        "Y",
        "Z",
        "sX",
        "sY",
        "sZ",
        "sigma0",
        "redundancy",
        "angle",
        "glancing",
        "error",
    ];
    write(rows, &cols, common.format, common.output, common.force)?;
    some_failed(failed, total, "point(s) not intersected")
}

/// The rows written, the status says whether some failed (README: 3, not
/// solvable), as `resect`'s does.
fn some_failed(failed: usize, total: usize, what: &str) -> Result<(), Failure> {
    if failed == 0 {
        return Ok(());
    }
    Err(Failure {
        status: crate::exit::NOT_SOLVABLE,
        message: format!("{failed} of {total} {what} (the reasons are above and in the error column)"),
    })
}

/// A failed intersection in the user's words: the photos of its rays by
/// id, not by their index in the task.
fn ray_error(e: &colinear_photogrammetry::tasks::TaskError, rays: &[ObservationRow]) -> String {
    use colinear_geometry::estimate::EstimateError;
    use colinear_photogrammetry::tasks::TaskError;
    let photo = |i: usize| rays.get(i).map_or_else(|| format!("#{i}"), |o| o.photo.clone());
    match e {
        TaskError::Behind { index, .. } => format!("it lies behind photo {}", photo(*index)),
        TaskError::BadValue { index, source, .. } => format!("photo {}: {source}", photo(*index)),
        TaskError::Intersection(EstimateError::BehindPhoto { index }) => {
            format!(
                "the rays meet behind photo {} (are the orientations' angles in --angle-unit?)",
                photo(*index)
            )
        }
        e => e.to_string(),
    }
}

pub fn run_monoplot(
    common: Common,
    orient: &Path,
    z: Option<f64>,
    dtm: Option<PathBuf>,
    dtm_sigma: f64,
) -> Result<(), Failure> {
    if let Some(h) = z.filter(|h| !h.is_finite()) {
        return Err(Failure::input(format!("--z {h} must be a finite height")));
    }
    if !(dtm_sigma.is_finite() && dtm_sigma >= 0.0) {
        return Err(Failure::input(format!(
            "--dtm-sigma {dtm_sigma} must be finite and >= 0 (object units)"
        )));
    }
    let eos = orientations(orient, common.rotation, common.angle_unit)?;
    let obs = read_observations_csv(&common.photo_points).map_err(Failure::input)?;
    let grid = match (&dtm, z) {
        (Some(p), None) => Some(read_esri_grid(p).map_err(Failure::input)?),
        (None, Some(_)) => None,
        _ => return Err(Failure::input("monoplot needs exactly one of --z and --dtm")),
    };
    let mut rows = Vec::new();
    let mut failed = 0;
    for o in obs {
        let eo = eos.get(&o.photo).ok_or_else(|| {
            Failure::input(format!(
                "{}:{}: photo {} has no orientation in {}",
                common.photo_points.display(),
                o.line,
                o.photo,
                orient.display()
            ))
        })?;
        let surface = match (&grid, z) {
            (Some(g), _) => MonoplotSurface::Terrain(g, dtm_sigma),
            (None, Some(h)) => MonoplotSurface::Height(h),
            _ => return Err(Failure::input("monoplot needs --z or --dtm")),
        };
        let mut row: BTreeMap<&'static str, Value> = BTreeMap::new();
        row.insert("photo", json!(o.photo));
        row.insert("point", json!(o.point));
        let camera = common.camera_of(&o.photo)?;
        match monoplot(
            &camera,
            eo,
            &o.xy,
            &surface,
            o.sigma.unwrap_or(common.sigma_of(&camera)),
            None,
        ) {
            Ok(m) => {
                let x = m.point_in_object;
                for (k, n) in ["X", "Y", "Z"].iter().enumerate() {
                    row.insert(n, num(x[k]));
                }
                for (k, n) in ["sX", "sY", "sZ"].iter().enumerate() {
                    row.insert(n, num(m.covariance[(k, k)].sqrt()));
                }
                row.insert("iterations", json!(m.iterations));
            }
            Err(e) => {
                errln!("photo {} point {}: {e}", o.photo, o.point);
                failed += 1;
                row.insert("error", json!(e.to_string()));
            }
        }
        rows.push(row);
    }
    let total = rows.len();
    let cols = ["photo", "point", "X", "Y", "Z", "sX", "sY", "sZ", "iterations", "error"];
    write(rows, &cols, common.format, common.output, common.force)?;
    some_failed(failed, total, "photo point(s) not monoplotted")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_numbers_carry_the_digits_their_standard_deviation_supports() {
        let mut row: BTreeMap<&'static str, Value> = BTreeMap::new();
        row.insert("X0", json!(1009.912345678901));
        row.insert("sX0", json!(0.012345678));
        row.insert("omega", json!(0.001234567890123));
        row.insert("somega", json!(2.5e-6));
        row.insert("sigma0", json!(1.0271661234));
        row.insert("redundancy", json!(7));
        row.insert("kappa", json!(1.5));
        let cell = |c: &'static str| number_cell(&row, c, &row[c]);
        assert_eq!(cell("X0"), "1009.9123");
        assert_eq!(cell("sX0"), "0.0123");
        assert_eq!(cell("omega"), "0.00123457");
        assert_eq!(cell("somega"), "0.00000250");
        assert_eq!(cell("sigma0"), "1.03");
        assert_eq!(cell("redundancy"), "7");
        // No standard deviation: the value as it is.
        assert_eq!(cell("kappa"), "1.5");
        assert_eq!(decimals_for(0.0), None);
        assert_eq!(decimals_for(f64::NAN), None);
        assert_eq!(decimals_for(250.0), Some(0));
    }
}
