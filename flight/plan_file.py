"""QGroundControl ``.plan`` files (JSON; file version 1; mission, geoFence, rallyPoints
version 2), written so that QGroundControl and MAVSDK's ``import_qgroundcontrol_mission``
load them with exactly our items, and read as QGroundControl writes them.

The file stores each mission item's params 1-7 (5/6 as latitude/longitude degrees, except in
frame MISSION where they are raw integers, as MAVSDK reads them), its frame and command, and
for position items QGroundControl's ``AltitudeMode`` (1 relative to home, 2 AMSL, 3 AMSL
computed from an altitude above terrain, 4 terrain frame), ``Altitude`` and
``AMSLAltAboveTerrain``. ``null`` is NaN ("unset"). Fence polygons and circles become
5001/5002 vertex items (param1 = vertex count) and 5003/5004 circle items (param1 = radius),
rally points 5100 items in frame GLOBAL_RELATIVE_ALT, as MAVSDK's importer produces them.

(Over 450 lines: the writer and the reader of the format stay together, so that what one
writes the other reads back.)
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from flight.errors import PlanFileError
from flight.mission import (
    AMSL_FRAMES,
    FENCE,
    FRAME_GLOBAL,
    FRAME_GLOBAL_RELATIVE_ALT,
    FRAME_MISSION,
    GLOBAL_FRAMES,
    MAV_TYPE,
    MAX_ITEMS,
    MISSION,
    NAV_FENCE_CIRCLE_EXCLUSION,
    NAV_FENCE_CIRCLE_INCLUSION,
    NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    NAV_RALLY_POINT,
    RALLY,
    RELATIVE_FRAMES,
    TERRAIN_FRAMES,
    Mission,
    MissionItem,
    resequence,
    wire_problem,
)
from flight.wpl import home_altitude_problem, read_wpl
from planner import files
from planner.files import write_text
from planner.scenario import VehicleKind

FILE_VERSION, MISSION_VERSION, FENCE_VERSION, RALLY_VERSIONS = 1, 2, 2, (1, 2)
FIRMWARE_PX4 = 12
QGC_DEFAULT_CRUISE, QGC_DEFAULT_HOVER = 15.0, 5.0
# QGroundControl's AltitudeMode values
ALT_RELATIVE, ALT_ABSOLUTE, ALT_ABOVE_TERRAIN, ALT_TERRAIN_FRAME = 1, 2, 3, 4


# -- writing -----------------------------------------------------------------------------------
def write_plan(mission: Mission, path: str | Path) -> None:
    """Write ``mission`` as a QGroundControl ``.plan`` file."""
    text = json.dumps(plan_dict(mission, str(path)), indent=4, sort_keys=True,
                      allow_nan=False) + "\n"
    write_text(path, text)


def plan_dict(mission: Mission, source: str = "<plan>") -> dict[str, Any]:
    """The JSON object of a ``.plan`` file for ``mission``."""
    items = []
    for it in mission.items:
        if it.mission_type != MISSION:
            raise PlanFileError(source, f"mission item {it.seq}",
                                f"has mission_type {it.mission_type}, not mission (0)")
        items.append(_simple_item(it, source))
    cruise = mission.cruise_speed
    return {
        "fileType": "Plan",
        "groundStation": "uavtp",
        "version": FILE_VERSION,
        "mission": {
            "version": MISSION_VERSION,
            "firmwareType": FIRMWARE_PX4,
            "vehicleType": MAV_TYPE.get(mission.vehicle, MAV_TYPE[VehicleKind.MULTIROTOR]),
            "globalPlanAltitudeMode": ALT_RELATIVE,
            # both speeds are the mission's when it has one (QGC keeps both; the other
            # vehicle's default, e.g. a 15 m/s cruise beside a 12 m/s v_max, misleads)
            "cruiseSpeed": cruise if cruise is not None else QGC_DEFAULT_CRUISE,
            "hoverSpeed": cruise if cruise is not None else QGC_DEFAULT_HOVER,
            "plannedHomePosition": [_finite(v, source, "home") for v in mission.home],
            "items": items,
        },
        "geoFence": {"version": FENCE_VERSION, **_fence_json(mission.fence, source)},
        "rallyPoints": {"version": 2, "points": [_rally_json(it, source)
                                                 for it in mission.rally]},
    }


def _simple_item(it: MissionItem, source: str) -> dict[str, Any]:
    scale = it.frame != FRAME_MISSION  # MAVSDK reads raw integers in frame MISSION
    d: dict[str, Any] = {
        "type": "SimpleItem",
        "command": int(it.command),
        "frame": int(it.frame),
        "autoContinue": bool(it.autocontinue),
        "doJumpId": int(it.seq) + 1,
        "params": [_num(it.param1, source, it), _num(it.param2, source, it),
                   _num(it.param3, source, it), _num(it.param4, source, it),
                   it.x / 1e7 if scale else int(it.x), it.y / 1e7 if scale else int(it.y),
                   _num(it.z, source, it)],
    }
    if it.is_position and it.frame in GLOBAL_FRAMES:
        mode = (ALT_RELATIVE if it.frame in RELATIVE_FRAMES else
                ALT_ABSOLUTE if it.frame in AMSL_FRAMES else ALT_TERRAIN_FRAME)
        d.update(AltitudeMode=mode, Altitude=_num(it.z, source, it), AMSLAltAboveTerrain=None)
    return d


def _fence_json(fence: tuple[MissionItem, ...], source: str) -> dict[str, list]:
    polygons, circles, i = [], [], 0
    while i < len(fence):
        it = fence[i]
        if it.command in (NAV_FENCE_CIRCLE_INCLUSION, NAV_FENCE_CIRCLE_EXCLUSION):
            circles.append({"circle": {"center": [it.lat, it.lon],
                                       "radius": _finite(it.param1, source,
                                                         f"fence item {it.seq}")},
                            "inclusion": it.command == NAV_FENCE_CIRCLE_INCLUSION,
                            "version": 1})
            i += 1
            continue
        n = int(it.param1) if math.isfinite(it.param1) else 0
        group = fence[i:i + n]
        if (it.command not in (NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                               NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
                or n < 3 or len(group) < n
                or any(g.command != it.command or g.param1 != it.param1 for g in group)):
            raise PlanFileError(source, f"fence item {it.seq}",
                                "is not part of a well-formed polygon or circle")
        polygons.append({"inclusion": it.command == NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                         "polygon": [[g.lat, g.lon] for g in group], "version": 1})
        i += n
    return {"polygons": polygons, "circles": circles}


def _rally_json(it: MissionItem, source: str) -> list[float]:
    if it.command != NAV_RALLY_POINT or it.frame != FRAME_GLOBAL_RELATIVE_ALT:
        raise PlanFileError(source, f"rally item {it.seq}",
                            "a .plan stores rally points (5100) relative to home (frame 3) "
                            f"only, got command {it.command} in frame {it.frame}")
    return [it.lat, it.lon, _finite(it.z, source, f"rally item {it.seq}")]


def _num(v: float, source: str, it: MissionItem) -> float | None:
    v = float(v)
    if math.isnan(v):
        return None
    if math.isinf(v):
        raise PlanFileError(source, f"mission item {it.seq}", "has an infinite parameter")
    return v


def _finite(v: float, source: str, key: str) -> float:
    v = float(v)
    if not math.isfinite(v):
        raise PlanFileError(source, key, f"must be finite, got {v}")
    return v


# -- reading -----------------------------------------------------------------------------------
def read_plan(path: str | Path) -> Mission:
    """Read a QGroundControl ``.plan`` file; every problem is one :class:`PlanFileError`."""
    return parse_plan(files.read_user_text(path, files.PLAN, PlanFileError), str(path))


def _no_constants(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON value (QGroundControl writes null)")


MAX_DEPTH = 64  # our .plan nests 5 deep, QGroundControl's complex items about 8
_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')


class _OutOfRange:
    """A JSON number no float holds (``1e400``, an integer of 400 digits): kept as its text,
    so that no conversion overflows and the key it is under can be named."""

    __slots__ = ("text",)

    def __init__(self, text: str) -> None:
        self.text = text

    def __repr__(self) -> str:
        t = self.text
        return f"{t[:12]}...({len(t)} characters)" if len(t) > 15 else t


def _json_int(text: str) -> Any:
    if len(text) <= 18:  # any integer of 18 digits converts exactly
        return int(text)
    v = float(text)  # no digit limit, no overflow: inf when out of range
    return v if math.isfinite(v) else _OutOfRange(text)


def _json_float(text: str) -> Any:
    v = float(text)
    return v if math.isfinite(v) else _OutOfRange(text)


def _depth(text: str) -> int:
    """How deep arrays and objects nest in ``text`` (brackets inside strings do not count)."""
    def deepest(t: str) -> int:
        b = np.frombuffer(t.encode("utf-8", "surrogatepass"), dtype=np.uint8)
        step = (np.isin(b, (0x5B, 0x7B)).astype(np.int32)
                - np.isin(b, (0x5D, 0x7D)).astype(np.int32))
        return int(np.cumsum(step).max(initial=0))

    d = deepest(text)  # an upper bound: a string can hold brackets
    return d if d <= MAX_DEPTH else deepest(_STRING.sub('""', text))


def parse_plan(text: str, source: str = "<plan>") -> Mission:
    """Parse the text of a ``.plan`` file."""
    depth = _depth(text)
    if depth > MAX_DEPTH:  # before the parser recurses that deep
        raise PlanFileError(source, "", f"not a .plan file: arrays and objects nested {depth} "
                            f"deep (a .plan nests at most {MAX_DEPTH})")
    commented = False
    try:
        try:
            data = _loads(text)
        except json.JSONDecodeError:
            bare = _without_comments(text) if "/" in text else None
            if bare is None:
                raise
            data, commented = _loads(bare), True
    except json.JSONDecodeError as e:
        raise PlanFileError(source, "", f"not valid JSON: {e.msg} at line {e.lineno} "
                            f"column {e.colno}") from None
    except ValueError as e:
        raise PlanFileError(source, "", f"not valid JSON: {e}") from None
    except RecursionError:  # cannot happen within MAX_DEPTH; kept one line all the same
        raise PlanFileError(source, "", "not valid JSON: nested too deeply") from None
    mission = plan_from_dict(data, source)
    if commented:
        mission.meta["notes"].append("comments ignored (JSON has none: MAVSDK's reader skips "
                                     "them, QGroundControl's refuses the file)")
    return mission


def _loads(text: str) -> Any:
    return json.loads(text, parse_constant=_no_constants, parse_int=_json_int,
                      parse_float=_json_float)


# a string, or a // or /* */ comment (outside strings)
_COMMENT = re.compile(r'"(?:[^"\\]|\\.)*"|//[^\n]*|/\*.*?\*/', re.S)


def _without_comments(text: str) -> str | None:
    """``text`` with its ``//`` and ``/* */`` comments blanked (newlines kept, so errors still
    name the right line), as jsoncpp (MAVSDK's importer) reads PX4's own test missions; None
    when it has none."""
    found = False

    def blank(m: re.Match) -> str:
        nonlocal found
        t = m.group(0)
        if t.startswith('"'):
            return t
        found = True
        return re.sub(r"[^\n]", " ", t)

    out = _COMMENT.sub(blank, text)
    return out if found else None


class _Reader:
    def __init__(self, source: str) -> None:
        self.source = source
        self.notes: list[str] = []

    def fail(self, key: str, reason: str) -> PlanFileError:
        return PlanFileError(self.source, key, reason)

    def get(self, obj: dict, key: str, prefix: str, kind: str, required: bool = True,
            default: Any = None) -> Any:
        name = f"{prefix}.{key}" if prefix else key
        if key not in obj:
            if required:
                raise self.fail(name, "missing key")
            return default
        v = obj[key]
        check = {"object": lambda x: isinstance(x, dict),
                 "array": lambda x: isinstance(x, list),
                 "string": lambda x: isinstance(x, str),
                 "bool": lambda x: isinstance(x, bool),
                 "int": lambda x: isinstance(x, int) and not isinstance(x, bool),
                 "number": _is_number,
                 "number|null": lambda x: x is None or _is_number(x)}[kind]
        if not check(v):
            want = {"object": "an object", "array": "an array", "string": "a string",
                    "bool": "true or false", "int": "an integer", "number": "a number",
                    "number|null": "a number or null"}[kind]
            raise self.fail(name, f"must be {want}, got {_jtype(v)}")
        return v

    def version(self, obj: dict, prefix: str, allowed: tuple[int, ...]) -> int:
        v = self.get(obj, "version", prefix, "int")
        if v not in allowed:
            raise self.fail(f"{prefix}.version" if prefix else "version",
                            f"unsupported version {v} (supported: "
                            f"{', '.join(map(str, allowed))})")
        return v

    def latlon(self, v: Any, key: str) -> tuple[float, float]:
        if not isinstance(v, list) or len(v) < 2:
            raise self.fail(key, f"must be [latitude, longitude], got {_jtype(v)}")
        lat, lon = v[0], v[1]
        return self.lat(lat, f"{key}[0]"), self.lon(lon, f"{key}[1]")

    def lat(self, v: Any, key: str) -> float:
        return self._deg(v, key, 90.0, "latitude")

    def lon(self, v: Any, key: str) -> float:
        return self._deg(v, key, 180.0, "longitude")

    def _deg(self, v: Any, key: str, lim: float, what: str) -> float:
        if not _is_number(v):
            raise self.fail(key, f"{what} must be a number, got {_jtype(v)}")
        v = float(v)
        if not -lim <= v <= lim:
            raise self.fail(key, f"{what} {v:g} is outside [-{lim:g}, {lim:g}]")
        return v


def _is_number(x: Any) -> bool:
    if isinstance(x, bool):
        return False
    if isinstance(x, int):  # a float holds it (math.isfinite of a larger one overflows)
        return x.bit_length() <= 1023
    return isinstance(x, float) and math.isfinite(x)


def _jtype(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, _OutOfRange):
        return f"{v!r}, a number beyond any a .plan can hold"
    if isinstance(v, int) and not isinstance(v, bool) and v.bit_length() > 1023:
        return f"an integer of {v.bit_length()} bits, beyond any a .plan can hold"
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
            list: "an array", dict: "an object"}.get(type(v), type(v).__name__)


def plan_from_dict(data: Any, source: str = "<plan>") -> Mission:
    """Validate the parsed JSON of a ``.plan`` file and build its :class:`Mission`."""
    rd = _Reader(source)
    if not isinstance(data, dict):
        raise rd.fail("", f"must be a JSON object, got {_jtype(data)}")
    ftype = rd.get(data, "fileType", "", "string")
    if ftype != "Plan":
        raise rd.fail("fileType", f"must be \"Plan\", got {ftype!r}")
    rd.version(data, "", (FILE_VERSION,))
    m = rd.get(data, "mission", "", "object")
    fence = rd.get(data, "geoFence", "", "object")
    rally = rd.get(data, "rallyPoints", "", "object")

    rd.version(m, "mission", (MISSION_VERSION,))
    home_v = rd.get(m, "plannedHomePosition", "mission", "array")
    if len(home_v) != 3:
        raise rd.fail("mission.plannedHomePosition",
                      f"must be [latitude, longitude, altitude], got {len(home_v)} values")
    lat, lon = rd.latlon(home_v, "mission.plannedHomePosition")
    if not _is_number(home_v[2]):
        raise rd.fail("mission.plannedHomePosition[2]",
                      f"altitude must be a number, got {_jtype(home_v[2])}")
    why = home_altitude_problem(float(home_v[2]))
    if why:
        raise rd.fail("mission.plannedHomePosition[2]", why)
    home = (lat, lon, float(home_v[2]))
    vtype = rd.get(m, "vehicleType", "mission", "int", required=False, default=2)
    fw_type = m.get("firmwareType")
    fw = VehicleKind.FIXED_WING
    vehicle = fw if vtype == MAV_TYPE[fw] else VehicleKind.MULTIROTOR
    cruise = rd.get(m, "cruiseSpeed", "mission", "number", required=False)
    hover = rd.get(m, "hoverSpeed", "mission", "number", required=False)
    speed = cruise if vehicle == VehicleKind.FIXED_WING else hover
    items: list[MissionItem] = []
    for n, js in enumerate(rd.get(m, "items", "mission", "array")):
        items.extend(_mission_items(rd, js, f"mission.items[{n}]"))

    rd.version(fence, "geoFence", (FENCE_VERSION,))
    fence_items = _fence_items(rd, fence)
    if "breachReturn" in fence:
        rd.notes.append("geoFence.breachReturn ignored (not part of the PX4 fence)")

    rv = rd.version(rally, "rallyPoints", RALLY_VERSIONS)
    rally_items = []
    for n, p in enumerate(rd.get(rally, "points", "rallyPoints", "array", required=rv == 2,
                                 default=[])):
        key = f"rallyPoints.points[{n}]"
        if not isinstance(p, list) or len(p) != 3:
            raise rd.fail(key, "must be [latitude, longitude, altitude]")
        la, lo = rd.latlon(p, key)
        if not _is_number(p[2]):
            raise rd.fail(f"{key}[2]", f"altitude must be a number, got {_jtype(p[2])}")
        rally_items.append(_sendable(rd, key, MissionItem(
            0, FRAME_GLOBAL_RELATIVE_ALT, NAV_RALLY_POINT, autocontinue=0, x=_e7(la),
            y=_e7(lo), z=float(p[2]), mission_type=RALLY)))
    if rv == 1:
        rd.notes.append("rallyPoints version 1 (QGroundControl ignores it)")
    for name, got in (("mission.items", items), ("geoFence", fence_items),
                      ("rallyPoints.points", rally_items)):
        if len(got) > MAX_ITEMS:
            raise rd.fail(name, f"{len(got)} items; MAVLink numbers at most {MAX_ITEMS:,}")

    return Mission(home=home, items=resequence(items, MISSION),
                   fence=resequence(fence_items, FENCE), rally=resequence(rally_items, RALLY),
                   cruise_speed=None if speed is None else float(speed), vehicle=vehicle,
                   meta={"source": source, "notes": rd.notes, "vehicleType": vtype,
                         "firmwareType": fw_type if _is_number(fw_type) else None})


def _mission_items(rd: _Reader, js: Any, key: str) -> list[MissionItem]:
    if not isinstance(js, dict):
        raise rd.fail(key, f"must be an object, got {_jtype(js)}")
    kind = rd.get(js, "type", key, "string")
    if kind == "SimpleItem":
        return [_simple(rd, js, key)]
    if kind != "ComplexItem":
        raise rd.fail(f"{key}.type", f"must be \"SimpleItem\" or \"ComplexItem\", got {kind!r}")
    ctype = js.get("complexItemType", "?")
    transect = js.get("TransectStyleComplexItem")
    pre = transect.get("Items") if isinstance(transect, dict) else None
    if not isinstance(pre, list):
        raise rd.fail(key, f"complex item {ctype!r} carries no pre-computed mission items "
                      "(QGroundControl computes them when it uploads); convert it to simple "
                      "items in QGroundControl first")
    return [_simple(rd, sub, f"{key}.TransectStyleComplexItem.Items[{i}]")
            for i, sub in enumerate(pre)]


def _simple(rd: _Reader, js: Any, key: str) -> MissionItem:
    if not isinstance(js, dict):
        raise rd.fail(key, f"must be an object, got {_jtype(js)}")
    command = rd.get(js, "command", key, "int")
    frame = rd.get(js, "frame", key, "int")
    auto = rd.get(js, "autoContinue", key, "bool")
    params = rd.get(js, "params", key, "array")
    if len(params) != 7:
        raise rd.fail(f"{key}.params", f"must hold 7 values, got {len(params)}")
    for i, p in enumerate(params):
        if not (p is None or _is_number(p)):
            raise rd.fail(f"{key}.params[{i}]", f"must be a number or null, got {_jtype(p)}")
    if command < 0 or command > 65535:
        raise rd.fail(f"{key}.command", f"must be a MAV_CMD (0..65535), got {command}")
    if frame < 0 or frame > 255:
        raise rd.fail(f"{key}.frame", f"must be a MAV_FRAME (0..255), got {frame}")
    p = [math.nan if v is None else float(v) for v in params]
    probe = MissionItem(0, frame, command)
    if frame == FRAME_MISSION:
        x, y = int(p[4]) if math.isfinite(p[4]) else 0, int(p[5]) if math.isfinite(p[5]) else 0
    elif probe.is_position and frame in GLOBAL_FRAMES:
        x, y = _e7(rd.lat(params[4], f"{key}.params[4]")), _e7(rd.lon(params[5],
                                                                     f"{key}.params[5]"))
    else:  # MAVSDK: null -> 0, otherwise degrees * 1e7
        x = 0 if math.isnan(p[4]) else _e7(rd.lat(params[4], f"{key}.params[4]"))
        y = 0 if math.isnan(p[5]) else _e7(rd.lon(params[5], f"{key}.params[5]"))
    z = p[6]
    mode = rd.get(js, "AltitudeMode", key, "int", required=False)
    if mode == ALT_ABOVE_TERRAIN and math.isnan(z):
        amsl = rd.get(js, "AMSLAltAboveTerrain", key, "number|null", required=False)
        alt = rd.get(js, "Altitude", key, "number|null", required=False)
        if amsl is not None:
            z = float(amsl)
        else:
            rd.notes.append(f"{key}: {alt} m above terrain with no AMSL altitude computed "
                            "(needs terrain data); altitude unknown")
    if mode is not None and mode not in (0, 1, 2, 3, 4):
        raise rd.fail(f"{key}.AltitudeMode", f"must be 0..4, got {mode}")
    if frame in TERRAIN_FRAMES and mode not in (None, ALT_TERRAIN_FRAME):
        rd.notes.append(f"{key}: terrain frame {frame} with AltitudeMode {mode}")
    return _sendable(rd, key, MissionItem(0, frame, command, autocontinue=1 if auto else 0,
                                          param1=p[0], param2=p[1], param3=p[2],
                                          param4=p[3], x=x, y=y, z=z))


def _sendable(rd: _Reader, key: str, it: MissionItem) -> MissionItem:
    """``it``, unless MAVLink cannot carry it (a number beyond float32 or int32)."""
    why = wire_problem(it)
    if why:
        raise rd.fail(key, f"{why} (MISSION_ITEM_INT cannot carry it)")
    return it


def _fence_items(rd: _Reader, fence: dict) -> list[MissionItem]:
    items: list[MissionItem] = []
    for n, poly in enumerate(rd.get(fence, "polygons", "geoFence", "array", required=False,
                                    default=[])):
        key = f"geoFence.polygons[{n}]"
        if not isinstance(poly, dict):
            raise rd.fail(key, f"must be an object, got {_jtype(poly)}")
        inclusion = rd.get(poly, "inclusion", key, "bool", required=False, default=True)
        verts = rd.get(poly, "polygon", key, "array")
        if len(verts) < 3:
            raise rd.fail(f"{key}.polygon", f"needs at least 3 vertices, got {len(verts)}")
        cmd = NAV_FENCE_POLYGON_VERTEX_INCLUSION if inclusion else \
            NAV_FENCE_POLYGON_VERTEX_EXCLUSION
        for i, v in enumerate(verts):
            la, lo = rd.latlon(v, f"{key}.polygon[{i}]")
            items.append(MissionItem(0, FRAME_GLOBAL, cmd, autocontinue=0,
                                     param1=float(len(verts)), x=_e7(la), y=_e7(lo),
                                     mission_type=FENCE))
    for n, circ in enumerate(rd.get(fence, "circles", "geoFence", "array", required=False,
                                    default=[])):
        key = f"geoFence.circles[{n}]"
        if not isinstance(circ, dict):
            raise rd.fail(key, f"must be an object, got {_jtype(circ)}")
        inclusion = rd.get(circ, "inclusion", key, "bool")
        c = rd.get(circ, "circle", key, "object")
        la, lo = rd.latlon(rd.get(c, "center", f"{key}.circle", "array"), f"{key}.circle.center")
        r = rd.get(c, "radius", f"{key}.circle", "number")
        if r <= 0:
            raise rd.fail(f"{key}.circle.radius", f"must be > 0, got {r:g}")
        cmd = NAV_FENCE_CIRCLE_INCLUSION if inclusion else NAV_FENCE_CIRCLE_EXCLUSION
        items.append(_sendable(rd, key, MissionItem(0, FRAME_GLOBAL, cmd, autocontinue=0,
                                                    param1=float(r), x=_e7(la), y=_e7(lo),
                                                    mission_type=FENCE)))
    return items


def _e7(deg: float) -> int:
    return int(round(float(deg) * 1e7))


def read_mission(path: str | Path) -> Mission:
    """A ``.plan`` file, or a ``QGC WPL 110`` file when it starts with that header."""
    head = files.read_head(path, 16, files.PLAN, PlanFileError)
    if head.removeprefix(files.BOM).startswith(b"QGC WPL"):
        return read_wpl(path)
    return read_plan(path)
