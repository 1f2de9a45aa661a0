"""colinear against COLMAP's own bundle adjustment on the same synthesised
model, in the same run (#17 item 1). pycolmap synthesises a reconstruction
(two rigs of one camera, SIMPLE_RADIAL, 0.5 px of noise on the 2D points),
writes it; then

- COLMAP: `pycolmap.bundle_adjustment` on it (Ceres; its default options:
  focal length and extra parameters refined, the principal point fixed, the
  gauge as COLMAP fixes it);
- colinear: `colinear import colmap` + `colinear adjust` (reading, check,
  iterations, full statistics, results written) + `colinear export colmap`.

Both start from the same values and end at the same optimum; the script
prints the sum of squared reprojection errors of each (recomputed by pycolmap
from the written models) and the time ratio colinear / COLMAP. Run by hand:

    .venv/bin/python bench/colmap.py            # 40, 200 and 1000 images
    RAYON_NUM_THREADS=2 .venv/bin/python bench/colmap.py --sizes 200

With --georeferenced, colinear brings the model onto ground control (#17
item 2): the noise-free synthesis is the truth, carried into a national grid
by a similarity (scale 50); 12 of its points are control (1 cm), 12 others
check points; `colinear import colmap --control` then `adjust`. Printed: its
Σv² against COLMAP's free bundle adjustment of the same model (control
constrains, so it is a little higher, never lower), the check points' RMSE
in the grid (m), and the time ratio.

It uses target/release/colinear (built if missing).
"""

import argparse
import os
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pycolmap

ROOT = Path(__file__).resolve().parent.parent
COLINEAR = ROOT / "target" / "release" / "colinear"


def sum_of_squares(rec: "pycolmap.Reconstruction") -> float:
    total = 0.0
    for im in rec.images.values():
        cam, pose = rec.cameras[im.camera_id], im.cam_from_world()
        for p in im.points2D:
            if p.has_point3D():
                total += float(np.sum((cam.img_from_cam(pose * rec.points3D[p.point3D_id].xyz) - p.xy) ** 2))
    return total


def synthesised(images: int, seed: int) -> "pycolmap.Reconstruction":
    """Two rigs of one camera, `images` frames, 25 points per image seen
    in up to 8 images each, noise-free (the truth)."""
    o = pycolmap.SyntheticDatasetOptions()
    o.num_rigs, o.num_cameras_per_rig = 2, 1
    o.num_frames_per_rig = images // 2
    o.num_points3D = 25 * images
    o.track_length = min(8, images)
    pycolmap.set_random_seed(seed)
    return pycolmap.synthesize_dataset(o)


def run(images: int, tmp: Path) -> None:
    rec = synthesised(images, seed=1)
    noise = pycolmap.SyntheticNoiseOptions()
    noise.point2D_stddev = 0.5
    pycolmap.synthesize_noise(noise, rec)
    model = tmp / f"model{images}"
    model.mkdir()
    rec.write(str(model))
    start = sum_of_squares(rec)
    colmap = pycolmap.Reconstruction(str(model))
    t = time.perf_counter()
    pycolmap.bundle_adjustment(colmap)
    t_colmap = time.perf_counter() - t
    project, results, out = tmp / f"p{images}.toml", tmp / f"r{images}.json", tmp / f"out{images}"
    t = time.perf_counter()
    for args in (
        ["import", "colmap", model, "-o", project, "--sigma", "0.5"],
        ["adjust", project, "-o", results, "--quiet", "--no-report", "--tables", "inline"],
        ["export", "colmap", results, "--model", model, "-o", out],
    ):
        subprocess.run([COLINEAR, *map(str, args)], check=True, capture_output=True)
    t_colinear = time.perf_counter() - t
    ours, theirs = sum_of_squares(pycolmap.Reconstruction(str(out))), sum_of_squares(colmap)
    obs = sum(im.num_points3D for im in rec.images.values())
    print(
        f"{len(rec.images):7d} {obs:9d} {start:14.3f} {theirs:14.6f} {ours:14.6f} {ours / theirs - 1:+10.2e}"
        f" {t_colmap:9.3f} {t_colinear:9.3f} {t_colinear / t_colmap:7.2f}"
    )


def run_georeferenced(images: int, tmp: Path) -> None:
    rec = synthesised(images, seed=3)
    truth = {i: np.array(p.xyz) for i, p in rec.points3D.items()}
    noise = pycolmap.SyntheticNoiseOptions()
    noise.point2D_stddev = 0.5
    pycolmap.synthesize_noise(noise, rec)
    model = tmp / f"geo{images}"
    model.mkdir()
    rec.write(str(model))
    angle = 0.7
    rot = np.array([[np.cos(angle), -np.sin(angle), 0.0], [np.sin(angle), np.cos(angle), 0.0], [0.0, 0.0, 1.0]])
    world = {i: 50.0 * rot @ x + np.array([500_000.0, 4_000_000.0, 300.0]) for i, x in truth.items()}
    ids = sorted(world)
    control, check = ids[:12], ids[12:24]
    rows = ["id,X,Y,Z,role,sX,sY,sZ"]
    rows += [f"{i},{world[i][0]},{world[i][1]},{world[i][2]},control,0.01,0.01,0.01" for i in control]
    rows += [f"{i},{world[i][0]},{world[i][1]},{world[i][2]},check,,," for i in check]
    (tmp / f"control{images}.csv").write_text("\n".join(rows) + "\n")
    colmap = pycolmap.Reconstruction(str(model))
    t = time.perf_counter()
    pycolmap.bundle_adjustment(colmap)
    t_colmap = time.perf_counter() - t
    theirs = sum_of_squares(colmap)
    project, results = tmp / f"g{images}.toml", tmp / f"g{images}.json"
    t = time.perf_counter()
    for args in (
        ["import", "colmap", model, "-o", project, "--sigma", "0.5", "--control", tmp / f"control{images}.csv"],
        ["adjust", project, "-o", results, "--quiet", "--no-report", "--tables", "inline"],
    ):
        subprocess.run([COLINEAR, *map(str, args)], check=True, capture_output=True)
    t_colinear = time.perf_counter() - t
    import json

    r = json.loads(results.read_text())
    # vᵀPv with σ = 0.5 px is Σv² / 0.25 (the control's own share is small).
    ours = r["vtpv"] * 0.25
    d = np.array([[r["points"][str(i)]["check_difference"][k] for k in "XYZ"] for i in check])
    rmse = np.sqrt((d**2).sum(axis=1).mean())
    print(
        f"{len(rec.images):7d} {theirs:14.3f} {ours:14.3f} {ours / theirs - 1:+10.2e} {rmse:10.4f}"
        f" {t_colmap:9.3f} {t_colinear:9.3f} {t_colinear / t_colmap:7.2f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[40, 200, 1000])
    ap.add_argument("--georeferenced", action="store_true")
    args = ap.parse_args()
    if not COLINEAR.exists():
        subprocess.run(["cargo", "build", "--release", "-q", "-p", "colinear-cli"], check=True, cwd=ROOT)
    print(f"pycolmap {pycolmap.__version__}, RAYON_NUM_THREADS={os.environ.get('RAYON_NUM_THREADS', 'all')}")
    if args.georeferenced:
        print(f"{'images':>7} {'COLMAP Σv²':>14} {'colinear Σv²':>14} {'rel diff':>10} {'check_rmse':>10} {'COLMAP_s':>9} {'colin_s':>9} {'ratio':>7}")
        with tempfile.TemporaryDirectory() as d:
            for n in args.sizes:
                run_georeferenced(n, Path(d))
        print("COLMAP: its free bundle adjustment; colinear: on 12 control points (1 cm), check RMSE of 12 others in m")
        return
    print(f"{'images':>7} {'obs':>9} {'start Σv²':>14} {'COLMAP Σv²':>14} {'colinear Σv²':>14} {'rel diff':>10} {'COLMAP_s':>9} {'colin_s':>9} {'ratio':>7}")
    with tempfile.TemporaryDirectory() as d:
        for n in args.sizes:
            run(n, Path(d))
    print("ratio = colinear's import + adjust (with full statistics) + export / pycolmap.bundle_adjustment alone")


if __name__ == "__main__":
    main()
