"""The companion computer on the simulated vehicle: :mod:`sim.companion`'s re-planner as a
MAVLink component (sysid 1, MAV_COMP_ID_ONBOARD_COMPUTER) of the endpoint.

The endpoint runs the simulation in lockstep, as fast as the machine allows: a companion on a
real socket would lag by any amount of simulated time. This one is stepped by the simulation
itself, every control cycle of the flight (:meth:`Onboard.step`), and looks at its own rate
in simulated time. It reads the vehicle's state in process (what GLOBAL_POSITION_INT says)
and its sensor: the ADSB_VEHICLE reports of the obstacles within ``sensor_range``
(:meth:`sim.traffic.Traffic.adsb`, packed and parsed like the endpoint's traffic stream).

What it does goes over MAVLink, as real packets from its own ids through the endpoint's
mission and command handling (and into the tlog, both ways):

* a new mission: MISSION_COUNT, MISSION_ITEM_INT for each MISSION_REQUEST_INT, the vehicle's
  MISSION_ACK (the vehicle checks it flight-true from where it is, :mod:`sim.px4.inflight`;
  a refusal makes the companion hold); then, when the vehicle was holding, MAV_CMD_MISSION_START
  at the upload's current item;
* a hold: MAV_CMD_DO_REPOSITION to the present position;
* each decision also as a STATUSTEXT (:func:`sim.companion.replan_text`), which replay reads.

Latency: the planner runs in a worker thread (the endpoint's loop never waits for it); the
simulation may not run ahead of it by more than the wall time it has taken (:meth:`limit`),
and the decision takes effect that much later in simulated time. While an upload is being
exchanged (a few packets; the vehicle's check in its own worker thread) the simulation waits:
the link to an onboard computer is a serial line, milliseconds.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from flight import mission as fm
from flight.mission_wire import statustext_msgs
from planner.scenario import Scenario
from sim.companion import Companion, Decision, Seen, replan_text
from sim.companion_flight import remaining_route, replanner_name

SYSTEM = 1
COMPONENT = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER
ADDRESS = ("onboard", COMPONENT)  # how the endpoint addresses its answers to the companion
AUTOPILOT = mavlink.MAV_COMP_ID_AUTOPILOT1
# wall seconds an upload may wait for the vehicle's MISSION_ACK (its check answers within the
# endpoint's CHECK_BUDGET_S, a lost packet is asked for again) before the companion gives up
# and holds: the simulation never waits on it for longer
UPLOAD_TIMEOUT_S = 5.0


class Onboard:
    """The companion of one endpoint (see the module docstring)."""

    def __init__(self, autopilot, companion: Companion) -> None:
        self.ap = autopilot
        self.c = companion
        self.mav = mavlink.MAVLink(None, srcSystem=SYSTEM, srcComponent=COMPONENT)
        self.outbox: list = []  # packed by the endpoint's pump, in order
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        self._items: tuple[fm.MissionItem, ...] = ()
        self._uploading = False
        self._upload_wall = 0.0
        self._resume = False
        self._worker: threading.Thread | None = None
        self._job: tuple[float, float] | None = None  # (autopilot t, wall) the planner began at
        self._error: BaseException | None = None
        self.packets = {"sent": 0, "received": 0}
        self._text_id = 0

    @property
    def replans(self) -> list[dict]:
        return self.c.replans

    # -- the simulation's side ----------------------------------------------------------
    @property
    def busy(self) -> bool:
        """Planning or uploading: the simulation is held to :meth:`limit`."""
        return self._job is not None or self._uploading or bool(self.outbox)

    def limit(self, wall: float) -> float:
        """How far (autopilot time) the simulation may run now."""
        if self._uploading and wall - self._upload_wall > UPLOAD_TIMEOUT_S:
            self._uploading = False  # no answer: the vehicle flies what it has; hold
            self.c.refused("no MISSION_ACK from the vehicle")
            s = self.ap.state
            self._hold((s.x, s.y, s.z))
        if self._uploading or self.outbox:
            return self.ap.t
        if self._job is not None:
            t0, w0 = self._job
            return t0 + (wall - w0)
        return math.inf

    def step(self, flight) -> None:
        """One control cycle of ``flight`` (called by it): take what was decided once its
        latency has passed, look when it is time."""
        if self._error is not None:
            err, self._error = self._error, None
            raise err
        if self.busy or flight.moving is None:
            return
        c = self.c
        t = flight.state.t + flight.moving.t_offset
        d = c.ready(t, flight.state)
        if d is not None:
            self._carry_out(d)
            return
        if not c.due(t):
            return
        s = flight.state
        acting = self.ap.activity == "mission" or (
            c.holding and self.ap.activity in ("reposition", "hold"))
        if s.on_ground or not acting:
            c.look(t, s, [], [])
            return
        seen = self._sensed(t, s)
        why = c.look(t, s, remaining_route(flight), seen)
        if why is None:
            return
        home_alt = self.ap.home[2]
        if c.braking(t, s, seen) and self.ap.activity == "mission":
            self._hold((s.x, s.y, s.z))  # stop while planning: sent before the planner runs
        self._job = (self.ap.t, time.monotonic())

        def plan() -> None:
            try:
                c.decide(t, s, seen, why, home_alt)
            except BaseException as e:  # surfaced in the simulation's thread
                self._error = e
                c.pending = Decision(t, "hold", (s.x, s.y, s.z))
            finally:
                self._job = None

        self._worker = threading.Thread(target=plan, name="companion-planner", daemon=True)
        self._worker.start()

    def _sensed(self, t: float, s) -> list[Seen]:
        """The ADSB_VEHICLE reports within the sensor's range, as the companion reads them."""
        tr = self.ap.traffic
        near = set(tr.sensed((s.x, s.y, s.z), t))
        out = []
        by_icao = {ob.icao: k for k, ob in enumerate(tr.moving)}
        for k, m in enumerate(tr.adsb(t)):
            if k not in near:
                continue
            rx = self._parser.decode(bytearray(m.pack(self.mav)))
            self.mav.seq = (self.mav.seq - 1) % 256  # parsed, not sent
            out.append(_seen(by_icao[rx.ICAO_address], t, rx, tr.geo))
        return out

    # -- MAVLink out ----------------------------------------------------------------------
    def _carry_out(self, d: Decision) -> None:
        self._text_id = self._text_id % 65535 + 1
        self.outbox.extend(statustext_msgs(replan_text(self.c.replans[-1]),
                                           mavlink.MAV_SEVERITY_INFO, self._text_id))
        if d.action == "mission":
            self._items = d.items
            self._uploading = True
            self._upload_wall = time.monotonic()
            self._resume = self.ap.activity != "mission"
            self.outbox.append(mavlink.MAVLink_mission_count_message(
                SYSTEM, AUTOPILOT, len(d.items), fm.MISSION))
        elif self.ap.activity not in ("reposition", "hold"):  # not already holding
            self._hold(d.here)

    def _hold(self, here) -> None:
        lat, lon, alt = self.ap.geo.geodetic(*here)
        self.outbox.append(mavlink.MAVLink_command_int_message(
            SYSTEM, AUTOPILOT, mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_CMD_DO_REPOSITION, 0, 0,
            -1.0, float(mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE), 0.0, math.nan,
            round(lat * 1e7), round(lon * 1e7), float(alt)))

    def take_outbox(self) -> list:
        """The messages to hand to the vehicle now (the endpoint packs and logs them)."""
        out, self.outbox = self.outbox, []
        self.packets["sent"] += len(out)
        return out

    # -- MAVLink in -----------------------------------------------------------------------
    def receive(self, buf: bytes) -> None:
        """A packet the vehicle addressed to the companion."""
        m = self._parser.decode(bytearray(buf))
        self.packets["received"] += 1
        name = m.get_type()
        if name in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and self._uploading:
            if 0 <= m.seq < len(self._items):
                it = self._items[m.seq]
                self.outbox.append(mavlink.MAVLink_mission_item_int_message(
                    SYSTEM, AUTOPILOT, it.seq, it.frame, it.command, it.current,
                    it.autocontinue, it.param1, it.param2, it.param3, it.param4, it.x, it.y,
                    it.z, fm.MISSION))
        elif name == "MISSION_ACK" and self._uploading:
            self._uploading = False
            if m.type != mavlink.MAV_MISSION_ACCEPTED:
                self.c.refused(f"MISSION_ACK {m.type}")
                s = self.ap.state
                self._hold((s.x, s.y, s.z))
            elif self._resume:
                first = next((it.seq for it in self._items if it.current == 1), 0)
                self.outbox.append(mavlink.MAVLink_command_long_message(
                    SYSTEM, AUTOPILOT, mavlink.MAV_CMD_MISSION_START, 0, float(first),
                    float(first), 0, 0, 0, 0, 0))


def _seen(index: int, t: float, m, geo) -> Seen:
    """A :class:`sim.companion.Seen` of an ADSB_VEHICLE report received at ``t``."""
    x, y, z = geo.enu(m.lat / 1e7, m.lon / 1e7, m.altitude / 1000.0)
    hdg = math.radians(m.heading / 100.0)
    v = m.hor_velocity / 100.0
    return Seen(index, t, np.array([x, y, z]),
                np.array([v * math.sin(hdg), v * math.cos(hdg), m.ver_velocity / 100.0]))



def onboard_for(autopilot, scenario: Scenario, replan: str | None) -> Onboard | None:
    """The companion of a vehicle flying ``scenario`` with re-planner ``replan`` (default:
    the scenario's), or None (no moving obstacles, or "none")."""
    name = replanner_name(scenario, replan)
    if name == "none" or autopilot.traffic is None:
        return None
    return Onboard(autopilot, Companion(scenario, name))


def pump(endpoint, wall: float) -> None:
    """Hand the companion's messages to the vehicle, as the endpoint handles a client's
    (logged; answers addressed to :data:`ADDRESS` come back through ``Onboard.receive``),
    until it has nothing more to say."""
    ob, ap = endpoint.onboard, endpoint.autopilot
    for _ in range(1000):  # an upload is a few hundred packets at most
        msgs = ob.take_outbox()
        if not msgs:
            return
        for m in msgs:
            buf = m.pack(ob.mav)
            ob.mav.seq = (ob.mav.seq + 1) % 256
            endpoint._record(buf)
            rx = ob._parser.decode(bytearray(buf))  # the packet as the vehicle reads it
            if rx.get_type() == "STATUSTEXT":  # what it says of itself: logged
                continue
            if rx.get_type().startswith("MISSION_"):
                with ap.server.heard_from(ADDRESS):
                    out = ap.handle_mission(rx, wall)
            else:
                out = endpoint.commands.handle(rx)
            if out:
                endpoint._send(out, ADDRESS)
