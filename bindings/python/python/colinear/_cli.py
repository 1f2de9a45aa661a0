"""The ``colinear`` console command of the Python package: the same code as
the Rust binary, run in-process."""

from __future__ import annotations

import sys
from typing import List, Optional

from . import _native


def main(argv: Optional[List[str]] = None) -> int:
    """Runs ``colinear`` with ``argv`` (default: ``sys.argv``); returns the exit status."""
    args = list(sys.argv if argv is None else ["colinear", *argv])
    args[0] = "colinear"
    sys.stdout.flush()
    return int(_native.run_cli(args))


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
