"""Which parameters of each MAV_CMD PX4 reads, and the refusal of a mission item or command
that sets one it does not (PX4's ``mavlink_command_params.hpp``, checked where MAVLink comes
in, before anything else looks at the item or command).

A parameter PX4 does not read must be unset: NaN or 0 (the value ground stations put in an
unused float), and in an int32 x / y field also INT32_MAX or INT32_MIN (MAVLink's "not
used", and what a NaN becomes converted to an int). Otherwise:

* a mission item is refused with MAV_MISSION_INVALID_PARAMn naming the first such parameter
  (:func:`mission_item_problem`). In a global frame x, y and z are the item's position, so
  params 1-4 are checked; in MAV_FRAME_MISSION x, y and z are params 5-7 and are checked too;
* a command (COMMAND_LONG, or COMMAND_INT with int32 x / y) is refused with
  MAV_RESULT_DENIED (:func:`command_problem`).

A command without an entry is not checked here (PX4 leaves it to its handler). The masks
are PX4's, one for mission items and one for commands; bit n-1 is param n. NAV_TAKEOFF's
param1 (a fixed-wing's minimum pitch) is accepted for multicopters too, as PX4 accepts it
(QGroundControl sends it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from pymavlink.dialects.v20 import common as mavlink

from flight.mission import FRAME_MISSION, MISSION, MissionItem

INT32_MAX, INT32_MIN = 2**31 - 1, -(2**31)
P1, P2, P3, P4, P5, P6, P7 = (1 << i for i in range(7))
POSITION = P5 | P6 | P7


def _c(name: str) -> int:
    return getattr(mavlink, f"MAV_CMD_{name}")


# command -> (mask as a mission item, mask as a command)
MASKS: dict[int, tuple[int, int]] = {
    _c("NAV_WAYPOINT"): (P1 | P2 | P4 | POSITION,) * 2,
    _c("NAV_LOITER_UNLIM"): (P3 | P4 | POSITION,) * 2,
    _c("NAV_LOITER_TIME"): (P1 | P2 | P3 | P4 | POSITION,) * 2,
    _c("NAV_RETURN_TO_LAUNCH"): (0, 0),
    _c("NAV_LAND"): (P1 | P2 | P4 | POSITION,) * 2,
    _c("NAV_TAKEOFF"): (P1 | P4 | POSITION,) * 2,
    _c("NAV_LOITER_TO_ALT"): (P1 | P2 | P4 | POSITION,) * 2,
    _c("NAV_ROI"): (P1 | P2 | P3 | POSITION,) * 2,
    _c("NAV_VTOL_TAKEOFF"): (P4 | POSITION, P1 | P2 | P4 | POSITION),
    _c("NAV_VTOL_LAND"): (P3 | P4 | POSITION, P1 | P2 | P3 | P4 | POSITION),
    _c("NAV_DELAY"): (P1 | P2 | P3 | P4,) * 2,
    _c("CONDITION_DELAY"): (P1,) * 2,
    _c("CONDITION_DISTANCE"): (P1,) * 2,
    _c("DO_SET_MODE"): (P1 | P2 | P3,) * 2,
    _c("DO_JUMP"): (P1 | P2,) * 2,
    _c("DO_CHANGE_SPEED"): (P1 | P2 | P3,) * 2,
    _c("DO_SET_HOME"): (P1 | P2 | P3 | P4 | POSITION,) * 2,
    _c("DO_LAND_START"): (POSITION,) * 2,
    _c("DO_SET_ROI_LOCATION"): (POSITION, P1 | POSITION),
    _c("DO_SET_ROI_WPNEXT_OFFSET"): (P1 | POSITION,) * 2,
    _c("DO_SET_ROI_NONE"): (P1,) * 2,
    _c("DO_CONTROL_VIDEO"): (P1 | P2 | P3 | P4,) * 2,
    _c("DO_SET_ROI"): (P1 | P2 | P3,) * 2,
    _c("DO_DIGICAM_CONTROL"): (P1 | P2 | P3 | P4 | POSITION,) * 2,
    _c("DO_SET_CAM_TRIGG_DIST"): (P1 | P2 | P3 | P4,) * 2,
    _c("DO_GRIPPER"): (P1 | P2,) * 2,
    _c("DO_AUTOTUNE_ENABLE"): (P1 | P2,) * 2,
    _c("DO_SET_CAM_TRIGG_INTERVAL"): (P1 | P2 | P3,) * 2,
    _c("DO_SET_MISSION_CURRENT"): (0, P1 | P2),
    _c("OBLIQUE_SURVEY"): (P1 | P2 | P3 | P4 | P5 | P6,) * 2,
    _c("COMPONENT_ARM_DISARM"): (P1 | P2,) * 2,
    _c("INJECT_FAILURE"): (P1 | P2 | P3 | P4,) * 2,
    _c("SET_CAMERA_MODE"): (P1 | P2,) * 2,
    _c("SET_CAMERA_ZOOM"): (P1 | P2 | P3,) * 2,
    _c("SET_CAMERA_FOCUS"): (P1 | P2 | P3,) * 2,
    _c("SET_CAMERA_SOURCE"): (P1 | P2 | P3,) * 2,
    _c("IMAGE_START_CAPTURE"): (P1 | P2 | P3 | P4,) * 2,
    _c("IMAGE_STOP_CAPTURE"): (P1,) * 2,
    _c("DO_TRIGGER_CONTROL"): (P1 | P2 | P3 | P4,) * 2,
    _c("VIDEO_START_CAPTURE"): (P1 | P2 | P3,) * 2,
    _c("VIDEO_STOP_CAPTURE"): (P1 | P2,) * 2,
    _c("DO_VTOL_TRANSITION"): (P1 | P2,) * 2,
    _c("CONDITION_GATE"): (P1 | P2 | POSITION, 0),
    _c("NAV_FENCE_RETURN_POINT"): (POSITION, 0),
    _c("NAV_FENCE_POLYGON_VERTEX_INCLUSION"): (P1 | P5 | P6, P1),
    _c("NAV_FENCE_POLYGON_VERTEX_EXCLUSION"): (P1 | P5 | P6, P1),
    _c("NAV_FENCE_CIRCLE_INCLUSION"): (P1 | P5 | P6, P1),
    _c("NAV_FENCE_CIRCLE_EXCLUSION"): (P1 | P5 | P6, P1),
    _c("NAV_RALLY_POINT"): (POSITION, 0),
    _c("DO_WINCH"): (P1 | P2 | P3 | P4,) * 2,
}
MISSION_RESULT = (mavlink.MAV_MISSION_INVALID_PARAM1, mavlink.MAV_MISSION_INVALID_PARAM2,
                  mavlink.MAV_MISSION_INVALID_PARAM3, mavlink.MAV_MISSION_INVALID_PARAM4,
                  mavlink.MAV_MISSION_INVALID_PARAM5_X, mavlink.MAV_MISSION_INVALID_PARAM6_Y,
                  mavlink.MAV_MISSION_INVALID_PARAM7)


def _unset(v: float | int, as_int: bool) -> bool:
    if as_int:
        return int(v) in (0, INT32_MAX, INT32_MIN)
    v = float(v)
    return math.isnan(v) or v == 0.0


def first_unsupported(command: int, values: Sequence[float | int], *, mission: bool,
                      int_xy: bool = False) -> int:
    """The 1-based index of the first of ``values`` (params 1 to len(values)) that is set
    though PX4 does not read it for ``command``; 0 when there is none (or the command has no
    entry). ``int_xy``: params 5 and 6 are int32 fields (MISSION_ITEM_INT, COMMAND_INT)."""
    masks = MASKS.get(command)
    if masks is None:
        return 0
    mask = masks[0] if mission else masks[1]
    for i, v in enumerate(values):
        if not mask >> i & 1 and not _unset(v, int_xy and i in (4, 5)):
            return i + 1
    return 0


def mission_item_problem(item: MissionItem) -> tuple[int, str] | None:
    """(MAV_MISSION_INVALID_PARAMn, why) for a mission-list item that sets a parameter PX4
    does not read for its command, else None (see the module docstring)."""
    if item.mission_type != MISSION:
        return None
    values: list[float | int] = list(item.params)
    if item.frame == FRAME_MISSION:  # x / y as MISSION_ITEM_INT carries them (int32)
        values += [item.x, item.y, item.z]
    n = first_unsupported(item.command, values, mission=True, int_xy=True)
    if not n:
        return None
    return MISSION_RESULT[n - 1], (f"item {item.seq}: command {item.command} does not use "
                                   f"param{n} (PX4 refuses a value there, NaN or 0 is unset)")


def command_problem(command: int, params: Sequence[float | int], int_xy: bool) -> str:
    """Why a command is refused for a parameter PX4 does not read ("" when it is not):
    ``params`` are its seven (COMMAND_INT: x and y as int32, ``int_xy``)."""
    n = first_unsupported(command, params, mission=False, int_xy=int_xy)
    return f"command {command}: param{n} is not used (NaN or 0 when unset)" if n else ""
