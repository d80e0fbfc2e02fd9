"""A PX4-like autopilot around the simulator, without I/O: arming, flight modes, the stored
mission, fence and rally lists, and the flights that modes and commands start.

:class:`Autopilot` is what :mod:`sim.px4.endpoint` plays to ground stations. Uploads go through
:class:`flight.mission_protocol.MissionServer` with the feasibility validator of
:mod:`flight.feasibility` against the scenario (atomic: a rejected upload keeps the old
list). The vehicle is flown by :class:`sim.flight.Flight`:

* AUTO.MISSION while armed flies the stored mission. From the ground this is a fresh
  simulation at the mission's takeoff point, so a mission flies bit for bit as
  ``uavtp fly --link none`` flies it; in the air it resumes at the current item, with the
  navigator's DO_JUMP counters as they were.
* In the air, PX4's behaviour: a mission uploaded while one is flown goes on at the upload's
  current item, or the present index clamped to the new count, from where the vehicle is
  (:mod:`sim.px4.inflight`). Before such an upload is accepted, and before a
  MISSION_SET_CURRENT, a DO_REPOSITION, a commanded RTL or a switch to AUTO.MISSION, the
  flight that would follow is predicted from the vehicle's present position and state and
  checked (:func:`flight.feasibility.check`); one that would break a constraint is refused
  (MISSION_ACK MAV_MISSION_DENIED keeping the old mission, COMMAND_ACK MAV_RESULT_DENIED)
  with a STATUSTEXT naming the item and the reason. Uploads are checked with the stored fence
  and rally points (and a fence with the stored mission).
* AUTO.TAKEOFF / NAV_TAKEOFF climbs where the vehicle stands, then holds (AUTO.LOITER).
* AUTO.LOITER holds (a multirotor hovers, a fixed-wing circles); AUTO.LAND lands where the
  vehicle is; AUTO.RTL returns home (and lands, multirotor); DO_REPOSITION
  flies to a point and holds there.

Home is where the vehicle arms, or where DO_SET_HOME puts it (:mod:`sim.px4.home`): the frame
relative altitudes count from and where a return to launch goes. The wind is the scenario's
unless one is given. A fixed-wing cannot take off from the ground in the simulator: it
starts in the air at the takeoff altitude, as in ``uavtp fly``. The vehicle disarms by
itself after landing (PX4's COM_DISARM_LAND).
Each in-flight monitor breach is a STATUSTEXT warning; the report of the last mission flown
is :meth:`Autopilot.report`.

(Longer than our modules usually are: the autopilot is one state machine, its modes, arming,
stored lists and the flights they start, whose transitions read best side by side.)
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import replace

from pymavlink.dialects.v20 import common as mavlink

from flight import mission as fm
from flight import px4_params
from flight.feasibility import StartState, validator
from flight.home import home_at, launch_xy
from flight.mission_protocol import MissionServer, mavutil, statustext_msgs
from flight.mission_rules import flies_somewhere
from flight.sequence import Sequencer
from planner.scenario import Scenario
from planner.wind import Wind
from sim.fixed_wing import AIRSPEED_MAX, AIRSPEED_MIN
from sim.flight import Flight, FlightReport, make_vehicle, standing_height, start_pose
from sim.monitor import CRASH_KINDS
from sim.px4 import inflight, modes
from sim.px4.actuators import Actuators
from sim.px4.home import VehicleHome
from sim.px4.setpoints import Inputs
from sim.traffic import traffic_of
from sim.vehicle import GeoFrame, State, Vec3, terrain_of

# PX4 custom modes (PX4 src/modules/commander/px4_custom_mode.h, named by pymavlink's mavutil):
# custom_mode = main << 16 | sub << 24; the AUTO sub modes, and the steered modes of
# sim.px4.modes (main modes, and AUTO.FOLLOW_TARGET)
AUTO_SUB = {"AUTO.TAKEOFF": mavutil.PX4_CUSTOM_SUB_MODE_AUTO_TAKEOFF,
            "AUTO.LOITER": mavutil.PX4_CUSTOM_SUB_MODE_AUTO_LOITER,
            "AUTO.MISSION": mavutil.PX4_CUSTOM_SUB_MODE_AUTO_MISSION,
            "AUTO.RTL": mavutil.PX4_CUSTOM_SUB_MODE_AUTO_RTL,
            "AUTO.LAND": mavutil.PX4_CUSTOM_SUB_MODE_AUTO_LAND,
            modes.FOLLOW: mavutil.PX4_CUSTOM_SUB_MODE_AUTO_FOLLOW_TARGET}
SIMULATED_MODES = (*AUTO_SUB, *modes.MAIN)
# MISSION_CURRENT.mission_mode (common.xml, which has no enum for it)
MISSION_MODE_UNKNOWN, IN_MISSION_MODE, MISSION_SUSPENDED = 0, 1, 2

OUTBOX = 4096  # messages waiting to go out; the oldest are dropped beyond this
# samples a served flight keeps (10 min at 20 Hz, 1.2 MB): a flight of any length is bounded,
# its report's figures still cover the whole flight (sim.monitor folds the older ones)
KEEP_ROWS = 12_000


def custom_mode(name: str) -> int:
    """PX4's custom_mode word of a mode name (``AUTO.MISSION`` -> 0x04040000)."""
    if name in modes.MAIN:
        return modes.MAIN[name] << 16
    return mavutil.PX4_CUSTOM_MAIN_MODE_AUTO << 16 | AUTO_SUB[name] << 24


def mode_name(main: int, sub: int) -> str | None:
    """The mode name of PX4 main and sub modes, or None for one not simulated."""
    if main != mavutil.PX4_CUSTOM_MAIN_MODE_AUTO:
        return next((k for k, v in modes.MAIN.items() if v == main and sub == 0), None)
    return next((k for k, v in AUTO_SUB.items() if v == sub), None)


def mode_of(word: int) -> str | None:
    """The mode name of a PX4 custom_mode word (:func:`custom_mode`'s inverse), or None."""
    return mode_name((word >> 16) & 0xFF, (word >> 24) & 0xFF)


class Autopilot:
    """The vehicle's state machine (see the module docstring). ``t`` is the simulated clock
    (seconds since the autopilot started); :meth:`step` advances it by one control cycle of
    the vehicle being flown, :meth:`idle` while nothing needs simulating. Messages to send
    (MISSION_ITEM_REACHED, MISSION_CURRENT, STATUSTEXT, ...) collect in :attr:`outbox`."""

    def __init__(self, scenario: Scenario, kind: str | None = None, wind: Wind | None = None,
                 *, clock: Callable[[], float] = time.perf_counter,
                 params: dict[str, float] | None = None) -> None:
        self.wind = wind if wind is not None else scenario.mission.wind
        # the scenario with the wind flown: the checks read its turbulence there
        scenario = replace(scenario, mission=replace(scenario.mission, wind=self.wind))
        self.scenario = scenario
        self.kind = kind or scenario.mission.vehicle
        # the vehicle's PX4 parameters, live (sim.px4.params sets them): checks read them as
        # they are, each flight a copy taken when it starts
        self.params = params if params is not None else dict(px4_params.defaults(self.kind))
        self.clock = clock
        w = scenario.world
        self.homes = VehicleHome(scenario)  # home: where the vehicle arms (sim.px4.home)
        self.geo = GeoFrame(w.origin)
        self._validator = validator(self._home_for, scenario, self.kind, stored=self._mission,
                                    wind=self.wind.speed, params=self.params)
        self._upload_at = 0  # where a mission uploaded in flight goes on
        self.server = MissionServer(self._validate, on_change=self._lists_changed)
        self.actuators = Actuators(self.params)  # the PWM outputs (DO_SET_ACTUATOR)
        self.vehicle = make_vehicle(self.kind, scenario)
        self._terrain = terrain_of(w)
        self._standing = standing_height(w, self.kind)
        self.outbox: deque = deque(maxlen=OUTBOX)
        self.t = 0.0
        self.mode = "AUTO.LOITER"
        self.armed = False
        self.flight: Flight | None = None  # what is being simulated, if anything
        self.activity = "parked"  # parked | mission | takeoff | hold | land | rtl | reposition
        self.mission_flight: Flight | None = None  # the mission being flown (or paused)
        self.mission_state = mavlink.MISSION_STATE_NO_MISSION
        self.crashed: str | None = None
        self.flights = 0  # missions flown to the end (or the crash)
        self.launch: Vec3 = (0.0, 0.0, 0.0)  # home (ENU) when it armed or was set: RTL goes there
        self._report: FlightReport | None = None
        self._wall0 = 0.0
        self._t_max = math.inf
        self._seen = (0, 0)  # reached items and violations of self.flight already reported
        self._text_id = 0
        sx, sy = scenario.mission.start[0], scenario.mission.start[1]
        self.parked = self._parked_state(sx, sy, 0.0)
        self.inputs = Inputs(self.geo, lambda: self.home[2],  # sticks, offboard, a target
                             local_origin=self.geo.enu(*self.homes.local_origin))
        self.steering = modes.Steering(self)
        self.armed_at = 0.0  # the moving obstacles' time 0 (sim.traffic): the last arming
        self.traffic = traffic_of(scenario, self.geo)  # None without moving obstacles
        self.companion = None  # the onboard re-planner (sim.px4.onboard), stepped by flights

    # -- what telemetry shows -----------------------------------------------------------
    @property
    def home(self) -> tuple[float, float, float]:
        """Home (lat, lon, alt AMSL): HOME_POSITION, and what relative altitudes count from."""
        return self.homes.position((self.parked.x, self.parked.y))

    @property
    def state(self) -> State:
        return self.flight.state if self.flight is not None else self.parked

    @property
    def simulating(self) -> bool:
        """Something is being flown: the clock must advance by steps of the vehicle."""
        return self.flight is not None

    @property
    def busy(self) -> bool:
        """The vehicle is on its way somewhere or a mission has not ended (not holding with
        nothing left to do): the clock may run as fast as the machine allows."""
        f = self.flight
        return f is not None and (not f.guidance.finished or
                                  self.activity == "mission" and not f.done)

    @property
    def on_ground(self) -> bool:
        f = self.flight
        if f is None:
            return True
        s = f.state
        return bool(s.on_ground) and s.ground_speed < 1.0 and abs(s.vu) < 0.5

    @property
    def landed_state(self) -> int:
        f = self.flight
        if f is None or f.state.on_ground:
            return mavlink.MAV_LANDED_STATE_ON_GROUND
        g = f.guidance
        if g.finished:
            return mavlink.MAV_LANDED_STATE_IN_AIR
        kind = g.plan[g.cur].kind
        if kind == "takeoff":
            return mavlink.MAV_LANDED_STATE_TAKEOFF
        if kind == "land" or g.rtl_phase == 2:
            return mavlink.MAV_LANDED_STATE_LANDING
        return mavlink.MAV_LANDED_STATE_IN_AIR

    @property
    def items(self) -> tuple[fm.MissionItem, ...]:
        return self.server.items(fm.MISSION)

    def report(self, link: str = "mavsdk") -> FlightReport | None:
        """The report (docs/formats.md §3) of the last mission flown to its end, or None."""
        return None if self._report is None else replace(self._report, link=link)

    @property
    def mission_done(self) -> bool:
        """The last mission started has ended (finished, crashed or timed out)."""
        return self._report is not None and self.mission_flight is None

    # -- time ---------------------------------------------------------------------------
    def step(self) -> None:
        """One control cycle of the flight being simulated."""
        f = self.flight
        assert f is not None
        t0 = f.state.t
        f.tick()
        self.t += f.state.t - t0
        self._after_cycle(f)

    def idle(self, dt: float) -> None:
        """Advance the clock by ``dt`` seconds with nothing to simulate."""
        if dt > 0:
            self.t += dt
            self.parked.t = self.t

    # -- commands: each returns (MAV_RESULT, reason) ------------------------------------
    def arm(self) -> tuple[int, str]:
        if self.armed:
            return mavlink.MAV_RESULT_ACCEPTED, ""
        self.armed = True  # PX4 arms without a mission: it stands in HOLD until told to fly
        self.armed_at = self.t
        s = self.state
        self.homes.arm(home_at(self.scenario.world, s.x, s.y))  # PX4 sets home at arming
        self.launch = self._home_enu()
        self._text("Armed", mavlink.MAV_SEVERITY_INFO)
        if self.mode == "AUTO.MISSION" and self.items:
            return self._fly_mission()
        if self.mode == "AUTO.TAKEOFF":
            return self.takeoff()
        if self.mode in modes.STEERED:
            return self.steering.start()
        return mavlink.MAV_RESULT_ACCEPTED, ""

    def disarm(self) -> tuple[int, str]:
        if not self.armed:
            return mavlink.MAV_RESULT_ACCEPTED, ""
        if not self.on_ground:
            return mavlink.MAV_RESULT_DENIED, "Disarming denied: not landed"
        self._park()
        return mavlink.MAV_RESULT_ACCEPTED, ""

    def reboot(self) -> None:
        """Back to the state of a fresh boot on the ground (disarmed), keeping the stored
        lists and the parameters; the clock goes on (see sim.px4.commands)."""
        assert not self.armed
        self.crashed = None
        self.mode = "AUTO.LOITER"
        self.homes = VehicleHome(self.scenario)  # a home set by hand does not survive it
        self.mission_flight = None
        self.server.current = 0
        sx, sy = self.scenario.mission.start[0], self.scenario.mission.start[1]
        self.parked = self._parked_state(sx, sy, 0.0)
        self._lists_changed(fm.MISSION, self.items)  # at the mission's start, if there is one

    def set_mode(self, name: str) -> tuple[int, str]:
        if name in modes.STEERED:
            return self.steering.enter(name)
        if name not in AUTO_SUB:
            return (mavlink.MAV_RESULT_DENIED,
                    f"mode {name} is not simulated (modes: {', '.join(SIMULATED_MODES)})")
        if name == "AUTO.MISSION" and not self.items:
            return mavlink.MAV_RESULT_DENIED, "Mission mode denied: no valid mission"
        if name == "AUTO.MISSION" and not flies_somewhere(self.items):
            return mavlink.MAV_RESULT_DENIED, "Mission mode denied: no position items to fly"
        if name == "AUTO.MISSION":
            if not self.armed:
                self.mode = name
                return mavlink.MAV_RESULT_ACCEPTED, ""
            before, self.mode = self.mode, name
            result = self._fly_mission()
            if result[0] != mavlink.MAV_RESULT_ACCEPTED:
                self.mode = before
            return result
        if name == "AUTO.TAKEOFF" and self.armed and self.flight is None:
            return self.takeoff()
        if name == "AUTO.LAND" and not self.on_ground:
            return self.land()
        if name == "AUTO.RTL" and not self.on_ground:
            return self.rtl()
        self.mode = name
        if name == "AUTO.LOITER" and self.flight is not None:
            if self.on_ground:
                self._stop_on_ground()
            else:
                self._hold()
        return mavlink.MAV_RESULT_ACCEPTED, ""

    def takeoff(self, alt_amsl: float = math.nan) -> tuple[int, str]:
        if not self.armed:
            return mavlink.MAV_RESULT_DENIED, "Takeoff denied: disarmed"
        if not self.on_ground:
            return mavlink.MAV_RESULT_DENIED, "Takeoff denied: already flying"
        m = self.scenario.mission
        z = alt_amsl - self.home[2] if math.isfinite(alt_amsl) else \
            self.params["MIS_TAKEOFF_ALT"]  # PX4's takeoff altitude when none is given
        hz = self.home[2] - self.geo.origin.alt  # the band is in the world's frame
        z = min(max(z, m.h_min - hz), m.h_max - hz)
        s = self.state
        item = inflight.item(self.geo, fm.NAV_TAKEOFF, s.x, s.y, z)
        self.mode = "AUTO.TAKEOFF"
        self._start([item], "takeoff")
        return mavlink.MAV_RESULT_ACCEPTED, ""

    def land(self, lat: float = math.nan, lon: float = math.nan) -> tuple[int, str]:
        if self.on_ground:
            return mavlink.MAV_RESULT_DENIED, "Land denied: on the ground"
        s = self.state
        x, y = s.x, s.y
        if math.isfinite(lat) and math.isfinite(lon) and (lat or lon):
            x, y, _ = self.geo.enu(lat, lon, self.home[2])
        self.mode = "AUTO.LAND"
        self._start([inflight.item(self.geo, fm.NAV_LAND, x, y, 0.0)], "land")
        return mavlink.MAV_RESULT_ACCEPTED, ""

    def rtl(self) -> tuple[int, str]:
        """Return to launch; refused when the return from here would break a constraint."""
        if self.on_ground:
            # PX4: a mode it cannot engage now (landed) is temporarily rejected, not denied
            return mavlink.MAV_RESULT_TEMPORARILY_REJECTED, "RTL rejected: on the ground"
        back = fm.MissionItem(0, fm.FRAME_MISSION, fm.NAV_RETURN_TO_LAUNCH)
        why = self._described_problem(back)
        if why:
            return mavlink.MAV_RESULT_DENIED, f"RTL denied: {why}"
        self.mode = "AUTO.RTL"
        self._start([back], "rtl")
        return mavlink.MAV_RESULT_ACCEPTED, ""

    def reposition(self, x: float, y: float, z: float, speed: float = math.nan
                   ) -> tuple[int, str]:
        """Fly to ENU (x, y, z) and hold there; refused when that flight from here would
        break a constraint (leave the world or the altitude band, come closer than d_min
        and the tracking envelope to an obstacle, cross the geofence)."""
        if self.on_ground:
            return mavlink.MAV_RESULT_DENIED, "Reposition denied: on the ground"
        there = inflight.item(self.geo, fm.NAV_WAYPOINT, x, y, z)
        why = self._described_problem(there)
        if why:
            return mavlink.MAV_RESULT_DENIED, f"Reposition denied: {why}"
        self.mode = "AUTO.LOITER"
        self._start([there], "reposition")
        if math.isfinite(speed) and speed > 0:
            self.change_speed(speed)
        return mavlink.MAV_RESULT_ACCEPTED, ""

    def change_speed(self, speed: float) -> tuple[int, str]:
        """DO_CHANGE_SPEED: the speed of the legs flown now, capped at v_max; a fixed-wing
        airspeed outside what the aircraft flies is refused, not changed."""
        if not (math.isfinite(speed) and speed > 0):
            return mavlink.MAV_RESULT_ACCEPTED, ""  # -1 / -2: no change
        v_max = self.scenario.mission.v_max
        capped = min(speed, v_max)
        if self.kind == "fixed-wing" and not AIRSPEED_MIN <= capped <= AIRSPEED_MAX:
            return (mavlink.MAV_RESULT_DENIED, f"speed {speed:g} m/s denied: the fixed-wing "
                    f"flies {AIRSPEED_MIN:g}..{AIRSPEED_MAX:g} m/s")
        if self.flight is not None:
            self.flight.guidance.speed = min(capped, self.vehicle.limits.v_max)
        if capped < speed:
            return (mavlink.MAV_RESULT_ACCEPTED,
                    f"speed {speed:g} m/s capped at v_max {v_max:g} m/s")
        return mavlink.MAV_RESULT_ACCEPTED, ""

    def mission_start(self, first: int = 0) -> tuple[int, str]:
        n = len(self.items)
        if not n:
            return mavlink.MAV_RESULT_DENIED, "Mission start denied: no valid mission"
        if not 0 <= first < n:
            return (mavlink.MAV_RESULT_DENIED,
                    f"Mission start denied: no mission item {first} (mission has {n})")
        self._set_current(first)
        return self.set_mode("AUTO.MISSION")

    def set_current(self, seq: int) -> tuple[int, str]:
        n = len(self.items)
        if not 0 <= seq < n:
            return (mavlink.MAV_RESULT_DENIED,
                    f"set current: no mission item {seq} (mission has {n})")
        why = self._current_problem(seq)
        if why:
            return mavlink.MAV_RESULT_DENIED, f"set current {seq} denied: {why}"
        self._set_current(seq)
        return mavlink.MAV_RESULT_ACCEPTED, ""

    def set_home(self, here: bool, lat: float = math.nan, lon: float = math.nan,
                 alt: float = math.nan) -> tuple[int, str]:
        """MAV_CMD_DO_SET_HOME: where the vehicle is (``here``), else at lat, lon, alt AMSL."""
        if here:
            s = self.state
            at = home_at(self.scenario.world, s.x, s.y) if self.on_ground else \
                (s.lat, s.lon, s.alt)
            self.homes.set_here(at, self.armed)
        else:
            ok, why = self.homes.set(lat, lon, alt)
            if not ok:
                return mavlink.MAV_RESULT_DENIED, why
        self.launch = self._home_enu()
        return mavlink.MAV_RESULT_ACCEPTED, ""

    # -- mission protocol ---------------------------------------------------------------
    def handle_mission(self, msg, wall: float) -> list:
        """A mission-protocol message (upload, download, clear, set current)."""
        if msg.get_type() == "MISSION_SET_CURRENT" and 0 <= msg.seq < len(self.items):
            why = self._current_problem(int(msg.seq))
            if why:  # refused: the current item stays
                self._text(f"set current {msg.seq} denied: {why}",
                           mavlink.MAV_SEVERITY_CRITICAL)
                return [mavlink.MAVLink_mission_current_message(
                    self.server.current, len(self.items), self.mission_state,
                    IN_MISSION_MODE if self.mode == "AUTO.MISSION" else MISSION_MODE_UNKNOWN)]
        out = self.server.handle(msg, wall)
        if msg.get_type() == "MISSION_SET_CURRENT" and out and \
                out[0].get_type() == "MISSION_CURRENT":  # accepted
            self._set_current(self.server.current, answer=False)
        return out

    def _set_current(self, seq: int, answer: bool = True) -> None:
        if answer:
            self.outbox.extend(self.server.set_current(seq))
        self.server.current = seq
        if self.mission_state == mavlink.MISSION_STATE_COMPLETE:
            self.mission_state = mavlink.MISSION_STATE_NOT_STARTED
        f = self.mission_flight
        if f is not None and self.activity == "mission":
            f.resume(seq)
            self._seen = (len(f.guidance.reached), self._seen[1])

    def _validate(self, mission_type: int, items: tuple[fm.MissionItem, ...]
                  ) -> tuple[int, str]:
        """The upload validator: the feasibility check with the stored lists; a mission
        uploaded while one is flown, also from where the vehicle is, at the item it would go
        on at."""
        code, why = self._validator(mission_type, items)
        if code != mavlink.MAV_MISSION_ACCEPTED or mission_type != fm.MISSION or not items:
            return code, why
        f = self.mission_flight
        present = f.guidance.current if f is not None and f.guidance.current is not None \
            else self.server.current
        self._upload_at = inflight.continue_at(items, present)
        if self.activity == "mission" and self.flight is not None and not self.on_ground:
            s = self.server
            new = fm.Mission(self.home, items, s.items(fm.FENCE), s.items(fm.RALLY),
                             vehicle=self.kind)
            why = inflight.problem(new, self.scenario, self.kind, self.wind.speed,
                                   self._here(self._upload_at), self.params)
            if why:
                return mavlink.MAV_MISSION_DENIED, f"in flight, from here: {why}"
        return mavlink.MAV_MISSION_ACCEPTED, ""

    def _lists_changed(self, mission_type: int, items: tuple) -> None:
        if mission_type != fm.MISSION:
            return
        self.mission_state = (mavlink.MISSION_STATE_NOT_STARTED if items
                              else mavlink.MISSION_STATE_NO_MISSION)
        flying = self.activity == "mission"
        kept, self.mission_flight = self.mission_flight, None
        if self.flight is not None and not self.on_ground and items:
            self.server.current = self._upload_at
            if kept is not None:  # the same flight goes on with the new list (its report too)
                kept.replace_mission(self._mission(), self._upload_at)
                self.mission_flight = kept
                self._t_max = max(self._t_max, kept.state.t + kept.estimate_duration())
            if flying:  # PX4: the new mission goes on at its current item, from here
                self._text(f"mission changed: going on at item {self._upload_at}",
                           mavlink.MAV_SEVERITY_INFO)
                self._fly_mission()
        elif flying:
            self._text("mission changed: holding", mavlink.MAV_SEVERITY_WARNING)
            self.mode = "AUTO.LOITER"
            if self.on_ground:
                self._stop_on_ground()
            else:
                self._hold()
        if self.flight is None and items:  # stand where the new mission starts
            _, hdg = start_pose(self._mission(), self.geo, self.kind)
            x, y = launch_xy(items, self.scenario.world, (self.parked.x, self.parked.y))
            self.parked = self._parked_state(x, y, hdg)

    # -- checks in flight -----------------------------------------------------------------
    def _here(self, seq: int, sequencer: Sequencer | None = None) -> StartState:
        s = self.state
        return StartState((s.x, s.y, s.z), self.launch, seq, sequencer, s.ground_speed,
                          time_s=self.t - self.armed_at if self.armed else None)

    def _current_problem(self, seq: int) -> str:
        """Why flying the mission on from item ``seq`` now would break a constraint ("" when
        it would not, or when the mission is not being flown in the air)."""
        f = self.mission_flight
        if f is None or self.activity != "mission" or self.on_ground:
            return ""
        return inflight.problem(self._mission(), self.scenario, self.kind, self.wind.speed,
                                f.start_state(seq), self.params)

    def _described_problem(self, then: fm.MissionItem) -> str:
        """Why a return or reposition from here would break a constraint ("" when not)."""
        s = self.state
        m = inflight.described(self.home, self.geo, self.kind, (s.x, s.y, s.z), then,
                               self.server.items(fm.FENCE), self.server.items(fm.RALLY))
        return inflight.reason(inflight.problem(m, self.scenario, self.kind, self.wind.speed,
                                                replace(self._here(1), command=True),
                                                self.params))

    # -- flights ------------------------------------------------------------------------
    def _mission(self) -> fm.Mission:
        s = self.server
        items = s.items(fm.MISSION)
        return fm.Mission(self._home_for(items), items, s.items(fm.FENCE), s.items(fm.RALLY),
                          vehicle=self.kind)

    def _home_for(self, items: tuple[fm.MissionItem, ...]) -> tuple[float, float, float]:
        """The home ``items`` are checked and flown against (:meth:`VehicleHome.for_flight`)."""
        s = self.state
        return self.homes.for_flight(items, (s.x, s.y), self.on_ground)

    def _home_enu(self) -> Vec3:
        return self.geo.enu(*self.home)

    def _fly_mission(self) -> tuple[int, str]:
        """Start the mission (from the ground) or resume it at the current item (in the air,
        once the flight from here is checked)."""
        if self.mission_state == mavlink.MISSION_STATE_COMPLETE:
            self.server.current = 0
        seq = self.server.current
        f = self.mission_flight
        airborne = self.flight is not None and not self.on_ground
        if airborne:
            start = f.start_state(seq) if f is not None else self._here(seq)
            why = inflight.problem(self._mission(), self.scenario, self.kind,
                                   self.wind.speed, start, self.params)
            if why:
                return mavlink.MAV_RESULT_DENIED, f"Mission denied: {why}"
        if f is not None and airborne:
            self._switch(f, "mission")
            f.resume(seq)
            self._seen = (len(f.guidance.reached), 0)
            self.mission_state = mavlink.MISSION_STATE_ACTIVE
            self._current_changed()
            return mavlink.MAV_RESULT_ACCEPTED, ""
        if airborne:
            f = Flight(self._mission(), self.scenario, self.kind, self.wind,
                       vehicle=self.vehicle, reset=False, home=self.launch, start_index=seq,
                       params=dict(self.params), vehicle_home=self.home)
        else:
            f = self._new_flight(self._mission())
            if seq:
                f.resume(seq)
        self._switch(f, "mission")
        self.mission_flight = f
        self._report = None
        self._wall0 = self.clock()
        self._t_max = f.state.t + f.estimate_duration()
        self._seen = (0, 0)  # a new flight: what it reached at its start (a fixed-wing starting
        # in the air at its first items) is reported too
        self.mission_state = mavlink.MISSION_STATE_ACTIVE
        self._text(f"Mission started ({len(self.items)} items)", mavlink.MAV_SEVERITY_INFO)
        self._current_changed()
        return mavlink.MAV_RESULT_ACCEPTED, ""

    def _new_flight(self, mission: fm.Mission) -> Flight:
        """A flight from the ground: a fresh simulation at the mission's start (home)."""
        f = Flight(mission, self.scenario, self.kind, self.wind, vehicle=self.vehicle,
                   params=dict(self.params), vehicle_home=mission.home)
        self.homes.arm(mission.home)  # the flight starts (arms) where the mission starts
        self.launch = f.home
        self.crashed = None
        if f.moving is not None:  # the obstacles' clock started at the arming
            f.moving.t_offset = self.t - self.armed_at
        f.companion = self.companion
        return f

    def _start(self, items: list[fm.MissionItem], activity: str) -> None:
        m = fm.Mission(self.home, fm.resequence(items, fm.MISSION),
                       self.server.items(fm.FENCE), self.server.items(fm.RALLY), vehicle=self.kind)
        if self.flight is None:
            f = self._new_flight(m)
        else:
            f = Flight(m, self.scenario, self.kind, self.wind, vehicle=self.vehicle,
                       reset=False, home=self.launch, params=dict(self.params),
                       vehicle_home=self.home)
        self._pause_mission()
        self._switch(f, activity)

    def fly_steered(self, guidance) -> None:
        """Fly ``guidance`` (:mod:`sim.px4.modes`) from here: from the ground a fresh flight
        where the vehicle stands."""
        s, m = self.state, self.scenario.mission
        if self.flight is None:
            z = min(max(self.params["MIS_TAKEOFF_ALT"], m.h_min), m.h_max)
            self._start([inflight.item(self.geo, fm.NAV_TAKEOFF, s.x, s.y, z)], "steered")
        else:
            self._start([inflight.item(self.geo, fm.NAV_LOITER_UNLIM, s.x, s.y, s.z)],
                        "steered")
        self.flight.take_over(guidance, modes.STEER_HZ)

    def _hold(self) -> None:
        s = self.state
        self._start([inflight.item(self.geo, fm.NAV_LOITER_UNLIM, s.x, s.y, s.z)], "hold")

    def _switch(self, f: Flight, activity: str) -> None:
        if self.flight is not None and self.flight is not f:
            f.take_traffic(self.flight)  # in the air: the same obstacles, the same companion
        f.monitor.bound(KEEP_ROWS)
        self.flight = f
        self.activity = activity
        self._seen = (len(f.guidance.reached), len(f.monitor.violations))

    def _pause_mission(self) -> None:
        if self.activity == "mission" and self.mission_flight is not None:
            self.mission_state = mavlink.MISSION_STATE_PAUSED
            self._current_changed()

    def _stop_on_ground(self) -> None:
        """Armed on the ground with nothing to do: stop simulating until the next flight."""
        f = self.flight
        if f is not None:
            self.parked = replace(f.state, t=self.t)
        self._pause_mission()
        self.flight = None
        self.activity = "parked"

    def _park(self) -> None:
        """Disarmed where the vehicle is: nothing more to simulate."""
        f = self.flight
        if f is not None:
            self.parked = replace(f.state, armed=False, t=self.t)
            if f.state.on_ground:  # motors off on the gear: it comes to rest, level
                self.parked = replace(self.parked, ve=0.0, vn=0.0, vu=0.0, roll=0.0, pitch=0.0)
        if self.mission_flight is not None:  # flown to its end, or left for good
            self._finish_mission(timed_out=False)
        self.flight = None
        self.activity = "parked"
        self.armed = False
        self.homes.disarm()  # after the state says disarmed: home follows the vehicle from now
        self._text("Disarmed", mavlink.MAV_SEVERITY_INFO)

    def _finish_mission(self, timed_out: bool) -> None:
        f = self.mission_flight
        assert f is not None
        self._report = f.report("mavsdk", self.clock() - self._wall0, timed_out=timed_out)
        self.mission_flight = None
        self.flights += 1
        self.mission_state = (mavlink.MISSION_STATE_COMPLETE if f.guidance.finished
                              else mavlink.MISSION_STATE_PAUSED)
        self._current_changed()  # PX4 tells the new mission state at once

    def _after_cycle(self, f: Flight) -> None:
        self._tell_progress(f)
        g = f.guidance
        if f.crash_reason is not None:
            self.crashed = f.crash_reason
            self._park()
            return
        if self.steering.watch():  # a lost stick or offboard stream failed over
            return
        mission = self.activity == "mission"
        if mission and f.state.t > self._t_max:
            self._text(f"mission timed out at item {g.current}", mavlink.MAV_SEVERITY_WARNING)
            self._finish_mission(timed_out=True)
            self._hold()
            return
        if not g.finished:
            return
        if self.vehicle.landed:  # PX4 disarms after landing
            if mission:
                self._text("Mission finished, landed", mavlink.MAV_SEVERITY_INFO)
            self._park()
        elif mission and f.done:  # finished in the air: hold there
            self._text("Mission finished, holding", mavlink.MAV_SEVERITY_INFO)
            self._finish_mission(timed_out=False)
            self._hold()
        elif self.activity in ("takeoff", "reposition"):
            self.mode = "AUTO.LOITER"
            self.activity = "hold"

    def _tell_progress(self, f: Flight) -> None:
        """MISSION_ITEM_REACHED and MISSION_CURRENT for the items reached since the last
        cycle (flying the mission), a STATUSTEXT for each new violation."""
        g, mon = f.guidance, f.monitor
        n_reached, n_viol = self._seen
        if len(g.reached) > n_reached:
            if self.activity == "mission":
                for seq, _ in g.reached[n_reached:]:
                    self.outbox.append(mavlink.MAVLink_mission_item_reached_message(seq))
                    if seq < len(self.items):  # (a list replaced in flight may be shorter)
                        self.actuators.passed(self.items[seq])
                self.server.current = g.current if g.current is not None else g.reached[-1][0]
                self._current_changed()
            n_reached = len(g.reached)
        if len(mon.violations) > n_viol:
            for v in mon.violations[n_viol:]:
                severity = mavlink.MAV_SEVERITY_EMERGENCY if v["kind"] in CRASH_KINDS \
                    else mavlink.MAV_SEVERITY_WARNING
                self._text(f"{v['kind']}: {v['detail']}", severity)
            n_viol = len(mon.violations)
        self._seen = (n_reached, n_viol)

    def _current_changed(self) -> None:
        n = len(self.items)
        mode = IN_MISSION_MODE if self.mode == "AUTO.MISSION" else MISSION_MODE_UNKNOWN
        self.outbox.append(mavlink.MAVLink_mission_current_message(
            self.server.current, n, self.mission_state, mode))

    # -- helpers ------------------------------------------------------------------------
    def _parked_state(self, x: float, y: float, hdg: float) -> State:
        ground = self._terrain(x, y) if self._terrain is not None else 0.0
        z = self._standing(x, y)
        lat, lon, alt = self.geo.geodetic(x, y, z)
        return State(t=self.t, x=x, y=y, z=z, lat=lat, lon=lon, alt=alt,
                     yaw=math.radians(hdg), h_agl=z - ground, on_ground=True)

    def _text(self, text: str, severity: int) -> None:
        self._text_id = self._text_id % 65535 + 1
        self.outbox.extend(statustext_msgs(text, severity, self._text_id))
