"""Progress bars on a terminal's stderr, and stdout guarded so that a full one is a one-line
error; the commands' output files are written by :mod:`planner.files` (imported here so
every command takes both from one place)."""

from __future__ import annotations

import math
import sys
import time
from typing import Any, TextIO

from planner.errors import UserError
from planner.files import ClosedStdout, discard_stdout, output_path, write_json, write_text

__all__ = ["GuardedStdout", "ProgressBar", "output_path", "write_json", "write_text"]


class GuardedStdout:
    """Stands in for ``sys.stdout`` while a command runs: a write or flush that fails (a full
    disk, ``> /dev/full``) raises a one-line :class:`UserError`, a closed pipe (``| head``)
    :class:`ClosedStdout`; after either, stdout goes to /dev/null so that nothing fails
    again at exit. Everything else is the stream's own."""

    def __init__(self, stream: TextIO) -> None:
        self._stream = stream

    def _call(self, name: str, *args: Any) -> Any:
        try:
            return getattr(self._stream, name)(*args)
        except BrokenPipeError:
            discard_stdout()
            raise ClosedStdout("stdout: the reader closed the pipe") from None
        except OSError as e:
            discard_stdout()
            raise UserError(f"stdout: cannot write: {e.strerror or e}") from None

    def write(self, text: str) -> int:
        return self._call("write", text)

    def writelines(self, lines: Any) -> None:
        self._call("writelines", lines)

    def flush(self) -> None:
        self._call("flush")

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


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
