//! A line scanner adjustment in the results model (docs/results.md): the
//! strips' fixes under `strips`, points and observations as for frames
//! (an observation's `photo` is its strip, with its `line` and `time`).

use crate::line_scanner_project::LineScannerProject;
use crate::results::{
    angle_unit, check_model, chi2_model, history, photo_parameter_names, point_model, termination, xyz,
};
use colinear_geometry::line_scanner::LineScannerCamera;
use colinear_geometry::RotationKind;
use colinear_photogrammetry::line_scanner::LineScannerAdjustment;
use colinear_results::{self as model, Real, Results};
use indexmap::IndexMap;
use std::collections::HashMap;

/// The names of a fix's correction and standard deviations.
pub const FIX_CORRECTION_NAMES: [&str; 6] = ["X0", "Y0", "Z0", "about_X", "about_Y", "about_Z"];

fn rotation(kind: RotationKind) -> model::Rotation {
    match kind {
        RotationKind::Pok => model::Rotation::Pok,
        RotationKind::Quaternion => model::Rotation::Quaternion,
        _ => model::Rotation::Opk,
    }
}

/// The results of a line scanner adjustment, every entity inline.
pub fn line_scanner_results_model(project: &LineScannerProject, a: &LineScannerAdjustment) -> Results {
    let unit = project.settings.angle_unit;
    // Trajectory files are opk, pok or quaternion (angle_axis is refused
    // when they are read).
    let kind = project.settings.rotation;
    let photo_parameters = photo_parameter_names(kind.param_names());
    let (alpha, critical) = a.snooping;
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
        rotation: rotation(kind),
        residual_frame: model::ResidualFrame::Measured,
        photo_parameters: photo_parameters.clone(),
        history: history(&a.summary.iterations),
        chi2_test: a.chi2.as_ref().map(chi2_model),
        snooping: model::Snooping {
            alpha: Real(alpha),
            critical_w: Real(critical),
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
        datum: datum(project),
        frame: None,
        observations: Vec::new(),
        covariance: None,
    };
    if !a.converged() {
        return r;
    }
    let block = &project.block;
    for (s, fixes) in block.strips.iter().zip(&a.fixes) {
        let mut out = Vec::with_capacity(fixes.len());
        for f in fixes {
            let c = f.centre_in_object;
            let mut values: IndexMap<String, Real> = IndexMap::new();
            for (k, name) in photo_parameters[..3].iter().enumerate() {
                values.insert(name.clone(), Real(c[k]));
            }
            // A rotation the adjustment produced converts (it is proper);
            // should one not, its values stay out rather than be invented.
            if let Ok(p) = kind.params_from_matrix(f.object_from_sensor.as_matrix(), unit) {
                for (name, v) in photo_parameters[3..].iter().zip(p) {
                    values.insert(name.clone(), Real(v));
                }
            }
            let six = |v: [f64; 6]| -> IndexMap<String, Real> {
                FIX_CORRECTION_NAMES
                    .iter()
                    .zip(v)
                    .enumerate()
                    .map(|(k, (n, x))| (n.to_string(), Real(if k < 3 { x } else { unit.from_rad(x) })))
                    .collect()
            };
            let d = f.centre_correction;
            let w = f.attitude_correction;
            out.push(model::Fix {
                time: Real(f.time),
                values,
                correction: six([d.x, d.y, d.z, w.x, w.y, w.z]),
                std: f.std().map(six),
            });
        }
        r.strips.insert(
            s.id.clone(),
            model::Strip {
                camera: project.camera_id.clone(),
                fixes: out,
            },
        );
    }
    let mut rays: HashMap<&str, usize> = HashMap::new();
    for o in &block.observations {
        *rays.entry(o.point.0.as_str()).or_default() += 1;
    }
    for p in &a.points {
        let cov = p
            .covariance
            .map(|c| nalgebra::DMatrix::from_fn(3, 3, |i, j| c[(i, j)]))
            .unwrap_or_else(|| nalgebra::DMatrix::zeros(3, 3));
        let n = rays.get(p.id.0.as_str()).copied().unwrap_or(0);
        r.points.insert(
            p.id.to_string(),
            point_model(p.role, p.point_in_object, &cov, n, p.check_difference),
        );
    }
    r.check_rmse = a.check_rmse.map(xyz);
    r.observations = block
        .observations
        .iter()
        .zip(&a.observations)
        .map(|(o, res)| observation(&block.camera, &block.strips[o.strip].id, o, res))
        .collect();
    r
}

fn observation(
    camera: &LineScannerCamera,
    strip: &str,
    o: &colinear_photogrammetry::line_scanner::LineObservation,
    res: &colinear_photogrammetry::line_scanner::LineObservationResult,
) -> model::Observation {
    let line = &camera.lines[o.line];
    model::Observation {
        photo: strip.to_string(),
        line: Some(line.name.clone()),
        time: Some(Real(o.time)),
        point: o.point.to_string(),
        x: Real(o.x),
        y: Real(line.y),
        vx: Real(res.v.x),
        vy: Real(res.v.y),
        redundancy: model::Pair(res.redundancy.map(Real)),
        w: model::Pair(res.standardized.map(|w| w.map(Real))),
        flagged: res.flagged,
    }
}

/// What holds the datum: control points and priors (a
/// line scanner's fixes with priors).
fn datum(project: &LineScannerProject) -> model::Datum {
    let b = &project.block;
    let control = b
        .points
        .iter()
        .filter(|p| p.role == colinear_photogrammetry::PointRole::Control);
    model::Datum {
        control_points: control.clone().count(),
        weighted_control_points: control.filter(|p| p.sigma.is_some()).count(),
        fixes_with_priors: b
            .strips
            .iter()
            .map(|s| {
                s.gnss
                    .iter()
                    .zip(&s.imu)
                    .filter(|(g, i)| g.is_some() || i.is_some())
                    .count()
            })
            .sum(),
        ..model::Datum::default()
    }
}
