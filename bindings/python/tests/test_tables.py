"""A large block's results as a user reads them: the Parquet tables beside
the results JSON, read by pandas (and polars, when installed), hold every
photo, point and observation the inline JSON holds, with the same numbers."""

import json
import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
AERIAL = ROOT / "examples" / "aerial"

pd = pytest.importorskip("pandas")
pytest.importorskip("pyarrow")


def _adjust(tmp_path, mode):
    for f in ("project.toml", "observations.csv"):
        shutil.copy(AERIAL / f, tmp_path / f)
    out = tmp_path / f"{mode}.results.json"
    run = subprocess.run(
        [sys.executable, "-m", "colinear", "adjust", "--no-report", "-q", "--tables", mode, "-o", str(out),
         str(tmp_path / "project.toml")],
        capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return json.loads(out.read_text())


def test_pandas_reads_the_tables_of_a_large_block(tmp_path):
    full = _adjust(tmp_path, "inline")
    small = _adjust(tmp_path, "parquet")
    assert small["tables"]["format"] == "parquet"
    obs = pd.read_parquet(tmp_path / small["tables"]["observations"])
    assert len(obs) == len(full["observations"])
    assert list(obs.columns) == ["photo", "point", "x", "y", "vx", "vy", "r_x", "r_y", "w_x", "w_y", "flagged"]
    first = full["observations"][0]
    row = obs.iloc[0]
    assert (row.photo, row.point) == (first["photo"], first["point"])
    assert row.vx == first["vx"] and row.r_y == first["redundancy"][1]
    assert obs.flagged.sum() == small["snooping"]["flagged"]
    photos = pd.read_parquet(tmp_path / small["tables"]["photos"]).set_index("id")
    assert len(photos) == len(full["photos"])
    for pid, p in full["photos"].items():
        assert photos.loc[pid, "kappa"] == p["kappa"]
        assert photos.loc[pid, "sX0"] == p["std"]["X0"]
    points = pd.read_parquet(tmp_path / small["tables"]["points"]).set_index("id")
    assert len(points) == len(full["points"])
    checks = points[points.role == "check"]
    assert checks.dZ.notna().all() and points[points.role == "tie"].dZ.isna().all()


def test_polars_reads_them_too(tmp_path):
    pl = pytest.importorskip("polars")
    small = _adjust(tmp_path, "parquet")
    obs = pl.read_parquet(tmp_path / small["tables"]["observations"])
    assert obs.height == small["subset"]["observations"]["of"]
