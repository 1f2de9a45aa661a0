//! The photogrammetric adjustment on synthetic blocks with known truth.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use colinear_geometry::{Rotation, Vector3};
use colinear_lsq::{LinearSolver, Options, Verdict};
use colinear_photogrammetry::adjust::AdjustedRotation;
use colinear_photogrammetry::adjust::{adjust, check, AdjustError, AdjustmentSettings, Finding};
use colinear_photogrammetry::synthetic::{aerial, convergent, AerialConfig, ConvergentConfig};
use colinear_photogrammetry::{PointRole, CAMERA_PARAMETERS};

fn settings() -> AdjustmentSettings {
    AdjustmentSettings {
        photo_sigma: Some(0.005),
        ..AdjustmentSettings::default()
    }
}

#[test]
fn aerial_block_counts_are_exact() {
    let s = aerial(&AerialConfig::default(), 1);
    let b = &s.block;
    let n_obs = b.observations().len();
    let n_control = b.points().iter().filter(|p| p.role == PointRole::Control).count();
    let n_other = b.points().len() - n_control;
    let report = check(b, AdjustedRotation::Opk);
    assert_eq!(report.equations, 2 * n_obs);
    assert_eq!(report.unknowns, 6 * b.photos().len() + 3 * n_other);
    assert_eq!(
        report.redundancy,
        (2 * n_obs) as i64 - (6 * b.photos().len() + 3 * n_other) as i64
    );
    assert_eq!(report.verdict, Verdict::Controllable, "{:?}", report.findings);
    let a = adjust(b, &settings()).unwrap();
    assert_eq!(a.summary.observations, report.equations);
    assert_eq!(a.summary.unknowns, report.unknowns);
    assert_eq!(a.summary.redundancy, report.redundancy);
}

#[test]
fn noise_free_aerial_block_recovers_truth() {
    let cfg = AerialConfig {
        noise: 0.0,
        offset: Vector3::new(1.0e6, 5.0e6, 0.0),
        ..AerialConfig::default()
    };
    let s = aerial(&cfg, 2);
    let a = adjust(&s.block, &settings()).unwrap();
    assert!(a.converged(), "{:?}", a.summary.termination);
    for (r, t) in a.photos.iter().zip(&s.truth.photos) {
        assert!(
            (r.centre_in_object - t.centre_in_object).norm() < 1e-6,
            "{} {}",
            r.id,
            (r.centre_in_object - t.centre_in_object).norm()
        );
        let r_adj = colinear_geometry::Opk::new(r.rotation[0], r.rotation[1], r.rotation[2]).matrix();
        assert!((r_adj - t.object_from_photo.as_matrix()).abs().max() < 1e-10);
    }
    for (p, t) in a.points.iter().zip(&s.truth.points) {
        assert!((p.point_in_object - t).norm() < 1e-6 * 1e-0, "{}", p.id);
    }
    assert!(a.summary.vtpv < 1e-12);
}

#[test]
fn quaternion_solution_equals_opk_solution() {
    let s = aerial(&AerialConfig::default(), 3);
    let opk = adjust(&s.block, &settings()).unwrap();
    let q = adjust(
        &s.block,
        &AdjustmentSettings {
            rotation: AdjustedRotation::Quaternion,
            ..settings()
        },
    )
    .unwrap();
    assert_eq!(q.check.conditions, s.block.photos().len());
    assert_eq!(q.summary.redundancy, opk.summary.redundancy);
    assert!((q.summary.sigma0.unwrap() - opk.summary.sigma0.unwrap()).abs() < 1e-9);
    for (a, b) in opk.photos.iter().zip(&q.photos) {
        assert!((a.centre_in_object - b.centre_in_object).norm() < 1e-7);
        let ra = colinear_geometry::Opk::new(a.rotation[0], a.rotation[1], a.rotation[2]);
        let rb =
            colinear_geometry::UnitQuaternion::new(b.rotation[0], b.rotation[1], b.rotation[2], b.rotation[3]).unwrap();
        assert!((ra.matrix() - rb.matrix()).abs().max() < 1e-10);
        // Same precision of the projection centre.
        for i in 0..3 {
            assert!((a.covariance[(i, i)] - b.covariance[(i, i)]).abs() < 1e-6 * a.covariance[(i, i)]);
        }
    }
}

#[test]
fn schur_and_dense_reference_agree_on_a_block() {
    let s = aerial(&AerialConfig::default(), 4);
    let a = adjust(&s.block, &settings()).unwrap();
    let mut dense = settings();
    dense.options = Options {
        linear_solver: LinearSolver::DenseNormal,
        ..Options::default()
    };
    let b = adjust(&s.block, &dense).unwrap();
    assert!((a.summary.sigma0.unwrap() - b.summary.sigma0.unwrap()).abs() < 1e-10);
    for (x, y) in a.points.iter().zip(&b.points) {
        assert!((x.point_in_object - y.point_in_object).norm() < 1e-8);
        assert!((&x.covariance - &y.covariance).abs().max() < 1e-9 * y.covariance.abs().max().max(1e-12));
    }
    for (x, y) in a.observations.iter().zip(&b.observations) {
        assert!((x.redundancy[0] - y.redundancy[0]).abs() < 1e-9);
    }
    let mut sparse = settings();
    sparse.options = Options {
        linear_solver: LinearSolver::SparseSchur,
        ..Options::default()
    };
    let c = adjust(&s.block, &sparse).unwrap();
    assert!((c.summary.sigma0.unwrap() - b.summary.sigma0.unwrap()).abs() < 1e-10);
    for (x, y) in c.photos.iter().zip(&b.photos) {
        assert!((x.centre_in_object - y.centre_in_object).norm() < 1e-8);
        assert!((&x.covariance - &y.covariance).abs().max() < 1e-9 * y.covariance.abs().max());
    }
    for (x, y) in c.points.iter().zip(&b.points) {
        assert!((&x.covariance - &y.covariance).abs().max() < 1e-9 * y.covariance.abs().max().max(1e-12));
    }
}

/// Monte-Carlo on a small aerial block: E[σ0²] ≈ 1, and the reported
/// covariances of projection centres and tie points match the scatter
/// (mean Mahalanobis² ≈ 3).
#[test]
fn monte_carlo_sigma0_and_covariances() {
    let cfg = AerialConfig {
        strips: 1,
        photos_per_strip: 4,
        point_spacing: 350.0,
        ..AerialConfig::default()
    };
    let trials = 200;
    let (mut s0, mut maha_c, mut maha_p, mut nc, mut np) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut r = 0;
    for t in 0..trials {
        let s = aerial(&cfg, 1000 + t);
        let a = adjust(&s.block, &settings()).unwrap();
        r = a.summary.redundancy;
        s0 += a.summary.sigma0.unwrap().powi(2);
        let scale = a.covariance_scale;
        for (ph, tr) in a.photos.iter().zip(&s.truth.photos) {
            let e = ph.centre_in_object - tr.centre_in_object;
            let q = ph.covariance.view((0, 0), (3, 3)) / scale;
            maha_c += (e.transpose() * q.try_inverse().unwrap() * e)[(0, 0)];
            nc += 1.0;
        }
        for (p, tr) in a.points.iter().zip(&s.truth.points) {
            if p.role != PointRole::Tie {
                continue;
            }
            let e = p.point_in_object - tr;
            let q = &p.covariance / scale;
            let qi = nalgebra::Matrix3::from_fn(|i, j| q[(i, j)]).try_inverse().unwrap();
            maha_p += (e.transpose() * qi * e)[(0, 0)];
            np += 1.0;
        }
    }
    let mean_s0 = s0 / trials as f64;
    // σ0² ~ χ²(r)/r; the mean of 200 has sd sqrt(2/(r·200)).
    let sd = (2.0 / (r as f64 * trials as f64)).sqrt();
    assert!(
        (mean_s0 - 1.0).abs() < 4.0 * sd,
        "E[σ0²] = {mean_s0} (r = {r}, sd {sd})"
    );
    // Cofactors (not scaled by σ0²) against the true errors: E = 3.
    assert!((maha_c / nc - 3.0).abs() < 0.25, "centres: {}", maha_c / nc);
    assert!((maha_p / np - 3.0).abs() < 0.2, "points: {}", maha_p / np);
}

#[test]
fn self_calibration_recovers_interior_orientation() {
    let mut est = [false; CAMERA_PARAMETERS.len()];
    for i in [0, 1, 2, 3, 4, 6, 7] {
        est[i] = true;
    }
    let cfg = ConvergentConfig {
        estimate: est,
        noise: 1.0,
        photos: 10,
        targets: 60,
        ..ConvergentConfig::default()
    };
    let s = convergent(&cfg, 5);
    let st = AdjustmentSettings {
        photo_sigma: Some(cfg.sigma),
        ..AdjustmentSettings::default()
    };
    let a = adjust(&s.block, &st).unwrap();
    assert!(a.converged());
    let cam = &a.cameras[0];
    let truth = s.truth.cameras[0];
    for (i, want) in [(0, truth.c), (1, truth.x0), (2, truth.y0)] {
        let sd = cam.covariance[(i, i)].sqrt();
        assert!(
            (cam.values[i] - want).abs() < 4.0 * sd,
            "param {i}: {} vs {want} (sd {sd})",
            cam.values[i]
        );
        assert!(sd < 0.01, "param {i} poorly determined: sd {sd}");
    }
}

#[test]
fn data_snooping_flags_a_blunder() {
    let mut s = aerial(&AerialConfig::default(), 6);
    // Rebuild the block with one observation off by 40 sigma.
    let mut b = colinear_photogrammetry::ImageBlock::new();
    for c in s.block.cameras() {
        b.add_camera(c.clone()).unwrap();
    }
    for p in s.block.photos() {
        b.add_photo(p.clone()).unwrap();
    }
    for p in s.block.points() {
        b.add_point(p.clone()).unwrap();
    }
    // A point seen in three photos or more: with two rays the x residuals of
    // both are fully correlated and the blunder cannot be localised.
    let rays = |id: &colinear_photogrammetry::PointId| s.block.observations().iter().filter(|o| &o.point == id).count();
    let target = (s.block.observations().len() / 2..s.block.observations().len())
        .find(|&i| rays(&s.block.observations()[i].point) >= 3)
        .unwrap();
    for (i, o) in s.block.observations().iter().enumerate() {
        let mut o = o.clone();
        if i == target {
            o.xy_in_photo.x += 0.2;
        }
        b.add_observation(o).unwrap();
    }
    s.block = b;
    let a = adjust(&s.block, &settings()).unwrap();
    let worst = a
        .observations
        .iter()
        .enumerate()
        .max_by(|x, y| {
            x.1.standardized[0]
                .unwrap_or(0.0)
                .abs()
                .total_cmp(&y.1.standardized[0].unwrap_or(0.0).abs())
        })
        .unwrap();
    assert_eq!(worst.0, target);
    assert!(worst.1.flagged);
    assert!(!a.chi2.unwrap().passed);
}

#[test]
fn chapter_pair_cases_have_the_chapters_counts() {
    use colinear_photogrammetry::{
        Camera, CameraId, ImageBlock, ImageObservation, ObjectPoint, ObservationPrecision, PointId, Treatment,
    };
    // Two photos, n control and m new points seen in both; 0, 3 or 6 IO unknowns.
    let case = |control: usize, new: usize, io_unknowns: usize| {
        let s = aerial(
            &AerialConfig {
                strips: 1,
                photos_per_strip: 2,
                ..AerialConfig::default()
            },
            7,
        );
        let mut b = ImageBlock::new();
        let mut t = [Treatment::Fixed; CAMERA_PARAMETERS.len()];
        if io_unknowns > 0 {
            t[0] = Treatment::Free;
            t[1] = Treatment::Free;
            t[2] = Treatment::Free;
        }
        let io = s.block.cameras()[0].model;
        b.add_camera(Camera {
            id: CameraId("a".into()),
            model: io,
            treatment: t.to_vec(),
        })
        .unwrap();
        b.add_camera(Camera {
            id: CameraId("b".into()),
            model: io,
            treatment: t.to_vec(),
        })
        .unwrap();
        for (k, p) in s.block.photos().iter().enumerate() {
            let mut p = p.clone();
            if io_unknowns == 6 && k == 1 {
                p.camera = CameraId("b".into());
            } else {
                p.camera = CameraId("a".into());
            }
            b.add_photo(p).unwrap();
        }
        for i in 0..control + new {
            b.add_point(ObjectPoint {
                id: PointId(format!("{i}")),
                point_in_object: (i < control).then(|| Vector3::new(i as f64, 0.0, 0.0)),
                role: if i < control {
                    PointRole::Control
                } else {
                    PointRole::Tie
                },
                sigma: None,
            })
            .unwrap();
            for p in s.block.photos() {
                b.add_observation(ImageObservation {
                    photo: p.id.clone(),
                    point: PointId(format!("{i}")),
                    xy_in_photo: colinear_geometry::Vector2::new(i as f64, 1.0),
                    precision: ObservationPrecision::Sigma(0.005),
                })
                .unwrap();
            }
        }
        let r = check(&b, AdjustedRotation::Opk);
        (r.equations, r.unknowns, r.verdict)
    };
    use Verdict::*;
    assert_eq!(case(3, 0, 0), (12, 12, SolvableNotControllable));
    assert_eq!(case(3, 1, 0), (16, 15, Controllable));
    assert_eq!(case(3, 2, 0), (20, 18, Controllable));
    assert_eq!(case(3, 3, 3), (24, 24, SolvableNotControllable));
    assert_eq!(case(3, 3, 6), (24, 27, NotSolvable));
    assert_eq!(case(4, 3, 6), (28, 27, Controllable));
    assert_eq!(case(3, 4, 6), (28, 30, NotSolvable));
    assert_eq!(case(3, 5, 6), (32, 33, NotSolvable));
    assert_eq!(case(3, 6, 6), (36, 36, SolvableNotControllable));
}

#[test]
fn no_datum_is_not_solvable() {
    let s = aerial(&AerialConfig::default(), 8);
    let mut b = colinear_photogrammetry::ImageBlock::new();
    for c in s.block.cameras() {
        b.add_camera(c.clone()).unwrap();
    }
    for p in s.block.photos() {
        b.add_photo(p.clone()).unwrap();
    }
    for p in s.block.points() {
        let mut p = p.clone();
        p.role = PointRole::Tie;
        p.point_in_object = None;
        b.add_point(p).unwrap();
    }
    for o in s.block.observations() {
        b.add_observation(o.clone()).unwrap();
    }
    let r = check(&b, AdjustedRotation::Opk);
    assert_eq!(r.verdict, Verdict::NotSolvable);
    assert!(r.findings.contains(&Finding::NoDatum));
    assert!(matches!(adjust(&b, &settings()), Err(AdjustError::NotSolvable(_))));
}

/// GNSS-supported block without ground control: the priors give the datum,
/// each adds 3 equations, and the centres come out near their priors.
#[test]
fn gnss_priors_replace_ground_control() {
    use colinear_photogrammetry::{ImageBlock, OrientationPrior};
    let s = aerial(&AerialConfig::default(), 9);
    let mut b = ImageBlock::new();
    for c in s.block.cameras() {
        b.add_camera(c.clone()).unwrap();
    }
    let sig = Vector3::new(0.05, 0.05, 0.1);
    for (p, t) in s.block.photos().iter().zip(&s.truth.photos) {
        let mut p = p.clone();
        p.prior = Some(OrientationPrior {
            centre: Some((t.centre_in_object, colinear_photogrammetry::Sigma3::axes(sig))),
            angles: None,
        });
        b.add_photo(p).unwrap();
    }
    for p in s.block.points() {
        let mut p = p.clone();
        p.role = PointRole::Tie;
        p.point_in_object = None;
        p.sigma = None;
        b.add_point(p).unwrap();
    }
    for o in s.block.observations() {
        b.add_observation(o.clone()).unwrap();
    }
    let r = check(&b, AdjustedRotation::Opk);
    assert_eq!(r.equations, 2 * b.observations().len() + 3 * b.photos().len());
    let a = adjust(&b, &settings()).unwrap();
    for (p, t) in a.photos.iter().zip(&s.truth.photos) {
        let e = p.centre_in_object - t.centre_in_object;
        assert!(e.norm() < 0.5, "photo {}: {e}", p.id);
    }
}

/// Drops every approximate orientation.
fn without_approx(b: &colinear_photogrammetry::ImageBlock) -> colinear_photogrammetry::ImageBlock {
    let mut out = colinear_photogrammetry::ImageBlock::new();
    for c in b.cameras() {
        out.add_camera(c.clone()).unwrap();
    }
    for p in b.photos() {
        let mut p = p.clone();
        p.orientation = None;
        out.add_photo(p).unwrap();
    }
    for p in b.points() {
        out.add_point(p.clone()).unwrap();
    }
    for o in b.observations() {
        out.add_observation(o.clone()).unwrap();
    }
    out
}

/// A convergent network with only 3 control points (too few to resect any
/// photo reliably): oriented through relative orientation, a model and a
/// 3D similarity, then adjusted rigorously.
#[test]
fn convergent_block_with_three_control_points_needs_no_approximations() {
    let cfg = ConvergentConfig {
        control: 3,
        photos: 6,
        targets: 40,
        ..ConvergentConfig::default()
    };
    let s = convergent(&cfg, 11);
    let st = AdjustmentSettings {
        photo_sigma: Some(cfg.sigma),
        ..AdjustmentSettings::default()
    };
    let with = adjust(&s.block, &st).unwrap();
    let without = adjust(&without_approx(&s.block), &st).unwrap();
    assert!(without.converged());
    assert!((without.summary.sigma0.unwrap() - with.summary.sigma0.unwrap()).abs() < 1e-9);
    for (a, t) in without.photos.iter().zip(&s.truth.photos) {
        assert!(
            (a.centre_in_object - t.centre_in_object).norm() < 0.01,
            "photo {}",
            a.id
        );
    }
    let (_, methods) =
        colinear_photogrammetry::adjust::approximate::complete_approximations(&without_approx(&s.block)).unwrap();
    assert!(methods
        .iter()
        .flatten()
        .any(|m| *m == colinear_photogrammetry::adjust::approximate::ApproximationMethod::RelativeOrientation));
}

#[test]
fn aerial_block_needs_no_approximations() {
    let s = aerial(
        &AerialConfig {
            strips: 2,
            photos_per_strip: 5,
            ..AerialConfig::default()
        },
        12,
    );
    let a = adjust(&without_approx(&s.block), &settings()).unwrap();
    let b = adjust(&s.block, &settings()).unwrap();
    assert!((a.summary.sigma0.unwrap() - b.summary.sigma0.unwrap()).abs() < 1e-9);
}

/// Full covariances of control and GNSS centres are weighted rigorously:
/// the whole block turned by a rotation Q, with every covariance turned
/// to Q Σ Qᵀ (full), adjusts to the same vᵀPv and to the turned solution.
/// This is what carrying a CRS's per-axis sigmas into a local frame does.
#[test]
fn full_covariances_turn_with_the_block() {
    use colinear_geometry::{rotation::rot_x, rotation::rot_y, rotation::rot_z, RotationMatrix};
    use colinear_photogrammetry::{ExteriorOrientation, ImageBlock, OrientationPrior, OrientationState, Sigma3};
    let cfg = AerialConfig {
        control_sigma: Some(Vector3::new(0.02, 0.03, 0.06)),
        noise: 1.0,
        ..AerialConfig::default()
    };
    let s = aerial(&cfg, 11);
    let q = rot_z(0.4) * rot_y(-0.25) * rot_x(0.3);
    let turn = |s: &Sigma3| Sigma3::covariance(q * s.matrix() * q.transpose()).unwrap();
    let gnss = Sigma3::axes(Vector3::new(0.05, 0.04, 0.1));
    let build = |q: nalgebra::Matrix3<f64>, turned: bool| {
        let mut b = ImageBlock::new();
        s.block.cameras().iter().for_each(|c| b.add_camera(c.clone()).unwrap());
        for (p, t) in s.block.photos().iter().zip(&s.truth.photos) {
            let mut p = p.clone();
            p.orientation = p.orientation.map(|o| {
                let e = o.orientation();
                OrientationState::Approximate(ExteriorOrientation {
                    centre_in_object: q * e.centre_in_object,
                    object_from_photo: RotationMatrix::new(q * e.object_from_photo.as_matrix()).unwrap(),
                })
            });
            p.prior = Some(OrientationPrior {
                centre: Some((q * t.centre_in_object, if turned { turn(&gnss) } else { gnss })),
                angles: None,
            });
            b.add_photo(p).unwrap();
        }
        for p in s.block.points() {
            let mut p = p.clone();
            p.point_in_object = p.point_in_object.map(|x| q * x);
            if turned {
                p.sigma = p.sigma.map(|s| turn(&s));
            }
            b.add_point(p).unwrap();
        }
        s.block
            .observations()
            .iter()
            .for_each(|o| b.add_observation(o.clone()).unwrap());
        b
    };
    let plain = adjust(&build(nalgebra::Matrix3::identity(), false), &settings()).unwrap();
    let turned_block = build(q, true);
    assert!(turned_block
        .points()
        .iter()
        .any(|p| p.sigma.is_some_and(|s| !s.is_diagonal())));
    let turned = adjust(&turned_block, &settings()).unwrap();
    let rel = (turned.summary.vtpv - plain.summary.vtpv).abs() / plain.summary.vtpv;
    assert!(
        rel < 1e-8,
        "vtpv {} against {}",
        turned.summary.vtpv,
        plain.summary.vtpv
    );
    for (a, b) in plain.points.iter().zip(&turned.points) {
        let d = (q * a.point_in_object - b.point_in_object).norm();
        assert!(d < 1e-6, "point {}: {d} m", a.id);
        let ca: nalgebra::Matrix3<f64> = a.covariance.fixed_view::<3, 3>(0, 0).into();
        let cb: nalgebra::Matrix3<f64> = b.covariance.fixed_view::<3, 3>(0, 0).into();
        let dc = (q * ca * q.transpose() - cb).amax();
        assert!(dc < 1e-6 * ca.amax(), "point {}: covariance differs by {dc}", a.id);
    }
    // The untreated weights (diagonal, turned) are not the same model.
    let mut wrong = ImageBlock::new();
    let tb = &turned_block;
    tb.cameras().iter().for_each(|c| wrong.add_camera(c.clone()).unwrap());
    tb.photos().iter().for_each(|p| wrong.add_photo(p.clone()).unwrap());
    for p in tb.points() {
        let mut p = p.clone();
        p.sigma = p.sigma.map(|s| Sigma3::axes(s.axis_sigmas()));
        wrong.add_point(p).unwrap();
    }
    tb.observations()
        .iter()
        .for_each(|o| wrong.add_observation(o.clone()).unwrap());
    let w = adjust(&wrong, &settings()).unwrap();
    assert!((w.summary.vtpv - plain.summary.vtpv).abs() / plain.summary.vtpv > 1e-4);
}
