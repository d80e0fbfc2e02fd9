"""Whether an iteration's ants walk on one core or on all: whichever has walked faster.

A parallel walk pays a fixed cost each iteration (waking numba's workers and waiting for the
slowest): tens of microseconds on an idle machine, milliseconds when other processes hold the
cores, since every worker must get a time slice before the iteration ends. With little work
per iteration (paper_3d: 80 ants of ~30 steps, 2 ms on one core) that cost exceeds what the
second core saves. So the colony measures both: it keeps the seconds per ant step of each
mode (an exponential mean), walks with the faster one and tries the other after ``EXPLORE``
iterations, so a change of load or of the walks' length is seen; each try that confirms the
faster mode doubles the wait (up to ``EXPLORE_MAX``), since on a loaded machine one parallel
try of a short iteration costs as much as several serial iterations. The choice
changes timing only: every ant draws from its own stream, so the answer is the same either
way (:mod:`planner.ants`).
"""

from __future__ import annotations

EXPLORE = 16  # iterations before the first try of the slower mode
EXPLORE_MAX = 128  # the longest wait between two tries
KEEP = 0.5  # weight of the past in the exponential mean (a few tries follow a new load)


class CoreChooser:
    """Chooses serial or parallel walks for a colony allowed ``threads`` workers."""

    def __init__(self, threads: int) -> None:
        self.threads = threads
        self.cost: dict[bool, float | None] = {False: None, True: None}  # s per step
        self.count = 0
        self.wait, self.next_try = EXPLORE, EXPLORE  # iterations between tries; the next one
        self.used = {False: 0, True: 0}  # iterations walked in each mode
        self.seconds = {False: 0.0, True: 0.0}  # and their walk time

    def parallel(self) -> bool:
        """Whether the next iteration walks in parallel."""
        if self.threads == 1:
            return False
        serial, par = self.cost[False], self.cost[True]
        if serial is None or par is None:  # measure each mode once first
            return serial is not None
        faster = par < serial
        return not faster if self.count == self.next_try else faster

    def record(self, parallel: bool, seconds: float, steps: int) -> None:
        """One iteration walked: its wall time and its ant steps."""
        tried = self.count == self.next_try
        before = self._faster()
        self.count += 1
        self.used[parallel] += 1
        self.seconds[parallel] += seconds
        if steps > 0:
            per = seconds / steps
            old = self.cost[parallel]
            self.cost[parallel] = per if old is None else KEEP * old + (1.0 - KEEP) * per
        if tried:
            same = before is not None and self._faster() == before
            self.wait = min(EXPLORE_MAX, 2 * self.wait) if same else EXPLORE
            self.next_try += self.wait

    def _faster(self) -> bool | None:
        serial, par = self.cost[False], self.cost[True]
        return None if serial is None or par is None else par < serial
