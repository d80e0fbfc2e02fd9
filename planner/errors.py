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


class BadOption(PlanningError):
    """An algorithm option that is unknown, of the wrong type or outside its limits: ``key``
    names it and ``reason`` says what is wrong (a scenario file reports ``planner.KEY:
    reason``); the message is the one ``plan()`` gives, ``ALGORITHM: ...``."""

    def __init__(self, key: str, reason: str, message: str) -> None:
        self.key, self.reason = key, reason
        super().__init__(message)


class OptionError(ValueError):
    """Raised by a parameter dataclass for a value outside its limits. The message is
    ``KEY REASON`` (``alpha must be in [0, 20] (got 30)``) unless a whole sentence is given,
    for limits that join several options."""

    def __init__(self, key: str, reason: str, sentence: str | None = None) -> None:
        self.key = key
        self.reason = sentence or reason
        super().__init__(sentence or f"{key} {reason}")


def check_option(cond: bool, key: str, reason: str, sentence: str | None = None) -> None:
    """Raise :class:`OptionError` unless ``cond``."""
    if not cond:
        raise OptionError(key, reason, sentence)
