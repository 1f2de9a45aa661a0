"""Coordinate reference systems against PROJ's own transformations.

A 20 km aerial block is generated in a topocentric frame, and its
coordinates are taken into UTM zone 32N by a path of PROJ's that colinear
does not use (topocentric → geocentric by the rotation written here, then
EPSG:4978 → EPSG:32632). Adjusted with ``crs = "EPSG:32632"`` it recovers
the truth; adjusted in the raw grid, as if UTM were Cartesian, it misses
by metres: what ignoring the earth's curvature costs.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Dict, List, Tuple

import numpy as np
import pytest

pyproj = pytest.importorskip("pyproj")

import colinear  # noqa: E402
from colinear._cli import main as cli  # noqa: E402

# The truth frame: topocentric at 9° E (zone 32's central meridian + 0), 48° N.
LON0, LAT0, H0 = 9.3, 48.0, 0.0


def _enu(lon: float, lat: float) -> np.ndarray:
    lam, phi = np.radians(lon), np.radians(lat)
    return np.array(
        [
            [-np.sin(lam), np.cos(lam), 0.0],
            [-np.sin(phi) * np.cos(lam), -np.sin(phi) * np.sin(lam), np.cos(phi)],
            [np.cos(phi) * np.cos(lam), np.cos(phi) * np.sin(lam), np.sin(phi)],
        ]
    )


def _utm_of_truth_frame(local: np.ndarray) -> np.ndarray:
    """Topocentric (at LON0, LAT0, H0) → UTM 32N with ellipsoidal heights,
    by geocentric coordinates: not the path colinear.crs takes."""
    to_ecef = pyproj.Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)
    o = np.array(to_ecef.transform(LON0, LAT0, H0))
    ecef = o + local @ _enu(LON0, LAT0)
    to_utm = pyproj.Transformer.from_crs("EPSG:4978", pyproj.CRS("EPSG:32632").to_3d(), always_xy=True)
    return np.column_stack(to_utm.transform(ecef[:, 0], ecef[:, 1], ecef[:, 2]))


def test_the_local_frame_is_projs_topocentric_frame() -> None:
    origin = (503000.0, 5316000.0, 400.0)
    rng = np.random.default_rng(1)
    pts = np.array(origin) + rng.uniform([-1e4, -1e4, -300], [1e4, 1e4, 2500], size=(50, 3))
    local = np.array(colinear.crs.local_from_crs("EPSG:32632", origin, pts.ravel().tolist())).reshape(-1, 3)
    # PROJ's geocentric path, and the ENU rotation at the origin's latitude
    # and longitude as PROJ gives them.
    c = pyproj.CRS("EPSG:32632").to_3d()
    to_ecef = pyproj.Transformer.from_crs(c, "EPSG:4978", always_xy=True)
    to_geo = pyproj.Transformer.from_crs(c, "EPSG:4979", always_xy=True)
    lon, lat, _ = to_geo.transform(*origin)
    o = np.array(to_ecef.transform(*origin))
    ecef = np.column_stack(to_ecef.transform(pts[:, 0], pts[:, 1], pts[:, 2]))
    expected = (ecef - o) @ _enu(lon, lat).T
    assert np.abs(local - expected).max() < 1e-6
    back = np.array(colinear.crs.crs_from_local("EPSG:32632", origin, local.ravel().tolist())).reshape(-1, 3)
    assert np.abs(back - pts).max() < 1e-6
    # Geographic: lon, lat (always_xy), ellipsoidal height.
    g = colinear.crs.local_from_crs("EPSG:4979", (lon, lat, 400.0), [lon, lat, 400.0])
    assert np.abs(g).max() < 1e-6


def _read(path: Path) -> Tuple[List[str], List[Dict[str, str]]]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    return list(rows[0].keys()), rows


def _write(path: Path, fields: List[str], rows: List[Dict[str, str]]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)


def block_in_utm(tmp: Path, strips: int = 7, photos: int = 16) -> Tuple[Path, Dict[str, np.ndarray]]:
    """A block in UTM 32N (at 1:15000, 7 strips of 16 photos: 20 km), and
    its true points in UTM by id. bench/crs.py runs larger ones."""
    gen = tmp / "gen"
    args = ["generate", "aerial", "-o", str(gen), "--strips", str(strips), "--photos", str(photos)]
    args += ["--scale", "15000", "--tie-spacing", "700", "--check", "2", "--seed", "4"]
    assert cli(args) == 0
    # The generator's frame is offset to (500000, 4000000): its centre is the truth frame's origin.
    _, truth_rows = _read(gen / "block.truth.csv")
    xyz = np.array([[float(r[k]) for k in "XYZ"] for r in truth_rows])
    centre = np.array([xyz[:, 0].mean(), xyz[:, 1].mean(), 0.0])

    def to_utm(v: np.ndarray) -> np.ndarray:
        return _utm_of_truth_frame(v - centre)

    truth = {r["id"]: u for r, u in zip(truth_rows, to_utm(xyz)) if r["kind"] == "point"}
    fields, points = _read(gen / "block.points.csv")
    known = [r for r in points if r["X"]]
    u = to_utm(np.array([[float(r[k]) for k in "XYZ"] for r in known]))
    for r, v in zip(known, u):
        r["X"], r["Y"], r["Z"] = (repr(float(x)) for x in v)
    _write(gen / "block.points.csv", fields, points)
    fields, photos = _read(gen / "block.photos.csv")
    u = to_utm(np.array([[float(r[k]) for k in ("X0", "Y0", "Z0")] for r in photos]))
    for r, v in zip(photos, u):
        r["X0"], r["Y0"], r["Z0"] = (repr(float(x)) for x in v)
    _write(gen / "block.photos.csv", fields, photos)
    return gen / "block.toml", truth


def errors(results: Path, truth: Dict[str, np.ndarray]) -> Tuple[np.ndarray, np.ndarray]:
    """Adjusted minus true, metres, and in the points' standard deviations."""
    pts = json.loads(results.read_text())["points"]
    ids = [i for i, p in pts.items() if i in truth and p["role"] != "control"]
    e = np.array([[pts[i][k] - truth[i][n] for n, k in enumerate("XYZ")] for i in ids])
    s = np.array([[pts[i]["std"][k] for k in "XYZ"] for i in ids])
    return e, e / s


def test_a_20_km_block_in_utm_adjusts_rigorously_and_the_raw_grid_costs_metres(tmp_path: Path) -> None:
    project, truth = block_in_utm(tmp_path)
    grid = project.read_text()
    rigorous = tmp_path / "gen" / "utm.toml"
    rigorous.write_text(grid.replace("[project]\n", '[project]\ncrs = "EPSG:32632"\n', 1))
    for p in (project, rigorous):
        assert cli(["adjust", str(p), "--quiet", "--no-report", "-o", str(p.with_suffix(".json"))]) == 0
    r = json.loads(rigorous.with_suffix(".json").read_text())
    assert r["frame"]["crs"] == "EPSG:32632" and "UTM zone 32N" in r["frame"]["name"]
    assert abs(r["frame"]["latitude"] - LAT0) < 0.1 and abs(r["frame"]["longitude"] - LON0) < 0.1
    good, good_w = errors(rigorous.with_suffix(".json"), truth)
    bad, bad_w = errors(project.with_suffix(".json"), truth)
    sigma0 = (r["sigma0"], json.loads(project.with_suffix(".json").read_text())["sigma0"])
    rms = (np.sqrt((good**2).mean(axis=0)), np.sqrt((bad**2).mean(axis=0)))
    print(
        f"20 km block, {len(good)} tie and check points: σ0 {sigma0[0]:.3f} (ENU) vs {sigma0[1]:.3f} (raw grid); "
        f"RMS error X Y Z {np.round(rms[0], 3)} m vs {np.round(rms[1], 3)} m; "
        f"largest |error|/σ {np.abs(good_w).max():.1f} vs {np.abs(bad_w).max():.1f}"
    )
    # The rigorous frame: errors as the standard deviations say.
    assert 0.8 < sigma0[0] < 1.2
    assert np.abs(good_w).max() < 5.0 and 0.7 < np.sqrt((good_w**2).mean()) < 1.3
    # The raw grid: the earth bends 7.8 m over 10 km and the grid's scale
    # is 0.9996; the adjustment cannot absorb either, and its σ do not
    # cover its errors.
    assert np.abs(bad_w).max() > 6.0 and np.abs(bad).max() > 1.0 and rms[1][2] > 4 * rms[0][2]
    # The standard deviations are in the grid: ~ those of the local frame.
    std = np.array([[p["std"][k] for k in "XYZ"] for p in r["points"].values()])
    assert np.all(np.isfinite(std)) and np.median(std[:, 0]) < 0.5


def test_the_python_block_adjusts_a_crs_project_and_names_its_frame(tmp_path: Path) -> None:
    project, truth = block_in_utm(tmp_path)
    rigorous = project.with_name("utm.toml")
    rigorous.write_text(project.read_text().replace("[project]\n", '[project]\ncrs = "EPSG:32632"\n', 1))
    result = colinear.Block.load(str(rigorous)).adjust()
    assert result.frame is not None and result.frame.crs == "EPSG:32632"
    pts = result.data["points"]
    w = [np.abs((np.array([p[k] for k in "XYZ"]) - truth[i]) / [p["std"][k] for k in "XYZ"]).max()
         for i, p in pts.items() if i in truth and p["role"] != "control"]
    assert max(w) < 5.0
    plain = colinear.Block.load(str(project)).adjust()
    assert plain.frame is None


def test_bad_crs_input_is_named(tmp_path: Path) -> None:
    project, _ = block_in_utm(tmp_path)
    bad = project.with_name("bad.toml")
    bad.write_text(project.read_text().replace("[project]\n", '[project]\ncrs = "EPSG:999999"\n', 1))
    with pytest.raises(colinear.InputError, match="EPSG:999999"):
        colinear.Block.load(str(bad)).adjust()


def test_a_colmap_model_georeferenced_on_utm_control_adjusts_in_the_crs(tmp_path: Path) -> None:
    """``import colmap --control --crs``: the similarity brings the model
    into the grid (approximations), the adjustment runs in the local frame
    and its results are in UTM."""
    model = Path(__file__).resolve().parents[3] / "testdata" / "colmap" / "text"
    rows = [line.split() for line in (model / "points3D.txt").read_text().splitlines() if not line.startswith("#")]
    ids = [r[0] for r in rows]
    xyz = np.array([[float(v) for v in r[1:4]] for r in rows])
    # UTM 32N at 48° N: the model scaled by 40 (a 100 m object) and moved there.
    world = 40.0 * xyz + np.array([512000.0, 5316000.0, 450.0])
    with open(tmp_path / "control.csv", "w") as f:
        f.write("id,X,Y,Z,role,sX,sY,sZ\n")
        for k, (i, w) in enumerate(zip(ids[:12], world[:12])):
            role, s = ("check", ",,") if k >= 9 else ("control", "0.005,0.005,0.01")
            f.write(f"{i},{float(w[0])!r},{float(w[1])!r},{float(w[2])!r},{role},{s}\n")
    imported = colinear.import_colmap(
        model, tmp_path / "p.toml", sigma=0.5, control=tmp_path / "control.csv", crs="EPSG:32632"
    )
    assert 'crs = "EPSG:32632"' in (tmp_path / "p.toml").read_text()
    r = imported.block.adjust()
    assert r.converged and r.frame is not None and r.frame.crs == "EPSG:32632"
    pts = r.data["points"]
    for i, w in zip(ids[9:12], world[9:12]):
        assert pts[i]["role"] == "check"
        e = (np.array([pts[i][k] for k in "XYZ"]) - w) / [pts[i]["std"][k] for k in "XYZ"]
        assert np.abs(e).max() < 4.0, i
    with pytest.raises(colinear.InputError, match="needs control"):
        colinear.import_colmap(model, tmp_path / "q.toml", crs="EPSG:32632")


def test_geographic_coordinates_adjust_as_the_grid_does(tmp_path: Path) -> None:
    """EPSG:4979: longitude, latitude (degrees, always_xy) and ellipsoidal
    height. The 20 km block given so adjusts to the same points as in UTM,
    to a millimetre, and its sigmas in degrees are those of the grid."""
    project, truth = block_in_utm(tmp_path)
    to_geo = pyproj.Transformer.from_crs(pyproj.CRS("EPSG:32632").to_3d(), "EPSG:4979", always_xy=True)
    gen = project.parent
    for table, cols in (("block.points.csv", ("X", "Y", "Z")), ("block.photos.csv", ("X0", "Y0", "Z0"))):
        fields, rows = _read(gen / table)
        known = [r for r in rows if r[cols[0]]]
        v = np.array([[float(r[k]) for k in cols] for r in known])
        lon, lat, h = to_geo.transform(v[:, 0], v[:, 1], v[:, 2])
        for r, g in zip(known, np.column_stack([lon, lat, h])):
            r[cols[0]], r[cols[1]], r[cols[2]] = (repr(float(x)) for x in g)
            if table == "block.points.csv" and r.get("sX"):
                # 3 cm east and north in degrees.
                r["sX"] = repr(float(float(r["sX"]) / (111320.0 * np.cos(np.radians(g[1])))))
                r["sY"] = repr(float(r["sY"]) / 110950.0)
        _write(gen / table, fields, rows)
    geo = project.with_name("geo.toml")
    geo.write_text(project.read_text().replace("[project]\n", '[project]\ncrs = "EPSG:4979"\n', 1))
    r = colinear.Block.load(str(geo)).adjust()
    assert r.frame is not None and r.frame.crs == "EPSG:4979"
    to_utm = pyproj.Transformer.from_crs("EPSG:4979", pyproj.CRS("EPSG:32632").to_3d(), always_xy=True)
    pts = r.data["points"]
    w = []
    for i, p in pts.items():
        if i not in truth or p["role"] == "control":
            continue
        e = np.array(to_utm.transform(p["X"], p["Y"], p["Z"])) - truth[i]
        s = np.array([p["std"]["X"] * 111320.0 * np.cos(np.radians(p["Y"])), p["std"]["Y"] * 110950.0, p["std"]["Z"]])
        w.append(np.abs(e / s).max())
    assert max(w) < 5.0


def test_what_a_crs_cannot_take_is_refused_by_name(tmp_path: Path) -> None:
    project, _ = block_in_utm(tmp_path)
    gen = project.parent
    # Metres given as sigmas of a geographic CRS (degrees): 2 km, refused.
    geo = project.with_name("geo.toml")
    geo.write_text(project.read_text().replace("[project]\n", '[project]\ncrs = "EPSG:4979"\n', 1))
    to_geo = pyproj.Transformer.from_crs(pyproj.CRS("EPSG:32632").to_3d(), "EPSG:4979", always_xy=True)
    for table, cols in (("block.points.csv", ("X", "Y", "Z")), ("block.photos.csv", ("X0", "Y0", "Z0"))):
        fields, rows = _read(gen / table)
        for r in rows:
            if r[cols[0]]:
                g = to_geo.transform(*(float(r[k]) for k in cols))
                for k, v in zip(cols, g):
                    r[k] = repr(float(v))
        _write(gen / table, fields, rows)
    with pytest.raises(colinear.InputError, match=r"point C\w+: its sigma is \d+ m .*degrees"):
        colinear.Block.load(str(geo)).adjust()
    # A point PROJ cannot place is named.
    project2, _ = block_in_utm(tmp_path / "b")
    fields, rows = _read(project2.parent / "block.points.csv")
    first = next(r for r in rows if r["X"])
    first["Y"] = "1e12"  # PROJ wraps it to a finite point: the round trip refuses it
    _write(project2.parent / "block.points.csv", fields, rows)
    utm = project2.with_name("utm.toml")
    utm.write_text(project2.read_text().replace("[project]\n", '[project]\ncrs = "EPSG:32632"\n', 1))
    with pytest.raises(colinear.InputError, match=f"point {first['id']}"):
        colinear.Block.load(str(utm)).adjust()
    # Georeferencing a COLMAP model on geographic control is no similarity.
    model = Path(__file__).resolve().parents[3] / "testdata" / "colmap" / "text"
    (tmp_path / "c.csv").write_text("id,X,Y,Z\n1,9.3,48.0,400.0\n2,9.31,48.0,400.0\n3,9.3,48.01,400.0\n")
    with pytest.raises(colinear.InputError, match="geographic"):
        colinear.import_colmap(model, tmp_path / "p.toml", control=tmp_path / "c.csv", crs="EPSG:4979")
