"""The mission model: MAVLink ``MISSION_ITEM_INT`` items for mission, geofence and rally points.

Items mirror the wire message exactly (seq, frame, command, current, autocontinue, param1-4,
x/y as degrees * 1e7, z in metres, mission_type), so uploads, downloads and files round-trip
without loss. Geofence and rally points are items too, as in the MAVLink mission protocol
(fence vertices: 5001/5002 with param1 = vertex count, circles 5003/5004 with param1 = radius,
rally points 5100).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import pymap3d
from pymavlink.dialects.v20 import common as mavlink

from flight import px4_params
from flight.errors import MissionBuildError
from flight.geofence import Zone, self_intersecting, world_zones
from planner.scenario import VehicleKind
from planner.shaping import turn_radius

# MAVLink numbers by their pymavlink names (MAV_MISSION_TYPE, MAV_FRAME, MAV_CMD)
MISSION = mavlink.MAV_MISSION_TYPE_MISSION
FENCE = mavlink.MAV_MISSION_TYPE_FENCE
RALLY = mavlink.MAV_MISSION_TYPE_RALLY
MISSION_TYPE_NAMES = {MISSION: "mission", FENCE: "fence", RALLY: "rally"}

FRAME_GLOBAL = mavlink.MAV_FRAME_GLOBAL
FRAME_MISSION = mavlink.MAV_FRAME_MISSION
FRAME_GLOBAL_RELATIVE_ALT = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
FRAME_GLOBAL_INT = mavlink.MAV_FRAME_GLOBAL_INT
FRAME_GLOBAL_RELATIVE_ALT_INT = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
FRAME_GLOBAL_TERRAIN_ALT = mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT
FRAME_GLOBAL_TERRAIN_ALT_INT = mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT

NAV_WAYPOINT = mavlink.MAV_CMD_NAV_WAYPOINT
NAV_LOITER_UNLIM = mavlink.MAV_CMD_NAV_LOITER_UNLIM
NAV_LOITER_TURNS = mavlink.MAV_CMD_NAV_LOITER_TURNS
NAV_LOITER_TIME = mavlink.MAV_CMD_NAV_LOITER_TIME
NAV_RETURN_TO_LAUNCH = mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
NAV_LAND = mavlink.MAV_CMD_NAV_LAND
NAV_TAKEOFF = mavlink.MAV_CMD_NAV_TAKEOFF
NAV_LOITER_TO_ALT = mavlink.MAV_CMD_NAV_LOITER_TO_ALT
DO_CHANGE_SPEED = mavlink.MAV_CMD_DO_CHANGE_SPEED
NAV_FENCE_POLYGON_VERTEX_INCLUSION = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
NAV_FENCE_POLYGON_VERTEX_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
NAV_FENCE_CIRCLE_INCLUSION = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
NAV_FENCE_CIRCLE_EXCLUSION = mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
NAV_RALLY_POINT = mavlink.MAV_CMD_NAV_RALLY_POINT

# commands whose x/y/z are a position
NAV_POSITION_COMMANDS = frozenset({NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TURNS,
                                   NAV_LOITER_TIME, NAV_LAND, NAV_TAKEOFF, NAV_LOITER_TO_ALT,
                                   NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                                   NAV_FENCE_POLYGON_VERTEX_EXCLUSION, NAV_FENCE_CIRCLE_INCLUSION,
                                   NAV_FENCE_CIRCLE_EXCLUSION, NAV_RALLY_POINT})


@dataclass(frozen=True)
class MissionItem:
    """One ``MISSION_ITEM_INT``. NaN params mean "unset / keep current" as in MAVLink."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0  # latitude * 1e7
    y: int = 0  # longitude * 1e7
    z: float = 0.0  # altitude, metres, in ``frame``
    mission_type: int = MISSION

    @property
    def lat(self) -> float:
        return self.x / 1e7

    @property
    def lon(self) -> float:
        return self.y / 1e7

    @property
    def params(self) -> tuple[float, float, float, float]:
        return (self.param1, self.param2, self.param3, self.param4)

    @property
    def is_position(self) -> bool:
        return self.command in NAV_POSITION_COMMANDS

    def same_as(self, other: MissionItem) -> bool:
        """Field-by-field equality where NaN equals NaN (MAVLink's 'unset')."""
        for a, b in zip(_fields(self), _fields(other), strict=True):
            if isinstance(a, float) and isinstance(b, float):
                if not (a == b or (math.isnan(a) and math.isnan(b))):
                    return False
            elif a != b:
                return False
        return True


def _fields(item: MissionItem) -> tuple:
    return (item.seq, item.frame, item.command, item.current, item.autocontinue,
            float(item.param1), float(item.param2), float(item.param3), float(item.param4),
            item.x, item.y, float(item.z), item.mission_type)


@dataclass(frozen=True)
class Mission:
    """A vehicle's whole plan: home, mission items, geofence items and rally items."""

    home: tuple[float, float, float]  # lat deg, lon deg, alt AMSL m
    items: tuple[MissionItem, ...] = ()
    fence: tuple[MissionItem, ...] = ()
    rally: tuple[MissionItem, ...] = ()
    cruise_speed: float | None = None  # .plan "cruiseSpeed"/"hoverSpeed" hint, m/s
    vehicle: str = VehicleKind.MULTIROTOR
    meta: dict = field(default_factory=dict, compare=False)

    def of_type(self, mission_type: int) -> tuple[MissionItem, ...]:
        return {MISSION: self.items, FENCE: self.fence, RALLY: self.rally}[mission_type]

    def with_items(self, mission_type: int, items: tuple[MissionItem, ...]) -> Mission:
        key = {MISSION: "items", FENCE: "fence", RALLY: "rally"}[mission_type]
        return replace(self, **{key: tuple(items)})


def resequence(items: list[MissionItem] | tuple[MissionItem, ...],
               mission_type: int | None = None) -> tuple[MissionItem, ...]:
    """Renumber items 0..n-1 (and set their mission_type if given); the first is current."""
    out = []
    for n, it in enumerate(items):
        kw = {"seq": n, "current": 1 if n == 0 and (mission_type or it.mission_type) == MISSION
              else 0}
        if mission_type is not None:
            kw["mission_type"] = mission_type
        out.append(replace(it, **kw))
    return tuple(out)


# =============================================================================================
# Waypoints -> mission (added by the flight layer)
# =============================================================================================
ACCEPTANCE_RADIUS = {v: px4_params.acceptance_radius(v) for v in VehicleKind}  # NAV_ACC_RAD
# NAV_TAKEOFF param1: minimum pitch, used by fixed-wing aircraft only
TAKEOFF_PITCH_DEG = {VehicleKind.MULTIROTOR: 0.0, VehicleKind.FIXED_WING: 15.0}
MAV_TYPE = {VehicleKind.MULTIROTOR: mavlink.MAV_TYPE_QUADROTOR,  # .plan "vehicleType"
            VehicleKind.FIXED_WING: mavlink.MAV_TYPE_FIXED_WING}
SPEED_TYPE_GROUND = mavlink.SPEED_TYPE_GROUNDSPEED  # DO_CHANGE_SPEED param1

RELATIVE_FRAMES = frozenset({FRAME_GLOBAL_RELATIVE_ALT, FRAME_GLOBAL_RELATIVE_ALT_INT})
AMSL_FRAMES = frozenset({FRAME_GLOBAL, FRAME_GLOBAL_INT})
TERRAIN_FRAMES = frozenset({FRAME_GLOBAL_TERRAIN_ALT, FRAME_GLOBAL_TERRAIN_ALT_INT})
GLOBAL_FRAMES = RELATIVE_FRAMES | AMSL_FRAMES | TERRAIN_FRAMES
END_COMMANDS = {"land": NAV_LAND, "rtl": NAV_RETURN_TO_LAUNCH, "loiter": NAV_LOITER_UNLIM}
# How a planned mission ends unless told: a multirotor lands at the goal; a fixed-wing holds
# there (a landing needs a glide-slope approach the planned path does not contain, and a return
# to launch would fly a leg nobody planned through the obstacles).
DEFAULT_END = {VehicleKind.MULTIROTOR: "land", VehicleKind.FIXED_WING: "loiter"}


def f32(v: float) -> float:
    """``v`` as the float32 the wire carries (NaN stays NaN)."""
    return float(np.float32(v))


F32_MAX = float(np.finfo(np.float32).max)
MAX_ITEMS = 65535  # MISSION_COUNT.count is a uint16
# MISSION_ITEM_INT's integer fields and their ranges (current and autocontinue are booleans)
WIRE_RANGES = (("seq", 0, MAX_ITEMS - 1), ("frame", 0, 255), ("command", 0, 65535),
               ("current", 0, 1), ("autocontinue", 0, 1), ("x", -2**31, 2**31 - 1),
               ("y", -2**31, 2**31 - 1), ("mission_type", 0, 255))


def wire_problem(it: MissionItem) -> str:
    """Why ``MISSION_ITEM_INT`` cannot carry ``it`` ("" when it can): an integer field outside
    its range, or a parameter or z that is infinite or beyond float32 (NaN, "unset", is
    fine)."""
    for name, lo, hi in WIRE_RANGES:
        v = int(getattr(it, name))
        if not lo <= v <= hi:
            shown = v if abs(v) < 10**15 else f"~10^{len(str(abs(v))) - 1}"
            return f"{name} {shown} is outside {lo}..{hi}"
    for name in ("param1", "param2", "param3", "param4", "z"):
        v = float(getattr(it, name))
        if abs(v) > F32_MAX:  # inf too; NaN compares false
            return f"{name} {v:g} is beyond the range of a 32-bit float"
    return ""


def same_on_wire(a: MissionItem, b: MissionItem, *, ignore_current: bool = False) -> bool:
    """Equality at ``MISSION_ITEM_INT`` precision: params and z as float32, NaN == NaN.

    ``current`` means nothing for fence and rally items (MAVSDK marks the first one current,
    PX4 does not); ``ignore_current`` skips it.
    """
    return not item_differences(a, b, ignore_current=ignore_current)


def item_differences(a: MissionItem, b: MissionItem, *, ignore_current: bool = False
                     ) -> list[str]:
    """The fields where ``b`` differs from ``a`` on the wire, as ``name a -> b`` strings."""
    out = []
    for name in ("seq", "frame", "command", "current", "autocontinue", "x", "y",
                 "mission_type"):
        if name == "current" and ignore_current:
            continue
        va, vb = int(getattr(a, name)), int(getattr(b, name))
        if va != vb:
            out.append(f"{name} {va} -> {vb}")
    for name in ("param1", "param2", "param3", "param4", "z"):
        va, vb = f32(getattr(a, name)), f32(getattr(b, name))
        if not (va == vb or (math.isnan(va) and math.isnan(vb))):
            out.append(f"{name} {va:g} -> {vb:g}")
    return out


def mission_differences(expected: Mission, actual: Mission, *, home: bool = True,
                        mission_types: tuple[int, ...] = (MISSION, FENCE, RALLY),
                        compare_current: bool = True) -> list[str]:
    """Every wire-level difference between two missions, one readable line each.

    ``current`` is compared for mission items only, and only with ``compare_current`` (a
    vehicle reports its own current item on download, as PX4 does).
    """
    out = []
    if home and not np.allclose(expected.home, actual.home, rtol=0, atol=1e-9):
        out.append(f"home {expected.home} -> {actual.home}")
    for mt in mission_types:
        a, b = expected.of_type(mt), actual.of_type(mt)
        label = MISSION_TYPE_NAMES[mt]
        if len(a) != len(b):
            out.append(f"{label}: {len(a)} items -> {len(b)} items")
            continue
        for ia, ib in zip(a, b, strict=True):
            d = item_differences(ia, ib, ignore_current=mt != MISSION or not compare_current)
            if d:
                out.append(f"{label} item {ia.seq}: " + ", ".join(d))
    return out


def same_mission(a: Mission, b: Mission) -> bool:
    """Exact equality of everything a file stores: home, vehicle, speed hint, every item."""
    if (a.home != b.home or a.vehicle != b.vehicle or a.cruise_speed != b.cruise_speed):
        return False
    return all(len(a.of_type(t)) == len(b.of_type(t)) and
               all(x.same_as(y) for x, y in zip(a.of_type(t), b.of_type(t), strict=True))
               for t in (MISSION, FENCE, RALLY))


def height_above_origin(item: MissionItem, home_alt: float, origin_alt: float) -> float:
    """The item's altitude as the ENU z of a world whose origin is at ``origin_alt`` AMSL.

    Relative frames count from home, AMSL frames from mean sea level. Terrain frames and
    frames without a position give NaN (unknown without terrain data).
    """
    if item.frame in RELATIVE_FRAMES:
        return float(item.z) + home_alt - origin_alt
    if item.frame in AMSL_FRAMES:
        return float(item.z) - origin_alt
    return math.nan


# -- from a plan -------------------------------------------------------------------------------
def from_plan(result, scenario, *, end: str | None = None) -> Mission:
    """The mission that flies a planner's pruned waypoints in a scenario (docs/formats.md §4).

    Items: NAV_TAKEOFF at the first waypoint to its altitude, DO_CHANGE_SPEED to the
    scenario's cruise ground speed, one NAV_WAYPOINT per waypoint (acceptance radius = PX4's
    NAV_ACC_RAD for the vehicle, in param2; waypoint ``i`` is item ``i + 2``), then NAV_LAND
    at the goal (``end="land"``), NAV_RETURN_TO_LAUNCH (``end="rtl"``) or NAV_LOITER_UNLIM at
    the goal (``end="loiter"``); by default :data:`DEFAULT_END` for the vehicle. Positions are
    GLOBAL_RELATIVE_ALT (frame 3, as QGroundControl writes them), converted through the
    world's origin, which is also home; a 2-D scenario flies at ``scenario.mission.altitude``.
    An altitude outside [h_min, h_max] is an error, never clamped. The geofence comes from the
    world (:func:`world_fence`), its inclusion polygon being the world's bounds grown by the
    acceptance radius (waypoints may lie on the edge); ``meta["fence_notes"]`` names obstacles
    left unfenced because the path flies over them.
    """
    m, world = scenario.mission, scenario.world
    src = getattr(scenario, "source", "<scenario>")
    end = end or DEFAULT_END.get(m.vehicle, "land")
    if end not in END_COMMANDS:
        raise MissionBuildError(f"mission end must be one of {', '.join(END_COMMANDS)}, "
                                f"got {end!r}")
    if not result.found:
        raise MissionBuildError(f"{src}: no path was found ({result.message or 'no path'}); "
                                "there is nothing to fly")
    wp = np.asarray(result.waypoints, dtype=float)
    if wp.ndim != 2 or wp.shape[1] not in (2, 3) or len(wp) < 2:
        raise MissionBuildError(f"{src}: need at least 2 waypoints of 2 or 3 coordinates, "
                                f"got an array of shape {wp.shape}")
    if world.ndim == 2 or wp.shape[1] == 2:
        wp = np.column_stack([wp[:, :2], np.full(len(wp), float(m.altitude))])
    if not np.all(np.isfinite(wp)):
        raise MissionBuildError(f"{src}: waypoints must be finite numbers")
    for i, z in enumerate(wp[:, 2]):
        if not m.h_min - 1e-9 <= z <= m.h_max + 1e-9:
            raise MissionBuildError(
                f"{src}: waypoint {i} at z = {z:g} m is outside [h_min, h_max] = "
                f"[{m.h_min:g}, {m.h_max:g}] m; altitudes are never clamped")
    if m.vehicle not in tuple(VehicleKind):
        raise MissionBuildError(f"{src}: unknown vehicle {m.vehicle!r}")
    if not 0 < m.cruise_speed <= m.v_max:
        raise MissionBuildError(f"{src}: cruise speed {m.cruise_speed:g} m/s must be in "
                                f"(0, v_max = {m.v_max:g}] m/s")

    lla = world.to_geodetic(wp)
    x = np.rint(lla[:, 0] * 1e7).astype(np.int64)
    y = np.rint(lla[:, 1] * 1e7).astype(np.int64)
    acc = ACCEPTANCE_RADIUS[m.vehicle]
    nan = math.nan
    rel = FRAME_GLOBAL_RELATIVE_ALT  # as QGroundControl writes them (WPL reads only it as relative)
    items = [MissionItem(0, rel, NAV_TAKEOFF, param1=TAKEOFF_PITCH_DEG[m.vehicle], param4=nan,
                         x=int(x[0]), y=int(y[0]), z=float(wp[0, 2])),
             MissionItem(0, FRAME_MISSION, DO_CHANGE_SPEED, param1=float(SPEED_TYPE_GROUND),
                         param2=float(m.cruise_speed), param3=-1.0, param4=0.0)]
    for i in range(len(wp)):
        items.append(MissionItem(0, rel, NAV_WAYPOINT, param2=acc, param4=nan,
                                 x=int(x[i]), y=int(y[i]), z=float(wp[i, 2])))
    if end == "land":
        items.append(MissionItem(0, rel, NAV_LAND, param4=nan, x=int(x[-1]), y=int(y[-1]),
                                 z=0.0))
    elif end == "loiter":
        items.append(MissionItem(0, rel, NAV_LOITER_UNLIM, param3=loiter_radius(m), param4=nan,
                                 x=int(x[-1]), y=int(y[-1]), z=float(wp[-1, 2])))
    else:
        items.append(MissionItem(0, FRAME_MISSION, NAV_RETURN_TO_LAUNCH))
    fence, notes = world_fence(world, wp, acc)
    o = world.origin
    return Mission(home=(o.lat, o.lon, o.alt), items=resequence(items, MISSION),
                   fence=fence, cruise_speed=float(m.cruise_speed), vehicle=m.vehicle,
                   meta={"source": src, "algorithm": result.algorithm, "end": end,
                         "waypoints_enu": wp.tolist(), "fence_notes": notes})


def at_vehicle_home(mission: Mission, home: tuple[float, float, float]
                    ) -> tuple[Mission, str | None]:
    """``mission`` as a vehicle whose home is ``home`` (lat, lon, alt AMSL) flies it, and a note
    when the plan's own home was elsewhere (None within a metre).

    PX4 takes relative altitudes and the return to launch against the home it set when it
    armed; a ``.plan``'s plannedHomePosition is only where QGroundControl drew it (PX4's own
    test missions put it at altitude 0), so against a scenario the vehicle's home decides.
    """
    if all(abs(a - b) < 1e-9 for a, b in zip(mission.home, home, strict=True)):
        return mission, None
    e, n, u = pymap3d.geodetic2enu(mission.home[0], mission.home[1], mission.home[2], *home)
    if math.hypot(e, n) < 1.0 and abs(u) < 1.0:
        return replace(mission, home=home), None
    return replace(mission, home=home), (
        f"the plan's home (plannedHomePosition) is {math.hypot(e, n):.0f} m from the vehicle's "
        f"and {abs(u):.0f} m {'above' if u > 0 else 'below'} it: relative altitudes and the "
        "return are taken against the vehicle's home, as PX4 does")


def loiter_radius(m) -> float:
    """The radius a planned mission's final loiter gets: NAV_LOITER_RAD, or a fixed-wing's
    turn radius at cruise speed (30 deg bank) when that is larger; 0 for a multicopter, which
    holds position."""
    if m.vehicle != VehicleKind.FIXED_WING:
        return 0.0
    return max(px4_params.defaults(m.vehicle)["NAV_LOITER_RAD"],
               math.ceil(turn_radius(m.cruise_speed, 30.0)))


def world_fence(world, track: np.ndarray, margin: float
                ) -> tuple[tuple[MissionItem, ...], list[str]]:
    """Fence items for a world (:func:`flight.geofence.world_zones`) and the notes on what
    could not be fenced. ``margin`` grows the inclusion polygon around the world's bounds."""
    zones, notes = world_zones(world, track, margin)
    return zone_items(zones, world.to_geodetic), notes


def zone_items(zones, to_geodetic) -> tuple[MissionItem, ...]:
    """Fence items (frame GLOBAL, as QGroundControl and MAVSDK write them) for ENU zones:
    polygons first, then circles (the order a ``.plan`` file keeps them in).

    ``to_geodetic`` maps ENU (N, 3) to [lat, lon, alt] (N, 3), e.g. ``World.to_geodetic``.
    """
    items = []
    for zone in sorted(zones, key=lambda z: z.center is not None):
        enu = [zone.center] if zone.center is not None else list(zone.vertices)
        with np.errstate(all="ignore"):  # checked just below
            ll = to_geodetic(np.array([[x, y, 0.0] for x, y in enu]))
        if not np.isfinite(ll[:, :2]).all():
            raise MissionBuildError(f"the {zone.label} lies too far from home to be "
                                    "written as latitudes and longitudes")
        if zone.center is not None:
            c = ll[0]
            cmd = NAV_FENCE_CIRCLE_INCLUSION if zone.inclusion else NAV_FENCE_CIRCLE_EXCLUSION
            items.append(MissionItem(0, FRAME_GLOBAL, cmd, autocontinue=0,
                                     param1=float(zone.radius), x=_e7(c[0]), y=_e7(c[1]),
                                     mission_type=FENCE))
            continue
        v = np.array(zone.vertices, dtype=float)
        cmd = (NAV_FENCE_POLYGON_VERTEX_INCLUSION if zone.inclusion
               else NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
        for lat, lon, _ in ll:
            items.append(MissionItem(0, FRAME_GLOBAL, cmd, autocontinue=0,
                                     param1=float(len(v)), x=_e7(lat), y=_e7(lon),
                                     mission_type=FENCE))
    return resequence(items, FENCE)


def fence_zones(items: tuple[MissionItem, ...], to_enu) -> list:
    """ENU zones (:class:`flight.geofence.Zone`) of fence items; ``to_enu`` maps [lat, lon,
    alt] (N, 3) to ENU (N, 3). Raises ValueError naming the first malformed item (by its
    position in ``items``)."""
    zones, i = [], 0
    polygon_cmds = (NAV_FENCE_POLYGON_VERTEX_INCLUSION, NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
    if not items:
        return zones
    with np.errstate(all="ignore"):  # one conversion for every vertex (fences can be long)
        enu = to_enu(np.array([[it.lat, it.lon, 0.0] for it in items]))
    while i < len(items):
        it = items[i]
        if it.command in (NAV_FENCE_CIRCLE_INCLUSION, NAV_FENCE_CIRCLE_EXCLUSION):
            if not (math.isfinite(it.param1) and it.param1 > 0):
                raise ValueError(f"fence item {i}: circle radius must be > 0, "
                                 f"got {it.param1:g}")
            c = enu[i]
            zones.append(Zone(it.command == NAV_FENCE_CIRCLE_INCLUSION,
                              center=(float(c[0]), float(c[1])), radius=float(it.param1),
                              first_item=i))
            i += 1
        elif it.command in polygon_cmds:
            n = it.param1
            if not (math.isfinite(n) and n == int(n) and n >= 3):
                raise ValueError(f"fence item {i}: polygon vertex count (param1) must be "
                                 f"an integer >= 3, got {n:g}")
            n = int(n)
            group = items[i:i + n]
            if len(group) < n or any(g.command != it.command or g.param1 != it.param1
                                     for g in group):
                raise ValueError(f"fence item {i}: polygon of {n} vertices is not "
                                 f"followed by {n - 1} more vertices of the same kind")
            xy = enu[i:i + n, :2]
            vertices = tuple((float(a), float(b)) for a, b in xy)
            if self_intersecting(vertices):
                raise ValueError(f"fence item {i}: the polygon's edges cross each other (a "
                                 "self-intersecting polygon has no inside PX4 can use)")
            zones.append(Zone(it.command == NAV_FENCE_POLYGON_VERTEX_INCLUSION, vertices,
                              first_item=i))
            i += n
        else:
            raise ValueError(f"fence item {i}: command {it.command} is not a fence "
                             "polygon vertex or circle")
    return zones


def _e7(deg: float) -> int:
    return int(round(float(deg) * 1e7))
