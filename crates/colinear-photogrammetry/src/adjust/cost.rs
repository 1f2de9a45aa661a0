//! The residual blocks of the photogrammetric adjustment: the collinearity
//! equations of one image observation, and prior observations of
//! parameters (weighted control, GNSS/IMU, camera calibration); and the
//! preparation of a photo block — its rotation matrix and the matrix's
//! derivatives, computed once per evaluation for all the photo's
//! observations instead of the trigonometry once per observation.

use super::{AdjustedRotation, ResidualFrame};
use colinear_geometry::{
    project_with_derivatives, BrownDistortion, CameraModelKind, GeometryError, InteriorOrientation, Matrix3,
    OpenCvCamera, Opk, Pok, ProjectionJacobians, RotationParameterisation, UnitQuaternion, Vector2, Vector3,
};
use colinear_lsq::{BlockValues, CostFunction, EvaluationError, Preparation};

/// Number of values of a photo block: X0, Y0, Z0 and the rotation's.
pub fn photo_block_len(kind: AdjustedRotation) -> usize {
    3 + kind.len()
}

/// The preparation of a photo block `[X0, Y0, Z0, rotation…]`: R (photo →
/// object) and `∂R/∂θᵢ` for each rotation parameter, column-major 3 × 3 each.
pub struct PhotoPreparation {
    /// The rotation parameterisation of the photo blocks.
    pub kind: AdjustedRotation,
}

fn write_matrices<const N: usize, R: RotationParameterisation<N>>(rot: &R, out: &mut [f64]) {
    out[..9].copy_from_slice(rot.matrix().as_slice());
    for (i, d) in rot.d_matrix_d_params().iter().enumerate() {
        out[9 * (i + 1)..9 * (i + 2)].copy_from_slice(d.as_slice());
    }
}

impl Preparation for PhotoPreparation {
    fn len(&self) -> usize {
        9 * (1 + self.kind.len())
    }

    fn prepare(&self, v: &[f64], out: &mut [f64]) -> Result<(), EvaluationError> {
        match self.kind {
            AdjustedRotation::Opk => write_matrices(&Opk::new(v[3], v[4], v[5]), out),
            AdjustedRotation::Pok => write_matrices(&Pok::new(v[3], v[4], v[5]), out),
            AdjustedRotation::Quaternion => write_matrices(&UnitQuaternion::new(v[3], v[4], v[5], v[6])?, out),
        }
        Ok(())
    }
}

/// Collinearity residual `project(photo, camera, point) − measured`
/// (2 components, in the camera's units: photo units for the
/// photogrammetric camera, pixels for the OpenCV camera). Parameter blocks:
/// photo `[X0, Y0, Z0, rotation…]` (local object frame, prepared by
/// [`PhotoPreparation`]), camera (its model's values:
/// `[c, x0, y0, k1, k2, k3, p1, p2, b1, b2, aspect]` or OpenCV's 17), point `[X, Y, Z]`
/// (local object frame).
pub struct ImageObservationCost {
    /// Measured coordinates.
    pub measured: Vector2<f64>,
    /// Rotation parameterisation of the photo block.
    pub kind: AdjustedRotation,
    /// Where the residual is formed (the photogrammetric camera's choice;
    /// the OpenCV camera's residual is in pixels, on the distorted point).
    pub frame: ResidualFrame,
    /// The camera's model.
    pub model: CameraModelKind,
}

/// The OpenCV camera's residual `uv(p) − measured`, `p = Rᵀ (X − X0)` in
/// photo space turned to OpenCV's frame, `diag(1, −1, −1) p`; with
/// `A = ∂uv/∂p`: `∂/∂X = A Rᵀ`, `∂/∂X0 = −A Rᵀ`, `∂/∂θᵢ = A (∂R/∂θᵢ)ᵀ (X − X0)`.
fn fill_opencv<const N: usize>(
    prepared: &[f64],
    cam: &[f64],
    centre: &Vector3,
    point: &Vector3,
    measured: &Vector2<f64>,
    r: &mut [f64],
    jac: &mut [Option<&mut [f64]>],
) -> Result<(), GeometryError> {
    let mut v = [0.0; 17];
    v.copy_from_slice(cam);
    let camera = OpenCvCamera::from_values(&v)?;
    let rot = Matrix3::from_column_slice(&prepared[..9]);
    let d = point - centre;
    let p = rot.transpose() * d;
    let (uv, j) = camera.project_photo_space(&p)?;
    r[0] = uv.x - measured.x;
    r[1] = uv.y - measured.y;
    let a = j.d_uv_d_point;
    let d_point = a * rot.transpose();
    if let Some(m) = jac[0].as_deref_mut() {
        let w = 3 + N;
        for i in 0..N {
            let d_rot = Matrix3::from_column_slice(&prepared[9 * (i + 1)..9 * (i + 2)]);
            let col = a * (d_rot.transpose() * d);
            m[3 + i] = col.x;
            m[w + 3 + i] = col.y;
        }
        for row in 0..2 {
            for c in 0..3 {
                m[row * w + c] = -d_point[(row, c)];
            }
        }
    }
    if let Some(m) = jac[1].as_deref_mut() {
        for row in 0..2 {
            for c in 0..17 {
                m[row * 17 + c] = j.d_uv_d_params[(row, c)];
            }
        }
    }
    if let Some(m) = jac[2].as_deref_mut() {
        for row in 0..2 {
            for c in 0..3 {
                m[row * 3 + c] = d_point[(row, c)];
            }
        }
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn fill<const N: usize>(
    prepared: &[f64],
    io: &InteriorOrientation,
    centre: &Vector3,
    point: &Vector3,
    measured: &Vector2<f64>,
    frame: ResidualFrame,
    r: &mut [f64],
    jac: &mut [Option<&mut [f64]>],
) -> Result<(), GeometryError> {
    let want = jac.iter().any(|j| j.is_some());
    let rot = Matrix3::from_column_slice(&prepared[..9]);
    let mut d_rot = [Matrix3::zeros(); N];
    for (i, d) in d_rot.iter_mut().enumerate() {
        *d = Matrix3::from_column_slice(&prepared[9 * (i + 1)..9 * (i + 2)]);
    }
    let mut j = ProjectionJacobians::<N>::default();
    match frame {
        ResidualFrame::Measured => {
            let xy = project_with_derivatives(io, &rot, &d_rot, centre, point, want.then_some(&mut j))?;
            r[0] = xy.x - measured.x;
            r[1] = xy.y - measured.y;
        }
        ResidualFrame::Corrected => {
            // (x0, y0) + x_u from the distortion-free projection, against the
            // measurement corrected at x_d = x_measured − (x0, y0):
            // ∂/∂(x0, y0) = ∂x_u/∂x_d, ∂/∂(k, p) = −∂Δ/∂(k, p).
            let ideal = InteriorOrientation {
                distortion: BrownDistortion::none(),
                ..*io
            };
            let xy = project_with_derivatives(&ideal, &rot, &d_rot, centre, point, want.then_some(&mut j))?;
            let corr = io.distortion.correction(&(measured - Vector2::new(io.x0, io.y0)));
            let corrected = measured + corr.delta;
            r[0] = xy.x - corrected.x;
            r[1] = xy.y - corrected.y;
            if want {
                let jd = corr.d_undistorted_d_distorted;
                for row in 0..2 {
                    j.d_xy_d_io[(row, 1)] = jd[(row, 0)];
                    j.d_xy_d_io[(row, 2)] = jd[(row, 1)];
                    for c in 0..8 {
                        j.d_xy_d_distortion[(row, c)] = -corr.d_undistorted_d_params[(row, c)];
                    }
                }
            }
        }
    }
    // Row-major 2 × ambient: photo (3 + N), camera (11), point (3).
    if let Some(m) = jac[0].as_deref_mut() {
        let a = 3 + N;
        for row in 0..2 {
            for c in 0..3 {
                m[row * a + c] = j.d_xy_d_centre[(row, c)];
            }
            for c in 0..N {
                m[row * a + 3 + c] = j.d_xy_d_rotation[(row, c)];
            }
        }
    }
    if let Some(m) = jac[1].as_deref_mut() {
        for row in 0..2 {
            for c in 0..3 {
                m[row * 11 + c] = j.d_xy_d_io[(row, c)];
            }
            for c in 0..8 {
                m[row * 11 + 3 + c] = j.d_xy_d_distortion[(row, c)];
            }
        }
    }
    if let Some(m) = jac[2].as_deref_mut() {
        for row in 0..2 {
            for c in 0..3 {
                m[row * 3 + c] = j.d_xy_d_point[(row, c)];
            }
        }
    }
    Ok(())
}

impl CostFunction for ImageObservationCost {
    fn num_residuals(&self) -> usize {
        2
    }

    fn evaluate(
        &self,
        blocks: &[BlockValues<'_>],
        residuals: &mut [f64],
        jacobians: &mut [Option<&mut [f64]>],
    ) -> Result<(), EvaluationError> {
        let (ph, cam, pt) = (blocks[0], blocks[1].values, blocks[2].values);
        let centre = Vector3::new(ph.values[0], ph.values[1], ph.values[2]);
        if self.model == CameraModelKind::OpenCv {
            let point = Vector3::new(pt[0], pt[1], pt[2]);
            let m = &self.measured;
            match self.kind {
                AdjustedRotation::Opk | AdjustedRotation::Pok => {
                    fill_opencv::<3>(ph.prepared, cam, &centre, &point, m, residuals, jacobians)?
                }
                AdjustedRotation::Quaternion => {
                    fill_opencv::<4>(ph.prepared, cam, &centre, &point, m, residuals, jacobians)?
                }
            }
            return Ok(());
        }
        let io = InteriorOrientation::with_distortion(
            cam[0],
            cam[1],
            cam[2],
            BrownDistortion::from_array(std::array::from_fn(|i| cam[3 + i])),
        )?;
        let point = Vector3::new(pt[0], pt[1], pt[2]);
        let (m, f) = (&self.measured, self.frame);
        match self.kind {
            AdjustedRotation::Opk | AdjustedRotation::Pok => {
                fill::<3>(ph.prepared, &io, &centre, &point, m, f, residuals, jacobians)?
            }
            AdjustedRotation::Quaternion => fill::<4>(ph.prepared, &io, &centre, &point, m, f, residuals, jacobians)?,
        }
        Ok(())
    }
}

/// Prior observation of some components of one parameter block:
/// `x[components[i]] − values[i]`, angle differences wrapped to (−π, π].
pub struct PriorCost {
    /// Which ambient components are observed.
    pub components: Vec<usize>,
    /// Their observed values.
    pub values: Vec<f64>,
    /// Per observed component: is it an angle (difference wrapped)?
    pub angle: Vec<bool>,
    /// Ambient size of the block.
    pub block_len: usize,
}

impl PriorCost {
    /// An observation of a block's first three components (a point's
    /// coordinates, a centre), none of them angles.
    pub fn xyz(observed: Vector3, block_len: usize) -> Self {
        PriorCost {
            components: vec![0, 1, 2],
            values: vec![observed.x, observed.y, observed.z],
            angle: vec![false; 3],
            block_len,
        }
    }
}

impl CostFunction for PriorCost {
    fn num_residuals(&self) -> usize {
        self.components.len()
    }

    fn evaluate(
        &self,
        blocks: &[BlockValues<'_>],
        residuals: &mut [f64],
        jacobians: &mut [Option<&mut [f64]>],
    ) -> Result<(), EvaluationError> {
        let x = blocks[0].values;
        for (i, (&c, &v)) in self.components.iter().zip(&self.values).enumerate() {
            let mut d = x[c] - v;
            if self.angle[i] {
                d = (d + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
            }
            residuals[i] = d;
        }
        if let Some(j) = jacobians[0].as_deref_mut() {
            j.fill(0.0);
            for (i, &c) in self.components.iter().enumerate() {
                j[i * self.block_len + c] = 1.0;
            }
        }
        debug_assert!(x.len() == self.block_len);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use colinear_geometry::numdiff;
    use nalgebra::{SMatrix, SVector};

    const PHOTO: [f64; 6] = [12.0, -30.0, 1500.0, 0.02, -0.03, 0.4];
    /// c, x0, y0, k1, k2, k3, p1, p2, b1, b2, aspect: every term non-zero.
    const CAMERA: [f64; 11] = [
        152.0, 0.011, -0.017, 2.0e-5, -3.0e-9, 1.0e-13, 4.0e-6, -5.0e-6, 3.0e-4, -2.0e-4, 4.0e-4,
    ];
    const POINT: [f64; 3] = [310.0, -220.0, 25.0];

    /// The residual and its three Jacobians (row-major) at the given values.
    fn evaluate(frame: ResidualFrame, ph: &[f64], cam: &[f64], pt: &[f64]) -> (Vector2<f64>, [Vec<f64>; 3]) {
        let prep = PhotoPreparation {
            kind: AdjustedRotation::Opk,
        };
        let mut prepared = vec![0.0; prep.len()];
        prep.prepare(ph, &mut prepared).unwrap();
        let model = if cam.len() == 17 {
            CameraModelKind::OpenCv
        } else {
            CameraModelKind::Photogrammetric
        };
        let cost = ImageObservationCost {
            measured: Vector2::new(21.3, -14.9),
            kind: AdjustedRotation::Opk,
            frame,
            model,
        };
        let blocks = [
            BlockValues {
                values: ph,
                prepared: &prepared,
            },
            BlockValues {
                values: cam,
                prepared: &[],
            },
            BlockValues {
                values: pt,
                prepared: &[],
            },
        ];
        let mut r = [0.0; 2];
        let (mut a, mut b, mut c) = (vec![0.0; 12], vec![0.0; 2 * cam.len()], vec![0.0; 6]);
        cost.evaluate(&blocks, &mut r, &mut [Some(&mut a), Some(&mut b), Some(&mut c)])
            .unwrap();
        (Vector2::new(r[0], r[1]), [a, b, c])
    }

    fn check<const N: usize>(frame: ResidualFrame, camera: &[f64], which: usize, base: &[f64], step: f64) {
        let analytic = SMatrix::<f64, 2, N>::from_row_slice(&evaluate(frame, &PHOTO, camera, &POINT).1[which]);
        let f = |d: &SVector<f64, N>| {
            let v: Vec<f64> = base.iter().zip(d.iter()).map(|(b, d)| b + d).collect();
            let (ph, cam, pt) = match which {
                0 => (v.as_slice(), camera, &POINT[..]),
                1 => (&PHOTO[..], v.as_slice(), &POINT[..]),
                _ => (&PHOTO[..], camera, v.as_slice()),
            };
            evaluate(frame, ph, cam, pt).0
        };
        // Each column scaled by its parameter's size (the distortion
        // coefficients span 1e-13..1e-5).
        let scale: Vec<f64> = base.iter().map(|b| if *b == 0.0 { 1.0 } else { b.abs() }).collect();
        let g = |d: &SVector<f64, N>| {
            f(&SVector::<f64, N>::from_iterator(
                d.iter().zip(&scale).map(|(d, s)| d * s),
            ))
        };
        let numeric = numdiff::jacobian(g, step);
        let scaled = SMatrix::<f64, 2, N>::from_fn(|r, c| analytic[(r, c)] * scale[c]);
        // Entries below 1e-6 of a photo unit per unit are compared
        // absolutely; in pixels (residuals of ~1000 px, whose rounding the
        // difference quotient magnifies) below 1e-2 px per unit.
        let floor = if camera.len() == 17 { 1e-2 } else { 1e-6 };
        let err = numdiff::max_relative_error(&scaled, &numeric, floor);
        assert!(err < 1e-6, "{frame:?}, block {which}: {err:e}\n{scaled}\n{numeric}");
    }

    #[test]
    fn both_residual_frames_have_jacobians_that_match_numerical_differentiation() {
        for frame in [ResidualFrame::Measured, ResidualFrame::Corrected] {
            check::<6>(frame, &CAMERA, 0, &PHOTO, 1e-4);
            check::<11>(frame, &CAMERA, 1, &CAMERA, 1e-4);
            check::<3>(frame, &CAMERA, 2, &POINT, 1e-4);
        }
    }

    /// fx, fy, cx, cy, skew, k1..k6, p1, p2, s1..s4: every term non-zero.
    const OPENCV: [f64; 17] = [
        2400.0, 2390.0, 1000.5, 760.2, 0.7, -0.12, 0.05, -0.01, 0.003, -0.002, 0.001, 4e-4, -3e-4, 2e-4, -1e-4, 3e-4,
        1e-4,
    ];

    #[test]
    fn the_opencv_residual_has_jacobians_that_match_numerical_differentiation() {
        check::<6>(ResidualFrame::Measured, &OPENCV, 0, &PHOTO, 1e-4);
        check::<17>(ResidualFrame::Measured, &OPENCV, 1, &OPENCV, 1e-4);
        check::<3>(ResidualFrame::Measured, &OPENCV, 2, &POINT, 1e-4);
    }

    #[test]
    fn the_opencv_residual_is_the_pixel_of_the_point_turned_to_opencv_s_frame() {
        // The photo looks straight down (R = I): a point below and to the
        // north lies up the photo (y up), so at v < cy in OpenCV's pixels.
        let pinhole = OpenCvCamera::pinhole(2400.0, 2400.0, 1000.0, 750.0).unwrap().values();
        let ph = [0.0, 0.0, 1000.0, 0.0, 0.0, 0.0];
        let (r, _) = evaluate(ResidualFrame::Measured, &ph, &pinhole, &[100.0, 200.0, 0.0]);
        let uv = r + Vector2::new(21.3, -14.9);
        assert!((uv - Vector2::new(1000.0 + 240.0, 750.0 - 480.0)).norm() < 1e-9, "{uv}");
    }

    #[test]
    fn the_frames_agree_without_distortion_and_differ_with_it() {
        let plain = [152.0, 0.011, -0.017, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let m = evaluate(ResidualFrame::Measured, &PHOTO, &plain, &POINT).0;
        let c = evaluate(ResidualFrame::Corrected, &PHOTO, &plain, &POINT).0;
        assert!((m - c).norm() < 1e-12);
        let m = evaluate(ResidualFrame::Measured, &PHOTO, &CAMERA, &POINT).0;
        let c = evaluate(ResidualFrame::Corrected, &PHOTO, &CAMERA, &POINT).0;
        assert!((m - c).norm() > 1e-6, "{m} {c}");
    }
}
