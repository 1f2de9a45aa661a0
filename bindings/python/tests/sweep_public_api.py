"""The sweep of #19: every public function of colinear on generated bad
input (NaN, ±inf, ±1e308, 1e-308, wrong shapes and dtypes, empty and
degenerate arrays). Each call must return finite numbers or raise a
ColinearError; anything else (another exception, a NaN or infinity in the
result, a call over 10 s, an abort) fails. Run by
tests/test_any_input.py in a subprocess (small), and by hand for long:

    COLINEAR_SWEEP_EXAMPLES=5000 python bindings/python/tests/sweep_public_api.py
"""

from __future__ import annotations

import dataclasses
import faulthandler
import os
import sys
from typing import Any, Callable, Dict

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import colinear

EXAMPLES = int(os.environ.get("COLINEAR_SWEEP_EXAMPLES", "40"))
CALL_LIMIT_S = 10

# Values that broke calls before, and ordinary ones.
SPECIAL = [np.nan, np.inf, -np.inf, 1e308, -1e308, 1e-308, -0.0, 0.0, 1.0, -1.0, 152.9, 1e6, 2000.0]
number = st.one_of(st.sampled_from(SPECIAL), st.floats(allow_nan=True, allow_infinity=True, width=64))
sane = st.floats(-2000, 2000, allow_nan=False)


@st.composite
def array(draw: Any, width: int) -> Any:
    """Mostly (n, width) floats with specials; sometimes a wrong shape, an
    empty array, another dtype, or a list."""
    n = draw(st.integers(0, 9))
    kind = draw(st.sampled_from(["good", "good", "good", "shape", "empty", "int", "f32", "list", "scalar"]))
    if kind == "scalar":
        return draw(number)
    if kind == "empty":
        return np.zeros((0, width))
    cols = width if kind != "shape" else draw(st.sampled_from([width - 1, width + 1, 1]))
    values = draw(st.lists(st.one_of(number, sane), min_size=n * max(cols, 1), max_size=n * max(cols, 1)))
    a = np.array(values, dtype=np.float64).reshape(n, max(cols, 1))
    if kind == "int":
        return np.nan_to_num(a, nan=0, posinf=1, neginf=-1).clip(-1e9, 1e9).astype(np.int64)
    if kind == "f32":
        return a.astype(np.float32)
    if kind == "list":
        return a.tolist()
    return a


rotation = st.one_of(st.lists(st.one_of(number, sane), min_size=3, max_size=3), st.lists(number, min_size=0, max_size=5))
centre = st.lists(st.one_of(number, sane), min_size=3, max_size=3)
c_value = st.one_of(st.sampled_from([152.9, 0.0, -1.0, np.nan, 1e308, 1e-308]), number)
unit = st.sampled_from(["rad", "deg", "gon", "degree", "mil", ""])
kind = st.sampled_from(["opk", "pok", "quaternion", "angle_axis", "xyz"])
distortion = st.one_of(st.none(), st.lists(number, min_size=5, max_size=5), st.lists(number, min_size=0, max_size=6))
index = st.one_of(
    st.lists(st.integers(0, 3), min_size=0, max_size=12),
    st.lists(st.sampled_from([0, 1, 2**40, 10**9, -1]), min_size=0, max_size=12),
    st.lists(st.floats(-1, 5), min_size=0, max_size=12),
)


def check_result(name: str, out: Any) -> None:
    """Every number returned is finite; an undefined value (σ0 at r = 0, the
    w of an uncontrolled coordinate) is masked, never NaN."""

    def walk(v: Any, path: str) -> None:
        if isinstance(v, dict):
            for k, x in v.items():
                walk(x, f"{path}.{k}")
        elif isinstance(v, (tuple, list)):
            for i, x in enumerate(v):
                walk(x, f"{path}[{i}]")
        elif dataclasses.is_dataclass(v) and not isinstance(v, type):
            walk({f.name: getattr(v, f.name) for f in dataclasses.fields(v)}, path)
        elif isinstance(v, np.ma.MaskedArray):
            if not np.isfinite(np.ma.getdata(v)).all():
                raise AssertionError(f"{name}: non-finite output at {path}: {v}")
        elif isinstance(v, np.ndarray) and v.dtype.kind in "fc":
            if not np.isfinite(v).all():
                raise AssertionError(f"{name}: non-finite output at {path}: {v}")
        elif isinstance(v, float) and not np.isfinite(v):
            raise AssertionError(f"{name}: non-finite output at {path}: {v}")

    walk(out, "")


def call(name: str, fn: Callable[[], Any]) -> None:
    faulthandler.dump_traceback_later(CALL_LIMIT_S, exit=True)
    try:
        out = fn()
    except colinear.ColinearError:
        return
    except Exception as e:  # noqa: BLE001 - the point of the sweep
        raise AssertionError(f"{name}: {type(e).__name__} outside ColinearError: {e}") from e
    finally:
        faulthandler.cancel_dump_traceback_later()
    check_result(name, out)


SWEEPS: Dict[str, Callable[..., None]] = {}


def sweep(fn: Callable[..., None]) -> Callable[..., None]:
    SWEEPS[fn.__name__] = fn
    return fn


common = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=list(HealthCheck), database=None)


@sweep
@common
@given(array(3), c_value, centre, rotation, kind, unit, distortion)
def project(p: Any, c: Any, x0: Any, r: Any, k: str, u: str, d: Any) -> None:
    call("project", lambda: colinear.project(p, c=c, centre=x0, rotation=r, rotation_kind=k, angle_unit=u, distortion=d))
    call("project_jacobians", lambda: colinear.project_jacobians(p, c=c, centre=x0, rotation=r, rotation_kind=k, angle_unit=u))


@sweep
@common
@given(array(2), st.one_of(number, array(1)), c_value, centre, rotation, distortion)
def object_from_photo(xy: Any, z: Any, c: Any, x0: Any, r: Any, d: Any) -> None:
    call("object_from_photo", lambda: colinear.object_from_photo(xy, z, c=c, centre=x0, rotation=r, distortion=d))


@sweep
@common
@given(array(2), st.lists(number, min_size=5, max_size=5), st.one_of(number, st.tuples(number, number)), st.tuples(number, number))
def lens_and_pixels(xy: Any, d: Any, ps: Any, origin: Any) -> None:
    call("distort", lambda: colinear.distort(xy, d))
    call("undistort", lambda: colinear.undistort(xy, d))
    call("photo_from_pixel", lambda: colinear.photo_from_pixel(xy, pixel_size=ps, origin=origin))
    call("pixel_from_photo", lambda: colinear.pixel_from_photo(xy, pixel_size=ps, origin=origin))


@sweep
@common
@given(array(3), kind, kind, unit)
def rotations(p: Any, k: str, k2: str, u: str) -> None:
    call("rotation_matrix", lambda: colinear.rotation_matrix(p, kind=k, unit=u))
    call("convert_rotation", lambda: colinear.convert_rotation(p, k, k2, unit=u))


@sweep
@common
@given(array(3), array(2), c_value, st.booleans(), kind, st.one_of(st.just(0.005), number), distortion)
def resect(g: Any, xy: Any, c: Any, io: bool, k: str, sigma: Any, d: Any) -> None:
    call("resect", lambda: colinear.resect(g, xy, c=c, estimate_interior=io, rotation_kind=k, sigma=sigma, distortion=d))


@sweep
@common
@given(array(3), array(2), index, c_value, st.one_of(st.just(0.005), number))
def resect_many(g: Any, xy: Any, idx: Any, c: Any, sigma: Any) -> None:
    call("resect_many", lambda: colinear.resect_many(g, xy, idx, c=c, sigma=sigma))


@sweep
@common
@given(array(2), array(3), array(3), c_value, index, index)
def intersect(xy: Any, centres: Any, rots: Any, c: Any, ph: Any, pt: Any) -> None:
    call("intersect", lambda: colinear.intersect(xy, centres, rots, c=c))
    call("intersect_many", lambda: colinear.intersect_many(xy, ph, pt, centres, rots, c=c))


@sweep
@common
@given(array(2), c_value, centre, rotation, st.one_of(st.none(), number, array(1)), st.one_of(st.just(0.005), number))
def monoplot(xy: Any, c: Any, x0: Any, r: Any, z: Any, sigma: Any) -> None:
    call("monoplot", lambda: colinear.monoplot(xy, c=c, centre=x0, rotation=r, z=z if z is not None else 0.0, sigma=sigma))


@sweep
@common
@given(st.one_of(number, st.text(max_size=3)), st.lists(st.one_of(number, sane), min_size=3, max_size=3), st.sampled_from(["control", "tie", "check", "ctrl", ""]))
def block_objects(c: Any, xyz: Any, role: str) -> None:
    call("Camera", lambda: colinear.Camera("k", c=c))
    call("Point", lambda: colinear.Point("p", *xyz, role=role))


@sweep
@common
@given(st.lists(number, min_size=4, max_size=4), st.lists(number, min_size=0, max_size=13), array(3), c_value, st.tuples(number, number, number))
def opencv_cameras(k: Any, dist: Any, p: Any, c: Any, fmt: Any) -> None:
    fx, fy, cx, cy = k
    call("OpenCvCamera", lambda: colinear.OpenCvCamera(fx, fy, cx, cy))
    call("OpenCvCamera.from_opencv", lambda: colinear.OpenCvCamera.from_opencv([[fx, 0, cx], [0, fy, cy], [0, 0, 1]], dist))
    call("OpenCvCamera.project", lambda: colinear.OpenCvCamera(1000.0, 1000.0, cx, cy, k1=dist[0] if dist else 0.0).project(p))
    image = colinear.ImageFormat(*fmt)
    call("Camera.convert", lambda: colinear.Camera("k", c=c).convert(image))
    call("OpenCvCamera.convert", lambda: colinear.OpenCvCamera(fx, fy, cx, cy).convert(image))


@sweep
@common
@given(st.lists(number, min_size=4, max_size=4), array(3), array(2), st.sampled_from([None, ["fx"], ["fx", "k1"], ["c"], []]), st.booleans())
def calibration(k: Any, target: Any, uv: Any, estimate: Any, tie: bool) -> None:
    fx, fy, cx, cy = k
    cv = lambda: colinear.OpenCvCamera(fx, fy, cx, cy)
    call("Camera(opencv=)", lambda: colinear.Camera("k", opencv=cv(), estimate=estimate or (), fix_aspect_ratio=tie))
    t, q = np.asarray(target, dtype=float), np.asarray(uv, dtype=float)
    if t.ndim == 2 and t.shape[1] == 3 and q.ndim == 2 and q.shape[1] == 2:
        n = min(len(t), len(q))
        marks: Any = [(f"v{i % 3}", f"t{i}", float(q[i, 0]), float(q[i, 1])) for i in range(n)]
        points: Any = {f"t{i}": tuple(float(x) for x in t[i]) for i in range(n)}
    else:
        marks, points = uv, target
    call("calibrate", lambda: colinear.calibrate(points, marks, estimate=estimate, fix_aspect_ratio=tie))


def main() -> int:
    for name, fn in SWEEPS.items():
        print(f"sweeping {name} ({EXAMPLES} examples)", flush=True)
        fn()
    print(f"{len(SWEEPS)} functions swept, {EXAMPLES} examples each: no abort, hang, foreign exception or non-finite output")
    return 0


if __name__ == "__main__":
    sys.exit(main())
