//! The residuals of a line scanner block: a line observation, and an IMU
//! observation of a fix's attitude. (A GNSS observation is the frames'
//! `PriorCost` on the centre.)

use colinear_geometry::line_scanner::{project_at, LineScannerCamera, OrientationFix, Trajectory};
use colinear_geometry::rotation::{right_jacobian_inverse, rotation_vector_between, RotationMatrix, UnitQuaternion};
use colinear_geometry::{Matrix3, Vector3};
use colinear_lsq::{BlockValues, CostFunction, EvaluationError};
use nalgebra::SMatrix;
use std::sync::Arc;

/// A fix block's ambient size: centre, then the quaternion.
pub(super) const FIX: usize = 7;

/// The attitude R(q) of a fix block (q normalised), and `G(q)` (3 × 4) at
/// the unit q: `R(q + dq) ≈ Exp(G dq) R(q)` for dq ⟂ q, the left rotation
/// increment of a change of the quaternion. (The engine's quaternion
/// manifold keeps q unit, so G is not scaled by 1/|q|.) Column i is the axial vector of the
/// skew-symmetric `(∂R/∂qᵢ) Rᵀ` (the chapter's `∂R/∂qᵢ`).
pub(super) fn attitude(v: &[f64]) -> Result<(Matrix3, SMatrix<f64, 3, 4>), EvaluationError> {
    let n = (v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]).sqrt();
    if !(n.is_finite() && n > 0.0) {
        return Err("a fix's quaternion has no norm".into());
    }
    let q = [v[3] / n, v[4] / n, v[5] / n, v[6] / n];
    let r = UnitQuaternion::algebraic_matrix(&q);
    let d = UnitQuaternion::d_algebraic_matrix_d_q(&q);
    let mut g = SMatrix::<f64, 3, 4>::zeros();
    for (i, di) in d.iter().enumerate() {
        let m = di * r.transpose();
        let s = (m - m.transpose()) * 0.5;
        g.set_column(i, &Vector3::new(s[(2, 1)], s[(0, 2)], s[(1, 0)]));
    }
    Ok((r, g))
}

/// The fix of a block's values at its time.
fn fix(time: f64, v: &[f64]) -> Result<(OrientationFix, SMatrix<f64, 3, 4>), EvaluationError> {
    let (r, g) = attitude(v)?;
    Ok((
        OrientationFix {
            time,
            centre_in_object: Vector3::new(v[0], v[1], v[2]),
            object_from_sensor: RotationMatrix::new(r)?,
        },
        g,
    ))
}

/// A line observation: residuals `(x̂ − x, ŷ − y_line)` of the point seen
/// at `time` through the fixes' interpolated pose. Blocks: the fixes of
/// the interpolation window (2 to 4, in time order), then the point.
pub(super) struct LineCost {
    pub camera: Arc<LineScannerCamera>,
    pub line_y: f64,
    pub x: f64,
    pub time: f64,
    /// The window's fix times.
    pub times: Vec<f64>,
}

impl CostFunction for LineCost {
    fn num_residuals(&self) -> usize {
        2
    }

    fn evaluate(
        &self,
        blocks: &[BlockValues<'_>],
        residuals: &mut [f64],
        jacobians: &mut [Option<&mut [f64]>],
    ) -> Result<(), EvaluationError> {
        let n = self.times.len();
        let mut fixes = Vec::with_capacity(n);
        let mut gs = Vec::with_capacity(n);
        for (t, b) in self.times.iter().zip(blocks) {
            let (f, g) = fix(*t, b.values)?;
            fixes.push(f);
            gs.push(g);
        }
        let point = Vector3::from_column_slice(blocks[n].values);
        let want = jacobians.iter().any(|j| j.is_some());
        let trajectory = Trajectory::new(fixes)?;
        let (xy, jac) = project_at(&self.camera, &trajectory, self.time, &point, want)?;
        residuals[0] = xy.x - self.x;
        residuals[1] = xy.y - self.line_y;
        let Some(jac) = jac else { return Ok(()) };
        for (k, slot) in jacobians.iter_mut().take(n).enumerate() {
            let Some(j) = slot.as_deref_mut() else { continue };
            j.fill(0.0);
            let mut m = SMatrix::<f64, 2, FIX>::zeros();
            if let Some((_, d)) = jac.d_xy_d_fix_centre.iter().find(|(i, _)| *i == k) {
                m.fixed_view_mut::<2, 3>(0, 0).copy_from(d);
            }
            if let Some((_, d)) = jac.d_xy_d_fix_attitude.iter().find(|(i, _)| *i == k) {
                m.fixed_view_mut::<2, 4>(0, 3).copy_from(&(d * gs[k]));
            }
            for r in 0..2 {
                for c in 0..FIX {
                    j[r * FIX + c] = m[(r, c)];
                }
            }
        }
        if let Some(j) = jacobians[n].as_deref_mut() {
            for r in 0..2 {
                for c in 0..3 {
                    j[r * 3 + c] = jac.d_xy_d_point[(r, c)];
                }
            }
        }
        Ok(())
    }
}

/// An IMU observation of a fix's attitude: the residual is the rotation
/// vector `δ = Log(R(q) R_obsᵀ)` (object axes, radians), with
/// `∂δ/∂q = J_l⁻¹(δ) G(q)`.
pub(super) struct AttitudePriorCost {
    pub observed: Matrix3,
}

impl CostFunction for AttitudePriorCost {
    fn num_residuals(&self) -> usize {
        3
    }

    fn evaluate(
        &self,
        blocks: &[BlockValues<'_>],
        residuals: &mut [f64],
        jacobians: &mut [Option<&mut [f64]>],
    ) -> Result<(), EvaluationError> {
        let (r, g) = attitude(blocks[0].values)?;
        let d = rotation_vector_between(&self.observed, &r)?;
        residuals.copy_from_slice(d.as_slice());
        if let Some(j) = jacobians[0].as_deref_mut() {
            j.fill(0.0);
            // J_l⁻¹(δ) = J_r⁻¹(δ)ᵀ.
            let dq = right_jacobian_inverse(&d).transpose() * g;
            for rr in 0..3 {
                for c in 0..4 {
                    j[rr * FIX + 3 + c] = dq[(rr, c)];
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use colinear_geometry::numdiff;
    use colinear_geometry::rotation::{AngleAxis, Rotation};
    use nalgebra::SVector;

    /// G(q): the left increment of a change of the quaternion, against
    /// differences of the rotation.
    #[test]
    fn g_is_the_left_increment_of_a_quaternion_change() {
        let q = [0.9, 0.1, -0.3, 0.2];
        let n = q.iter().map(|v: &f64| v * v).sum::<f64>().sqrt();
        let v = [1.0, 2.0, 3.0, q[0] / n, q[1] / n, q[2] / n, q[3] / n];
        let (r, g) = attitude(&v).unwrap();
        let num = numdiff::jacobian::<3, 4>(
            |d: &SVector<f64, 4>| {
                let mut w = v;
                for i in 0..4 {
                    w[3 + i] += d[i];
                }
                let (rd, _) = attitude(&w).unwrap();
                rotation_vector_between(&r, &rd).unwrap()
            },
            1e-4,
        );
        // Normalisation removes the component along q: compare on q's complement.
        let qv = SVector::<f64, 4>::from_column_slice(&v[3..]);
        let p = SMatrix::<f64, 4, 4>::identity() - qv * qv.transpose();
        assert!((g * p - num * p).amax() < 1e-8, "{g}\n{num}");
    }

    /// The line observation's Jacobians, on each fix block's centre and
    /// quaternion (projected on q's complement, the tangent the engine
    /// uses) and on the point, against numerical differentiation; and the
    /// IMU prior's.
    #[test]
    #[allow(clippy::needless_range_loop)] // matrix indices read clearer as indices
    fn line_and_attitude_prior_jacobians_match_numerical_differentiation() {
        use crate::line_scanner::synthetic::ads40_like_camera;
        let camera = Arc::new(ads40_like_camera().unwrap());
        let times = [0.0, 1.0, 2.0, 3.0];
        let mut blocks: Vec<Vec<f64>> = times
            .iter()
            .map(|&t| {
                let r = AngleAxis::from_vector(Vector3::new(0.002 * t, -0.001 + 0.003 * t, 0.05 + 0.001 * t)).matrix();
                let q = UnitQuaternion::try_from_matrix(&r).unwrap().as_array();
                vec![5.0 * t, 60.0 * t, 3000.0 + t, q[0], q[1], q[2], q[3]]
            })
            .collect();
        blocks.push(vec![300.0, 160.0 + 1622.0 * 0.0, 20.0]);
        let cost = LineCost {
            camera,
            line_y: 33.9,
            x: 0.0,
            time: 1.37,
            times: times.to_vec(),
        };
        let eval = |b: &[Vec<f64>], want: bool| {
            let views: Vec<BlockValues<'_>> = b
                .iter()
                .map(|v| BlockValues {
                    values: v,
                    prepared: &[],
                })
                .collect();
            let mut r = [0.0; 2];
            let mut store: Vec<Vec<f64>> = b.iter().map(|v| vec![0.0; 2 * v.len()]).collect();
            {
                let mut jac: Vec<Option<&mut [f64]>> = store
                    .iter_mut()
                    .map(|j| if want { Some(j.as_mut_slice()) } else { None })
                    .collect();
                cost.evaluate(&views, &mut r, &mut jac).unwrap();
            }
            (r, store)
        };
        let (_, analytic) = eval(&blocks, true);
        for (bi, block) in blocks.iter().enumerate() {
            let len = block.len();
            for c in 0..len {
                let h = if len == 7 && c >= 3 { 1e-6 } else { 1e-3 };
                let (mut up, mut down) = (blocks.clone(), blocks.clone());
                up[bi][c] += h;
                down[bi][c] -= h;
                let num = [0, 1].map(|r| (eval(&up, false).0[r] - eval(&down, false).0[r]) / (2.0 * h));
                if len == 7 && c >= 3 {
                    continue; // compared on the complement below
                }
                for r in 0..2 {
                    let a = analytic[bi][r * len + c];
                    assert!(
                        (a - num[r]).abs() < 1e-6 * (1.0 + a.abs()),
                        "block {bi} col {c}: {a} vs {}",
                        num[r]
                    );
                }
            }
            if len == 7 {
                // d r / d q along the complement basis of q.
                let q = &block[3..];
                let basis = [
                    [-q[1], -q[2], -q[3]],
                    [q[0], -q[3], q[2]],
                    [q[3], q[0], -q[1]],
                    [-q[2], q[1], q[0]],
                ];
                for col in 0..3 {
                    let h = 1e-6;
                    let (mut up, mut down) = (blocks.clone(), blocks.clone());
                    for i in 0..4 {
                        up[bi][3 + i] += h * basis[i][col];
                        down[bi][3 + i] -= h * basis[i][col];
                    }
                    for r in 0..2 {
                        let num = (eval(&up, false).0[r] - eval(&down, false).0[r]) / (2.0 * h);
                        let a: f64 = (0..4).map(|i| analytic[bi][r * 7 + 3 + i] * basis[i][col]).sum();
                        assert!(
                            (a - num).abs() < 1e-5 * (1.0 + a.abs()),
                            "block {bi} tangent {col}: {a} vs {num}"
                        );
                    }
                }
            }
        }
        // The IMU prior.
        let prior = AttitudePriorCost {
            observed: AngleAxis::from_vector(Vector3::new(0.01, -0.02, 0.03)).matrix(),
        };
        let v = blocks[1].clone();
        let run = |v: &[f64], want: bool| {
            let mut r = [0.0; 3];
            let mut j = vec![0.0; 21];
            {
                let mut jac: Vec<Option<&mut [f64]>> = vec![if want { Some(j.as_mut_slice()) } else { None }];
                prior
                    .evaluate(
                        &[BlockValues {
                            values: v,
                            prepared: &[],
                        }],
                        &mut r,
                        &mut jac,
                    )
                    .unwrap();
            }
            (r, j)
        };
        let (_, j) = run(&v, true);
        let q = &v[3..];
        let basis = [
            [-q[1], -q[2], -q[3]],
            [q[0], -q[3], q[2]],
            [q[3], q[0], -q[1]],
            [-q[2], q[1], q[0]],
        ];
        for col in 0..3 {
            let h = 1e-6;
            let (mut up, mut down) = (v.clone(), v.clone());
            for i in 0..4 {
                up[3 + i] += h * basis[i][col];
                down[3 + i] -= h * basis[i][col];
            }
            for r in 0..3 {
                let num = (run(&up, false).0[r] - run(&down, false).0[r]) / (2.0 * h);
                let a: f64 = (0..4).map(|i| j[r * 7 + 3 + i] * basis[i][col]).sum();
                assert!((a - num).abs() < 1e-7, "IMU prior tangent {col}: {a} vs {num}");
            }
        }
    }
}
