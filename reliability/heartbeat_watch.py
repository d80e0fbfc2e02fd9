"""A ground station that only watches the vehicle's heartbeats, in a thread: it heartbeats at
1 Hz itself (as QGroundControl does, so the vehicle keeps it as a client) and keeps the wall
time of every vehicle HEARTBEAT. :attr:`HeartbeatWatch.longest_gap` is the longest silence
between :meth:`HeartbeatWatch.mark` and the end of the watch, the figure that shows whether
anything stopped the vehicle's loop (a ground station drops a vehicle after about 3 s)."""

from __future__ import annotations

import threading
import time

from flight.mission_protocol import connect, mav

# The longest silence before the campaign counts a hang: what a ground station waits for a
# heartbeat before it calls the link lost (MAVSDK: 3 s). The vehicle beats at 4 Hz, so a
# loaded machine's delays stay far below it; a loop stopped by a mission's check (9.6 s for
# 9 999 items before issue 15) does not.
GAP_LIMIT_S = 3.0


class HeartbeatWatch:
    """``with HeartbeatWatch(url) as w: ...; w.longest_gap`` (see the module docstring)."""

    def __init__(self, url: str, sysid: int = 210) -> None:
        self.conn, self.target = connect(url, timeout_s=10, source_system=sysid)
        self.beats: list[float] = []
        self._from = time.monotonic()
        self._end: float | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="heartbeat-watch", daemon=True)

    def __enter__(self) -> HeartbeatWatch:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def mark(self) -> None:
        """Measure from now on."""
        self._from = time.monotonic()

    def stop(self) -> None:
        if self._end is None:
            self._end = time.monotonic()
            self._stop.set()
            self._thread.join(5.0)
            self.conn.close()

    @property
    def longest_gap(self) -> float:
        """The longest time without a vehicle HEARTBEAT since :meth:`mark` (to the end of the
        watch, or now)."""
        end = self._end if self._end is not None else time.monotonic()
        times = [self._from] + [t for t in self.beats if self._from < t < end] + [end]
        return max(b - a for a, b in zip(times, times[1:], strict=False))

    def _run(self) -> None:
        next_beat = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_beat:
                self.conn.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                             mav.MAV_STATE_ACTIVE)
                next_beat = now + 1.0
            m = self.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.05)
            if m is not None and (m.get_srcSystem(), m.get_srcComponent()) == self.target:
                self.beats.append(time.monotonic())
