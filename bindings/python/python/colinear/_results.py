"""The result types of the batch tasks: one per task family, in the shape
of SciPy's ``OptimizeResult`` (a dict whose keys are also attributes), so
that ``out["centres"]`` and ``out.centres`` are the same array."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

__all__ = ["ResectionBatch", "IntersectionBatch", "Monoplot", "Verdict"]


class _Fields(dict):  # type: ignore[type-arg]
    """A dict whose keys are also attributes (read-only)."""

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError:
            raise AttributeError(f"{type(self).__name__} has no field {name!r} (fields: {', '.join(self)})") from None

    def __dir__(self) -> list:  # type: ignore[type-arg]
        return sorted(set(super().__dir__()) | set(self))

    def __repr__(self) -> str:
        fields = ", ".join(f"{k}={getattr(v, 'shape', v)!r}" for k, v in self.items())
        return f"{type(self).__name__}({fields})"


class ResectionBatch(_Fields):
    """The exterior orientations of many photos (:func:`colinear.resect_many`).

    Attributes
    ----------
    centres : ndarray, shape (p, 3)
        Projection centres X0, Y0, Z0 (object units).
    rotations : ndarray, shape (p, 3)
        omega, phi, kappa in the call's ``angle_unit``.
    covariances : ndarray, shape (p, 6, 6)
        Of [X0, Y0, Z0, omega, phi, kappa] (angles in ``angle_unit``).
    sigma0 : numpy.ma.MaskedArray, shape (p,)
        sqrt(vTPv / r); masked where r = 0.
    redundancy : ndarray of int, shape (p,)
        r = 2n - 6 per photo.
    iterations : ndarray of int, shape (p,)
        Gauss-Newton iterations per photo.
    residuals : ndarray, shape (m, 2)
        Per control row, in the order given: computed - measured.
    redundancy_numbers : ndarray, shape (m, 2)
        Diagonal of Qvv P per coordinate.
    w : numpy.ma.MaskedArray, shape (m, 2)
        Baarda's standardised residuals; masked where uncontrolled.
    """

    centres: np.ndarray
    rotations: np.ndarray
    covariances: np.ndarray
    sigma0: "np.ma.MaskedArray[Any, Any]"
    redundancy: np.ndarray
    iterations: np.ndarray
    residuals: np.ndarray
    redundancy_numbers: np.ndarray
    w: "np.ma.MaskedArray[Any, Any]"


class IntersectionBatch(_Fields):
    """Many intersected points (:func:`colinear.intersect_many`).

    Attributes
    ----------
    points : ndarray, shape (n, 3)
        Adjusted X, Y, Z.
    covariances : ndarray, shape (n, 3, 3)
        Their covariances.
    sigma0 : numpy.ma.MaskedArray, shape (n,)
        Masked where r = 0.
    redundancy : ndarray of int, shape (n,)
        r = 2k - 3 for k rays.
    angle : ndarray, shape (n,)
        Largest angle between two rays, in ``angle_unit``.
    glancing : ndarray of bool, shape (n,)
        Angle below 3 degrees.
    """

    points: np.ndarray
    covariances: np.ndarray
    sigma0: "np.ma.MaskedArray[Any, Any]"
    redundancy: np.ndarray
    angle: np.ndarray
    glancing: np.ndarray


class Monoplot(NamedTuple):
    """Object points of monoplotted photo points (:func:`colinear.monoplot`);
    unpacks as ``points, covariances = colinear.monoplot(...)``.

    Attributes
    ----------
    points : ndarray, shape (n, 3)
        X, Y, Z on the heights or the terrain model.
    covariances : ndarray, shape (n, 3, 3)
        From the photo-point sigma and the terrain's sigma.
    """

    points: np.ndarray
    covariances: np.ndarray


class Verdict(_Fields):
    """The verdict before solving (:meth:`colinear.Block.check`), as
    ``docs/check.schema.json`` describes it.

    Attributes
    ----------
    verdict : str
        ``not_solvable``, ``solvable_not_controllable`` or ``controllable``.
    equations, unknowns, conditions : int
        n, u and the conditions between the unknowns.
    redundancy : int
        r = n - u + conditions.
    findings : list of dict
        ``{severity, code, message}`` per finding.
    """

    verdict: str
    equations: int
    unknowns: int
    conditions: int
    redundancy: int
    findings: list  # type: ignore[type-arg]
