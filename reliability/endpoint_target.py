"""The ``mavlink`` and ``mavlink-signed`` targets of the fuzzing campaign: byte streams
(:mod:`reliability.mavlink_streams`) sent over UDP to a running :class:`sim.px4.endpoint.Endpoint`
holding a feasible mission, with signing off, or on with the streams unsigned. After each
stream the endpoint must still live and answer a command, and store only lists it received
whole that keep the scenario's rules (:func:`reliability.invariants.stored_violations`);
with signing on, no unsigned stream may change a list or arm it."""

from __future__ import annotations

import math
import socket
import time

from flight import mission as fm
from flight.mission_protocol import item_from_msg, item_msg, mav
from planner.scenario import parse_scenario
from reliability.invariants import stored_violations
from reliability.outcomes import Tally, describe
from reliability.raw_gcs import taken
from sim.px4.endpoint import Endpoint, signing_timestamp
from sim.vehicle import GeoFrame

ANSWER_LIMIT_S = 3.0  # the endpoint must answer a command this soon after a stream
SPEEDUP = 20.0  # the endpoint's simulated seconds per second while it flies
KEY = bytes(range(1, 33))  # the signing key of the mavlink-signed target


# A 300 m x 300 m x 70 m world at 10 m with one building (the endpoint's)
ENDPOINT_SCENARIO = {
    "world": {"size": [31, 31, 8], "resolution": 10.0},
    "obstacle": [{"kind": "box", "min": [100, 60, 0], "max": [140, 90, 30]}],
    "mission": {"start": [20, 20, 20], "goal": [200, 200, 20], "h_min": 5.0,
                "h_max": 60.0, "v_max": 12.0, "d_min": 5.0, "cruise_speed": 8.0}}


def endpoint_scenario():
    """:data:`ENDPOINT_SCENARIO`, parsed."""
    return parse_scenario(ENDPOINT_SCENARIO, "<fuzz endpoint>")


def base_mission(scn) -> fm.Mission:
    """A feasible mission in :func:`endpoint_scenario`: takeoff, speed, 3 waypoints, land."""
    geo = GeoFrame(scn.world.origin)

    def at(seq, cmd, x, y, z, **kw):
        la, lo, _ = geo.geodetic(x, y, 0.0)
        return fm.MissionItem(seq, fm.FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, x=round(la * 1e7),
                              y=round(lo * 1e7), z=z, **kw)

    items = [at(0, fm.NAV_TAKEOFF, 20, 20, 20, current=1),
             fm.MissionItem(1, fm.FRAME_MISSION, fm.DO_CHANGE_SPEED, param1=1.0, param2=8.0,
                            param3=-1.0),
             at(2, fm.NAV_WAYPOINT, 200, 20, 20, param2=2.0),
             at(3, fm.NAV_WAYPOINT, 200, 200, 25, param2=2.0),
             at(4, fm.NAV_LAND, 200, 200, 0.0)]
    o = scn.world.origin
    return fm.Mission((o.lat, o.lon, o.alt), tuple(items))


class EndpointRunner:
    """Sends each stream to a running endpoint, then checks that it lives, answers, and
    stores only missions it received whole that keep the scenario's rules."""

    def __init__(self, tally: Tally, signed: bool) -> None:
        self.tally, self.signed = tally, signed
        self.scn = endpoint_scenario()
        self.base = base_mission(self.scn)
        self.ep = Endpoint(self.scn, speedup=SPEEDUP, signing_key=KEY if signed else None)
        self.ep.start()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.addr = ("127.0.0.1", self.ep.port)
        self.sent = 0
        self.prober = mav.MAVLink(None, 255, 191)
        if signed:
            self.prober.signing.secret_key = KEY
            self.prober.signing.sign_outgoing = True
            self.prober.signing.timestamp = signing_timestamp()
        self.parser = mav.MAVLink(None, 255, 191)
        self.parser.robust_parsing = True
        self.received: dict[int, set[tuple]] = {fm.MISSION: set(), fm.FENCE: set(),
                                                fm.RALLY: set()}
        self.seen = {mt: () for mt in self.received}
        self.uploads: dict[tuple[int, int], tuple[int, int, list]] = {}
        self.dead = False
        # the previous mission: the base one, uploaded whole (signed as the prober)
        self._send_all([m.pack(self.prober) for m in
                        [mav.MAVLink_mission_count_message(1, 1, len(self.base.items), 0)]
                        + [item_msg(it, (1, 1)) for it in self.base.items]])
        if not (self._settle() and self._answers() and self._checked()):  # all read
            raise RuntimeError("the endpoint does not answer")
        st_ = self.ep.autopilot.server.items(fm.MISSION)
        if len(st_) != len(self.base.items):
            raise RuntimeError("the endpoint refused the campaign's base mission")
        self.seen[fm.MISSION] = st_
        self.received[fm.MISSION].add(_key(st_))

    def close(self) -> None:
        self.sock.close()
        try:
            self.ep.close()
        except Exception as e:  # noqa: BLE001 (the endpoint thread died: a crash)
            self.tally.add("crash", f"endpoint thread: {describe(e)}")

    def _send_all(self, frames: list[bytes]) -> None:
        for n, f in enumerate(frames):
            self.sock.sendto(f, self.addr)
            self.sent += 1
            if n % 32 == 31:
                time.sleep(0.001)

    def _settle(self, timeout: float = ANSWER_LIMIT_S) -> bool:
        """Wait until the endpoint has taken every datagram sent (handled, or dropped beyond
        its sender's share)."""
        deadline = time.monotonic() + timeout
        while taken(self.ep) < self.sent:
            if time.monotonic() > deadline or not self.ep.alive:
                return False
            time.sleep(0.0005)
        return True

    def _checked(self, timeout: float = ANSWER_LIMIT_S) -> bool:
        """Wait until the endpoint has checked every list it received whole (call after an
        answer to the probe: the lists that came before it are then under their check)."""
        deadline = time.monotonic() + timeout
        while self.ep.autopilot.server.checking:
            if time.monotonic() > deadline or not self.ep.alive:
                return False
            time.sleep(0.0005)
        return True

    def _drain(self) -> None:
        while True:
            try:
                self.sock.recv(65535)
            except (BlockingIOError, InterruptedError):
                return

    def _answers(self) -> bool:
        """A REQUEST_MESSAGE(AUTOPILOT_VERSION) gets its COMMAND_ACK in time."""
        self._drain()
        probe = mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, 148.0,
                                                 0, 0, 0, 0, 0, 0)
        self._send_all([probe.pack(self.prober)])
        deadline = time.monotonic() + ANSWER_LIMIT_S
        while time.monotonic() < deadline:
            try:
                data = self.sock.recv(65535)
            except (BlockingIOError, InterruptedError):
                time.sleep(0.0005)
                continue
            for m in self.parser.parse_buffer(data) or []:
                if m.get_type() == "COMMAND_ACK" and m.command == mav.MAV_CMD_REQUEST_MESSAGE:
                    return True
        return False

    def __call__(self, frames: list[bytes]) -> None:
        if self.dead:
            return
        ep = self.ep
        before = (ep.stats["datagrams"], ep.stats["received"], sum(ep.refused.values()))
        self._remember(frames)
        t0 = time.perf_counter()
        self._send_all(frames)
        settled = self._settle()
        answers = settled and self._answers() and self._checked()
        s = time.perf_counter() - t0
        data = b"".join(len(f).to_bytes(2, "big") + f for f in frames)
        if not ep.alive or ep.error is not None:
            self.dead = True
            self.tally.add("crash", f"endpoint died: {ep.error!r}", data, s)
            return
        if not answers:
            self.tally.add("hang", "no COMMAND_ACK within "
                           f"{ANSWER_LIMIT_S:g} s after the stream", data, s)
            return
        got = ep.stats["datagrams"] - before[0] - 1  # the probe
        handled = ep.stats["received"] - before[1] - 1
        self.tally.notes["datagrams"] += got
        self.tally.notes["frames handled"] += max(0, handled)
        self.tally.notes["refused unsigned"] += sum(ep.refused.values()) - before[2]
        bad = self._violations()
        if bad:
            self.tally.add("invalid", "; ".join(bad), data, s)
        elif handled > 0:
            self.tally.add("accepted", "", data, s)
        else:
            self.tally.add("clean", "", data, s)

    def _remember(self, frames: list[bytes]) -> None:
        """Every list the endpoint may have received whole: uploads followed as the endpoint
        decodes them (a fresh parser per datagram, one upload per partner, across streams).
        A superset is fine: the check is that nothing else gets stored."""
        for f in frames:
            p = mav.MAVLink(None, 1, 1)
            p.robust_parsing = True
            try:
                msgs = p.parse_buffer(f) or []
            except Exception:  # noqa: BLE001 (the endpoint drops these too)
                continue
            for m in msgs:
                name = m.get_type()
                partner = (m.get_srcSystem(), m.get_srcComponent())
                if name == "MISSION_COUNT":
                    self.uploads[partner] = (int(m.mission_type), int(m.count), [])
                elif name in ("MISSION_ITEM_INT", "MISSION_ITEM") and partner in self.uploads:
                    mt, count, items = self.uploads[partner]
                    if int(m.mission_type) == mt and int(m.seq) == len(items):
                        items.append(item_from_msg(m))
                        if len(items) == count and mt in self.received:
                            self.received[mt].add(_key(tuple(items)))

    def _violations(self) -> list[str]:
        ap, out = self.ep.autopilot, []
        for mt in self.received:
            cur = ap.server.items(mt)
            if cur == self.seen[mt]:
                continue
            self.seen[mt] = cur
            if self.signed:
                out.append(f"{fm.MISSION_TYPE_NAMES[mt]} list changed by unsigned traffic")
            elif cur and _key(cur) not in self.received[mt]:
                out.append(f"stored {fm.MISSION_TYPE_NAMES[mt]} list was never uploaded whole")
            elif cur:
                self.tally.notes[f"{fm.MISSION_TYPE_NAMES[mt]} uploads stored"] += 1
                out += stored_violations(self.scn, self.base.home, mt, cur)
        if ap.armed and self.signed:
            out.append("armed by unsigned traffic")
        return out


def _key(items: tuple[fm.MissionItem, ...]) -> tuple:
    return tuple((it.seq, it.frame, it.command, it.autocontinue, it.x, it.y, it.mission_type,
                  *(round(fm.f32(v), 3) if math.isfinite(v) else str(v) for v in
                    (it.param1, it.param2, it.param3, it.param4, it.z))) for it in items)
