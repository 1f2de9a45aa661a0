"""#15 item 6: the Python API in the ecosystem's shape: one Camera object for
every task, σ0 absent (not 1.0) where r = 0, result arrays built once."""

from pathlib import Path

import numpy as np
import pytest

import colinear

CAM = colinear.Camera("rmk", c=152.0, x0=0.01, y0=-0.02, k1=1e-6)
LOOSE = dict(c=152.0, x0=0.01, y0=-0.02, distortion=(1e-6, 0.0, 0.0, 0.0, 0.0))


def _scene(n: int = 8, seed: int = 5):
    rng = np.random.default_rng(seed)
    pts = np.column_stack([rng.uniform(-400, 400, (n, 2)), rng.uniform(0, 40, n)])
    centre, rot = np.array([10.0, -20.0, 1500.0]), np.array([0.01, -0.02, 0.3])
    xy = colinear.project(pts, camera=CAM, centre=centre, rotation=rot)
    return pts, xy, centre, rot


def test_a_camera_object_gives_what_the_loose_parameters_give() -> None:
    pts, xy, centre, rot = _scene()
    assert np.array_equal(xy, colinear.project(pts, centre=centre, rotation=rot, **LOOSE))
    a = colinear.resect(pts, xy, camera=CAM)
    b = colinear.resect(pts, xy, **LOOSE)
    assert np.array_equal(a.centre, b.centre) and np.array_equal(a.covariance, b.covariance)
    back = colinear.object_from_photo(xy, pts[:, 2], camera=CAM, centre=centre, rotation=rot)
    assert np.allclose(back, pts, atol=1e-6)
    many = colinear.resect_many(pts, xy, np.zeros(len(pts), dtype=int), camera=CAM)
    assert np.allclose(many["centres"][0], a.centre, atol=1e-9)
    mono, _ = colinear.monoplot(xy, camera=CAM, centre=centre, rotation=rot, z=pts[:, 2])
    assert np.allclose(mono, pts, atol=1e-6)


def test_camera_and_loose_parameters_are_one_or_the_other() -> None:
    pts, xy, centre, rot = _scene()
    with pytest.raises(colinear.InputError, match="not both"):
        colinear.resect(pts, xy, camera=CAM, c=152.0)
    with pytest.raises(colinear.InputError, match=r"camera=colinear.Camera\(...\) or c="):
        colinear.resect(pts, xy)
    with pytest.raises(colinear.InputError, match="colinear.Camera"):
        colinear.project(pts, camera=(152.0, 0.0, 0.0), centre=centre, rotation=rot)  # type: ignore[arg-type]
    # estimate/sigma are the Block's: a task does not silently ignore them.
    with pytest.raises(colinear.InputError, match="Block adjustments"):
        colinear.resect(pts, xy, camera=colinear.Camera("k", c=152.0, estimate=["c"]))


def test_sigma0_is_missing_where_r_is_zero_in_batches_too() -> None:
    """resect said None and resect_many 1.0 at r = 0; a batch now masks it
    (no estimate, and no NaN either), a single call says None."""
    pts, xy, centre, rot = _scene(n=3)
    one = colinear.resect(pts, xy, camera=CAM)
    assert one.redundancy == 0 and one.sigma0 is None
    many = colinear.resect_many(pts, xy, np.zeros(3, dtype=int), camera=CAM)
    assert many["redundancy"][0] == 0 and many["sigma0"].mask[0]
    assert np.isfinite(np.ma.getdata(many["sigma0"])).all()
    # With r = 0 every coordinate is uncontrolled: w is masked, not 0.
    assert many["w"].mask.all()
    # Two rays of one point: r = 1, σ0 estimated; the closed form has no σ0.
    xy2 = np.array([[1.0, 2.0], [-3.0, 2.1]])
    centres = np.array([[0.0, 0.0, 1500.0], [600.0, 0.0, 1500.0]])
    rots = np.zeros((2, 3))
    pts2 = colinear.intersect_many(xy2, [0, 1], [0, 0], centres, rots, camera=CAM)
    assert pts2["redundancy"][0] == 1 and not np.ma.is_masked(pts2["sigma0"][0])


def test_result_arrays_are_built_once_and_read_only(tmp_path: Path) -> None:
    r = colinear.Block.load(colinear.examples.write("pair", tmp_path)).adjust()
    first = r.photo_parameters
    assert r.photo_parameters is first and r.point_std is r.point_std
    with pytest.raises(ValueError):
        first[0, 0] = 1.0
    assert r.photo_parameters.shape == (len(r.photo_ids), 6)
    assert r.point_std.shape == (len(r.point_ids), 3)


def test_one_result_type_per_task_family(tmp_path: Path) -> None:
    """Batches are dicts whose keys are attributes (SciPy's OptimizeResult
    shape), monoplot a named tuple, check a Verdict; each pickles."""
    import pickle

    pts, xy, centre, rot = _scene()
    many = colinear.resect_many(pts, xy, np.zeros(len(pts), dtype=int), camera=CAM)
    assert isinstance(many, colinear.ResectionBatch) and many.centres is many["centres"]
    assert "centres" in dir(many) and "ResectionBatch(centres=(1, 3)" in repr(many)
    with pytest.raises(AttributeError, match="no field 'centre'.*centres"):
        many.centre
    back = pickle.loads(pickle.dumps(many))
    assert isinstance(back, colinear.ResectionBatch) and np.array_equal(back.centres, many.centres)
    mono = colinear.monoplot(xy, camera=CAM, centre=centre, rotation=rot, z=pts[:, 2])
    assert isinstance(mono, colinear.Monoplot) and mono.points is mono[0]
    points, covariances = mono
    assert covariances.shape == (len(pts), 3, 3)
    v = colinear.Block.load(colinear.examples.write("pair", tmp_path)).check()
    assert isinstance(v, colinear.Verdict) and v.verdict == v["verdict"] == "controllable"
    assert pickle.loads(pickle.dumps(v)) == v


def test_the_residual_frame_is_a_block_setting(tmp_path: Path) -> None:
    """#16 item 1: residual_frame; without distortion both frames are the
    same adjustment, and the results say which was used."""
    b = colinear.Block.load(colinear.examples.write("pair", tmp_path))
    p = b.project
    m = colinear.Block.from_project(p).adjust()
    p["project"]["residual_frame"] = "corrected"
    c = colinear.Block.from_project(p).adjust()
    assert (m.residual_frame, c.residual_frame) == ("measured", "corrected")
    assert c.sigma0 == pytest.approx(m.sigma0, rel=1e-9)
    p["project"]["residual_frame"] = "ideal"
    with pytest.raises(colinear.InputError, match="residual_frame"):
        colinear.Block.from_project(p)
