//! phi-omega-kappa, the alternative sequence of the chapter (common for
//! close-range and terrestrial photos, where phi is the primary swing).

use super::{
    check_finite, check_rotation, rot_x, rot_y, skew, Matrix3, Rotation, RotationParameterisation, Vector3,
    GIMBAL_LOCK_COS,
};
use crate::GeometryError;
use nalgebra::SVector;

/// phi, omega, kappa (radians): `R = R_y(phi) · R_x(omega) · R_z(kappa)`,
/// R mapping photo space into object space.
///
/// Entries: `r23 = −sin omega`, `r13 = sin phi cos omega`,
/// `r33 = cos phi cos omega`, `r21 = cos omega sin kappa`,
/// `r22 = cos omega cos kappa`. Singular (gimbal lock) at omega = ±90°.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pok {
    /// Rotation about the object y axis (primary), radians.
    pub phi: f64,
    /// Rotation about the once-rotated x axis (secondary), radians.
    pub omega: f64,
    /// Rotation about the twice-rotated z axis (tertiary), radians.
    pub kappa: f64,
}

impl Pok {
    /// From three angles in radians, in the order of application.
    pub fn new(phi: f64, omega: f64, kappa: f64) -> Self {
        Pok { phi, omega, kappa }
    }

    /// Checks that the angles are finite.
    pub fn try_new(phi: f64, omega: f64, kappa: f64) -> Result<Self, GeometryError> {
        check_finite("phi-omega-kappa angle", &[phi, omega, kappa])?;
        Ok(Pok::new(phi, omega, kappa))
    }
}

impl Rotation for Pok {
    fn matrix(&self) -> Matrix3 {
        rot_y(self.phi) * rot_x(self.omega) * super::rot_z(self.kappa)
    }

    /// `omega = asin(−r23)`, `phi = atan2(r13, r33)`, `kappa = atan2(r21, r22)`.
    fn try_from_matrix(r: &Matrix3) -> Result<Self, GeometryError> {
        check_rotation(r)?;
        let cos_omega = r[(1, 0)].hypot(r[(1, 1)]);
        if cos_omega < GIMBAL_LOCK_COS {
            return Err(GeometryError::GimbalLock {
                parameterisation: "pok",
                cos_middle: cos_omega,
            });
        }
        let omega = (-r[(1, 2)]).atan2(cos_omega);
        let phi = r[(0, 2)].atan2(r[(2, 2)]);
        let kappa = r[(1, 0)].atan2(r[(1, 1)]);
        Ok(Pok { phi, omega, kappa })
    }
}

impl RotationParameterisation<3> for Pok {
    /// Parameters in the order (phi, omega, kappa):
    /// `∂R/∂phi = [e_y]× R`, `∂R/∂omega = [R_y(phi) e_x]× R`, `∂R/∂kappa = R [e_z]×`.
    fn d_matrix_d_params(&self) -> [Matrix3; 3] {
        let r = self.matrix();
        let axis_omega = rot_y(self.phi) * Vector3::x();
        [skew(&Vector3::y()) * r, skew(&axis_omega) * r, r * skew(&Vector3::z())]
    }
    fn plus(&self, d: &SVector<f64, 3>) -> Self {
        Pok::new(self.phi + d[0], self.omega + d[1], self.kappa + d[2])
    }
    fn params(&self) -> SVector<f64, 3> {
        SVector::from([self.phi, self.omega, self.kappa])
    }
}
