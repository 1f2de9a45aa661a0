//! The fused kernels and every reduced solver against the dense damped
//! normal equations built from the same Jacobians, with ragged tracks, a
//! duplicated (camera, point) observation, a point seen once, a camera
//! seeing nothing shared, and partitions into 1, 2 and 3 parts.

use super::kernel::{self, Linear};
use super::reduced::{Reduced, ReducedSolver};
use super::{diagonals, BipartiteStructure, PairCost};
use nalgebra::{DMatrix, DVector, SMatrix, SVector};

/// A small nonlinear residual: camera (a, b, c), point (x, y), observation o:
/// `r = (a x + b y² + c − o₀, sin(a) y − b x + c x y − o₁)`.
struct Toy {
    obs: Vec<[f64; 2]>,
}

impl PairCost<2, 3, 2> for Toy {
    type Camera = [f64; 3];
    fn prepare(&self, c: &[f64; 3]) -> [f64; 3] {
        *c
    }
    fn evaluate(
        &self,
        k: usize,
        c: &[f64; 3],
        p: &[f64; 2],
        jac: Option<(&mut SMatrix<f64, 2, 3>, &mut SMatrix<f64, 2, 2>)>,
    ) -> Option<SVector<f64, 2>> {
        let ([a, b, cc], [x, y]) = (*c, *p);
        if let Some((jc, jp)) = jac {
            *jc = SMatrix::<f64, 2, 3>::new(x, y * y, 1.0, a.cos() * y, -x, x * y);
            *jp = SMatrix::<f64, 2, 2>::new(a, 2.0 * b * y, -b + cc * y, a.sin() + cc * x);
        }
        Some(SVector::<f64, 2>::new(
            a * x + b * y * y + cc - self.obs[k][0],
            a.sin() * y - b * x + cc * x * y - self.obs[k][1],
        ))
    }
}

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

type Setup = (
    BipartiteStructure,
    Toy,
    Vec<[f64; 3]>,
    Vec<[f64; 2]>,
    Vec<(usize, usize)>,
);

fn problem() -> Setup {
    let mut rng = Lcg(7);
    let cams: Vec<[f64; 3]> = (0..6).map(|_| [rng.next(), rng.next(), rng.next()]).collect();
    let pts: Vec<[f64; 2]> = (0..14).map(|_| [rng.next(), rng.next()]).collect();
    let mut pairs = Vec::new();
    for q in 0..13 {
        for c in 0..5 {
            if (q * 7 + c * 3) % 4 != 0 {
                pairs.push((c, q));
            }
        }
    }
    pairs.push((2, 3)); // duplicate observation
    pairs.push((4, 13)); // point seen once
    pairs.push((5, 13)); // camera 5 sees only point 13
    pairs.reverse(); // the structure must not depend on input order
    let obs = pairs.iter().map(|_| [rng.next(), rng.next()]).collect();
    let st = BipartiteStructure::new(6, 14, &pairs).unwrap();
    (st, Toy { obs }, cams, pts, pairs)
}

#[test]
fn every_reduced_solver_matches_the_dense_damped_normal_equations() {
    let (st, toy, cams, pts, pairs) = problem();
    let mut lin = Linear::<2, 3, 2>::new(&st);
    kernel::linearize(&st, &toy, &cams, &pts, &st.point_partition(2), &mut lin).unwrap();
    let (dc, dp) = diagonals(&lin);
    let lambda = 0.3;

    // Dense reference: J in the caller's observation order.
    let (nc, np) = (6 * 3, 14 * 2);
    let mut j = DMatrix::<f64>::zeros(2 * pairs.len(), nc + np);
    let mut r = DVector::<f64>::zeros(2 * pairs.len());
    for (k, &(c, q)) in pairs.iter().enumerate() {
        let (mut jc, mut jp) = (SMatrix::zeros(), SMatrix::zeros());
        let rk = toy.evaluate(k, &cams[c], &pts[q], Some((&mut jc, &mut jp))).unwrap();
        j.view_mut((2 * k, 3 * c), (2, 3)).copy_from(&jc);
        j.view_mut((2 * k, nc + 2 * q), (2, 2)).copy_from(&jp);
        r.rows_mut(2 * k, 2).copy_from(&rk);
    }
    let g = j.transpose() * &r;
    let mut n = j.transpose() * &j;
    for c in 0..6 {
        for k in 0..3 {
            n[(3 * c + k, 3 * c + k)] += lambda * dc[c][k];
        }
    }
    for q in 0..14 {
        for k in 0..2 {
            n[(nc + 2 * q + k, nc + 2 * q + k)] += lambda * dp[q][k];
        }
    }
    let delta = -n.cholesky().unwrap().solve(&g);
    let jd = &j * &delta;
    let model = -(g.dot(&delta) + 0.5 * jd.norm_squared());
    assert!((lin.cost() - 0.5 * r.norm_squared()).abs() < 1e-12 * lin.cost());

    for kind in [Reduced::Dense, Reduced::Sparse, Reduced::Iterative] {
        for parts in 1..=3 {
            let mut ainv = vec![SMatrix::zeros(); 14];
            kernel::point_inverses(&lin, lambda, &dp, &mut ainv).unwrap();
            let mut s = vec![SMatrix::zeros(); st.num_blocks()];
            let mut b = vec![SVector::zeros(); 6];
            kernel::schur(&st, &lin, lambda, &dc, &ainv, &st.row_partition(parts), &mut s, &mut b);
            let mut red = ReducedSolver::new::<3>(kind, &st).unwrap();
            red.eta = 1e-14;
            let x = red.solve::<3>(&st, &s, &b).unwrap();
            let mut dpt = vec![SVector::zeros(); 14];
            let mut per = vec![(0.0, 0.0); 14];
            let (gd, jd2) =
                kernel::back_substitute(&st, &lin, &ainv, &x, &st.point_partition(parts), &mut dpt, &mut per);
            let tol = 1e-9 * delta.amax();
            for c in 0..6 {
                for k in 0..3 {
                    assert!((x[c][k] - delta[3 * c + k]).abs() < tol, "{kind:?}/{parts}: camera {c}");
                }
            }
            for q in 0..14 {
                for k in 0..2 {
                    assert!(
                        (dpt[q][k] - delta[nc + 2 * q + k]).abs() < tol,
                        "{kind:?}/{parts}: point {q}"
                    );
                }
            }
            let m = -(gd + 0.5 * jd2);
            assert!((m - model).abs() < 1e-9 * model.abs(), "{kind:?}: model {m} vs {model}");
        }
    }
}

#[test]
fn structure_counts_pairs_and_blocks() {
    let (st, _, _, _, pairs) = problem();
    assert_eq!(st.obs_index.len(), pairs.len());
    // Rows are sorted, diagonal first, and the slot of each pair is its block.
    for jrow in 0..6 {
        let cols = &st.block_col[st.row_start[jrow]..st.row_start[jrow + 1]];
        assert_eq!(cols[0] as usize, jrow);
        assert!(cols.windows(2).all(|w| w[0] < w[1]));
    }
    for i in 0..14 {
        let cams = &st.obs_camera[st.point_start[i]..st.point_start[i + 1]];
        let k = cams.len();
        let slots = &st.pair_slot[st.pair_start[i]..st.pair_start[i + 1]];
        assert_eq!(slots.len(), k * (k + 1) / 2);
        let mut at = 0;
        for a in 0..k {
            for b in a..k {
                let slot = slots[at] as usize;
                assert!(st.row_start[cams[a] as usize] <= slot && slot < st.row_start[cams[a] as usize + 1]);
                assert_eq!(st.block_col[slot], cams[b]);
                at += 1;
            }
        }
    }
    assert!(matches!(
        BipartiteStructure::new(2, 2, &[(0, 1), (2, 0)]),
        Err(crate::LsqError::ObservationOutOfRange {
            observation: 1,
            camera: 2,
            point: 0
        })
    ));
}

#[test]
fn cofactor_blocks_equal_the_dense_inverse_with_fixed_parameters() {
    use super::bipartite_covariance;
    let (st, toy, cams, pts, pairs) = problem();
    // Camera 5 sees one point only: held fixed, as a datum would be.
    let fixed: Vec<(usize, usize)> = (0..3).map(|k| (5, k)).collect();
    let cov = bipartite_covariance(&st, &toy, &cams, &pts, &fixed).unwrap();
    let (nc, np) = (5 * 3, 14 * 2);
    let mut j = DMatrix::<f64>::zeros(2 * pairs.len(), nc + np);
    for (k, &(c, q)) in pairs.iter().enumerate() {
        let (mut jc, mut jp) = (SMatrix::zeros(), SMatrix::zeros());
        toy.evaluate(k, &cams[c], &pts[q], Some((&mut jc, &mut jp))).unwrap();
        if c < 5 {
            j.view_mut((2 * k, 3 * c), (2, 3)).copy_from(&jc);
        }
        j.view_mut((2 * k, nc + 2 * q), (2, 2)).copy_from(&jp);
    }
    let q = (j.transpose() * &j).try_inverse().unwrap();
    let scale = q.amax();
    for c in 0..6 {
        for r in 0..3 {
            for s in 0..3 {
                let want = if c < 5 { q[(3 * c + r, 3 * c + s)] } else { 0.0 };
                assert!((cov.cameras[c][(r, s)] - want).abs() < 1e-9 * scale, "camera {c}");
            }
        }
    }
    for p in 0..14 {
        for r in 0..2 {
            for s in 0..2 {
                let want = q[(nc + 2 * p + r, nc + 2 * p + s)];
                assert!(
                    (cov.points[p].unwrap()[(r, s)] - want).abs() < 1e-9 * scale,
                    "point {p}"
                );
            }
        }
    }
    // Without the datum the system is singular: an error, not a number.
    assert!(bipartite_covariance(&st, &toy, &cams, &pts, &[]).is_err());
}
