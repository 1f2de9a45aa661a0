"""What a new user met in the first hour (#13), each as a regression test:
the Block's boundary (no JSON text, errors naming the user's objects),
observations in every documented form, validation where a value is written,
one default angle unit, monoplot's arguments, Ctrl-C in a long adjustment."""

import pathlib
import subprocess
import sys

import numpy as np
import pytest

import colinear

ROOT = pathlib.Path(__file__).resolve().parents[3]

GROUND = np.array([[1268.1, 1455.0, 22.6], [1617.4, 1474.6, 21.4], [1449.8, 818.7, 25.9],
                   [1680.2, 612.3, 19.0], [1380.0, 1200.1, 30.6], [1500.0, 1000.0, 28.0]])
# Omega, phi, kappa in radians (kappa 100 gon).
EO = {"101": dict(centre=[1009.9, 1038.1, 1649.6], rotation=[0.0019, -0.0049, 1.5708]),
      "102": dict(centre=[1925.3, 1051.7, 1652.2], rotation=[-0.0035, 0.0028, 1.5520])}


def pair_observations():
    rows = []
    for pid, eo in EO.items():
        xy = colinear.project(GROUND, c=152.916, **eo)
        rows += [(pid, f"P{i}", float(x), float(y)) for i, (x, y) in enumerate(xy)]
    return rows


def pair_block(observations, **kw):
    points = [colinear.Point(f"P{i}", *GROUND[i]) if i < 4 else colinear.Point(f"P{i}", role="tie") for i in range(6)]
    return colinear.Block([colinear.Camera("rmk", c=152.916)], [colinear.Photo("101", "rmk"), colinear.Photo("102", "rmk")],
                          points, observations, photo_sigma=0.005, **kw)


def test_observations_in_every_documented_form_give_the_same_block():
    rows = pair_observations()
    columns = {k: [r[i] for r in rows] for i, k in enumerate(("photo", "point", "x", "y"))}
    as_array = np.array(rows, dtype=object)
    numeric_ids = np.array([[int(r[0]), int(r[1][1:]), r[2], r[3]] for r in rows], dtype=np.float64)
    forms = {"columns": columns, "tuples": rows, "array": as_array, "dicts": [dict(zip(columns, r)) for r in rows]}
    want = pair_block(columns).project
    for name, obs in forms.items():
        assert pair_block(obs).project == want, name
    # Whole numbers read from a float array are ids 101, not 101.0.
    obs = {"photo": numeric_ids[:, 0], "point": [f"P{int(i)}" for i in numeric_ids[:, 1]], "x": numeric_ids[:, 2], "y": numeric_ids[:, 3]}
    assert pair_block(obs).project == want
    try:
        import pandas as pd
    except ImportError:
        return
    assert pair_block(pd.DataFrame(columns)).project == want


def test_malformed_observations_are_named():
    with pytest.raises(colinear.InputError, match=r"\(N, 4\) or \(N, 5\)"):
        pair_block(np.zeros((3, 3)))
    with pytest.raises(colinear.InputError, match="observation 2"):
        pair_block([("101", "P0", 1.0, 2.0), ("101", "P1", 1.0, 2.0), ("101", "P2")])
    with pytest.raises(colinear.InputError, match="unknown columns"):
        pair_block({"photo": [], "point": [], "x": [], "y": [], "sgima": []})


def test_non_finite_and_wrong_values_in_a_block_name_the_object_never_json():
    """#13: a NaN in a Block surfaced as '<block>.json:1: expected value at
    line 1 column 674'. The block now crosses into the core as values."""
    rows = pair_observations()
    rows[3] = ("101", "P3", float("nan"), rows[3][3])
    cases = [
        (lambda: pair_block(rows), "observation 101/P3: x, y must be finite"),
        (lambda: colinear.Point("P9", 1.0, float("inf"), 2.0), "point P9: Y inf is not finite"),
        (lambda: colinear.Camera("k", c="150"), "camera k: invalid type: string"),
        (lambda: pair_block(pair_observations(), angle_unit="mil"), "project: unknown angle unit"),
    ]
    for make, message in cases:
        with pytest.raises(colinear.InputError) as e:
            make()
        text = str(e.value)
        assert text.startswith(message), text
        assert ".json" not in text and "<block>" not in text and "line 1" not in text, text
    with pytest.raises(colinear.InputError) as e:
        colinear.Point("P9", 1.0, float("nan"), 2.0)
    assert (e.value.entry, e.value.id, e.value.field) == ("point", "P9", "Y")


def test_one_default_angle_unit_radians_and_a_hint_for_a_wrong_one():
    b = pair_block(pair_observations())
    assert b.angle_unit == "rad"
    r = b.adjust()
    assert np.allclose(r.photo_parameters[0, 3:], EO["101"]["rotation"], atol=1e-6)
    # Approximations in gon given to a radians block: refused, the likely
    # unit named, instead of a silently wrong adjustment.
    proj = b.project
    proj["photo"][0]["approx"] = {"X0": 1009.9, "Y0": 1038.1, "Z0": 1649.6, "omega": 0.12, "phi": -0.31, "kappa": 100.0}
    with pytest.raises(colinear.InputError, match=r"^photo 101: kappa = 100 rad is more than a full turn.*deg or gon"):
        colinear.Block.from_project(proj)


def test_monoplot_takes_one_of_z_and_dtm():
    eo = EO["101"]
    xy = colinear.project(GROUND[:2], c=152.916, **eo)
    with pytest.raises(colinear.InputError, match="not both"):
        colinear.monoplot(xy, c=152.916, z=20.0, dtm=np.zeros((3, 3)), dtm_origin=(0, 0), dtm_cell=1.0, **eo)
    with pytest.raises(colinear.InputError, match="got neither"):
        colinear.monoplot(xy, c=152.916, **eo)


def test_a_block_report_is_titled_after_its_project(tmp_path):
    r = colinear.Block.load(str(ROOT / "examples" / "aerial" / "project.toml")).adjust()
    r.report(str(tmp_path / "r.html"))
    assert "<title>colinear: project.toml</title>" in (tmp_path / "r.html").read_text()
    r = pair_block(pair_observations(), name="pair 101-102").adjust()
    r.report(str(tmp_path / "p.html"))
    assert "<title>colinear: pair 101-102</title>" in (tmp_path / "p.html").read_text()


def test_ctrl_c_interrupts_a_long_adjustment(tmp_path):
    """#13: Ctrl-C did not stop a long native call. The adjustment asks for
    signals between iterations and phases: SIGINT raises KeyboardInterrupt
    long before the adjustment would have ended."""
    code = f"""
import os, signal, threading, time, colinear
assert colinear._native.run_cli(["colinear", "generate", "aerial", "-o", {str(tmp_path)!r}, "--strips", "20", "--photos", "50"]) == 0
b = colinear.Block.load({str(tmp_path / "block.toml")!r})
t = time.perf_counter(); b.adjust(); full = time.perf_counter() - t
sent = []
def interrupt():
    sent.append(time.perf_counter())
    os.kill(os.getpid(), signal.SIGINT)
threading.Timer(0.25 * full, interrupt).start()
t = time.perf_counter()
try:
    b.adjust()
except KeyboardInterrupt:
    late = time.perf_counter() - sent[0]
    print(f"full {{full:.2f}} s, interrupted {{late:.2f}} s after the signal")
    assert late < 0.5, (full, late)
else:
    raise SystemExit("not interrupted")
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr


def test_results_a_user_can_reach():
    """#13 item 10: accessors for the interior orientation, the χ² test, the
    check-point RMSE and the observation ids; flat observation columns."""
    r = colinear.Block.load(str(ROOT / "examples" / "aerial" / "project.toml")).adjust()
    assert set(r.interior) == {"cam"} and r.interior["cam"]["c"] == pytest.approx(153.0)
    assert r.interior["cam"]["estimated"] == [] and r.interior["cam"]["std"]["c"] is None
    t = r.chi2_test
    assert t["dof"] == r.redundancy and t["lower"] < t["statistic"] < t["upper"] and t["passed"]
    # The check-point RMSE, recomputed from the check differences.
    d = np.array([[p["check_difference"][k] for k in ("X", "Y", "Z")] for p in r.data["points"].values() if p["role"] == "check"])
    assert len(d) > 0
    np.testing.assert_allclose(r.check_rmse, np.sqrt((d ** 2).mean(axis=0)), rtol=1e-12)
    ids = r.observation_ids
    assert len(ids) == len(r.residuals) and ids[0] == (r.data["observations"][0]["photo"], r.data["observations"][0]["point"])
    pd = pytest.importorskip("pandas")
    df = r.to_dataframe("observations")
    assert list(df.columns) == ["photo", "point", "x", "y", "vx", "vy", "r_x", "r_y", "w_x", "w_y", "flagged"]
    np.testing.assert_array_equal(df[["r_x", "r_y"]].to_numpy(), r.redundancy_numbers)
    assert all(pd.api.types.is_numeric_dtype(df[c]) for c in ("x", "vx", "r_x", "w_x"))
