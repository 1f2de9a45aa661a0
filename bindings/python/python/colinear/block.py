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

import functools
import json
import os
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _native
from ._results import Verdict
from ._types import AdjustedRotationName, AngleUnitName, ResidualFrameName
from ._util import guard_panics, missing
from .errors import InputError, NotConvergedError

if TYPE_CHECKING:  # pragma: no cover
    from .opencv import Conversion, ImageFormat, OpenCvCamera

__all__ = ["Camera", "Photo", "Point", "Block", "Result"]


_CAMERA_PARAMETERS = ("c", "x0", "y0", "k1", "k2", "k3", "p1", "p2", "b1", "b2", "aspect")


def _photogrammetric(id: str, v: Sequence[float]) -> "Camera":
    """The photogrammetric camera of the core's 11 values (c, x0, y0,
    k1..p2, b1, b2, aspect)."""
    c, x0, y0, k1, k2, k3, p1, p2, b1, b2, aspect = (float(x) for x in v)
    return Camera(id, c, x0, y0, k1, k2, k3, p1, p2, b1, b2, aspect)


def _native_check(table: str, entry: Dict[str, Any]) -> None:
    """Validates one camera or point alone, by the core's own rules (the
    same as a project file's), so that a wrong value fails where it is
    written, not at ``check()``."""
    _native.Project.from_tables({table: [entry]})


@dataclass
class Camera:
    """A camera of a block. Photogrammetric (the default): ``c`` (> 0),
    ``x0``, ``y0``, Brown distortion ``k1, k2, k3, p1, p2``, Fraser's
    affinity and shear ``b1, b2`` and DBAT's ``aspect`` (correction form,
    docs/conventions.md), photo units. Or OpenCV's camera, adjusted as it is:
    ``opencv=colinear.OpenCvCamera(...)`` instead of ``c`` and the rest, its
    photos measured in pixels (OpenCV's origin, y down), its parameters
    named ``fx, fy, cx, cy, skew, k1..k6, p1, p2, s1..s4``;
    ``fix_aspect_ratio`` ties fy to fx (OpenCV's ``CALIB_FIX_ASPECT_RATIO``).
    ``estimate`` names unknown parameters; ``sigma`` maps parameters
    observed with a prior to their sigma. Validated when made
    (``InputError`` naming the camera)."""

    id: str
    c: Optional[float] = None
    x0: float = 0.0
    y0: float = 0.0
    k1: float = 0.0
    k2: float = 0.0
    k3: float = 0.0
    p1: float = 0.0
    p2: float = 0.0
    b1: float = 0.0
    b2: float = 0.0
    aspect: float = 0.0
    estimate: Sequence[str] = ()
    sigma: Mapping[str, float] = field(default_factory=dict)
    opencv: Optional["OpenCvCamera"] = None
    fix_aspect_ratio: bool = False

    def __post_init__(self) -> None:
        from .opencv import OpenCvCamera  # noqa: F811 (at run time; opencv imports this module)

        if self.opencv is not None and not isinstance(self.opencv, OpenCvCamera):
            raise InputError(f"camera {self.id}: opencv must be an OpenCvCamera, not {type(self.opencv).__name__}")
        _native_check("camera", self._table())

    def _table(self) -> Dict[str, Any]:
        """The ``[[camera]]`` table of the project file."""
        d = _clean({k: v for k, v in asdict(self).items() if k not in ("opencv", "fix_aspect_ratio")})
        if self.fix_aspect_ratio:
            d["fix_aspect_ratio"] = True
        if self.opencv is None:
            return d
        for k in _CAMERA_PARAMETERS[1:]:
            if d.get(k) != 0.0:
                raise InputError(f"camera {self.id}: {k} and opencv= are both given; the OpenCV camera holds its values")
            d.pop(k)
        if self.c is not None:
            raise InputError(f"camera {self.id}: c and opencv= are both given; the OpenCV camera holds its values")
        d["model"] = "opencv"
        d.update({k: float(v) for k, v in asdict(self.opencv).items()})
        return d

    def convert(self, image: "ImageFormat") -> "Conversion[OpenCvCamera]":
        """OpenCV's description of this camera over ``image``: exact without
        lens distortion (fy = c / pixel size; b1, b2 and the aspect give
        fx != fy and skew), else cx, cy, k1, k2, p1, p2, k3 and f = fx = fy
        (fx, fy, skew with b1, b2 or an aspect) fitted to this camera's rays,
        with the residual in pixels.

        Parameters
        ----------
        image : colinear.ImageFormat
            Width and height in pixels, pixel size in photo units; the photo
            origin is the image centre.

        Returns
        -------
        Conversion
            ``camera`` (an :class:`~colinear.OpenCvCamera`), ``exact``,
            ``max_residual_px``, ``rms_residual_px``.
        """
        from .opencv import opencv_of

        return opencv_of(self, image)


@dataclass
class Photo:
    """A photo of ``camera``. ``approx`` (starting values) or ``known``
    (fixed): a mapping with X0, Y0, Z0 and the rotation's parameters (omega,
    phi, kappa for opk) in the block's angle unit; neither: computed.
    ``fixed`` lists components held fixed; ``gnss`` / ``imu`` are priors as
    in the project file. Checked in its block (the rotation and the angle
    unit are the block's)."""

    id: str
    camera: str
    approx: Optional[Mapping[str, float]] = None
    known: Optional[Mapping[str, float]] = None
    fixed: Sequence[str] = ()
    gnss: Optional[Mapping[str, Any]] = None
    imu: Optional[Mapping[str, Any]] = None

    def __post_init__(self) -> None:
        if self.approx is not None and self.known is not None:
            raise InputError(f"photo {self.id}: known and approx are both given; give one")


@dataclass
class Point:
    """An object point: ``role`` control (fixed, or weighted by ``sigma``
    [sX, sY, sZ]), check, or tie (no coordinates needed). Validated when
    made (``InputError`` naming the point)."""

    id: str
    X: Optional[float] = None
    Y: Optional[float] = None
    Z: Optional[float] = None
    role: str = "control"
    sigma: Optional[Sequence[float]] = None

    def __post_init__(self) -> None:
        _native_check("point", _clean(asdict(self)))


def _plain(v: Any, depth: int = 0) -> Any:
    """Tuples, numpy arrays and mappings as lists and dicts; no project is
    deeper than a few levels, so a structure that refers to itself is an
    InputError, not a RecursionError (#29)."""
    if depth > 32:
        raise InputError("the project nests deeper than 32 levels (does a dict or list contain itself?)")
    if isinstance(v, Mapping):
        return {str(k): _plain(x, depth + 1) for k, x in v.items()}
    if isinstance(v, (tuple, list)):
        return [_plain(x, depth + 1) for x in v]
    if isinstance(v, np.ndarray):
        return _plain(v.tolist(), depth + 1)
    return v


def _clean(d: Dict[str, Any]) -> Dict[str, Any]:
    return {k: _plain(v) for k, v in d.items() if v is not None}


class Block:
    """An image block: cameras, photos, points and image observations.

    The block is validated into the compiled core when it is made: an
    error names the camera, photo, point or observation concerned.

    Parameters
    ----------
    cameras : sequence of Camera
        The cameras.
    photos : sequence of Photo
        The photos, each naming its camera.
    points : sequence of Point
        Control, check and tie points.
    observations : mapping, DataFrame, list of tuples or ndarray
        Columns ``photo``, ``point``, ``x``, ``y`` and optionally ``sigma``
        (of equal length), or rows ``(photo, point, x, y[, sigma])`` as
        tuples or an ``(N, 4)`` / ``(N, 5)`` array; photo units.
    angle_unit : {'rad', 'deg', 'gon'}, default 'rad'
        The unit of every angle of the block, in and out.
    rotation : {'opk', 'pok', 'quaternion'}, default 'opk'
        The rotation parameters the adjustment estimates.
    photo_sigma : float, optional
        A-priori sigma of photo coordinates where an observation gives none.
    residual_frame : {'measured', 'corrected'}, default 'measured'
        Where photo residuals are formed: the measured point (rigorous), or
        the measurement corrected for distortion (DBAT, PhotoModeler).
    name : str, default 'block'
        The name reports give it.

    Raises
    ------
    InputError
        With ``entry``, ``id`` and ``field`` naming what is wrong.
    """

    def __init__(
        self,
        cameras: Sequence[Camera],
        photos: Sequence[Photo],
        points: Sequence[Point],
        observations: Any,
        *,
        angle_unit: AngleUnitName = "rad",
        rotation: AdjustedRotationName = "opk",
        photo_sigma: Optional[float] = None,
        residual_frame: ResidualFrameName = "measured",
        name: str = "block",
    ) -> None:
        header: Dict[str, Any] = {"angle_unit": angle_unit, "rotation": rotation, "residual_frame": residual_frame}
        if photo_sigma is not None:
            header["photo_sigma"] = float(photo_sigma)
        tables = {
            "project": header,
            "camera": [c._table() for c in cameras],
            "photo": [_clean(asdict(p)) for p in photos],
            "point": [_clean(asdict(p)) for p in points],
            "observation": _observations(observations),
        }
        self._native = guard_panics(_native.Project.from_tables)(tables)
        self.name = name

    @classmethod
    def from_project(cls, project: Mapping[str, Any], name: str = "block") -> "Block":
        """A block from the project file's structure as dicts and lists
        (what :attr:`project` gives), validated as a file is."""
        b = cls.__new__(cls)
        b._native = guard_panics(_native.Project.from_tables)(_plain(project))
        b.name = name
        return b

    @classmethod
    def load(cls, path: str) -> "Block":
        """Reads a project file (.toml or .json, with its CSV files); the
        block is named after the file."""
        b = cls.__new__(cls)
        b._native = guard_panics(_native.Project.load)(str(path))
        b.name = os.path.basename(str(path))
        if b._native.counts() == (0, 0, 0, 0):
            raise InputError(f"{path}: holds no camera, photo, point or observation: not a project")
        return b

    @property
    def kind(self) -> str:
        """``frames``, or ``line_scanner`` for a project with strips
        (docs/line-scanner.md): its :meth:`adjust` gives the strips' fixes
        (:meth:`Result.fix_corrections`, :meth:`Result.fix_std`)."""
        return str(self._native.kind)

    @property
    def project(self) -> Dict[str, Any]:
        """The block in the project file's structure (a new dict)."""
        tables: Dict[str, Any] = self._native.tables()
        return tables

    @property
    def angle_unit(self) -> str:
        """Unit of every angle in and out."""
        return str(self._native.angle_unit)

    def __len__(self) -> int:
        return int(self._native.counts()[3])

    def __repr__(self) -> str:
        c, ph, pt, o = self._native.counts()
        if self.kind == "line_scanner":
            return f"Block(line scanner: {ph} strips, {pt} points, {o} observations)"
        return f"Block({c} cameras, {ph} photos, {pt} points, {o} observations)"

    def __getstate__(self) -> Dict[str, Any]:
        return {"project": self.project, "name": self.name}

    def __setstate__(self, state: Dict[str, Any]) -> None:
        self._native = _native.Project.from_tables(state["project"])
        self.name = state.get("name", "block")

    @guard_panics
    def check(self) -> Verdict:
        """The verdict before solving.

        Returns
        -------
        Verdict
            ``verdict`` (not_solvable, solvable_not_controllable,
            controllable), ``equations``, ``unknowns``, ``conditions``,
            ``redundancy`` and ``findings``. Ctrl-C interrupts it.
        """
        return Verdict(self._native.check())

    @guard_panics
    def adjust(self, *, max_iterations: int = 50, solver: str = "auto", full_covariance: bool = False) -> "Result":
        """The rigorous adjustment. Ctrl-C stops it between iterations
        (KeyboardInterrupt).

        Parameters
        ----------
        max_iterations : int, default 50
            Iteration limit (1..100000).
        solver : {'auto', 'dense-schur', 'sparse-schur', 'dense-normal'}, default 'auto'
            The linear algebra of each iteration.
        full_covariance : bool, default False
            Also the covariance of every unknown (``data["covariance"]``).

        Returns
        -------
        Result
            Estimates, standard deviations, residuals and statistics.

        Raises
        ------
        NotSolvableError
            With ``findings``: the block cannot be solved.
        NotConvergedError
            With ``result``: the history of the iteration.
        """
        if not isinstance(max_iterations, (int, np.integer)) or not 1 <= int(max_iterations) <= 100_000:
            raise InputError(f"max_iterations = {max_iterations!r} must be a whole number in 1..100000")
        data = self._native.adjust(int(max_iterations), solver, bool(full_covariance))
        result = Result._of_model(data, name=self.name)
        # What save() and report() must never replace.
        result.sources = list(self._native.sources())
        if not result.converged:
            err = NotConvergedError(f"not converged ({result.data.get('termination')}) after {len(result.data.get('history', []))} iterations")
            err.result = result  # type: ignore[attr-defined]
            raise err
        return result


def _id(v: Any) -> str:
    """An id as text; a whole number read as a float (101.0) is 101."""
    if isinstance(v, (float, np.floating)) and float(v).is_integer():
        return str(int(v))
    return str(v)


def _observations(obs: Any) -> List[Dict[str, Any]]:
    if hasattr(obs, "to_dict") and hasattr(obs, "columns"):
        obs = {c: obs[c].to_numpy() for c in obs.columns}
    if isinstance(obs, Mapping):
        missing = [k for k in ("photo", "point", "x", "y") if k not in obs]
        if missing:
            raise InputError(f"observations need the columns photo, point, x, y (missing {missing})")
        unknown = [k for k in obs if k not in ("photo", "point", "x", "y", "sigma")]
        if unknown:
            raise InputError(f"observations: unknown columns {unknown} (photo, point, x, y, sigma)")
        cols = {k: np.asarray(v).tolist() for k, v in obs.items()}
        n = len(cols["photo"])
        if any(len(v) != n for v in cols.values()):
            raise InputError("observations: the columns differ in length " + str({k: len(v) for k, v in cols.items()}))
        rows = zip(*(cols[k] for k in ("photo", "point", "x", "y", "sigma") if k in cols))
        names = [k for k in ("photo", "point", "x", "y", "sigma") if k in cols]
        return [_observation(dict(zip(names, r)), i) for i, r in enumerate(rows)]
    if isinstance(obs, np.ndarray):
        if obs.ndim != 2 or obs.shape[1] not in (4, 5):
            raise InputError(f"observations as an array are (N, 4) or (N, 5) rows photo, point, x, y[, sigma], not {obs.shape}")
        obs = obs.tolist()
    out = []
    for i, o in enumerate(obs):
        if isinstance(o, Mapping):
            out.append(_observation(dict(o), i))
        elif isinstance(o, (tuple, list, np.ndarray)) and len(o) in (4, 5):
            out.append(_observation(dict(zip(("photo", "point", "x", "y", "sigma"), o)), i))
        else:
            raise InputError(f"observation {i}: {o!r} is not (photo, point, x, y[, sigma]) nor a mapping of them")
    return out


def _observation(o: Dict[str, Any], i: int) -> Dict[str, Any]:
    """One observation row with ids as text and numbers as floats."""
    try:
        row: Dict[str, Any] = {"photo": _id(o["photo"]), "point": _id(o["point"]), "x": float(o["x"]), "y": float(o["y"])}
        for k in ("sigma", "cov"):
            if o.get(k) is not None:
                row[k] = _plain(o[k]) if k == "cov" else float(o[k])
    except (KeyError, TypeError, ValueError) as e:
        raise InputError(f"observation {i} ({o.get('photo')}/{o.get('point')}): {e}") from None
    return row


def _read_only(a: np.ndarray) -> np.ndarray:
    """An array built once from a Result's data: read-only, since the data
    is the source."""
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Frame:
    """The CRS of a result whose project names one (``[project] crs``):
    its coordinates, rotations and covariances are in it, and the
    adjustment ran in the topocentric east-north-up frame at ``origin``
    (docs/formats.md, "Coordinate reference systems")."""

    crs: str
    """The CRS as the project names it (``"EPSG:32632"``)."""
    name: str
    """PROJ's name for it."""
    origin: Tuple[float, float, float]
    """The local frame's origin, in the CRS."""
    latitude: float
    """The origin's geodetic latitude (degrees)."""
    longitude: float
    """The origin's geodetic longitude (degrees)."""
    height: float
    """The origin's ellipsoidal height (metres)."""


class Result:
    """The results of an adjustment (``docs/results.md``) as numpy arrays.

    ``data`` is the results as a dict, field for field as the results file
    (``docs/results.schema.json``); the array properties below are built
    from it once, on first access, and are read-only (the dict is the
    source). Angles are in the block's angle unit.
    """

    def __init__(self, data: Dict[str, Any], name: str = "block") -> None:
        if not isinstance(data, Mapping):
            raise InputError(f"not colinear results (a {type(data).__name__}): a Result comes from Block.adjust or a results file")
        # Checked field by field against the results model (docs/results.schema.json).
        self.data: Dict[str, Any] = _native.results_checked(dict(data))
        self.name = name
        #: The files the results came from (Block.load's project and
        #: tables): :meth:`save` and :meth:`report` never replace them.
        self.sources: List[str] = []

    @classmethod
    def _of_model(cls, data: Dict[str, Any], name: str) -> "Result":
        """A Result of what the core's results model just wrote (checking it
        again would convert every value twice: 1.6 s at 150k observations)."""
        r = cls.__new__(cls)
        r.data, r.name, r.sources = data, name, []
        return r

    def __getstate__(self) -> Dict[str, Any]:
        return {"data": self.data, "name": self.name, "sources": self.sources}

    def __setstate__(self, state: Dict[str, Any]) -> None:
        self.data = state["data"]
        self.name = state.get("name", "block")
        self.sources = list(state.get("sources", []))

    def __repr__(self) -> str:
        return f"Result({self.verdict}, sigma0={self.sigma0}, r={self.redundancy}, converged={self.converged})"

    converged = property(lambda self: bool(self.data["converged"]), doc="Did the iteration converge?")
    verdict = property(lambda self: str(self.data["verdict"]), doc="The chapter's verdict.")
    sigma0 = property(lambda self: self.data["sigma0"], doc="sqrt(vTPv / r), None when r = 0.")
    redundancy = property(lambda self: int(self.data["redundancy"]), doc="r = n - u + conditions.")
    equations = property(lambda self: int(self.data["equations"]), doc="n.")
    datum = property(
        lambda self: dict(self.data.get("datum", {})),
        doc="What holds the datum (control points, priors, fixed photos and components); the standard deviations refer to it.",
    )
    unknowns = property(lambda self: int(self.data["unknowns"]), doc="u.")

    @property
    def frame(self) -> Optional[Frame]:
        """The CRS of the coordinates (a project with ``crs``); None: the
        project's own Cartesian frame."""
        f = self.data.get("frame")
        if not f:
            return None
        o = f["origin"]
        return Frame(
            crs=str(f["crs"]),
            name=str(f["name"]),
            origin=(float(o["X"]), float(o["Y"]), float(o["Z"])),
            latitude=float(f["latitude"]),
            longitude=float(f["longitude"]),
            height=float(f["height"]),
        )

    @property
    def residual_frame(self) -> str:
        """``measured`` or ``corrected``: where :attr:`residuals` are formed."""
        return str(self.data["residual_frame"])

    @property
    def photo_ids(self) -> List[str]:
        """Photo ids, in the order of the photo arrays."""
        return list(self.data.get("photos", {}))

    def _photo_names(self) -> List[str]:
        names: List[str] = self.data["photo_parameters"]
        return names

    @functools.cached_property
    def photo_parameters(self) -> np.ndarray:
        """(p, 3 + k): X0, Y0, Z0 and the rotation's parameters."""
        names = self._photo_names()
        return _read_only(np.array([[p[n] for n in names] for p in self.data.get("photos", {}).values()], dtype=np.float64).reshape(-1, len(names)))

    @functools.cached_property
    def photo_std(self) -> np.ndarray:
        """(p, 3 + k) standard deviations."""
        names = self._photo_names()
        return _read_only(np.array([[p["std"][n] for n in names] for p in self.data.get("photos", {}).values()], dtype=np.float64).reshape(-1, len(names)))

    @functools.cached_property
    def photo_covariances(self) -> np.ndarray:
        """(p, 3 + k, 3 + k) covariance blocks."""
        return _read_only(np.array([p["covariance"] for p in self.data.get("photos", {}).values()], dtype=np.float64))

    @property
    def point_ids(self) -> List[str]:
        """Point ids, in the order of the point arrays."""
        return list(self.data.get("points", {}))

    @functools.cached_property
    def points(self) -> np.ndarray:
        """(n, 3) adjusted X, Y, Z."""
        return _read_only(np.array([[p["X"], p["Y"], p["Z"]] for p in self.data.get("points", {}).values()], dtype=np.float64).reshape(-1, 3))

    @functools.cached_property
    def point_std(self) -> np.ndarray:
        """(n, 3) standard deviations."""
        return _read_only(np.array([[p["std"][k] for k in ("X", "Y", "Z")] for p in self.data.get("points", {}).values()], dtype=np.float64).reshape(-1, 3))

    @functools.cached_property
    def point_covariances(self) -> np.ndarray:
        """(n, 3, 3) covariance blocks."""
        return _read_only(np.array([p["covariance"] for p in self.data.get("points", {}).values()], dtype=np.float64).reshape(-1, 3, 3))

    @functools.cached_property
    def residuals(self) -> np.ndarray:
        """(m, 2) residuals v per observation, in :attr:`residual_frame`:
        computed - measured (``measured``), or ideal projection - measurement
        corrected for distortion (``corrected``)."""
        return _read_only(np.array([[o["vx"], o["vy"]] for o in self.data.get("observations", [])], dtype=np.float64).reshape(-1, 2))

    @functools.cached_property
    def redundancy_numbers(self) -> np.ndarray:
        """(m, 2) diagonal of Qvv P."""
        return _read_only(np.array([o["redundancy"] for o in self.data.get("observations", [])], dtype=np.float64).reshape(-1, 2))

    @functools.cached_property
    def standardized_residuals(self) -> "np.ma.MaskedArray[Any, Any]":
        """(m, 2) Baarda's w, a masked array: masked where the observation is
        uncontrolled (its w is null in the results)."""
        w = [[np.nan if v is None else v for v in o["w"]] for o in self.data.get("observations", [])]
        m = missing(np.array(w, dtype=np.float64).reshape(-1, 2))
        m.setflags(write=False)
        return m

    @property
    def observation_ids(self) -> List[Tuple[str, str]]:
        """(photo, point) per observation, in the order of the observation
        arrays (a line scanner's: (strip, point); its ``line`` and ``time``
        are in ``data["observations"]``)."""
        return [(str(o["photo"]), str(o["point"])) for o in self.data.get("observations", [])]

    @property
    def interior(self) -> Dict[str, Dict[str, Any]]:
        """Per camera id: its ``model`` (``photogrammetric`` or ``opencv``),
        ``parameters`` (their names: c, x0, y0, k1, k2, k3, p1, p2 in photo
        units, or fx, fy, cx, cy, skew, k1..k6, p1, p2, s1..s4 in pixels),
        the values under those names (estimated or as given), ``std`` (None
        where fixed; a tied fy has fx's times their ratio) and ``estimated``
        (the names estimated)."""
        cams: Dict[str, Dict[str, Any]] = self.data.get("cameras", {})
        return {k: dict(v) for k, v in cams.items()}

    @property
    def chi2_test(self) -> Optional[Dict[str, Any]]:
        """The global test of sigma0 (χ² of vTPv with r degrees of freedom):
        ``statistic``, ``dof``, ``alpha``, ``lower``, ``upper``, ``passed``;
        None when r = 0."""
        t = self.data.get("chi2_test")
        return None if t is None else dict(t)

    @property
    def check_rmse(self) -> Optional[np.ndarray]:
        """(3,) RMS of adjusted minus given coordinates of the check points
        in X, Y, Z (object units); None without check points."""
        r = self.data.get("check_rmse")
        return None if r is None else np.array([r["X"], r["Y"], r["Z"]], dtype=np.float64)

    @property
    def strip_ids(self) -> List[str]:
        """A line scanner's strip ids, in the project's order (empty for
        frame photos)."""
        return list(self.data.get("strips", {}))

    def _strip(self, strip: str) -> Dict[str, Any]:
        strips: Dict[str, Any] = self.data.get("strips", {})
        if strip not in strips:
            raise InputError(f"no strip {strip!r} in the results (strips: {', '.join(strips) or 'none'})")
        s: Dict[str, Any] = strips[strip]
        return s

    def fix_times(self, strip: str) -> np.ndarray:
        """(f,) the times of a strip's orientation fixes (seconds)."""
        return _read_only(np.array([f["time"] for f in self._strip(strip)["fixes"]], dtype=np.float64))

    def fix_parameters(self, strip: str) -> np.ndarray:
        """(f, 3 + k) a strip's adjusted fixes: X0, Y0, Z0 and the
        attitude's parameters (sensor → object; names in
        ``data["photo_parameters"]``, angles in the block's unit)."""
        names = self._photo_names()
        fixes = self._strip(strip)["fixes"]
        return _read_only(np.array([[f[n] for n in names] for f in fixes], dtype=np.float64).reshape(-1, len(names)))

    def fix_corrections(self, strip: str) -> np.ndarray:
        """(f, 6) adjusted minus approximate (the GNSS/IMU records) per
        fix: dX0, dY0, dZ0 (object units) and the attitude's correction as
        a small rotation about the object X, Y, Z axes (angle unit)."""
        fixes = self._strip(strip)["fixes"]
        return _read_only(np.array([list(f["correction"].values()) for f in fixes], dtype=np.float64).reshape(-1, 6))

    def fix_std(self, strip: str) -> np.ndarray:
        """(f, 6) standard deviations of :meth:`fix_corrections`' six
        components (NaN where the results hold none)."""
        fixes = self._strip(strip)["fixes"]
        rows = [list(f["std"].values()) if f.get("std") else [np.nan] * 6 for f in fixes]
        return _read_only(np.array(rows, dtype=np.float64).reshape(-1, 6))

    @functools.cached_property
    def flagged(self) -> np.ndarray:
        """(m,) suspected blunders."""
        return _read_only(np.array([o["flagged"] for o in self.data.get("observations", [])], dtype=bool))

    def to_dataframe(self, what: str = "photos") -> Any:
        """``photos``, ``points`` or ``observations`` as a pandas DataFrame
        (needs pandas)."""
        try:
            import pandas as pd  # type: ignore[import-untyped]
        except ImportError:  # pragma: no cover - exercised without pandas
            raise ImportError("to_dataframe needs pandas: pip install \"colinear[pandas]\"") from None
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
            obs = self.data.get("observations", [])
            # pandas marks a missing value as NaN (its own convention).
            v, r, w = self.residuals, self.redundancy_numbers, self.standardized_residuals.filled(np.nan)
            return pd.DataFrame(
                {
                    "photo": [o["photo"] for o in obs],
                    "point": [o["point"] for o in obs],
                    "x": np.array([o["x"] for o in obs], dtype=np.float64),
                    "y": np.array([o["y"] for o in obs], dtype=np.float64),
                    "vx": v[:, 0], "vy": v[:, 1],
                    "r_x": r[:, 0], "r_y": r[:, 1],
                    "w_x": w[:, 0], "w_y": w[:, 1],
                    "flagged": self.flagged,
                }
            )
        raise InputError(f"what must be photos, points or observations, not {what!r}")

    def save(self, path: str, force: bool = False) -> None:
        """Writes the results JSON (atomically). Never onto a file the
        results came from (:attr:`sources`), nor onto an existing file
        colinear did not write unless ``force`` (docs/reliability.md);
        either raises :class:`InputError`."""
        _native.write_output(str(path), json.dumps(self.data, indent=2) + "\n", self.sources, bool(force))

    def report(self, path: str, title: Optional[str] = None, force: bool = False) -> None:
        """Writes the self-contained HTML report (atomically), titled
        ``title`` or the block's name (its project file's name); the
        output policy as :meth:`save`'s."""
        html = _native.report_html(self.data, self.name if title is None else title)
        _native.write_output(str(path), html, self.sources, bool(force))
