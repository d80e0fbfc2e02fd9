"""Errors a user can cause. The command line prints them as one line, without a traceback."""

from __future__ import annotations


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
