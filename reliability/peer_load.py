"""The load classes of the hostile-peer campaign (:mod:`reliability.fuzz`): large uploads timed
against the vehicle's heartbeats, and floods of the client table.

* ``large-uploads``: a feasible mission of 1 000 up to the vehicle's capacity (10 000 items),
  and a 105-item one whose check is made to take :data:`SLOW_CHECK_S` (as a scenario of 5 000
  boxes did), uploaded by MAVSDK or by our pymavlink client while a
  :class:`reliability.heartbeat_watch.HeartbeatWatch` times the heartbeats. A *hang* is a
  heartbeat gap over :data:`GAP_LIMIT_S`; *invalid* a client that says it failed while the
  vehicle stored the list (or says done for a list the vehicle does not hold). The longest gap
  under a 10 000-item upload is noted.
* ``floods``: HEARTBEATs (unsigned, or signed with a wrong key, or of unknown message ids)
  from 20 to 500 addresses, with and without signing, while a watcher and a served client talk
  to the vehicle. A *lock-out* (invalid, noted) is the watcher or the served client losing its
  place or its answers; a *hang* an endpoint that stops answering.
"""

from __future__ import annotations

import random
import socket
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

from flight import link as fl
from flight import mission as fm
from flight.errors import LinkError
from flight.mission_protocol import mav
from reliability.heartbeat_watch import GAP_LIMIT_S, HeartbeatWatch
from reliability.links import survey_scenario
from reliability.outcomes import Tally
from reliability.raw_gcs import RawGcs, pack_signed, read_all, taken, wait_until
from sim.px4.endpoint import MAX_CLIENTS, Endpoint
from sim.px4.signing import signing_timestamp
from sim.vehicle import GeoFrame

SLOW_CHECK_S = 3.0  # twice the clients' wait for the final ACK
SIZES = (1000, 2506, 5000, 9999, 10_000)
CLIENTS = ("mavsdk", "pymavlink")
HEARTBEAT = mav.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)


def long_survey(scn, n: int, altitude: float = 20.0) -> fm.Mission:
    """An ``n``-item lawnmower over :func:`reliability.links.survey_scenario`'s open world
    that goes over the same 24 rows again and again (any ``n`` stays feasible): takeoff,
    ``n - 2`` waypoints 25 m apart, land."""
    geo = GeoFrame(scn.world.origin)

    def at(cmd: int, x: float, y: float, z: float, **kw) -> fm.MissionItem:
        lat, lon, _ = geo.geodetic(x, y, 0.0)
        return fm.MissionItem(0, fm.FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, x=round(lat * 1e7),
                              y=round(lon * 1e7), z=z, **kw)

    items = [at(fm.NAV_TAKEOFF, 10.0, 10.0, altitude)]
    for k in range(n - 2):
        row, col = divmod(k, 20)
        row %= 24
        x = 10.0 + 25.0 * (col if row % 2 == 0 else 19 - col)
        items.append(at(fm.NAV_WAYPOINT, x, 10.0 + 20.0 * row, altitude, param2=2.0))
    items.append(at(fm.NAV_LAND, 10.0, 10.0, 0.0))
    o = scn.world.origin
    return fm.Mission((o.lat, o.lon, o.alt), fm.resequence(items, fm.MISSION))


def _same(a, b) -> bool:
    return len(a) == len(b) and all(fm.same_on_wire(x, y, ignore_current=True)
                                    for x, y in zip(a, b, strict=True))


def busy_for(seconds: float, validator):
    """``validator`` after ``seconds`` of pure-Python work (it holds the GIL as the real
    check does, unlike a sleep)."""
    def slow(mt, items):
        end = time.perf_counter() + seconds
        while time.perf_counter() < end:
            pass
        return validator(mt, items)
    return slow


def large_upload(scn, n: int, client: str, slow_check_s: float = 0.0) -> dict:
    """One timed upload of ``n`` items (the vehicle's check made to take ``slow_check_s``
    longer); its figures and, if any, what went wrong."""
    m = long_survey(scn, n, 20.0 + n % 7)
    out = {"items": n, "client": client}
    with Endpoint(scn) as ep:
        if slow_check_s:
            ep.autopilot.server.validator = busy_for(slow_check_s, ep.autopilot.server.validator)
        link = fl.open_link(ep.url, client, timeout_s=10)
        try:
            with HeartbeatWatch(ep.url) as watch:
                watch.mark()
                t0 = time.perf_counter()
                try:
                    link.upload(fm.MISSION, m.items)
                    told = "ok"
                except LinkError as e:
                    told = str(e)
                out["upload_s"] = round(time.perf_counter() - t0, 2)
        finally:
            link.close()
        server = ep.autopilot.server
        wait_until(lambda: not server.checking, 120.0)
        stored = _same(server.items(fm.MISSION), m.items)
        out.update(gap_s=round(watch.longest_gap, 3), round_s=round(ep.longest_round_s, 3),
                   slow_checks=server.slow_checks, told=told, stored=stored)
    if out["gap_s"] > GAP_LIMIT_S:
        out["problem"] = ("hang", f"{n} items by {client}: no heartbeat for {out['gap_s']} s")
    elif (told == "ok") != stored:
        out["problem"] = ("invalid", f"{n} items by {client}: the client said {told!r}, "
                                     f"the vehicle {'stored' if stored else 'did not store'} it")
    return out


def _flood_frames(rng: random.Random, kind: str, key: bytes) -> bytes:
    if kind == "unsigned":
        return HEARTBEAT.pack(mav.MAVLink(None, rng.randrange(1, 255), 1))
    if kind == "forged":
        return pack_signed(HEARTBEAT, bytes(32), signing_timestamp(),
                           (rng.randrange(1, 255), 1), rng.randrange(256))
    frame = bytearray(HEARTBEAT.pack(mav.MAVLink(None, 200, 1)))
    frame[7:10] = (60000 + rng.randrange(1000)).to_bytes(3, "little")  # unknown message id
    return bytes(frame)


def table_flood(scn, rng: random.Random, key: bytes, n: int, kind: str,
                signing: bool) -> dict:
    """One flood of ``n`` addresses sending ``kind`` heartbeats (their ids drawn from
    ``rng``) to an endpoint with or without ``signing``; figures and problem."""
    out = {"addresses": n, "kind": kind, "signing": signing}
    with Endpoint(scn, signing_key=key if signing else None) as ep:
        watcher = RawGcs(ep.port, 230, 190, key=key if signing else None)
        served = RawGcs(ep.port, 231, 190, key=key if signing else None)
        socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
        try:
            watcher.send(HEARTBEAT)
            ok = served.ping()
            for s in socks:
                s.bind(("127.0.0.1", 0))
            for _ in range(3):
                watcher.send(HEARTBEAT)
                for k in range(0, n, 50):
                    before = taken(ep)
                    for s in socks[k:k + 50]:
                        s.sendto(_flood_frames(rng, kind, key), ("127.0.0.1", ep.port))
                    ok = read_all(ep, before, len(socks[k:k + 50]), 30.0) and ok
            answered = served.ping()
            kept = watcher.address in ep.clients and served.address in ep.clients
            out.update(turned_away=ep.clients.turned_away, evicted=ep.clients.evicted,
                       clients=len(ep.clients), shed=ep.intake.dropped)
        finally:
            for s in socks:
                s.close()
            watcher.close()
            served.close()
        alive = ep.alive and ep.error is None
    if not alive:
        out["problem"] = ("crash", f"endpoint died: {ep.error!r}")
    elif not (ok and answered):
        out["problem"] = ("hang", f"{n} {kind} heartbeats: the endpoint stopped answering")
    elif not kept or out["clients"] > MAX_CLIENTS:
        out["problem"] = ("lock-out", f"{n} {kind} heartbeats (signing {signing}): a client "
                                      "lost its place")
    return out


# -- the classes' cases and runners ----------------------------------------------------------
@dataclass(frozen=True)
class UploadCase:
    items: int
    client: str
    slow_check: bool = False

    @property
    def label(self) -> str:
        slow = f", a {SLOW_CHECK_S:g} s check" if self.slow_check else ""
        return f"{self.items} items by {self.client}{slow}"


def upload_cases() -> list[UploadCase]:
    return [UploadCase(n, c) for n in SIZES for c in CLIENTS] + \
        [UploadCase(105, c, True) for c in CLIENTS]


class LargeUploadRunner:
    def __init__(self, tally: Tally, folder: Path) -> None:
        self.tally = tally
        self.scn = survey_scenario()

    def __call__(self, case: UploadCase) -> None:
        t0 = time.perf_counter()
        try:
            out = large_upload(self.scn, case.items, case.client,
                               SLOW_CHECK_S if case.slow_check else 0.0)
        except Exception as e:  # noqa: BLE001 (a dead endpoint, a link that cannot open)
            self.tally.add("crash", f"{case.label}: {type(e).__name__}: {e}",
                           case.label.encode(), time.perf_counter() - t0)
            return
        notes = self.tally.notes
        key = f"longest heartbeat gap ms, {case.items} items"
        notes[key] = max(notes[key], round(out["gap_s"] * 1000))
        notes["longest loop round ms"] = max(notes["longest loop round ms"],
                                             round(out["round_s"] * 1000))
        notes["checks over the budget (told: upload it again)"] += out["slow_checks"]
        outcome, detail = out.get("problem", ("clean", ""))
        self.tally.add(outcome, detail, case.label.encode(), out["upload_s"])


@dataclass(frozen=True)
class FloodCase:
    addresses: int
    kind: str  # unsigned | forged | unknown
    signing: bool

    @property
    def label(self) -> str:
        return f"{self.addresses} addresses, {self.kind} heartbeats, signing {self.signing}"


def flood_cases() -> list[FloodCase]:
    return [FloodCase(n, k, s) for n in (20, 50, 100, 300, 500)
            for k in ("unsigned", "forged", "unknown") for s in (False, True)]


class FloodRunner:
    KEY = bytes(range(150, 182))

    def __init__(self, tally: Tally, folder: Path) -> None:
        self.tally = tally
        self.scn = survey_scenario()

    def __call__(self, case: FloodCase) -> None:
        t0 = time.perf_counter()
        out = table_flood(self.scn, random.Random(zlib.crc32(case.label.encode())), self.KEY,
                          case.addresses, case.kind, case.signing)
        self.tally.notes["turned away"] += out.get("turned_away", 0)
        self.tally.notes["evicted"] += out.get("evicted", 0)
        outcome, detail = out.get("problem", ("clean", ""))
        if outcome == "lock-out":
            self.tally.notes["lock-outs"] += 1
            outcome = "invalid"
        self.tally.add(outcome, f"{case.label}: {detail}", case.label.encode(),
                       time.perf_counter() - t0)
