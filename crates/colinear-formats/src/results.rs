//! The results JSON of `colinear adjust` and the JSON of `colinear check`
//! (schema in `docs/results.md`). Angles are written in the project's
//! angle unit, with standard deviations in the same units as the values.

use crate::Project;
use colinear_geometry::RotationKind;
use colinear_photogrammetry::adjust::{Adjustment, CheckReport, Severity};
use colinear_photogrammetry::CAMERA_PARAMETERS;
use serde_json::{json, Map, Value};

/// Version of the results schema; bumped on any incompatible change.
pub const RESULTS_SCHEMA: &str = "colinear.results/1";

/// Numbers that are not finite are written as null (JSON has no NaN).
fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// Per photo id: the rectangle its measurements span (x0, x1, y0, y1) and
/// their count, from one pass over the observations.
fn measured_extents(a: &Adjustment) -> std::collections::HashMap<&str, ([f64; 4], usize)> {
    let mut m: std::collections::HashMap<&str, ([f64; 4], usize)> = std::collections::HashMap::new();
    for o in &a.observations {
        let e = m
            .entry(o.photo.as_str())
            .or_insert(([f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY], 0));
        let q = o.xy_in_photo;
        e.0 = [e.0[0].min(q.x), e.0[1].max(q.x), e.0[2].min(q.y), e.0[3].max(q.y)];
        e.1 += 1;
    }
    m
}

/// The ground outline (X, Y corners) of the rectangle the photo's
/// measurements span (`extent`), cut at the mean height `z` of the points:
/// the measured part of its footprint.
fn footprint(
    project: &Project,
    a: &Adjustment,
    p: &colinear_photogrammetry::adjust::PhotoResult,
    extent: Option<&([f64; 4], usize)>,
    z: Option<f64>,
) -> Option<Vec<[f64; 2]>> {
    let ph = project.block.photo(&p.id)?;
    let io = project.block.camera(&ph.camera)?.io;
    let cam = a.cameras.iter().find(|c| c.id == ph.camera).map(|c| c.values);
    let io = match cam {
        Some(v) => colinear_geometry::InteriorOrientation {
            c: v[0],
            x0: v[1],
            y0: v[2],
            ..io
        },
        None => io,
    };
    let &([x0, x1, y0, y1], n) = extent?;
    let z = z?;
    if n < 2 {
        return None;
    }
    let r = colinear_photogrammetry::adjust::rotation_matrix(a.rotation, &p.rotation);
    [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        .iter()
        .map(|&(x, y)| {
            colinear_geometry::object_from_photo_at_z(
                &io,
                &r,
                &p.centre_in_object,
                &colinear_geometry::Vector2::new(x, y),
                z,
            )
            .ok()
            .map(|g| [g.x, g.y])
        })
        .collect()
}

fn matrix(m: &nalgebra::DMatrix<f64>) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|i| Value::Array((0..m.ncols()).map(|j| num(m[(i, j)])).collect()))
            .collect(),
    )
}

/// The verdict and findings as JSON.
pub fn check_json(report: &CheckReport) -> Value {
    let findings: Vec<Value> = report
        .findings
        .iter()
        .map(|f| {
            json!({
                "severity": match f.severity() { Severity::Error => "error", Severity::Warning => "warning" },
                "code": f.code(),
                "message": f.to_string(),
            })
        })
        .collect();
    json!({
        "verdict": report.verdict.name(),
        "equations": report.equations,
        "unknowns": report.unknowns,
        "conditions": report.conditions,
        "redundancy": report.redundancy,
        "findings": findings,
    })
}

/// Where the per-photo, per-point and per-observation results go.
#[derive(Debug, Clone, Copy)]
pub enum Layout<'a> {
    /// Everything in the one JSON (small blocks).
    Inline,
    /// Full tables in these Parquet files (photos, points, observations;
    /// `results_tables.rs`); the JSON keeps a representative subset that
    /// the report draws, and says so under `subset`.
    Tables(&'a [std::path::PathBuf; 3]),
}

/// Photos shown in the tables layout: those with the largest RMS of
/// standardised residuals.
pub const SUBSET_PHOTOS: usize = 12;
/// Tie points drawn in the tables layout (control and check: all).
pub const SUBSET_TIE_POINTS: usize = 2000;
/// The worst observations kept in the tables layout (largest |w|).
pub const SUBSET_WORST_OBSERVATIONS: usize = 50;

fn observation_json(o: &colinear_photogrammetry::adjust::ObservationResult) -> Value {
    json!({
        "photo": o.photo.as_str(),
        "point": o.point.as_str(),
        "x": num(o.xy_in_photo.x),
        "y": num(o.xy_in_photo.y),
        "vx": num(o.v.x),
        "vy": num(o.v.y),
        "redundancy": [num(o.redundancy[0]), num(o.redundancy[1])],
        "w": [o.standardized[0].map(num).unwrap_or(Value::Null), o.standardized[1].map(num).unwrap_or(Value::Null)],
        "flagged": o.flagged,
    })
}

fn point_json(p: &colinear_photogrammetry::adjust::PointResult) -> Value {
    let x = p.point_in_object;
    let std: Vec<Value> = (0..3).map(|i| num(p.covariance[(i, i)].max(0.0).sqrt())).collect();
    let mut m = json!({"role": p.role.name(), "X": num(x.x), "Y": num(x.y), "Z": num(x.z), "std": std, "rays": p.rays});
    if let Some(d) = p.check_difference {
        m["check_difference"] = json!({"dX": num(d.x), "dY": num(d.y), "dZ": num(d.z)});
    }
    m["covariance"] = matrix(&p.covariance);
    m
}

/// max |w| of an observation (0 when uncontrolled).
fn worst_w(o: &colinear_photogrammetry::adjust::ObservationResult) -> f64 {
    o.standardized.iter().flatten().fold(0.0f64, |a, w| a.max(w.abs()))
}

/// The indices shown in the tables layout: photos (largest RMS of w),
/// points (control and check, and every k-th tie point), observations
/// (those of the photos shown and the worst).
fn subset(a: &Adjustment) -> (Vec<usize>, Vec<usize>, Vec<usize>) {
    let index: std::collections::HashMap<&str, usize> =
        a.photos.iter().enumerate().map(|(i, p)| (p.id.as_str(), i)).collect();
    let mut score = vec![(0.0f64, 0usize); a.photos.len()];
    for o in &a.observations {
        if let Some(&i) = index.get(o.photo.as_str()) {
            for w in o.standardized.iter().flatten() {
                score[i].0 += w * w;
                score[i].1 += 1;
            }
        }
    }
    let mut photos: Vec<usize> = (0..a.photos.len()).collect();
    let rms = |i: usize| (score[i].0 / score[i].1.max(1) as f64).sqrt();
    photos.sort_by(|&x, &y| rms(y).total_cmp(&rms(x)).then(x.cmp(&y)));
    photos.truncate(SUBSET_PHOTOS);
    photos.sort_unstable();
    // Tie points drawn: a scattered, reproducible choice (a hash of the
    // index), not every k-th, which would draw the input order's stripes.
    let ties = a
        .points
        .iter()
        .filter(|p| p.role == colinear_photogrammetry::PointRole::Tie)
        .count();
    let step = ties.div_ceil(SUBSET_TIE_POINTS).max(1) as u64;
    let scatter = |i: usize| {
        (i as u64)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .rotate_right(29)
            .is_multiple_of(step)
    };
    let points: Vec<usize> = (0..a.points.len())
        .filter(|&i| a.points[i].role != colinear_photogrammetry::PointRole::Tie || scatter(i))
        .collect();
    let shown: std::collections::HashSet<&str> = photos.iter().map(|&i| a.photos[i].id.as_str()).collect();
    // The worst by selection, then sorted: a full sort of every observation
    // cost a tenth of a second at 1000 photos.
    let keys: Vec<f64> = a.observations.iter().map(worst_w).collect();
    let by_w = |&x: &usize, &y: &usize| keys[y].total_cmp(&keys[x]).then(x.cmp(&y));
    let mut worst: Vec<usize> = (0..a.observations.len()).collect();
    if worst.len() > SUBSET_WORST_OBSERVATIONS {
        worst.select_nth_unstable_by(SUBSET_WORST_OBSERVATIONS, by_w);
        worst.truncate(SUBSET_WORST_OBSERVATIONS);
    }
    worst.sort_by(by_w);
    let mut observations: Vec<usize> = (0..a.observations.len())
        .filter(|&i| shown.contains(a.observations[i].photo.as_str()))
        .chain(worst)
        .collect();
    observations.sort_unstable();
    observations.dedup();
    (photos, points, observations)
}

/// The full results of an adjustment as JSON (`layout`: everything inline,
/// or the tables beside and a subset here).
pub fn results_json(project: &Project, a: &Adjustment, layout: Layout<'_>) -> Value {
    let unit = project.settings.angle_unit;
    let kind = a.rotation;
    let mut out = Map::new();
    out.insert("schema".into(), json!(RESULTS_SCHEMA));
    out.insert("converged".into(), json!(a.converged()));
    out.insert("termination".into(), json!(format!("{:?}", a.summary.termination)));
    out.insert(
        "iterations".into(),
        json!(a.summary.iterations.iter().filter(|i| i.accepted).count()),
    );
    let check = check_json(&a.check);
    for k in [
        "verdict",
        "equations",
        "unknowns",
        "conditions",
        "redundancy",
        "findings",
    ] {
        out.insert(k.into(), check[k].clone());
    }
    out.insert("sigma0".into(), a.summary.sigma0.map(num).unwrap_or(Value::Null));
    out.insert("vtpv".into(), num(a.summary.vtpv));
    out.insert(
        "covariance_scale".into(),
        json!(if a.summary.sigma0.is_some() {
            "a_posteriori"
        } else {
            "a_priori"
        }),
    );
    out.insert("angle_unit".into(), json!(unit.name()));
    out.insert("rotation".into(), json!(kind.name()));
    out.insert(
        "history".into(),
        Value::Array(
            a.summary
                .iterations
                .iter()
                .map(|i| json!({"iteration": i.iteration, "vtpv": num(i.vtpv), "max_correction": num(i.max_correction), "lambda": i.lambda, "accepted": i.accepted}))
                .collect(),
        ),
    );
    out.insert(
        "chi2_test".into(),
        a.chi2
            .map(|t| json!({"statistic": num(t.statistic), "dof": t.dof, "alpha": t.alpha, "lower": num(t.lower), "upper": num(t.upper), "passed": t.passed}))
            .unwrap_or(Value::Null),
    );
    out.insert(
        "snooping".into(),
        json!({
            "alpha": a.snooping_alpha,
            "critical_w": num(a.snooping_critical),
            "flagged": a.observations.iter().filter(|o| o.flagged).count(),
        }),
    );
    if !a.converged() {
        return Value::Object(out);
    }

    let extents = measured_extents(a);
    let mean_z = (!a.points.is_empty())
        .then(|| a.points.iter().map(|q| q.point_in_object.z).sum::<f64>() / a.points.len() as f64);
    let (photo_set, point_set, obs_set) = match layout {
        Layout::Inline => (
            (0..a.photos.len()).collect(),
            (0..a.points.len()).collect(),
            (0..a.observations.len()).collect(),
        ),
        Layout::Tables(paths) => {
            let name = |p: &std::path::PathBuf| {
                p.file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default()
            };
            out.insert(
                "tables".into(),
                json!({"format": "parquet", "photos": name(&paths[0]), "points": name(&paths[1]), "observations": name(&paths[2])}),
            );
            out.insert(
                "photo_centres".into(),
                Value::Array(
                    a.photos
                        .iter()
                        .map(|p| json!([num(p.centre_in_object.x), num(p.centre_in_object.y)]))
                        .collect(),
                ),
            );
            subset(a)
        }
    };
    if let Layout::Tables(_) = layout {
        out.insert(
            "subset".into(),
            json!({
                "photos": {"shown": photo_set.len(), "of": a.photos.len(), "chosen": "largest RMS of standardised residuals"},
                "points": {"shown": point_set.len(), "of": a.points.len(), "chosen": "every control and check point, evenly spaced tie points"},
                "observations": {"shown": obs_set.len(), "of": a.observations.len(), "chosen": "those of the photos shown and the largest |w|"},
            }),
        );
    }
    let shown_photos: std::collections::HashSet<&str> = photo_set.iter().map(|&i| a.photos[i].id.as_str()).collect();
    let mut photos = Map::new();
    for p in photo_set.iter().map(|&i| &a.photos[i]) {
        let names: Vec<&str> = ["X0", "Y0", "Z0"]
            .into_iter()
            .chain(kind.param_names().iter().copied())
            .collect();
        let is_angle = |i: usize| i >= 3 && kind != RotationKind::Quaternion;
        let conv = |i: usize, v: f64| if is_angle(i) { unit.from_rad(v) } else { v };
        let values: Vec<f64> = p
            .centre_in_object
            .iter()
            .copied()
            .chain(p.rotation.iter().copied())
            .collect();
        let std = p.std();
        let mut m = Map::new();
        let mut s = Map::new();
        for (i, n) in names.iter().enumerate() {
            m.insert((*n).into(), num(conv(i, values[i])));
            s.insert((*n).into(), num(conv(i, std[i])));
        }
        m.insert("std".into(), Value::Object(s));
        m.insert("correlation".into(), matrix(&p.correlation()));
        let f: Vec<f64> = (0..names.len())
            .map(|i| if is_angle(i) { unit.from_rad(1.0) } else { 1.0 })
            .collect();
        let cov = nalgebra::DMatrix::from_fn(p.covariance.nrows(), p.covariance.ncols(), |i, j| {
            p.covariance[(i, j)] * f[i] * f[j]
        });
        m.insert("covariance".into(), matrix(&cov));
        if let Some(fp) = footprint(project, a, p, extents.get(p.id.as_str()), mean_z) {
            m.insert("footprint".into(), json!(fp));
        }
        photos.insert(p.id.to_string(), Value::Object(m));
    }
    out.insert("photos".into(), Value::Object(photos));

    let mut cameras = Map::new();
    for c in &a.cameras {
        let mut m = Map::new();
        let mut s = Map::new();
        for (i, n) in CAMERA_PARAMETERS.iter().enumerate() {
            m.insert((*n).into(), num(c.values[i]));
            s.insert(
                (*n).into(),
                if c.estimated[i] {
                    num(c.covariance[(i, i)].max(0.0).sqrt())
                } else {
                    Value::Null
                },
            );
        }
        m.insert(
            "estimated".into(),
            json!(CAMERA_PARAMETERS
                .iter()
                .zip(c.estimated)
                .filter(|(_, e)| *e)
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()),
        );
        m.insert("std".into(), Value::Object(s));
        if c.estimated.iter().any(|e| *e) {
            let ci = project.block.camera_index(&c.id).unwrap_or(0);
            let mut corr = Map::new();
            for (pi, ph) in project.block.photos().iter().enumerate() {
                if ph.camera != c.id || !shown_photos.contains(ph.id.as_str()) {
                    continue;
                }
                if let Some(r) = a.camera_photo_correlation(ci, pi) {
                    let rows: Vec<usize> = (0..8).filter(|&i| c.estimated[i]).collect();
                    let m2 = nalgebra::DMatrix::from_fn(rows.len(), r.ncols(), |i, j| r[(rows[i], j)]);
                    corr.insert(ph.id.to_string(), matrix(&m2));
                }
            }
            m.insert("correlation_with_photos".into(), Value::Object(corr));
        }
        cameras.insert(c.id.to_string(), Value::Object(m));
    }
    out.insert("cameras".into(), Value::Object(cameras));

    let mut points = Map::new();
    for p in point_set.iter().map(|&i| &a.points[i]) {
        points.insert(p.id.to_string(), point_json(p));
    }
    out.insert("points".into(), Value::Object(points));
    out.insert(
        "check_rmse".into(),
        a.check_rmse
            .map(|r| json!({"X": num(r.x), "Y": num(r.y), "Z": num(r.z)}))
            .unwrap_or(Value::Null),
    );
    let obs: Vec<Value> = obs_set.iter().map(|&i| observation_json(&a.observations[i])).collect();
    out.insert("observations".into(), Value::Array(obs));
    if let Some((names, c)) = &a.full_covariance {
        out.insert(
            "covariance".into(),
            json!({"parameters": names, "unit": "internal", "matrix": matrix(c)}),
        );
    }
    Value::Object(out)
}
