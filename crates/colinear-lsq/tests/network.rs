//! The engine on a problem that knows no cameras: a planar range-and-bearing
//! network (stations x, y, θ reduced; points x, y eliminated). Checks the
//! Schur path against the dense golden reference, exact counts, and sigma0
//! and covariances against Monte-Carlo scatter.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use colinear_lsq::{solve, BlockId, CostFunction, LinearSolver, Manifold, Options, Problem};
use nalgebra::{DMatrix, DVector};

/// Range and bearing from a station (x, y, θ) to a point (x, y).
struct RangeBearing {
    range: f64,
    bearing: f64,
}

impl CostFunction for RangeBearing {
    fn num_residuals(&self) -> usize {
        2
    }
    fn evaluate(
        &self,
        p: &[&[f64]],
        r: &mut [f64],
        j: &mut [Option<&mut DMatrix<f64>>],
    ) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        let (s, q) = (p[0], p[1]);
        let (dx, dy) = (q[0] - s[0], q[1] - s[1]);
        let d2 = dx * dx + dy * dy;
        let d = d2.sqrt();
        r[0] = d - self.range;
        let mut b = dy.atan2(dx) - s[2] - self.bearing;
        b = (b + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
        r[1] = b;
        if let Some(js) = j[0].as_deref_mut() {
            *js = DMatrix::from_row_slice(2, 3, &[-dx / d, -dy / d, 0.0, dy / d2, -dx / d2, -1.0]);
        }
        if let Some(jq) = j[1].as_deref_mut() {
            *jq = DMatrix::from_row_slice(2, 2, &[dx / d, dy / d, -dy / d2, dx / d2]);
        }
        Ok(())
    }
}

struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

const SIGMA_RANGE: f64 = 0.01;
const SIGMA_BEARING: f64 = 1e-4;

struct Truth {
    stations: Vec<[f64; 3]>,
    points: Vec<[f64; 2]>,
}

fn truth() -> Truth {
    let stations = vec![
        [0.0, 0.0, 0.1],
        [100.0, 5.0, -0.3],
        [50.0, 90.0, 1.2],
        [-20.0, 60.0, 2.0],
    ];
    let mut points = Vec::new();
    for i in 0..5 {
        for k in 0..4 {
            points.push([-10.0 + 25.0 * i as f64, 10.0 + 20.0 * k as f64]);
        }
    }
    Truth { stations, points }
}

/// Station 0 fixed, station 1's position observed by a prior: a datum.
fn problem(t: &Truth, rng: &mut Lcg, noise: f64) -> (Problem, Vec<BlockId>, Vec<BlockId>) {
    let mut p = Problem::new();
    let st: Vec<BlockId> = t
        .stations
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let fixed = if i == 0 { vec![true; 3] } else { vec![false; 3] };
            let approx = if i == 0 {
                s.to_vec()
            } else {
                vec![s[0] + 0.5, s[1] - 0.3, s[2] + 0.01]
            };
            p.add_block(approx, Manifold::Euclidean { fixed }, false)
        })
        .collect();
    let pts: Vec<BlockId> = t
        .points
        .iter()
        .map(|q| p.add_block(vec![q[0] + 0.4, q[1] - 0.2], Manifold::euclidean(2), true))
        .collect();
    let info = DMatrix::from_diagonal(&DVector::from_vec(vec![1.0 / SIGMA_RANGE, 1.0 / SIGMA_BEARING]));
    for (si, s) in t.stations.iter().enumerate() {
        for (qi, q) in t.points.iter().enumerate() {
            let (dx, dy) = (q[0] - s[0], q[1] - s[1]);
            let range = (dx * dx + dy * dy).sqrt() + noise * SIGMA_RANGE * rng.normal();
            let bearing = dy.atan2(dx) - s[2] + noise * SIGMA_BEARING * rng.normal();
            p.add_residual(
                Box::new(RangeBearing { range, bearing }),
                vec![st[si], pts[qi]],
                info.clone(),
            );
        }
    }
    (p, st, pts)
}

#[test]
fn exact_counts() {
    let t = truth();
    let (p, _, _) = problem(&t, &mut Lcg(1), 1.0);
    assert_eq!(p.num_observations(), 4 * 20 * 2);
    assert_eq!(p.num_unknowns(), 3 * 3 + 20 * 2);
    assert_eq!(p.redundancy(), 160 - 49);
}

#[test]
fn schur_equals_dense_reference() {
    let t = truth();
    let (mut a, st, pts) = problem(&t, &mut Lcg(7), 1.0);
    let (mut b, _, _) = problem(&t, &mut Lcg(7), 1.0);
    let sa = solve(&mut a, &Options::default()).unwrap();
    let sb = solve(
        &mut b,
        &Options {
            linear_solver: LinearSolver::DenseNormal,
            ..Options::default()
        },
    )
    .unwrap();
    assert!(sa.summary.termination.converged());
    assert_eq!(sa.summary.iterations.len(), sb.summary.iterations.len());
    for (x, y) in sa.summary.iterations.iter().zip(&sb.summary.iterations) {
        assert!((x.vtpv - y.vtpv).abs() <= 1e-9 * y.vtpv, "{x:?} vs {y:?}");
    }
    let (s0a, s0b) = (sa.summary.sigma0.unwrap(), sb.summary.sigma0.unwrap());
    assert!((s0a - s0b).abs() < 1e-12 * s0b);
    for blk in st.iter().chain(&pts) {
        for (x, y) in a.values(*blk).iter().zip(b.values(*blk)) {
            assert!((x - y).abs() < 1e-10 * (1.0 + y.abs()));
        }
    }
    let (ca, cb) = (sa.covariance.as_ref().unwrap(), sb.covariance.as_ref().unwrap());
    let (fa, fb) = (ca.full(), cb.full());
    let err = (&fa - &fb).abs().max() / fb.abs().max();
    assert!(err < 1e-9, "full covariance differs by {err:e}");
    // Cross blocks station–point and point–point.
    for (x, y) in [(st[1], pts[3]), (pts[2], pts[9]), (pts[4], st[2])] {
        let e = (ca.cross(x, y) - cb.cross(x, y)).abs().max();
        assert!(e < 1e-9 * fb.abs().max());
    }
    let (ra, rb) = (ca.residual_statistics(&a), cb.residual_statistics(&b));
    for (x, y) in ra.iter().zip(&rb) {
        assert!((&x.redundancy - &y.redundancy).abs().max() < 1e-9);
    }
    // Redundancy numbers sum to r.
    let total: f64 = ra.iter().map(|s| s.redundancy.sum()).sum();
    assert!((total - sa.summary.redundancy as f64).abs() < 1e-6, "Σ rᵢ = {total}");
}

#[test]
fn damped_paths_agree_too() {
    let t = truth();
    let opts = |s| Options {
        initial_lambda: 1e-2,
        linear_solver: s,
        ..Options::default()
    };
    let (mut a, st, _) = problem(&t, &mut Lcg(3), 1.0);
    let (mut b, _, _) = problem(&t, &mut Lcg(3), 1.0);
    let sa = solve(&mut a, &opts(LinearSolver::DenseSchur)).unwrap();
    let sb = solve(&mut b, &opts(LinearSolver::DenseNormal)).unwrap();
    for (x, y) in sa.summary.iterations.iter().zip(&sb.summary.iterations) {
        assert_eq!(x.lambda, y.lambda);
        assert!((x.vtpv - y.vtpv).abs() <= 1e-9 * y.vtpv);
    }
    assert!((a.values(st[2])[0] - b.values(st[2])[0]).abs() < 1e-9);
}

#[test]
fn noise_free_data_recovers_truth_with_zero_cost() {
    let t = truth();
    let (mut p, st, pts) = problem(&t, &mut Lcg(1), 0.0);
    let s = solve(&mut p, &Options::default()).unwrap();
    assert!(s.summary.vtpv < 1e-16, "{}", s.summary.vtpv);
    assert!((p.values(st[3])[2] - 2.0).abs() < 1e-12);
    assert!((p.values(pts[7])[1] - t.points[7][1]).abs() < 1e-9);
}

/// Monte-Carlo: E[σ0²] = 1 and the reported covariance matches the scatter
/// of the estimates (mean Mahalanobis² of each point error = 2).
#[test]
fn monte_carlo_sigma0_and_covariance() {
    let t = truth();
    let trials = 300;
    let mut rng = Lcg(2026);
    let mut s0sq = 0.0;
    let mut maha = 0.0;
    let mut count = 0.0;
    for _ in 0..trials {
        let (mut p, _, pts) = problem(&t, &mut rng, 1.0);
        let sol = solve(&mut p, &Options::default()).unwrap();
        s0sq += sol.summary.sigma0.unwrap().powi(2);
        let cov = sol.covariance.unwrap();
        for (k, b) in pts.iter().enumerate() {
            let q = cov.block(*b);
            let v = p.values(*b);
            let e = DVector::from_vec(vec![v[0] - t.points[k][0], v[1] - t.points[k][1]]);
            maha += (e.transpose() * q.try_inverse().unwrap() * &e)[(0, 0)];
            count += 1.0;
        }
    }
    let mean_s0sq = s0sq / trials as f64;
    // σ0² ~ χ²(111)/111: the mean of 300 has sd sqrt(2/111/300) ≈ 0.0078.
    assert!((mean_s0sq - 1.0).abs() < 0.04, "E[σ0²] = {mean_s0sq}");
    let mean_maha = maha / count;
    // Mahalanobis² ~ χ²(2): mean 2; 6000 correlated draws, allow 5 %.
    assert!((mean_maha - 2.0).abs() < 0.1, "E[eᵀQ⁻¹e] = {mean_maha}");
}

#[test]
fn sparse_schur_equals_dense_reference() {
    let t = truth();
    let opts = |s| Options {
        linear_solver: s,
        ..Options::default()
    };
    for lambda in [0.0, 1e-2] {
        let (mut a, st, pts) = problem(&t, &mut Lcg(11), 1.0);
        let (mut b, _, _) = problem(&t, &mut Lcg(11), 1.0);
        let sa = solve(
            &mut a,
            &Options {
                initial_lambda: lambda,
                ..opts(LinearSolver::SparseSchur)
            },
        )
        .unwrap();
        let sb = solve(
            &mut b,
            &Options {
                initial_lambda: lambda,
                ..opts(LinearSolver::DenseNormal)
            },
        )
        .unwrap();
        for (x, y) in sa.summary.iterations.iter().zip(&sb.summary.iterations) {
            assert!((x.vtpv - y.vtpv).abs() <= 1e-9 * y.vtpv);
        }
        for blk in st.iter().chain(&pts) {
            for (x, y) in a.values(*blk).iter().zip(b.values(*blk)) {
                assert!((x - y).abs() < 1e-10 * (1.0 + y.abs()));
            }
        }
        let (fa, fb) = (sa.covariance.unwrap().full(), sb.covariance.unwrap().full());
        assert!((&fa - &fb).abs().max() < 1e-9 * fb.abs().max());
    }
}

#[test]
fn singular_problem_is_reported_by_every_solver() {
    // Free the fixed station: the network can translate and rotate.
    let t = truth();
    for s in [
        LinearSolver::DenseSchur,
        LinearSolver::SparseSchur,
        LinearSolver::DenseNormal,
    ] {
        // All stations free, noise-free observations.
        let mut p2 = {
            let mut pr = Problem::new();
            let st: Vec<BlockId> = t
                .stations
                .iter()
                .map(|s| pr.add_block(s.to_vec(), Manifold::euclidean(3), false))
                .collect();
            let pts: Vec<BlockId> = t
                .points
                .iter()
                .map(|q| pr.add_block(q.to_vec(), Manifold::euclidean(2), true))
                .collect();
            let info = DMatrix::from_diagonal(&DVector::from_vec(vec![1.0 / SIGMA_RANGE, 1.0 / SIGMA_BEARING]));
            for (si, s) in t.stations.iter().enumerate() {
                for (qi, q) in t.points.iter().enumerate() {
                    let (dx, dy) = (q[0] - s[0], q[1] - s[1]);
                    let cost = RangeBearing {
                        range: (dx * dx + dy * dy).sqrt(),
                        bearing: dy.atan2(dx) - s[2],
                    };
                    pr.add_residual(Box::new(cost), vec![st[si], pts[qi]], info.clone());
                }
            }
            pr
        };
        let r = solve(
            &mut p2,
            &Options {
                linear_solver: s,
                ..Options::default()
            },
        );
        match r {
            Err(colinear_lsq::LsqError::RankDeficient { directions }) => {
                assert!(!directions.is_empty(), "{s:?}: defect not named");
            }
            Err(e) => panic!("{s:?}: {e}"),
            Ok(_) => panic!("{s:?}: a singular problem was solved"),
        }
    }
}
