//! The minimal resection from three control points: Grunert's solution
//! (1841) in the formulation of Haralick et al. (1994), "Review and analysis
//! of solutions of the three point perspective pose estimation problem",
//! IJCV 13(3): a quartic in the ratio of two ray lengths.

use super::{similarity_3d, EstimateError};
use crate::{project_with_matrix, InteriorOrientation, Matrix3, Vector2, Vector3};
use nalgebra::Matrix4;

/// Real roots of `a4 v⁴ + a3 v³ + a2 v² + a1 v + a0`, from the companion
/// matrix's eigenvalues, each polished by Newton steps.
fn quartic_roots(c: [f64; 5]) -> Vec<f64> {
    let [a4, a3, a2, a1, a0] = c;
    if a4.abs() < 1e-300 {
        return Vec::new();
    }
    let m = Matrix4::new(
        -a3 / a4,
        -a2 / a4,
        -a1 / a4,
        -a0 / a4,
        1.0,
        0.0,
        0.0,
        0.0,
        0.0,
        1.0,
        0.0,
        0.0,
        0.0,
        0.0,
        1.0,
        0.0,
    );
    let f = |v: f64| (((a4 * v + a3) * v + a2) * v + a1) * v + a0;
    let df = |v: f64| ((4.0 * a4 * v + 3.0 * a3) * v + 2.0 * a2) * v + a1;
    let Some(eigenvalues) = crate::linalg::complex_eigenvalues4(m) else {
        return Vec::new();
    };
    let mut roots: Vec<f64> = eigenvalues
        .iter()
        .filter(|z| z.im.abs() <= 1e-6 * (1.0 + z.re.abs()))
        .map(|z| {
            let mut v = z.re;
            for _ in 0..5 {
                let d = df(v);
                if d.abs() < 1e-300 {
                    break;
                }
                v -= f(v) / d;
            }
            v
        })
        .collect();
    roots.sort_by(f64::total_cmp);
    roots.dedup_by(|a, b| (*a - *b).abs() < 1e-12 * (1.0 + a.abs()));
    roots
}

/// Up to four orientations (R, X0) that map three control points onto
/// their measured photo coordinates exactly, all in front of the photo.
pub fn p3p(io: &InteriorOrientation, points: &[Vector3; 3], xy: &[Vector2<f64>; 3]) -> Vec<(Matrix3, Vector3)> {
    let j: Vec<Vector3> = xy
        .iter()
        .map(|q| {
            let r = io.reduced_ideal_from_photo(q);
            Vector3::new(r.x, r.y, -io.c).normalize()
        })
        .collect();
    let (p1, p2, p3) = (points[0], points[1], points[2]);
    let (a, b, c) = ((p2 - p3).norm(), (p1 - p3).norm(), (p1 - p2).norm());
    if a < 1e-12 || b < 1e-12 || c < 1e-12 {
        return Vec::new();
    }
    let (ca, cb, cg) = (j[1].dot(&j[2]), j[0].dot(&j[2]), j[0].dot(&j[1]));
    let (a2, b2, c2) = (a * a, b * b, c * c);
    let k = (a2 - c2) / b2;
    let coeffs = [
        (k - 1.0).powi(2) - 4.0 * c2 / b2 * ca * ca,
        4.0 * (k * (1.0 - k) * cb - (1.0 - (a2 + c2) / b2) * ca * cg + 2.0 * c2 / b2 * ca * ca * cb),
        2.0 * (k * k - 1.0 + 2.0 * k * k * cb * cb + 2.0 * (b2 - c2) / b2 * ca * ca
            - 4.0 * (a2 + c2) / b2 * ca * cb * cg
            + 2.0 * (b2 - a2) / b2 * cg * cg),
        4.0 * (-k * (1.0 + k) * cb + 2.0 * a2 / b2 * cg * cg * cb - (1.0 - (a2 + c2) / b2) * ca * cg),
        (1.0 + k).powi(2) - 4.0 * a2 / b2 * cg * cg,
    ];
    let mut out = Vec::new();
    for v in quartic_roots(coeffs) {
        let den = 2.0 * (cg - v * ca);
        if v <= 0.0 || den.abs() < 1e-15 {
            continue;
        }
        let u = ((k - 1.0) * v * v - 2.0 * k * cb * v + 1.0 + k) / den;
        let s1sq = b2 / (1.0 + v * v - 2.0 * v * cb);
        if u <= 0.0 || s1sq <= 0.0 {
            continue;
        }
        let s1 = s1sq.sqrt();
        let q = [j[0] * s1, j[1] * (u * s1), j[2] * (v * s1)];
        // P = R Q + X0 (Q in the photo frame).
        if let Ok((_, r, t)) = similarity_3d(&q, points) {
            out.push((r, t));
        }
    }
    out
}

/// Three well-spread points of `xy` (n ≥ 3): the largest triangle for up
/// to 40 points (n³/6 areas), else in three linear passes a point far from
/// the centroid, the point farthest from it, and the point farthest from
/// the line through both (a well-spread triangle, not the largest: the
/// tests find at least a quarter of the largest area). The search for the largest triangle over all triples made a
/// resection of 20,000 points take seconds.
fn spread_triangle(xy: &[Vector2<f64>]) -> (usize, usize, usize) {
    let n = xy.len();
    let area = |i: usize, j: usize, k: usize| (xy[j] - xy[i]).perp(&(xy[k] - xy[i])).abs();
    if n <= 40 {
        let mut best = (0, 1, 2, -1.0);
        for i in 0..n {
            for j in i + 1..n {
                for k in j + 1..n {
                    let a = area(i, j, k);
                    if a > best.3 {
                        best = (i, j, k, a);
                    }
                }
            }
        }
        return (best.0, best.1, best.2);
    }
    let farthest = |from: Vector2<f64>| {
        (0..n)
            .max_by(|&a, &b| (xy[a] - from).norm_squared().total_cmp(&(xy[b] - from).norm_squared()))
            .unwrap_or(0)
    };
    let centroid = xy.iter().sum::<Vector2<f64>>() / n as f64;
    let i = farthest(centroid);
    let j = farthest(xy[i]);
    let k = (0..n)
        .max_by(|&a, &b| area(i, j, a).total_cmp(&area(i, j, b)))
        .unwrap_or(0);
    (i, j, k)
}

/// Resection from n ≥ 3 points: P3P on three well-spread points, the
/// solution chosen by the smallest reprojection error over all n points
/// (with exactly 3 points the choice among up to four solutions is the
/// first in front of the photo; a fourth point removes the ambiguity).
pub fn p3p_resection(
    io: &InteriorOrientation,
    points: &[Vector3],
    xy: &[Vector2<f64>],
) -> Result<(Matrix3, Vector3), EstimateError> {
    let n = points.len().min(xy.len());
    if n < 3 {
        return Err(EstimateError::TooFewPoints { got: n, needed: 3 });
    }
    let (i, j, k) = spread_triangle(&xy[..n]);
    let sols = p3p(io, &[points[i], points[j], points[k]], &[xy[i], xy[j], xy[k]]);
    let score = |r: &Matrix3, c: &Vector3| -> f64 {
        points[..n]
            .iter()
            .zip(&xy[..n])
            .map(|(x, q)| {
                project_with_matrix(io, r, c, x)
                    .map(|p| (p - q).norm_squared())
                    .unwrap_or(f64::INFINITY)
            })
            .sum()
    };
    sols.into_iter()
        .map(|(r, c)| (score(&r, &c), r, c))
        .filter(|(s, _, _)| s.is_finite())
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, r, c)| (r, c))
        .ok_or(EstimateError::Degenerate("no P3P solution in front of the photo"))
}

#[cfg(test)]
mod spread_tests {
    use super::*;

    /// Beyond 40 points the linear choice spans at least a quarter of the
    /// largest triangle (checked against every triple).
    #[test]
    fn the_linear_triangle_spans_a_quarter_of_the_largest() {
        let mut seed = 3u64;
        let mut rnd = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for case in 0..20 {
            let n = 41 + case * 3;
            let stretch = 1.0 + case as f64;
            let xy: Vec<Vector2<f64>> = (0..n)
                .map(|_| Vector2::new(100.0 * rnd() * stretch, 100.0 * rnd()))
                .collect();
            let area = |i: usize, j: usize, k: usize| (xy[j] - xy[i]).perp(&(xy[k] - xy[i])).abs();
            let mut largest = 0.0f64;
            for i in 0..n {
                for j in i + 1..n {
                    for k in j + 1..n {
                        largest = largest.max(area(i, j, k));
                    }
                }
            }
            let (i, j, k) = spread_triangle(&xy);
            assert!(
                area(i, j, k) >= 0.25 * largest,
                "case {case}: {} of {largest}",
                area(i, j, k)
            );
        }
    }
}
