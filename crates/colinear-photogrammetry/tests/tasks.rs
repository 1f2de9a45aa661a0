//! The chapter's tasks from nothing: resection, intersection, monoplotting.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use colinear_geometry::terrain::GridDtm;
use colinear_geometry::{project_with_matrix, InteriorOrientation, Opk, Rotation, RotationMatrix, Vector2, Vector3};
use colinear_lsq::Verdict;
use colinear_photogrammetry::synthetic::Rng;
use colinear_photogrammetry::tasks::{
    intersect, monoplot, resect, IntersectionRay, MonoplotSurface, ResectionOptions, TaskError,
};
use colinear_photogrammetry::ExteriorOrientation;

fn eo(opk: Opk, c: Vector3) -> ExteriorOrientation {
    ExteriorOrientation {
        centre_in_object: c,
        object_from_photo: RotationMatrix::new(opk.matrix()).unwrap(),
    }
}

fn io() -> InteriorOrientation {
    InteriorOrientation::new(152.0, 0.02, -0.01).unwrap()
}

fn ground(n: usize, relief: f64, seed: u64) -> Vec<Vector3> {
    let mut r = Rng::new(seed);
    (0..n)
        .map(|_| Vector3::new(r.range(-600.0, 600.0), r.range(-600.0, 600.0), r.range(-relief, relief)))
        .collect()
}

fn observe(
    io: &InteriorOrientation,
    e: &ExteriorOrientation,
    pts: &[Vector3],
    noise: f64,
    seed: u64,
) -> Vec<Vector2<f64>> {
    let mut r = Rng::new(seed);
    pts.iter()
        .map(|x| {
            project_with_matrix(io, e.object_from_photo.as_matrix(), &e.centre_in_object, x).unwrap()
                + Vector2::new(r.normal(), r.normal()) * noise
        })
        .collect()
}

#[test]
fn resection_from_three_points_is_exact_and_not_controllable() {
    let truth = eo(
        Opk::new(0.03, -0.02, 1.9),
        Vector3::new(1.0e6 + 120.0, 5.0e6 - 80.0, 1650.0),
    );
    let pts: Vec<Vector3> = ground(3, 50.0, 1)
        .iter()
        .map(|p| p + Vector3::new(1.0e6, 5.0e6, 0.0))
        .collect();
    let xy = observe(&io(), &truth, &pts, 0.0, 0);
    let r = resect(&io().into(), &pts, &xy, &ResectionOptions::default()).unwrap();
    assert_eq!(r.adjustment.check.verdict, Verdict::SolvableNotControllable);
    assert_eq!(
        (r.adjustment.summary.observations, r.adjustment.summary.unknowns),
        (6, 6)
    );
    assert!(
        (r.eo.centre_in_object - truth.centre_in_object).norm() < 1e-9 * 1e6,
        "{}",
        r.eo.centre_in_object - truth.centre_in_object
    );
    assert!(
        (r.eo.object_from_photo.as_matrix() - truth.object_from_photo.as_matrix())
            .abs()
            .max()
            < 1e-9
    );
}

#[test]
fn resection_with_noise_lies_within_its_covariance() {
    let truth = eo(Opk::new(0.6, -0.3, -2.4), Vector3::new(-900.0, 300.0, 900.0));
    let pts = ground(15, 80.0, 2);
    let xy = observe(&io(), &truth, &pts, 0.005, 3);
    let r = resect(&io().into(), &pts, &xy, &ResectionOptions::default()).unwrap();
    let a = &r.adjustment;
    assert_eq!(a.summary.redundancy, 30 - 6);
    let e = r.eo.centre_in_object - truth.centre_in_object;
    let c = a.photos[0].covariance.view((0, 0), (3, 3)).into_owned();
    let m = (e.transpose() * c.try_inverse().unwrap() * e)[(0, 0)];
    assert!(m < 16.3, "Mahalanobis² {m} beyond the 99.9 % quantile of χ²(3)");
}

#[test]
fn resection_with_interior_orientation_recovers_c_x0_y0() {
    let truth = eo(Opk::new(0.05, 0.04, 0.3), Vector3::new(50.0, -20.0, 1600.0));
    let pts = ground(10, 300.0, 4);
    let xy = observe(&io(), &truth, &pts, 0.0, 0);
    let mut nominal = io();
    nominal.c = 150.0;
    nominal.x0 = 0.0;
    nominal.y0 = 0.0;
    let r = resect(
        &nominal.into(),
        &pts,
        &xy,
        &ResectionOptions {
            estimate_io: true,
            ..Default::default()
        },
    )
    .unwrap();
    let adjusted = r.camera.interior().unwrap();
    assert!(
        (adjusted.c - 152.0).abs() < 1e-7 && (adjusted.x0 - 0.02).abs() < 1e-7 && (adjusted.y0 + 0.01).abs() < 1e-7,
        "{adjusted:?}"
    );
    assert_eq!(r.adjustment.summary.unknowns, 9);
    // Five points: 10 equations, 9 unknowns.
    let r5 = resect(
        &nominal.into(),
        &pts[..5],
        &xy[..5],
        &ResectionOptions {
            estimate_io: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(r5.adjustment.summary.redundancy, 1);
    let c5 = r5.camera.interior().unwrap().c;
    assert!((c5 - 152.0).abs() < 1e-6, "c = {c5}");
}

#[test]
fn resection_with_io_rejects_coplanar_control() {
    let truth = eo(Opk::new(0.05, 0.04, 0.3), Vector3::new(50.0, -20.0, 1600.0));
    let pts = ground(8, 0.0, 5);
    let xy = observe(&io(), &truth, &pts, 0.0, 0);
    let r = resect(
        &io().into(),
        &pts,
        &xy,
        &ResectionOptions {
            estimate_io: true,
            ..Default::default()
        },
    );
    assert!(matches!(r, Err(TaskError::CoplanarControl)));
    assert!(matches!(
        resect(&io().into(), &pts[..2], &xy[..2], &ResectionOptions::default()),
        Err(TaskError::TooFewPoints { needed: 3, .. })
    ));
}

fn rays(x: &Vector3, photos: &[ExteriorOrientation], noise: f64, seed: u64) -> Vec<IntersectionRay> {
    let mut r = Rng::new(seed);
    photos
        .iter()
        .map(|e| IntersectionRay {
            camera: io().into(),
            eo: *e,
            xy: project_with_matrix(&io(), e.object_from_photo.as_matrix(), &e.centre_in_object, x).unwrap()
                + Vector2::new(r.normal(), r.normal()) * noise,
            sigma: 0.005,
        })
        .collect()
}

#[test]
fn two_photo_intersection_matches_the_closed_form_without_noise() {
    let a = eo(Opk::new(0.01, 0.02, 0.1), Vector3::new(0.0, 0.0, 1500.0));
    let b = eo(Opk::new(-0.02, 0.01, 0.05), Vector3::new(900.0, 20.0, 1510.0));
    for x in ground(10, 60.0, 6) {
        let i = intersect(&rays(&x, &[a, b], 0.0, 0)).unwrap();
        assert_eq!(i.redundancy, 1);
        assert!(
            (i.approximation - x).norm() < 1e-6,
            "closed form {}",
            (i.approximation - x).norm()
        );
        assert!((i.point_in_object - x).norm() < 1e-8);
        assert!(!i.glancing);
    }
}

#[test]
fn n_ray_intersection_with_noise_lies_within_its_covariance() {
    let photos: Vec<ExteriorOrientation> = (0..6)
        .map(|k| {
            eo(
                Opk::new(0.01 * k as f64, -0.01, 0.2 * k as f64),
                Vector3::new(300.0 * (k as f64 - 2.5), 150.0 * (k % 2) as f64, 1500.0),
            )
        })
        .collect();
    let mut total = 0.0;
    let pts = ground(200, 50.0, 7);
    let pts: Vec<Vector3> = pts.into_iter().map(|p| p * 0.4).collect();
    for (k, x) in pts.iter().enumerate() {
        let i = intersect(&rays(x, &photos, 0.005, 100 + k as u64)).unwrap();
        assert_eq!(i.redundancy, 12 - 3);
        let e = i.point_in_object - x;
        // Against the a-priori covariance (σ0 = 1 by construction).
        let q = i.covariance / i.sigma0.unwrap().powi(2);
        total += (e.transpose() * q.try_inverse().unwrap() * e)[(0, 0)];
    }
    let mean = total / pts.len() as f64;
    assert!((mean - 3.0).abs() < 0.5, "mean Mahalanobis² {mean}");
}

#[test]
fn glancing_rays_are_flagged_and_parallel_rays_refused() {
    let a = eo(Opk::new(0.0, 0.0, 0.0), Vector3::new(0.0, 0.0, 1500.0));
    let b = eo(Opk::new(0.0, 0.0, 0.0), Vector3::new(40.0, 0.0, 1500.0));
    let i = intersect(&rays(&Vector3::new(10.0, 20.0, 0.0), &[a, b], 0.0, 0)).unwrap();
    assert!(i.glancing, "angle {}", i.angle.to_degrees());
    let c = eo(Opk::new(0.0, 0.0, 0.0), Vector3::new(0.0, 0.0, 1500.0));
    let r = rays(&Vector3::new(10.0, 20.0, 0.0), &[a, c], 0.0, 0);
    assert!(matches!(intersect(&r), Err(TaskError::Intersection(_))));
    assert!(matches!(intersect(&r[..1]), Err(TaskError::TooFewPoints { .. })));
    // A non-finite photo coordinate is bad input, not a parallel ray.
    let mut bad = rays(&Vector3::new(10.0, 20.0, 0.0), &[a, b], 0.0, 0);
    bad[1].xy.y = f64::NAN;
    match intersect(&bad) {
        Err(TaskError::BadValue {
            item: "ray", index: 1, ..
        }) => {}
        other => panic!("{other:?}"),
    }
}

#[test]
fn monoplot_at_a_height_and_on_terrain() {
    let e = eo(Opk::new(0.02, -0.03, 0.7), Vector3::new(500.0, 400.0, 1500.0));
    // A tilted plane Z = 100 + 0.05 X − 0.02 Y, on a 10 m grid: bilinear is exact.
    let (ncols, nrows, cell) = (120, 100, 10.0);
    let z = |x: f64, y: f64| 100.0 + 0.05 * x - 0.02 * y;
    let heights = (0..nrows)
        .flat_map(|i| (0..ncols).map(move |j| (i, j)))
        .map(|(i, j)| Some(z((j as f64 + 0.5) * cell, (nrows as f64 - i as f64 - 0.5) * cell)))
        .collect();
    let dtm = GridDtm {
        ncols,
        nrows,
        x_ll: 0.0,
        y_ll: 0.0,
        cell,
        heights,
    };
    let x = Vector3::new(620.0, 330.0, z(620.0, 330.0));
    let xy = project_with_matrix(&io(), e.object_from_photo.as_matrix(), &e.centre_in_object, &x).unwrap();
    let m = monoplot(&io().into(), &e, &xy, &MonoplotSurface::Terrain(&dtm, 0.1), 0.005, None).unwrap();
    assert!((m.point_in_object - x).norm() < 1e-3, "{}", m.point_in_object - x);
    assert!(m.iterations > 1);
    let h = monoplot(&io().into(), &e, &xy, &MonoplotSurface::Height(x.z), 0.005, None).unwrap();
    assert!((h.point_in_object - x).norm() < 1e-9);
    // Photo sigma only: planimetric sigma ≈ scale number × sigma.
    let scale = (1500.0 - x.z) / 152.0;
    let sx = h.covariance[(0, 0)].sqrt();
    assert!((sx / (scale * 0.005) - 1.0).abs() < 0.1, "σX {sx}");
    assert_eq!(h.covariance[(2, 2)], 0.0);
    // Off the terrain model: a clear error.
    let far = project_with_matrix(
        &io(),
        e.object_from_photo.as_matrix(),
        &e.centre_in_object,
        &Vector3::new(-500.0, 400.0, 100.0),
    )
    .unwrap();
    assert!(matches!(
        monoplot(
            &io().into(),
            &e,
            &far,
            &MonoplotSurface::Terrain(&dtm, 0.1),
            0.005,
            None
        ),
        Err(TaskError::OutsideTerrain { .. })
    ));
}

#[test]
fn batch_forms_equal_one_by_one() {
    use colinear_photogrammetry::tasks::{intersect_batch, resect_batch, ResectionInput};
    let photos: Vec<ExteriorOrientation> = (0..4)
        .map(|k| {
            eo(
                Opk::new(0.01 * k as f64, -0.01, 0.3 * k as f64),
                Vector3::new(400.0 * k as f64, 50.0 * k as f64, 1500.0),
            )
        })
        .collect();
    let pts = ground(30, 60.0, 8);
    let xys: Vec<Vec<Vector2<f64>>> = photos
        .iter()
        .enumerate()
        .map(|(k, e)| observe(&io(), e, &pts, 0.005, 50 + k as u64))
        .collect();
    let cam = io();
    let camera = cam.into();
    let inputs: Vec<ResectionInput<'_>> = xys
        .iter()
        .map(|xy| ResectionInput {
            camera: &camera,
            points: &pts,
            xy,
        })
        .collect();
    let batch = resect_batch(&inputs, &ResectionOptions::default());
    for (b, xy) in batch.iter().zip(&xys) {
        let one = resect(&cam.into(), &pts, xy, &ResectionOptions::default()).unwrap();
        assert_eq!(b.as_ref().unwrap().eo.centre_in_object, one.eo.centre_in_object);
    }
    let per_point: Vec<Vec<IntersectionRay>> = (0..pts.len())
        .map(|i| {
            photos
                .iter()
                .zip(&xys)
                .map(|(e, xy)| IntersectionRay {
                    camera: cam.into(),
                    eo: *e,
                    xy: xy[i],
                    sigma: 0.005,
                })
                .collect()
        })
        .collect();
    let batch = intersect_batch(&per_point);
    for (b, rays) in batch.iter().zip(&per_point) {
        let one = intersect(rays).unwrap();
        let b = b.as_ref().unwrap();
        assert_eq!(b.point_in_object, one.point_in_object);
        assert_eq!(b.verdict, Verdict::Controllable);
    }
}

/// The fixed-size resection against the general path: same orientation,
/// σ0, covariance (rotation order ω, φ, κ against the general centre-first
/// order), residuals and redundancy numbers — aerial, oblique convergent,
/// with lens distortion, and at 1e6 m coordinates.
#[test]
fn fixed_size_resection_equals_the_general_adjustment() {
    use colinear_geometry::BrownDistortion;
    use colinear_photogrammetry::tasks::resect_exterior;
    let mut distorted = io();
    distorted.distortion = BrownDistortion {
        k1: 2e-8,
        k2: -1e-13,
        k3: 0.0,
        p1: 1e-7,
        p2: -2e-7,
        b1: 2e-4,
        b2: -1e-4,
        aspect: 3e-4,
    };
    let cases = [
        (
            io(),
            eo(
                Opk::new(0.02, -0.03, 1.2),
                Vector3::new(1.0e6 + 30.0, 5.0e6 - 20.0, 1600.0),
            ),
            true,
            20,
        ),
        (
            io(),
            eo(Opk::new(0.6, -0.3, -2.4), Vector3::new(-900.0, 300.0, 900.0)),
            false,
            12,
        ),
        (
            distorted,
            eo(Opk::new(-0.1, 0.15, 0.4), Vector3::new(50.0, -40.0, 1500.0)),
            false,
            50,
        ),
    ];
    for (k, (cam, truth, far, n)) in cases.into_iter().enumerate() {
        let offset = if far {
            Vector3::new(1.0e6, 5.0e6, 0.0)
        } else {
            Vector3::zeros()
        };
        let pts: Vec<Vector3> = ground(n, 80.0, 10 + k as u64).iter().map(|p| p + offset).collect();
        let xy = observe(&cam, &truth, &pts, 0.005, 20 + k as u64);
        let fast = resect_exterior(&cam, &pts, &xy, 0.005).unwrap();
        let general = resect(&cam.into(), &pts, &xy, &ResectionOptions::default()).unwrap();
        let a = &general.adjustment;
        assert!(
            (fast.eo.centre_in_object - general.eo.centre_in_object).norm() < 1e-7,
            "case {k}: {}",
            fast.eo.centre_in_object - general.eo.centre_in_object
        );
        let dr = (fast.eo.object_from_photo.as_matrix() - general.eo.object_from_photo.as_matrix())
            .abs()
            .max();
        assert!(dr < 1e-10, "case {k}: rotation differs by {dr}");
        let (s_fast, s_gen) = (fast.sigma0.unwrap(), a.summary.sigma0.unwrap());
        assert!(
            (s_fast - s_gen).abs() < 1e-7 * s_gen,
            "case {k}: sigma0 {s_fast} vs {s_gen}"
        );
        assert_eq!(fast.redundancy, a.summary.redundancy);
        // General order: X0, Y0, Z0, ω, φ, κ.
        let perm = [3, 4, 5, 0, 1, 2];
        let cg = &a.photos[0].covariance;
        for i in 0..6 {
            for j in 0..6 {
                let (x, y) = (fast.covariance[(perm[i], perm[j])], cg[(i, j)]);
                let scale = (cg[(i, i)] * cg[(j, j)]).sqrt();
                assert!(
                    (x - y).abs() < 1e-6 * scale,
                    "case {k}: covariance ({i},{j}) {x} vs {y}"
                );
            }
        }
        for (o, (v, r)) in a
            .observations
            .iter()
            .zip(fast.residuals.iter().zip(&fast.redundancy_numbers))
        {
            assert!((o.v - v).norm() < 1e-8, "case {k}: residual {} vs {}", o.v, v);
            assert!((o.redundancy[0] - r[0]).abs() < 1e-8 && (o.redundancy[1] - r[1]).abs() < 1e-8);
        }
    }
}

/// Every count of points from the minimum up, so that every filling of the
/// last block of four (the padding lanes carry weight 0) is exercised:
/// the same solution, σ0 and redundancy numbers as the general path (to
/// 1e-7 here: with so few points the redundancy numbers move by 1e-8 within
/// the last step both paths accept).
#[test]
fn fixed_size_resection_is_right_for_every_block_filling() {
    use colinear_photogrammetry::tasks::resect_exterior;
    let truth = eo(Opk::new(0.03, -0.02, 0.8), Vector3::new(40.0, -25.0, 1500.0));
    for n in 3..=9 {
        let pts = ground(n, 60.0, 40 + n as u64);
        let xy = observe(&io(), &truth, &pts, 0.005, 50 + n as u64);
        let fast = resect_exterior(&io(), &pts, &xy, 0.005).unwrap();
        let general = resect(&io().into(), &pts, &xy, &ResectionOptions::default()).unwrap();
        let a = &general.adjustment;
        assert!(
            (fast.eo.centre_in_object - general.eo.centre_in_object).norm() < 1e-6,
            "n {n}: {}",
            fast.eo.centre_in_object - general.eo.centre_in_object
        );
        assert_eq!(fast.redundancy, 2 * n as i64 - 6);
        assert_eq!(fast.residuals.len(), n);
        match (fast.sigma0, a.summary.sigma0) {
            (Some(f), Some(g)) => assert!((f - g).abs() < 1e-6 * g, "n {n}: sigma0 {f} vs {g}"),
            (None, None) => assert_eq!(n, 3),
            other => panic!("n {n}: {other:?}"),
        }
        let sum: f64 = fast.redundancy_numbers.iter().map(|r| r[0] + r[1]).sum();
        assert!((sum - fast.redundancy as f64).abs() < 1e-8, "n {n}: Σr {sum}");
        for (o, r) in a.observations.iter().zip(&fast.redundancy_numbers) {
            assert!(
                (o.redundancy[0] - r[0]).abs() < 1e-7 && (o.redundancy[1] - r[1]).abs() < 1e-7,
                "n {n}: general {:?} vs fast {r:?}; general Σ {}",
                o.redundancy,
                a.observations
                    .iter()
                    .map(|o| o.redundancy[0] + o.redundancy[1])
                    .sum::<f64>()
            );
        }
    }
}

/// Arbitrary control — any scale, wild photo coordinates, repeated and
/// coplanar points, with and without distortion — gives either an error or
/// a result whose every number is finite: never a panic, never a NaN.
#[test]
fn fixed_size_resection_on_arbitrary_input_errs_or_is_finite() {
    use colinear_geometry::BrownDistortion;
    use colinear_photogrammetry::tasks::resect_exterior;
    let mut rng = Rng::new(2026);
    let (mut ok, mut err) = (0, 0);
    for case in 0..600 {
        let n = 3 + (rng.uniform() * 14.0) as usize;
        let scale = 10f64.powf(rng.range(-3.0, 7.0));
        let mut cam = io();
        if case % 2 == 1 {
            cam.distortion = BrownDistortion {
                k1: rng.range(-1e-6, 1e-6),
                p1: rng.range(-1e-5, 1e-5),
                ..Default::default()
            };
        }
        let pts: Vec<Vector3> = (0..n)
            .map(|i| match case % 5 {
                0 => Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), 0.0) * scale,
                1 if i > 2 => Vector3::new(1.0, 2.0, 3.0) * scale,
                _ => Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)) * scale,
            })
            .collect();
        let xy: Vec<Vector2<f64>> = (0..n)
            .map(|_| Vector2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)) * 10f64.powf(rng.range(-2.0, 3.0)))
            .collect();
        match resect_exterior(&cam, &pts, &xy, 0.005) {
            Ok(r) => {
                ok += 1;
                let numbers =
                    r.eo.centre_in_object
                        .iter()
                        .chain(r.opk.iter())
                        .chain(r.covariance.iter())
                        .chain(r.sigma0.iter())
                        .copied()
                        .chain(r.residuals.iter().flat_map(|v| [v.x, v.y]))
                        .chain(r.redundancy_numbers.iter().flatten().copied())
                        .chain(r.w.iter().flatten().flatten().copied())
                        .collect::<Vec<f64>>();
                assert!(numbers.iter().all(|v| v.is_finite()), "case {case}: {r:?}");
            }
            Err(_) => err += 1,
        }
    }
    // Both answers occur (here 248 results, 352 errors).
    assert!(ok > 0 && err > 0, "{ok} results, {err} errors");
}

#[test]
fn fixed_size_resection_refuses_what_it_cannot_solve() {
    use colinear_photogrammetry::tasks::resect_exterior;
    let truth = eo(Opk::new(0.02, -0.03, 1.2), Vector3::new(30.0, -20.0, 1600.0));
    let pts = ground(8, 50.0, 3);
    let xy = observe(&io(), &truth, &pts, 0.005, 4);
    assert!(matches!(
        resect_exterior(&io(), &pts[..2], &xy[..2], 0.005),
        Err(TaskError::TooFewPoints { got: 2, needed: 3 })
    ));
    assert!(resect_exterior(&io(), &pts, &xy, 0.0).is_err());
    let mut bad = xy.clone();
    bad[3].x = f64::NAN;
    let e = resect_exterior(&io(), &pts, &bad, 0.005).unwrap_err().to_string();
    assert!(e.contains("point 3"), "{e}");
    // All control on one line: no orientation, an error (never a result).
    let line: Vec<Vector3> = (0..8)
        .map(|i| Vector3::new(100.0 * i as f64, 50.0 * i as f64, 0.0))
        .collect();
    let xy_line = observe(&io(), &truth, &line, 0.0, 5);
    assert!(resect_exterior(&io(), &line, &xy_line, 0.005).is_err());
}

/// The fixed-size intersection against the general engine: same point,
/// covariance, σ0 and residuals, for 2 and 5 rays, with lens distortion,
/// at 1e6 m.
#[test]
fn fixed_size_intersection_equals_the_general_adjustment() {
    use colinear_geometry::BrownDistortion;
    use colinear_photogrammetry::tasks::intersect_general;
    let off = Vector3::new(1.0e6, 5.0e6, 0.0);
    let photos: Vec<ExteriorOrientation> = (0..5)
        .map(|k| {
            eo(
                Opk::new(0.02 * k as f64, -0.01, 0.3 * k as f64),
                off + Vector3::new(300.0 * (k as f64 - 2.0), 120.0 * (k % 2) as f64, 1500.0),
            )
        })
        .collect();
    for (k, x) in ground(30, 50.0, 8).iter().enumerate() {
        let x = x * 0.3 + off;
        let mut rs = rays(
            &x,
            if k % 2 == 0 { &photos[..2] } else { &photos },
            0.005,
            300 + k as u64,
        );
        if k % 3 == 0 {
            for r in &mut rs {
                let mut io = *r.camera.interior().unwrap();
                io.distortion = BrownDistortion {
                    k1: 2e-8,
                    k2: 0.0,
                    k3: 0.0,
                    p1: 1e-7,
                    p2: 0.0,
                    b1: 0.0,
                    b2: 2e-4,
                    aspect: -1e-4,
                };
                r.camera = io.into();
            }
        }
        let fast = intersect(&rs).unwrap();
        let general = intersect_general(&rs).unwrap();
        assert!(
            (fast.point_in_object - general.point_in_object).norm() < 1e-7,
            "point {k}"
        );
        assert_eq!(fast.redundancy, general.redundancy);
        match (fast.sigma0, general.sigma0) {
            (Some(a), Some(b)) => assert!((a - b).abs() < 1e-6 * b, "point {k}: sigma0 {a} vs {b}"),
            (a, b) => panic!("point {k}: sigma0 {a:?} vs {b:?}"),
        }
        let d = (fast.covariance - general.covariance).abs().max();
        assert!(
            d < 1e-6 * general.covariance.abs().max(),
            "point {k}: covariance differs by {d}"
        );
        for (a, b) in fast.residuals.iter().zip(&general.residuals) {
            assert!((a - b).norm() < 1e-8, "point {k}: residual {a} vs {b}");
        }
    }
}

/// #13: `colinear.resect` hung on NaN photo coordinates (nalgebra's Schur
/// form in P3P never converged) or named a degenerate configuration. Every
/// path — exterior only, with interior orientation, any rotation — refuses
/// non-finite input first and names the row.
#[test]
fn resection_refuses_non_finite_input_on_every_path_naming_the_row() {
    use colinear_photogrammetry::adjust::AdjustedRotation;
    let e = eo(Opk::new(0.02, -0.01, 0.3), Vector3::new(20.0, -30.0, 1500.0));
    let pts = ground(8, 60.0, 3);
    let xy = observe(&io(), &e, &pts, 0.0, 4);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for row in [0, 5] {
            for in_xy in [true, false] {
                let (mut p, mut q) = (pts.clone(), xy.clone());
                if in_xy {
                    q[row].y = bad;
                } else {
                    p[row].z = bad;
                }
                for (estimate_io, rotation) in [
                    (false, AdjustedRotation::Opk),
                    (false, AdjustedRotation::Pok),
                    (false, AdjustedRotation::Quaternion),
                    (true, AdjustedRotation::Opk),
                ] {
                    let opts = ResectionOptions {
                        estimate_io,
                        rotation,
                        ..ResectionOptions::default()
                    };
                    match resect(&io().into(), &p, &q, &opts) {
                        Err(TaskError::BadValue {
                            item: "point", index, ..
                        }) if index == row => {}
                        Err(other) => panic!("{bad} in row {row}: {other}"),
                        Ok(_) => panic!("{bad} in row {row}: a resection"),
                    }
                }
            }
        }
    }
    // All NaN: the case of the issue.
    let nan = vec![Vector2::new(f64::NAN, f64::NAN); 8];
    assert!(matches!(
        resect(&io().into(), &pts, &nan, &ResectionOptions::default()),
        Err(TaskError::BadValue { index: 0, .. })
    ));
}
