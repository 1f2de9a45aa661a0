"""The Block and Result API: project files, numpy arrays, statistics,
errors, pickling, the GIL, the console command, a reference case."""

import json
import pathlib
import pickle
import subprocess
import sys
import threading

import numpy as np
import pytest

import colinear

ROOT = pathlib.Path(__file__).resolve().parents[3]
AERIAL = ROOT / "examples" / "aerial" / "project.toml"
CASES = ROOT / "testdata" / "reference" / "cases"


def test_load_check_and_adjust_the_bundled_example():
    b = colinear.Block.load(str(AERIAL))
    assert b.angle_unit == "gon"
    c = b.check()
    assert c["verdict"] == "controllable"
    assert c["redundancy"] == c["equations"] - c["unknowns"]
    r = b.adjust()
    assert r.converged and r.verdict == "controllable"
    assert r.sigma0 == pytest.approx(1.027166, abs=1e-6)
    p = r.photo_parameters
    assert p.shape == (10, 6) and r.photo_std.shape == (10, 6) and r.photo_covariances.shape == (10, 6, 6)
    assert r.points.shape == (len(r.point_ids), 3) and r.point_covariances.shape[1:] == (3, 3)
    assert r.residuals.shape == (len(b), 2) and r.flagged.dtype == bool
    np.testing.assert_allclose(np.sqrt(r.photo_covariances[:, 0, 0]), r.photo_std[:, 0])
    assert abs(r.redundancy_numbers.sum() - r.redundancy) < 0.5 * 21  # weighted control also carries redundancy


def test_block_from_arrays(rng):
    c, centres, rots = 153.0, np.array([[0.0, 0.0, 1530.0], [920.0, 10.0, 1520.0]]), np.array([[0.2, -0.3, 1.0], [-0.1, 0.2, 0.5]])
    pts = np.column_stack([rng.uniform(250, 700, 12), rng.uniform(-600, 600, 12), rng.uniform(-20, 20, 12)])
    rows = {"photo": [], "point": [], "x": [], "y": []}
    for j, (cc, rr) in enumerate(zip(centres, rots)):
        xy = colinear.project(pts, c=c, centre=cc, rotation=rr, angle_unit="deg") + rng.normal(0, 0.005, (12, 2))
        rows["photo"] += [f"P{j}"] * 12
        rows["point"] += [f"Q{i}" for i in range(12)]
        rows["x"] += list(xy[:, 0])
        rows["y"] += list(xy[:, 1])
    points = [colinear.Point(f"Q{i}", *pts[i]) if i < 5 else colinear.Point(f"Q{i}", role="tie") for i in range(12)]
    b = colinear.Block(
        [colinear.Camera("k", c=c)],
        [colinear.Photo("P0", "k"), colinear.Photo("P1", "k")],
        points,
        rows,
        angle_unit="deg",
        photo_sigma=0.005,
    )
    r = b.adjust()
    assert r.equations == 48 and r.unknowns == 12 + 3 * 7
    err = np.abs(r.photo_parameters - np.hstack([centres, rots]))
    assert (err < 4.5 * r.photo_std).all(), (err, r.photo_std)


def test_errors_name_what_is_wrong():
    b = colinear.Block.load(str(AERIAL))
    proj = b.project
    proj["photo"][0]["camera"] = "nope"
    with pytest.raises(colinear.InputError, match="^photo 101: unknown camera nope$"):
        colinear.Block.from_project(proj)
    # Wrong values fail where they are written, named.
    with pytest.raises(colinear.InputError, match="^camera k: principal distance"):
        colinear.Camera("k", c=-1.0)
    with pytest.raises(colinear.InputError, match='^point P1: role "ctrl" is not control, check or tie'):
        colinear.Point("P1", 1.0, 2.0, 3.0, role="ctrl")
    with pytest.raises(colinear.InputError, match="^photo 7: known and approx"):
        colinear.Photo("7", "k", approx={"X0": 0}, known={"X0": 0})
    tie_only = b.project
    for p in tie_only["point"]:
        p["role"] = "tie"
        p.pop("sigma", None)
    bb = colinear.Block.from_project(tie_only)
    with pytest.raises(colinear.NotSolvableError) as e:
        bb.adjust()
    assert any("no datum" in f for f in e.value.findings)
    with pytest.raises(colinear.NotConvergedError) as e:
        b.adjust(max_iterations=1)
    assert len(e.value.result.data["history"]) == 1


def test_every_object_pickles(rng):
    b = colinear.Block.load(str(AERIAL))
    r = b.adjust()
    for obj in [b, r, colinear.Camera("k", c=1.0, estimate=("c",)), colinear.Photo("p", "k"), colinear.Point("q", 1.0, 2.0, 3.0)]:
        back = pickle.loads(pickle.dumps(obj))
        assert type(back) is type(obj)
    assert pickle.loads(pickle.dumps(b)).project == b.project
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(r)).points, r.points)
    pts = np.column_stack([rng.uniform(-500, 500, 6), rng.uniform(-500, 500, 6), rng.uniform(0, 50, 6)])
    xy = colinear.project(pts, c=150.0, centre=[0, 0, 1500.0], rotation=[0.01, 0.02, 0.3])
    res = colinear.resect(pts, xy, c=150.0)
    assert pickle.loads(pickle.dumps(res)).verdict == res.verdict


def test_save_and_report(tmp_path):
    r = colinear.Block.load(str(AERIAL)).adjust()
    r.save(str(tmp_path / "r.json"))
    assert json.loads((tmp_path / "r.json").read_text())["sigma0"] == r.sigma0
    r.report(str(tmp_path / "r.html"), title="aerial")
    html = (tmp_path / "r.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and "Plan view" in html


def test_to_dataframe():
    pd = pytest.importorskip("pandas")
    r = colinear.Block.load(str(AERIAL)).adjust()
    df = r.to_dataframe("photos")
    assert list(df.index)[:2] == ["101", "102"] and "somega" in df.columns
    assert isinstance(r.to_dataframe("points"), pd.DataFrame)


def test_adjustment_releases_the_gil():
    """A thread counting in Python keeps a good part of its pace while
    another adjusts: against its pace beside a sleep of the same length
    (#15: a bare count of ticks would pass with the GIL held too)."""
    import time

    b = colinear.Block.load(str(AERIAL))
    ticks = [0]
    done = threading.Event()

    def ticker():
        while not done.is_set():
            ticks[0] += 1

    def pace(work):
        start, t0 = ticks[0], time.perf_counter()
        work()
        return (ticks[0] - start) / (time.perf_counter() - t0)

    t = threading.Thread(target=ticker)
    t.start()
    try:
        adjusting = pace(lambda: [b.adjust() for _ in range(5)])
        sleeping = pace(lambda: time.sleep(0.3))
    finally:
        done.set()
        t.join()
    assert adjusting > 0.2 * sleeping, (adjusting, sleeping)


def test_console_command():
    out = subprocess.run([sys.executable, "-m", "colinear", "check", str(AERIAL)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "VERDICT   controllable" in out.stdout
    bad = subprocess.run([sys.executable, "-m", "colinear", "check", "/nonexistent.toml"], capture_output=True, text=True)
    assert bad.returncode == 2 and "nonexistent" in bad.stderr


def test_reference_case_sxb_s2_from_python():
    c = json.loads((CASES / "dbat_sxb_s2_weighted_cp.json").read_text())
    ps = c["camera"]["pixel_size_mm"]
    cams = [colinear.Camera("cam", c=c["camera"]["c_mm"])]
    photos = [colinear.Photo(str(i["id"]), "cam") for i in c["images"]]
    points = [colinear.Point(str(p["id"]), p["X"], p["Y"], p["Z"], sigma=p["sigma"]) for p in c["points"]]
    obs = {
        "photo": [str(o["image"]) for o in c["observations"]],
        "point": [str(o["point"]) for o in c["observations"]],
        "x": [o["x_mm"] for o in c["observations"]],
        "y": [o["y_mm"] for o in c["observations"]],
        "sigma": [o["sigma_px"] * ps for o in c["observations"]],
    }
    r = colinear.Block(cams, photos, points, obs, angle_unit="deg").adjust()
    assert r.redundancy == c["expected"]["statistics"]["redundancy"]
    assert r.sigma0 == pytest.approx(c["expected"]["statistics"]["sigma0_dbat"], rel=1e-5)
    want = c["expected"]["images"][0]["dbat"]
    i = r.photo_ids.index(str(c["expected"]["images"][0]["id"]))
    np.testing.assert_allclose(r.photo_parameters[i, :3], [want["XL"], want["YL"], want["ZL"]], atol=2e-4)
    np.testing.assert_allclose(r.photo_parameters[i, 3:], [want["omega_deg"], want["phi_deg"], want["kappa_deg"]], atol=2e-5)
