"""#15 items 3 and 7: errors arrive as the documented classes, chosen by the
core's typed variants; angle_axis reaches no adjustment."""

from pathlib import Path

import numpy as np
import pytest

import colinear


def _pair(tmp_path: Path, rotation: str) -> colinear.Block:
    project = Path(colinear.examples.write("pair", tmp_path))
    text = project.read_text()
    assert 'rotation = "opk"' in text
    project.write_text(text.replace('rotation = "opk"', f'rotation = "{rotation}"'))
    return colinear.Block.load(str(project))


def test_an_angle_axis_block_is_not_solvable_and_says_what_to_use(tmp_path: Path) -> None:
    block = _pair(tmp_path, "angle_axis")
    for call in (block.check, block.adjust):
        with pytest.raises(colinear.NotSolvableError, match="opk, pok or quaternion"):
            call()


def test_resection_refuses_angle_axis_as_an_input_error() -> None:
    rng = np.random.default_rng(3)
    pts = rng.uniform(-100, 100, (8, 3)) + [0, 0, 0]
    xy = rng.uniform(-50, 50, (8, 2))
    with pytest.raises(colinear.InputError, match="opk, pok or quaternion"):
        colinear.resect(pts, xy, c=150.0, estimate_interior=True, rotation_kind="angle_axis")
    with pytest.raises(colinear.InputError, match="xyz"):
        colinear.resect(pts, xy, c=150.0, rotation_kind="xyz")


def test_the_classes_are_those_of_colinear_errors() -> None:
    """The handles are typed: what the core raises is the class in
    colinear.errors, not a look-alike."""
    with pytest.raises(colinear.errors.InputError) as e:
        colinear.Result({"schema": "colinear.results/1"})
    assert type(e.value) is colinear.errors.InputError and isinstance(e.value, ValueError)
