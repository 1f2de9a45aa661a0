"""Runs the Python code blocks of the docs as a user of the installed
package would: in order, in one namespace per page, in a fresh process
whose working directory is an empty temporary one, so that a block that
needs the clone (a path into the repository, the package's __file__)
fails here as it would after `pip install`."""

import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
PAGES = sorted(p for p in [ROOT / "README.md", *(ROOT / "docs").glob("*.md")] if "```python" in p.read_text())


def test_the_tutorial_is_among_the_pages():
    assert ROOT / "docs" / "python.md" in PAGES


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_code_blocks_run_from_an_installed_package(page, tmp_path):
    blocks = re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.S)
    code = "\n".join(blocks)
    for needs_clone in ("__file__", "examples/", '"examples"', "parents["):
        assert needs_clone not in code, f"{page.name}: {needs_clone!r} works only in a clone"
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, f"{page.name}:\n{out.stderr[-3000:]}"
