"""``QGC WPL 110`` waypoint text files (QGroundControl, Mission Planner, pymavlink's mavwp).

One header line, then one tab-separated row per item: seq, current, frame, command,
param1-4, x (latitude), y (longitude), z, autocontinue. Row 0 is the home position (current
1, frame GLOBAL, z AMSL, as QGroundControl writes it); mission item ``n`` is row ``n + 1``,
positions in frame 3 (GLOBAL_RELATIVE_ALT: the only frame QGC reads as relative here). In
frame MISSION x/y are raw integers, elsewhere degrees. NaN is written ``nan``. Only mission
items are stored: no fence, no rally.
"""

from __future__ import annotations

import math
from pathlib import Path

from flight.errors import WplFileError
from flight.mission import (
    FRAME_GLOBAL,
    FRAME_MISSION,
    GLOBAL_FRAMES,
    MISSION,
    NAV_WAYPOINT,
    Mission,
    MissionItem,
    wire_problem,
)
from planner import files
from planner.files import write_text

HEADER = "QGC WPL 110"
# MAVLink carries a home altitude as int32 millimetres (HOME_POSITION, GLOBAL_POSITION_INT):
# beyond this it cannot be sent, and the distances computed from it lose their meaning
HOME_ALT_MAX_M = 2_147_483.647


def home_altitude_problem(alt: float) -> str | None:
    """Why ``alt`` (metres above sea level) cannot be a home altitude, or None."""
    if math.isnan(alt):
        return "home altitude is nan"
    if not -HOME_ALT_MAX_M <= alt <= HOME_ALT_MAX_M:
        return (f"home altitude {alt:g} m is beyond the +-{HOME_ALT_MAX_M:,.0f} m MAVLink "
                "carries (int32 millimetres)")
    return None


def write_wpl(mission: Mission, path: str | Path) -> None:
    """Write the home position and the mission items of ``mission`` as a WPL 110 file."""
    write_text(path, wpl_text(mission, str(path)))


def wpl_text(mission: Mission, source: str = "<wpl>") -> str:
    lat, lon, alt = mission.home
    # QGroundControl's and Mission Planner's home row: current 1, frame GLOBAL, AMSL
    home = MissionItem(0, FRAME_GLOBAL, NAV_WAYPOINT, current=1, x=round(lat * 1e7),
                       y=round(lon * 1e7), z=alt)
    rows = [HEADER, _row(home, 0, lat, lon)]
    for it in mission.items:
        if it.mission_type != MISSION:
            raise WplFileError(source, f"item {it.seq}", "a WPL file holds mission items only")
        vals = (it.param1, it.param2, it.param3, it.param4, it.z)
        if any(math.isinf(v) for v in vals):
            raise WplFileError(source, f"item {it.seq}", "has an infinite parameter")
        if it.frame == FRAME_MISSION:
            rows.append(_row(it, it.seq + 1, it.x, it.y))
        else:
            rows.append(_row(it, it.seq + 1, it.x / 1e7, it.y / 1e7))
    return "\n".join(rows) + "\n"


def _row(it: MissionItem, seq: int, x: float, y: float) -> str:
    vals = [seq, it.current, it.frame, it.command, _f(it.param1), _f(it.param2),
            _f(it.param3), _f(it.param4), _f(x) if isinstance(x, float) else x,
            _f(y) if isinstance(y, float) else y, _f(it.z), it.autocontinue]
    return "\t".join(str(v) for v in vals)


def _f(v: float) -> str:
    return "nan" if math.isnan(v) else repr(float(v))


def read_wpl(path: str | Path) -> Mission:
    """Read a WPL 110 file: row 0 is home, the rest are mission items."""
    return parse_wpl(files.read_user_text(path, files.WPL, WplFileError), str(path))


def parse_wpl(text: str, source: str = "<wpl>") -> Mission:
    lines = text.splitlines()
    if not lines or lines[0].strip() != HEADER:
        first = _show(lines[0].strip()) if lines else "''"
        raise WplFileError(source, "line 1", f"expected {HEADER!r}, got {first}")
    home = None
    items: list[MissionItem] = []
    for n, raw in enumerate(lines[1:], start=2):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        key = f"line {n}"
        f = line.split()
        if len(f) != 12:
            raise WplFileError(source, key, f"expected 12 tab-separated values, got {len(f)}")
        seq, current, frame, command, auto = (_int(source, key, f[i], name) for i, name in
                                              ((0, "seq"), (1, "current"), (2, "frame"),
                                               (3, "command"), (11, "autocontinue")))
        p1, p2, p3, p4, xv, yv, z = (_float(source, key, f[i], name) for i, name in
                                     ((4, "param1"), (5, "param2"), (6, "param3"),
                                      (7, "param4"), (8, "x"), (9, "y"), (10, "z")))
        expected = 0 if home is None else len(items) + 1
        if seq != expected:
            raise WplFileError(source, key, f"seq {seq}, expected {expected}")
        if home is None:
            lat, lon = _deg(source, key, xv, 90, "latitude"), _deg(source, key, yv, 180,
                                                                    "longitude")
            why = home_altitude_problem(z)
            if why:
                raise WplFileError(source, key, why)
            home = (lat, lon, z)
            continue
        if frame == FRAME_MISSION:
            x, y = (int(v) if math.isfinite(v) else 0 for v in (xv, yv))
        elif frame in GLOBAL_FRAMES:
            x = round(_deg(source, key, xv, 90, "latitude") * 1e7)
            y = round(_deg(source, key, yv, 180, "longitude") * 1e7)
        else:
            x, y = (_scaled(source, key, v, name) for v, name in ((xv, "x"), (yv, "y")))
        it = MissionItem(seq - 1, frame, command, current, auto, p1, p2, p3, p4, int(x),
                         int(y), z, MISSION)
        why = wire_problem(it)
        if why:  # it would not pack into MISSION_ITEM_INT at upload
            raise WplFileError(source, key, f"{why} (MISSION_ITEM_INT cannot carry it)")
        items.append(it)
    if home is None:
        raise WplFileError(source, "", "no home row (seq 0) after the header")
    return Mission(home=home, items=tuple(items), meta={"source": source})


def _show(s: str) -> str:
    """A field for a message, cut short (a field can be megabytes long)."""
    return repr(s) if len(s) <= 24 else f"{s[:20]!r}... ({len(s)} characters)"


def _int(source: str, key: str, s: str, name: str) -> int:
    # bounded before int(): no field of the format needs more than 10 digits (uint32)
    if len(s.lstrip("+-").lstrip("0")) > 10:
        raise WplFileError(source, key, f"{name} must be an integer of at most 10 digits, "
                           f"got {_show(s)}")
    try:
        v = int(s)
    except ValueError:
        raise WplFileError(source, key, f"{name} must be an integer, got {_show(s)}") from None
    if v < 0:
        raise WplFileError(source, key, f"{name} must be >= 0, got {v}")
    return v


def _float(source: str, key: str, s: str, name: str) -> float:
    try:
        v = float(s)  # no digit limit and no overflow (inf), unlike int()
    except ValueError:
        raise WplFileError(source, key, f"{name} must be a number, got {_show(s)}") from None
    if math.isinf(v):
        raise WplFileError(source, key, f"{name} must be finite, got {_show(s)}")
    return v


def _scaled(source: str, key: str, v: float, name: str) -> int:
    """x or y of a frame without a latitude: degrees * 1e7 as an int32 (NaN: 0)."""
    if not math.isfinite(v):
        return 0
    if not -214.7483648 <= v <= 214.7483647:  # also keeps v * 1e7 finite
        raise WplFileError(source, key, f"{name} {v:g} is beyond MISSION_ITEM_INT's range "
                           "(degrees * 1e7 in 32 bits)")
    return round(v * 1e7)


def _deg(source: str, key: str, v: float, lim: float, what: str) -> float:
    if not -lim <= v <= lim:  # also refuses nan
        raise WplFileError(source, key, f"{what} {v:g} is outside [-{lim:g}, {lim:g}]")
    return v
