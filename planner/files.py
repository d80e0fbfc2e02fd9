"""The user's output files: JSON to a file or stdout, text files, and the check that an output
file can be created before long work starts. Errors are one-line :class:`UserError`s naming
the file."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from planner.errors import UserError


def write_json(obj: Any, target: str) -> None:
    """Write one JSON object to ``target`` (``-``: stdout, nothing else goes there)."""
    text = json.dumps(obj, indent=2, allow_nan=False, default=_default) + "\n"
    if target == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
        return
    write_text(target, text)


def write_text(target: str | Path, text: str) -> None:
    path = Path(target)
    try:
        path.write_text(text)
    except OSError as e:
        raise UserError(f"{target}: cannot write: {e.strerror or e}") from None


def output_path(target: str | Path) -> Path:
    """Check that an output file can be created (its folder exists) before long work starts."""
    path = Path(target)
    if not path.parent.exists():
        raise UserError(f"{target}: folder {str(path.parent)!r} does not exist")
    if path.is_dir():
        raise UserError(f"{target}: is a directory")
    return path


def _default(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
