"""The image block and its adjustment from Python.

A :class:`Block` holds cameras, photos, points and observations in the
structure of the project file (``docs/project-file.md``); ``block.check()``
gives the chapter's verdict before solving and ``block.adjust()`` the
rigorous adjustment as a :class:`Result` of numpy arrays. Every object here
pickles, so blocks and results travel to worker processes; the compiled core
releases the GIL while it computes, so threads run in parallel.

Units: object coordinates in object units, photo coordinates and camera
parameters in photo units (mm), angles in the block's ``angle_unit``
(rad, deg, gon) everywhere, in and out.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _native
from ._util import guard_panics
from .errors import InputError, NotConvergedError

__all__ = ["Camera", "Photo", "Point", "Block", "Result"]


@dataclass
class Camera:
    """Interior orientation: ``c`` (> 0), ``x0``, ``y0`` and Brown distortion
    ``k1, k2, k3, p1, p2`` (correction form), photo units. ``estimate`` names
    unknown parameters; ``sigma`` maps parameters observed with a prior to
    their sigma."""

    id: str
    c: float
    x0: float = 0.0
    y0: float = 0.0
    k1: float = 0.0
    k2: float = 0.0
    k3: float = 0.0
    p1: float = 0.0
    p2: float = 0.0
    estimate: Sequence[str] = ()
    sigma: Mapping[str, float] = field(default_factory=dict)


@dataclass
class Photo:
    """A photo of ``camera``. ``approx`` (starting values) or ``known``
    (fixed): a mapping with X0, Y0, Z0 and the rotation's parameters (omega,
    phi, kappa for opk) in the block's angle unit; neither: computed.
    ``fixed`` lists components held fixed; ``gnss`` / ``imu`` are priors as
    in the project file."""

    id: str
    camera: str
    approx: Optional[Mapping[str, float]] = None
    known: Optional[Mapping[str, float]] = None
    fixed: Sequence[str] = ()
    gnss: Optional[Mapping[str, Any]] = None
    imu: Optional[Mapping[str, Any]] = None


@dataclass
class Point:
    """An object point: ``role`` control (fixed, or weighted by ``sigma``
    [sX, sY, sZ]), check, or tie (no coordinates needed)."""

    id: str
    X: Optional[float] = None
    Y: Optional[float] = None
    Z: Optional[float] = None
    role: str = "control"
    sigma: Optional[Sequence[float]] = None


def _clean(d: Dict[str, Any]) -> Dict[str, Any]:
    return {k: (list(v) if isinstance(v, tuple) else dict(v) if isinstance(v, Mapping) else v) for k, v in d.items() if v is not None}


class Block:
    """An image block: cameras, photos, points and image observations.

    ``observations``: a mapping or DataFrame with columns ``photo``, ``point``,
    ``x``, ``y`` and optionally ``sigma`` (arrays of equal length).
    """

    def __init__(
        self,
        cameras: Sequence[Camera],
        photos: Sequence[Photo],
        points: Sequence[Point],
        observations: Any,
        *,
        angle_unit: str = "deg",
        rotation: str = "opk",
        photo_sigma: Optional[float] = None,
    ) -> None:
        header: Dict[str, Any] = {"angle_unit": angle_unit, "rotation": rotation}
        if photo_sigma is not None:
            header["photo_sigma"] = float(photo_sigma)
        obs = _observations(observations)
        project = {
            "project": header,
            "camera": [_clean(asdict(c)) for c in cameras],
            "photo": [_clean(asdict(p)) for p in photos],
            "point": [_clean(asdict(p)) for p in points],
            "observation": obs,
        }
        self._project: Dict[str, Any] = json.loads(_native.validate_project(json.dumps(project)))

    @classmethod
    def load(cls, path: str) -> "Block":
        """Reads a project file (.toml or .json, with its CSV files)."""
        b = cls.__new__(cls)
        b._project = json.loads(guard_panics(_native.load_project)(str(path)))
        return b

    @property
    def project(self) -> Dict[str, Any]:
        """The block in the project file's JSON structure (a copy)."""
        copy: Dict[str, Any] = json.loads(json.dumps(self._project))
        return copy

    @property
    def angle_unit(self) -> str:
        """Unit of every angle in and out."""
        return str(self._project["project"]["angle_unit"])

    def __len__(self) -> int:
        return len(self._project["observation"])

    def __repr__(self) -> str:
        p = self._project
        return f"Block({len(p['camera'])} cameras, {len(p['photo'])} photos, {len(p['point'])} points, {len(p['observation'])} observations)"

    def __getstate__(self) -> Dict[str, Any]:
        return {"project": self._project}

    def __setstate__(self, state: Dict[str, Any]) -> None:
        self._project = state["project"]

    @guard_panics
    def check(self) -> Dict[str, Any]:
        """The verdict before solving: ``verdict`` (not_solvable,
        solvable_not_controllable, controllable), ``equations``, ``unknowns``,
        ``conditions``, ``redundancy`` and ``findings``."""
        return dict(json.loads(_native.check_project(json.dumps(self._project))))

    @guard_panics
    def adjust(self, *, max_iterations: int = 50, solver: str = "auto", full_covariance: bool = False) -> "Result":
        """The rigorous adjustment. Raises NotSolvableError (with
        ``findings``) or NotConvergedError (with ``result``: the history)."""
        text = _native.adjust_project(json.dumps(self._project), int(max_iterations), solver, bool(full_covariance))
        result = Result(json.loads(text))
        if not result.converged:
            err = NotConvergedError(f"not converged ({result.data.get('termination')}) after {len(result.data.get('history', []))} iterations")
            err.result = result  # type: ignore[attr-defined]
            raise err
        return result


def _observations(obs: Any) -> List[Dict[str, Any]]:
    if hasattr(obs, "to_dict") and hasattr(obs, "columns"):
        obs = {c: obs[c].to_numpy() for c in obs.columns}
    if isinstance(obs, Mapping):
        missing = [k for k in ("photo", "point", "x", "y") if k not in obs]
        if missing:
            raise InputError(f"observations need the columns photo, point, x, y (missing {missing})")
        n = len(obs["photo"])
        cols = {k: list(np.asarray(v).tolist()) for k, v in obs.items()}
        if any(len(v) != n for v in cols.values()):
            raise InputError("observation columns differ in length")
        out = []
        for i in range(n):
            row: Dict[str, Any] = {"photo": str(cols["photo"][i]), "point": str(cols["point"][i]), "x": float(cols["x"][i]), "y": float(cols["y"][i])}
            if "sigma" in cols:
                row["sigma"] = float(cols["sigma"][i])
            out.append(row)
        return out
    return [dict(o) for o in obs]


class Result:
    """The results of an adjustment (``docs/results.md``) as numpy arrays.

    ``data`` is the results JSON as a dict; the properties below are views
    of it, in the block's angle unit.
    """

    def __init__(self, data: Dict[str, Any]) -> None:
        self.data = data

    def __getstate__(self) -> Dict[str, Any]:
        return {"data": self.data}

    def __setstate__(self, state: Dict[str, Any]) -> None:
        self.data = state["data"]

    def __repr__(self) -> str:
        return f"Result({self.verdict}, sigma0={self.sigma0}, r={self.redundancy}, converged={self.converged})"

    converged = property(lambda self: bool(self.data["converged"]), doc="Did the iteration converge?")
    verdict = property(lambda self: str(self.data["verdict"]), doc="The chapter's verdict.")
    sigma0 = property(lambda self: self.data["sigma0"], doc="sqrt(vTPv / r), None when r = 0.")
    redundancy = property(lambda self: int(self.data["redundancy"]), doc="r = n - u + conditions.")
    equations = property(lambda self: int(self.data["equations"]), doc="n.")
    unknowns = property(lambda self: int(self.data["unknowns"]), doc="u.")

    @property
    def photo_ids(self) -> List[str]:
        """Photo ids, in the order of the photo arrays."""
        return list(self.data.get("photos", {}))

    def _photo_names(self) -> List[str]:
        first: Dict[str, Any] = next(iter(self.data.get("photos", {}).values()), {})
        return [k for k in first if k not in ("std", "correlation", "covariance", "footprint")]

    @property
    def photo_parameters(self) -> np.ndarray:
        """(p, 3 + k): X0, Y0, Z0 and the rotation's parameters."""
        names = self._photo_names()
        return np.array([[p[n] for n in names] for p in self.data.get("photos", {}).values()], dtype=np.float64).reshape(-1, len(names))

    @property
    def photo_std(self) -> np.ndarray:
        """(p, 3 + k) standard deviations."""
        names = self._photo_names()
        return np.array([[p["std"][n] for n in names] for p in self.data.get("photos", {}).values()], dtype=np.float64).reshape(-1, len(names))

    @property
    def photo_covariances(self) -> np.ndarray:
        """(p, 3 + k, 3 + k) covariance blocks."""
        return np.array([p["covariance"] for p in self.data.get("photos", {}).values()], dtype=np.float64)

    @property
    def point_ids(self) -> List[str]:
        """Point ids, in the order of the point arrays."""
        return list(self.data.get("points", {}))

    @property
    def points(self) -> np.ndarray:
        """(n, 3) adjusted X, Y, Z."""
        return np.array([[p["X"], p["Y"], p["Z"]] for p in self.data.get("points", {}).values()], dtype=np.float64).reshape(-1, 3)

    @property
    def point_std(self) -> np.ndarray:
        """(n, 3) standard deviations."""
        return np.array([p["std"] for p in self.data.get("points", {}).values()], dtype=np.float64).reshape(-1, 3)

    @property
    def point_covariances(self) -> np.ndarray:
        """(n, 3, 3) covariance blocks."""
        return np.array([p["covariance"] for p in self.data.get("points", {}).values()], dtype=np.float64).reshape(-1, 3, 3)

    @property
    def residuals(self) -> np.ndarray:
        """(m, 2) v = computed - measured per observation."""
        return np.array([[o["vx"], o["vy"]] for o in self.data.get("observations", [])], dtype=np.float64).reshape(-1, 2)

    @property
    def redundancy_numbers(self) -> np.ndarray:
        """(m, 2) diagonal of Qvv P."""
        return np.array([o["redundancy"] for o in self.data.get("observations", [])], dtype=np.float64).reshape(-1, 2)

    @property
    def standardized_residuals(self) -> np.ndarray:
        """(m, 2) Baarda's w (NaN where the observation is uncontrolled)."""
        w = [[np.nan if v is None else v for v in o["w"]] for o in self.data.get("observations", [])]
        return np.array(w, dtype=np.float64).reshape(-1, 2)

    @property
    def flagged(self) -> np.ndarray:
        """(m,) suspected blunders."""
        return np.array([o["flagged"] for o in self.data.get("observations", [])], dtype=bool)

    def to_dataframe(self, what: str = "photos") -> Any:
        """``photos``, ``points`` or ``observations`` as a pandas DataFrame
        (needs pandas)."""
        try:
            import pandas as pd  # type: ignore[import-untyped]
        except ImportError:  # pragma: no cover - exercised without pandas
            raise ImportError("to_dataframe needs pandas: python -m pip install pandas") from None
        if what == "photos":
            names = self._photo_names()
            cols = {n: self.photo_parameters[:, i] for i, n in enumerate(names)}
            cols.update({f"s{n}": self.photo_std[:, i] for i, n in enumerate(names)})
            return pd.DataFrame(cols, index=pd.Index(self.photo_ids, name="photo"))
        if what == "points":
            pts, sd = self.points, self.point_std
            roles = [p["role"] for p in self.data.get("points", {}).values()]
            return pd.DataFrame(
                {"role": roles, "X": pts[:, 0], "Y": pts[:, 1], "Z": pts[:, 2], "sX": sd[:, 0], "sY": sd[:, 1], "sZ": sd[:, 2]},
                index=pd.Index(self.point_ids, name="point"),
            )
        if what == "observations":
            return pd.DataFrame(self.data.get("observations", []))
        raise InputError(f"what must be photos, points or observations, not {what!r}")

    def save(self, path: str) -> None:
        """Writes the results JSON (atomically)."""
        _native.write_atomic(str(path), json.dumps(self.data, indent=2) + "\n")

    def report(self, path: str, title: str = "block") -> None:
        """Writes the self-contained HTML report (atomically)."""
        _native.write_atomic(str(path), _native.report_html(json.dumps(self.data), title))
