"""The vehicle's UTC clock: a real start time plus the simulated time since.

``uavtp serve/fly --start-time ISO8601`` (default: now) says when the simulated clock reads 0;
SYSTEM_TIME, the tlog's stamps and the unix time a ground station reads are that instant plus
the simulated time, so a flight at 100x real time is logged as it would have been flown.
"""

from __future__ import annotations

import time
from datetime import UTC, datetime

from planner.errors import UserError


def parse_start_time(text: str | None) -> float:
    """``None`` -> now; an ISO 8601 date-time (``2026-12-17T10:00:00Z``, an offset, or none
    for UTC) -> seconds since the Unix epoch; anything else a one-line UserError."""
    if text is None:
        return time.time()
    try:
        dt = datetime.fromisoformat(text.strip())
    except ValueError:
        raise UserError(f"--start-time {text!r}: expected an ISO 8601 date and time, e.g. "
                        "2026-12-17T10:00:00Z") from None
    if dt.tzinfo is None:
        dt = dt.replace(tzinfo=UTC)
    t = dt.timestamp()
    if not 0 <= t < 2 ** 63 / 1e6 - 1e9:
        raise UserError(f"--start-time {text!r}: before 1970 or too far ahead")
    return t


def unix_us(start: float, t: float) -> int:
    """Microseconds since the epoch at simulated time ``t`` (seconds) of a clock started at
    ``start`` (seconds since the epoch)."""
    return int(round(start * 1e6)) + int(round(t * 1e6))
