//! BAL bundle adjustment: noise-free synthetic data from a perturbed start
//! returns to zero cost on every path and solver; noisy data reaches the
//! same minimum on the fixed-size and the general path, whatever the
//! thread count; the real Ladybug-49 problem ends at Ceres' cost or lower.
#![allow(clippy::unwrap_used)]

use colinear_geometry::bal::bal_project;
use colinear_geometry::Vector3;
use colinear_lsq::LinearSolver;
use colinear_photogrammetry::bal::{adjust_bal, adjust_bal_general, bal_options, BehindCamera};
use colinear_photogrammetry::synthetic::Rng;

type Bal = (Vec<[f64; 9]>, Vec<[f64; 3]>, Vec<(usize, usize, f64, f64)>);

/// Six cameras on an arc, 80 points, pixel noise `noise`, perturbed start.
fn synthetic(noise: f64) -> Bal {
    let mut rng = Rng::new(5);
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
                obs.push((
                    c,
                    q,
                    uv.x + noise * rng.range(-1.0, 1.0),
                    uv.y + noise * rng.range(-1.0, 1.0),
                ));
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
    ] {
        let sol = adjust_bal(&start_c, &start_p, &obs, BehindCamera::Keep, &bal_options(100, solver)).unwrap();
        assert!(sol.summary.initial_vtpv > 1.0);
        assert!(
            0.5 * sol.summary.vtpv < 1e-8,
            "{solver:?}: final cost {}",
            0.5 * sol.summary.vtpv
        );
    }
    for solver in [LinearSolver::DenseSchur, LinearSolver::SparseSchur] {
        let sol = adjust_bal_general(&start_c, &start_p, &obs, &bal_options(100, solver)).unwrap();
        assert!(0.5 * sol.summary.vtpv < 1e-8, "general {solver:?}");
    }
}

#[test]
fn fixed_and_general_paths_reach_the_same_minimum_on_any_thread_count() {
    let (c, p, obs) = synthetic(0.5);
    let opts = bal_options(200, LinearSolver::Auto);
    let general = adjust_bal_general(&c, &p, &obs, &opts).unwrap().summary.vtpv;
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
        assert!((v - general).abs() <= 1e-6 * general, "fixed {v} vs general {general}");
        assert_eq!(*v, costs[0], "thread count changed the result");
    }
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
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/bal/problem-49-7776-pre.txt");
    let Ok(p) = colinear_formats_free_reader(&path) else {
        panic!("{} is missing: ../shared must sit beside the project", path.display());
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
