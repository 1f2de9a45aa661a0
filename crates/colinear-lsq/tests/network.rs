//! The engine on a problem that knows no cameras: a planar range-and-bearing
//! network (stations x, y, θ reduced; points x, y eliminated; a range scale
//! shared by every station, as a camera is shared by its photos; priors on
//! stations as free residuals, one with a full weight). Every fast path —
//! the Schur complement with dense, sparse and iterative reduced solvers,
//! damped and undamped, and the selected inverse behind the cofactors — is
//! checked against the dense reference of the full normal equations; the
//! counts are exact; σ0 and the covariances are checked by Monte Carlo.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use colinear_lsq::{
    solve, BlockId, BlockValues, CostFunction, EvaluationError, LinearSolver, LsqError, Manifold, Options, Problem,
    ResidualId, Termination, Weight,
};
use nalgebra::DMatrix;

/// Range (scaled by a shared factor) and bearing from a station (x, y, θ)
/// to a point (x, y); the scale block may be absent (held at 1).
struct RangeBearing {
    range: f64,
    bearing: f64,
    scaled: bool,
}

impl CostFunction for RangeBearing {
    fn num_residuals(&self) -> usize {
        2
    }
    fn evaluate(
        &self,
        p: &[BlockValues<'_>],
        r: &mut [f64],
        j: &mut [Option<&mut [f64]>],
    ) -> Result<(), EvaluationError> {
        let (s, q) = (p[0].values, p[p.len() - 1].values);
        let k = if self.scaled { p[1].values[0] } else { 1.0 };
        let (dx, dy) = (q[0] - s[0], q[1] - s[1]);
        let d2 = dx * dx + dy * dy;
        let d = d2.sqrt();
        r[0] = k * d - self.range;
        let mut b = dy.atan2(dx) - s[2] - self.bearing;
        b = (b + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
        r[1] = b;
        if let Some(js) = j[0].as_deref_mut() {
            js.copy_from_slice(&[-k * dx / d, -k * dy / d, 0.0, dy / d2, -dx / d2, -1.0]);
        }
        if self.scaled {
            if let Some(jk) = j[1].as_deref_mut() {
                jk.copy_from_slice(&[d, 0.0]);
            }
        }
        if let Some(jq) = j[p.len() - 1].as_deref_mut() {
            jq.copy_from_slice(&[k * dx / d, k * dy / d, -dy / d2, dx / d2]);
        }
        Ok(())
    }
}

/// A prior on a station's position: `(x, y) − observed`.
struct PositionPrior {
    observed: [f64; 2],
}

impl CostFunction for PositionPrior {
    fn num_residuals(&self) -> usize {
        2
    }
    fn evaluate(
        &self,
        p: &[BlockValues<'_>],
        r: &mut [f64],
        j: &mut [Option<&mut [f64]>],
    ) -> Result<(), EvaluationError> {
        r[0] = p[0].values[0] - self.observed[0];
        r[1] = p[0].values[1] - self.observed[1];
        if let Some(j) = j[0].as_deref_mut() {
            j.copy_from_slice(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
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
const SCALE: f64 = 1.0002;

struct Truth {
    stations: Vec<[f64; 3]>,
    points: Vec<[f64; 2]>,
}

fn truth(stations: usize) -> Truth {
    let mut s = vec![
        [0.0, 0.0, 0.1],
        [100.0, 5.0, -0.3],
        [50.0, 90.0, 1.2],
        [-20.0, 60.0, 2.0],
    ];
    for i in 4..stations {
        s.push([30.0 * i as f64, 80.0 * (i % 3) as f64, 0.3 * i as f64]);
    }
    let mut points = Vec::new();
    for i in 0..5 {
        for k in 0..4 {
            points.push([-10.0 + 25.0 * i as f64, 10.0 + 20.0 * k as f64]);
        }
    }
    Truth { stations: s, points }
}

/// Which features a test network has.
#[derive(Clone, Copy)]
struct Features {
    /// The shared range scale as an unknown.
    scale: bool,
    /// Priors on stations 2 and 3 (one with a full 2×2 weight).
    priors: bool,
    /// Each station sees every point (else every other one).
    dense_view: bool,
}

const ALL: Features = Features {
    scale: true,
    priors: true,
    dense_view: true,
};

/// Station 0 fixed, station 1's position observed by a prior: a datum.
fn problem(t: &Truth, rng: &mut Lcg, noise: f64, f: Features) -> (Problem, Vec<BlockId>, Vec<BlockId>) {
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
            p.add_block(&approx, Manifold::Euclidean { fixed }, false)
        })
        .collect();
    let scale = f.scale.then(|| p.add_block(&[1.0], Manifold::euclidean(1), false));
    let pts: Vec<BlockId> = t
        .points
        .iter()
        .map(|q| p.add_block(&[q[0] + 0.4, q[1] - 0.2], Manifold::euclidean(2), true))
        .collect();
    let k = if f.scale { SCALE } else { 1.0 };
    for (si, s) in t.stations.iter().enumerate() {
        for (qi, q) in t.points.iter().enumerate() {
            if !f.dense_view && (si + qi) % 2 == 1 && si > 0 {
                continue;
            }
            let (dx, dy) = (q[0] - s[0], q[1] - s[1]);
            let range = k * (dx * dx + dy * dy).sqrt() + noise * SIGMA_RANGE * rng.normal();
            let bearing = dy.atan2(dx) - s[2] + noise * SIGMA_BEARING * rng.normal();
            let mut blocks = vec![st[si]];
            blocks.extend(scale);
            blocks.push(pts[qi]);
            p.add_residual(
                Box::new(RangeBearing {
                    range,
                    bearing,
                    scaled: f.scale,
                }),
                &blocks,
                Weight::Diagonal(vec![1.0 / SIGMA_RANGE, 1.0 / SIGMA_BEARING]),
            );
        }
    }
    let prior = |p: &mut Problem, b: BlockId, s: &[f64; 3], w: Weight, rng: &mut Lcg| {
        let observed = [s[0] + noise * 0.05 * rng.normal(), s[1] + noise * 0.05 * rng.normal()];
        p.add_residual(Box::new(PositionPrior { observed }), &[b], w)
    };
    prior(&mut p, st[1], &t.stations[1], Weight::Diagonal(vec![20.0, 20.0]), rng);
    if f.priors {
        prior(&mut p, st[2], &t.stations[2], Weight::Identity, rng);
        // L upper-triangular with Lᵀ L = P.
        prior(
            &mut p,
            st[3],
            &t.stations[3],
            Weight::Full(vec![20.0, 5.0, 0.0, 18.0]),
            rng,
        );
    }
    (p, st, pts)
}

fn opts(s: LinearSolver) -> Options {
    Options {
        linear_solver: s,
        ..Options::default()
    }
}

#[test]
fn exact_counts() {
    let t = truth(4);
    let (p, _, _) = problem(&t, &mut Lcg(1), 1.0, ALL);
    assert_eq!(p.num_observations(), 4 * 20 * 2 + 3 * 2);
    assert_eq!(p.num_unknowns(), 3 * 3 + 1 + 20 * 2);
    assert_eq!(p.redundancy(), 166 - 50);
}

/// Every block, every pair of reduced blocks that share a point, every
/// point with its stations, every redundancy number: equal to 1e-9.
fn assert_same_statistics(
    a: &colinear_lsq::Solution,
    b: &colinear_lsq::Solution,
    pa: &Problem,
    blocks: &[BlockId],
    what: &str,
    tol: f64,
) {
    let (ca, cb) = (a.cofactors.as_ref().unwrap(), b.cofactors.as_ref().unwrap());
    let scale = blocks.iter().map(|&x| cb.block(x).abs().max()).fold(0.0, f64::max);
    for &x in blocks {
        for &y in blocks {
            if let Some(qa) = ca.tangent_block(x, y) {
                let qb = cb.tangent_block(x, y).unwrap();
                let e = (&qa - &qb).abs().max();
                assert!(e < tol * scale, "{what}: cofactor block {x:?}/{y:?} differs by {e:e}");
            }
        }
    }
    for r in 0..pa.num_residual_blocks() {
        let (x, y) = (ca.residual(ResidualId(r)), cb.residual(ResidualId(r)));
        for i in 0..x.redundancy.len() {
            assert!(
                (x.redundancy[i] - y.redundancy[i]).abs() < tol,
                "{what}: redundancy of {r}"
            );
            let d = (x.residual[i] - y.residual[i]).abs();
            assert!(
                d < 1e3 * tol * (SIGMA_RANGE + y.residual[i].abs()),
                "{what}: residual {r} differs by {d:e}"
            );
        }
    }
    let total = ca.total_redundancy();
    assert!(
        (total - a.summary.redundancy as f64).abs() < 1e-6,
        "{what}: Σ rᵢ = {total}"
    );
}

#[test]
fn every_schur_path_equals_the_dense_reference() {
    let t = truth(6);
    for f in [
        ALL,
        Features {
            scale: false,
            priors: false,
            dense_view: false,
        },
    ] {
        let (mut b, st, pts) = problem(&t, &mut Lcg(7), 1.0, f);
        let sb = solve(&mut b, &opts(LinearSolver::DenseNormal)).unwrap();
        assert!(sb.summary.termination.converged());
        let blocks: Vec<BlockId> = (0..b.num_blocks()).map(BlockId).collect();
        for s in [LinearSolver::DenseSchur, LinearSolver::SparseSchur] {
            let (mut a, _, _) = problem(&t, &mut Lcg(7), 1.0, f);
            let sa = solve(&mut a, &opts(s)).unwrap();
            assert_eq!(sa.summary.linear_solver, s);
            assert_eq!(sa.summary.iterations.len(), sb.summary.iterations.len(), "{s:?}");
            let n = sb.summary.iterations.len();
            for (x, y) in sa.summary.iterations.iter().zip(&sb.summary.iterations) {
                assert!((x.vtpv - y.vtpv).abs() <= 1e-9 * y.vtpv, "{s:?}: {x:?} vs {y:?}");
                // The last step meets a tolerance; whether it lowered the
                // cost is decided at the level of rounding.
                if x.iteration < n {
                    assert_eq!(x.accepted, y.accepted);
                }
            }
            let (s0a, s0b) = (sa.summary.sigma0.unwrap(), sb.summary.sigma0.unwrap());
            assert!((s0a - s0b).abs() < 1e-12 * s0b);
            for blk in st.iter().chain(&pts) {
                for (x, y) in a.values(*blk).iter().zip(b.values(*blk)) {
                    assert!((x - y).abs() < 1e-10 * (1.0 + y.abs()));
                }
            }
            assert_same_statistics(&sa, &sb, &a, &blocks, &format!("{s:?}"), 1e-9);
        }
        // The dense Schur path also gives the whole matrix.
        let (mut a, _, _) = problem(&t, &mut Lcg(7), 1.0, f);
        let sa = solve(&mut a, &opts(LinearSolver::DenseSchur)).unwrap();
        let (fa, fb) = (
            sa.cofactors.unwrap().full().unwrap(),
            sb.cofactors.unwrap().full().unwrap(),
        );
        let err = (&fa - &fb).abs().max() / fb.abs().max();
        assert!(err < 1e-9, "full covariance differs by {err:e}");
    }
}

#[test]
fn the_sparse_selected_inverse_holds_every_pair_that_shares_a_point() {
    let t = truth(8);
    let f = Features {
        dense_view: false,
        ..ALL
    };
    let (mut a, st, pts) = problem(&t, &mut Lcg(5), 1.0, f);
    let sa = solve(&mut a, &opts(LinearSolver::SparseSchur)).unwrap();
    let c = sa.cofactors.unwrap();
    // Stations share points (and the scale): their pairs are known; a
    // point with the stations that see it is known.
    assert!(c.tangent_block(st[1], st[5]).is_some());
    assert!(c.tangent_block(pts[0], st[2]).is_some());
    assert!(
        c.tangent_block(pts[0], pts[1]).is_none(),
        "two points share no residual"
    );
    assert!(c.full().is_none());
}

#[test]
fn damped_paths_agree_too() {
    let t = truth(4);
    let o = |s| Options {
        initial_trust_region_radius: 1e-2,
        ..opts(s)
    };
    let (mut b, st, _) = problem(&t, &mut Lcg(3), 1.0, ALL);
    let sb = solve(&mut b, &o(LinearSolver::DenseNormal)).unwrap();
    assert!(sb.summary.iterations.len() > 3, "damping was felt");
    for s in [LinearSolver::DenseSchur, LinearSolver::SparseSchur] {
        let (mut a, _, _) = problem(&t, &mut Lcg(3), 1.0, ALL);
        let sa = solve(&mut a, &o(s)).unwrap();
        assert_eq!(sa.summary.iterations.len(), sb.summary.iterations.len());
        for (x, y) in sa.summary.iterations.iter().zip(&sb.summary.iterations) {
            assert_eq!(x.lambda, y.lambda);
            assert!((x.vtpv - y.vtpv).abs() <= 1e-9 * y.vtpv);
        }
        // Damped steps are short: the last one, which met the function
        // tolerance, may be taken by one path and not the other.
        assert!((a.values(st[2])[0] - b.values(st[2])[0]).abs() < 1e-5);
    }
}

#[test]
fn the_iterative_path_converges_to_the_same_solution() {
    let t = truth(6);
    let (mut a, st, _) = problem(&t, &mut Lcg(9), 1.0, ALL);
    let (mut b, _, _) = problem(&t, &mut Lcg(9), 1.0, ALL);
    let sa = solve(&mut a, &opts(LinearSolver::Iterative)).unwrap();
    let sb = solve(&mut b, &opts(LinearSolver::DenseNormal)).unwrap();
    assert!(sa.summary.termination.converged() && sa.summary.cg_iterations > 0);
    assert!((sa.summary.vtpv - sb.summary.vtpv).abs() < 1e-8 * sb.summary.vtpv);
    for blk in &st {
        for (x, y) in a.values(*blk).iter().zip(b.values(*blk)) {
            assert!((x - y).abs() < 1e-6 * (1.0 + y.abs()));
        }
    }
    let blocks: Vec<BlockId> = (0..a.num_blocks()).map(BlockId).collect();
    // CG stops at a relative residual of 0.1: the solution agrees to the
    // last steps' size, the statistics (from one factorisation) to 1e-6.
    assert_same_statistics(&sa, &sb, &a, &blocks, "iterative", 1e-6);
}

#[test]
fn noise_free_data_recovers_truth_with_zero_cost() {
    let t = truth(4);
    let (mut p, st, pts) = problem(&t, &mut Lcg(1), 0.0, ALL);
    let s = solve(&mut p, &Options::default()).unwrap();
    assert!(s.summary.vtpv < 1e-16, "{}", s.summary.vtpv);
    assert!((p.values(st[3])[2] - 2.0).abs() < 1e-12);
    assert!((p.values(pts[7])[1] - t.points[7][1]).abs() < 1e-9);
    assert!((p.values(BlockId(4))[0] - SCALE).abs() < 1e-12);
}

#[test]
fn results_do_not_depend_on_the_number_of_threads() {
    let t = truth(8);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let (mut p, _, _) = problem(&t, &mut Lcg(4), 1.0, ALL);
            let s = solve(&mut p, &opts(LinearSolver::SparseSchur)).unwrap();
            let c = s.cofactors.unwrap();
            let r: Vec<f64> = (0..p.num_residual_blocks())
                .flat_map(|r| c.residual(ResidualId(r)).redundancy.to_vec())
                .collect();
            (s.summary.vtpv, p.values(BlockId(5)).to_vec(), r)
        })
    };
    let (a, b) = (run(1), run(3));
    assert_eq!(a.0.to_bits(), b.0.to_bits());
    assert_eq!(a.1, b.1);
    assert_eq!(a.2, b.2);
}

/// Monte-Carlo: E[σ0²] = 1 and the reported covariance matches the scatter
/// of the estimates (mean Mahalanobis² of each point error = 2), through
/// the sparse path's selected inverse.
#[test]
fn monte_carlo_sigma0_and_covariance() {
    let t = truth(4);
    let trials = 300;
    let mut rng = Lcg(2026);
    let mut s0sq = 0.0;
    let mut maha = 0.0;
    let mut count = 0.0;
    for _ in 0..trials {
        let (mut p, _, pts) = problem(&t, &mut rng, 1.0, ALL);
        let sol = solve(&mut p, &opts(LinearSolver::SparseSchur)).unwrap();
        s0sq += sol.summary.sigma0.unwrap().powi(2);
        let cov = sol.cofactors.unwrap();
        for (k, b) in pts.iter().enumerate() {
            let q = cov.block(*b);
            let v = p.values(*b);
            let e = nalgebra::DVector::from_vec(vec![v[0] - t.points[k][0], v[1] - t.points[k][1]]);
            maha += (e.transpose() * q.try_inverse().unwrap() * &e)[(0, 0)];
            count += 1.0;
        }
    }
    let mean_s0sq = s0sq / trials as f64;
    // σ0² ~ χ²(116)/116: the mean of 300 has sd sqrt(2/116/300) ≈ 0.0076.
    assert!((mean_s0sq - 1.0).abs() < 0.04, "E[σ0²] = {mean_s0sq}");
    let mean_maha = maha / count;
    // Mahalanobis² ~ χ²(2): mean 2; 6000 correlated draws, allow 5 %.
    assert!((mean_maha - 2.0).abs() < 0.1, "E[eᵀQ⁻¹e] = {mean_maha}");
}

fn free_network(t: &Truth) -> Problem {
    // All stations free, noise-free: the network can translate and rotate.
    let mut pr = Problem::new();
    let st: Vec<BlockId> = t
        .stations
        .iter()
        .map(|s| pr.add_block(s, Manifold::euclidean(3), false))
        .collect();
    let pts: Vec<BlockId> = t
        .points
        .iter()
        .map(|q| pr.add_block(q, Manifold::euclidean(2), true))
        .collect();
    for (si, s) in t.stations.iter().enumerate() {
        for (qi, q) in t.points.iter().enumerate() {
            let (dx, dy) = (q[0] - s[0], q[1] - s[1]);
            let cost = RangeBearing {
                range: (dx * dx + dy * dy).sqrt(),
                bearing: dy.atan2(dx) - s[2],
                scaled: false,
            };
            pr.add_residual(
                Box::new(cost),
                &[st[si], pts[qi]],
                Weight::Diagonal(vec![1.0 / SIGMA_RANGE, 1.0 / SIGMA_BEARING]),
            );
        }
    }
    pr
}

#[test]
fn singular_problem_is_reported_by_every_solver() {
    let t = truth(4);
    for s in [
        LinearSolver::DenseSchur,
        LinearSolver::SparseSchur,
        LinearSolver::DenseNormal,
        LinearSolver::Iterative,
    ] {
        let mut p2 = free_network(&t);
        match solve(&mut p2, &opts(s)) {
            Err(LsqError::RankDeficient { directions }) => {
                assert!(!directions.is_empty(), "{s:?}: defect not named");
            }
            Err(e) => panic!("{s:?}: {e}"),
            Ok(_) => panic!("{s:?}: a singular problem was solved"),
        }
        // Without the rank check the damped iteration runs, and the
        // covariance at its end still refuses the defect.
        let mut p3 = free_network(&t);
        let r = solve(
            &mut p3,
            &Options {
                check_rank: false,
                ..opts(s)
            },
        );
        assert!(matches!(r, Err(LsqError::RankDeficient { .. })), "{s:?}");
    }
}

#[test]
fn limits_and_interrupts_end_the_run() {
    let t = truth(4);
    let (mut p, _, _) = problem(&t, &mut Lcg(1), 1.0, ALL);
    let s = solve(
        &mut p,
        &Options {
            max_iterations: 1,
            ..Options::default()
        },
    )
    .unwrap();
    assert_eq!(
        (s.summary.termination, s.summary.iterations.len()),
        (Termination::MaxIterations, 1)
    );
    let (mut p, _, _) = problem(&t, &mut Lcg(1), 1.0, ALL);
    let s = solve(
        &mut p,
        &Options {
            interrupt: Some(colinear_lsq::Interrupt(std::sync::Arc::new(|| true))),
            ..Options::default()
        },
    )
    .unwrap();
    assert_eq!(
        (s.summary.termination, s.summary.iterations.len()),
        (Termination::Interrupted, 0)
    );
    assert!(s.cofactors.is_none());
}

#[test]
fn structural_errors_are_named() {
    let mut p = Problem::new();
    let a = p.add_block(&[0.0, 0.0], Manifold::euclidean(2), true);
    let b = p.add_block(&[1.0, 0.0], Manifold::euclidean(2), true);
    let s = p.add_block(&[0.0, 0.0, 0.0], Manifold::euclidean(3), false);
    let r = p.add_residual(
        Box::new(RangeBearing {
            range: 1.0,
            bearing: 0.0,
            scaled: false,
        }),
        &[s, a, b],
        Weight::Identity,
    );
    match solve(&mut p, &Options::default()) {
        Err(LsqError::TwoEliminatedBlocks { residual }) => assert_eq!(residual, r),
        other => panic!("{:?}", other.err()),
    }
    let mut p = Problem::new();
    let s = p.add_block(&[0.0, 0.0, 0.0], Manifold::euclidean(3), false);
    p.add_residual(
        Box::new(PositionPrior { observed: [0.0, 0.0] }),
        &[BlockId(7)],
        Weight::Identity,
    );
    let _ = s;
    assert!(matches!(
        solve(&mut p, &Options::default()),
        Err(LsqError::UnknownBlock { .. })
    ));
    let _ = DMatrix::<f64>::zeros(1, 1);
}

/// A long chain of stations, each seeing the points of the gaps beside
/// it: a banded reduced matrix of 3 × (stations − 1) unknowns.
fn chain(stations: usize, rng: &mut Lcg) -> Problem {
    let mut p = Problem::new();
    let s: Vec<[f64; 3]> = (0..stations)
        .map(|i| [20.0 * i as f64, 3.0 * (i % 2) as f64, 0.1 * i as f64])
        .collect();
    let ids: Vec<BlockId> = s
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let fixed = vec![i == 0; 3];
            let approx = if i == 0 {
                s.to_vec()
            } else {
                vec![s[0] + 0.3, s[1] - 0.2, s[2] + 0.01]
            };
            p.add_block(&approx, Manifold::Euclidean { fixed }, false)
        })
        .collect();
    for g in 0..stations - 1 {
        for y in [-15.0, 15.0] {
            let q = [20.0 * g as f64 + 10.0, y];
            let b = p.add_block(&[q[0] - 0.2, q[1] + 0.3], Manifold::euclidean(2), true);
            for si in g.saturating_sub(1)..(g + 3).min(stations) {
                let (dx, dy) = (q[0] - s[si][0], q[1] - s[si][1]);
                p.add_residual(
                    Box::new(RangeBearing {
                        range: (dx * dx + dy * dy).sqrt() + SIGMA_RANGE * rng.normal(),
                        bearing: dy.atan2(dx) - s[si][2] + SIGMA_BEARING * rng.normal(),
                        scaled: false,
                    }),
                    &[ids[si], b],
                    Weight::Diagonal(vec![1.0 / SIGMA_RANGE, 1.0 / SIGMA_BEARING]),
                );
            }
        }
    }
    p
}

#[test]
fn auto_picks_dense_for_small_systems_and_sparse_for_banded_ones() {
    let t = truth(6);
    let (mut small, _, _) = problem(&t, &mut Lcg(3), 1.0, ALL);
    let s = solve(&mut small, &opts(LinearSolver::Auto)).unwrap();
    assert_eq!(s.summary.linear_solver, LinearSolver::DenseSchur);

    // 300 reduced unknowns in a band: the sparse factorisation costs a
    // fraction of the dense one, and gives the dense reference's answer.
    let (mut a, mut b) = (chain(101, &mut Lcg(5)), chain(101, &mut Lcg(5)));
    let sa = solve(&mut a, &opts(LinearSolver::Auto)).unwrap();
    let sb = solve(&mut b, &opts(LinearSolver::DenseNormal)).unwrap();
    assert_eq!(sa.summary.linear_solver, LinearSolver::SparseSchur);
    assert!(sa.summary.termination.converged() && sb.summary.termination.converged());
    assert!((sa.summary.vtpv - sb.summary.vtpv).abs() <= 1e-9 * sb.summary.vtpv);
    let blocks: Vec<BlockId> = (0..a.num_blocks()).map(BlockId).collect();
    for &blk in &blocks {
        for (x, y) in a.values(blk).iter().zip(b.values(blk)) {
            assert!((x - y).abs() < 1e-9 * (1.0 + y.abs()));
        }
    }
    assert_same_statistics(&sa, &sb, &a, &blocks, "auto on a chain", 1e-8);
}
