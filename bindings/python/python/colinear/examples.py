"""The bundled examples, available from the installed package (no clone
needed): the same files as the repository's ``examples/``.

>>> import tempfile, colinear
>>> project = colinear.examples.write("aerial", tempfile.mkdtemp())
>>> colinear.Block.load(project)
Block(1 cameras, 10 photos, ...)
"""

from __future__ import annotations

import os
from typing import Dict, Union

from . import _native

__all__ = ["names", "write"]


def names() -> Dict[str, str]:
    """Every example's name and what it is."""
    return dict(_native.example_names())


def write(name: str, directory: Union[str, "os.PathLike[str]"] = ".", force: bool = False) -> str:
    """Writes example ``name`` (its project file and tables) into
    ``directory`` and returns the project file's path. A file there with
    other content that colinear did not write is never replaced
    (``InputError``) unless ``force``."""
    return _native.write_example(name, os.fspath(directory), bool(force))
