"""Rotations and angle units.

Every rotation is the matrix **R that maps photo-space vectors into object
space** (``X - X0 = m R (x - x0, y - y0, -c)``); see docs/conventions.md.

========== ===================== ==========================================
kind       parameters            matrix
========== ===================== ==========================================
opk        omega, phi, kappa     R_x(omega) R_y(phi) R_z(kappa)
pok        phi, omega, kappa     R_y(phi) R_x(omega) R_z(kappa)
quaternion q0, q1, q2, q3        the chapter's R(q) (Hamilton matrix of conj q)
angle_axis vx, vy, vz            exp([v]x) (Rodrigues)
========== ===================== ==========================================

Angles are in ``unit`` (``"rad"``, ``"deg"`` or ``"gon"``); quaternions have
no unit. Wolf/ASPRS' M is R transposed for the same angles.
"""

from __future__ import annotations

from typing import Optional

import numpy as np
import numpy.typing as npt

from . import _native
from ._types import AngleUnitName, RotationKindName
from ._util import guard_panics, rows
from .errors import InputError

__all__ = ["rotation_matrix", "rotation_params", "convert_rotation", "to_rad", "from_rad", "KINDS", "param_count"]

KINDS = {"opk": 3, "pok": 3, "quaternion": 4, "angle_axis": 3}


def param_count(kind: str) -> int:
    """Number of parameters of a rotation kind (3, or 4 for quaternion)."""
    try:
        return KINDS[kind]
    except KeyError:
        raise InputError(f"unknown rotation {kind!r} (expected one of {', '.join(KINDS)})") from None


@guard_panics
def rotation_matrix(params: npt.ArrayLike, kind: RotationKindName = "opk", unit: AngleUnitName = "rad") -> np.ndarray:
    """R (photo to object) of rotation parameters.

    Parameters
    ----------
    params : array_like, shape (k,) or (N, k)
        k = 3, or 4 for the quaternion (q0 scalar first).
    kind : {'opk', 'pok', 'quaternion', 'angle_axis'}, default 'opk'
        The parameterisation.
    unit : {'rad', 'deg', 'gon'}, default 'rad'
        The unit of the angles.

    Returns
    -------
    ndarray, shape (3, 3) or (N, 3, 3)
        The rotation matrices.
    """
    p, single = rows(params, param_count(kind), f"{kind} parameters")
    m = _native.rotation_matrices(p, kind, unit)
    return m[0] if single else m


@guard_panics
def rotation_params(matrix: npt.ArrayLike, kind: RotationKindName = "opk", unit: AngleUnitName = "rad") -> np.ndarray:
    """Parameters of rotation matrices R (photo to object).

    Parameters
    ----------
    matrix : array_like, shape (3, 3) or (N, 3, 3)
        Rotation matrices.
    kind : {'opk', 'pok', 'quaternion', 'angle_axis'}, default 'opk'
        The parameterisation wanted.
    unit : {'rad', 'deg', 'gon'}, default 'rad'
        The unit of the angles.

    Returns
    -------
    ndarray, shape (k,) or (N, k)
        The parameters.

    Raises
    ------
    GimbalLockError
        At phi = +-90 deg (opk) or omega = +-90 deg (pok).
    InputError
        For a matrix that is not a rotation.
    """
    m = np.asarray(matrix, dtype=np.float64)
    single = m.ndim == 2
    if single:
        m = m.reshape(1, 3, 3) if m.shape == (3, 3) else m
    if m.ndim != 3 or m.shape[1:] != (3, 3):
        raise InputError(f"rotation matrices must have shape (3, 3) or (N, 3, 3), got {np.shape(matrix)}")
    p = _native.rotation_params(np.ascontiguousarray(m), kind, unit)
    return p[0] if single else p


def convert_rotation(
    params: npt.ArrayLike,
    from_kind: RotationKindName,
    to_kind: RotationKindName,
    unit: AngleUnitName = "rad",
    to_unit: Optional[AngleUnitName] = None,
) -> np.ndarray:
    """Converts rotation parameters between kinds (and angle units).

    Parameters
    ----------
    params : array_like, shape (k,) or (N, k)
        Parameters in ``from_kind`` and ``unit``.
    from_kind, to_kind : {'opk', 'pok', 'quaternion', 'angle_axis'}
        The parameterisations.
    unit : {'rad', 'deg', 'gon'}, default 'rad'
        The unit of the given angles.
    to_unit : {'rad', 'deg', 'gon'}, optional
        The unit of the returned angles; ``unit`` when not given.

    Returns
    -------
    ndarray, shape (k',) or (N, k')
        The parameters in ``to_kind``.
    """
    return rotation_params(rotation_matrix(params, from_kind, unit), to_kind, to_unit or unit)


def to_rad(values: npt.ArrayLike, unit: AngleUnitName) -> np.ndarray:
    """Angles in ``unit`` to radians.

    Parameters
    ----------
    values : array_like
        Angles.
    unit : {'rad', 'deg', 'gon'}
        Their unit.

    Returns
    -------
    ndarray
        The angles in radians.
    """
    return np.asarray(values, dtype=np.float64) * _native.radians_per_unit(unit)


def from_rad(values: npt.ArrayLike, unit: AngleUnitName) -> np.ndarray:
    """Angles in radians to ``unit``.

    Parameters
    ----------
    values : array_like
        Angles in radians.
    unit : {'rad', 'deg', 'gon'}
        The unit wanted.

    Returns
    -------
    ndarray
        The angles in ``unit``.
    """
    return np.asarray(values, dtype=np.float64) / _native.radians_per_unit(unit)
