"""Progress bars on a terminal's stderr; the commands' output files are written by
:mod:`planner.files` (imported here so every command takes both from one place)."""

from __future__ import annotations

import math
import sys
import time
from typing import TextIO

from planner.files import output_path, write_json, write_text

__all__ = ["ProgressBar", "output_path", "write_json", "write_text"]


class ProgressBar:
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

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
