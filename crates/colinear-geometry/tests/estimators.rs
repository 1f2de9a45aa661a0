//! The closed-form estimators against truth on synthetic photos.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use colinear_geometry::estimate::{
    dlt, homography_resection, intersect_n_rays, intersect_two_rays, intersection_angle, vertical_photo_similarity,
    EstimateError, RayObservation,
};
use colinear_geometry::{project_with_matrix, InteriorOrientation, Matrix3, Opk, Rotation, Vector2, Vector3};

struct Photo {
    io: InteriorOrientation,
    r: Matrix3,
    c: Vector3,
}

fn photo(opk: Opk, c: Vector3, f: f64) -> Photo {
    Photo {
        io: InteriorOrientation::new(f, 0.12, -0.08).unwrap(),
        r: opk.matrix(),
        c,
    }
}

fn observe(p: &Photo, pts: &[Vector3]) -> Vec<Vector2<f64>> {
    pts.iter()
        .map(|x| project_with_matrix(&p.io, &p.r, &p.c, x).unwrap())
        .collect()
}

fn field(n: usize, relief: f64) -> Vec<Vector3> {
    (0..n)
        .map(|i| {
            let t = i as f64;
            Vector3::new(
                500.0 * (t * 0.7).sin(),
                400.0 * (t * 1.3).cos(),
                relief * (t * 2.1).sin(),
            )
        })
        .collect()
}

#[test]
fn dlt_recovers_interior_and_exterior_orientation() {
    for (opk, c) in [
        (Opk::new(0.02, -0.03, 1.7), Vector3::new(30.0, -40.0, 1500.0)),
        (Opk::new(0.1, -0.9, -2.5), Vector3::new(-900.0, 50.0, 700.0)),
    ] {
        let p = photo(opk, c, 150.0);
        let pts = field(12, 150.0);
        let xy = observe(&p, &pts);
        let d = dlt(&pts, &xy).unwrap();
        assert!((d.c - 150.0).abs() < 1e-6, "c = {}", d.c);
        assert!(
            (d.x0 - 0.12).abs() < 1e-6 && (d.y0 + 0.08).abs() < 1e-6,
            "{} {}",
            d.x0,
            d.y0
        );
        assert!((d.object_from_photo - p.r).abs().max() < 1e-9);
        assert!((d.centre - c).norm() < 1e-6);
    }
}

#[test]
fn dlt_refuses_coplanar_control() {
    let p = photo(Opk::new(0.0, 0.0, 0.0), Vector3::new(0.0, 0.0, 1500.0), 150.0);
    let pts = field(10, 0.0);
    let xy = observe(&p, &pts);
    assert!(matches!(dlt(&pts, &xy), Err(EstimateError::Degenerate(_))));
    assert!(matches!(
        dlt(&pts[..5], &xy[..5]),
        Err(EstimateError::TooFewPoints { needed: 6, .. })
    ));
}

#[test]
fn homography_resects_over_planar_control() {
    for (opk, c) in [
        (Opk::new(0.02, -0.03, 1.7), Vector3::new(30.0, -40.0, 1500.0)),
        (Opk::new(-0.5, 0.0, -2.0), Vector3::new(0.0, -900.0, 1200.0)),
    ] {
        let p = photo(opk, c, 150.0);
        let pts = field(6, 0.0);
        let xy = observe(&p, &pts);
        let (r, centre) = homography_resection(&pts, &xy, &p.io).unwrap();
        assert!((r - p.r).abs().max() < 1e-9, "{r}");
        assert!((centre - c).norm() < 1e-6);
    }
}

#[test]
fn vertical_similarity_is_exact_for_a_vertical_photo_of_flat_ground() {
    let p = photo(Opk::new(0.0, 0.0, 2.2), Vector3::new(100.0, 200.0, 1500.0), 150.0);
    let mut p = p;
    p.io = InteriorOrientation::new(150.0, 0.0, 0.0).unwrap();
    let pts = field(5, 0.0);
    let xy = observe(&p, &pts);
    let (r, c) = vertical_photo_similarity(&pts, &xy, &p.io).unwrap();
    assert!((r - p.r).abs().max() < 1e-12);
    assert!((c - p.c).norm() < 1e-9);
}

#[test]
fn two_ray_closed_form_and_n_rays_recover_the_point() {
    let a = photo(Opk::new(0.01, 0.02, 0.1), Vector3::new(0.0, 0.0, 1500.0), 150.0);
    let b = photo(Opk::new(-0.02, 0.01, 0.05), Vector3::new(900.0, 20.0, 1510.0), 150.0);
    let c = photo(Opk::new(0.0, -0.02, 1.6), Vector3::new(450.0, 800.0, 1490.0), 150.0);
    // Base along Y too: the exchanged form.
    let d = photo(Opk::new(0.0, 0.0, 1.57), Vector3::new(0.0, 900.0, 1500.0), 150.0);
    for x in field(8, 100.0) {
        fn obs<'a>(p: &'a Photo, x: &Vector3) -> RayObservation<'a> {
            RayObservation {
                io: &p.io,
                object_from_photo: &p.r,
                centre: p.c,
                xy: observe(p, &[*x])[0],
            }
        }
        let obs = |p| obs(p, &x);
        let (oa, ob, oc, od) = (obs(&a), obs(&b), obs(&c), obs(&d));
        assert!((intersect_two_rays(&oa, &ob).unwrap() - x).norm() < 1e-6);
        assert!((intersect_two_rays(&oa, &od).unwrap() - x).norm() < 1e-6);
        assert!((intersect_n_rays(&[oa, ob, oc]).unwrap() - x).norm() < 1e-6);
        let angle = intersection_angle(&x, &[a.c, b.c]);
        assert!(angle > 0.3 && angle < 0.9, "{angle}");
    }
}

#[test]
fn parallel_rays_are_refused() {
    let a = photo(Opk::new(0.0, 0.0, 0.0), Vector3::new(0.0, 0.0, 1500.0), 150.0);
    let b = photo(Opk::new(0.0, 0.0, 0.0), Vector3::new(0.0, 0.0, 1500.0 + 1e-9), 150.0);
    let xy = Vector2::new(10.0, 5.0);
    let oa = RayObservation {
        io: &a.io,
        object_from_photo: &a.r,
        centre: a.c,
        xy,
    };
    let ob = RayObservation {
        io: &b.io,
        object_from_photo: &b.r,
        centre: b.c,
        xy,
    };
    assert_eq!(intersect_n_rays(&[oa, ob]), Err(EstimateError::RaysParallel));
    assert_eq!(intersect_two_rays(&oa, &ob), Err(EstimateError::RaysParallel));
}

#[test]
fn relative_orientation_recovers_rotation_and_base_direction() {
    use colinear_geometry::estimate::relative_orientation;
    for (o1, c1, o2, c2) in [
        (
            Opk::new(0.01, 0.02, 0.1),
            Vector3::new(0.0, 0.0, 1500.0),
            Opk::new(-0.02, 0.01, 0.05),
            Vector3::new(900.0, 20.0, 1510.0),
        ),
        (
            Opk::new(0.1, -0.9, -2.5),
            Vector3::new(-900.0, 50.0, 700.0),
            Opk::new(-0.3, 0.6, 1.0),
            Vector3::new(500.0, -600.0, 800.0),
        ),
    ] {
        let (a, b) = (photo(o1, c1, 150.0), photo(o2, c2, 120.0));
        let pts = field(20, 150.0);
        let (xa, xb) = (observe(&a, &pts), observe(&b, &pts));
        let (r2, base) = relative_orientation(&a.io, &xa, &b.io, &xb).unwrap();
        // In photo 1's frame: R₂ = R₁ᵀ R₂(true), base ∝ R₁ᵀ (C₂ − C₁).
        let want_r = a.r.transpose() * b.r;
        let want_b = (a.r.transpose() * (c2 - c1)).normalize();
        assert!((r2 - want_r).abs().max() < 1e-8, "{r2}\n{want_r}");
        assert!((base - want_b).norm() < 1e-8, "{base} {want_b}");
    }
}

#[test]
fn similarity_3d_is_exact_and_refuses_collinear_points() {
    use colinear_geometry::estimate::similarity_3d;
    let r = Opk::new(0.3, -0.2, 1.1).matrix();
    let (s, t) = (2.5, Vector3::new(1.0e6, 5.0e6, 200.0));
    let from = field(6, 100.0);
    let to: Vec<Vector3> = from.iter().map(|x| r * x * s + t).collect();
    let (s2, r2, t2) = similarity_3d(&from, &to).unwrap();
    assert!((s2 - s).abs() < 1e-12 && (r2 - r).abs().max() < 1e-12 && (t2 - t).norm() < 1e-6);
    let line: Vec<Vector3> = (0..5).map(|i| Vector3::new(i as f64, 2.0 * i as f64, 0.0)).collect();
    assert!(similarity_3d(&line, &line).is_err());
}

#[test]
fn p3p_finds_the_true_orientation_among_its_solutions() {
    use colinear_geometry::estimate::{p3p, p3p_resection};
    for (opk, c) in [
        (Opk::new(0.02, -0.03, 1.7), Vector3::new(30.0, -40.0, 1500.0)),
        (Opk::new(0.1, -0.9, -2.5), Vector3::new(-900.0, 50.0, 700.0)),
        (Opk::new(-0.5, 0.0, -2.0), Vector3::new(0.0, -900.0, 1200.0)),
    ] {
        let p = photo(opk, c, 150.0);
        let pts = field(5, 120.0);
        let xy = observe(&p, &pts);
        let sols = p3p(&p.io, &[pts[0], pts[1], pts[2]], &[xy[0], xy[1], xy[2]]);
        assert!(!sols.is_empty() && sols.len() <= 4);
        assert!(
            sols.iter()
                .any(|(r, x)| (r - p.r).abs().max() < 1e-8 && (x - c).norm() < 1e-5),
            "{} solutions, none true",
            sols.len()
        );
        // Every solution reprojects the three points exactly.
        for (r, x) in &sols {
            for i in 0..3 {
                let q = project_with_matrix(&p.io, r, x, &pts[i]).unwrap();
                assert!((q - xy[i]).norm() < 1e-7);
            }
        }
        // A fourth (and fifth) point picks the true one.
        let (r, x) = p3p_resection(&p.io, &pts, &xy).unwrap();
        assert!((r - p.r).abs().max() < 1e-8 && (x - c).norm() < 1e-5);
    }
}

/// Runs `f` on a thread and fails the test if it has not returned within
/// 10 s (nalgebra's decompositions used to loop forever on NaN).
fn returns_in_time<T: Send + 'static>(what: String, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(std::time::Duration::from_secs(10))
        .unwrap_or_else(|_| panic!("{what}: no answer in 10 s"))
}

#[test]
fn every_estimator_returns_on_non_finite_input() {
    use colinear_geometry::estimate::{p3p_resection, relative_orientation, similarity_3d};
    let p = photo(Opk::new(0.02, -0.03, 0.4), Vector3::new(30.0, -20.0, 1500.0), 150.0);
    let pts = field(9, 40.0);
    let xy = observe(&p, &pts);
    for bad in [f64::NAN, f64::INFINITY, -1e308, 1e308] {
        for (which, at) in [("point", 0), ("point", 4), ("photo point", 2)] {
            let (mut q, mut u) = (pts.clone(), xy.clone());
            if which == "point" {
                q[at].y = bad;
            } else {
                u[at].x = bad;
            }
            let io = p.io;
            let what = format!("{which} {at} = {bad}");
            let (q2, u2) = (q.clone(), u.clone());
            let out = returns_in_time(what.clone(), move || {
                let finite = |r: &Result<(Matrix3, Vector3), EstimateError>| {
                    r.as_ref()
                        .map_or(true, |(r, c)| r.iter().chain(c.iter()).all(|v| v.is_finite()))
                };
                [
                    finite(&p3p_resection(&io, &q2, &u2)),
                    finite(&homography_resection(&q2, &u2, &io)),
                    finite(&vertical_photo_similarity(&q2, &u2, &io)),
                    dlt(&q2, &u2).is_err() || dlt(&q2, &u2).is_ok_and(|d| d.centre.iter().all(|v| v.is_finite())),
                    finite(&relative_orientation(&io, &u2, &io, &u2)),
                    similarity_3d(&q2, &q2)
                        .is_ok_and(|(s, r, t)| s.is_finite() && r.iter().chain(t.iter()).all(|v| v.is_finite()))
                        || similarity_3d(&q2, &q2).is_err(),
                ]
            });
            assert!(
                out.iter().all(|&ok| ok),
                "{what}: a result with a non-finite number ({out:?})"
            );
            let rays: Vec<(Vector3, Vector2<f64>)> = vec![(p.c, u[2]), (p.c + Vector3::new(400.0, 0.0, 0.0), u[3])];
            let (io, r) = (p.io, p.r);
            let res = returns_in_time(format!("{what}: intersection"), move || {
                let obs: Vec<RayObservation<'_>> = rays
                    .iter()
                    .map(|(c, xy)| RayObservation {
                        io: &io,
                        object_from_photo: &r,
                        centre: *c,
                        xy: *xy,
                    })
                    .collect();
                intersect_n_rays(&obs).map(|x| x.iter().all(|v| v.is_finite()))
            });
            assert!(res.unwrap_or(true), "{what}: intersection not finite");
        }
    }
}
