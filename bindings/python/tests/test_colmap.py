"""#17 item 1 against a real client: pycolmap synthesises a reconstruction
and writes it (text and binary), ``colinear import colmap`` reads it,
``colinear adjust`` adjusts it, ``colinear export colmap`` writes it back, and
pycolmap reads what colinear wrote: the round trip without adjustment is
exact, and the adjustment reaches COLMAP's own bundle adjustment's optimum."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pycolmap = pytest.importorskip("pycolmap")


def _cli(*args: object, status: int = 0) -> subprocess.CompletedProcess:
    run = subprocess.run([sys.executable, "-m", "colinear", *map(str, args)], capture_output=True, text=True)
    assert run.returncode == status, run.stderr
    return run


def _synthesised(tmp: Path, binary: bool, noise: float = 0.5) -> Path:
    o = pycolmap.SyntheticDatasetOptions()
    o.num_rigs, o.num_cameras_per_rig, o.num_frames_per_rig, o.num_points3D = 2, 1, 5, 80
    pycolmap.set_random_seed(11)
    rec = pycolmap.synthesize_dataset(o)
    n = pycolmap.SyntheticNoiseOptions()
    n.point2D_stddev = noise
    pycolmap.synthesize_noise(n, rec)
    out = tmp / ("bin" if binary else "text")
    out.mkdir()
    (rec.write if binary else rec.write_text)(str(out))
    return out


def _round_trip(tmp: Path, model: Path) -> Path:
    """``colinear import colmap``, ``adjust`` and ``export colmap``: the
    directory of the adjusted model."""
    project, results, out = tmp / "project.toml", tmp / "results.json", tmp / "adjusted"
    _cli("import", "colmap", model, "-o", project, "--sigma", 0.5)
    _cli("adjust", project, "-o", results, "--tables", "inline", "--no-report", "--quiet")
    _cli("export", "colmap", results, "--model", model, "-o", out)
    return out


def _sum_of_squares(rec: "pycolmap.Reconstruction") -> float:
    total = 0.0
    for im in rec.images.values():
        cam, pose = rec.cameras[im.camera_id], im.cam_from_world()
        for p in im.points2D:
            if p.has_point3D():
                total += float(np.sum((cam.img_from_cam(pose * rec.points3D[p.point3D_id].xyz) - p.xy) ** 2))
    return total


@pytest.mark.parametrize("binary", [False, True])
def test_pycolmap_reads_back_what_colinear_wrote(tmp_path: Path, binary: bool) -> None:
    # Without noise the adjustment leaves every value where it is: what
    # comes back is what went in.
    model = _synthesised(tmp_path, binary, noise=0.0)
    same = _round_trip(tmp_path, model)
    a, b = pycolmap.Reconstruction(str(model)), pycolmap.Reconstruction(str(same))
    assert sorted(i.name for i in a.images.values()) == sorted(i.name for i in b.images.values())
    by_name = {i.name: i for i in b.images.values()}
    for im in a.images.values():
        other = by_name[im.name]
        assert np.abs(im.cam_from_world().matrix() - other.cam_from_world().matrix()).max() < 1e-9
        assert other.num_points2D() == im.num_points2D()
    for pid, p in a.points3D.items():
        assert np.abs(p.xyz - b.points3D[pid].xyz).max() < 1e-9
    for cid, c in a.cameras.items():
        assert c.model == b.cameras[cid].model and np.abs(np.asarray(c.params) - b.cameras[cid].params).max() < 1e-9


def test_the_adjustment_reaches_colmap_s_bundle_adjustment(tmp_path: Path) -> None:
    model = _synthesised(tmp_path, binary=True)
    adjusted = _round_trip(tmp_path, model)
    ours = _sum_of_squares(pycolmap.Reconstruction(str(adjusted)))
    theirs = pycolmap.Reconstruction(str(model))
    before = _sum_of_squares(theirs)
    pycolmap.bundle_adjustment(theirs)
    after = _sum_of_squares(theirs)
    # The same unknowns, the same datum: the same optimum.
    assert ours < before and abs(ours - after) <= 1e-6 * after, (before, after, ours)


def test_import_colmap_from_python_loads_the_block(tmp_path: Path) -> None:
    import colinear

    model = _synthesised(tmp_path, binary=False)
    imported = colinear.import_colmap(model, tmp_path / "p.toml", sigma=0.5)
    assert imported.observations.exists() and "COLMAP's bundle adjustment fixes" in imported.datum
    r = imported.block.adjust()
    assert r.converged and 0.8 < r.sigma0 < 1.2
    with pytest.raises(colinear.InputError, match="no COLMAP model here"):
        colinear.import_colmap(tmp_path / "nothing", tmp_path / "q.toml")
