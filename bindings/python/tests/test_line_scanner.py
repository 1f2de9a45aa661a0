"""#18 items 3-5: a line scanner project through the command line and
colinear.Block: the bundled example adjusts, recovers its truth within its
standard deviations, and its fixes come back as numpy arrays."""

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import colinear

ROOT = Path(__file__).resolve().parents[3]
EXAMPLE = ROOT / "examples" / "line-scanner"


def _truth() -> tuple:
    points, fixes = {}, {}
    with open(EXAMPLE / "project.truth.csv") as f:
        rows = csv.reader(line for line in f if not line.startswith("#"))
        next(rows)
        for kind, id, time, x, y, z, *angles in rows:
            if kind == "point":
                points[id] = np.array([float(x), float(y), float(z)])
            else:
                fixes.setdefault(id, []).append([float(v) for v in (time, x, y, z, *angles)])
    return points, {k: np.array(v) for k, v in fixes.items()}


@pytest.fixture(scope="module")
def result() -> colinear.Result:
    return colinear.Block.load(str(EXAMPLE / "project.toml")).adjust()


def test_the_example_adjusts_and_its_fixes_are_arrays(result: colinear.Result) -> None:
    assert result.converged and result.verdict == "controllable"
    assert result.strip_ids == ["S1", "S2"]
    for s in result.strip_ids:
        t = result.fix_times(s)
        assert t.shape == (21,) and t[0] == 0.0 and t[-1] == 40.0
        assert result.fix_parameters(s).shape == (21, 6)
        assert result.fix_corrections(s).shape == (21, 6)
        sd = result.fix_std(s)
        assert sd.shape == (21, 6) and np.all(np.isfinite(sd)) and np.all(sd > 0)
        with pytest.raises(ValueError):
            result.fix_std(s)[0, 0] = 1.0  # read-only
    with pytest.raises(colinear.InputError, match="no strip 'S9'"):
        result.fix_times("S9")
    # The statistics a frame block has: residuals, w, the χ² test.
    assert result.residuals.shape == (571, 2)
    assert result.chi2_test is not None and result.chi2_test["passed"]


def test_corrections_are_the_adjusted_minus_the_records(result: colinear.Result) -> None:
    """Independently of the core: the trajectory file's records are the
    fixes' approximations (fixes at the records' times)."""
    with open(EXAMPLE / "project.S1.trajectory.csv") as f:
        rec = np.array([[float(r[k]) for k in ("X0", "Y0", "Z0")] for r in csv.DictReader(f)])
    adjusted = result.fix_parameters("S1")[:, :3]
    assert np.allclose(result.fix_corrections("S1")[:, :3], adjusted - rec, atol=1e-9)


def test_the_truth_is_recovered_within_the_standard_deviations(result: colinear.Result) -> None:
    points, fixes = _truth()
    z = np.array([(result.points[i] - points[p]) / result.point_std[i] for i, p in enumerate(result.point_ids)])
    # Each normalised error is N(0, 1): the mean of their squares is 1
    # within its standard error sqrt(2 / n) (741 components: ±0.05; 4 of them).
    assert abs(np.mean(z**2) - 1) < 4 * np.sqrt(2 / z.size), np.mean(z**2)
    assert np.max(np.abs(z)) < 4.5
    for s in result.strip_ids:
        centre = result.fix_parameters(s)[:, :3]
        zc = (centre - fixes[s][:, 1:4]) / result.fix_std(s)[:, :3]
        assert np.max(np.abs(zc)) < 4.5, s
        # The fixes' errors are correlated along the strip: no χ² bound, but
        # the attitude comes out nearer the truth than the IMU's records
        # (0.68 and 0.78 of their RMS error here, a 40 s strip on sparse
        # points; the centres are about as good as the 5 cm GNSS already is).
        with open(EXAMPLE / f"project.{s}.trajectory.csv") as f:
            imu = np.array([[float(r[k]) for k in ("omega", "phi", "kappa")] for r in csv.DictReader(f)])
        adjusted = result.fix_parameters(s)[:, 3:]
        true = fixes[s][:, 4:7]
        assert np.sqrt(np.mean((adjusted - true) ** 2)) < 0.9 * np.sqrt(np.mean((imu - true) ** 2)), s
        # Near nadir the angles' errors are the rotation about the axes.
        assert np.max(np.abs((adjusted - true) / result.fix_std(s)[:, 3:])) < 4.5, s


def test_the_command_line_checks_adjusts_and_projects(tmp_path: Path) -> None:
    project = colinear.examples.write("line-scanner", tmp_path)

    def cli(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "colinear", *args], capture_output=True, text=True)

    run = cli("check", project)
    assert run.returncode == 0 and "1409 equations, 1035 unknowns, 42 conditions, redundancy 416" in run.stdout, run.stdout
    run = cli("adjust", project)
    assert run.returncode == 0, run.stderr
    assert "STRIPS" in run.stdout and "S1" in run.stdout
    html = (tmp_path / "project.report.html").read_text()
    assert "Orientation fixes" in html and "strip S2" in html
    # Object → image: the check points' sightings, each where its
    # observations are.
    run = cli("project", project)
    assert run.returncode == 0, run.stderr
    rows = list(csv.DictReader(run.stdout.splitlines()))
    assert rows and set(rows[0]) == {"strip", "line", "point", "time", "x", "pixel"}
    seen = {(r["strip"], r["line"], r["point"]): float(r["time"]) for r in rows}
    with open(tmp_path / "project.observations.csv") as f:
        obs = [o for o in csv.DictReader(f) if (o["strip"], o["line"], o["point"]) in seen]
    assert len(obs) > 10
    # Observed times carry noise of σ/|dy/dt|: well within 0.05 s.
    assert max(abs(float(o["time"]) - seen[(o["strip"], o["line"], o["point"])]) for o in obs) < 0.05


def test_bad_input_names_the_file_and_line(tmp_path: Path) -> None:
    project = Path(colinear.examples.write("line-scanner", tmp_path))
    obs = tmp_path / "project.observations.csv"
    lines = obs.read_text().splitlines()
    lines[3] = lines[3].replace("S1,", "S3,", 1).replace("S2,", "S3,", 1)
    obs.write_text("\n".join(lines) + "\n")
    with pytest.raises(colinear.InputError, match=r"project.observations.csv:4: observation S3/.*\"S3\" is not a \[\[strip\]\]"):
        colinear.Block.load(str(project))
    # What a line scanner block does not offer yet is said, not faked.
    lines[3] = lines[3].replace("S3,", "S1,", 1)
    obs.write_text("\n".join(lines) + "\n")
    b = colinear.Block.load(str(project))
    with pytest.raises(colinear.InputError, match="tables are its files"):
        b.project
    with pytest.raises(colinear.InputError, match="full_covariance is not offered"):
        b.adjust(full_covariance=True)
