"""Scenario files (``docs/formats.md`` §1): TOML -> validated, frozen dataclasses -> a
:class:`World`.

Every problem is reported as one line ``FILE: KEY: reason`` (a :class:`ScenarioError`).
Units: metres, metres per second, degrees for geodetic coordinates.

(Over 450 lines: the reader of every key of the format, its bounds and its one-line errors
are kept in one place, next to the dataclasses they fill.)
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np

from planner import files, local_frame, movingai, tracking
from planner.api import algorithms, get_algorithm, make_params, option_kinds
from planner.errors import BadOption, PlanningError, ScenarioError
from planner.lattice import Constraints
from planner.moving import MovingObstacle
from planner.obstacles import KINDS, Box, Cylinder, Hill, Obstacle, Polygon, Sphere
from planner.scenario_moving import check_start, parse_moving
from planner.wind import CALM, Wind
from planner.world import BYTES_PER_NODE, Origin, World, rasterise

MAX_NODES = 20_000_000  # ~0.8 GB of working arrays; larger worlds are refused up front
DEFAULT_2D_ALTITUDE = 20.0
# Every number of a scenario is bounded, so that nothing derived from it (squares, node
# indices, extents) overflows or loses its meaning: lengths within 10 000 km (a quarter of
# the Earth's circumference; the world itself spans at most local_frame.MAX_EXTENT_M), nodes
# from 1 mm (finer than any vehicle knows its position) to 10 km apart, speeds up to
# 1 000 m/s (three times the speed of sound).
MAX_METRES = 1e7
MIN_RESOLUTION, MAX_RESOLUTION = 1e-3, 1e4
MAX_SPEED = 1000.0
MIN_LENGTH = 1e-3  # a radius or a hill's sigma: below a millimetre its square underflows


class VehicleKind(StrEnum):
    """The simulated airframes: the JSBSim F450 and c172x (the value is the scenario's
    ``vehicle`` string, so a kind compares equal to its name)."""

    MULTIROTOR = "multirotor"
    FIXED_WING = "fixed-wing"


@dataclass(frozen=True)
class Mission:
    """What is asked: start and goal (metres), and the constraints of Eqs. (19)-(21)."""

    start: tuple[float, ...]
    goal: tuple[float, ...]
    h_min: float = 0.0
    h_max: float = 120.0
    v_max: float = 12.0
    d_min: float = 0.0
    vehicle: str = VehicleKind.MULTIROTOR
    cruise_speed: float = 10.0
    altitude: float | None = None  # 2-D scenarios: flight altitude above home
    margin: float | None = None  # m added to d_min for planning; None: the vehicle's default
    wind: Wind = CALM  # the wind the mission is checked for and flown in
    max_duration: float = 3600.0  # s: the longest flight the check accepts
    sensor_range: float = 60.0  # m: moving (and unknown) obstacles are seen within it
    replan: str = "none"  # the planner used in flight (an algorithm of planner.api) or "none"

    @property
    def constraints(self) -> Constraints:
        """Eqs. (19)-(21) as the paper states them (d_min itself)."""
        return Constraints(self.h_min, self.h_max, self.d_min, self.v_max)

    @property
    def margin_m(self) -> float:
        """What the planner keeps beyond d_min so that the flown track keeps d_min: the
        scenario's ``margin``, else the vehicle's tracking envelope at its cruise speed in the
        scenario's wind, at the sharpest turn measured (:func:`planner.tracking.default_margin`).
        """
        if self.margin is not None:
            return self.margin
        return tracking.default_margin(self.vehicle, self.cruise_speed, self.wind.speed)

    @property
    def flight_constraints(self) -> Constraints:
        """The constraints a mission planned for this scenario must keep: d_min + margin."""
        return Constraints(self.h_min, self.h_max, self.d_min + self.margin_m, self.v_max)


@dataclass(frozen=True)
class PlannerDefaults:
    """The ``[planner]`` table: the algorithm and seed of ``uavtp plan``; every other key is an
    option of that algorithm, checked by its parameter class when the file is read."""

    algorithm: str = "aco-apf"
    seed: int = 1
    options: dict[str, Any] = field(default_factory=dict)

    def as_options(self) -> dict[str, Any]:
        """The options given in the file, ready for ``plan()``."""
        return dict(self.options)


@dataclass(frozen=True, eq=False)
class Scenario:
    source: str
    world: World
    mission: Mission
    planner: PlannerDefaults
    moving: tuple[MovingObstacle, ...] = ()  # [[moving]] tables, in file order

    @property
    def constraints(self) -> Constraints:
        return self.mission.constraints

    @property
    def start_node(self) -> tuple[int, ...]:
        return _node(self.world, self.mission.start)

    @property
    def goal_node(self) -> tuple[int, ...]:
        return _node(self.world, self.mission.goal)


def _node(world: World, p: tuple[float, ...]) -> tuple[int, ...]:
    n = world.node_of(np.array(p))
    assert n is not None  # guaranteed by validation
    return n


# ---------------------------------------------------------------------------------------------
class _Reader:
    """Typed access to a TOML table, raising one-line ScenarioErrors."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, reason: str) -> ScenarioError:
        # keys come from the file: escape line breaks and other control characters so the
        # message stays on one line
        key = "".join(c if c.isprintable() else repr(c)[1:-1] for c in key)
        return ScenarioError(self.source, key, reason)

    def table(self, data: dict, name: str, required: bool = False) -> dict:
        v = data.get(name)
        if v is None:
            if required:
                raise self.fail(name, "missing table")
            return {}
        if not isinstance(v, dict):
            raise self.fail(name, f"must be a table, got {_tname(v)}")
        return v

    def no_unknown(self, t: dict, prefix: str, allowed: set[str]) -> None:
        for k in t:
            if k not in allowed:
                raise self.fail(f"{prefix}.{k}" if prefix else k,
                                f"unknown key (expected one of: {', '.join(sorted(allowed))})")

    def given(self, t: dict, key: str, prefix: str, default: Any) -> bool:
        """Whether ``key`` is in ``t``; a missing key without a default is an error."""
        if key in t:
            return True
        if default is ...:
            raise self.fail(f"{prefix}.{key}", "missing key")
        return False

    def number(self, t: dict, key: str, prefix: str, default: Any = ..., *, lo: float | None = None,
               hi: float | None = None, lo_open: bool = False) -> float:
        if not self.given(t, key, prefix, default):
            return default
        return self.check_number(t[key], f"{prefix}.{key}", lo=lo, hi=hi, lo_open=lo_open)

    def check_number(self, v: Any, name: str, *, lo: float | None = None, hi: float | None = None,
                     lo_open: bool = False) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.fail(name, f"must be a number, got {_tname(v)}")
        if isinstance(v, int) and abs(v) > MAX_METRES:  # before float(): it may overflow
            raise self.fail(name, f"must be within +-{_g(MAX_METRES)}, got {_int_text(v)}")
        v = float(v)
        if not math.isfinite(v):
            raise self.fail(name, f"must be finite, got {v}")
        if abs(v) > MAX_METRES:
            raise self.fail(name, f"must be within +-{_g(MAX_METRES)}, got {_g(v)}")
        if lo is not None and (v < lo or (lo_open and v == lo)):
            raise self.fail(name, f"must be {'>' if lo_open else '>='} {_g(lo)}, got {_g(v)}")
        if hi is not None and v > hi:
            raise self.fail(name, f"must be <= {_g(hi)}, got {_g(v)}")
        return v

    def integer(self, t: dict, key: str, prefix: str, default: Any = ..., *, lo: int = 0,
                hi: int | None = None) -> int:
        if not self.given(t, key, prefix, default):
            return default
        name, v = f"{prefix}.{key}", t[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail(name, f"must be an integer, got {_tname(v)}")
        if v < lo or (hi is not None and v > hi):
            raise self.fail(name, f"must be in [{lo}, {hi if hi is not None else 'inf'}], got "
                            f"{_int_text(v)}")
        return v

    def vector(self, t: dict, key: str, prefix: str, lengths: tuple[int, ...],
               default: Any = ...) -> tuple[float, ...]:
        if not self.given(t, key, prefix, default):
            return default
        name, v = f"{prefix}.{key}", t[key]
        if not isinstance(v, list):
            raise self.fail(name, f"must be an array of {_or(lengths)} numbers, got {_tname(v)}")
        if len(v) not in lengths:
            raise self.fail(name, f"must have {_or(lengths)} values, got {len(v)}")
        return tuple(self.check_number(x, f"{name}[{i}]") for i, x in enumerate(v))

    def string(self, t: dict, key: str, prefix: str, default: Any = ...,
               choices: tuple[str, ...] | None = None) -> str:
        if not self.given(t, key, prefix, default):
            return default
        name, v = f"{prefix}.{key}", t[key]
        if not isinstance(v, str):
            raise self.fail(name, f"must be a string, got {_tname(v)}")
        if choices and v not in choices:
            raise self.fail(name, f"must be one of {', '.join(choices)}; got {v!r}")
        return v


def _tname(v: Any) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
            list: "an array", dict: "a table"}.get(type(v), type(v).__name__)


def _g(v: float) -> str:
    return f"{v:g}"


def _int_text(v: int) -> str:
    """An integer for a message: its digits, or how many there are when that is too many."""
    if v.bit_length() <= 64:
        return str(v)
    digits = math.floor(v.bit_length() * math.log10(2)) + 1  # str() of a huge int may refuse
    return f"{'-' if v < 0 else ''}an integer of about {digits} digits"


def _or(lengths: tuple[int, ...]) -> str:
    return " or ".join(str(n) for n in lengths)


# ---------------------------------------------------------------------------------------------
def load_scenario(path: str | Path) -> Scenario:
    """Read, validate and build a scenario file."""
    path = Path(path)
    src = str(path)
    text = files.read_user_text(path, files.SCENARIO, ScenarioError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(src, "", f"invalid TOML: {e}") from None
    except ValueError as e:  # an integer of more than 4300 digits (Python's int limit)
        raise ScenarioError(src, "", f"invalid TOML: {str(e).split(';')[0]}") from None
    except RecursionError:  # tomllib reads nested arrays and tables recursively
        raise ScenarioError(src, "", "invalid TOML: arrays or tables nested too deeply") from None
    return parse_scenario(data, src, path.parent)


def parse_scenario(data: dict, source: str = "<scenario>", base_dir: Path | None = None
                   ) -> Scenario:
    """Validate a parsed TOML document and build its world."""
    rd = _Reader(source)
    rd.no_unknown(data, "", {"world", "obstacle", "moving", "mission", "planner"})
    w = rd.table(data, "world", required=True)
    rd.no_unknown(w, "world", {"origin", "size", "resolution", "map"})

    # origin
    o = rd.table(w, "origin") if "origin" in w else None
    if o is not None:
        rd.no_unknown(o, "world.origin", {"lat", "lon", "alt"})
        origin = Origin(rd.number(o, "lat", "world.origin", lo=-90, hi=90),
                        rd.number(o, "lon", "world.origin", lo=-180, hi=180),
                        rd.number(o, "alt", "world.origin", lo=-500, hi=10000))
    else:
        origin = Origin()

    resolution = rd.number(w, "resolution", "world", lo=0, lo_open=True, hi=MAX_RESOLUTION)
    if resolution < MIN_RESOLUTION:
        raise rd.fail("world.resolution", f"{_g(resolution)} m is finer than the "
                      f"{_g(MIN_RESOLUTION)} m a world's nodes may be apart")

    # map
    map_occ, map_name = None, None
    if "map" in w:
        name = rd.string(w, "map", "world")
        mp = (base_dir or Path(".")) / name
        if mp.suffix not in (".map", ".3dmap"):
            raise rd.fail("world.map", f"{name!r}: expected a Moving AI .map or .3dmap file")
        _check_map_file(rd, mp)
        declared = movingai.declared_shape(mp)
        if declared is not None:  # before reading it: a few bytes can declare any size
            _check_nodes(rd, "world.map", declared)
        map_occ = movingai.read_map(mp) if mp.suffix == ".map" else movingai.read_3dmap(mp)
        map_name = name

    # size
    if "size" in w:
        v = w["size"]
        if not isinstance(v, list) or len(v) not in (2, 3):
            raise rd.fail("world.size", "must be an array of 2 or 3 integers [nx, ny(, nz)]")
        for i, n in enumerate(v):
            if isinstance(n, bool) or not isinstance(n, int):
                raise rd.fail(f"world.size[{i}]", f"must be an integer, got {_tname(n)}")
            if n < 1:
                raise rd.fail(f"world.size[{i}]", f"must be >= 1, got {_int_text(n)}")
        size = tuple(v)
        if map_occ is not None and size != map_occ.shape:
            raise rd.fail("world.size",
                          f"{list(size)} does not match the map's {list(map_occ.shape)}")
    elif map_occ is not None:
        size = map_occ.shape
    else:
        raise rd.fail("world.size", "missing key")
    _check_nodes(rd, "world.size", size)
    ndim = len(size)

    # mission (altitude is needed to rasterise a 2-D world)
    m = rd.table(data, "mission", required=True)
    rd.no_unknown(m, "mission", {"start", "goal", "h_min", "h_max", "v_max", "d_min", "vehicle",
                                 "cruise_speed", "altitude", "margin", "wind", "max_duration",
                                 "sensor_range", "replan"})
    mission = _mission(rd, m, ndim)
    _check_frame(rd, origin, "origin" in w, size, resolution, mission)

    # obstacles
    obs_raw = data.get("obstacle", [])
    if not isinstance(obs_raw, list):
        raise rd.fail("obstacle", "must be an array of tables ([[obstacle]])")
    obstacles = tuple(_obstacle(rd, t, n, ndim) for n, t in enumerate(obs_raw, start=1))
    moving = parse_moving(rd, data.get("moving", []), ndim, _obstacle, MAX_SPEED)

    # planner
    p = rd.table(data, "planner")
    planner = _planner(rd, p)

    occupied = rasterise(size, resolution, obstacles, mission.altitude)
    if map_occ is not None:
        occupied |= map_occ
    world = World(occupied, resolution, origin, obstacles, mission.altitude, map_name, map_occ)
    _check_endpoint(rd, world, mission, "start")
    _check_endpoint(rd, world, mission, "goal")
    check_start(source, moving, world.xyz(np.array([_node(world, mission.start)]))[0],
                mission.d_min)
    return Scenario(source, world, mission, planner, moving)


def _check_map_file(rd: _Reader, path: Path) -> None:
    """Refuse a ``world.map`` that is not a regular file within the size of a map (a device
    or a FIFO is never opened)."""
    def map_error(src: str, key: str, reason: str) -> ScenarioError:
        if reason.startswith("no such file"):
            return rd.fail("world.map", f"map file {src!r} does not exist")
        return rd.fail("world.map", f"map file {src!r}: {reason}")

    files.check_input(path, files.MAP, map_error)


def _check_nodes(rd: _Reader, key: str, size: tuple[int, ...]) -> None:
    """Refuse a world of more than MAX_NODES nodes, with the memory it would take."""
    nodes = math.prod(size)  # Python integers: no overflow
    if nodes > MAX_NODES:
        if nodes.bit_length() < 1000:  # a float holds it and its memory
            count, gb = f"{nodes:.3g}", f"{nodes * BYTES_PER_NODE / 1e9:,.1f}"
        else:
            exp = math.floor(nodes.bit_length() * math.log10(2))
            count, gb = f"about 1e{exp}", f"1e{exp - 7}"
        raise rd.fail(key, f"{count} nodes exceed the limit of {MAX_NODES:,} "
                      f"(would need about {gb} GB); use a coarser resolution")


def _check_frame(rd: _Reader, origin: Origin, given: bool, size: tuple[int, ...],
                 resolution: float, mission: Mission) -> None:
    """Refuse an origin where the world's local east-north-up frame does not hold
    (:mod:`planner.local_frame`: a pole, longitude +-180, too large, altitudes)."""
    extent = tuple((n - 1) * resolution for n in size)
    if len(size) == 3:
        band = (max(mission.h_min, 0.0), max(min(mission.h_max, extent[2]), 0.0))
    else:
        band = (mission.altitude, mission.altitude)
    why = local_frame.frame_problem(origin.lat, origin.lon, origin.alt, extent, band)
    if why:
        raise rd.fail("world.origin" if given else "world", why)


def _mission(rd: _Reader, m: dict, ndim: int) -> Mission:
    start = rd.vector(m, "start", "mission", (ndim,))
    goal = rd.vector(m, "goal", "mission", (ndim,))
    h_min = rd.number(m, "h_min", "mission", 0.0)
    h_max = rd.number(m, "h_max", "mission", 120.0)
    if h_min >= h_max:
        raise rd.fail("mission.h_min", f"must be below h_max ({_g(h_min)} >= {_g(h_max)})")
    v_max = rd.number(m, "v_max", "mission", 12.0, lo=0, lo_open=True, hi=MAX_SPEED)
    d_min = rd.number(m, "d_min", "mission", 0.0, lo=0)
    vehicle = VehicleKind(rd.string(m, "vehicle", "mission", VehicleKind.MULTIROTOR,
                                       tuple(VehicleKind)))
    cruise = rd.number(m, "cruise_speed", "mission", min(10.0, v_max), lo=0, lo_open=True)
    if cruise > v_max:
        raise rd.fail("mission.cruise_speed", f"{_g(cruise)} m/s exceeds v_max ({_g(v_max)} m/s)")
    altitude = None
    if ndim == 2:
        altitude = rd.number(m, "altitude", "mission", min(max(DEFAULT_2D_ALTITUDE, h_min), h_max))
        if not h_min <= altitude <= h_max:
            raise rd.fail("mission.altitude",
                          f"{_g(altitude)} m is outside [h_min, h_max] = "
                          f"[{_g(h_min)}, {_g(h_max)}]")
    elif "altitude" in m:
        raise rd.fail("mission.altitude", "only for 2-D worlds (a 3-D start/goal has its own z)")
    margin = rd.number(m, "margin", "mission", None, lo=0)
    wind = CALM
    if "wind" in m:
        if not isinstance(m["wind"], str):
            raise rd.fail("mission.wind", f"must be a string like \"6@270\", got "
                          f"{_tname(m['wind'])}")
        try:
            wind = Wind.parse(m["wind"])
        except ValueError as e:
            raise rd.fail("mission.wind", str(e)) from None
    max_duration = rd.number(m, "max_duration", "mission", 3600.0, lo=0, lo_open=True)
    sensor_range = rd.number(m, "sensor_range", "mission", 60.0, lo=0, lo_open=True)
    replan = rd.string(m, "replan", "mission", "none", ("none", *algorithms()))
    out = Mission(start, goal, h_min, h_max, v_max, d_min, vehicle, cruise, altitude, margin,
                  wind, max_duration, sensor_range, replan)
    if margin is None:  # the default comes from the measured envelope: it must cover this
        try:
            _ = out.margin_m
        except ValueError as e:
            raise rd.fail("mission.wind" if wind.speed else "mission.cruise_speed",
                          f"{e}; give [mission] margin to plan anyway") from None
    return out


_OBSTACLE_KEYS = {
    "box": {"min", "max"},
    "cylinder": {"center", "radius", "z"},
    "sphere": {"center", "radius"},
    "polygon": {"vertices", "z"},
    "hill": {"center", "height", "sigma"},
}


def _obstacle(rd: _Reader, t: Any, n: int, ndim: int, table: str = "obstacle",
              extra: frozenset[str] = frozenset()) -> Obstacle:
    """The shape of an ``[[obstacle]]`` (or, with ``table`` and its ``extra`` keys, of a
    ``[[moving]]``) table."""
    key = f"{table} #{n}"
    if not isinstance(t, dict):
        raise rd.fail(key, f"must be a table, got {_tname(t)}")
    kind = t.get("kind")
    if kind is None:
        raise rd.fail(f"{key}.kind", "missing key")
    if not isinstance(kind, str):
        raise rd.fail(f"{key}.kind", f"must be a string, got {_tname(kind)}")
    if kind not in KINDS:
        raise rd.fail(f"{key}.kind", f"unknown obstacle kind {kind!r} "
                      f"(expected one of: {', '.join(KINDS)})")
    pre = f"{key} ({kind})"
    rd.no_unknown(t, pre, _OBSTACLE_KEYS[kind] | {"kind", "name"} | extra)
    name = rd.string(t, "name", pre, "")
    dims = (2, 3) if ndim == 2 else (3,)

    def zrange() -> tuple[float, float] | None:
        if "z" not in t:
            return None
        z = rd.vector(t, "z", pre, (2,))
        if z[0] > z[1]:
            raise rd.fail(f"{pre}.z", f"z0 must be <= z1, got {list(z)}")
        return z

    if kind == "box":
        lo, hi = rd.vector(t, "min", pre, dims), rd.vector(t, "max", pre, dims)
        if len(lo) != len(hi):
            raise rd.fail(f"{pre}.max", f"has {len(hi)} values but min has {len(lo)}")
        for i, (a, b) in enumerate(zip(lo, hi, strict=True)):
            if a > b:
                raise rd.fail(f"{pre}.max[{i}]", f"must be >= min[{i}] ({_g(b)} < {_g(a)})")
        return Box(lo, hi, name)
    if kind == "cylinder":
        c = rd.vector(t, "center", pre, (2,))
        r = _length(rd, t, "radius", pre)
        return Cylinder(c, r, zrange(), name)
    if kind == "sphere":
        c = rd.vector(t, "center", pre, dims)
        r = _length(rd, t, "radius", pre)
        return Sphere(c, r, name)
    if kind == "polygon":
        v = t.get("vertices")
        if not isinstance(v, list) or len(v) < 3:
            raise rd.fail(f"{pre}.vertices", "must be an array of at least 3 [x, y] pairs")
        verts = tuple(rd.vector({"v": p}, "v", f"{pre}.vertices[{i}]", (2,)) for i, p in
                      enumerate(v))
        xs, ys = np.array(verts).T
        if abs(np.dot(xs, np.roll(ys, -1)) - np.dot(ys, np.roll(xs, -1))) < 1e-12:
            raise rd.fail(f"{pre}.vertices", "polygon has zero area")
        return Polygon(verts, zrange(), name)
    c = rd.vector(t, "center", pre, (2,))
    return Hill(c, rd.number(t, "height", pre, lo=0, lo_open=True), _length(rd, t, "sigma", pre),
                name)


def _length(rd: _Reader, t: dict, key: str, prefix: str) -> float:
    """A radius or a width: > 0, and at least :data:`MIN_LENGTH` (it is squared)."""
    v = rd.number(t, key, prefix, lo=0, lo_open=True)
    if v < MIN_LENGTH:
        raise rd.fail(f"{prefix}.{key}", f"must be at least {_g(MIN_LENGTH)} m, got {_g(v)}")
    return v


MAX_OPTION_INT = 2**31 - 1  # the planners' kernels count in 32-bit integers


def option_value_problem(v: Any) -> str | None:
    """Why ``v`` cannot be the value of an algorithm option (from a file or the command
    line), before any conversion: a number that is not finite or an integer beyond 32 bits;
    None when the algorithm's own limits decide."""
    if isinstance(v, float) and not math.isfinite(v):
        return f"must be finite, got {v}"
    if _is_int(v) and abs(v) > MAX_OPTION_INT:
        return f"must be within +-{MAX_OPTION_INT}, got {_int_text(v)}"
    return None


def _planner(rd: _Reader, p: dict) -> PlannerDefaults:
    algorithm = rd.string(p, "algorithm", "planner", "aco-apf")
    seed = rd.integer(p, "seed", "planner", 1, lo=0, hi=2**32 - 1)
    options = {}
    for k, v in p.items():
        if k in ("algorithm", "seed"):
            continue
        if not isinstance(v, bool | int | float | str):
            raise rd.fail(f"planner.{k}", f"options must be numbers, booleans or strings, got "
                          f"{_tname(v)}")
        why = option_value_problem(v)
        if why:
            raise rd.fail(f"planner.{k}", why)
        options[k] = v
    try:
        cls = get_algorithm(algorithm)[1]
    except PlanningError as e:  # an unknown algorithm
        raise rd.fail("planner.algorithm", str(e)) from None
    try:
        make_params(cls, options, algorithm)
    except BadOption as e:
        raise rd.fail(f"planner.{e.key}", e.reason) from None
    except PlanningError as e:  # a limit that names no option
        raise rd.fail("planner", str(e)) from None
    # a whole number where the option is a real one is read as a float (alpha = 2 is 2.0)
    kinds = option_kinds(cls) if cls else {}
    options = {k: float(v) if _is_int(v) and int not in kinds[k] and float in kinds[k] else v
               for k, v in options.items()}
    return PlannerDefaults(algorithm, seed, options)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _check_endpoint(rd: _Reader, world: World, mission: Mission, which: str) -> None:
    key = f"mission.{which}"
    p = np.array(getattr(mission, which))
    if not world.in_bounds(p[None])[0]:
        ext = [_g(v) for v in world.extent]
        raise rd.fail(key, f"{_fmt(p)} is outside the world (0..{', 0..'.join(ext)} m)")
    node = world.node_of(p)
    if node is None:
        near = np.rint(p / world.resolution) * world.resolution
        raise rd.fail(key, f"{_fmt(p)} is not on a lattice node (resolution "
                      f"{_g(world.resolution)} m); the nearest node is {_fmt(near)}")
    if world.occupied[node]:
        raise rd.fail(key, f"inside {world.obstacle_at(node)}")
    z = p[2] if world.ndim == 3 else mission.altitude
    if z < mission.h_min - 1e-9:
        raise rd.fail(key, f"z = {_g(z)} m is below h_min = {_g(mission.h_min)} m")
    if z > mission.h_max + 1e-9:
        raise rd.fail(key, f"z = {_g(z)} m is above h_max = {_g(mission.h_max)} m")
    c = float(world.clearance[node])
    if c < mission.d_min:
        d, near_node = world.nearest_occupied(p)
        raise rd.fail(key, f"only {_g(round(c, 3))} m from {world.obstacle_at(near_node)}, "
                      f"d_min is {_g(mission.d_min)} m")


def _fmt(p: np.ndarray) -> str:
    return "(" + ", ".join(_g(round(float(v), 6)) for v in p) + ")"
