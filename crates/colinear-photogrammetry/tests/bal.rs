//! BAL bundle adjustment on a small synthetic problem: noise-free data from
//! a perturbed start returns to zero cost.
#![allow(clippy::unwrap_used)]

use colinear_geometry::bal::bal_project;
use colinear_geometry::Vector3;
use colinear_lsq::LinearSolver;
use colinear_photogrammetry::bal::{adjust_bal, bal_options};
use colinear_photogrammetry::synthetic::Rng;

#[test]
fn synthetic_bal_problem_converges_to_zero_cost_with_every_solver() {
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
                obs.push((c, q, uv.x, uv.y));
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
    for solver in [LinearSolver::DenseSchur, LinearSolver::SparseSchur] {
        let sol = adjust_bal(&start_c, &start_p, &obs, &bal_options(100, solver)).unwrap();
        assert!(sol.summary.initial_vtpv > 1.0);
        assert!(
            0.5 * sol.summary.vtpv < 1e-8,
            "{solver:?}: final cost {}",
            0.5 * sol.summary.vtpv
        );
    }
}
