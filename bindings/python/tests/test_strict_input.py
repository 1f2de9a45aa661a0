"""#29 from Python: the angle guard the CLI and project files have, and the
duplicate rules of the tables a Block reads."""

import pathlib
import shutil

import numpy as np
import pytest

import colinear

ROOT = pathlib.Path(__file__).resolve().parents[3]


def test_radians_beyond_a_full_turn_are_refused_as_the_cli_refuses_them() -> None:
    with pytest.raises(colinear.InputError, match="kappa = 102.8 rad is more than a full turn"):
        colinear.rotation_matrix([0.12, -0.31, 102.8])
    with pytest.raises(colinear.InputError, match="more than a full turn"):
        colinear.project([0.0, 0.0, 0.0], c=153.0, centre=[0.0, 0.0, 1000.0], rotation=[0.0, 0.0, 102.8])
    # In the unit they are in, the same numbers are angles.
    r = colinear.rotation_matrix([0.12, -0.31, 102.8], unit="gon")
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-14)
    # A full turn and less pass in radians; quaternions are not angles.
    colinear.rotation_matrix([0.1, -0.3, 6.2])
    colinear.rotation_matrix([9.0, 0.0, 0.0, 0.0], kind="quaternion")


def test_a_point_listed_twice_in_a_table_is_refused(tmp_path: pathlib.Path) -> None:
    for f in ("project.toml", "observations.csv"):
        shutil.copy(ROOT / "examples" / "aerial" / f, tmp_path / f)
    obs = tmp_path / "observations.csv"
    lines = obs.read_text().splitlines()
    obs.write_text("\n".join(lines + [lines[1]]) + "\n")
    with pytest.raises(colinear.InputError, match="measured twice|given twice"):
        colinear.Block.load(str(tmp_path / "project.toml"))


def test_bad_arguments_are_the_documented_input_error() -> None:
    with pytest.raises(colinear.InputError, match="every field is a number"):
        colinear.OpenCvCamera("abc", 100.0, 50.0, 50.0)  # type: ignore[arg-type]
    with pytest.raises(colinear.InputError, match="opencv must be an OpenCvCamera"):
        colinear.Camera("k", opencv={"fx": 1.0})  # type: ignore[arg-type]
    with pytest.raises(colinear.InputError, match="start must be an OpenCvCamera"):
        colinear.calibrate(np.zeros((4, 3)), [], start="x")  # type: ignore[arg-type]
    loop: dict = {"project": {}}
    loop["project"]["self"] = loop
    with pytest.raises(colinear.InputError, match="nests deeper"):
        colinear.Block.from_project(loop)
