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
            resect_exterior_in(s, i.io, i.points, i.xy, sigma)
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

/// Points per block of the structure-of-arrays layout: every quantity of a
/// block in its own `[f64; L]`, one vector register of AVX2. The kernels
/// work on whole blocks (see [`four_lanes`]).
const L: usize = 4;
type Lanes = [f64; L];

/// `L` control points and their photo coordinates. A short last block is
/// padded with copies of the first point at weight 0.
#[derive(Clone, Copy)]
struct InputBlock {
    point: [Lanes; 3],
    xy: [Lanes; 2],
    weight: Lanes,
}

/// One linearisation of a block in the camera frame: the rows
/// `bᵢ = Dᵢ [[pᵢ]×, −I]` (`Dᵢ = ∂(x, y)/∂p`, p the point in the camera frame)
/// and the residuals computed − measured (both times the weight), and the
/// depth (z in the camera frame) of each point.
///
/// The rows of the unknowns (ω, φ, κ, X0, Y0, Z0) are `aᵢ = bᵢ T` with the
/// per-iteration `T = diag(Ξ, Rᵀ)` (`Ξ` = [ξ_ω ξ_φ ξ_κ]), so the sums over
/// the points are taken in this frame (`N = Tᵀ (Σ bᵢᵀbᵢ) T`) and the points
/// never pay for the transformation.
#[derive(Clone, Copy)]
struct RowBlock {
    b: [[Lanes; 6]; 2],
    v: [Lanes; 2],
    depth: Lanes,
}

const ZERO_ROWS: RowBlock = RowBlock {
    b: [[[0.0; L]; 6]; 2],
    v: [[0.0; L]; 2],
    depth: [-1.0; L],
};

/// Work arrays of one resection, reused across the photos of a thread.
#[derive(Default)]
struct Scratch {
    input: Vec<InputBlock>,
    rows: Vec<RowBlock>,
    leverage: Vec<[Lanes; 2]>,
}

impl Scratch {
    fn load(&mut self, points: &[Vector3], xy: &[Vector2<f64>]) {
        let blocks = points.len().div_ceil(L);
        self.input.clear();
        self.input.extend((0..blocks).map(|b| {
            let mut block = InputBlock {
                point: [[0.0; L]; 3],
                xy: [[0.0; L]; 2],
                weight: [0.0; L],
            };
            for l in 0..L {
                let (i, w) = if b * L + l < points.len() {
                    (b * L + l, 1.0)
                } else {
                    (0, 0.0)
                };
                for k in 0..3 {
                    block.point[k][l] = points[i][k];
                }
                block.xy[0][l] = xy[i].x;
                block.xy[1][l] = xy[i].y;
                block.weight[l] = w;
            }
            block
        }));
        // Every lane is written before it is read; only grow.
        if self.rows.len() < blocks {
            self.rows.resize(blocks, ZERO_ROWS);
        }
    }
}

/// Object to camera frame for the kernels: `p = Rᵀ (X − X0)` of a block,
/// and which of its points lie in front of the photo (finite depth < 0).
struct CameraFrame<S: pulp::Simd> {
    m: [[S::f64s; 3]; 3],
    c: [S::f64s; 3],
}

impl<S: pulp::Simd> CameraFrame<S> {
    #[inline(always)]
    fn new(simd: S, rt: &Matrix3, c: &Vector3) -> Self {
        Self {
            m: std::array::from_fn(|r| std::array::from_fn(|j| simd.splat_f64s(rt[(r, j)]))),
            c: std::array::from_fn(|j| simd.splat_f64s(c[j])),
        }
    }

    #[inline(always)]
    fn point(&self, simd: S, b: &InputBlock) -> ([S::f64s; 3], S::m64s) {
        let d: [S::f64s; 3] = std::array::from_fn(|j| simd.sub_f64s(to_simd::<S>(&b.point[j]), self.c[j]));
        let m = &self.m;
        let p: [S::f64s; 3] = std::array::from_fn(|r| {
            simd.mul_add_f64s(
                m[r][2],
                d[2],
                simd.mul_add_f64s(m[r][1], d[1], simd.mul_f64s(m[r][0], d[0])),
            )
        });
        let front = simd.and_m64s(
            simd.less_than_f64s(p[2], simd.splat_f64s(0.0)),
            simd.greater_than_f64s(p[2], simd.splat_f64s(f64::NEG_INFINITY)),
        );
        (p, front)
    }
}

/// Rows and residuals of the distortion-free model, the chapter's formulas
/// written out: x = x0 − c Nx/D, y = y0 − c Ny/D.
///
/// `rt` is R(ω, φ, κ)ᵀ (object to camera), p = Rᵀ (X − X0). With
/// `D = [[ax, 0, az], [0, ax, by]]` the rows of `D [[p]×, −I]` are
/// `(u × p, −u)` for u = (ax, 0, az) and (0, ax, by).
/// Returns whether every point lies in front of the photo (finite depth < 0).
/// `S` has four f64 lanes (see [`four_lanes`]).
#[inline(always)]
fn linearize_plain<S: pulp::Simd>(
    simd: S,
    io: &InteriorOrientation,
    input: &[InputBlock],
    rows: &mut [RowBlock],
    rt: &Matrix3,
    c: &Vector3,
) -> bool {
    let (ld, st) = (to_simd::<S>, from_simd::<S>);
    let k = |v: f64| simd.splat_f64s(v);
    let frame = CameraFrame::new(simd, rt, c);
    let mc = k(-io.c);
    let mut in_front = simd.less_than_f64s(k(-1.0), k(0.0));
    for (b, o) in input.iter().zip(rows.iter_mut()) {
        let (p, front) = frame.point(simd, b);
        let id = simd.div_f64s(k(1.0), p[2]);
        let xu = simd.mul_f64s(simd.mul_f64s(mc, p[0]), id);
        let yu = simd.mul_f64s(simd.mul_f64s(mc, p[1]), id);
        let w = ld(&b.weight);
        let ax = simd.mul_f64s(simd.mul_f64s(mc, id), w);
        let az = simd.neg_f64s(simd.mul_f64s(simd.mul_f64s(xu, id), w));
        let by = simd.neg_f64s(simd.mul_f64s(simd.mul_f64s(yu, id), w));
        let (nax, naz, nby) = (simd.neg_f64s(ax), simd.neg_f64s(az), simd.neg_f64s(by));
        // (ax, 0, az) × p and (0, ax, by) × p, then the translation parts.
        o.b[0] = [
            st(simd.mul_f64s(naz, p[1])),
            st(simd.mul_add_f64s(az, p[0], simd.mul_f64s(nax, p[2]))),
            st(simd.mul_f64s(ax, p[1])),
            st(nax),
            [0.0; L],
            st(naz),
        ];
        o.b[1] = [
            st(simd.mul_add_f64s(ax, p[2], simd.mul_f64s(nby, p[1]))),
            st(simd.mul_f64s(by, p[0])),
            st(simd.mul_f64s(nax, p[0])),
            [0.0; L],
            st(nax),
            st(nby),
        ];
        let x0 = simd.sub_f64s(simd.add_f64s(k(io.x0), xu), ld(&b.xy[0]));
        let y0 = simd.sub_f64s(simd.add_f64s(k(io.y0), yu), ld(&b.xy[1]));
        o.v = [st(simd.mul_f64s(w, x0)), st(simd.mul_f64s(w, y0))];
        o.depth = st(p[2]);
        in_front = simd.and_m64s(in_front, front);
    }
    let flags: [u64; L] = pulp::bytemuck::cast(in_front);
    flags.iter().all(|&f| f != 0)
}

/// A block's lanes as one vector of `S` (which has four f64 lanes).
#[inline(always)]
fn to_simd<S: pulp::Simd>(a: &Lanes) -> S::f64s {
    pulp::bytemuck::cast(*a)
}

/// One vector of `S` as a block's lanes.
#[inline(always)]
fn from_simd<S: pulp::Simd>(a: S::f64s) -> Lanes {
    pulp::bytemuck::cast(a)
}

/// Runs `kernel` with `simd` when it has four f64 lanes (x86-64 with AVX2),
/// else with pulp's portable four-lane emulation: the kernels are written
/// once, for four lanes, and give the same bits on both (fused multiply-adds
/// in both, the same order of sums).
macro_rules! four_lanes {
    ($simd:expr, $kernel:ident ( $($arg:expr),* $(,)? )) => {
        if S::F64_LANES == L {
            $kernel($simd, $($arg),*)
        } else {
            $kernel(pulp::Scalar256b, $($arg),*)
        }
    };
}

/// Rows and residuals with lens distortion (its implicit derivative in
/// [`photo_from_photo_space`]), point by point; the padding keeps zeros.
fn linearize_distorted(
    io: &InteriorOrientation,
    points: &[Vector3],
    input: &[InputBlock],
    rows: &mut [RowBlock],
    rt: &Matrix3,
    c: &Vector3,
) -> Result<(), TaskError> {
    for (i, point) in points.iter().enumerate() {
        let (o, l) = (&mut rows[i / L], i % L);
        let p = rt * (point - c);
        let (q, dq_dp) = photo_from_photo_space(io, &p).map_err(|_| TaskError::Behind {
            item: "control point",
            index: i,
        })?;
        for row in 0..2 {
            let u = dq_dp.row(row).transpose();
            let s = u.cross(&p);
            for k in 0..3 {
                o.b[row][k][l] = s[k];
                o.b[row][3 + k][l] = -u[k];
            }
        }
        let b = &input[i / L];
        o.v[0][l] = q.x - b.xy[0][l];
        o.v[1][l] = q.y - b.xy[1][l];
        o.depth[l] = p.z;
    }
    Ok(())
}

/// Row `R` of the upper triangle of `Σ bᵢᵀ bᵢ` and entry `R` of `Σ bᵢᵀ vᵢ`,
/// one accumulator per entry (a row at a time keeps them in registers):
/// per lane `acc ← fma(x_R, x_c, fma(y_R, y_c, acc))`, then the lanes summed
/// in order. `S` has four f64 lanes (see [`four_lanes`]).
#[inline(always)]
fn normal_row<S: pulp::Simd, const R: usize>(simd: S, rows: &[RowBlock], n: &mut Matrix6, g: &mut Vector6) {
    let ld = to_simd::<S>;
    let mut acc = [simd.splat_f64s(0.0); 7];
    for o in rows {
        let (xr, yr) = (ld(&o.b[0][R]), ld(&o.b[1][R]));
        for c in R..6 {
            acc[c] = simd.mul_add_f64s(xr, ld(&o.b[0][c]), simd.mul_add_f64s(yr, ld(&o.b[1][c]), acc[c]));
        }
        acc[6] = simd.mul_add_f64s(xr, ld(&o.v[0]), simd.mul_add_f64s(yr, ld(&o.v[1]), acc[6]));
    }
    let total = |a: S::f64s| {
        let a = from_simd::<S>(a);
        ((a[0] + a[1]) + a[2]) + a[3]
    };
    for c in R..6 {
        n[(R, c)] = total(acc[c]);
        n[(c, R)] = n[(R, c)];
    }
    g[R] = total(acc[6]);
}

/// `Σ bᵢᵀ bᵢ` and `Σ bᵢᵀ vᵢ` of the rows in `rows` (camera frame).
#[inline(always)]
fn normal_equations<S: pulp::Simd>(simd: S, rows: &[RowBlock]) -> (Matrix6, Vector6) {
    let mut nm = Matrix6::zeros();
    let mut g = Vector6::zeros();
    normal_row::<S, 0>(simd, rows, &mut nm, &mut g);
    normal_row::<S, 1>(simd, rows, &mut nm, &mut g);
    normal_row::<S, 2>(simd, rows, &mut nm, &mut g);
    normal_row::<S, 3>(simd, rows, &mut nm, &mut g);
    normal_row::<S, 4>(simd, rows, &mut nm, &mut g);
    normal_row::<S, 5>(simd, rows, &mut nm, &mut g);
    (nm, g)
}

/// [`normal_equations`] alone (the distorted model), for [`pulp::Arch::dispatch`].
struct Normals<'a>(&'a [RowBlock]);

impl pulp::WithSimd for Normals<'_> {
    type Output = (Matrix6, Vector6);
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> Self::Output {
        four_lanes!(simd, normal_equations(self.0))
    }
}

/// Rows and residuals with lens distortion, four points at a time: `x_d`
/// from `x_d + Δ(x_d) = x_u` by Newton's method started at the measured
/// point (the image is near it), then `D = (∂x_u/∂x_d)⁻¹ ∂x_u/∂p` and the
/// rows `(u × p, −u)` as in [`linearize_plain`]. Returns false, having
/// decided nothing, unless every point is in front of the photo and every
/// root converged on the lens' monotone branch (the conditions of
/// [`BrownDistortion::distort`](colinear_geometry::BrownDistortion::distort));
/// the caller then takes [`linearize_distorted`], which names the point.
#[inline(always)]
fn linearize_distorted_lanes<S: pulp::Simd>(
    simd: S,
    io: &InteriorOrientation,
    input: &[InputBlock],
    rows: &mut [RowBlock],
    rt: &Matrix3,
    c: &Vector3,
) -> bool {
    use colinear_geometry::distortion::{DISTORT_MAX_ITERATIONS, DISTORT_TOLERANCE};
    let (ld, st) = (to_simd::<S>, from_simd::<S>);
    let k = |v: f64| simd.splat_f64s(v);
    let all = |m: S::m64s| pulp::bytemuck::cast::<S::m64s, [u64; L]>(m).iter().all(|&f| f != 0);
    let dist = &io.distortion;
    let frame = CameraFrame::new(simd, rt, c);
    let (mc, zero, one, two) = (k(-io.c), k(0.0), k(1.0), k(2.0));
    let (k1, k2, k3, p1, p2) = (k(dist.k1), k(dist.k2), k(dist.k3), k(dist.p1), k(dist.p2));
    // Δ(x_d) and ∂x_u/∂x_d (distortion.rs, BrownDistortion::correction).
    let correction = |x: S::f64s, y: S::f64s| {
        let (xx, yy, xy) = (simd.mul_f64s(x, x), simd.mul_f64s(y, y), simd.mul_f64s(x, y));
        let r2 = simd.add_f64s(xx, yy);
        let radial = simd.mul_f64s(r2, simd.mul_add_f64s(r2, simd.mul_add_f64s(r2, k3, k2), k1));
        let d_radial = simd.mul_add_f64s(
            r2,
            simd.mul_add_f64s(k(3.0), simd.mul_f64s(k3, r2), simd.mul_f64s(two, k2)),
            k1,
        );
        let dx = simd.add_f64s(
            simd.mul_f64s(x, radial),
            simd.mul_add_f64s(
                p1,
                simd.mul_add_f64s(two, xx, r2),
                simd.mul_f64s(two, simd.mul_f64s(p2, xy)),
            ),
        );
        let dy = simd.add_f64s(
            simd.mul_f64s(y, radial),
            simd.mul_add_f64s(
                p2,
                simd.mul_add_f64s(two, yy, r2),
                simd.mul_f64s(two, simd.mul_f64s(p1, xy)),
            ),
        );
        let base = simd.add_f64s(one, radial);
        let jxx = simd.add_f64s(
            simd.mul_add_f64s(simd.mul_f64s(two, xx), d_radial, base),
            simd.add_f64s(
                simd.mul_f64s(k(6.0), simd.mul_f64s(p1, x)),
                simd.mul_f64s(two, simd.mul_f64s(p2, y)),
            ),
        );
        let cross = simd.mul_f64s(simd.mul_f64s(two, xy), d_radial);
        let jxy = simd.add_f64s(
            cross,
            simd.mul_f64s(two, simd.mul_add_f64s(p1, y, simd.mul_f64s(p2, x))),
        );
        let jyx = simd.add_f64s(
            cross,
            simd.mul_f64s(two, simd.mul_add_f64s(p2, x, simd.mul_f64s(p1, y))),
        );
        let jyy = simd.add_f64s(
            simd.mul_add_f64s(simd.mul_f64s(two, yy), d_radial, base),
            simd.add_f64s(
                simd.mul_f64s(k(6.0), simd.mul_f64s(p2, y)),
                simd.mul_f64s(two, simd.mul_f64s(p1, x)),
            ),
        );
        (dx, dy, [jxx, jxy, jyx, jyy])
    };
    for (b, o) in input.iter().zip(rows.iter_mut()) {
        let (p, front) = frame.point(simd, b);
        if !all(front) {
            return false;
        }
        let id = simd.div_f64s(one, p[2]);
        let xu = simd.mul_f64s(simd.mul_f64s(mc, p[0]), id);
        let yu = simd.mul_f64s(simd.mul_f64s(mc, p[1]), id);
        // Reduced measured point: the start, and the residual's reference.
        let (mx, my) = (
            simd.sub_f64s(ld(&b.xy[0]), k(io.x0)),
            simd.sub_f64s(ld(&b.xy[1]), k(io.y0)),
        );
        let norm_u = simd.sqrt_f64s(simd.mul_add_f64s(xu, xu, simd.mul_f64s(yu, yu)));
        let tol = simd.mul_f64s(k(DISTORT_TOLERANCE), simd.add_f64s(one, norm_u));
        let (mut xd, mut yd) = (mx, my);
        let mut converged = None;
        for _ in 0..DISTORT_MAX_ITERATIONS {
            let (dx, dy, j) = correction(xd, yd);
            let rx = simd.sub_f64s(simd.add_f64s(xd, dx), xu);
            let ry = simd.sub_f64s(simd.add_f64s(yd, dy), yu);
            let det = simd.sub_f64s(simd.mul_f64s(j[0], j[3]), simd.mul_f64s(j[1], j[2]));
            let norm_r = simd.sqrt_f64s(simd.mul_add_f64s(rx, rx, simd.mul_f64s(ry, ry)));
            if all(simd.less_than_or_equal_f64s(norm_r, tol)) {
                converged = Some((j, det));
                break;
            }
            let sx = simd.div_f64s(simd.sub_f64s(simd.mul_f64s(j[3], rx), simd.mul_f64s(j[1], ry)), det);
            let sy = simd.div_f64s(simd.sub_f64s(simd.mul_f64s(j[0], ry), simd.mul_f64s(j[2], rx)), det);
            xd = simd.sub_f64s(xd, sx);
            yd = simd.sub_f64s(yd, sy);
        }
        let Some((j, det)) = converged else {
            return false;
        };
        // The monotone branch: det > 0 and a correction smaller than the point.
        let (ex, ey) = (simd.sub_f64s(xd, xu), simd.sub_f64s(yd, yu));
        let shift = simd.sqrt_f64s(simd.mul_add_f64s(ex, ex, simd.mul_f64s(ey, ey)));
        if !all(simd.and_m64s(simd.greater_than_f64s(det, zero), simd.less_than_f64s(shift, norm_u))) {
            return false;
        }
        // D = J⁻¹ ∂x_u/∂p, ∂x_u/∂p = [[−c/z, 0, −x_u/z], [0, −c/z, −y_u/z]]; times the weight.
        let w = ld(&b.weight);
        let iw = simd.div_f64s(w, det);
        let (ixx, ixy, iyx, iyy) = (
            simd.mul_f64s(j[3], iw),
            simd.neg_f64s(simd.mul_f64s(j[1], iw)),
            simd.neg_f64s(simd.mul_f64s(j[2], iw)),
            simd.mul_f64s(j[0], iw),
        );
        let a = simd.mul_f64s(mc, id);
        let (bx, by) = (
            simd.neg_f64s(simd.mul_f64s(xu, id)),
            simd.neg_f64s(simd.mul_f64s(yu, id)),
        );
        let rows_d = [
            [
                simd.mul_f64s(ixx, a),
                simd.mul_f64s(ixy, a),
                simd.mul_add_f64s(ixx, bx, simd.mul_f64s(ixy, by)),
            ],
            [
                simd.mul_f64s(iyx, a),
                simd.mul_f64s(iyy, a),
                simd.mul_add_f64s(iyx, bx, simd.mul_f64s(iyy, by)),
            ],
        ];
        for (row, u) in rows_d.iter().enumerate() {
            // (u × p, −u)
            o.b[row] = [
                st(simd.sub_f64s(simd.mul_f64s(u[1], p[2]), simd.mul_f64s(u[2], p[1]))),
                st(simd.sub_f64s(simd.mul_f64s(u[2], p[0]), simd.mul_f64s(u[0], p[2]))),
                st(simd.sub_f64s(simd.mul_f64s(u[0], p[1]), simd.mul_f64s(u[1], p[0]))),
                st(simd.neg_f64s(u[0])),
                st(simd.neg_f64s(u[1])),
                st(simd.neg_f64s(u[2])),
            ];
        }
        o.v = [
            st(simd.mul_f64s(w, simd.sub_f64s(xd, mx))),
            st(simd.mul_f64s(w, simd.sub_f64s(yd, my))),
        ];
        o.depth = st(p[2]);
    }
    true
}

/// [`linearize_distorted_lanes`] for [`pulp::Arch::dispatch`].
struct DistortedStep<'a> {
    io: &'a InteriorOrientation,
    input: &'a [InputBlock],
    rows: &'a mut [RowBlock],
    rt: &'a Matrix3,
    c: &'a Vector3,
}

impl pulp::WithSimd for DistortedStep<'_> {
    type Output = bool;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> bool {
        four_lanes!(
            simd,
            linearize_distorted_lanes(self.io, self.input, self.rows, self.rt, self.c)
        )
    }
}

/// [`linearize_plain`] and [`normal_equations`] as one operation for
/// [`pulp::Arch::dispatch`], which compiles it for each vector unit
/// (everything it calls must be inlined into it to inherit that).
struct PlainStep<'a> {
    io: &'a InteriorOrientation,
    input: &'a [InputBlock],
    rows: &'a mut [RowBlock],
    rt: &'a Matrix3,
    c: &'a Vector3,
}

impl pulp::WithSimd for PlainStep<'_> {
    type Output = (Matrix6, Vector6, bool);
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> Self::Output {
        let in_front = four_lanes!(simd, linearize_plain(self.io, self.input, self.rows, self.rt, self.c));
        let (nm, g) = four_lanes!(simd, normal_equations(self.rows));
        (nm, g, in_front)
    }
}

/// The last step's first-order update of the residuals, v += A δ = B (T δ)
/// (`delta` = T δ, the camera-frame step),
/// and the diagonal of A N⁻¹ Aᵀ = B (Σ bᵢᵀbᵢ)⁻¹ Bᵀ per block and row,
/// ‖L⁻¹ bᵢᵀ‖² with Σ bᵢᵀbᵢ = L Lᵀ (`l_inv` = L⁻¹); dispatched like
/// [`PlainStep`].
struct Finish<'a> {
    rows: &'a mut [RowBlock],
    delta: &'a Vector6,
    l_inv: &'a [[f64; 6]; 6],
    leverage: &'a mut Vec<[Lanes; 2]>,
}

impl pulp::WithSimd for Finish<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        four_lanes!(simd, finish(self.rows, self.delta, self.l_inv, self.leverage));
    }
}

/// [`Finish`] for an `S` with four f64 lanes.
#[inline(always)]
fn finish<S: pulp::Simd>(
    simd: S,
    rows: &mut [RowBlock],
    delta: &Vector6,
    l_inv: &[[f64; 6]; 6],
    leverage: &mut Vec<[Lanes; 2]>,
) {
    let (ld, st) = (to_simd::<S>, from_simd::<S>);
    let k = |v: f64| simd.splat_f64s(v);
    let dk: [S::f64s; 6] = std::array::from_fn(|j| k(delta[j]));
    let li: [[S::f64s; 6]; 6] = std::array::from_fn(|r| std::array::from_fn(|j| k(l_inv[r][j])));
    leverage.clear();
    for o in rows.iter_mut() {
        let mut h = [[0.0; L]; 2];
        for row in 0..2 {
            let b: [S::f64s; 6] = std::array::from_fn(|j| ld(&o.b[row][j]));
            let mut v = ld(&o.v[row]);
            for j in 0..6 {
                v = simd.mul_add_f64s(b[j], dk[j], v);
            }
            o.v[row] = st(v);
            let mut hr = k(0.0);
            for r in 0..6 {
                let mut u = simd.mul_f64s(li[r][0], b[0]);
                for j in 1..=r {
                    u = simd.mul_add_f64s(li[r][j], b[j], u);
                }
                hr = simd.mul_add_f64s(u, u, hr);
            }
            h[row] = st(hr);
        }
        leverage.push(h);
    }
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
        let (n_local, g_local, in_front) = if plain {
            arch.dispatch(PlainStep {
                io,
                input,
                rows,
                rt: &r_t,
                c: &c,
            })
        } else {
            let done = arch.dispatch(DistortedStep {
                io,
                input,
                rows,
                rt: &r_t,
                c: &c,
            });
            if !done {
                linearize_distorted(io, points, input, rows, &r_t, &c)?;
            }
            let (nm, g) = arch.dispatch(Normals(rows));
            (nm, g, true)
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
    // Unweighted N = AᵀA; with P = I/σ²: Qxx = σ² N⁻¹ and
    // Qvv = σ² I − A Qxx Aᵀ. In the camera frame (Σ bᵢᵀbᵢ = L Lᵀ):
    // N⁻¹ = T⁻¹ L⁻ᵀ L⁻¹ T⁻ᵀ and aᵢ N⁻¹ aᵢᵀ = ‖L⁻¹ bᵢᵀ‖².
    let l_inv = chol
        .l()
        .solve_lower_triangular(&Matrix6::identity())
        .ok_or_else(singular)?;
    let l_inv_t = l_inv * t_inv.transpose();
    let n_inv = l_inv_t.transpose() * l_inv_t;
    let li: [[f64; 6]; 6] = std::array::from_fn(|k| std::array::from_fn(|j| l_inv[(k, j)]));
    // v at the solution, to first order in the last (negligible) step.
    arch.dispatch(Finish {
        rows,
        delta: &step,
        l_inv: &li,
        leverage,
    });
    let redundancy = 2 * n as i64 - 6;
    let vtpv: f64 = rows
        .iter()
        .map(|o| {
            (0..L)
                .map(|l| o.v[0][l] * o.v[0][l] + o.v[1][l] * o.v[1][l])
                .sum::<f64>()
        })
        .sum::<f64>()
        / (sigma * sigma);
    let sigma0 = (redundancy > 0).then(|| (vtpv / redundancy as f64).sqrt());
    let s0sq = sigma0.map_or(1.0, |s| s * s);
    let covariance = n_inv * (s0sq * sigma * sigma);
    let mut residuals = Vec::with_capacity(n);
    let mut redundancy_numbers = Vec::with_capacity(n);
    let mut w = Vec::with_capacity(n);
    for (b, (o, h)) in rows.iter().zip(leverage.iter()).enumerate() {
        for l in 0..L.min(n - b * L) {
            let v = Vector2::new(o.v[0][l], o.v[1][l]);
            let r = [(1.0 - h[0][l]).max(0.0), (1.0 - h[1][l]).max(0.0)];
            let wi = |k: usize| {
                if r[k] > 1e-10 {
                    v[k] / (sigma * r[k].sqrt())
                } else {
                    0.0
                }
            };
            residuals.push(v);
            redundancy_numbers.push(r);
            w.push([wi(0), wi(1)]);
        }
    }
    Ok(ExteriorResection {
        eo,
        opk: [x[0], x[1], x[2]],
        covariance,
        sigma0,
        redundancy,
        residuals,
        redundancy_numbers,
        w,
        iterations,
        method,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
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
            let op = PlainStep {
                io: &io,
                input,
                rows,
                rt: &r_t,
                c: &c,
            };
            let (n, g, in_front) = match simd {
                Some(scalar) => op.with_simd(scalar),
                None => pulp::Arch::new().dispatch(op),
            };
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
        let step = DistortedStep {
            io: &io,
            input,
            rows,
            rt: &r_t,
            c: &c,
        };
        assert!(pulp::Arch::new().dispatch(step));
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
        let step = DistortedStep {
            io: &io,
            input,
            rows,
            rt: &r_t,
            c: &c,
        };
        assert!(pulp::WithSimd::with_simd(step, pulp::Scalar));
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
