"""#29 item 1 from Python: Result.save, Result.report, import_colmap and
examples.write never replace an input of the results, nor a file colinear
did not write unless ``force=True`` (docs/reliability.md, "Outputs")."""

import os
import pathlib
import shutil

import pytest

import colinear

ROOT = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture
def aerial(tmp_path: pathlib.Path) -> pathlib.Path:
    for f in ("project.toml", "observations.csv"):
        shutil.copy(ROOT / "examples" / "aerial" / f, tmp_path / f)
    return tmp_path


def test_results_never_replace_the_files_they_came_from(aerial: pathlib.Path) -> None:
    project, obs = aerial / "project.toml", aerial / "observations.csv"
    before = {p: p.read_bytes() for p in (project, obs)}
    r = colinear.Block.load(str(project)).adjust()
    assert sorted(os.path.basename(s) for s in r.sources) == ["observations.csv", "project.toml"]
    for force in (False, True):
        with pytest.raises(colinear.InputError, match="is an input of this run"):
            r.save(str(project), force=force)
        with pytest.raises(colinear.InputError, match="is an input of this run"):
            r.report(str(obs), force=force)
    # Through a symbolic link too.
    os.symlink(obs, aerial / "link.csv")
    with pytest.raises(colinear.InputError, match="is an input of this run"):
        r.save(str(aerial / "link.csv"), force=True)
    assert {p: p.read_bytes() for p in before} == before


def test_a_foreign_file_needs_force_and_colinears_own_are_replaced(aerial: pathlib.Path) -> None:
    r = colinear.Block.load(str(aerial / "project.toml")).adjust()
    notes = aerial / "notes.json"
    notes.write_text("my notes")
    with pytest.raises(colinear.InputError, match="exists and was not written by colinear"):
        r.save(str(notes))
    assert notes.read_text() == "my notes"
    r.save(str(notes), force=True)
    r.save(str(notes))  # colinear's now
    r.report(str(aerial / "r.html"))
    r.report(str(aerial / "r.html"))
    with pytest.raises(colinear.InputError, match="output's directory"):
        r.save(str(aerial / "none" / "r.json"))


def test_import_colmap_never_replaces_the_model(tmp_path: pathlib.Path) -> None:
    model = tmp_path / "model"
    shutil.copytree(ROOT / "testdata" / "colmap" / "text", model)
    before = {p: p.read_bytes() for p in model.iterdir()}
    with pytest.raises(colinear.InputError, match="is an input of this run"):
        colinear.import_colmap(model, model / "cameras.txt", force=True)
    assert {p: p.read_bytes() for p in model.iterdir()} == before


def test_examples_refuse_a_foreign_file_unless_forced(tmp_path: pathlib.Path) -> None:
    colinear.examples.write("aerial", tmp_path)
    (tmp_path / "truth.csv").write_text("mine")
    with pytest.raises(colinear.InputError, match="truth.csv: exists and was not written by colinear"):
        colinear.examples.write("aerial", tmp_path)
    assert (tmp_path / "truth.csv").read_text() == "mine"
    colinear.examples.write("aerial", tmp_path, force=True)
    assert (tmp_path / "truth.csv").read_text() != "mine"
