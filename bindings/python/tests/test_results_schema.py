"""#15 item 2: every example's results, in both layouts, the verdict of
``check --json`` and what ``Block.adjust`` returns validate against the
published JSON Schemas (docs/results.schema.json, docs/check.schema.json),
which a Rust test holds to the types that write them."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

import colinear

jsonschema = pytest.importorskip("jsonschema", reason="the schema tests need jsonschema (pip install jsonschema)")

DOCS = Path(__file__).resolve().parents[3] / "docs"


def _validator(name: str) -> "jsonschema.protocols.Validator":
    schema = json.loads((DOCS / name).read_text())
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    return cls(schema)


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "colinear", *args], capture_output=True, text=True)


@pytest.mark.parametrize("name", sorted(colinear.examples.names()))
def test_every_example_validates_against_the_published_schemas(name: str, tmp_path: Path) -> None:
    results, check = _validator("results.schema.json"), _validator("check.schema.json")
    project = colinear.examples.write(name, tmp_path)
    run = _cli("check", project, "--json")
    verdict = json.loads(run.stdout)
    assert not list(check.iter_errors(verdict))
    if verdict["verdict"] == "not_solvable":
        # The projection example feeds `colinear project`, not an adjustment.
        assert name == "projection", run.stdout
        return
    for layout in ("inline", "parquet"):
        out = tmp_path / f"{layout}.results.json"
        run = _cli("adjust", project, "--quiet", "--no-report", "--tables", layout, "-o", str(out))
        if name == "line-scanner" and layout == "parquet":
            # Not offered yet, and said so.
            assert run.returncode == 2 and "not offered for line scanner projects" in run.stderr, run.stderr
            continue
        assert run.returncode == 0, run.stderr
        data = json.loads(out.read_text())
        errors = [f"{'/'.join(map(str, e.path))}: {e.message}" for e in results.iter_errors(data)]
        assert not errors, errors[:5]
        assert data["schema"] == colinear._native.RESULTS_SCHEMA
        assert ("tables" in data) == (layout == "parquet")
    # What Python hands over is the same model.
    r = colinear.Block.load(project).adjust()
    assert not list(results.iter_errors(r.data)), "the dict itself, lists and all"
    assert r.data == json.loads(json.dumps(r.data)), "equal to the file it would write"


def test_the_schema_rejects_what_the_model_does_not_write(tmp_path: Path) -> None:
    """The validation can fail: a renamed field and a Debug-style
    termination are errors."""
    results = _validator("results.schema.json")
    r = colinear.Block.load(colinear.examples.write("pair", tmp_path)).adjust()
    good = json.loads(json.dumps(r.data))
    assert not list(results.iter_errors(good))
    bad = dict(good, termination="ParameterTolerance")
    assert list(results.iter_errors(bad))
    point = next(iter(good["points"].values()))
    bad_point = dict(point, std=[1.0, 2.0, 3.0])
    assert list(results.iter_errors(dict(good, points={"P": bad_point})))


def test_a_result_of_another_schema_is_refused_by_name(tmp_path: Path) -> None:
    with pytest.raises(colinear.InputError, match=r"colinear.results/2.*colinear.results/1"):
        colinear.Result({"schema": "colinear.results/1", "converged": True})
    r = colinear.Block.load(colinear.examples.write("pair", tmp_path)).adjust()
    broken = dict(r.data, sigma0="high")
    with pytest.raises(colinear.InputError, match="results"):
        colinear.Result(broken)
