//! Collinearity of a line scanner: a point seen at time t, and the times at
//! which a line sees a point.

use super::{CcdLine, InterpolatedPose, LineScannerCamera, LineScannerError, Trajectory};
use crate::collinearity::{photo_from_photo_space, point_in_photo_space};
use crate::rotation::skew;
use crate::{Vector2, Vector3};
use nalgebra::SMatrix;

/// Jacobians of the predicted focal-plane point (x, y) of [`project_at`].
#[derive(Debug, Clone, PartialEq)]
pub struct LineJacobians {
    /// `∂(x, y)/∂(X, Y, Z)` of the object point.
    pub d_xy_d_point: SMatrix<f64, 2, 3>,
    /// `(k, ∂(x, y)/∂X_k)` for each fix the centre interpolates.
    pub d_xy_d_fix_centre: Vec<(usize, SMatrix<f64, 2, 3>)>,
    /// `(k, ∂(x, y)/∂δ_k)` for the two fixes the attitude interpolates
    /// (their left increments `R_k ← Exp(δ_k) R_k`).
    pub d_xy_d_fix_attitude: [(usize, SMatrix<f64, 2, 3>); 2],
    /// `∂(x, y)/∂c`.
    pub d_xy_d_c: Vector2<f64>,
}

/// The focal-plane point (x, y) where the sensor sees `point` at `time`:
/// the frame collinearity equations with the pose at t,
/// `(x, y) = −c (Nx, Ny)/D`, `(Nx, Ny, D) = R(t)ᵀ (X − X(t))`.
///
/// A line observation measures x (through its pixel) and fixes y at the
/// line's offset: its two residuals are `x − x_measured` and `y − y_line`,
/// the second saying how far the point is from the line's plane at t.
/// Jacobians, from the same computation: `∂p/∂X = R(t)ᵀ`,
/// `∂p/∂X_k = −L_k R(t)ᵀ`, and for the attitude, `R(t) ← Exp(ε) R(t)`,
/// `∂p/∂ε = R(t)ᵀ [X − X(t)]×`, then `ε = A δ_a + B δ_b`.
pub fn project_at(
    camera: &LineScannerCamera,
    trajectory: &Trajectory,
    time: f64,
    point: &Vector3,
    jacobians: bool,
) -> Result<(Vector2<f64>, Option<LineJacobians>), LineScannerError> {
    let pose = trajectory.pose(time)?;
    project_with_pose(camera, &pose, point, jacobians)
}

fn project_with_pose(
    camera: &LineScannerCamera,
    pose: &InterpolatedPose,
    point: &Vector3,
    jacobians: bool,
) -> Result<(Vector2<f64>, Option<LineJacobians>), LineScannerError> {
    let io = camera.interior()?;
    let r = &pose.object_from_sensor;
    let p = point_in_photo_space(r, &pose.centre_in_object, point);
    let (xy, d_xy_d_p) = photo_from_photo_space(&io, &p)?;
    if !jacobians {
        return Ok((xy, None));
    }
    let rt = r.transpose();
    let d_xy_d_point = d_xy_d_p * rt;
    let d_xy_d_eps = d_xy_d_p * rt * skew(&(point - pose.centre_in_object));
    let [(a, big_a), (b, big_b)] = pose.attitude_jacobians;
    Ok((
        xy,
        Some(LineJacobians {
            d_xy_d_point,
            d_xy_d_fix_centre: pose
                .position_weights
                .iter()
                .map(|&(k, w)| (k, -d_xy_d_point * w))
                .collect(),
            d_xy_d_fix_attitude: [(a, d_xy_d_eps * big_a), (b, d_xy_d_eps * big_b)],
            d_xy_d_c: Vector2::new(-p.x / p.z, -p.y / p.z),
        }),
    ))
}

/// Where and when a line sees a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sighting {
    /// The time.
    pub time: f64,
    /// The pixel position on the line.
    pub pixel: f64,
    /// The focal-plane point (x, y = the line's y).
    pub xy: Vector2<f64>,
}

/// Object → image: the times at which `line` sees `point`, in time order,
/// with the pixel that sees it (only those on the line's pixels, in front
/// of the sensor).
///
/// The search is one-dimensional in time: `f(t) = y(t) − y_line`, y the
/// focal-plane y of the point at t. Every interval between fixes where f
/// changes sign (with the point in front at both ends) holds a root; one
/// where f' changes sign instead (a turn grazing the line's plane) is split
/// at the extremum of f into two such intervals. Each root is found by
/// Newton's method on `f'(t) = −c (ṗ_y D − p_y Ḋ)/D²`,
/// `ṗ = −R(t)ᵀ ([w]× (X − X(t)) + Ẋ(t))`, kept inside the interval by
/// bisection (at most 100 steps, to 1e-12 of the interval). A platform that
/// turns may see a point twice; each sighting is returned.
pub fn sightings(
    camera: &LineScannerCamera,
    line: &CcdLine,
    trajectory: &Trajectory,
    point: &Vector3,
) -> Result<Vec<Sighting>, LineScannerError> {
    let io = camera.interior()?;
    // f and f' (and x) of a pose; None where the point is behind the sensor.
    let at = |pose: InterpolatedPose| -> Result<Option<(f64, f64, f64)>, LineScannerError> {
        let r = &pose.object_from_sensor;
        let p = point_in_photo_space(r, &pose.centre_in_object, point);
        if p.z.is_nan() || p.z >= 0.0 {
            return Ok(None);
        }
        let (xy, _) = photo_from_photo_space(&io, &p)?;
        let dp = -(r.transpose() * (skew(&pose.angular_velocity) * (point - pose.centre_in_object) + pose.velocity));
        let dy = -io.c * (dp.y * p.z - p.y * dp.z) / (p.z * p.z);
        Ok(Some((xy.y - line.y, dy, xy.x)))
    };
    let f = |t: f64| at(trajectory.pose(t)?);
    let times: Vec<f64> = trajectory.fixes().iter().map(|fx| fx.time).collect();
    let last = times[times.len() - 1];
    // At the trajectory's ends there is no interval beyond to bracket a
    // root: an f at rounding level there is one.
    let at_end = |v: f64| v.abs() <= 64.0 * f64::EPSILON * (io.c + line.y.abs());
    let mut found = Vec::new();
    let mut previous = f(times[0])?;
    if let Some((v, _, x)) = previous {
        if at_end(v) {
            push(&mut found, line, times[0], x);
        }
    }
    for (a, w) in times.windows(2).enumerate() {
        let next = f(w[1])?;
        // f' at the interval's right end from its own pose: at a fix the
        // next interval's velocities differ.
        let own = at(trajectory.pose_in(a, w[1])?)?;
        if let (Some((fa, da, _)), Some((fb, _, xb)), Some((_, db, _))) = (previous, next, own) {
            // Brackets of one root each: the interval, or, where f turns
            // inside it (f' changes sign: a turn grazing the line's plane),
            // its two halves around the extremum.
            let mut brackets = vec![(w[0], w[1], fa, fb)];
            if fa * fb > 0.0 && da * db < 0.0 {
                if let Some((tm, fm)) = extremum(&f, w[0], w[1], da)? {
                    if fm * fa < 0.0 {
                        brackets = vec![(w[0], tm, fa, fm), (tm, w[1], fm, fb)];
                    }
                }
            }
            for (lo, hi, flo, fhi) in brackets {
                if fhi == 0.0 || (hi == last && at_end(fhi)) {
                    push(&mut found, line, hi, xb);
                } else if flo * fhi < 0.0 {
                    if let Some((t, x)) = root(&f, lo, hi, flo)? {
                        push(&mut found, line, t, x);
                    }
                }
            }
        }
        previous = next;
    }
    Ok(found
        .into_iter()
        .map(|(time, pixel, x)| Sighting {
            time,
            pixel,
            xy: Vector2::new(x, line.y),
        })
        .collect())
}

/// Where f' = 0 in [lo, hi] (f'(lo) = d_lo, of the other sign at hi), by
/// bisection on the sign of f' (60 halvings), and f there.
#[allow(clippy::type_complexity)]
fn extremum(
    f: &dyn Fn(f64) -> Result<Option<(f64, f64, f64)>, LineScannerError>,
    mut lo: f64,
    mut hi: f64,
    d_lo: f64,
) -> Result<Option<(f64, f64)>, LineScannerError> {
    for _ in 0..60 {
        let t = 0.5 * (lo + hi);
        let Some((_, d, _)) = f(t)? else { return Ok(None) };
        if d.signum() == d_lo.signum() {
            lo = t;
        } else {
            hi = t;
        }
    }
    let t = 0.5 * (lo + hi);
    Ok(f(t)?.map(|(v, _, _)| (t, v)))
}

/// Adds a sighting on the line's pixels, once: a root found in an interval
/// and again at its end is one sighting.
fn push(found: &mut Vec<(f64, f64, f64)>, line: &CcdLine, t: f64, x: f64) {
    if let Some(p) = line.pixel(x) {
        if found.last().is_none_or(|l| (l.0 - t).abs() > 1e-9 * (1.0 + t.abs())) {
            found.push((t, p, x));
        }
    }
}

/// The root of f in [lo, hi] (f(lo) = f_lo, of the other sign at hi):
/// Newton kept inside the bracket by bisection. Returns t and x(t).
#[allow(clippy::type_complexity)]
fn root(
    f: &dyn Fn(f64) -> Result<Option<(f64, f64, f64)>, LineScannerError>,
    mut lo: f64,
    mut hi: f64,
    f_lo: f64,
) -> Result<Option<(f64, f64)>, LineScannerError> {
    let tol = 1e-12 * (hi - lo).max(f64::MIN_POSITIVE) + 1e-15 * hi.abs().max(lo.abs());
    let sign_lo = f_lo.signum();
    let mut t = 0.5 * (lo + hi);
    for _ in 0..100 {
        let Some((v, dv, x)) = f(t)? else {
            return Ok(None);
        };
        if v == 0.0 || hi - lo < tol {
            return Ok(Some((t, x)));
        }
        if v.signum() == sign_lo {
            lo = t;
        } else {
            hi = t;
        }
        let newton = t - v / dv;
        let next = if newton.is_finite() && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - t).abs() < tol {
            return Ok(f(next)?.map(|(_, _, x)| (next, x)));
        }
        t = next;
    }
    Ok(f(t)?.map(|(_, _, x)| (t, x)))
}
