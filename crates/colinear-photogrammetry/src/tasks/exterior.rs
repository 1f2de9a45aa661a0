//! Space resection of the exterior orientation alone, at hardware speed:
//! six unknowns (ω, φ, κ, X0, Y0, Z0) in fixed-size Gauss–Newton with the
//! rotation derivatives computed once per iteration, the interior
//! orientation held fixed, and the full statistics of the adjustment
//! (σ0, covariance, residuals, redundancy numbers, Baarda's w) from the last
//! linearisation. [`resect`](super::resect) is the general path it is
//! tested against (same solution, same statistics).
//!
//! Approximations: the vertical-photo similarity when it is consistent
//! (the aerial case), else Grunert's P3P on three well-spread points, else
//! the general approximation methods.

use super::TaskError;
use crate::adjust::approximate::{resect_approximately, ApproximationMethod};
use crate::ExteriorOrientation;
use colinear_geometry::estimate::{p3p, vertical_photo_similarity, EstimateError};
use colinear_geometry::rotation::{Opk, Rotation};
use colinear_geometry::{photo_from_photo_space, InteriorOrientation, Matrix3, RotationMatrix, Vector2, Vector3};
use nalgebra::{SMatrix, SVector};
use rayon::prelude::*;

type Matrix6 = SMatrix<f64, 6, 6>;
type Vector6 = SVector<f64, 6>;

/// A resection of the exterior orientation with its statistics.
#[derive(Debug, Clone)]
pub struct ExteriorResection {
    /// The adjusted exterior orientation.
    pub eo: ExteriorOrientation,
    /// ω, φ, κ (radians) of `eo`: the unknowns of the adjustment.
    pub opk: [f64; 3],
    /// Covariance of (ω, φ, κ, X0, Y0, Z0): σ0² Qxx when r > 0, else the a
    /// priori σ² Qxx.
    pub covariance: Matrix6,
    /// sigma0 (a posteriori, unitless) when r > 0.
    pub sigma0: Option<f64>,
    /// Redundancy r = 2n − 6.
    pub redundancy: i64,
    /// Residuals v = computed − measured per point.
    pub residuals: Vec<Vector2<f64>>,
    /// Redundancy numbers of x and y per point.
    pub redundancy_numbers: Vec<[f64; 2]>,
    /// Baarda's w = v / (σ √r) per point (0 where r ≈ 0).
    pub w: Vec<[f64; 2]>,
    /// Gauss–Newton iterations.
    pub iterations: usize,
    /// How the approximation was found.
    pub method: ApproximationMethod,
}

/// Iteration limit of the fixed-size resection.
const MAX_ITERATIONS: usize = 30;

/// Resects the exterior orientation of one photo from ≥ 3 control points;
/// `sigma` is the a-priori sigma of the photo coordinates (photo units).
pub fn resect_exterior(
    io: &InteriorOrientation,
    points: &[Vector3],
    xy: &[Vector2<f64>],
    sigma: f64,
) -> Result<ExteriorResection, TaskError> {
    let n = points.len();
    if n != xy.len() {
        return Err(TaskError::Input(format!("{n} points but {} photo points", xy.len())));
    }
    if n < 3 {
        return Err(TaskError::TooFewPoints { got: n, needed: 3 });
    }
    if !(sigma.is_finite() && sigma > 0.0) {
        return Err(TaskError::Input(format!("sigma {sigma} must be > 0")));
    }
    if let Some(i) = (0..n).find(|&i| !(points[i].iter().all(|v| v.is_finite()) && xy[i].iter().all(|v| v.is_finite())))
    {
        return Err(TaskError::Input(format!("point {i}: coordinates not finite")));
    }
    // Cheap candidates first; each is accepted only if Gauss–Newton from it
    // converges to a solution whose residuals are at the level of sigma.
    let accept = |r: &ExteriorResection| r.sigma0.is_none_or(|s| s < 1e3);
    if let Ok((r, c)) = vertical_photo_similarity(points, xy, io) {
        if let Ok(res) = adjust(io, points, xy, sigma, &r, &c, ApproximationMethod::VerticalSimilarity) {
            if accept(&res) {
                return Ok(res);
            }
        }
    }
    let (i, j, k) = spread_triple(xy);
    let mut first_error = None;
    for (r, c) in p3p(io, &[points[i], points[j], points[k]], &[xy[i], xy[j], xy[k]]) {
        match adjust(io, points, xy, sigma, &r, &c, ApproximationMethod::P3p) {
            Ok(res) if accept(&res) => return Ok(res),
            Ok(_) => {}
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    let (eo, method) = resect_approximately(io, points, xy).ok_or_else(|| {
        first_error.unwrap_or(TaskError::NoApproximation(EstimateError::Degenerate(
            "no method applies",
        )))
    })?;
    adjust(
        io,
        points,
        xy,
        sigma,
        eo.cam_to_object.as_matrix(),
        &eo.centre_in_object,
        method,
    )
}

/// Resects many photos in parallel; results in input order.
pub fn resect_exterior_batch(
    inputs: &[super::ResectionInput<'_>],
    sigma: f64,
) -> Vec<Result<ExteriorResection, TaskError>> {
    inputs
        .par_iter()
        .map(|i| resect_exterior(i.io, i.points, i.xy, sigma))
        .collect()
}

/// Three points spanning a large triangle in the photo, in O(n): the one
/// farthest from the centroid, the one farthest from it, and the one
/// farthest from the line through both.
fn spread_triple(xy: &[Vector2<f64>]) -> (usize, usize, usize) {
    let m = xy.iter().sum::<Vector2<f64>>() / xy.len() as f64;
    let far = |from: &dyn Fn(&Vector2<f64>) -> f64, skip: &[usize]| {
        (0..xy.len())
            .filter(|i| !skip.contains(i))
            .max_by(|&a, &b| from(&xy[a]).total_cmp(&from(&xy[b])))
            .unwrap_or(0)
    };
    let i = far(&|q| (q - m).norm_squared(), &[]);
    let j = far(&|q| (q - xy[i]).norm_squared(), &[i]);
    let d = xy[j] - xy[i];
    let k = far(&|q| d.perp(&(q - xy[i])).abs(), &[i, j]);
    (i, j, k)
}

/// The upper triangle of `N = Σ aᵢᵀ aᵢ`: the rotation rows (0..3) in one
/// pass, the centre rows (3..6) in another.
fn normal_upper(n: &mut Matrix6, g: &mut Vector6, a: &[SMatrix<f64, 2, 6>], v: &[Vector2<f64>]) {
    let mut top = [[0.0; 6]; 3];
    for ai in a {
        for r in 0..3 {
            for c in r..6 {
                top[r][c] += ai[(0, r)] * ai[(0, c)] + ai[(1, r)] * ai[(1, c)];
            }
        }
    }
    let mut bottom = [[0.0; 6]; 3];
    let mut gs = [0.0; 6];
    for (ai, vi) in a.iter().zip(v) {
        for r in 3..6 {
            for c in r..6 {
                bottom[r - 3][c] += ai[(0, r)] * ai[(0, c)] + ai[(1, r)] * ai[(1, c)];
            }
        }
        for (r, gr) in gs.iter_mut().enumerate() {
            *gr += ai[(0, r)] * vi.x + ai[(1, r)] * vi.y;
        }
    }
    *g = Vector6::from(gs);
    for r in 0..3 {
        for c in r..6 {
            n[(r, c)] = top[r][c];
        }
        for c in r + 3..6 {
            n[(r + 3, c)] = bottom[r][c];
        }
    }
}

/// Gauss–Newton from (cam_to_object, centre) with the statistics.
fn adjust(
    io: &InteriorOrientation,
    points: &[Vector3],
    xy: &[Vector2<f64>],
    sigma: f64,
    cam_to_object: &Matrix3,
    centre: &Vector3,
    method: ApproximationMethod,
) -> Result<ExteriorResection, TaskError> {
    let n = points.len();
    let rot = RotationMatrix::new(*cam_to_object).map_err(|e| TaskError::Input(e.to_string()))?;
    let opk0 = Opk::try_from_matrix(rot.as_matrix()).map_err(|e| TaskError::Input(e.to_string()))?;
    let mut x = Vector6::new(opk0.omega, opk0.phi, opk0.kappa, centre.x, centre.y, centre.z);
    let plain = io.distortion.is_zero();
    let mean = points.iter().sum::<Vector3>() / n as f64;
    let reach = (centre - mean).norm();
    let mut a = vec![SMatrix::<f64, 2, 6>::zeros(); n];
    let mut v = vec![Vector2::zeros(); n];
    let mut iterations = 0;
    let not_converged = || TaskError::Input("the resection did not converge (degenerate control?)".into());
    let (chol, converged) = loop {
        iterations += 1;
        let opk = Opk::new(x[0], x[1], x[2]);
        let r = opk.matrix();
        let r_t = r.transpose();
        // Rᵀ ∂R/∂θₖ is skew for any parameterisation: [ξₖ]×, so
        // ∂p/∂θₖ = (∂R/∂θₖ)ᵀ d = −ξₖ × p, three cross products per point.
        // With opk's derivatives (rotation/opk.rs: ∂R/∂ω = [e_x]× R,
        // ∂R/∂φ = [R_x(ω) e_y]× R, ∂R/∂κ = R [e_z]×): ξ_ω = Rᵀ e_x,
        // ξ_φ = Rᵀ (0, cos ω, sin ω), ξ_κ = e_z — no trigonometry beyond R's.
        let (so, co) = x[0].sin_cos();
        let xi = [
            r_t.column(0).into_owned(),
            r_t * Vector3::new(0.0, co, so),
            Vector3::z(),
        ];
        let c = Vector3::new(x[3], x[4], x[5]);
        let mut nm = Matrix6::zeros();
        let mut g = Vector6::zeros();
        for i in 0..n {
            let d = points[i] - c;
            let p = r_t * d;
            let (q, ai) = if plain {
                // The chapter's formulas written out: x = x0 − c Nx/D, y = y0 − c Ny/D.
                if p.z.is_nan() || p.z >= 0.0 || !p.z.is_finite() {
                    return Err(TaskError::Input(format!("control point {i} lies behind the photo")));
                }
                let id = 1.0 / p.z;
                let (xu, yu) = (-io.c * p.x * id, -io.c * p.y * id);
                let (ax, az, by) = (-io.c * id, -xu * id, -yu * id);
                let mut ai = SMatrix::<f64, 2, 6>::zeros();
                for k in 0..3 {
                    let dp = p.cross(&xi[k]);
                    ai[(0, k)] = ax * dp.x + az * dp.z;
                    ai[(1, k)] = ax * dp.y + by * dp.z;
                    ai[(0, 3 + k)] = -(ax * r_t[(0, k)] + az * r_t[(2, k)]);
                    ai[(1, 3 + k)] = -(ax * r_t[(1, k)] + by * r_t[(2, k)]);
                }
                (Vector2::new(io.x0 + xu, io.y0 + yu), ai)
            } else {
                let (q, dq_dp) = photo_from_photo_space(io, &p)
                    .map_err(|_| TaskError::Input(format!("control point {i} lies behind the photo")))?;
                let dp_dtheta = Matrix3::from_columns(&[p.cross(&xi[0]), p.cross(&xi[1]), p.cross(&xi[2])]);
                let rot = dq_dp * dp_dtheta;
                let cen = -(dq_dp * r_t);
                let ai = SMatrix::<f64, 2, 6>::from_fn(
                    |row, col| if col < 3 { rot[(row, col)] } else { cen[(row, col - 3)] },
                );
                (q, ai)
            };
            a[i] = ai;
            v[i] = q - xy[i];
        }
        // N = AᵀA and g = Aᵀv from the stored rows, in two passes of few
        // accumulators each: one fused pass spills most of them to the stack.
        normal_upper(&mut nm, &mut g, &a, &v);
        nm.fill_lower_triangle_with_upper_triangle();
        let chol = nalgebra::Cholesky::new(nm).ok_or(TaskError::NoApproximation(EstimateError::Degenerate(
            "normal equations of the resection are singular (collinear control?)",
        )))?;
        let delta = -chol.solve(&g);
        if !delta.iter().all(|d| d.is_finite()) {
            return Err(not_converged());
        }
        x += delta;
        // Converged when the step is below 1e-8 rad and 1e-8 of the distance
        // to the control: Gauss–Newton's error after such a step is of its
        // square (1e-16), and the statistics from the linearisation one
        // step back are exact to 1e-8 — far below anything the data gives.
        let small = (0..3).all(|k| delta[k].abs() <= 1e-8) && (3..6).all(|k| delta[k].abs() <= 1e-8 * (reach + 1.0));
        if small {
            // v at the solution, to first order in the last (negligible) step.
            for i in 0..n {
                v[i] += a[i] * delta;
            }
            break (chol, true);
        }
        if iterations >= MAX_ITERATIONS {
            break (chol, false);
        }
    };
    if !converged {
        return Err(not_converged());
    }
    let opk = Opk::new(x[0], x[1], x[2]);
    let eo = ExteriorOrientation {
        centre_in_object: Vector3::new(x[3], x[4], x[5]),
        cam_to_object: RotationMatrix::new(opk.matrix()).map_err(|e| TaskError::Input(e.to_string()))?,
    };
    // Unweighted N = AᵀA; with P = I/σ²: Qxx = σ² N⁻¹, Qvv = σ² I − A Qxx Aᵀ.
    let n_inv = chol.inverse();
    let redundancy = 2 * n as i64 - 6;
    let vtpv: f64 = v.iter().map(|r| r.norm_squared()).sum::<f64>() / (sigma * sigma);
    let sigma0 = (redundancy > 0).then(|| (vtpv / redundancy as f64).sqrt());
    let s0sq = sigma0.map_or(1.0, |s| s * s);
    let covariance = n_inv * (s0sq * sigma * sigma);
    let mut redundancy_numbers = Vec::with_capacity(n);
    let mut w = Vec::with_capacity(n);
    for i in 0..n {
        let h = a[i] * n_inv * a[i].transpose();
        let r = [(1.0 - h[(0, 0)]).max(0.0), (1.0 - h[(1, 1)]).max(0.0)];
        redundancy_numbers.push(r);
        let wi = |k: usize| {
            if r[k] > 1e-10 {
                v[i][k] / (sigma * r[k].sqrt())
            } else {
                0.0
            }
        };
        w.push([wi(0), wi(1)]);
    }
    Ok(ExteriorResection {
        eo,
        opk: [x[0], x[1], x[2]],
        covariance,
        sigma0,
        redundancy,
        residuals: v,
        redundancy_numbers,
        w,
        iterations,
        method,
    })
}
