"""The feasibility report: whether the flight a mission makes is safe, item by item, in words
a pilot understands.

It checks the flight, not the waypoint polyline: the items are taken in the order PX4 flies
them (:mod:`flight.sequence`, DO_JUMP loops unrolled), each becomes the manoeuvre PX4's
navigator flies (:mod:`flight.flown`), and the predicted path (corners cut inside the
acceptance radius, a fixed-wing's turns and loiter circles, the return to launch at
RTL_RETURN_ALT) is tested against the scenario with the vehicle's tracking envelope added to
d_min (:mod:`flight.flight_checks`). PX4's own rules come first (:mod:`flight.mission_rules`):
supported commands and frames, takeoff first and high enough, landing last, speeds within
v_max and the airframe's airspeeds, MIS_DIST_1WP / MIS_DIST_WPS. A fixed-wing must also make
each turn on its turn radius, each climb within FW_T_CLMB_MAX / FW_T_SINK_MAX, each loiter
circle at least its turn radius and the landing glide at FW_LND_ANG. A mission whose flight
lasts longer than the scenario's ``max_duration`` is refused.

Findings carry the MAVLink ``seq`` of the item they are about (``-1``: the mission as a
whole), the constraint they break (the names ``uavtp fly`` and ``uavtp replay`` use for
violations) and by how much. The same check is the vehicle's upload validator
(:func:`validator`), with the fence and rally lists the vehicle stores.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from flight import climb as fw_climb
from flight import flown, px4_params
from flight.flight_checks import FlightChecks
from flight.home import Home, ground_of, vehicle_home
from flight.implied_takeoff import with_implied_takeoff
from flight.mission import (
    AMSL_FRAMES,
    FENCE,
    MISSION,
    MISSION_TYPE_NAMES,
    NAV_RALLY_POINT,
    RALLY,
    RELATIVE_FRAMES,
    Mission,
    MissionItem,
    at_vehicle_home,
    fence_zones,
    height_above_origin,
    wire_problem,
)
from flight.mission_rules import Finding, item_rules
from flight.moving_check import check_moving
from flight.sequence import SequenceError, Sequencer, flight_order
from planner import tracking
from planner.errors import UserError
from planner.scenario import VehicleKind
from planner.shaping import turn_radius
from planner.world import Origin, World

FW_BANK_DEG = 30.0  # bank the turn-radius check assumes
MAX_DURATION_S = 3600.0  # a mission's flight, when the scenario sets no max_duration
FW_T_CLMB_MAX = px4_params.climb_rates(VehicleKind.FIXED_WING)[0]

__all__ = ["Finding", "Report", "check", "validator", "FW_BANK_DEG", "FW_T_CLMB_MAX"]


@dataclass
class Report:
    findings: list[Finding] = field(default_factory=list)
    vehicle: str = VehicleKind.MULTIROTOR
    prediction: flown.Prediction | None = None

    @property
    def errors(self) -> list[Finding]:
        return [f for f in self.findings if f.severity == "error"]

    @property
    def warnings(self) -> list[Finding]:
        return [f for f in self.findings if f.severity == "warning"]

    @property
    def feasible(self) -> bool:
        return not self.errors

    def codes(self) -> list[tuple[int, str]]:
        return [(f.item, f.code) for f in self.findings]

    def to_json(self) -> dict:
        """docs/formats.md §3: ``{"feasible": bool, "findings": [...]}`` (plus the predicted
        flight time when the flight could be predicted)."""
        out: dict = {"feasible": self.feasible, "findings": [f.to_json() for f in self.findings]}
        if self.prediction is not None:
            out["flight_time_s"] = round(self.prediction.duration_s, 1)
        return out


@dataclass(frozen=True)
class StartState:
    """Where a check starts from when the vehicle is already flying: its ENU position, the
    item it flies next (seq) and the navigator's jump counters."""

    position: tuple[float, float, float]
    home: tuple[float, float, float]  # where a return to launch goes (ENU)
    current: int
    sequencer: Sequencer | None = None
    speed: float = 0.0  # ground speed now (m/s): a new course swings out before it holds
    # a command's flight (RTL, reposition), checked as the mission that describes it: PX4's
    # mission rules (takeoff and landing items, first-waypoint distance) are not for it
    command: bool = False
    # seconds since arming: known moving obstacles are checked from then (None: not checked)
    time_s: float | None = None


def redirect_swing(vehicle: str, speed: float, bank_deg: float = FW_BANK_DEG) -> float:
    """How far (m) a vehicle flying at ``speed`` may swing off a new course set in flight
    before it holds it, beyond the tracking envelope of corners: a multicopter's stopping
    distance at MPC_ACC_HOR, a fixed-wing's turn diameter (it may have to turn about)."""
    if speed <= 0:
        return 0.0
    if vehicle == VehicleKind.FIXED_WING:
        return 2.0 * turn_radius(speed, bank_deg)
    return speed * speed / (2.0 * px4_params.defaults(vehicle)["MPC_ACC_HOR"])


class _Checker:
    def __init__(self, mission: Mission, scenario, vehicle: str, bank_deg: float,
                 params: Mapping[str, float], wind: float, start: StartState | None) -> None:
        self.m, self.scn, self.vehicle, self.bank = mission, scenario, vehicle, bank_deg
        self.params, self.wind, self.start = params, wind, start
        self.out: list[Finding] = []
        self.geo = scenario.world if scenario is not None else \
            World(np.zeros((1, 1), dtype=bool), 1.0, Origin(*mission.home))
        self.origin_alt = self.geo.origin.alt
        self.home = self._enu(mission.home[0], mission.home[1], mission.home[2] - self.origin_alt)
        self.prediction: flown.Prediction | None = None
        self._xy: dict | None = None

    def emit(self, f: Finding) -> None:
        self.out.append(f)

    def _enu(self, lat: float, lon: float, z: float) -> np.ndarray:
        xy = self.geo.from_geodetic(np.array([[lat, lon, self.origin_alt]]))[0, :2]
        return np.array([xy[0], xy[1], z])

    def position(self, it: MissionItem) -> np.ndarray:
        if self._xy is None:  # every item's plane position in one conversion
            items = self.m.items
            ll = np.array([[i.lat, i.lon, self.origin_alt] for i in items]).reshape(-1, 3)
            with np.errstate(all="ignore"):
                xy = self.geo.from_geodetic(ll)[:, :2] if len(ll) else np.zeros((0, 2))
            self._xy = {(i.seq, i.x, i.y): xy[k] for k, i in enumerate(items)}
        xy = self._xy.get((it.seq, it.x, it.y))
        if xy is None:
            return self._enu(it.lat, it.lon, height_above_origin(it, self.m.home[2],
                                                                  self.origin_alt))
        return np.array([xy[0], xy[1], height_above_origin(it, self.m.home[2],
                                                           self.origin_alt)])

    # -- the checks -------------------------------------------------------------------------
    def run(self) -> list[Finding]:
        v_max = self.scn.mission.v_max if self.scn is not None else math.inf
        manoeuvres = item_rules(self.m.items, self.vehicle, self.params, self.position, v_max,
                                self.emit, self.home,
                                px4_params.airspeeds(self.vehicle, self.params),
                                mission=not (self.start is not None and self.start.command))
        if manoeuvres is None:
            return self.out
        try:
            order = flight_order(self.m.items, self.start.current if self.start else 0,
                                 self.start.sequencer if self.start else None)
        except SequenceError as e:
            self.emit(Finding(e.item, "error", e.code, e.message))
            return self.out
        plan = [manoeuvres[it.seq] for it in order]
        if self.start is None:  # on the ground: PX4's climb first when there is no takeoff
            hx, hy = float(self.home[0]), float(self.home[1])
            g = ground_of(self.scn.world)(hx, hy) if self.scn is not None else 0.0
            plan = with_implied_takeoff(plan, self.vehicle, self.params, (hx, hy, g))
        self.default_speed(plan, v_max)
        pred = self.predict(plan, v_max)
        self.prediction = pred
        for seq in pred.never_flown:
            self.emit(Finding(seq, "warning", "never-flown", f"item {seq} is never flown: it "
                              "comes after an unlimited loiter or the landing"))
        checks = FlightChecks(pred, self.emit, self.vehicle, self.wind)
        try:
            zones = fence_zones(self.m.fence, self.geo.from_geodetic)
        except ValueError as e:
            self.emit(Finding(-1, "error", "fence-malformed", str(e), "geofence"))
            zones = []
        checks.fence(zones, self.home)
        if self.scn is not None:
            m = self.scn.mission
            try:  # the envelope the checks below use holds in this turbulence, or no track can
                tracking.check_turbulence(self.vehicle, m.wind.turbulence)
            except ValueError as e:
                self.emit(Finding(-1, "error", "untracked", f"{e}: the flight's track cannot "
                                  "be vouched for", "track"))
            checks.world(self.scn.world, m.d_min, m.h_min, m.h_max)
            t0 = 0.0 if self.start is None else self.start.time_s
            if t0 is not None:
                check_moving(pred, getattr(self.scn, "moving", ()), m.d_min,
                             self.scn.world.resolution, self.emit, self.vehicle, self.wind, t0)
            self.duration(pred, m.max_duration)
        else:
            self.duration(pred, MAX_DURATION_S)
        if self.vehicle == VehicleKind.FIXED_WING:
            self.fixed_wing(plan, pred)
        return self.out

    def airframe(self, v_max: float) -> flown.Airframe:
        cruise, _ = px4_params.default_speed(self.vehicle, self.params)
        climb, sink = px4_params.climb_rates(self.vehicle, self.params)
        return flown.Airframe(self.vehicle, cruise, v_max, climb, sink,
                              lambda v: turn_radius(max(v, 1e-3), self.bank),
                              px4_params.altitude_acceptance(self.vehicle, self.params))

    def predict(self, plan: list[flown.Manoeuvre], v_max: float) -> flown.Prediction:
        if self.start is not None:
            start = self.start.position
        else:
            start = self._standing_start(plan)
        ground = ground_of(self.scn.world) if self.scn is not None else None
        # from the ground, the return goes home (ENU), the point the vehicle armed at unless a
        # home was set elsewhere
        home = tuple(float(v) for v in self.home) if self.start is None else self.start.home
        turn, swing = 0.0, 0.0
        if self.start is not None:
            turn = flown.IN_FLIGHT_TURN
            swing = redirect_swing(self.vehicle, self.start.speed, self.bank)
        rally = tuple(tuple(float(c) for c in self._enu(
            it.lat, it.lon, height_above_origin(it, self.m.home[2], self.origin_alt)))
            for it in self.m.rally if it.command == NAV_RALLY_POINT)
        return flown.predict(plan, self.airframe(v_max), self.params, start, home, ground, turn,
                             swing, rally)

    def _standing_start(self, plan: list[flown.Manoeuvre]) -> tuple[float, float, float]:
        """Where the simulated vehicle starts: at the takeoff item (or home), on the ground;
        a fixed-wing in the air at its first position item's altitude."""
        take = next((m for m in plan if m.kind == "takeoff"), None)
        x, y = (take.target[0], take.target[1]) if take is not None else \
            (float(self.home[0]), float(self.home[1]))
        if self.vehicle == VehicleKind.FIXED_WING:
            first = next((m for m in plan if m.positional), None)
            return (x, y, first.target[2] if first is not None else 0.0)
        g = ground_of(self.scn.world)(x, y) if self.scn is not None else 0.0
        return (x, y, g)

    def default_speed(self, plan: list[flown.Manoeuvre], v_max: float) -> None:
        speed, name = px4_params.default_speed(self.vehicle, self.params)
        for m in plan:
            if m.kind == "speed" and m.speed > 0:
                return
            if m.kind in ("goto", "loiter", "land", "rtl") and speed > v_max + 1e-9:
                self.emit(Finding(m.seq, "error", "speed", f"item {m.seq}: no DO_CHANGE_SPEED "
                                  f"before this item, so the vehicle flies at its default "
                                  f"{speed:g} m/s ({name}), above v_max {v_max:g} m/s",
                                  "speed", speed - v_max))
                return

    def duration(self, pred: flown.Prediction, limit: float) -> None:
        t = pred.duration_s
        if t <= limit:
            return
        # the item that takes most of it, when one does (a hold, a timed loiter)
        longest = max(pred.pieces, key=lambda pc: pc.duration_s, default=None)
        seq, lead = -1, "the flight would take"
        if longest is not None and longest.duration_s > t / 2 and longest.seq >= 0:
            seq = longest.seq
            lead = f"item {seq}: its {longest.duration_s:.6g} s {longest.kind} makes the " \
                "flight take"
        self.emit(Finding(seq, "error", "duration", f"{lead} {t:.6g} s, more than the "
                          f"{limit:g} s allowed (max_duration)", "duration", t - limit))

    # -- fixed-wing ---------------------------------------------------------------------------
    def fixed_wing(self, plan: list[flown.Manoeuvre], pred: flown.Prediction) -> None:
        told: set[int] = set()  # an item flown as several orbits (loiter to altitude) once
        for pc in pred.pieces:
            if pc.kind == "orbit":
                r_turn = turn_radius(max(pc.speed, 1e-3), self.bank)
                r = pc.radius
                if r < r_turn - 1e-6 and pc.seq not in told:
                    told.add(pc.seq)
                    self.emit(Finding(pc.seq, "error", "loiter-radius", f"item {pc.seq}: a "
                                      f"loiter radius of {r:.0f} m is below the turn radius "
                                      f"{r_turn:.1f} m at {pc.speed:g} m/s", "turn",
                                      r_turn - r))
            if pc.kind == "leg" and len(pc.points) >= 2:
                self._climb(pc)
        self._turns(pred)
        self._landing(plan, pred)

    def _climb(self, pc: flown.Piece) -> None:
        a, b = pc.points[0], pc.points[-1]
        dxy = float(np.linalg.norm(b[:2] - a[:2]))
        dz = float(b[2] - a[2])
        if abs(dz) < 1e-6:
            return
        climb, sink = px4_params.climb_rates(VehicleKind.FIXED_WING, self.params)
        v = max(pc.speed, 1e-3)
        if dz > 0:
            # slower than trim the aircraft climbs less than FW_T_CLMB_MAX (flight.climb), and
            # a tailwind stretches the climb over more ground
            rate = fw_climb.climb_limit(v, self.params)
            why = f"FW_T_CLMB_MAX {climb:g} m/s" if rate == climb else \
                f"its measured climb {rate:.2f} m/s at that airspeed, below FW_T_CLMB_MAX " \
                f"{climb:g} m/s"
            ground = v + self.wind
        else:
            rate, why, ground = sink, f"FW_T_SINK_MAX {sink:g} m/s", v
        gmax = math.degrees(math.asin(min(1.0, rate / ground)))
        g = math.degrees(math.atan2(abs(dz), dxy))
        if g > gmax + 1e-6:
            verb = "climbs" if dz > 0 else "descends"
            wind = f" with {self.wind:g} m/s of wind behind it" if dz > 0 and self.wind > 0 else ""
            self.emit(Finding(pc.seq, "error", "climb-angle", f"item {pc.seq}: the leg to item "
                              f"{pc.seq} {verb} at {g:.1f} deg; at {v:g} m/s{wind} the aircraft "
                              f"{verb} at most {gmax:.1f} deg ({why})", "climb", g - gmax))

    def _turns(self, pred: flown.Prediction) -> None:
        """A vertex left sharp between two legs is a turn the legs had no room for."""
        legs = [pc for pc in pred.pieces if pc.kind == "leg" and len(pc.points) >= 2]
        for a, b in zip(legs[:-1], legs[1:], strict=True):
            if len(a.points) != 2 or np.linalg.norm(a.points[-1] - b.points[0]) > 1e-6:
                continue  # already an arc, or not adjacent
            turn = flown._heading_change(tuple(a.points[0]), tuple(a.points[-1]),
                                         tuple(b.points[-1]))
            if turn < 1.0:
                continue
            r = turn_radius(max(b.speed, 1e-3), self.bank)
            t = math.inf if turn > 179.0 else r * math.tan(math.radians(turn) / 2)
            la = float(np.linalg.norm(a.points[-1, :2] - a.points[0, :2]))
            lb = float(np.linalg.norm(b.points[-1, :2] - b.points[0, :2]))
            need = "cannot be flown" if math.isinf(t) else \
                f"needs {t:.1f} m of straight leg before and after it"
            self.emit(Finding(a.seq, "error", "turn-radius", f"item {a.seq}: a {turn:.0f} deg "
                              f"turn at {b.speed:g} m/s {need} (turn radius {r:.1f} m at "
                              f"{self.bank:g} deg bank), but the legs are {la:.1f} m and "
                              f"{lb:.1f} m long", "turn", None if math.isinf(t) else
                              t - min(la, lb)))

    def _landing(self, plan: list[flown.Manoeuvre], pred: flown.Prediction) -> None:
        lands = [pc for pc in pred.pieces if pc.kind == "descent"]
        legs = [pc for pc in pred.pieces if pc.kind == "leg"]
        if not lands or not legs:
            return
        d, into = lands[-1], [pc for pc in legs if pc.seq == lands[-1].seq]
        if not into:
            return
        start = into[-1].points[0]
        touch = d.points[-1]
        dxy = float(np.linalg.norm(touch[:2] - start[:2]))
        h = float(start[2] - touch[2])
        slope = math.degrees(math.atan2(h, dxy))
        lim = self.params["FW_LND_ANG"]
        if slope > lim + 1e-6:
            need = h / math.tan(math.radians(lim))
            self.emit(Finding(d.seq, "error", "landing-slope", f"item {d.seq}: fixed-wing "
                              f"landing descends {h:.0f} m over {dxy:.0f} m ({slope:.0f} deg); "
                              f"the glide slope is {lim:g} deg (FW_LND_ANG): the approach must "
                              f"start at least {need:.0f} m before the landing point", "climb",
                              slope - lim))


def check(mission: Mission, scenario=None, vehicle: str | None = None, *,
          bank_deg: float = FW_BANK_DEG, params: Mapping[str, float] | None = None,
          wind: float | None = None, start: StartState | None = None,
          home: Home | None = None) -> Report:
    """The feasibility report of ``mission`` (against ``scenario`` when given).

    ``vehicle`` overrides the scenario's, which overrides the mission's; ``params`` are PX4
    parameters over :func:`flight.px4_params.defaults` (e.g. a ``.params`` file's);
    ``wind`` the steady wind (m/s) the tracking envelope is taken at (default: the
    scenario's); ``start`` a vehicle already in the air; ``home`` the vehicle's home (lat,
    lon, alt AMSL), against a scenario by default where it arms for this mission
    (:func:`flight.home.vehicle_home`).
    """
    v = vehicle or (scenario.mission.vehicle if scenario is not None else mission.vehicle)
    if v not in tuple(VehicleKind):
        raise UserError(f"unknown vehicle {v!r} (expected one of: {', '.join(VehicleKind)})")
    p = {**px4_params.defaults(v), **params} if params is not None else px4_params.defaults(v)
    if wind is None:
        wind = scenario.mission.wind.speed if scenario is not None else 0.0
    note = None
    if home is None and scenario is not None:
        home = vehicle_home(mission.items, scenario)
    if home is not None:
        mission, note = at_vehicle_home(mission, home)
    c = _Checker(mission, scenario, v, bank_deg, p, wind, start)
    findings = c.run()
    if note is not None:
        findings.insert(0, Finding(-1, "warning", "home", note))
    return Report(findings, v, c.prediction)


# -- as the vehicle's upload validator ---------------------------------------------------------
_RESULT = {
    "UNSUPPORTED": ("unsupported-command",),
    "UNSUPPORTED_FRAME": ("unsupported-frame",),
    "INVALID_PARAM7": ("altitude-high", "altitude-low", "altitude-unknown", "takeoff-altitude",
                       "unused-param7"),
    "INVALID_PARAM2": ("speed", "speed-stall", "unused-param2"),
    "INVALID_PARAM1": ("do-jump", "loiter-radius", "unused-param1"),
    "INVALID_PARAM3": ("unused-param3",),
    "INVALID_PARAM4": ("unused-param4",),
    "INVALID_PARAM5_X": ("bad-position", "outside-world", "unused-param5"),
    "INVALID_PARAM6_Y": ("unused-param6",),
    "INVALID": ("mission-type", "invalid-value"),
    # safety breaches: the vehicle refuses to fly them
    "DENIED": ("clearance", "segment-clearance", "turn-clearance", "corner-clearance",
               "loiter-clearance", "rtl-clearance", "geofence", "geofence-home", "duration",
               "turn-radius", "climb-angle", "landing-slope", "moving-clearance"),
}
RESULT_OF_CODE = {code: getattr(mavlink, f"MAV_MISSION_{name}")
                  for name, codes in _RESULT.items() for code in codes}


def validator(home: Home | Callable[[tuple[MissionItem, ...]], Home], scenario=None,
              vehicle: str | None = None,
              stored: Callable[[], Mission] | None = None, *, wind: float | None = None,
              params: Mapping[str, float] | None = None
              ) -> Callable[[int, tuple[MissionItem, ...]], tuple[int, str]]:
    """A :class:`flight.mission_protocol.MissionServer` validator: an upload is refused with
    the first error's MAV_MISSION_RESULT (MAV_MISSION_INVALID by default) and message.

    ``stored()`` gives the lists the vehicle holds: a mission is checked with the stored fence,
    a fence with the stored mission (whichever arrives last completes the pair), so that what
    is accepted at upload is what ``uavtp check`` accepts for the same files. ``params``: the
    vehicle's PX4 parameters, read at each check (a live mapping follows its PARAM_SETs).
    ``home``: the vehicle's home, or what it will be for a mission's items (the vehicle's
    :meth:`sim.px4.autopilot.Autopilot` arms where the mission starts).
    """
    def home_for(items: tuple[MissionItem, ...]) -> Home:
        return home(items) if callable(home) else home

    def validate(mission_type: int, items: tuple[MissionItem, ...]) -> tuple[int, str]:
        if not items:
            return mavlink.MAV_MISSION_ACCEPTED, ""
        for it in items:
            why = wire_problem(it)
            if why:
                kind = MISSION_TYPE_NAMES.get(mission_type, "mission")
                return mavlink.MAV_MISSION_INVALID, f"{kind} item {it.seq}: {why}"
        held = stored() if stored is not None else Mission(home_for(()))
        if mission_type == MISSION:
            h = home_for(items)
            return _mission_verdict(Mission(h, items, fence=held.fence, rally=held.rally),
                                    scenario, vehicle, wind, params)
        if mission_type == FENCE:
            geo = scenario.world if scenario is not None else \
                World(np.zeros((1, 1), dtype=bool), 1.0, Origin(*home_for(())))
            try:
                fence_zones(items, geo.from_geodetic)
            except ValueError as e:
                return mavlink.MAV_MISSION_INVALID, str(e)
            if held.items:
                code, msg = _mission_verdict(Mission(home_for(held.items), held.items,
                                                     fence=items),
                                             scenario, vehicle, wind, params)
                if code != mavlink.MAV_MISSION_ACCEPTED:
                    return code, f"the stored mission would break this fence: {msg}"
        elif mission_type == RALLY:
            for it in items:
                if it.command != NAV_RALLY_POINT or it.frame not in RELATIVE_FRAMES | AMSL_FRAMES:
                    return mavlink.MAV_MISSION_UNSUPPORTED, f"rally item {it.seq}: command " \
                        f"{it.command} in frame {it.frame} is not a rally point"
        return mavlink.MAV_MISSION_ACCEPTED, ""
    return validate


def _mission_verdict(mission: Mission, scenario, vehicle: str | None, wind: float | None,
                     params: Mapping[str, float] | None = None) -> tuple[int, str]:
    report = check(mission, scenario, vehicle, wind=wind,
                   params=dict(params) if params is not None else None, home=mission.home)
    if report.errors:
        e = report.errors[0]
        return RESULT_OF_CODE.get(e.code, mavlink.MAV_MISSION_INVALID), e.message
    return mavlink.MAV_MISSION_ACCEPTED, ""

