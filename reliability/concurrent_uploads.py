"""The ``uploaders`` class of the hostile-peer campaign: two ground stations uploading to one
vehicle at once, their steps interleaved in an order drawn from the case's seed: behind the
same system and component ids on two ports (the issue's mixed mission), behind different
ids, and one of them uploading a fence or rally list meanwhile. A station that is refused
(MAV_MISSION_DENIED, busy) starts over, as a user would, up to :data:`RETRIES` times.

Afterwards the stored list of each type must be exactly one station's list or the old one,
never a mix; the last station told ACCEPTED for a type must be the one whose list is stored;
a station told ACCEPTED must have its list stored at that moment. Anything else is *invalid*
(noted ``mixed`` when the stored list is a mix). A transfer that neither ends nor is refused
within :data:`DEADLINE_S` is a *hang*."""

from __future__ import annotations

import random
import time
from dataclasses import dataclass, field
from pathlib import Path

from flight import mission as fm
from flight.mission_protocol import ACCEPTED, item_msg, mav
from reliability.links import survey, survey_scenario
from reliability.outcomes import Tally
from reliability.raw_gcs import RawGcs
from sim.px4.endpoint import Endpoint

RETRIES = 8
DEADLINE_S = 60.0
SIZES = (4, 8, 30)
PAIRINGS = ("same ids", "different ids", "same ids, one uploads a fence")


@dataclass(frozen=True)
class Case:
    pairing: str
    items: int
    seed: int

    @property
    def label(self) -> str:
        return f"{self.pairing}, {self.items} items, order {self.seed}"


def cases() -> list[Case]:
    return [Case(p, n, s) for p in PAIRINGS for n in SIZES for s in range(8)]


@dataclass
class Station:
    """One uploading station driven a step at a time."""

    gcs: RawGcs
    mission_type: int
    items: tuple[fm.MissionItem, ...]
    tries: int = 0
    results: list[int] = field(default_factory=list)
    accepted_stored: list[bool] = field(default_factory=list)
    running: bool = False

    @property
    def done(self) -> bool:
        return bool(self.results) and (self.results[-1] == ACCEPTED or self.tries > RETRIES)

    def step(self, server) -> None:
        """Start (again), or answer what the vehicle asked since the last step."""
        if not self.running and not self.done:
            self.tries += 1
            self.running = True
            self.gcs.send(mav.MAVLink_mission_count_message(1, 1, len(self.items),
                                                            self.mission_type))
            return
        for m in self.gcs.poll():
            name = m.get_type()
            if name in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and \
                    m.mission_type == self.mission_type and 0 <= m.seq < len(self.items):
                self.gcs.send(item_msg(self.items[m.seq], (1, 1)))
            elif name == "MISSION_ACK" and m.mission_type == self.mission_type and self.running:
                self.running = False
                self.results.append(m.type)
                if m.type == ACCEPTED:  # stored by the time the vehicle says so
                    self.accepted_stored.append(_same(server.items(self.mission_type),
                                                      self.items))


def _same(a, b) -> bool:
    return len(a) == len(b) and all(fm.same_on_wire(x, y, ignore_current=True)
                                    for x, y in zip(a, b, strict=True))


def _fence(scn, n: int) -> tuple[fm.MissionItem, ...]:
    """An inclusion polygon of ``n`` vertices (at least 3) around the survey area, as fence
    items."""
    import math

    from flight.geofence import Zone

    n = max(3, n)
    ring = tuple((250 + 240 * math.cos(2 * math.pi * k / n),
                  250 + 240 * math.sin(2 * math.pi * k / n)) for k in range(n))
    return fm.resequence(fm.zone_items([Zone(True, vertices=ring)], scn.world.to_geodetic),
                         fm.FENCE)


class ConcurrentUploadRunner:
    def __init__(self, tally: Tally, folder: Path) -> None:
        self.tally = tally
        self.scn = survey_scenario()

    def __call__(self, case: Case) -> None:
        rng = random.Random(case.seed)
        a_items = survey(self.scn, case.items, 20.0).items
        b_items = survey(self.scn, case.items, 30.0).items
        b_type = fm.MISSION
        if case.pairing.endswith("fence"):
            b_items, b_type = _fence(self.scn, case.items), fm.FENCE
        t0 = time.perf_counter()
        with Endpoint(self.scn) as ep:
            server = ep.autopilot.server
            old = {t: server.items(t) for t in (fm.MISSION, fm.FENCE)}
            b_ids = (255, 190) if case.pairing.startswith("same ids") else (251, 190)
            a = Station(RawGcs(ep.port, 255, 190), fm.MISSION, a_items)
            b = Station(RawGcs(ep.port, *b_ids), b_type, b_items)
            try:
                deadline = time.monotonic() + DEADLINE_S
                while not (a.done and b.done) and time.monotonic() < deadline:
                    s = rng.choice([x for x in (a, b) if not x.done])
                    s.step(server)
                    time.sleep(rng.choice((0.0, 0.0, 0.001, 0.003)))
                finished = a.done and b.done
                stored = {t: server.items(t) for t in (fm.MISSION, fm.FENCE)}
            finally:
                a.gcs.close()
                b.gcs.close()
            alive = ep.alive and ep.error is None
        seconds = time.perf_counter() - t0
        self.tally.notes["uploads refused while another ran"] += sum(
            r != ACCEPTED for s in (a, b) for r in s.results)
        problem = self._problem(a, b, old, stored)
        label = case.label.encode()
        if not alive:
            self.tally.add("crash", f"{case.label}: the endpoint died", label, seconds)
        elif problem:
            self.tally.add("invalid", f"{case.label}: {problem}", label, seconds)
        elif not finished:
            self.tally.add("hang", f"{case.label}: the uploads did not end in "
                           f"{DEADLINE_S:g} s", label, seconds)
        else:
            self.tally.add("clean", "", label, seconds)

    def _problem(self, a: Station, b: Station, old: dict, stored: dict) -> str:
        for t in (fm.MISSION, fm.FENCE):
            mine = [s for s in (a, b) if s.mission_type == t]
            allowed = [old[t]] + [s.items for s in mine]
            if not any(_same(stored[t], x) for x in allowed):
                self.tally.notes["mixed"] += 1
                return f"the stored {fm.MISSION_TYPE_NAMES[t]} is a mix or nobody's"
            told = [s for s in mine if ACCEPTED in s.results]
            if told and not any(_same(stored[t], s.items) for s in told):
                return f"a station was told ACCEPTED but its {fm.MISSION_TYPE_NAMES[t]} " \
                       "is not stored"
        for s in (a, b):
            if not all(s.accepted_stored):
                return "told ACCEPTED before its list was stored"
        return ""
