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
//!
//! Speed: the rows are formed and summed in the camera frame (see
//! [`RowBlock`]), four points at a time in explicit vector kernels (see
//! [`four_lanes`]).

// Fixed-size loops index several arrays by the same index on purpose
// (lanes of a block, entries of the 6×6 system).
#![allow(clippy::needless_range_loop)]

use super::TaskError;
use crate::adjust::approximate::{resect_approximately, ApproximationMethod};
use crate::ExteriorOrientation;
use colinear_geometry::estimate::{p3p, vertical_photo_similarity, EstimateError};
use colinear_geometry::rotation::{Opk, Rotation};
use colinear_geometry::{InteriorOrientation, Matrix3, RotationMatrix, Vector2, Vector3};
use nalgebra::{SMatrix, SVector};

#[macro_use]
mod layout;
mod kernels;
mod statistics;

use kernels::*;
use layout::*;
use rayon::prelude::*;
use statistics::statistics;

pub(super) type Matrix6 = SMatrix<f64, 6, 6>;
pub(super) type Vector6 = SVector<f64, 6>;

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
    /// Baarda's w = v / (σ √r) per point; None where r ≈ 0 (uncontrolled).
    pub w: Vec<[Option<f64>; 2]>,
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
    resect_exterior_in(&mut Scratch::default(), io, points, xy, sigma)
}

/// Resects many photos in parallel; results in input order.
pub fn resect_exterior_batch(
    inputs: &[super::ResectionInput<'_>],
    sigma: f64,
) -> Vec<Result<ExteriorResection, TaskError>> {
    inputs
        .par_iter()
        .map_init(Scratch::default, |s, i| {
            let io = i.camera.interior().ok_or(TaskError::PhotogrammetricOnly {
                task: "fixed-size resection",
                model: i.camera.kind().name(),
            })?;
            resect_exterior_in(s, io, i.points, i.xy, sigma)
        })
        .collect()
}

/// [`resect_exterior`] with its work arrays supplied (one per thread in a batch).
fn resect_exterior_in(
    scratch: &mut Scratch,
    io: &InteriorOrientation,
    points: &[Vector3],
    xy: &[Vector2<f64>],
    sigma: f64,
) -> Result<ExteriorResection, TaskError> {
    super::check_control(points, xy, sigma, 3)?;
    scratch.load(points, xy);
    let mut adjust = |r: &Matrix3, c: &Vector3, method| adjust(scratch, io, points, sigma, r, c, method);
    // Cheap candidates first; each is accepted only if Gauss–Newton from it
    // converges to a solution whose residuals are at the level of sigma.
    let accept = |r: &ExteriorResection| r.sigma0.is_none_or(|s| s < 1e3);
    if let Ok((r, c)) = vertical_photo_similarity(points, xy, io) {
        if let Ok(res) = adjust(&r, &c, ApproximationMethod::VerticalSimilarity) {
            if accept(&res) {
                return Ok(res);
            }
        }
    }
    let (i, j, k) = spread_triple(xy);
    let mut first_error = None;
    for (r, c) in p3p(io, &[points[i], points[j], points[k]], &[xy[i], xy[j], xy[k]]) {
        match adjust(&r, &c, ApproximationMethod::P3p) {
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
    adjust(eo.object_from_photo.as_matrix(), &eo.centre_in_object, method)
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

/// Gauss–Newton from (object_from_photo, centre) with the statistics; the
/// control is in `scratch` (loaded from `points`).
fn adjust(
    scratch: &mut Scratch,
    io: &InteriorOrientation,
    points: &[Vector3],
    sigma: f64,
    object_from_photo: &Matrix3,
    centre: &Vector3,
    method: ApproximationMethod,
) -> Result<ExteriorResection, TaskError> {
    let n = points.len();
    let Scratch { input, rows, leverage } = scratch;
    let rows = &mut rows[..input.len()];
    let rot = RotationMatrix::new(*object_from_photo)?;
    let opk0 = Opk::try_from_matrix(rot.as_matrix())?;
    let mut x = Vector6::new(opk0.omega, opk0.phi, opk0.kappa, centre.x, centre.y, centre.z);
    let plain = io.distortion.is_zero();
    if !plain {
        rows.fill(ZERO_ROWS);
    }
    let mean = points.iter().sum::<Vector3>() / n as f64;
    let reach = (centre - mean).norm();
    let mut iterations = 0;
    let arch = pulp::Arch::new();
    let not_converged = || TaskError::NotConverged {
        task: "resection",
        why: "degenerate control?",
    };
    let singular = || {
        TaskError::NoApproximation(EstimateError::Degenerate(
            "normal equations of the resection are singular (collinear control?)",
        ))
    };
    let (chol, t_inv, step, converged) = loop {
        iterations += 1;
        let opk = Opk::new(x[0], x[1], x[2]);
        let r_t = opk.matrix().transpose();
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
        // The packed loops run with the widest vector unit the processor
        // has (pulp detects it once); the arithmetic is the same in every
        // variant (the same fused multiply-adds, the same order of sums), so
        // results do not depend on it.
        let step = Step {
            distorted: !plain,
            io,
            input,
            rows,
            rt: &r_t,
            c: &c,
        };
        let (n_local, g_local, in_front) = match arch.dispatch(step) {
            Some(normals) => normals,
            None => {
                linearize_distorted(io, points, input, rows, &r_t, &c)?;
                let (nm, g) = arch.dispatch(Normals(rows));
                (nm, g, true)
            }
        };
        if !in_front {
            let behind = (0..n)
                .find(|&i| !(rows[i / L].depth[i % L] < 0.0 && rows[i / L].depth[i % L].is_finite()))
                .unwrap_or(0);
            return Err(TaskError::Behind {
                item: "control point",
                index: behind,
            });
        }
        // With A = B T, T = diag(Ξ, Rᵀ): N = Tᵀ (Σ bᵢᵀbᵢ) T and g = Tᵀ Σ bᵢᵀvᵢ,
        // so the step −N⁻¹g is T⁻¹ of the camera-frame step, T⁻¹ = diag(Ξ⁻¹, R).
        let xi_m = Matrix3::from_columns(&xi);
        let Some(xi_inv) = xi_m.try_inverse().filter(|_| xi_m.determinant().abs() > 1e-12) else {
            return Err(TaskError::GimbalLock);
        };
        let chol = nalgebra::Cholesky::new(n_local).ok_or_else(singular)?;
        let step = -chol.solve(&g_local);
        let mut t_inv = Matrix6::zeros();
        t_inv.fixed_view_mut::<3, 3>(0, 0).copy_from(&xi_inv);
        t_inv.fixed_view_mut::<3, 3>(3, 3).copy_from(&r_t.transpose());
        let delta = t_inv * step;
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
            break (chol, t_inv, step, true);
        }
        if iterations >= MAX_ITERATIONS {
            break (chol, t_inv, step, false);
        }
    };
    if !converged {
        return Err(not_converged());
    }
    let opk = Opk::new(x[0], x[1], x[2]);
    let eo = ExteriorOrientation {
        centre_in_object: Vector3::new(x[3], x[4], x[5]),
        object_from_photo: RotationMatrix::new(opk.matrix())?,
    };
    let s = statistics(&arch, rows, leverage, &chol, &t_inv, &step, sigma, n)?;
    Ok(ExteriorResection {
        eo,
        opk: [x[0], x[1], x[2]],
        covariance: s.covariance,
        sigma0: s.sigma0,
        redundancy: s.redundancy,
        residuals: s.residuals,
        redundancy_numbers: s.redundancy_numbers,
        w: s.w,
        iterations,
        method,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use colinear_geometry::photo_from_photo_space;
    use pulp::WithSimd;

    /// The packed step compiled for the processor's vector unit gives the
    /// same bits as the same code on pulp's portable lanes (fused
    /// multiply-adds in both, the same order of sums), so results never
    /// depend on the machine.
    #[test]
    fn the_dispatched_step_equals_the_scalar_one_bit_for_bit() {
        let io = InteriorOrientation::new(152.0, 0.01, -0.02).expect("io");
        let points: Vec<Vector3> = (0..11)
            .map(|i| {
                let t = i as f64;
                Vector3::new(
                    97.0 * t.sin() * 7.0,
                    83.0 * (1.3 * t).cos() * 8.0,
                    10.0 * (0.7 * t).sin(),
                )
            })
            .collect();
        let xy: Vec<Vector2<f64>> = (0..11)
            .map(|i| Vector2::new(i as f64 - 5.0, 3.0 - 0.5 * i as f64))
            .collect();
        let r_t = Opk::new(0.02, -0.04, 0.7).matrix().transpose();
        let c = Vector3::new(12.0, -30.0, 1500.0);
        let step = |simd: Option<pulp::Scalar>| {
            let mut s = Scratch::default();
            s.load(&points, &xy);
            let Scratch { input, rows, .. } = &mut s;
            let op = Step {
                distorted: false,
                io: &io,
                input,
                rows,
                rt: &r_t,
                c: &c,
            };
            let (n, g, in_front) = match simd {
                Some(scalar) => op.with_simd(scalar),
                None => pulp::Arch::new().dispatch(op),
            }
            .expect("the distortion-free step always decides");
            (n, g, in_front, s.rows.iter().map(|o| o.b).collect::<Vec<_>>())
        };
        let (n1, g1, f1, b1) = step(None);
        let (n2, g2, f2, b2) = step(Some(pulp::Scalar));
        assert!(f1 && f2);
        assert!(
            n1.iter().zip(n2.iter()).all(|(a, b)| a.to_bits() == b.to_bits()),
            "{n1} vs {n2}"
        );
        assert!(g1.iter().zip(g2.iter()).all(|(a, b)| a.to_bits() == b.to_bits()));
        assert!(b1
            .iter()
            .flatten()
            .flatten()
            .flatten()
            .zip(b2.iter().flatten().flatten().flatten())
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        // And the sums are those of the plain formula, point by point.
        let n_ref: Matrix6 = (0..11).fold(Matrix6::zeros(), |acc, i| {
            let o = &s_rows(&b1, i);
            acc + o.transpose() * o
        });
        assert!((n1 - n_ref).abs().max() <= 1e-12 * n_ref.abs().max());
    }

    /// A control point behind the photo is named, with and without lens
    /// distortion: the four-lane kernels hand such a block to the
    /// point-by-point path, which names the point.
    #[test]
    fn a_point_behind_the_photo_is_named() {
        use colinear_geometry::BrownDistortion;
        let r = Opk::new(0.01, -0.02, 0.4).matrix();
        let c = Vector3::new(5.0, -3.0, 1500.0);
        let mut points: Vec<Vector3> = (0..9)
            .map(|i| Vector3::new(100.0 * (i % 3) as f64 - 100.0, 100.0 * (i / 3) as f64 - 100.0, 0.0))
            .collect();
        points[6].z = 3000.0;
        let xy = vec![Vector2::new(1.0, 2.0); 9];
        for distortion in [
            BrownDistortion::default(),
            BrownDistortion {
                k1: 2e-8,
                ..Default::default()
            },
        ] {
            let mut io = InteriorOrientation::new(152.0, 0.0, 0.0).expect("io");
            io.distortion = distortion;
            let mut s = Scratch::default();
            s.load(&points, &xy);
            let e = adjust(&mut s, &io, &points, 0.005, &r, &c, ApproximationMethod::P3p)
                .unwrap_err()
                .to_string();
            assert!(e.contains("control point 6 lies behind"), "{e}");
        }
    }

    /// The lens-distortion kernel (Newton from the measured point) against
    /// the point-by-point path it replaces: the same rows and residuals.
    #[test]
    fn the_distortion_kernel_equals_the_point_by_point_path() {
        use colinear_geometry::BrownDistortion;
        let mut io = InteriorOrientation::new(152.0, 0.01, -0.02).expect("io");
        io.distortion = BrownDistortion {
            k1: 3e-8,
            k2: -1e-13,
            k3: 1e-19,
            p1: 2e-7,
            p2: -1e-7,
            // Fraser's affinity and the aspect go through the same lanes.
            b1: 3e-4,
            b2: -2e-4,
            aspect: 1e-4,
        };
        let r_t = Opk::new(0.02, -0.04, 0.7).matrix().transpose();
        let c = Vector3::new(12.0, -30.0, 1500.0);
        let points: Vec<Vector3> = (0..11)
            .map(|i| {
                let t = i as f64;
                Vector3::new(700.0 * t.sin(), 650.0 * (1.3 * t).cos(), 10.0 * (0.7 * t).sin())
            })
            .collect();
        // Measured points near (not at) their images, as in an iteration.
        let xy: Vec<Vector2<f64>> = points
            .iter()
            .enumerate()
            .map(|(i, x)| {
                let (q, _) = photo_from_photo_space(&io, &(r_t * (x - c))).expect("in front");
                q + Vector2::new(0.3, -0.2) * (i as f64 / 11.0)
            })
            .collect();
        let mut lanes = Scratch::default();
        lanes.load(&points, &xy);
        let mut reference = Scratch::default();
        reference.load(&points, &xy);
        reference.rows.fill(ZERO_ROWS);
        let Scratch { input, rows, .. } = &mut lanes;
        let step = Step {
            distorted: true,
            io: &io,
            input,
            rows,
            rt: &r_t,
            c: &c,
        };
        assert!(pulp::Arch::new().dispatch(step).is_some());
        {
            let Scratch { input, rows, .. } = &mut reference;
            linearize_distorted(&io, &points, input, rows, &r_t, &c).expect("in front");
        }
        for i in 0..11 {
            let (a, b) = (&lanes.rows[i / L], &reference.rows[i / L]);
            for row in 0..2 {
                let dv = (a.v[row][i % L] - b.v[row][i % L]).abs();
                assert!(dv < 1e-10, "point {i}: residual differs by {dv}");
                for k in 0..6 {
                    let (x, y) = (a.b[row][k][i % L], b.b[row][k][i % L]);
                    assert!(
                        (x - y).abs() <= 1e-9 * y.abs().max(1.0),
                        "point {i} ({row}, {k}): {x} vs {y}"
                    );
                }
            }
        }
        // The same bits on the portable four-lane emulation.
        let mut emulated = Scratch::default();
        emulated.load(&points, &xy);
        let Scratch { input, rows, .. } = &mut emulated;
        let step = Step {
            distorted: true,
            io: &io,
            input,
            rows,
            rt: &r_t,
            c: &c,
        };
        assert!(pulp::WithSimd::with_simd(step, pulp::Scalar).is_some());
        let bits = |s: &Scratch| -> Vec<u64> {
            s.rows
                .iter()
                .flat_map(|o| o.b.iter().flatten().flatten().chain(o.v.iter().flatten()))
                .map(|v| v.to_bits())
                .collect()
        };
        assert_eq!(bits(&lanes), bits(&emulated));
    }

    /// The two 6-rows of point `i` from the blocks.
    fn s_rows(b: &[[[Lanes; 6]; 2]], i: usize) -> SMatrix<f64, 2, 6> {
        SMatrix::<f64, 2, 6>::from_fn(|r, k| b[i / L][r][k][i % L])
    }
}
