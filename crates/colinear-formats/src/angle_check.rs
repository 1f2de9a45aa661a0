//! The one plausibility check on angles as read: a rotation parameter
//! beyond a full turn is written by no one, while a table of
//! degrees or gon read as radians gives a silent nonsense (σ0 in the
//! thousands, exit 0). Such a value is refused, naming the likely unit.

use colinear_geometry::{AngleUnit, RotationKind};
use std::f64::consts::TAU;

/// The first rotation parameter of `params` (in `unit`) beyond a full turn
/// in that unit (2π rad, 360 deg, 400 gon): its name and the problem, with
/// the likely unit for radians. Quaternion components are not angles and
/// always pass. No one writes such an angle; degrees or gon read as
/// radians, or a typo (#29: omega = 1000 gon), would be a silent nonsense.
pub fn implausible_angles(kind: RotationKind, unit: AngleUnit, params: &[f64]) -> Option<(&'static str, String)> {
    if kind == RotationKind::Quaternion {
        return None;
    }
    let turn = match unit {
        AngleUnit::Rad => TAU,
        AngleUnit::Deg => 360.0,
        AngleUnit::Gon => 400.0,
    };
    let names = kind.param_names();
    params.iter().zip(names).find(|(v, _)| v.abs() > turn).map(|(v, n)| {
        let problem = if unit == AngleUnit::Rad {
            let likely = if v.abs() <= 400.0 {
                "are they in deg or gon? set angle_unit"
            } else {
                "and beyond 400 it is no angle in deg or gon either"
            };
            format!(
                "= {v} rad is more than a full turn: the angles are read as radians \
                 (angle_unit = \"rad\", the default); {likely}"
            )
        } else {
            format!(
                "= {v} {} is more than a full turn ({turn} {})",
                unit.name(),
                unit.name()
            )
        };
        (*n, problem)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_radians_beyond_a_full_turn_are_refused() {
        let opk = RotationKind::Opk;
        assert!(implausible_angles(opk, AngleUnit::Rad, &[0.1, -0.3, 6.2]).is_none());
        let (name, why) = implausible_angles(opk, AngleUnit::Rad, &[0.12, -0.31, 102.8]).unwrap();
        assert_eq!(name, "kappa");
        assert!(why.contains("deg or gon"), "{why}");
        assert!(implausible_angles(opk, AngleUnit::Gon, &[0.12, -0.31, 102.8]).is_none());
        let (name, why) = implausible_angles(opk, AngleUnit::Gon, &[1000.0, 0.0, 0.0]).unwrap();
        assert_eq!(
            (name, why.as_str()),
            ("omega", "= 1000 gon is more than a full turn (400 gon)")
        );
        assert!(implausible_angles(opk, AngleUnit::Deg, &[0.0, 0.0, 359.0]).is_none());
        assert!(implausible_angles(opk, AngleUnit::Deg, &[0.0, 0.0, 361.0]).is_some());
        assert!(implausible_angles(RotationKind::Quaternion, AngleUnit::Rad, &[9.0, 0.0, 0.0, 0.0]).is_none());
    }
}
