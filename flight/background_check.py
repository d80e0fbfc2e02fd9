"""A mission check run in a worker thread, so that a slow validator (the feasibility check of
a large mission takes seconds) never stops the loop of the vehicle that received the mission:
its heartbeats and telemetry go on, and its other ground stations are answered, while the
check runs. The caller polls :attr:`BackgroundCheck.done` and reads the verdict from its own
thread; the worker only calls the validator and stores what it returned.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from flight.mission import MissionItem
from flight.mission_wire import ERROR

Validator = Callable[[int, tuple[MissionItem, ...]], tuple[int, str]]


class BackgroundCheck:
    """``validator(mission_type, items)`` in a daemon thread (a check still running when the
    program ends must not keep it alive). :attr:`result` is ``(MAV_MISSION_RESULT, reason)``
    once :attr:`done`; a validator that raises gives MAV_MISSION_ERROR with the exception as
    the reason (a refusal, not a dead vehicle)."""

    def __init__(self, validator: Validator, mission_type: int,
                 items: tuple[MissionItem, ...]) -> None:
        self.mission_type, self.items = mission_type, items
        self.started = time.monotonic()
        self.result: tuple[int, str] | None = None
        self._validator = validator
        self._thread = threading.Thread(target=self._run, name="mission-check", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            result = self._validator(self.mission_type, self.items)
        except Exception as e:  # noqa: BLE001 (any failure of the check refuses the list)
            result = (ERROR, f"mission check failed: {type(e).__name__}: {e}")
        self.result = result  # one assignment: the reader sees None or the whole verdict

    @property
    def done(self) -> bool:
        return self.result is not None

    def wait(self, timeout: float) -> bool:
        """Block up to ``timeout`` seconds for the verdict (tests, shutdown); done or not."""
        self._thread.join(timeout)
        return self.done
