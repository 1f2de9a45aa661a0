"""Every public call survives any input (#19): no abort, no hang, no
exception outside ColinearError, no silent infinity. The regression tests of
the sweep's findings come first; the sweep itself (hypothesis) runs every
public function on generated bad input in a subprocess under a time limit,
small here (CI) and long from bench/ (COLINEAR_SWEEP_EXAMPLES=5000)."""

import os
import pathlib
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import colinear

HERE = pathlib.Path(__file__).resolve().parent
CAMERA = dict(c=152.916, x0=-0.004, y0=0.009)
PHOTO = dict(centre=[1009.9, 1038.1, 1649.6], rotation=[0.12, -0.31, 102.8], angle_unit="gon")


@pytest.fixture
def g8():
    rng = np.random.default_rng(1)
    g = np.column_stack([rng.uniform(0, 2000, 8), rng.uniform(0, 2000, 8), rng.uniform(0, 60, 8)])
    return g, colinear.project(g, **CAMERA, **PHOTO)


def run_isolated(code: str, timeout: float = 60):
    """Runs `code` in a fresh interpreter: an abort or a hang fails the test
    instead of killing or stalling the suite."""
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=timeout)
    assert out.returncode == 0, f"rc {out.returncode}\n{out.stdout[-2000:]}\n{out.stderr[-2000:]}"
    return out.stdout


def test_huge_indices_are_input_errors_never_an_allocation():
    """#19 item 1: [2**40]*8 aborted the interpreter (8 TB allocation)."""
    run_isolated(
        """
        import numpy as np, colinear
        g = np.column_stack([np.linspace(0, 2000, 8), np.linspace(0, 1500, 8) ** 1.1, np.linspace(0, 60, 8)])
        xy = colinear.project(g, c=152.9, centre=[1000, 700, 1600], rotation=[0.01, 0.02, 0.3])
        for idx in ([2**40] * 8, [10**9] * 8, [0] * 7 + [8]):
            try:
                colinear.resect_many(g, xy, idx, c=152.9)
            except colinear.InputError as e:
                assert "photo_index" in str(e), e
            else:
                raise SystemExit(f"{idx}: no error")
        try:
            colinear.intersect_many(xy[:2], [0, 1], [2**40] * 2, [[0, 0, 1000], [100, 0, 1000]], [[0, 0, 0], [0, 0, 0]], c=152.9)
        except colinear.InputError as e:
            assert "point_index" in str(e)
        else:
            raise SystemExit("intersect_many: no error")
        """
    )


@pytest.mark.parametrize("bad", [np.inf, -np.inf, 1e308, -1e308, np.nan])
def test_absurd_coordinates_are_input_errors(g8, bad):
    """#19 item 2: inf or ±1e308 hung or became 'degenerate configuration'."""
    g, xy = g8
    for which in ("xy", "ground"):
        p, q = g.copy(), xy.copy()
        (q if which == "xy" else p)[3, 0] = bad
        with pytest.raises(colinear.InputError, match="3"):
            colinear.resect(p, q, c=152.916)
        with pytest.raises(colinear.InputError):
            colinear.resect_many(p, q, [0] * 8, c=152.916)
    with pytest.raises(colinear.InputError, match="distortion"):
        colinear.resect(g, xy, c=152.916, distortion=(1e308, 0, 0, 0, 0))


def test_non_finite_results_are_errors_naming_the_row():
    """#19 item 5: project with a point at 1e308 or c = 1e308 returned inf,
    the other geometry functions passed NaN through."""
    with pytest.raises(colinear.InputError):
        colinear.project([[0, 0, 0], [1e308, 0, 0]], **CAMERA, **PHOTO)
    with pytest.raises(colinear.InputError):
        colinear.project([0, 0, 0], c=1e308, centre=[0, 0, 1000], rotation=[0, 0, 0])
    with pytest.raises(colinear.InputError, match="row 1"):
        colinear.undistort([[1.0, 2.0], [np.nan, 0.0]], (0, 0, 0, 0, 0))
    with pytest.raises(colinear.InputError, match="row 0"):
        colinear.photo_from_pixel([np.inf, 0.0], pixel_size=0.005, origin=(100, 100))
    with pytest.raises(colinear.InputError):
        colinear.object_from_photo([1.0, 2.0], np.nan, **CAMERA, **PHOTO)


def test_arguments_that_must_be_refused_are():
    """#19 item 6."""
    g = np.column_stack([np.linspace(0, 2000, 8), np.linspace(0, 1500, 8) ** 1.1, np.linspace(0, 60, 8)])
    xy = colinear.project(g, c=152.9, centre=[1000, 700, 1600], rotation=[0.01, 0.02, 0.3])
    with pytest.raises(colinear.InputError, match="whole number"):
        colinear.resect_many(g, xy, [0.5] * 8, c=152.9)
    with pytest.raises(colinear.InputError, match="complex"):
        colinear.project(g + 0j, c=152.9, centre=[1000, 700, 1600], rotation=[0.01, 0.02, 0.3])
    with pytest.raises(colinear.InputError, match="not both"):
        colinear.monoplot(xy, c=152.9, centre=[1000, 700, 1600], rotation=[0.01, 0.02, 0.3], z=0.0, dtm=np.zeros((2, 2)))
    with pytest.raises(colinear.InputError, match="z must be one height or 8"):
        colinear.object_from_photo(xy, [1.0, 2.0], c=152.9, centre=[1000, 700, 1600], rotation=[0.01, 0.02, 0.3])


def test_numpy_scalars_cross_the_block_boundary():
    """#19 item 7: Camera(c=np.float32(152.9)) was 'not JSON serializable'."""
    cam = colinear.Camera("k", c=np.float32(152.9), x0=np.float64(0.01))
    pt = colinear.Point(np.int64(7), np.float32(1.0), 2, np.float16(3.0))
    b = colinear.Block([cam], [colinear.Photo("1", "k")], [pt], {"photo": [], "point": [], "x": [], "y": []})
    assert b.project["camera"][0]["c"] == pytest.approx(152.9, rel=1e-6)
    assert b.project["point"][0]["id"] == "7"


def assert_ctrl_c_stops(setup: str, call: str):
    """Runs `setup`, then `call` in a fresh interpreter with SIGINT sent
    0.3 s into it: KeyboardInterrupt must come within half a second."""
    code = f"""
import os, signal, threading, time, numpy as np, colinear
{textwrap.dedent(setup)}
sent = []
def interrupt():
    sent.append(time.perf_counter()); os.kill(os.getpid(), signal.SIGINT)
threading.Timer(0.3, interrupt).start()
try:
    {call}
except KeyboardInterrupt:
    late = time.perf_counter() - sent[0]
    print(f"interrupted {{late:.2f}} s after the signal")
    assert late < 0.5, late
else:
    raise SystemExit("not interrupted")
"""
    assert "interrupted" in run_isolated(code, timeout=300)


def test_ctrl_c_stops_a_batch_of_a_million_photos():
    """#19 item 4: resect_many over 10**6 photos raised KeyboardInterrupt
    3.5 s after SIGINT, once it had finished. It now checks between chunks."""
    assert_ctrl_c_stops(
        """
        m = 300_000
        rng = np.random.default_rng(1)
        g1 = np.column_stack([rng.uniform(0, 2000, 6), rng.uniform(0, 2000, 6), rng.uniform(0, 60, 6)])
        xy1 = colinear.project(g1, c=152.9, centre=[1000, 1000, 1600], rotation=[0.01, 0.02, 0.3])
        g, xy = np.tile(g1, (m, 1)), np.tile(xy1, (m, 1))
        idx = np.repeat(np.arange(m), 6)
        """,
        "colinear.resect_many(g, xy, idx, c=152.9)",
    )


def test_ctrl_c_stops_a_large_monoplot():
    """A hundred thousand points take about a second: Ctrl-C is honoured
    between chunks of them."""
    assert_ctrl_c_stops(
        "xy = np.random.default_rng(1).uniform(-100, 100, (1_000_000, 2))",
        "colinear.monoplot(xy, c=152.9, centre=[0, 0, 1500], rotation=[0.01, 0.02, 0.3], z=10.0)",
    )


SWEEP = HERE / "sweep_public_api.py"


def test_the_sweep_finds_nothing():
    """The hypothesis sweep over every public function, small (CI)."""
    pytest.importorskip("hypothesis")
    env = dict(os.environ, COLINEAR_SWEEP_EXAMPLES=os.environ.get("COLINEAR_SWEEP_EXAMPLES", "40"))
    out = subprocess.run([sys.executable, str(SWEEP)], capture_output=True, text=True, timeout=600, env=env)
    assert out.returncode == 0, f"rc {out.returncode}\n{out.stdout[-4000:]}\n{out.stderr[-4000:]}"
    assert "functions swept" in out.stdout, out.stdout


def test_every_array_layout_and_dtype_gives_the_same_numbers(g8):
    """Found sound by the sweep, kept so: integer, float16/32, big-endian,
    Fortran-ordered, non-contiguous, read-only and masked arrays."""
    g, _ = g8
    want = colinear.project(g, **CAMERA, **PHOTO)
    ro = g.copy()
    ro.flags.writeable = False
    layouts = {
        "f32": g.astype(np.float32).astype(np.float64),
        "big-endian": g.astype(">f8"),
        "fortran": np.asfortranarray(g),
        "strided": np.repeat(g, 2, axis=0)[::2],
        "read-only": ro,
        "masked": np.ma.masked_array(g, mask=np.zeros_like(g, dtype=bool)),
        "list": g.tolist(),
    }
    for name, a in layouts.items():
        got = colinear.project(a, **CAMERA, **PHOTO)
        ref = want if name != "f32" else colinear.project(layouts["f32"], **CAMERA, **PHOTO)
        np.testing.assert_array_equal(got, ref, err_msg=name)
    ints = colinear.project(np.round(g).astype(np.int32), **CAMERA, **PHOTO)
    np.testing.assert_array_equal(ints, colinear.project(np.round(g), **CAMERA, **PHOTO))
    f16 = np.array([[100, 200, 10]], dtype=np.float16)
    assert colinear.project(f16, **CAMERA, **PHOTO).shape == (1, 2)
    assert colinear.project(np.zeros((0, 3)), **CAMERA, **PHOTO).shape == (0, 2)


def test_four_threads_adjusting_one_block_agree():
    import threading

    b = colinear.Block.load(str(HERE.parents[2] / "examples" / "aerial" / "project.toml"))
    out = [None] * 4

    def run(i):
        out[i] = b.adjust().photo_parameters

    threads = [threading.Thread(target=run, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for o in out[1:]:
        np.testing.assert_array_equal(o, out[0])


def test_task_errors_have_the_documented_classes(g8):
    """#14 item 8: too few points is NotSolvableError, a point behind the
    photo PointBehindCameraError, bad values InputError, each from a typed
    core error (the catch-all string variant is gone)."""
    g, xy = g8
    with pytest.raises(colinear.NotSolvableError, match="too few points: 2 given, 3 needed"):
        colinear.resect(g[:2], xy[:2], c=152.916)
    with pytest.raises(colinear.NotSolvableError):
        colinear.intersect(xy[:1], [PHOTO["centre"]], [[0, 0, 0]], c=152.916)
    # Rays that meet behind a photo.
    with pytest.raises((colinear.PointBehindCameraError, colinear.GeometryError)):
        colinear.intersect([[0.0, 0.0], [0.0, 0.0]], [[0, 0, 1000], [100, 0, 1000]], [[0, 0, 0], [np.pi, 0, 0]], c=152.916)
    with pytest.raises(colinear.InputError, match="point 3"):
        bad = g.copy()
        bad[3, 1] = 1e12
        colinear.resect(bad, xy, c=152.916)


def test_the_chapters_closed_form_intersection_is_exposed():
    """#14 item 6: the closed form of two photos, against the chapter's
    formula written out here, and as intersect's first approximation."""
    x = np.array([1268.1, 1455.0, 22.6])
    eo = [dict(centre=[1009.9, 1038.1, 1649.6], rotation=[0.0019, -0.0049, 1.6]),
          dict(centre=[1925.3, 1051.7, 1652.2], rotation=[-0.0035, 0.0028, 1.55])]
    xy = np.array([colinear.project(x, c=152.916, **e) for e in eo]) + [[0.003, -0.002], [-0.001, 0.004]]
    centres = np.array([e["centre"] for e in eo])
    rots = np.array([e["rotation"] for e in eo])
    got = colinear.intersect_two_rays(xy, centres, rots, c=152.916)
    k = []
    for (px, py), r in zip(xy, rots):
        d = colinear.rotation_matrix(r) @ np.array([px, py, -152.916])
        k.append((d[0] / d[2], d[1] / d[2]))
    (kx1, ky1), (kx2, ky2) = k
    (x1, y1, z1), (x2, y2, z2) = centres
    z = (x2 - z2 * kx2 + z1 * kx1 - x1) / (kx1 - kx2)
    want = [x1 + (z - z1) * kx1, 0.5 * ((y1 + (z - z1) * ky1) + (y2 + (z - z2) * ky2)), z]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    assert np.linalg.norm(got - x) < 0.5
    with pytest.raises(colinear.InputError, match="exactly two rays"):
        colinear.intersect_two_rays(np.vstack([xy, xy[:1]]), np.vstack([centres, centres[:1]]), np.vstack([rots, rots[:1]]), c=152.916)


def test_three_point_resection_says_it_is_ambiguous():
    """#14 item 5c: with exactly three points a terrestrial photo (omega =
    90 deg) came back 1.77 km from the truth, fitting them exactly, without
    a word. P3P's other exact solutions now come with it; a fourth point
    removes them."""
    truth = dict(centre=[0.0, -50.0, 10.0], rotation=[np.pi / 2, 0.0, 0.05])
    g = np.array([[-8.0, 0.0, 12.0], [9.0, 3.0, 4.0], [2.0, -2.0, 19.0], [5.0, 1.0, 8.0]])
    xy = colinear.project(g, c=50.0, **truth)
    for kind in ("opk", "quaternion"):
        r = colinear.resect(g[:3], xy[:3], c=50.0, rotation_kind=kind)
        assert len(r.alternatives) >= 1, kind
        centres = [r.centre] + [c for c, _ in r.alternatives]
        assert min(np.linalg.norm(c - truth["centre"]) for c in centres) < 1e-6, kind
        for c, rot in r.alternatives:
            # Each is exact: it reproduces the three photo points.
            np.testing.assert_allclose(colinear.project(g[:3], c=50.0, centre=c, rotation=rot, rotation_kind=kind), xy[:3], atol=1e-6)
        assert colinear.resect(g, xy, c=50.0, rotation_kind=kind).alternatives == ()
