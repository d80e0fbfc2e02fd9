"""Writing results: JSON to a file or stdout, progress bars on a terminal's stderr."""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Any, TextIO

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


class Progress:
    """A one-line progress bar on stderr, shown only on a terminal and not with ``--quiet``."""

    def __init__(self, label: str, enabled: bool = True, stream: TextIO | None = None) -> None:
        self.stream = stream or sys.stderr
        self.enabled = enabled and self.stream.isatty()
        self.label = label
        self._last = 0.0
        self._shown = False

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if done < total and now - self._last < 0.1:
            return
        self._last = now
        frac = 0.0 if total <= 0 else min(1.0, done / total)
        width = 30
        bar = "#" * int(math.floor(frac * width))
        self.stream.write(f"\r{self.label} [{bar:<{width}}] {done}/{total}")
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        if self._shown:
            self.stream.write("\n")
            self.stream.flush()
            self._shown = False

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
