"""The nominal flight of a mission in the simulator: the path and manoeuvres that
:func:`flight.flown.predict` gives, built the way the feasibility check builds them
(:mod:`flight.feasibility`: the same item positions, flight order, start, home, ground and
airframe), so that a flight is measured against the path the check tested.

* Items become :class:`flight.flown.Manoeuvre` rows (:func:`manoeuvres`); one the simulator
  cannot fly or a DO_JUMP PX4 cannot follow is a one-line :class:`planner.errors.UserError`
  naming the item, before anything is flown (and, for the guidance, a fixed-wing speed
  outside its airspeeds: :func:`check_airspeeds`).
* From the ground (no :class:`flight.feasibility.StartState`): the flight starts where the
  check says, at the takeoff item (or home) on the ground, a fixed-wing in the air at its
  first position item's altitude, and that point is home (:func:`standing_start`); in the
  air, from the state given, at its ``current`` item with its jump counters.
* The airframe is the check's: PX4's default speed (MPC_XY_CRUISE, FW_AIRSPD_TRIM) before
  any DO_CHANGE_SPEED, v_max the scenario's, the climb and sink rates of
  :func:`flight.px4_params.climb_rates`, the turn radius at ``FW_BANK_DEG``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace

import numpy as np

from flight import flown, px4_params
from flight import mission as fm
from flight.feasibility import FW_BANK_DEG, StartState, redirect_swing
from flight.implied_takeoff import implied_climb, with_implied_takeoff
from flight.sequence import DO_JUMP, SequenceError, Sequencer, flight_order, jump_problem
from planner.errors import UserError
from planner.scenario import Scenario, VehicleKind
from planner.shaping import turn_radius
from planner.world import World
from sim.vehicle import Vec3, terrain_of

Position = Callable[[fm.MissionItem], Vec3]
Ground = Callable[[float, float], float]


def item_position(world: World, home_alt: float) -> Position:
    """An item's ENU position as the check computes it (``World.from_geodetic``; z above the
    world's origin: relative frames from home at ``home_alt`` AMSL, AMSL frames from sea
    level). Terrain frames, which the check refuses, count from home as relative ones."""
    o = world.origin.alt

    def position(it: fm.MissionItem) -> Vec3:
        x, y, _ = world.from_geodetic(np.array([[it.lat, it.lon, o]]))[0]
        z = fm.height_above_origin(it, home_alt, o)
        if not math.isfinite(z) and it.frame in fm.TERRAIN_FRAMES:
            z = float(it.z) + home_alt - o
        return (float(x), float(y), float(z))

    return position


def ground_of(world: World) -> Ground:
    """The height of the ground (the world's hills; 0 elsewhere) at (x, y), as the check
    takes it."""
    terrain = terrain_of(world)
    return terrain if terrain is not None else (lambda x, y: 0.0)


def airspeeds(kind: str) -> tuple[float, float]:
    """The airspeeds a fixed-wing flies (FW_AIRSPD_MIN, FW_AIRSPD_MAX; the check's)."""
    return px4_params.airspeeds(kind)


def airframe(kind: str, v_max: float, params: Mapping[str, float] | None = None
             ) -> flown.Airframe:
    """The check's airframe for ``kind`` under the scenario's ``v_max``: PX4's default speed
    (MPC_XY_CRUISE, FW_AIRSPD_TRIM), its climb and sink rates, the turn radius at the
    check's bank; from ``params`` (default: PX4's defaults)."""
    cruise, _ = px4_params.default_speed(kind, params)
    climb, sink = px4_params.climb_rates(kind, params)
    return flown.Airframe(kind, cruise, v_max, climb, sink,
                          lambda v: turn_radius(max(v, 1e-3), FW_BANK_DEG),
                          px4_params.altitude_acceptance(kind, params))


def leg_speed(kind: str, speed: float, v_max: float) -> float:
    """The speed a DO_CHANGE_SPEED of ``speed`` sets: capped at v_max (the check's rule)."""
    return min(speed, v_max)


def manoeuvres(items: tuple[fm.MissionItem, ...] | list[fm.MissionItem], position: Position,
               kind: str, params: Mapping[str, float], v_max: float
               ) -> dict[int, flown.Manoeuvre]:
    """Every item's manoeuvre by seq (DO_JUMPs are the sequencer's, not manoeuvres); a
    UserError for an item that cannot be flown as given."""
    out: dict[int, flown.Manoeuvre] = {}
    n = len(items)
    for it in items:
        if it.command == DO_JUMP:
            why = jump_problem(it, n)
            if why:
                raise UserError(f"item {it.seq}: {why}")
            continue
        try:
            m = flown.manoeuvre(it, position, kind, params)
        except flown.Unflyable as e:
            raise UserError(str(e)) from None
        if m.positional and not all(math.isfinite(c) for c in m.target):
            raise UserError(f"item {it.seq}: no position to fly to (frame {it.frame})")
        out[it.seq] = m
    return out


def check_airspeeds(plan: Mapping[int, flown.Manoeuvre], kind: str, v_max: float) -> None:
    """A UserError for a fixed-wing DO_CHANGE_SPEED outside the airspeeds it flies (the
    check refuses it; the guidance does not raise or lower it silently)."""
    if kind != VehicleKind.FIXED_WING:
        return
    lo, hi = airspeeds(kind)
    for m in plan.values():
        if m.kind == "speed" and m.speed > 0:
            v = leg_speed(kind, m.speed, v_max)
            if not lo - 1e-9 <= v <= hi + 1e-9:
                raise UserError(f"item {m.seq}: DO_CHANGE_SPEED to {m.speed:g} m/s: the "
                                f"fixed-wing flies {lo:g}..{hi:g} m/s (FW_AIRSPD_MIN.."
                                "FW_AIRSPD_MAX); it is not raised or lowered silently")


def order(items: tuple[fm.MissionItem, ...] | list[fm.MissionItem], start: int = 0,
          sequencer: Sequencer | None = None) -> list[fm.MissionItem]:
    """The items in the order PX4 flies them (:func:`flight.sequence.flight_order`); a
    UserError when the control flow cannot be followed."""
    try:
        return flight_order(items, start, sequencer)
    except SequenceError as e:
        raise UserError(str(e)) from None


def flown_part(plan: list[flown.Manoeuvre]) -> list[flown.Manoeuvre]:
    """The manoeuvres up to the one that ends the mission (a landing, an unlimited loiter,
    a return to launch): nothing after it is flown."""
    for i, m in enumerate(plan):
        if m.kind in ("land", "rtl") or (m.kind == "loiter" and m.hold_s == flown.FOREVER):
            return plan[:i + 1]
    return plan


def standing_start(plan: list[flown.Manoeuvre], kind: str, home_xy: tuple[float, float],
                   ground: Ground) -> Vec3:
    """Where the check starts a flight from the ground: at the first takeoff (or home), on
    the ground; a fixed-wing in the air at its first position item's altitude."""
    take = next((m for m in plan if m.kind == "takeoff"), None)
    x, y = (take.target[0], take.target[1]) if take is not None else home_xy
    if kind == VehicleKind.FIXED_WING:
        first = next((m for m in plan if m.positional), None)
        return (x, y, first.target[2] if first is not None else 0.0)
    return (x, y, ground(x, y))


def first_speed(plan: list[flown.Manoeuvre], kind: str, v_max: float,
                params: Mapping[str, float] | None = None) -> float:
    """The speed of the first leg: PX4's default until a DO_CHANGE_SPEED before it."""
    v = min(airframe(kind, v_max, params).cruise, v_max)
    for m in plan:
        if m.kind == "speed" and m.speed > 0:
            v = leg_speed(kind, m.speed, v_max)
        elif m.kind in ("goto", "loiter", "land", "rtl", "delay"):
            break
    return v


@dataclass
class Nominal:
    """A mission's nominal flight: the manoeuvres in flight order (each visit's ``seq``
    kept in ``seqs``), where it starts, home, and the prediction."""

    plan: list[flown.Manoeuvre]
    seqs: list[int]
    start: Vec3
    home: Vec3
    prediction: flown.Prediction
    ground: Ground
    climb: float | None = None  # PX4's climb first, to this z (flight.implied_takeoff)

    @property
    def polyline(self) -> np.ndarray:
        return self.prediction.polyline()


def nominal(mission: fm.Mission, scenario: Scenario, kind: str, *,
            start: StartState | None = None, by_visit: bool = False,
            params: Mapping[str, float] | None = None) -> Nominal:
    """The nominal flight of ``mission`` (see the module docstring). ``by_visit``: each
    predicted piece's ``seq`` is the index of its visit in the flight order (a DO_JUMP
    loop flies an item more than once), not the item's seq. UserError when an item cannot be
    flown."""
    world, m = scenario.world, scenario.mission
    p = params if params is not None else px4_params.defaults(kind)
    items = tuple(sorted(mission.items, key=lambda i: i.seq))
    position = item_position(world, mission.home[2])
    ms = manoeuvres(items, position, kind, p, m.v_max)
    visits = order(items, start.current if start else 0, start.sequencer if start else None)
    plan = [ms[it.seq] for it in visits]
    ground = ground_of(world)
    if start is None:
        hx, hy, _ = world.from_geodetic(np.array([[mission.home[0], mission.home[1],
                                                    world.origin.alt]]))[0]
        full = with_implied_takeoff(plan, kind, p, (hx, hy, ground(hx, hy)))
        home = here = standing_start(full, kind, (hx, hy), ground)
    else:
        full = plan
        here, home = tuple(start.position), tuple(start.home)
    fly = full
    if by_visit:  # an implied takeoff counts as the visit of the item it climbs to
        ks = np.cumsum([not x.implied for x in full]) - 1
        fly = [replace(x, seq=int(k) + x.implied) for k, x in zip(ks, full, strict=True)]
    turn = 0.0 if start is None else flown.IN_FLIGHT_TURN
    swing = 0.0 if start is None else redirect_swing(kind, start.speed)
    pred = flown.predict(fly, airframe(kind, m.v_max, p), p, here, home, ground, turn, swing)
    return Nominal(plan, [it.seq for it in visits], here, home, pred, ground,
                   implied_climb(full))
