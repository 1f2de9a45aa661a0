//! The results of `colinear adjust` and the verdict of `colinear check`
//! in the typed model of colinear-results (`docs/results.md`, published as
//! `docs/results.schema.json`). Angles are written in the project's
//! angle unit, with standard deviations in the same units as the values.

use crate::Project;
use colinear_geometry::AngleUnit;
use colinear_geometry::CameraModelKind;
use colinear_lsq::{Termination, Verdict};
use colinear_photogrammetry::adjust::{AdjustedRotation, Adjustment, CheckReport, Severity};
use colinear_results::{self as model, Matrix, Real, Results, Xyz};
use indexmap::IndexMap;

/// Version of the results schema; bumped on any incompatible change.
pub const RESULTS_SCHEMA: &str = model::SCHEMA;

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
    // A ray in metres from a centre in degrees makes no outline.
    if project.frame.as_ref().is_some_and(|f| f.geographic) {
        return None;
    }
    let ph = project.block.photo(&p.id)?;
    // The adjusted camera, distortion included.
    let model = match a.cameras.iter().find(|c| c.id == ph.camera) {
        Some(c) => colinear_geometry::CameraModel::from_values(c.model, &c.values).ok()?,
        None => project.block.camera(&ph.camera)?.model,
    };
    let io = model.approximation_interior();
    let &([x0, x1, y0, y1], n) = extent?;
    let z = z?;
    if n < 2 {
        return None;
    }
    let r = a.rotation.matrix(&p.rotation).ok()?;
    [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        .iter()
        .map(|&(x, y)| {
            colinear_geometry::object_from_photo_at_z(
                &io,
                &r,
                &p.centre_in_object,
                &model
                    .ideal_photo_coordinates(&colinear_geometry::Vector2::new(x, y))
                    .ok()?,
                z,
            )
            .ok()
            .map(|g| [g.x, g.y])
        })
        .collect()
}

fn matrix(m: &nalgebra::DMatrix<f64>) -> Matrix {
    model::matrix(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

/// The verdict and findings in the results model (`colinear check --json`).
pub fn check_model(report: &CheckReport) -> model::Check {
    let verdict = match report.verdict {
        Verdict::NotSolvable => model::Verdict::NotSolvable,
        Verdict::SolvableNotControllable => model::Verdict::SolvableNotControllable,
        Verdict::Controllable => model::Verdict::Controllable,
    };
    model::Check {
        verdict,
        equations: report.equations,
        unknowns: report.unknowns,
        conditions: report.conditions,
        redundancy: report.redundancy,
        findings: report
            .findings
            .iter()
            .map(|f| model::Finding {
                severity: match f.severity() {
                    Severity::Error => model::Severity::Error,
                    Severity::Warning => model::Severity::Warning,
                },
                code: f.code().into(),
                message: f.to_string(),
            })
            .collect(),
    }
}

/// The termination in the results model.
pub fn termination(t: Termination) -> model::Termination {
    match t {
        Termination::ParameterTolerance => model::Termination::ParameterTolerance,
        Termination::FunctionTolerance => model::Termination::FunctionTolerance,
        Termination::GradientTolerance => model::Termination::GradientTolerance,
        Termination::NoUnknowns => model::Termination::NoUnknowns,
        Termination::MaxIterations => model::Termination::MaxIterations,
        Termination::NoDescent => model::Termination::NoDescent,
        Termination::TimeLimit => model::Termination::TimeLimit,
        Termination::Interrupted => model::Termination::Interrupted,
    }
}

pub(crate) fn angle_unit(u: AngleUnit) -> model::AngleUnit {
    match u {
        AngleUnit::Rad => model::AngleUnit::Rad,
        AngleUnit::Deg => model::AngleUnit::Deg,
        AngleUnit::Gon => model::AngleUnit::Gon,
    }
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

fn observation(o: &colinear_photogrammetry::adjust::ObservationResult) -> model::Observation {
    model::Observation {
        photo: o.photo.to_string(),
        line: None,
        time: None,
        point: o.point.to_string(),
        x: Real(o.xy_in_photo.x),
        y: Real(o.xy_in_photo.y),
        vx: Real(o.v.x),
        vy: Real(o.v.y),
        redundancy: model::Pair(o.redundancy.map(Real)),
        w: model::Pair(o.standardized.map(|w| w.map(Real))),
        flagged: o.flagged,
    }
}

pub(crate) fn xyz(v: colinear_geometry::Vector3) -> Xyz {
    Xyz {
        x: Real(v.x),
        y: Real(v.y),
        z: Real(v.z),
    }
}

fn point(p: &colinear_photogrammetry::adjust::PointResult) -> model::Point {
    point_model(p.role, p.point_in_object, &p.covariance, p.rays, p.check_difference)
}

/// A point in the results model (frames and line scanners).
pub(crate) fn point_model(
    role: colinear_photogrammetry::PointRole,
    x: colinear_geometry::Vector3,
    covariance: &nalgebra::DMatrix<f64>,
    rays: usize,
    check_difference: Option<colinear_geometry::Vector3>,
) -> model::Point {
    let std = |i: usize| Real(covariance[(i, i)].max(0.0).sqrt());
    model::Point {
        role: match role {
            colinear_photogrammetry::PointRole::Control => model::Role::Control,
            colinear_photogrammetry::PointRole::Check => model::Role::Check,
            colinear_photogrammetry::PointRole::Tie => model::Role::Tie,
        },
        x: Real(x.x),
        y: Real(x.y),
        z: Real(x.z),
        std: Xyz {
            x: std(0),
            y: std(1),
            z: std(2),
        },
        covariance: matrix(covariance),
        rays,
        check_difference: check_difference.map(xyz),
    }
}

/// The iterations in the results model.
pub(crate) fn history(iterations: &[colinear_lsq::Iteration]) -> Vec<model::Iteration> {
    iterations
        .iter()
        .map(|i| model::Iteration {
            iteration: i.iteration,
            vtpv: Real(i.vtpv),
            max_correction: Real(i.max_correction),
            lambda: Real(i.lambda),
            accepted: i.accepted,
        })
        .collect()
}

/// The χ² test in the results model.
pub(crate) fn chi2_model(t: &colinear_photogrammetry::adjust::Chi2Test) -> model::Chi2Test {
    model::Chi2Test {
        statistic: Real(t.statistic),
        dof: Real(t.dof),
        alpha: Real(t.alpha),
        lower: Real(t.lower),
        upper: Real(t.upper),
        passed: t.passed,
    }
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

/// What holds the block's datum.
fn datum_of(block: &colinear_photogrammetry::ImageBlock) -> model::Datum {
    use colinear_photogrammetry::{OrientationState, PointRole};
    let control: Vec<_> = block
        .points()
        .iter()
        .filter(|p| p.role == PointRole::Control && p.point_in_object.is_some())
        .collect();
    let mut d = model::Datum {
        control_points: control.len(),
        weighted_control_points: control.iter().filter(|p| p.sigma.is_some()).count(),
        photos_with_priors: block.photos().iter().filter(|p| p.prior.is_some()).count(),
        ..model::Datum::default()
    };
    for p in block.photos() {
        match &p.orientation {
            Some(OrientationState::Known(_)) => d.fixed_photos.push(p.id.0.clone()),
            _ if !p.fixed.is_empty() => {
                d.fixed_components.insert(p.id.0.clone(), p.fixed.clone());
            }
            _ => {}
        }
    }
    d
}

/// The names of a photo's (or fix's) parameters: the centre, then the
/// rotation's.
pub(crate) fn photo_parameter_names(rotation: &[&str]) -> Vec<String> {
    ["X0", "Y0", "Z0"]
        .iter()
        .chain(rotation)
        .map(|s| s.to_string())
        .collect()
}

/// The full results of an adjustment (`layout`: everything inline, or the
/// tables beside and a subset here).
pub fn results_model(project: &Project, a: &Adjustment, layout: Layout<'_>) -> Results {
    let unit = project.settings.angle_unit;
    let kind = a.rotation;
    let photo_parameters = photo_parameter_names(kind.param_names());
    let mut r = Results {
        schema: model::SCHEMA.into(),
        converged: a.converged(),
        termination: termination(a.summary.termination),
        iterations: a.summary.iterations.iter().filter(|i| i.accepted).count(),
        check: check_model(&a.check),
        sigma0: a.summary.sigma0.map(Real),
        vtpv: Real(a.summary.vtpv),
        covariance_scale: if a.summary.sigma0.is_some() {
            model::CovarianceScale::APosteriori
        } else {
            model::CovarianceScale::APriori
        },
        angle_unit: angle_unit(unit),
        rotation: match kind {
            AdjustedRotation::Opk => model::Rotation::Opk,
            AdjustedRotation::Pok => model::Rotation::Pok,
            AdjustedRotation::Quaternion => model::Rotation::Quaternion,
        },
        residual_frame: match project.settings.residual_frame {
            colinear_photogrammetry::adjust::ResidualFrame::Measured => model::ResidualFrame::Measured,
            colinear_photogrammetry::adjust::ResidualFrame::Corrected => model::ResidualFrame::Corrected,
        },
        photo_parameters,
        history: history(&a.summary.iterations),
        chi2_test: a.chi2.as_ref().map(chi2_model),
        snooping: model::Snooping {
            alpha: Real(a.snooping_alpha),
            critical_w: Real(a.snooping_critical),
            flagged: a.observations.iter().filter(|o| o.flagged).count(),
        },
        tables: None,
        subset: None,
        photo_centres: None,
        photos: IndexMap::new(),
        cameras: IndexMap::new(),
        strips: IndexMap::new(),
        points: IndexMap::new(),
        check_rmse: None,
        datum: datum_of(&project.block),
        frame: project.frame.as_ref().map(|f| model::Frame {
            crs: f.crs.clone(),
            name: f.name.clone(),
            origin: xyz(f.origin_in_crs),
            latitude: Real(f.geodetic[0]),
            longitude: Real(f.geodetic[1]),
            height: Real(f.geodetic[2]),
        }),
        observations: Vec::new(),
        covariance: None,
    };
    if !a.converged() {
        return r;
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
            r.tables = Some(model::Tables {
                format: model::TableFormat::Parquet,
                photos: name(&paths[0]),
                points: name(&paths[1]),
                observations: name(&paths[2]),
            });
            r.photo_centres = Some(
                a.photos
                    .iter()
                    .map(|p| model::Pair([Real(p.centre_in_object.x), Real(p.centre_in_object.y)]))
                    .collect(),
            );
            subset(a)
        }
    };
    if let Layout::Tables(_) = layout {
        let shown = |shown: usize, of: usize, chosen: &str| model::Shown {
            shown,
            of,
            chosen: chosen.into(),
        };
        r.subset = Some(model::Subset {
            photos: shown(photo_set.len(), a.photos.len(), "largest RMS of standardised residuals"),
            points: shown(
                point_set.len(),
                a.points.len(),
                "every control and check point, evenly spaced tie points",
            ),
            observations: shown(
                obs_set.len(),
                a.observations.len(),
                "those of the photos shown and the largest |w|",
            ),
        });
    }
    let shown_photos: std::collections::HashSet<&str> = photo_set.iter().map(|&i| a.photos[i].id.as_str()).collect();
    let is_angle = |i: usize| i >= 3 && kind != AdjustedRotation::Quaternion;
    let conv = |i: usize, v: f64| if is_angle(i) { unit.from_rad(v) } else { v };
    for p in photo_set.iter().map(|&i| &a.photos[i]) {
        let values: Vec<f64> = p
            .centre_in_object
            .iter()
            .copied()
            .chain(p.rotation.iter().copied())
            .collect();
        let std = p.std();
        let named = |v: &dyn Fn(usize) -> f64| -> IndexMap<String, Real> {
            r.photo_parameters
                .iter()
                .enumerate()
                .map(|(i, n)| (n.clone(), Real(conv(i, v(i)))))
                .collect()
        };
        let f: Vec<f64> = (0..r.photo_parameters.len())
            .map(|i| if is_angle(i) { unit.from_rad(1.0) } else { 1.0 })
            .collect();
        let photo = model::Photo {
            values: named(&|i| values[i]),
            std: named(&|i| std[i]),
            correlation: matrix(&p.correlation()),
            covariance: model::matrix(p.covariance.nrows(), p.covariance.ncols(), |i, j| {
                p.covariance[(i, j)] * f[i] * f[j]
            }),
            footprint: footprint(project, a, p, extents.get(p.id.as_str()), mean_z)
                .map(|fp| fp.into_iter().map(|c| model::Pair(c.map(Real))).collect()),
        };
        r.photos.insert(p.id.to_string(), photo);
    }

    for c in &a.cameras {
        let estimated = c.estimated.iter().any(|e| *e);
        let mut correlation_with_photos = None;
        if let (true, Some(ci)) = (estimated, project.block.camera_index(&c.id)) {
            let mut corr = IndexMap::new();
            for (pi, ph) in project.block.photos().iter().enumerate() {
                if ph.camera != c.id || !shown_photos.contains(ph.id.as_str()) {
                    continue;
                }
                if let Some(m) = a.camera_photo_correlation(ci, pi) {
                    let rows: Vec<usize> = (0..c.values.len()).filter(|&i| c.estimated[i]).collect();
                    corr.insert(
                        ph.id.to_string(),
                        model::matrix(rows.len(), m.ncols(), |i, j| m[(rows[i], j)]),
                    );
                }
            }
            correlation_with_photos = Some(corr);
        }
        let names = c.model.parameter_names();
        let camera = model::Camera {
            model: match c.model {
                CameraModelKind::Photogrammetric => model::CameraModel::Photogrammetric,
                CameraModelKind::OpenCv => model::CameraModel::Opencv,
            },
            parameters: names.iter().map(|n| n.to_string()).collect(),
            values: names
                .iter()
                .zip(&c.values)
                .map(|(n, v)| (n.to_string(), Real(*v)))
                .collect(),
            estimated: names
                .iter()
                .zip(&c.estimated)
                .filter(|(_, e)| **e)
                .map(|(n, _)| n.to_string())
                .collect(),
            std: names
                .iter()
                .enumerate()
                .map(|(i, n)| {
                    // A tied parameter (fy with fx) has the std its leader gives it.
                    let var = c.covariance[(i, i)];
                    let s = (c.estimated[i] || var > 0.0).then(|| Real(var.max(0.0).sqrt()));
                    (n.to_string(), s)
                })
                .collect(),
            correlation_with_photos,
        };
        r.cameras.insert(c.id.to_string(), camera);
    }
    for p in point_set.iter().map(|&i| &a.points[i]) {
        r.points.insert(p.id.to_string(), point(p));
    }
    r.check_rmse = a.check_rmse.map(xyz);
    r.observations = obs_set.iter().map(|&i| observation(&a.observations[i])).collect();
    if let Some((names, c)) = &a.full_covariance {
        r.covariance = Some(model::FullCovariance {
            parameters: names.clone(),
            unit: model::CovarianceUnit::Internal,
            matrix: matrix(c),
        });
    }
    r
}
