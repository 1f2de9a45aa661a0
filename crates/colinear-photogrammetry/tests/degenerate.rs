//! Named degenerate geometries: each gets a clear verdict naming what
//! cannot be determined, never a garbage solution.
#![allow(clippy::unwrap_used)]

use colinear_geometry::{project_with_matrix, InteriorOrientation, Opk, Rotation, RotationMatrix, Vector3};
use colinear_photogrammetry::adjust::{adjust, AdjustError, AdjustmentSettings, Finding};
use colinear_photogrammetry::{
    Camera, CameraId, ExteriorOrientation, ImageBlock, ImageObservation, ObjectPoint, ObservationPrecision,
    OrientationState, Photo, PhotoId, PointId, PointRole, Treatment, CAMERA_PARAMETERS,
};

/// One photo over control points `pts`, camera parameters `free` unknown.
fn single_photo(pts: &[Vector3], free: &[usize]) -> ImageBlock {
    single_photo_at(pts, free, 0.02)
}

/// The same, the photo tilted by `omega` (its approximation 0.02 off).
fn single_photo_at(pts: &[Vector3], free: &[usize], omega: f64) -> ImageBlock {
    let io = InteriorOrientation::new(100.0, 0.0, 0.0).unwrap();
    let truth = ExteriorOrientation {
        centre_in_object: Vector3::new(10.0, -20.0, 1000.0),
        object_from_photo: RotationMatrix::new(Opk::new(omega, -0.03, 0.4).matrix()).unwrap(),
    };
    let mut t = [Treatment::Fixed; CAMERA_PARAMETERS.len()];
    for &i in free {
        t[i] = Treatment::Free;
    }
    let mut b = ImageBlock::new();
    let mut start = io;
    start.c = 101.0;
    b.add_camera(Camera {
        id: CameraId("k".into()),
        model: start.into(),
        treatment: t.to_vec(),
    })
    .unwrap();
    let approx = ExteriorOrientation {
        centre_in_object: truth.centre_in_object + Vector3::new(5.0, 5.0, 10.0),
        object_from_photo: RotationMatrix::new(Opk::new(omega - 0.02, 0.0, 0.38).matrix()).unwrap(),
    };
    b.add_photo(Photo {
        id: PhotoId("12".into()),
        camera: CameraId("k".into()),
        orientation: Some(OrientationState::Approximate(approx)),
        fixed: vec![],
        prior: None,
    })
    .unwrap();
    for (i, x) in pts.iter().enumerate() {
        let id = PointId(format!("C{i}"));
        b.add_point(ObjectPoint {
            id: id.clone(),
            point_in_object: Some(*x),
            role: PointRole::Control,
            sigma: None,
        })
        .unwrap();
        let xy = project_with_matrix(&io, truth.object_from_photo.as_matrix(), &truth.centre_in_object, x).unwrap();
        b.add_observation(ImageObservation {
            photo: PhotoId("12".into()),
            point: id,
            xy_in_photo: xy,
            precision: ObservationPrecision::Sigma(0.005),
        })
        .unwrap();
    }
    b
}

fn grid(z: impl Fn(usize) -> f64) -> Vec<Vector3> {
    (0..9)
        .map(|i| Vector3::new(-300.0 + 300.0 * (i % 3) as f64, -300.0 + 300.0 * (i / 3) as f64, z(i)))
        .collect()
}

fn rank_defects(r: Result<colinear_photogrammetry::adjust::Adjustment, AdjustError>) -> Vec<(Vec<String>, String)> {
    match r {
        Err(AdjustError::NotSolvable(report)) => report
            .findings
            .iter()
            .filter_map(|f| match f {
                Finding::RankDefect {
                    parameters,
                    explanation,
                } => Some((parameters.clone(), explanation.clone())),
                _ => None,
            })
            .collect(),
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("a degenerate block was solved"),
    }
}

/// Is `f` the chapter's flat-field finding for camera `k`?
fn flat_field_of_k(f: &Finding) -> bool {
    matches!(f, Finding::FlatObjectField { camera, .. } if camera.as_str() == "k")
        && f.to_string()
            .starts_with("object points coplanar: interior orientation not determinable")
}

#[test]
fn resection_with_io_rejects_coplanar_control() {
    // Seen squarely, the flat field is named before any factorisation.
    let b = single_photo(&grid(|_| 0.0), &[0, 1, 2]);
    match adjust(&b, &AdjustmentSettings::default()) {
        Err(AdjustError::NotSolvable(r)) => assert!(r.findings.iter().any(flat_field_of_k), "{:?}", r.findings),
        other => panic!("{:?}", other.map(|a| a.summary.termination)),
    }
    // Seen obliquely (40°), the factorisation finds the same defect.
    let b = single_photo_at(&grid(|_| 0.0), &[0, 1, 2], 0.7);
    let defects = rank_defects(adjust(&b, &AdjustmentSettings::default()));
    assert!(!defects.is_empty());
    let (params, why) = &defects[0];
    assert!(
        why.contains("interior orientation of camera k") && why.contains("photo 12"),
        "{why}"
    );
    assert!(params.iter().any(|p| p == "camera k c"), "{params:?}");
}

#[test]
fn resection_with_io_from_non_coplanar_control_is_solved() {
    let b = single_photo(
        &grid(|i| [0.0, 80.0, -40.0, 120.0, 10.0, -90.0, 60.0, 150.0, -120.0][i]),
        &[0, 1, 2],
    );
    let a = adjust(&b, &AdjustmentSettings::default()).unwrap();
    assert!(a.converged());
    assert!(
        (a.cameras[0].values[0] - 100.0).abs() < 1e-6,
        "c = {}",
        a.cameras[0].values[0]
    );
    assert_eq!(a.summary.redundancy, 18 - 9);
}

#[test]
fn resection_rejects_collinear_control() {
    let pts: Vec<Vector3> = (0..6)
        .map(|i| Vector3::new(-250.0 + 100.0 * i as f64, 30.0 + 40.0 * i as f64, 5.0 * i as f64))
        .collect();
    let b = single_photo(&pts, &[]);
    let defects = rank_defects(adjust(&b, &AdjustmentSettings::default()));
    assert!(defects.iter().any(|(_, why)| why.contains("photo 12")), "{defects:?}");
}

#[test]
fn check_with_rank_reports_coplanar_control_before_solving() {
    use colinear_photogrammetry::adjust::check_with_rank;
    let b = single_photo(&grid(|_| 0.0), &[0, 1, 2]);
    let r = check_with_rank(&b, &AdjustmentSettings::default()).unwrap();
    assert_eq!(r.verdict, colinear_lsq::Verdict::NotSolvable);
    assert!(r.findings.iter().any(flat_field_of_k), "{:?}", r.findings);
    // By counts alone it looked solvable: 18 equations, 9 unknowns.
    assert_eq!((r.equations, r.unknowns), (18, 9));
}

/// Two blocks far apart in one project, control only in the first: the
/// second floats free, a datum defect named as such (not a garbage solution).
#[test]
fn block_in_two_unconnected_parts_reports_a_datum_defect() {
    use colinear_photogrammetry::synthetic::{aerial, AerialConfig};
    let a = aerial(
        &AerialConfig {
            strips: 1,
            photos_per_strip: 3,
            ..AerialConfig::default()
        },
        21,
    );
    let b = aerial(
        &AerialConfig {
            strips: 1,
            photos_per_strip: 3,
            offset: Vector3::new(1.0e5, 0.0, 0.0),
            ..AerialConfig::default()
        },
        22,
    );
    let mut m = ImageBlock::new();
    m.add_camera(a.block.cameras()[0].clone()).unwrap();
    for (s, tag) in [(&a, ""), (&b, "b")] {
        for p in s.block.photos() {
            let mut p = p.clone();
            p.id = PhotoId(format!("{tag}{}", p.id));
            m.add_photo(p).unwrap();
        }
        for p in s.block.points() {
            let mut p = p.clone();
            p.id = PointId(format!("{tag}{}", p.id));
            if !tag.is_empty() {
                p.role = PointRole::Tie;
                p.point_in_object = None;
                p.sigma = None;
            }
            m.add_point(p).unwrap();
        }
        for o in s.block.observations() {
            let mut o = o.clone();
            o.photo = PhotoId(format!("{tag}{}", o.photo));
            o.point = PointId(format!("{tag}{}", o.point));
            m.add_observation(o).unwrap();
        }
    }
    let settings = AdjustmentSettings {
        photo_sigma: Some(0.005),
        ..AdjustmentSettings::default()
    };
    let defects = rank_defects(adjust(&m, &settings));
    assert!(
        defects.iter().any(|(p, why)| why.contains("datum defect")
            && p.iter()
                .all(|n| n.contains(" b") || n.starts_with("photo b") || n.starts_with("point b"))),
        "{defects:?}"
    );
}

/// Two photos taken from the same point: no base, nothing to intersect.
#[test]
fn coincident_projection_centres_cannot_intersect_tie_points() {
    let io = InteriorOrientation::new(100.0, 0.0, 0.0).unwrap();
    let centre = Vector3::new(0.0, 0.0, 1000.0);
    let mut b = ImageBlock::new();
    b.add_camera(Camera::calibrated(CameraId("k".into()), io)).unwrap();
    let pts = grid(|i| [0.0, 80.0, -40.0, 120.0, 10.0, -90.0, 60.0, 150.0, -120.0][i]);
    for (k, opk) in [Opk::new(0.0, 0.0, 0.0), Opk::new(0.02, -0.03, 0.5)].iter().enumerate() {
        let e = ExteriorOrientation {
            centre_in_object: centre,
            object_from_photo: RotationMatrix::new(opk.matrix()).unwrap(),
        };
        let id = PhotoId(format!("{k}"));
        b.add_photo(Photo {
            id: id.clone(),
            camera: CameraId("k".into()),
            orientation: Some(OrientationState::Approximate(e)),
            fixed: vec![],
            prior: None,
        })
        .unwrap();
        for (i, x) in pts.iter().enumerate() {
            let pid = PointId(format!("T{i}"));
            if k == 0 {
                let control = i < 4;
                b.add_point(ObjectPoint {
                    id: pid.clone(),
                    point_in_object: control.then_some(*x),
                    role: if control { PointRole::Control } else { PointRole::Tie },
                    sigma: None,
                })
                .unwrap();
            }
            let xy = project_with_matrix(&io, e.object_from_photo.as_matrix(), &centre, x).unwrap();
            b.add_observation(ImageObservation {
                photo: id.clone(),
                point: pid,
                xy_in_photo: xy,
                precision: ObservationPrecision::Sigma(0.005),
            })
            .unwrap();
        }
    }
    let r = adjust(&b, &AdjustmentSettings::default());
    assert!(
        matches!(r, Err(AdjustError::TiePoint { .. }) | Err(AdjustError::NotSolvable(_))),
        "{:?}",
        r.as_ref().err()
    );
}

/// #13 item 11: in a normal-case block over nearly flat ground with c
/// estimated, ρ(c, Z0) ≈ 1 and nothing said so. The adjustment now lists every
/// correlation above 0.95 that involves the interior orientation.
#[test]
fn self_calibration_over_flat_ground_warns_that_c_and_z0_correlate() {
    use colinear_photogrammetry::synthetic::{aerial, AerialConfig};
    let run = |relief: f64, free_c: bool| {
        let mut s = aerial(
            &AerialConfig {
                strips: 2,
                photos_per_strip: 4,
                relief,
                ..AerialConfig::default()
            },
            3,
        );
        let mut b = ImageBlock::new();
        for c in s.block.cameras() {
            let mut c = c.clone();
            if free_c {
                c.treatment[0] = Treatment::Free;
            }
            b.add_camera(c).unwrap();
        }
        for p in s.block.photos() {
            b.add_photo(p.clone()).unwrap();
        }
        for p in s.block.points() {
            b.add_point(p.clone()).unwrap();
        }
        for o in s.block.observations() {
            b.add_observation(o.clone()).unwrap();
        }
        s.block = b;
        let a = adjust(&s.block, &AdjustmentSettings::default()).unwrap();
        let worst = a
            .check
            .findings
            .iter()
            .filter_map(|f| match f {
                Finding::HighCorrelation { first, second, rho, .. }
                    if first.ends_with(" c") && second.starts_with("Z0 of photo") =>
                {
                    Some(rho.abs())
                }
                _ => None,
            })
            .fold(0.0f64, f64::max);
        let shown: Vec<String> = a.check.findings.iter().map(|f| f.to_string()).collect();
        (worst, shown)
    };
    // Over flat ground it is not solvable at all (the flat-field test
    // below); over gentle relief, solvable but c and Z0 hardly separate.
    let (gentle, shown) = run(8.0, true);
    assert!(gentle > 0.95, "{shown:?}");
    assert!(shown.iter().any(|s| s.contains("hardly separates")), "{shown:?}");
    let (fixed, shown) = run(8.0, false);
    assert_eq!(fixed, 0.0, "{shown:?}");
}

/// #14 item 4: the chapter's pair case of 36 equations and 36 unknowns
/// (3 control and 6 new points, each photo with its own c, x0, y0) printed
/// "solvable but not controllable" and "not solvable" at once, with a
/// guess at the cause. The Jacobian has rank 34 of 36: one verdict, and
/// the cause that holds.
#[test]
fn the_chapters_36_by_36_pair_has_one_verdict_and_its_cause() {
    use colinear_photogrammetry::adjust::{check_with_rank, Severity};
    use colinear_photogrammetry::synthetic::{aerial, AerialConfig};
    use colinear_photogrammetry::PointRole;
    let s = aerial(
        &AerialConfig {
            strips: 1,
            photos_per_strip: 2,
            ..AerialConfig::default()
        },
        5,
    );
    let both: Vec<usize> = (0..s.block.points().len())
        .filter(|&i| {
            let id = &s.block.points()[i].id;
            s.block.observations().iter().filter(|o| &o.point == id).count() == 2
        })
        .collect();
    assert!(both.len() >= 9, "{} points in both photos", both.len());
    let mut b = ImageBlock::new();
    let mut t = [Treatment::Fixed; CAMERA_PARAMETERS.len()];
    t[..3].fill(Treatment::Free);
    for (k, p) in s.block.photos().iter().enumerate() {
        let cam = CameraId(format!("cam{k}"));
        b.add_camera(Camera {
            id: cam.clone(),
            model: s.block.cameras()[0].model,
            treatment: t.to_vec(),
        })
        .unwrap();
        let mut p = p.clone();
        p.camera = cam;
        b.add_photo(p).unwrap();
    }
    for (n, &i) in both.iter().take(9).enumerate() {
        let mut p = s.block.points()[i].clone();
        p.point_in_object = (n < 3).then_some(s.truth.points[i]);
        p.role = if n < 3 { PointRole::Control } else { PointRole::Tie };
        p.sigma = None;
        let id = p.id.clone();
        b.add_point(p).unwrap();
        for o in s.block.observations().iter().filter(|o| o.point == id) {
            b.add_observation(o.clone()).unwrap();
        }
    }
    let r = check_with_rank(&b, &AdjustmentSettings::default()).unwrap();
    assert_eq!((r.equations, r.unknowns), (36, 36));
    assert_eq!(r.verdict, colinear_lsq::Verdict::NotSolvable);
    assert!(!r.findings.contains(&Finding::NotControllable), "{:?}", r.findings);
    let errors: Vec<String> = r
        .findings
        .iter()
        .filter(|f| f.severity() == Severity::Error)
        .map(|f| f.to_string())
        .collect();
    assert!(
        errors.iter().any(|e| e.contains("3 control point(s)")) && !errors.iter().any(|e| e.contains('?')),
        "{errors:?}"
    );
}

/// #14 item 3: a pair of vertical photos over flat terrain with c, x0, y0
/// unknown was `controllable` by `check`, and `adjust` ran 50 iterations
/// to exit 4 (rank 31 of 33); two cameras with 3 interior unknowns each
/// too (43 of 45). Named before solving, in the chapter's words, whatever
/// the approximations: exact or GNSS-grade.
#[test]
fn a_flat_field_seen_squarely_with_interior_unknowns_is_named_before_solving() {
    use colinear_photogrammetry::adjust::check_with_rank;
    use colinear_photogrammetry::synthetic::{aerial_block, AerialBlockConfig, Approximations};
    for (cameras, approximations) in [
        (
            1,
            Approximations::Gnss {
                centre_sigma: 0.0,
                angle_sigma: 0.0,
            },
        ),
        (
            1,
            Approximations::Gnss {
                centre_sigma: 2.0,
                angle_sigma: 0.003,
            },
        ),
        (
            2,
            Approximations::Gnss {
                centre_sigma: 2.0,
                angle_sigma: 0.003,
            },
        ),
    ] {
        let s = aerial_block(
            &AerialBlockConfig {
                strips: 1,
                photos_per_strip: 2,
                relief: 0.0,
                approximations,
                ..AerialBlockConfig::default()
            },
            4,
        );
        let mut b = ImageBlock::new();
        let mut t = [Treatment::Fixed; CAMERA_PARAMETERS.len()];
        t[..3].fill(Treatment::Free);
        for k in 0..cameras {
            b.add_camera(Camera {
                id: CameraId(format!("k{k}")),
                model: s.block.cameras()[0].model,
                treatment: t.to_vec(),
            })
            .unwrap();
        }
        for (i, p) in s.block.photos().iter().enumerate() {
            let mut p = p.clone();
            p.camera = CameraId(format!("k{}", i % cameras));
            b.add_photo(p).unwrap();
        }
        for p in s.block.points() {
            b.add_point(p.clone()).unwrap();
        }
        for o in s.block.observations() {
            b.add_observation(o.clone()).unwrap();
        }
        let r = check_with_rank(&b, &AdjustmentSettings::default()).unwrap();
        assert_eq!(
            r.verdict,
            colinear_lsq::Verdict::NotSolvable,
            "{cameras} camera(s): {:?}",
            r.findings
        );
        let flat = |f: &Finding| matches!(f, Finding::FlatObjectField { .. });
        assert_eq!(
            r.findings.iter().filter(|f| flat(f)).count(),
            cameras,
            "{:?}",
            r.findings
        );
        match adjust(&b, &AdjustmentSettings::default()) {
            Err(AdjustError::NotSolvable(r)) => assert!(r.findings.iter().any(flat)),
            other => panic!("{cameras} camera(s): {:?}", other.map(|a| a.summary.termination)),
        }
    }
}

/// The chapter's own pair (#29 item 6, `shared/repro/flat_pair_3control_6tie_io3.toml`
/// built here): two near-vertical photos, c = 98, 1000 above flat ground
/// at Z = 100 with a 600 base, 6 tie points, c, x0, y0 unknown. With 3, 4
/// or 6 control points and exact or ~1° / 10 m approximations, the field is
/// named flat before solving (it was `controllable` with 3 control points
/// and poor approximations: the test needed four points of given
/// coordinates); over 60 m of relief it is not.
#[test]
fn the_chapters_flat_pair_is_named_whatever_the_control_count_and_approximations() {
    use colinear_photogrammetry::adjust::check_with_rank;
    let io = InteriorOrientation::new(98.0, 0.0, 0.0).unwrap();
    let truth = [
        (Vector3::new(0.0, 0.0, 1100.0), Opk::new(0.004, -0.003, 0.01)),
        (Vector3::new(600.0, 10.0, 1098.0), Opk::new(-0.002, 0.005, -0.004)),
    ];
    let grid: Vec<(f64, f64)> = vec![
        (50.0, -200.0),
        (550.0, -180.0),
        (300.0, 220.0),
        (60.0, 210.0),
        (540.0, 190.0),
        (300.0, -10.0),
        (150.0, 0.0),
        (450.0, 20.0),
        (300.0, -220.0),
        (120.0, 120.0),
        (480.0, -100.0),
        (200.0, -120.0),
    ];
    let mut rng = 20261225u64;
    let mut noise = move || {
        // xorshift, two uniforms summed: a rough normal of sigma ≈ 0.41.
        let mut u = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        u() + u() - 1.0
    };
    for relief in [0.0, 60.0] {
        for control in [3, 4, 6] {
            for (centre_off, angle_off) in [(0.0, 0.0), (10.0, 0.0175)] {
                let mut b = ImageBlock::new();
                let mut t = [Treatment::Fixed; CAMERA_PARAMETERS.len()];
                t[..3].fill(Treatment::Free);
                b.add_camera(Camera {
                    id: CameraId("k".into()),
                    model: io.into(),
                    treatment: t.to_vec(),
                })
                .unwrap();
                for (k, (c, o)) in truth.iter().enumerate() {
                    let approx = ExteriorOrientation {
                        centre_in_object: c + Vector3::new(centre_off, -centre_off, 0.5 * centre_off),
                        object_from_photo: RotationMatrix::new(
                            Opk::new(o.omega + angle_off, o.phi - angle_off, o.kappa + angle_off).matrix(),
                        )
                        .unwrap(),
                    };
                    b.add_photo(Photo {
                        id: PhotoId(format!("P{k}")),
                        camera: CameraId("k".into()),
                        orientation: Some(OrientationState::Approximate(approx)),
                        fixed: Vec::new(),
                        prior: None,
                    })
                    .unwrap();
                }
                for (i, (x, y)) in grid.iter().enumerate().take(control + 6) {
                    let z = 100.0 + relief * ((0.013 * x).sin() * (0.011 * y).cos());
                    let xyz = Vector3::new(*x, *y, z);
                    let is_control = i < control;
                    b.add_point(ObjectPoint {
                        id: PointId(format!("Q{i}")),
                        point_in_object: is_control.then_some(xyz),
                        role: if is_control { PointRole::Control } else { PointRole::Tie },
                        sigma: None,
                    })
                    .unwrap();
                    for (k, (c, o)) in truth.iter().enumerate() {
                        let xy = project_with_matrix(&io, &o.matrix(), c, &xyz).unwrap();
                        b.add_observation(ImageObservation {
                            photo: PhotoId(format!("P{k}")),
                            point: PointId(format!("Q{i}")),
                            xy_in_photo: xy + 0.003 * colinear_geometry::Vector2::new(noise(), noise()),
                            precision: ObservationPrecision::Sigma(0.003),
                        })
                        .unwrap();
                    }
                }
                let r = check_with_rank(&b, &AdjustmentSettings::default()).unwrap();
                let flat = r.findings.iter().any(flat_field_of_k);
                let what = format!("relief {relief}, {control} control, approximations {angle_off} rad off");
                assert_eq!(flat, relief == 0.0, "{what}: {:?}", r.findings);
                if relief == 0.0 {
                    assert_eq!(r.verdict, colinear_lsq::Verdict::NotSolvable, "{what}");
                    assert!(
                        matches!(
                            adjust(&b, &AdjustmentSettings::default()),
                            Err(AdjustError::NotSolvable(_))
                        ),
                        "{what}: adjust refuses as check does"
                    );
                }
            }
        }
    }
}
