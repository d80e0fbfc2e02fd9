"""Errors of the flight layer. All are one-line :class:`planner.errors.UserError` messages.

Bad files and impossible requests exit 2; a link that ran and failed (no vehicle, timeout,
rejection, mismatch after upload) exits 1.
"""

from __future__ import annotations

from planner.errors import UserError


class MissionFileError(UserError):
    """A mission file that cannot be used: ``FILE: KEY: reason``."""

    def __init__(self, source: str, key: str, reason: str) -> None:
        self.source, self.key, self.reason = source, key, reason
        super().__init__(f"{source}: {key}: {reason}" if key else f"{source}: {reason}")


class PlanFileError(MissionFileError):
    """A QGroundControl ``.plan`` file that cannot be read or written."""


class WplFileError(MissionFileError):
    """A ``QGC WPL 110`` text file that cannot be read or written."""


class MissionBuildError(UserError):
    """Waypoints that cannot become a mission (altitude outside the band, no path, ...)."""


class LinkError(UserError):
    """The vehicle link ran and failed: no vehicle, timeout, protocol error."""

    exit_status = 1


class MissionRejected(LinkError):
    """The vehicle answered a transfer with a MISSION_ACK error."""

    def __init__(self, message: str, result: int, reason: str = "") -> None:
        self.result, self.reason = result, reason
        super().__init__(message)


class VerifyError(LinkError):
    """What was downloaded after an upload differs from what was uploaded."""


class ParamsFileError(MissionFileError):
    """A QGroundControl ``.params`` file that cannot be read."""
