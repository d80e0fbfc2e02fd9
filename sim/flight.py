"""Fly a mission in JSBSim, in lockstep and as fast as the machine allows: ``fly()`` and the
report of ``uavtp fly --json`` (docs/formats.md §3).

:class:`Flight` is one control cycle at a time (step the vehicle, read its state, check its
health, sequence the mission, command the vehicle, record a monitor sample), so that the
MAVLink endpoint can drive the same loop from its own clock; :func:`fly` runs it to the end.
The flight starts where the feasibility check says it does and is measured against the
nominal path the check tests (:mod:`sim.nominal`), in the scenario's wind unless told
otherwise. Deterministic: the same mission, scenario and wind give bit-identical reports
(apart from the wall time and speed-up).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping

from flight import mission as fm
from flight import px4_params
from flight.feasibility import MAX_DURATION_S, StartState
from flight.home import vehicle_home as home_for
from flight.sequence import Sequencer
from planner import wind as planner_wind
from planner.errors import UserError
from planner.scenario import Scenario, VehicleKind
from planner.world import World
from sim import nominal
from sim.fixed_wing import FixedWing, fixed_wing_limits, loiter_radius
from sim.flight_report import FlightReport
from sim.guidance import MissionGuidance, item_position
from sim.monitor import Monitor, fences_from_items
from sim.moving_watch import MovingWatch
from sim.multirotor import Multirotor
from sim.traffic import Traffic
from sim.vehicle import GeoFrame, Limits, Setpoint, State, Vec3, Vehicle, heading_deg, terrain_of

LINGER_S = 3.0  # seconds flown after the last item when the mission ends in the air
FLUSH_EVERY = 64  # monitor samples between vectorised checks
RATE_HZ = {VehicleKind.MULTIROTOR: 20.0, VehicleKind.FIXED_WING: 10.0}  # guidance and monitor rates


class Wind(planner_wind.Wind):
    """The scenario's wind (:class:`planner.wind.Wind`), parsed for the command line."""

    @classmethod
    def parse(cls, text: str, seed: int = 1) -> Wind:
        """``SPEED[@FROM_DEG][:TURBULENCE]``, e.g. ``6@270:moderate`` (6 m/s from the west);
        a one-line UserError naming ``--wind`` when it is not one."""
        try:
            w = planner_wind.Wind.parse(text, seed)
        except ValueError as e:
            raise UserError(f"--wind {text!r}: {e}") from None
        return cls(w.speed, w.from_deg, w.turbulence, w.seed)


def vehicle_limits(kind: str, scenario: Scenario,
                   params: Mapping[str, float] | None = None) -> Limits:
    """What the vehicle may do: the scenario's v_max; a multicopter's climb, sink, landing
    and takeoff rates from ``params`` (MPC_*; default: the airframe's, PX4's defaults). The
    c172x's limits are its own."""
    m = scenario.mission
    if kind == VehicleKind.FIXED_WING:
        return fixed_wing_limits(m.v_max, m.cruise_speed)
    if params is None:
        return Limits(v_max=m.v_max, cruise=min(m.cruise_speed, m.v_max))
    return Limits(v_max=m.v_max, cruise=min(m.cruise_speed, m.v_max),
                  climb=params["MPC_Z_VEL_MAX_UP"], sink=params["MPC_Z_VEL_MAX_DN"],
                  land_speed=params["MPC_LAND_SPEED"], takeoff_speed=params["MPC_TKO_SPEED"])


def make_vehicle(kind: str, scenario: Scenario) -> Vehicle:
    """A fresh JSBSim vehicle of ``kind`` for the scenario's world (origin, hills, limits)."""
    if kind not in tuple(VehicleKind):
        raise UserError(f"unknown vehicle {kind!r} (expected one of: {', '.join(VehicleKind)})")
    w = scenario.world
    cls = FixedWing if kind == VehicleKind.FIXED_WING else Multirotor
    return cls(w.origin, vehicle_limits(kind, scenario), terrain=terrain_of(w))


def standing_height(world: World, kind: str) -> Callable[[float, float], float]:
    """The height (ENU z) of a vehicle of ``kind`` standing on the ground at (x, y): the
    world's hills there (a vehicle's position is its reference point at the foot of its gear,
    :mod:`sim.multirotor`)."""
    terrain = terrain_of(world)

    def ground(x: float, y: float) -> float:
        return terrain(x, y) if terrain is not None else 0.0

    return ground


def start_pose(mission: fm.Mission, geo: GeoFrame, kind: str) -> tuple[Vec3, float]:
    """Where the vehicle is reset (ENU) and its heading: at the takeoff item (or home), facing
    the first waypoint; a fixed-wing in the air at the first position item's height (a
    multirotor stands on the ground, its z is 0)."""
    items = sorted(mission.items, key=lambda i: i.seq)
    pos = [it for it in items if it.is_position and it.command != fm.NAV_RETURN_TO_LAUNCH]
    take = next((it for it in items if it.command == fm.NAV_TAKEOFF and (it.x or it.y)), None)
    if take is not None:
        sx, sy, _ = geo.enu(take.lat, take.lon, geo.origin.alt)
    else:
        sx, sy, _ = geo.enu(mission.home[0], mission.home[1], geo.origin.alt)
    enu = [item_position(it, geo, mission.home[2]) for it in pos]
    ahead = next((p for p in enu if math.hypot(p[0] - sx, p[1] - sy) > 1.0), None)
    hdg = heading_deg(ahead[0] - sx, ahead[1] - sy) if ahead is not None else 0.0
    z = 0.0
    if kind == VehicleKind.FIXED_WING and enu:
        z = enu[0][2]
    return (sx, sy, z), hdg


def _facing(plan: list, at: Vec3) -> float:
    """The heading from ``at`` to the first position the plan flies to (0 when none)."""
    ahead = next((m.target for m in plan if m.positional and
                  math.hypot(m.target[0] - at[0], m.target[1] - at[1]) > 1.0), None)
    return heading_deg(ahead[0] - at[0], ahead[1] - at[1]) if ahead is not None else 0.0


class Flight:
    """One vehicle flying one mission against one scenario, a control cycle per :meth:`tick`.

    The vehicle is reset where the feasibility check starts the mission (home is that point)
    unless ``reset`` is False: then the mission is flown from where an existing ``vehicle``
    already is (e.g. hovering after a commanded takeoff), from item ``start_index`` with the
    jump counters of ``sequencer``, and ``home`` (ENU, default: where it is) is where RTL
    returns to. ``vehicle_home`` (lat, lon, alt AMSL) is the home relative altitudes count
    from (default: where the vehicle arms for this mission, :func:`flight.home.vehicle_home`).
    ``wind`` (default: the scenario's) is set at the reset and is what the
    tracking envelope is taken at.

    ``rate_hz`` is the guidance and monitor rate (the vehicle's own loops run faster); by
    default 20 Hz for the multirotor and 10 Hz for the fixed-wing (4 m per sample at 40 m/s).
    """

    def __init__(self, mission: fm.Mission, scenario: Scenario, kind: str | None = None,
                 wind: planner_wind.Wind | None = None, *, rate_hz: float | None = None,
                 vehicle: Vehicle | None = None, reset: bool = True,
                 home: Vec3 | None = None, start_index: int = 0,
                 sequencer: Sequencer | None = None,
                 params: Mapping[str, float] | None = None,
                 vehicle_home: tuple[float, float, float] | None = None) -> None:
        kind = kind or scenario.mission.vehicle
        self.params = params
        world = scenario.world
        # the vehicle's home: where it arms for this mission, unless the caller knows better
        mission, _ = fm.at_vehicle_home(mission, vehicle_home if vehicle_home is not None
                                        else home_for(mission.items, scenario))
        self.kind, self.scenario, self.mission = kind, scenario, mission
        self.geo = GeoFrame(world.origin)
        self.wind = wind if wind is not None else getattr(scenario.mission, "wind",
                                                          planner_wind.CALM)
        self.vehicle = vehicle or make_vehicle(kind, scenario)
        v = self.vehicle
        if params is not None:  # the vehicle flies at the parameters' rates
            v.limits = vehicle_limits(kind, scenario, params)
        if reset:
            self.nominal = nominal.nominal(mission, scenario, kind, params=params)
            w = self.wind
            v.set_wind(w.east, w.north, w.turbulence, w.seed)
            x, y, z = self.nominal.start
            at = (x, y, z if kind == VehicleKind.FIXED_WING else 0.0)
            v.reset(at, _facing(self.nominal.plan, at),
                    nominal.first_speed(self.nominal.plan, kind, v.limits.v_max, params))
            self.home = self.nominal.home if home is None else home
        else:
            s = v.read()
            self.home = home if home is not None else (s.x, s.y, s.z)
            self.nominal = nominal.nominal(mission, scenario, kind, start=StartState(
                (s.x, s.y, s.z), self.home, start_index, sequencer, s.ground_speed),
                params=params)
        s = v.read()
        self.guidance = self._guidance(mission, start_index, sequencer)
        self.planned = self.nominal.polyline
        self.monitor = Monitor(world, scenario.constraints, self.planned,
                               fences_from_items(mission.fence, self.geo),
                               alt_tol=px4_params.altitude_acceptance(kind, params),
                               pieces=self.nominal.prediction.pieces,
                               vehicle=kind, wind=self.wind.speed)
        rate_hz = rate_hz or RATE_HZ[kind]
        self.every = max(1, int(round(1.0 / (rate_hz * v.dt))))
        self._sp: Setpoint | None = None
        self._count = 0
        self._end_t: float | None = None
        self.state: State = s
        self.done = False
        self.crash_reason: str | None = None
        # moving obstacles (sim.moving_watch): a flight from the ground starts the obstacles'
        # clock (it arms); one going on in the air is given its predecessor's (take_traffic)
        self.moving: MovingWatch | None = None
        if reset and getattr(scenario, "moving", ()):
            self.moving = MovingWatch(Traffic(scenario.moving, self.geo,
                                              scenario.mission.sensor_range),
                                      scenario.constraints.d_min)
        self.companion = None  # stepped every cycle (sim.companion.Companion.step)
        self.holding = False  # a hold commanded in place of the mission (hold_here)
        self._earlier: list[tuple[int, float]] = []  # items reached by replaced missions
        self._cycle(s)

    def _guidance(self, mission: fm.Mission, start_index: int,
                  sequencer: Sequencer | None) -> MissionGuidance:
        position = nominal.item_position(self.scenario.world, mission.home[2])
        return MissionGuidance(
            mission.items, self.geo, self.kind, self.vehicle.limits, home=self.home,
            home_alt=mission.home[2], start_index=start_index,
            sequencer=sequencer.copy() if sequencer else None, start=self.nominal.start,
            position=position, params=self.params, climb_to=self.nominal.climb,
            rally=nominal.rally_points(mission, position))

    def take_traffic(self, other: Flight) -> None:
        """Go on with ``other``'s moving-obstacle watch, companion and replans (a flight that
        takes over in the air: the obstacles' clock runs on)."""
        if self.moving is None:
            self.moving = other.moving
        if self.companion is None:
            self.companion = other.companion

    def replace_mission(self, mission: fm.Mission, seq: int) -> None:
        """Fly ``mission`` from item ``seq`` from where the vehicle is (a mission replaced in
        flight, PX4's way: no restart); the items reached so far stay in the report."""
        mission, _ = fm.at_vehicle_home(mission, self.mission.home)
        if not self.holding:
            self._earlier.extend(self.guidance.reached)
        self.holding = False
        self.mission = mission
        s = self.vehicle.read()  # a new list: the old one's jump counters mean nothing to it
        self.nominal = nominal.nominal(mission, self.scenario, self.kind, start=StartState(
            (s.x, s.y, s.z), self.home, seq, None, s.ground_speed), params=self.params)
        self.guidance = self._guidance(mission, seq, None)
        self.planned = self.nominal.polyline
        self.monitor.add_pieces(self.nominal.prediction.pieces)
        self._sp = None
        self._end_t = None
        self.done = False

    def hold_here(self, mission: fm.Mission) -> None:
        """Hold where ``mission`` (a takeoff here, then a waypoint here) says, until a new
        mission replaces it (DO_REPOSITION to the present position, flown straight)."""
        self.replace_mission(mission, 1)
        self.holding = True

    def tick(self) -> State:
        """Advance one control cycle; returns the vehicle state (``done`` says when to stop)."""
        v = self.vehicle
        v.step(self.every)
        s = v.read()
        self._cycle(s)
        return s

    def start_state(self, seq: int) -> StartState:
        """The state a check of flying item ``seq`` next starts from: here, home, and the
        navigator's jump counters as they are."""
        s = self.vehicle.read()
        since_arming = s.t + self.moving.t_offset if self.moving is not None else None
        return StartState((s.x, s.y, s.z), self.home, seq, self.guidance.sequencer.copy(),
                          s.ground_speed, time_s=since_arming)  # known moving obstacles then

    def resume(self, seq: int | None = None) -> None:
        """Fly on from item ``seq`` (default: the current one) from where the vehicle is now,
        e.g. after something else flew it for a while (MISSION_SET_CURRENT, pause and
        resume in the MAVLink endpoint); the jump counters are kept. From here on the flight
        is measured against the nominal path from here too."""
        g = self.guidance
        if seq is None:
            seq = g.current if g.current is not None else g.items[-1].seq
        start = self.start_state(seq)
        nom = nominal.nominal(self.mission, self.scenario, self.kind, start=start)
        g.set_current(seq, self.vehicle.read())
        self.nominal = nom
        self.planned = nom.polyline
        self.monitor.add_pieces(nom.prediction.pieces)
        self._sp = None  # command the vehicle again, whatever flew it meanwhile
        self._end_t = None
        self.done = False
        self.state = self.vehicle.read()

    def take_over(self, guidance, rate_hz: float | None = None) -> None:
        """Fly ``guidance`` (e.g. :class:`sim.steered.SteeredGuidance`: sticks, an offboard
        computer) from now on instead of the mission's, at ``rate_hz`` (default: as before);
        the vehicle is commanded at once."""
        self.guidance = guidance
        if rate_hz is not None:
            self.every = max(1, int(round(1.0 / (rate_hz * self.vehicle.dt))))
        self._sp = guidance.update(self.state)
        self.vehicle.command(self._sp)
        self._end_t = None
        self.done = False

    def _cycle(self, s: State) -> None:
        v, g, mon = self.vehicle, self.guidance, self.monitor
        self.state = s
        reason = v.health()
        if reason is not None:
            mon.sample(s.t, s.x, s.y, s.z, s.ve, s.vn, s.vu, s.roll, s.pitch, s.yaw, False)
            mon.flush()  # what happened before the impact comes first
            if s.on_ground or "ground" in reason:
                mon.ground_contact(s.t, (s.x, s.y, s.z), reason)
            else:
                mon.crash_now(s.t, reason)
            self._crashed(mon.crash[1])
            return
        sp = g.update(s)
        if sp is not self._sp:
            v.command(sp)
            self._sp = sp
        air = not s.on_ground
        mon.sample(s.t, s.x, s.y, s.z, s.ve, s.vn, s.vu, s.roll, s.pitch, s.yaw,
                   air and g.band, air and g.tracked)
        if self.moving is not None:
            self.moving.sample(s.t, s.x, s.y, s.z)
        self._count += 1
        if self._count % FLUSH_EVERY == 0:
            mon.flush()
            if mon.crash is not None:
                self._crashed(mon.crash[1])
                return
            if self._moving_crash():
                return
        if self.companion is not None:
            self.companion.step(self)
        if g.finished and not self.holding:
            if v.landed:
                self.done = True
            elif self._end_t is None:
                self._end_t = s.t + LINGER_S
            elif s.t >= self._end_t:
                self.done = True

    def _moving_crash(self) -> bool:
        hit = self.moving.flush() if self.moving is not None else None
        if hit is None:
            return False
        self.monitor.crash_now(hit[0] - self.moving.t_offset, hit[1], "collision")
        self._crashed(hit[1])
        return True

    def _crashed(self, reason: str) -> None:
        self.crash_reason = reason
        self.done = True

    def estimate_duration(self) -> float:
        """A generous upper bound of the flight time, seconds (for the timeout): twice the
        predicted flight, a few loiter laps for a fixed-wing's turns, two minutes more; at
        most what the check accepts (the scenario's max_duration) and a half more."""
        pred = self.nominal.prediction
        laps = 0.0
        if self.kind == VehicleKind.FIXED_WING:  # circles joined and left, landing patterns
            v = max(self.guidance.speed, 1.0)
            laps = 2 * math.pi * loiter_radius(v) / v * (2 * len(self.nominal.plan) + 2)
        limit = getattr(self.scenario.mission, "max_duration", MAX_DURATION_S)
        return min(2.0 * pred.duration_s + laps + 120.0, 1.5 * limit + 120.0)

    def report(self, link: str = "none", wall_time: float = 0.0,
               timed_out: bool = False) -> FlightReport:
        mon, g = self.monitor, self.guidance
        if self.crash_reason is None:
            self._moving_crash()
        summ = mon.summary()
        violations = list(mon.violations)
        if self.moving is not None:  # in time order; a moving obstacle's crash is the monitor's
            violations = sorted(violations + self.moving.violations, key=lambda v: v["t"])
        t = float(self.state.t)
        if timed_out and self.crash_reason is None:
            violations.append({"t": round(t, 6), "kind": "timeout",
                               "detail": f"mission not finished after {t:.0f} s (at item "
                                         f"{g.current}, {g.items_reached} of {g.items_total} "
                                         "reached)"})
        crashed = self.crash_reason is not None
        last = mon.samples[-1] if mon.n else None
        reached = self._earlier + ([] if self.holding else list(g.reached))
        if mon.crash is not None and last is not None:  # the flight ended at the impact
            t = float(last[0])
            final = (float(last[1]), float(last[2]), float(last[3]))
            # the monitor sees the impact up to a batch late: nothing after it was reached
            reached = [r for r in reached if r[1] <= t]
        else:
            final = (self.state.x, self.state.y, self.state.z)
        earlier = len({s for s, _ in self._earlier})
        return FlightReport(
            vehicle=self.kind, link=link,
            completed=bool(g.finished and not crashed and not self.holding),
            crashed=crashed, items_reached=earlier + len({s for s, _ in reached[len(
                self._earlier):]}), items_total=earlier + g.items_total, sim_time_s=round(t, 6),
            wall_time_s=round(wall_time, 6),
            speedup=round(t / wall_time, 3) if wall_time > 0 else 0.0,
            violations=violations, crash_reason=self.crash_reason,
            reached=reached, samples=mon.samples.copy(), planned=self.planned.copy(),
            final=final, min_moving_clearance_m=(self.moving.min_clearance_m
                                                 if self.moving is not None else None),
            replans=list(self.companion.replans) if self.companion is not None else [],
            **summ)


def fly(mission: fm.Mission, scenario: Scenario, vehicle: str | None = None,
        wind: Wind | None = None, *, link: str = "none", max_time: float | None = None,
        rate_hz: float | None = None, progress: Callable[[int, int], None] | None = None,
        replan: str | None = None, latency: float | None = None) -> FlightReport:
    """Fly ``mission`` in the scenario's world straight in JSBSim; the report of docs/formats.md §3.

    ``vehicle`` defaults to the scenario's; ``max_time`` (simulated seconds) defaults to a
    generous bound from the mission's length. ``replan`` (default: the scenario's
    ``[mission] replan``) is the companion's planner, or "none"; ``latency`` the seconds a
    re-plan takes to act (default: the planner's wall time, :mod:`sim.companion`).
    """
    if link != "none":
        raise UserError(f"--link {link}: only 'none' flies without the endpoint here")
    wall0 = time.perf_counter()
    f = Flight(mission, scenario, vehicle, wind, rate_hz=rate_hz)
    from sim.companion_flight import companion_for

    f.companion = companion_for(scenario, replan, latency)
    t_max = max_time if max_time is not None else f.estimate_duration()
    total = int(math.ceil(t_max))
    tick = f.tick
    n = 0
    while not f.done and f.state.t < t_max:
        tick()
        n += 1
        if progress is not None and n % 200 == 0:
            progress(min(int(f.state.t), total), total)
    wall = time.perf_counter() - wall0
    if progress is not None:
        progress(total, total)
    return f.report(link, wall, timed_out=not f.done)
