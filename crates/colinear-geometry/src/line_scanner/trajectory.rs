//! A trajectory of orientation fixes, and the pose between them.

use super::LineScannerError;
use crate::rotation::{
    right_jacobian, right_jacobian_inverse, rotation_vector_between, AngleAxis, Rotation, RotationMatrix,
};
use crate::{Matrix3, Vector3};

/// The largest attitude change between two neighbouring fixes (rad): SLERP
/// takes the shorter arc, which is ambiguous near π; fixes a fraction of a
/// second apart turn by far less.
pub const MAX_ATTITUDE_STEP: f64 = 2.0;

/// The platform's pose at one time: an orientation fix, whose corrections
/// are the unknowns of the trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientationFix {
    /// Its time (seconds, any origin).
    pub time: f64,
    /// The projection centre (object units).
    pub centre_in_object: Vector3,
    /// R, sensor → object.
    pub object_from_sensor: RotationMatrix,
}

/// The pose at a time t and how it depends on the fixes.
///
/// Position: `X(t) = Σ_k L_k(t) X_k`, Lagrange's polynomial through the
/// (up to) four fixes nearest t, so `∂X(t)/∂X_k = L_k(t) I`.
///
/// Attitude: SLERP between the fixes a ≤ t ≤ b = a + 1,
/// `R(t) = Exp(τ ω) R_a`, `ω = Log(R_b R_aᵀ)`, `τ = (t − t_a)/(t_b − t_a)`.
/// With each fix's attitude updated on the left, `R_k ← Exp(δ_k) R_k`, the
/// interpolated one moves by `Exp(ε) R(t)` with `ε = A δ_a + B δ_b`:
///
/// `A = Exp(τ ω) − τ J_l(τ ω) J_r⁻¹(ω)`, `B = τ J_l(τ ω) J_l⁻¹(ω)`
///
/// (from `Log(Exp(δ_b) Exp(ω) Exp(−δ_a)) ≈ ω + J_l⁻¹(ω) δ_b − J_r⁻¹(ω) δ_a`
/// and `Exp(τ(ω + dω)) ≈ Exp(τ J_l(τ ω) dω) Exp(τ ω)`; A = I, B = 0 at τ = 0
/// and A = 0, B = I at τ = 1).
#[derive(Debug, Clone, PartialEq)]
pub struct InterpolatedPose {
    /// The time.
    pub time: f64,
    /// X(t).
    pub centre_in_object: Vector3,
    /// R(t), sensor → object.
    pub object_from_sensor: Matrix3,
    /// `(k, L_k(t))` for the fixes the centre interpolates (2 to 4).
    pub position_weights: Vec<(usize, f64)>,
    /// `(a, A)` and `(b, B)`: the fixes the attitude interpolates and the
    /// Jacobians of ε with respect to their increments.
    pub attitude_jacobians: [(usize, Matrix3); 2],
    /// dX/dt.
    pub velocity: Vector3,
    /// The angular velocity w in the object frame, `dR/dt = [w]× R`.
    pub angular_velocity: Vector3,
}

/// Orientation fixes at increasing times; the pose at any time between the
/// first and the last.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    fixes: Vec<OrientationFix>,
}

impl Trajectory {
    /// A trajectory, checked: two fixes or more, finite centres, strictly
    /// increasing times, attitude steps below [`MAX_ATTITUDE_STEP`].
    pub fn new(fixes: Vec<OrientationFix>) -> Result<Self, LineScannerError> {
        if fixes.len() < 2 {
            return Err(LineScannerError::TooFewFixes { fixes: fixes.len() });
        }
        for (i, f) in fixes.iter().enumerate() {
            let previous = if i == 0 { f64::NEG_INFINITY } else { fixes[i - 1].time };
            if !(f.time.is_finite() && f.time > previous) {
                return Err(LineScannerError::FixTime {
                    index: i,
                    time: f.time,
                    previous,
                });
            }
            if f.centre_in_object.iter().any(|v| !v.is_finite()) {
                return Err(LineScannerError::FixCentre { index: i });
            }
            if i > 0 {
                let angle = step(&fixes[i - 1], f).norm();
                if angle > MAX_ATTITUDE_STEP {
                    return Err(LineScannerError::AttitudeStep {
                        index: i - 1,
                        angle,
                        max: MAX_ATTITUDE_STEP,
                    });
                }
            }
        }
        Ok(Trajectory { fixes })
    }

    /// The fixes.
    pub fn fixes(&self) -> &[OrientationFix] {
        &self.fixes
    }

    /// The first and last fix times.
    pub fn span(&self) -> (f64, f64) {
        (self.fixes[0].time, self.fixes[self.fixes.len() - 1].time)
    }

    /// The index a of the interval `[t_a, t_a+1]` holding t.
    fn interval(&self, t: f64) -> Result<usize, LineScannerError> {
        let (first, last) = self.span();
        if !(t >= first && t <= last) {
            return Err(LineScannerError::OutsideTrajectory { time: t, first, last });
        }
        let i = self.fixes.partition_point(|f| f.time <= t);
        Ok(i.saturating_sub(1).min(self.fixes.len() - 2))
    }

    /// The pose at t, with its Jacobians with respect to the fixes.
    pub fn pose(&self, t: f64) -> Result<InterpolatedPose, LineScannerError> {
        let a = self.interval(t)?;
        self.pose_in(a, t)
    }

    /// The pose at t by the formulas of the interval `[t_a, t_a+1]`: the
    /// same value as [`Trajectory::pose`] there, and at its ends the
    /// interval's own velocities (at a fix the next interval's differ).
    pub fn pose_in(&self, a: usize, t: f64) -> Result<InterpolatedPose, LineScannerError> {
        let n = self.fixes.len();
        if a + 1 >= n || !(t >= self.fixes[a].time && t <= self.fixes[a + 1].time) {
            let (first, last) = self.span();
            return Err(LineScannerError::OutsideTrajectory { time: t, first, last });
        }
        // Four fixes around [t_a, t_a+1], fewer when the trajectory has fewer.
        let width = n.min(4);
        let start = a.saturating_sub(1).min(n - width);
        let window: Vec<usize> = (start..start + width).collect();
        let times: Vec<f64> = window.iter().map(|&k| self.fixes[k].time).collect();
        let mut centre = Vector3::zeros();
        let mut velocity = Vector3::zeros();
        let mut position_weights = Vec::with_capacity(width);
        for (i, &k) in window.iter().enumerate() {
            let (w, dw) = lagrange(&times, i, t);
            centre += self.fixes[k].centre_in_object * w;
            velocity += self.fixes[k].centre_in_object * dw;
            position_weights.push((k, w));
        }

        let (fa, fb) = (&self.fixes[a], &self.fixes[a + 1]);
        let dt = fb.time - fa.time;
        let tau = (t - fa.time) / dt;
        let omega = step(fa, fb);
        let turn = AngleAxis::from_vector(omega * tau).matrix();
        // J_l(φ) = J_r(φ)ᵀ and J_l⁻¹(φ) = J_r⁻¹(φ)ᵀ.
        let jl_tau = right_jacobian(&(omega * tau)).transpose();
        let big_a = turn - jl_tau * right_jacobian_inverse(&omega) * tau;
        let big_b = jl_tau * right_jacobian_inverse(&omega).transpose() * tau;
        Ok(InterpolatedPose {
            time: t,
            centre_in_object: centre,
            object_from_sensor: turn * fa.object_from_sensor.as_matrix(),
            position_weights,
            attitude_jacobians: [(a, big_a), (a + 1, big_b)],
            velocity,
            angular_velocity: omega / dt,
        })
    }
}

/// `ω = Log(R_b R_aᵀ)`: the rotation from fix a's attitude to fix b's, in
/// the object frame.
/// Infinite where there is none, which [`Trajectory::new`] refuses as a step.
fn step(a: &OrientationFix, b: &OrientationFix) -> Vector3 {
    rotation_vector_between(a.object_from_sensor.as_matrix(), b.object_from_sensor.as_matrix())
        .unwrap_or(Vector3::repeat(f64::INFINITY))
}

/// Lagrange's basis polynomial i through `times`, and its derivative, at t.
fn lagrange(times: &[f64], i: usize, t: f64) -> (f64, f64) {
    let ti = times[i];
    let mut w = 1.0;
    for (j, tj) in times.iter().enumerate() {
        if j != i {
            w *= (t - tj) / (ti - tj);
        }
    }
    let mut dw = 0.0;
    for (m, tm) in times.iter().enumerate() {
        if m == i {
            continue;
        }
        let mut term = 1.0 / (ti - tm);
        for (j, tj) in times.iter().enumerate() {
            if j != i && j != m {
                term *= (t - tj) / (ti - tj);
            }
        }
        dw += term;
    }
    (w, dw)
}
