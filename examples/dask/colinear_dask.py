"""colinear's batch tasks under Dask (#17 item 4): resections and
intersections of the partitions of a Dask DataFrame, and a bag of projects
adjusted, on a ``dask.distributed`` cluster.

Run it on a local cluster of worker processes (``pip install
"dask[dataframe]" distributed``)::

    python examples/dask/colinear_dask.py            # 2 workers
    python examples/dask/colinear_dask.py --workers 4 --photos 20000

Each partition is one call of colinear's batch functions
(``colinear.resect_many``, ``colinear.intersect_many``), which release the
GIL and run on all of a worker's cores; Dask spreads the partitions over the
workers (and machines). A partition holds whole photos (resection) or whole
points (intersection): the frames are indexed by photo or point, so no
photo's rows are split. An adjustment is one block on one machine: a bag of
projects spreads whole projects, never one block over several.

The functions below are what the test (``bindings/python/tests/test_dask.py``)
runs on a two-worker cluster against the serial results.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Dict, List, Tuple

import numpy as np
import pandas as pd

import colinear

#: The camera of the synthetic photos: a 152 mm aerial camera.
CAMERA = colinear.Camera("rmk", c=152.0)


def synthetic_photos(photos: int, points_per_photo: int = 12, seed: int = 1) -> Tuple[pd.DataFrame, pd.DataFrame]:
    """Vertical photos at 1500 m over a field with 0.005 mm of noise on the
    photo coordinates: one row per (photo, control point) for the resection,
    and the photos' true orientations (photo, X0, Y0, Z0, omega, phi, kappa)."""
    rng = np.random.default_rng(seed)
    rows: Dict[str, List[float]] = {k: [] for k in ("photo", "X", "Y", "Z", "x", "y")}
    truth: Dict[str, List[float]] = {k: [] for k in ("photo", "X0", "Y0", "Z0", "omega", "phi", "kappa")}
    for p in range(photos):
        centre = np.array([rng.uniform(0, 1e5), rng.uniform(0, 1e5), 1500.0 + rng.normal(0, 20)])
        rotation = np.array([rng.normal(0, 0.02), rng.normal(0, 0.02), rng.uniform(-np.pi, np.pi)])
        ground = np.column_stack(
            [
                centre[0] + rng.uniform(-800, 800, points_per_photo),
                centre[1] + rng.uniform(-800, 800, points_per_photo),
                rng.uniform(0, 60, points_per_photo),
            ]
        )
        xy = colinear.project(ground, camera=CAMERA, centre=centre, rotation=rotation)
        xy = xy + rng.normal(0, 0.005, xy.shape)
        for k, (x, y) in enumerate(xy):
            for key, v in zip(rows, (p, *ground[k], x, y)):
                rows[key].append(v)
        for key, v in zip(truth, (p, *centre, *rotation)):
            truth[key].append(v)
    return pd.DataFrame(rows).astype({"photo": int}), pd.DataFrame(truth).astype({"photo": int})


#: The columns of a resected partition (Dask's ``meta``).
RESECTED = pd.DataFrame({k: pd.Series(dtype=float) for k in ("X0", "Y0", "Z0", "omega", "phi", "kappa", "sigma0")}).rename_axis("photo")
#: The columns of an intersected partition.
INTERSECTED = pd.DataFrame({k: pd.Series(dtype=float) for k in ("X", "Y", "Z")}).rename_axis("point")


def resect_partition(part: pd.DataFrame) -> pd.DataFrame:
    """The photos of one partition (rows indexed by photo), resected at once."""
    if part.empty:
        return RESECTED
    photos, index = np.unique(part.index.to_numpy(), return_inverse=True)
    r = colinear.resect_many(part[["X", "Y", "Z"]].to_numpy(), part[["x", "y"]].to_numpy(), index, camera=CAMERA)
    out = pd.DataFrame(np.column_stack([r.centres, r.rotations]), columns=["X0", "Y0", "Z0", "omega", "phi", "kappa"])
    out["sigma0"] = np.ma.filled(r.sigma0, np.nan)
    out.index = pd.Index(photos, name="photo")
    return out


def rays_of(photos: pd.DataFrame, points: int, seed: int = 2) -> pd.DataFrame:
    """Each of ``points`` new ground points seen in two neighbouring photos
    of ``photos`` (their orientations): one row per ray, indexed by point."""
    rng = np.random.default_rng(seed)
    rows: Dict[str, List[float]] = {k: [] for k in ("point", "X0", "Y0", "Z0", "omega", "phi", "kappa", "x", "y")}
    for q in range(points):
        a = photos.iloc[rng.integers(len(photos))]
        centres = [a[["X0", "Y0", "Z0"]].to_numpy(), a[["X0", "Y0", "Z0"]].to_numpy() + [600.0, 0.0, 0.0]]
        rotations = [a[["omega", "phi", "kappa"]].to_numpy()] * 2
        ground = np.array([centres[0][0] + 300.0 + rng.uniform(-200, 200), centres[0][1] + rng.uniform(-400, 400), rng.uniform(0, 60)])
        for c, r in zip(centres, rotations):
            x, y = colinear.project(ground, camera=CAMERA, centre=c, rotation=r) + rng.normal(0, 0.005, 2)
            for key, v in zip(rows, (q, *c, *r, x, y)):
                rows[key].append(v)
    return pd.DataFrame(rows).astype({"point": int}).set_index("point")


def intersect_partition(part: pd.DataFrame) -> pd.DataFrame:
    """The points of one partition (rays indexed by point), intersected at once."""
    if part.empty:
        return INTERSECTED
    points, point_index = np.unique(part.index.to_numpy(), return_inverse=True)
    centres = part[["X0", "Y0", "Z0"]].to_numpy()
    rotations = part[["omega", "phi", "kappa"]].to_numpy()
    # One "photo" per ray: the batch takes each ray's own orientation.
    photo_index = np.arange(len(part))
    r = colinear.intersect_many(part[["x", "y"]].to_numpy(), photo_index, point_index, centres, rotations, camera=CAMERA)
    out = pd.DataFrame(r.points, columns=["X", "Y", "Z"])
    out.index = pd.Index(points, name="point")
    return out


def adjust_project(path: str) -> Tuple[str, float, int]:
    """One project adjusted: (its path, σ0, redundancy)."""
    r = colinear.Block.load(path).adjust()
    return path, float(r.sigma0) if r.sigma0 is not None else float("nan"), int(r.redundancy)


def projects(directory: Path, copies: int) -> List[str]:
    """``copies`` of each adjustable bundled example, written under ``directory``."""
    out = []
    for k in range(copies):
        for name in colinear.examples.names():
            if name != "projection":
                out.append(str(colinear.examples.write(name, directory / f"{name}{k}")))
    return out


def run(client: "object", photos: int, partitions: int, work: Path) -> Dict[str, object]:
    """The three batches on ``client``'s cluster, with their serial
    counterparts, timed."""
    import dask.bag as db
    import dask.dataframe as dd

    rows, truth = synthetic_photos(photos)
    frame = rows.set_index("photo")
    t = time.perf_counter()
    resected = dd.from_pandas(frame, npartitions=partitions, sort=True).map_partitions(resect_partition, meta=RESECTED).compute()
    t_resect = time.perf_counter() - t
    serial_resected = resect_partition(frame)
    rays = rays_of(truth, 4 * photos)
    intersected = dd.from_pandas(rays, npartitions=partitions, sort=True).map_partitions(intersect_partition, meta=INTERSECTED).compute()
    serial_intersected = intersect_partition(rays)
    paths = projects(work, 2)
    adjusted = db.from_sequence(paths, npartitions=min(len(paths), partitions)).map(adjust_project).compute()
    serial_adjusted = [adjust_project(p) for p in paths]
    return {
        "resected": resected.sort_index(),
        "serial_resected": serial_resected.sort_index(),
        "intersected": intersected.sort_index(),
        "serial_intersected": serial_intersected.sort_index(),
        "adjusted": sorted(adjusted),
        "serial_adjusted": sorted(serial_adjusted),
        "resect_seconds": t_resect,
    }


def main() -> None:
    import tempfile

    from dask.distributed import Client, LocalCluster

    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--photos", type=int, default=2000)
    args = ap.parse_args()
    with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True) as cluster, Client(cluster) as client:
        with tempfile.TemporaryDirectory() as d:
            r = run(client, args.photos, 4 * args.workers, Path(d))
    same = np.allclose(r["resected"].to_numpy(), r["serial_resected"].to_numpy(), rtol=0, atol=1e-9, equal_nan=True)
    print(f"{args.photos} photos resected on {args.workers} workers in {r['resect_seconds']:.2f} s; equal to the serial: {same}")
    print(f"{len(r['intersected'])} points intersected; {len(r['adjusted'])} projects adjusted")


if __name__ == "__main__":
    main()
