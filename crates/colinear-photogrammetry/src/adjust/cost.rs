//! The residual blocks of the photogrammetric adjustment: the collinearity
//! equations of one image observation, and prior observations of
//! parameters (weighted control, GNSS/IMU, camera calibration).

use colinear_geometry::{
    project, BrownDistortion, GeometryError, InteriorOrientation, Opk, Pok, ProjectionJacobians, RotationKind,
    RotationParameterisation, UnitQuaternion, Vector2, Vector3,
};
use colinear_lsq::CostFunction;
use nalgebra::DMatrix;

/// Number of values of a photo block: X0, Y0, Z0 and the rotation's.
pub fn photo_block_len(kind: RotationKind) -> usize {
    3 + kind.len()
}

/// Collinearity residual `project(photo, camera, point) − measured`
/// (2 components, photo units). Parameter blocks: photo
/// `[X0, Y0, Z0, rotation…]` (local object frame), camera
/// `[c, x0, y0, k1, k2, k3, p1, p2]`, point `[X, Y, Z]` (local object frame).
pub struct ImageObservationCost {
    /// Measured photo coordinates.
    pub measured: Vector2<f64>,
    /// Rotation parameterisation of the photo block.
    pub kind: RotationKind,
}

fn fill<const N: usize, R: RotationParameterisation<N>>(
    rot: &R,
    io: &InteriorOrientation,
    centre: &Vector3,
    point: &Vector3,
    measured: &Vector2<f64>,
    r: &mut [f64],
    jac: &mut [Option<&mut DMatrix<f64>>],
) -> Result<(), GeometryError> {
    let want = jac.iter().any(|j| j.is_some());
    let mut j = ProjectionJacobians::<N>::default();
    let xy = project(io, rot, centre, point, want.then_some(&mut j))?;
    r[0] = xy.x - measured.x;
    r[1] = xy.y - measured.y;
    if let Some(m) = jac[0].as_deref_mut() {
        m.view_mut((0, 0), (2, 3)).copy_from(&j.d_xy_d_centre);
        m.view_mut((0, 3), (2, N)).copy_from(&j.d_xy_d_rotation);
    }
    if let Some(m) = jac[1].as_deref_mut() {
        m.view_mut((0, 0), (2, 3)).copy_from(&j.d_xy_d_io);
        m.view_mut((0, 3), (2, 5)).copy_from(&j.d_xy_d_distortion);
    }
    if let Some(m) = jac[2].as_deref_mut() {
        m.copy_from(&j.d_xy_d_point);
    }
    Ok(())
}

impl CostFunction for ImageObservationCost {
    fn num_residuals(&self) -> usize {
        2
    }

    fn evaluate(
        &self,
        params: &[&[f64]],
        residuals: &mut [f64],
        jacobians: &mut [Option<&mut DMatrix<f64>>],
    ) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        let (ph, cam, pt) = (params[0], params[1], params[2]);
        let centre = Vector3::new(ph[0], ph[1], ph[2]);
        let io = InteriorOrientation::with_distortion(
            cam[0],
            cam[1],
            cam[2],
            BrownDistortion::from_array([cam[3], cam[4], cam[5], cam[6], cam[7]]),
        )?;
        let point = Vector3::new(pt[0], pt[1], pt[2]);
        let m = &self.measured;
        match self.kind {
            RotationKind::Opk => fill(
                &Opk::new(ph[3], ph[4], ph[5]),
                &io,
                &centre,
                &point,
                m,
                residuals,
                jacobians,
            )?,
            RotationKind::Pok => fill(
                &Pok::new(ph[3], ph[4], ph[5]),
                &io,
                &centre,
                &point,
                m,
                residuals,
                jacobians,
            )?,
            RotationKind::Quaternion => {
                let q = UnitQuaternion::new(ph[3], ph[4], ph[5], ph[6])?;
                fill(&q, &io, &centre, &point, m, residuals, jacobians)?
            }
            RotationKind::AngleAxis => {
                return Err(Box::new(GeometryError::UnknownRotationKind(
                    "angle_axis (not adjustable)".into(),
                )))
            }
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
        params: &[&[f64]],
        residuals: &mut [f64],
        jacobians: &mut [Option<&mut DMatrix<f64>>],
    ) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        for (i, (&c, &v)) in self.components.iter().zip(&self.values).enumerate() {
            let mut d = params[0][c] - v;
            if self.angle[i] {
                d = (d + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
            }
            residuals[i] = d;
        }
        if let Some(j) = jacobians[0].as_deref_mut() {
            j.fill(0.0);
            for (i, &c) in self.components.iter().enumerate() {
                j[(i, c)] = 1.0;
            }
        }
        debug_assert!(params[0].len() == self.block_len);
        Ok(())
    }
}
