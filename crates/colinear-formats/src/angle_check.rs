//! The one plausibility check on angles as read: in radians, a rotation
//! parameter beyond a full turn is written by no one, while a table of
//! degrees or gon read as radians gives a silent nonsense (σ0 in the
//! thousands, exit 0). Such a value is refused, naming the likely unit.

use colinear_geometry::{AngleUnit, RotationKind};
use std::f64::consts::TAU;

/// The first rotation parameter of `params` (in `unit`) that cannot be an
/// angle in radians: its name and the problem, with the likely unit.
/// Quaternion components are not angles and always pass.
pub fn implausible_radians(kind: RotationKind, unit: AngleUnit, params: &[f64]) -> Option<(&'static str, String)> {
    if unit != AngleUnit::Rad || kind == RotationKind::Quaternion {
        return None;
    }
    let names = kind.param_names();
    params.iter().zip(names).find(|(v, _)| v.abs() > TAU).map(|(v, n)| {
        let likely = if v.abs() <= 400.0 {
            "are they in deg or gon? set angle_unit"
        } else {
            "and beyond 400 it is no angle in deg or gon either"
        };
        (
            *n,
            format!(
                "= {v} rad is more than a full turn: the angles are read as radians \
                 (angle_unit = \"rad\", the default); {likely}"
            ),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_radians_beyond_a_full_turn_are_refused() {
        let opk = RotationKind::Opk;
        assert!(implausible_radians(opk, AngleUnit::Rad, &[0.1, -0.3, 6.2]).is_none());
        let (name, why) = implausible_radians(opk, AngleUnit::Rad, &[0.12, -0.31, 102.8]).unwrap();
        assert_eq!(name, "kappa");
        assert!(why.contains("deg or gon"), "{why}");
        assert!(implausible_radians(opk, AngleUnit::Gon, &[0.12, -0.31, 102.8]).is_none());
        assert!(implausible_radians(RotationKind::Quaternion, AngleUnit::Rad, &[9.0, 0.0, 0.0, 0.0]).is_none());
    }
}
