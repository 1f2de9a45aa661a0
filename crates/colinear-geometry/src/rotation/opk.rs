//! omega-phi-kappa, the chapter's (and Kraus') primary rotation.

use super::{
    check_finite, check_rotation, rot_x, rot_y, rot_z, skew, Matrix3, Rotation, RotationParameterisation, Vector3,
    GIMBAL_LOCK_COS,
};
use crate::GeometryError;
use nalgebra::SVector;

/// omega, phi, kappa (radians): `R = R_x(omega) · R_y(phi) · R_z(kappa)`,
/// R mapping photo space into object space.
///
/// Entries: `r11 = cos phi cos kappa`, `r13 = sin phi`,
/// `r23 = −sin omega cos phi`, `r33 = cos omega cos phi`.
/// Wolf/ASPRS' `M = R3(kappa) R2(phi) R1(omega)` is `Rᵀ` for the same angles,
/// so their angles compare directly. Singular (gimbal lock) at phi = ±90°.
///
/// ```
/// use colinear_geometry::rotation::{Opk, Rotation};
/// let r = Opk::new(0.0, 0.3, 0.0).matrix();
/// assert!((r[(0, 2)] - 0.3f64.sin()).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Opk {
    /// Rotation about the object x axis (primary), radians.
    pub omega: f64,
    /// Rotation about the once-rotated y axis (secondary), radians.
    pub phi: f64,
    /// Rotation about the twice-rotated z axis (tertiary), radians.
    pub kappa: f64,
}

impl Opk {
    /// From three angles in radians.
    pub fn new(omega: f64, phi: f64, kappa: f64) -> Self {
        Opk { omega, phi, kappa }
    }

    /// Checks that the angles are finite.
    pub fn try_new(omega: f64, phi: f64, kappa: f64) -> Result<Self, GeometryError> {
        check_finite("omega-phi-kappa angle", &[omega, phi, kappa])?;
        Ok(Opk::new(omega, phi, kappa))
    }

    /// True within `cos_tol` of gimbal lock (phi = ±90°).
    pub fn is_near_gimbal_lock(&self, cos_tol: f64) -> bool {
        self.phi.cos().abs() < cos_tol
    }
}

impl Rotation for Opk {
    fn matrix(&self) -> Matrix3 {
        rot_x(self.omega) * rot_y(self.phi) * rot_z(self.kappa)
    }

    /// `phi = asin(r13)`, `omega = atan2(−r23, r33)`, `kappa = atan2(−r12, r11)`;
    /// phi in [−90°, 90°], the others in (−180°, 180°]. Gimbal lock is an error.
    fn try_from_matrix(r: &Matrix3) -> Result<Self, GeometryError> {
        check_rotation(r)?;
        let cos_phi = r[(0, 0)].hypot(r[(0, 1)]);
        if cos_phi < GIMBAL_LOCK_COS {
            return Err(GeometryError::GimbalLock {
                parameterisation: "opk",
                cos_middle: cos_phi,
            });
        }
        // atan2 keeps phi accurate near ±90°, where asin loses digits.
        let phi = r[(0, 2)].atan2(cos_phi);
        let omega = (-r[(1, 2)]).atan2(r[(2, 2)]);
        let kappa = (-r[(0, 1)]).atan2(r[(0, 0)]);
        Ok(Opk { omega, phi, kappa })
    }
}

impl RotationParameterisation<3> for Opk {
    /// `∂R/∂omega = [e_x]× R`, `∂R/∂phi = [R_x(omega) e_y]× R`,
    /// `∂R/∂kappa = R [e_z]×`.
    fn d_matrix_d_params(&self) -> [Matrix3; 3] {
        let r = self.matrix();
        let axis_phi = rot_x(self.omega) * Vector3::y();
        [skew(&Vector3::x()) * r, skew(&axis_phi) * r, r * skew(&Vector3::z())]
    }
    fn plus(&self, d: &SVector<f64, 3>) -> Self {
        Opk::new(self.omega + d[0], self.phi + d[1], self.kappa + d[2])
    }
    fn params(&self) -> SVector<f64, 3> {
        SVector::from([self.omega, self.phi, self.kappa])
    }
}
