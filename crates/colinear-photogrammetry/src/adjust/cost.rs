//! The residual blocks of the photogrammetric adjustment: the collinearity
//! equations of one image observation, and prior observations of
//! parameters (weighted control, GNSS/IMU, camera calibration); and the
//! preparation of a photo block — its rotation matrix and the matrix's
//! derivatives, computed once per evaluation for all the photo's
//! observations instead of the trigonometry once per observation.

use super::AdjustedRotation;
use colinear_geometry::{
    project_with_derivatives, BrownDistortion, GeometryError, InteriorOrientation, Matrix3, Opk, Pok,
    ProjectionJacobians, RotationParameterisation, UnitQuaternion, Vector2, Vector3,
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
/// (2 components, photo units). Parameter blocks: photo
/// `[X0, Y0, Z0, rotation…]` (local object frame, prepared by
/// [`PhotoPreparation`]), camera `[c, x0, y0, k1, k2, k3, p1, p2]`, point
/// `[X, Y, Z]` (local object frame).
pub struct ImageObservationCost {
    /// Measured photo coordinates.
    pub measured: Vector2<f64>,
    /// Rotation parameterisation of the photo block.
    pub kind: AdjustedRotation,
}

fn fill<const N: usize>(
    prepared: &[f64],
    io: &InteriorOrientation,
    centre: &Vector3,
    point: &Vector3,
    measured: &Vector2<f64>,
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
    let xy = project_with_derivatives(io, &rot, &d_rot, centre, point, want.then_some(&mut j))?;
    r[0] = xy.x - measured.x;
    r[1] = xy.y - measured.y;
    // Row-major 2 × ambient: photo (3 + N), camera (8), point (3).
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
                m[row * 8 + c] = j.d_xy_d_io[(row, c)];
            }
            for c in 0..5 {
                m[row * 8 + 3 + c] = j.d_xy_d_distortion[(row, c)];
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
        let io = InteriorOrientation::with_distortion(
            cam[0],
            cam[1],
            cam[2],
            BrownDistortion::from_array([cam[3], cam[4], cam[5], cam[6], cam[7]]),
        )?;
        let point = Vector3::new(pt[0], pt[1], pt[2]);
        let m = &self.measured;
        match self.kind {
            AdjustedRotation::Opk | AdjustedRotation::Pok => {
                fill::<3>(ph.prepared, &io, &centre, &point, m, residuals, jacobians)?
            }
            AdjustedRotation::Quaternion => fill::<4>(ph.prepared, &io, &centre, &point, m, residuals, jacobians)?,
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
