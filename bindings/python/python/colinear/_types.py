"""The names colinear takes for rotation kinds and angle units, as types:
a type checker flags ``rotation_kind="ypr"`` before the core refuses it."""

from __future__ import annotations

from typing import Literal

__all__ = ["RotationKindName", "AdjustedRotationName", "AngleUnitName", "ResidualFrameName"]

#: ``opk`` (omega-phi-kappa), ``pok`` (phi-omega-kappa), ``quaternion``
#: (q0 scalar first) or ``angle_axis`` (rotation vector; not for adjustments).
RotationKindName = Literal["opk", "pok", "quaternion", "angle_axis"]

#: The rotations an adjustment estimates (a Block's ``rotation``).
AdjustedRotationName = Literal["opk", "pok", "quaternion"]

#: ``rad`` (the default everywhere), ``deg`` or ``gon``.
AngleUnitName = Literal["rad", "deg", "gon"]

#: Where photo residuals are formed (docs/adjustment.md).
ResidualFrameName = Literal["measured", "corrected"]
