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

# MAV_MISSION_TYPE
MISSION, FENCE, RALLY = 0, 1, 2
MISSION_TYPE_NAMES = {MISSION: "mission", FENCE: "fence", RALLY: "rally"}

# MAV_FRAME
FRAME_GLOBAL = 0
FRAME_MISSION = 2
FRAME_GLOBAL_RELATIVE_ALT = 3
FRAME_GLOBAL_INT = 5
FRAME_GLOBAL_RELATIVE_ALT_INT = 6
FRAME_GLOBAL_TERRAIN_ALT = 10
FRAME_GLOBAL_TERRAIN_ALT_INT = 11

# MAV_CMD
NAV_WAYPOINT = 16
NAV_LOITER_UNLIM = 17
NAV_RETURN_TO_LAUNCH = 20
NAV_LAND = 21
NAV_TAKEOFF = 22
DO_CHANGE_SPEED = 178
NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
NAV_FENCE_CIRCLE_INCLUSION = 5003
NAV_FENCE_CIRCLE_EXCLUSION = 5004
NAV_RALLY_POINT = 5100

# commands whose x/y/z are a position
NAV_POSITION_COMMANDS = frozenset({NAV_WAYPOINT, NAV_LOITER_UNLIM, 18, 19, NAV_LAND,
                                   NAV_TAKEOFF, 31, NAV_FENCE_POLYGON_VERTEX_INCLUSION,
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
    vehicle: str = "multirotor"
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
