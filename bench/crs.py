"""What ignoring the earth's curvature costs, by block size; and what the
CRS path costs in time.

Aerial blocks at 1:15000 (c = 100 mm, 60 % / 30 % overlap, control along
the edges) are generated in a topocentric frame and taken into UTM zone 32N
by PROJ (bindings/python/tests/test_crs.py says how). Each is adjusted
twice in the same run:

- rigorously: `crs = "EPSG:32632"`, adjusted in the local frame (colinear.crs);
- in the raw grid: the same UTM coordinates taken as Cartesian.

Printed per block: the RMS and largest errors of the tie and check points
against the truth (metres), the largest error in standard deviations, σ0,
and the time ratio rigorous / raw grid (PROJ's transformations and the
carrying of covariances are the difference). Run by hand:

    .venv/bin/python bench/crs.py            # 10, 20 and 40 km
    .venv/bin/python bench/crs.py --sizes 20
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bindings" / "python" / "tests"))
from test_crs import block_in_utm, errors  # noqa: E402

from colinear._cli import main as cli  # noqa: E402

# Photos per strip and strips for a square block of about this many km.
SIZES = {10: (4, 8), 20: (7, 16), 40: (13, 30), 60: (19, 44)}


def adjust(project: Path) -> float:
    t = time.perf_counter()
    assert cli(["adjust", str(project), "--quiet", "--no-report", "-o", str(project.with_suffix(".json"))]) == 0
    return time.perf_counter() - t


def run(km: int, tmp: Path) -> None:
    strips, photos = SIZES[km]
    grid, truth = block_in_utm(tmp, strips, photos)
    rigorous = grid.with_name("utm.toml")
    rigorous.write_text(grid.read_text().replace("[project]\n", '[project]\ncrs = "EPSG:32632"\n', 1))
    t_grid, t_rig = adjust(grid), adjust(rigorous)
    for name, p, t in (("ENU (crs)", rigorous, t_rig), ("raw grid", grid, t_grid)):
        e, w = errors(p.with_suffix(".json"), truth)
        s0 = json.loads(p.with_suffix(".json").read_text())["sigma0"]
        rms = np.sqrt((e**2).mean(axis=0))
        print(
            f"{km:>3} km {name:<10} {len(e):>6} pts  σ0 {s0:6.3f}  RMS X {rms[0]:.3f} Y {rms[1]:.3f} Z {rms[2]:.3f} m  "
            f"largest {np.abs(e).max():6.3f} m = {np.abs(w).max():5.1f} σ  {t:6.2f} s"
        )
    print(f"{km:>3} km time ratio crs / raw grid: {t_rig / t_grid:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10, 20, 40], choices=sorted(SIZES))
    args = ap.parse_args()
    for km in args.sizes:
        with tempfile.TemporaryDirectory() as d:
            run(km, Path(d))


if __name__ == "__main__":
    main()
