//! The kernels of the fast resection: one linearisation of the control
//! (distortion-free, with distortion on four lanes, or point by point) and
//! the normal equations, written once for four lanes and compiled by pulp
//! for the processor's vector unit.

use super::layout::*;
use super::{Matrix6, Vector6};
use crate::tasks::TaskError;
use colinear_geometry::distortion::brown_correction;
use colinear_geometry::{photo_from_photo_space, InteriorOrientation, Matrix3, Vector3};

/// Object to camera frame for the kernels: `p = Rᵀ (X − X0)` of a block,
/// and which of its points lie in front of the photo (finite depth < 0).
pub(super) struct CameraFrame<S: pulp::Simd> {
    pub(super) m: [[S::f64s; 3]; 3],
    pub(super) c: [S::f64s; 3],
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
pub(super) fn linearize_plain<S: pulp::Simd>(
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

/// Rows and residuals with lens distortion (its implicit derivative in
/// [`photo_from_photo_space`]), point by point; the padding keeps zeros.
pub(super) fn linearize_distorted(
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
pub(super) fn normal_row<S: pulp::Simd, const R: usize>(simd: S, rows: &[RowBlock], n: &mut Matrix6, g: &mut Vector6) {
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
pub(super) fn normal_equations<S: pulp::Simd>(simd: S, rows: &[RowBlock]) -> (Matrix6, Vector6) {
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
pub(super) struct Normals<'a>(pub(super) &'a [RowBlock]);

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
pub(super) fn linearize_distorted_lanes<S: pulp::Simd>(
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
    let (mc, zero, one) = (k(-io.c), k(0.0), k(1.0));
    // Δ(x_d) and ∂x_u/∂x_d: the one Brown formula, on four lanes.
    let lane = |v: S::f64s| Lane { simd, v };
    let coefficients = dist.to_array().map(|v| lane(k(v)));
    let correction = |x: S::f64s, y: S::f64s| {
        let (dx, dy, j) = brown_correction(coefficients, lane(x), lane(y));
        (dx.v, dy.v, j.map(|t| t.v))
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
        // (A point at the principal point is its own image: shift 0.)
        let small = simd.or_m64s(simd.less_than_f64s(shift, norm_u), simd.equal_f64s(shift, zero));
        if !all(simd.and_m64s(simd.greater_than_f64s(det, zero), small)) {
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

/// One linearisation of the control and its normal equations, as one
/// operation for [`pulp::Arch::dispatch`], which compiles it for each vector
/// unit (everything it calls must be inlined into it to inherit that):
/// [`linearize_plain`] without distortion, else
/// [`linearize_distorted_lanes`]. Gives `(Σ bᵢᵀbᵢ, Σ bᵢᵀvᵢ, all in front)`,
/// or None where the distorted lanes decided nothing (the caller then
/// takes [`linearize_distorted`], point by point, and [`Normals`]).
pub(super) struct Step<'a> {
    pub(super) distorted: bool,
    pub(super) io: &'a InteriorOrientation,
    pub(super) input: &'a [InputBlock],
    pub(super) rows: &'a mut [RowBlock],
    pub(super) rt: &'a Matrix3,
    pub(super) c: &'a Vector3,
}

impl pulp::WithSimd for Step<'_> {
    type Output = Option<(Matrix6, Vector6, bool)>;
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) -> Self::Output {
        let in_front = if self.distorted {
            let decided = four_lanes!(
                simd,
                linearize_distorted_lanes(self.io, self.input, self.rows, self.rt, self.c)
            );
            if !decided {
                return None;
            }
            true
        } else {
            four_lanes!(simd, linearize_plain(self.io, self.input, self.rows, self.rt, self.c))
        };
        let (nm, g) = four_lanes!(simd, normal_equations(self.rows));
        Some((nm, g, in_front))
    }
}
