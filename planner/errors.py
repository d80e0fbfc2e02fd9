"""Errors a user can cause. The command line prints them as one line, without a traceback."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path


class UserError(Exception):
    """Bad input: a one-line message naming the cause; the command exits with ``exit_status``."""

    exit_status = 2


class ScenarioError(UserError):
    """A scenario file that cannot be used: ``FILE: KEY: reason``."""

    def __init__(self, source: str, key: str, reason: str) -> None:
        self.source, self.key, self.reason = source, key, reason
        super().__init__(f"{source}: {key}: {reason}" if key else f"{source}: {reason}")


class PlanningError(UserError):
    """A planning request that cannot be honoured (unknown algorithm, bad option, ...)."""


def read_user_text(path: str | Path, error: Callable[[str, str, str], UserError], what: str,
                   encoding: str = "utf-8") -> str:
    """The text of a file the user named; any reason it cannot be read raises
    ``error(path, "", reason)``, one line (``what`` names the kind of file expected)."""
    src = str(path)
    try:
        return Path(path).read_bytes().decode(encoding)
    except FileNotFoundError:
        raise error(src, "", "no such file") from None
    except IsADirectoryError:
        raise error(src, "", f"is a directory, not {what}") from None
    except UnicodeDecodeError as e:
        raise error(src, "", f"not {encoding.upper()} text (byte {e.start})") from None
    except OSError as e:
        raise error(src, "", e.strerror or str(e)) from None
