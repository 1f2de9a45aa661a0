//! BAL bundle adjustment: noise-free synthetic data from a perturbed start
//! returns to zero cost with every solver; noisy data reaches the dense
//! reference's minimum with every solver, whatever the thread count; the
//! real Ladybug-49 problem ends at Ceres' cost or lower.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use colinear_geometry::bal::bal_project;
use colinear_geometry::Vector3;
use colinear_lsq::LinearSolver;
use colinear_photogrammetry::bal::{adjust_bal, bal_options, BehindCamera};
use colinear_photogrammetry::synthetic::Rng;

type Bal = (Vec<[f64; 9]>, Vec<[f64; 3]>, Vec<(usize, usize, f64, f64)>);

/// Six cameras on an arc, 80 points, uniform pixel noise ±`noise`,
/// perturbed start.
fn synthetic(noise: f64) -> Bal {
    synthetic_with(noise, 5, false)
}

/// As [`synthetic`], with seed, and Gaussian noise of σ = `noise` if asked.
fn synthetic_with(noise: f64, seed: u64, gaussian: bool) -> Bal {
    let mut rng = Rng::new(seed);
    let cams: Vec<[f64; 9]> = (0..6)
        .map(|k| {
            let a = 0.3 * k as f64;
            // Cameras on an arc looking at the origin (−z towards it).
            [0.0, a, 0.0, 0.0, 0.0, -10.0, 500.0, 0.01, -0.001]
        })
        .collect();
    let pts: Vec<[f64; 3]> = (0..80)
        .map(|_| [rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(-2.0, 2.0)])
        .collect();
    let mut obs = Vec::new();
    for (c, cam) in cams.iter().enumerate() {
        for (q, p) in pts.iter().enumerate() {
            let (uv, behind) = bal_project(cam, &Vector3::from(*p), None).unwrap();
            if !behind {
                let (du, dv) = if gaussian {
                    (rng.normal(), rng.normal())
                } else {
                    (rng.range(-1.0, 1.0), rng.range(-1.0, 1.0))
                };
                obs.push((c, q, uv.x + noise * du, uv.y + noise * dv));
            }
        }
    }
    let start_c: Vec<[f64; 9]> = cams
        .iter()
        .map(|c| {
            let mut c = *c;
            for v in c.iter_mut().take(6) {
                *v += rng.range(-0.01, 0.01);
            }
            c[6] *= 1.01;
            c
        })
        .collect();
    let start_p: Vec<[f64; 3]> = pts
        .iter()
        .map(|p| [p[0] + rng.range(-0.05, 0.05), p[1], p[2] + rng.range(-0.05, 0.05)])
        .collect();
    (start_c, start_p, obs)
}

#[test]
fn synthetic_bal_problem_converges_to_zero_cost_with_every_solver() {
    let (start_c, start_p, obs) = synthetic(0.0);
    for solver in [
        LinearSolver::DenseSchur,
        LinearSolver::SparseSchur,
        LinearSolver::Iterative,
        LinearSolver::DenseNormal,
    ] {
        let sol = adjust_bal(&start_c, &start_p, &obs, BehindCamera::Keep, &bal_options(100, solver)).unwrap();
        assert_eq!(sol.summary.linear_solver, solver);
        assert!(sol.summary.initial_vtpv > 1.0);
        assert!(
            0.5 * sol.summary.vtpv < 1e-8,
            "{solver:?}: final cost {}",
            0.5 * sol.summary.vtpv
        );
    }
}

#[test]
fn every_solver_reaches_the_reference_minimum_on_any_thread_count() {
    let (c, p, obs) = synthetic(0.5);
    let opts = bal_options(200, LinearSolver::Auto);
    let reference = bal_options(200, LinearSolver::DenseNormal);
    let general = adjust_bal(&c, &p, &obs, BehindCamera::Keep, &reference)
        .unwrap()
        .summary
        .vtpv;
    for solver in [LinearSolver::SparseSchur, LinearSolver::Iterative] {
        let v = adjust_bal(&c, &p, &obs, BehindCamera::Keep, &bal_options(200, solver))
            .unwrap()
            .summary
            .vtpv;
        assert!(
            (v - general).abs() <= 1e-6 * general,
            "{solver:?} {v} vs reference {general}"
        );
    }
    let mut costs = Vec::new();
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let sol = pool
            .install(|| adjust_bal(&c, &p, &obs, BehindCamera::Keep, &opts))
            .unwrap();
        assert!(sol.summary.termination.converged(), "{:?}", sol.summary.termination);
        costs.push(sol.summary.vtpv);
        // σ0 of unit-variance-free data: uniform noise ±0.5 px has σ = 0.29.
        let s0 = sol.summary.sigma0.unwrap();
        assert!((0.2..0.4).contains(&s0), "sigma0 {s0}");
    }
    for v in &costs {
        assert!((v - general).abs() <= 1e-6 * general, "{v} vs reference {general}");
        // Sums run over a fixed partition, whatever the threads.
        assert_eq!(v.to_bits(), costs[0].to_bits(), "thread count changed the result");
    }
    // The same thread count gives the same bits.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let again = pool
        .install(|| adjust_bal(&c, &p, &obs, BehindCamera::Keep, &opts))
        .unwrap();
    assert_eq!(again.summary.vtpv, costs[1]);
}

#[test]
fn observations_behind_the_camera_are_kept_or_dropped_as_asked() {
    let (c, p, mut obs) = synthetic(0.0);
    let behind = [0.1, 0.2, 30.0]; // P.z = 20 > 0 for camera 0
    let mut pts = p.clone();
    pts.push(behind);
    let q = pts.len() - 1;
    let (uv, b) = bal_project(&c[0], &Vector3::from(behind), None).unwrap();
    assert!(b);
    obs.push((0, q, uv.x, uv.y));
    let opts = bal_options(50, LinearSolver::Auto);
    let kept = adjust_bal(&c, &pts, &obs, BehindCamera::Keep, &opts).unwrap();
    assert_eq!((kept.behind_at_start, kept.dropped), (1, 0));
    assert_eq!(kept.summary.observations, 2 * obs.len());
    let dropped = adjust_bal(&c, &pts, &obs, BehindCamera::Drop, &opts).unwrap();
    assert_eq!((dropped.behind_at_start, dropped.dropped), (1, 1));
    assert_eq!(dropped.summary.observations, 2 * (obs.len() - 1));
}

/// Ceres 2.x (SPARSE_SCHUR and DENSE_SCHUR, default options, 2 threads) on
/// this file, measured by bench/bal.sh: 31 iterations, final cost
/// 1.334431840e4 from 8.509124607e5.
#[test]
fn ladybug_49_reaches_ceres_final_cost() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../testdata/reference/bal/problem-49-7776-pre.txt");
    let Ok(p) = colinear_formats_free_reader(&path) else {
        panic!("{} is missing (testdata/reference, see its SOURCES.md)", path.display());
    };
    let sol = adjust_bal(
        &p.0,
        &p.1,
        &p.2,
        BehindCamera::Keep,
        &bal_options(100, LinearSolver::Auto),
    )
    .unwrap();
    let s = &sol.summary;
    assert!(
        (0.5 * s.initial_vtpv - 8.509124607e5).abs() < 1e-3,
        "{}",
        0.5 * s.initial_vtpv
    );
    assert!(
        0.5 * s.vtpv <= 1.334431840e4 * (1.0 + 1e-6),
        "final cost {}",
        0.5 * s.vtpv
    );
    assert!(s.iterations.len() <= 40, "{} iterations", s.iterations.len());
    assert!(s.termination.converged());
}

/// A minimal BAL text reader for the test (the formats crate is above
/// this one in the layering).
fn colinear_formats_free_reader(path: &std::path::Path) -> std::io::Result<Bal> {
    let text = std::fs::read_to_string(path)?;
    let mut t = text.split_ascii_whitespace();
    let mut n = || t.next().unwrap_or("0");
    let (nc, np, no): (usize, usize, usize) = (n().parse().unwrap(), n().parse().unwrap(), n().parse().unwrap());
    let obs: Vec<_> = (0..no)
        .map(|_| {
            let (c, q) = (n().parse().unwrap(), n().parse().unwrap());
            (c, q, n().parse().unwrap(), n().parse().unwrap())
        })
        .collect();
    let cams = (0..nc).map(|_| std::array::from_fn(|_| n().parse().unwrap())).collect();
    let pts = (0..np).map(|_| std::array::from_fn(|_| n().parse().unwrap())).collect();
    Ok((cams, pts, obs))
}

/// σ0 counts BAL's seven gauge freedoms into the redundancy: over 40
/// problems with Gaussian pixel noise of σ = 1, E[σ0²] = 1.
#[test]
fn sigma0_is_unbiased_over_many_synthetic_bal_problems() {
    let trials = 40;
    let mut sum = 0.0;
    let mut r = 0;
    for seed in 0..trials {
        let (c, p, obs) = synthetic_with(1.0, 100 + seed, true);
        let sol = adjust_bal(&c, &p, &obs, BehindCamera::Keep, &bal_options(100, LinearSolver::Auto)).unwrap();
        assert!(sol.summary.termination.converged());
        sum += sol.summary.sigma0.unwrap().powi(2);
        r = sol.summary.redundancy;
    }
    let mean = sum / trials as f64;
    let se = (2.0 / r as f64).sqrt() / (trials as f64).sqrt();
    assert!(
        (mean - 1.0).abs() < 4.0 * se,
        "mean sigma0² {mean}, standard error {se}"
    );
}

/// The cofactor blocks equal the dense reference's covariance with the same
/// minimal-constraint datum held fixed, from the test's own residual.
#[test]
fn bal_covariance_equals_the_dense_reference_in_the_same_datum() {
    use colinear_lsq::{solve, Manifold, Problem};
    use colinear_photogrammetry::bal::{bal_covariance, bal_datum};
    let (c, p, obs) = synthetic(0.5);
    let sol = adjust_bal(&c, &p, &obs, BehindCamera::Keep, &bal_options(100, LinearSolver::Auto)).unwrap();
    let cov = bal_covariance(&sol.cameras, &sol.points, &obs, BehindCamera::Keep, None).unwrap();
    let datum = bal_datum(&sol.cameras).unwrap();
    assert_eq!(cov.datum, datum);
    assert_eq!(&datum[..6], &[(0, 0), (0, 1), (0, 2), (0, 3), (0, 4), (0, 5)]);
    // The general engine at the same values, the same parameters held.
    let mut prob = Problem::new();
    let cams: Vec<_> = sol
        .cameras
        .iter()
        .enumerate()
        .map(|(j, v)| {
            let fixed = (0..9).map(|k| datum.contains(&(j, k))).collect();
            prob.add_block(v, Manifold::Euclidean { fixed }, false)
        })
        .collect();
    let pts: Vec<_> = sol
        .points
        .iter()
        .map(|x| prob.add_block(x, Manifold::euclidean(3), true))
        .collect();
    for &(j, q, u, v) in &obs {
        prob.add_residual(
            Box::new(GeneralBalCost { uv: [u, v] }),
            &[cams[j], pts[q]],
            colinear_lsq::Weight::Identity,
        );
    }
    let opts = colinear_lsq::Options {
        max_iterations: 0,
        linear_solver: LinearSolver::DenseNormal,
        ..colinear_lsq::Options::default()
    };
    let general = solve(&mut prob, &opts).unwrap().cofactors.unwrap();
    for j in 2..sol.cameras.len() {
        let g = general.block(cams[j]);
        let scale = g.amax();
        for r in 0..9 {
            for s in 0..9 {
                assert!(
                    (cov.cameras[j][(r, s)] - g[(r, s)]).abs() < 1e-6 * scale,
                    "camera {j} ({r},{s})"
                );
            }
        }
    }
    for (i, &b) in pts.iter().enumerate() {
        let g = general.block(b);
        let scale = g.amax();
        for r in 0..3 {
            for s in 0..3 {
                assert!(
                    (cov.points[i].unwrap()[(r, s)] - g[(r, s)]).abs() < 1e-6 * scale,
                    "point {i}"
                );
            }
        }
    }
}

/// The BAL residual for the general engine (the test's own, so that the
/// comparison does not share code with the path under test).
struct GeneralBalCost {
    uv: [f64; 2],
}

impl colinear_lsq::CostFunction for GeneralBalCost {
    fn num_residuals(&self) -> usize {
        2
    }
    fn evaluate(
        &self,
        blocks: &[colinear_lsq::BlockValues<'_>],
        residuals: &mut [f64],
        jacobians: &mut [Option<&mut [f64]>],
    ) -> Result<(), colinear_lsq::EvaluationError> {
        let cam: [f64; 9] = blocks[0].values.try_into()?;
        let q = blocks[1].values;
        let point = Vector3::new(q[0], q[1], q[2]);
        let mut j = colinear_geometry::bal::BalJacobians {
            d_uv_d_camera: nalgebra::SMatrix::zeros(),
            d_uv_d_point: nalgebra::SMatrix::zeros(),
        };
        let (uv, _) = bal_project(&cam, &point, Some(&mut j))?;
        residuals[0] = uv.x - self.uv[0];
        residuals[1] = uv.y - self.uv[1];
        if let Some(m) = jacobians[0].as_deref_mut() {
            for (r, row) in m.chunks_mut(9).enumerate() {
                for (k, v) in row.iter_mut().enumerate() {
                    *v = j.d_uv_d_camera[(r, k)];
                }
            }
        }
        if let Some(m) = jacobians[1].as_deref_mut() {
            for (r, row) in m.chunks_mut(3).enumerate() {
                for (k, v) in row.iter_mut().enumerate() {
                    *v = j.d_uv_d_point[(r, k)];
                }
            }
        }
        Ok(())
    }
}

/// Fuzzing found it: a translation of 9e40 gives finite residuals whose
/// cost is finite but whose vᵀPv (twice the cost) is not. An error, never a
/// result with an infinite cost.
#[test]
fn a_cost_that_overflows_is_an_error_not_a_result() {
    let cams = vec![[0.0, 1.5, 0.0, 0.0, 8.9e40, 0.0, 2.0, -88.9, 61.8]];
    let pts = vec![[0.0, 3.0, -51.6]];
    let obs = vec![(0, 0, 1.5, -2.8), (0, 0, 2.0, 0.0)];
    for solver in [
        LinearSolver::DenseSchur,
        LinearSolver::SparseSchur,
        LinearSolver::Iterative,
        LinearSolver::DenseNormal,
    ] {
        match adjust_bal(&cams, &pts, &obs, BehindCamera::Keep, &bal_options(5, solver)) {
            Ok(sol) => {
                assert!(sol.summary.vtpv.is_finite() && sol.summary.initial_vtpv.is_finite());
            }
            Err(e) => assert!(!e.to_string().is_empty()),
        }
    }
}
