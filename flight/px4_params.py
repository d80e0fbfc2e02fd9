"""The PX4 parameters of the simulated vehicle: names, types, default values, the values a
vehicle accepts, and what each one does here.

One table for the mission writer, the feasibility check, the simulator and the vehicle's
parameter protocol (:mod:`sim.px4.params`), so that what is checked is what is flown and what
a ground station reads is what both use. Names, types (INT32 / REAL32) and defaults are PX4's
(``src/modules/*/..._params.c`` / ``module.yaml``), with the airframe's own values where an
airframe file would set them, as PX4's airframe files do: every multicopter sets NAV_ACC_RAD
to 2 m (``rc.mc_defaults``); the simulated c172x flies between 28 m/s (its stall is ~24 m/s)
and 55 m/s, trims at 40 m/s and climbs and sinks at 4 m/s, so its FW_AIRSPD_* and
FW_T_CLMB_MAX / FW_T_SINK_MAX say so.

Every function takes an optional ``params`` mapping (a vehicle's present values, e.g. after a
PARAM_SET or a ``.params`` file); without one it reads the defaults.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from planner.scenario import VehicleKind

INT32, REAL32 = "INT32", "REAL32"


@dataclass(frozen=True)
class Param:
    """One parameter: its MAVLink type, PX4's default, the range a vehicle stores (a value
    outside it is refused, the old one kept) and what it is."""

    type: str
    default: float
    lo: float
    hi: float
    what: str


def _r(default: float, lo: float, hi: float, what: str) -> Param:
    return Param(REAL32, default, lo, hi, what)


def _i(default: int, lo: int, hi: int, what: str) -> Param:
    return Param(INT32, default, lo, hi, what)


_TABLE: dict[str, Param] = {
    "NAV_ACC_RAD": _r(10.0, 0.05, 200.0, "m: horizontal acceptance radius of a waypoint"),
    "NAV_MC_ALT_RAD": _r(0.8, 0.05, 200.0, "m: altitude acceptance, multicopter"),
    "NAV_FW_ALT_RAD": _r(10.0, 0.05, 200.0, "m: altitude acceptance, fixed-wing"),
    "NAV_LOITER_RAD": _r(80.0, 25.0, 1000.0, "m: loiter radius when an item gives none"),
    "MIS_DIST_1WP": _r(900.0, 0.0, 100000.0, "m: home -> first waypoint (0: no limit)"),
    "MIS_DIST_WPS": _r(900.0, 0.0, 100000.0, "m: between consecutive waypoints (warning)"),
    "MIS_TAKEOFF_ALT": _r(2.5, 0.0, 10000.0, "m above home: a takeoff that gives none"),
    "MIS_TKO_LAND_REQ": _i(0, 0, 5, "takeoff/landing a mission needs (0: none)"),
    "RTL_RETURN_ALT": _r(60.0, 0.0, 10000.0, "m above home: the return altitude"),
    "RTL_DESCEND_ALT": _r(30.0, 2.0, 10000.0, "m above home: where a return descends to"),
    "RTL_TYPE": _i(0, 0, 3, "return type (0: straight home; the one simulated)"),
    "MPC_XY_CRUISE": _r(5.0, 0.5, 100.0, "m/s: multicopter mission speed when none is set"),
    "MPC_XY_VEL_MAX": _r(12.0, 0.5, 100.0, "m/s: multicopter horizontal speed limit"),
    "MPC_Z_VEL_MAX_UP": _r(3.0, 0.5, 8.0, "m/s: multicopter climb"),
    "MPC_Z_VEL_MAX_DN": _r(1.5, 0.5, 4.0, "m/s: multicopter descent"),
    "MPC_ACC_HOR": _r(3.0, 2.0, 15.0, "m/s^2: multicopter horizontal acceleration (auto)"),
    "MPC_LAND_SPEED": _r(0.7, 0.6, 4.0, "m/s: multicopter final landing descent"),
    "MPC_TKO_SPEED": _r(1.5, 1.0, 5.0, "m/s: multicopter takeoff climb"),
    "FW_AIRSPD_TRIM": _r(15.0, 0.5, 100.0, "m/s: fixed-wing cruise airspeed"),
    "FW_AIRSPD_MIN": _r(10.0, 0.5, 100.0, "m/s: fixed-wing minimum airspeed"),
    "FW_AIRSPD_MAX": _r(20.0, 0.5, 100.0, "m/s: fixed-wing maximum airspeed"),
    "FW_T_CLMB_MAX": _r(5.0, 1.0, 15.0, "m/s: fixed-wing climb"),
    "FW_T_SINK_MAX": _r(5.0, 1.0, 15.0, "m/s: fixed-wing sink"),
    "FW_R_LIM": _r(50.0, 35.0, 65.0, "deg: fixed-wing roll limit"),
    "FW_LND_ANG": _r(5.0, 1.0, 15.0, "deg: landing glide slope"),
    "GF_ACTION": _i(2, 0, 5, "geofence breach action (2: hold)"),
    "COM_ARM_WO_GPS": _i(1, 0, 1, "arming without GPS (1: allowed)"),
    "COM_RCL_EXCEPT": _i(0, 0, 31, "modes where RC loss is ignored (bitmask)"),
    "PWM_MAIN_FUNC5": _i(0, 0, 2000, "output function of main PWM 5 (0: disabled)"),
}
_VEHICLE = {
    VehicleKind.MULTIROTOR: {"NAV_ACC_RAD": 2.0},
    VehicleKind.FIXED_WING: {"FW_AIRSPD_MIN": 28.0, "FW_AIRSPD_TRIM": 40.0, "FW_AIRSPD_MAX": 55.0,
                             "FW_T_CLMB_MAX": 4.0, "FW_T_SINK_MAX": 4.0},
}


def names() -> tuple[str, ...]:
    """Every parameter's name, in the table's order (the protocol's indices)."""
    return tuple(_TABLE)


def spec(name: str) -> Param | None:
    """The parameter called ``name``, or None for one the vehicle does not have."""
    return _TABLE.get(name)


def defaults(vehicle: str) -> MappingProxyType:
    """PX4's defaults for ``vehicle`` ("multirotor" or "fixed-wing"), read-only; INT32
    parameters as ints."""
    own = _VEHICLE[vehicle]
    return MappingProxyType({k: (int(p.default) if p.type == INT32 else float(p.default))
                             if k not in own else own[k] for k, p in _TABLE.items()})


def value_problem(name: str, value: float) -> str:
    """Why ``value`` cannot be stored in parameter ``name`` ("" when it can)."""
    p = _TABLE.get(name)
    if p is None:
        return f"unknown parameter {name}"
    if not math.isfinite(value):
        return f"{name}: {value} is not a number"
    if p.type == INT32 and value != int(value):
        return f"{name} is an integer parameter, got {value:g}"
    if not p.lo <= value <= p.hi:
        return f"{name} {value:g} is outside {p.lo:g}..{p.hi:g}"
    return ""


def with_values(vehicle: str, values: Mapping[str, float] | None) -> dict[str, float]:
    """The defaults of ``vehicle`` with ``values`` over them (every value checked first: a
    ValueError names the first that cannot be stored)."""
    out = dict(defaults(vehicle))
    for k, v in (values or {}).items():
        why = value_problem(k, float(v))
        if why:
            raise ValueError(why)
        out[k] = int(v) if _TABLE[k].type == INT32 else float(v)
    return out


def _p(vehicle: str, params: Mapping[str, float] | None) -> Mapping[str, float]:
    return params if params is not None else defaults(vehicle)


def acceptance_radius(vehicle: str, params: Mapping[str, float] | None = None) -> float:
    """NAV_ACC_RAD for ``vehicle``: the radius a waypoint without its own (param2 0) gets."""
    return _p(vehicle, params)["NAV_ACC_RAD"]


def altitude_acceptance(vehicle: str, params: Mapping[str, float] | None = None) -> float:
    """NAV_MC_ALT_RAD or NAV_FW_ALT_RAD: how close in altitude an item counts as reached."""
    p = _p(vehicle, params)
    return p["NAV_FW_ALT_RAD"] if vehicle == VehicleKind.FIXED_WING else p["NAV_MC_ALT_RAD"]


def climb_rates(vehicle: str, params: Mapping[str, float] | None = None
                ) -> tuple[float, float]:
    """(climb, sink) rates in m/s: MPC_Z_VEL_MAX_UP / _DN, or FW_T_CLMB_MAX / FW_T_SINK_MAX."""
    p = _p(vehicle, params)
    if vehicle == VehicleKind.FIXED_WING:
        return p["FW_T_CLMB_MAX"], p["FW_T_SINK_MAX"]
    return p["MPC_Z_VEL_MAX_UP"], p["MPC_Z_VEL_MAX_DN"]


def airspeeds(vehicle: str, params: Mapping[str, float] | None = None
              ) -> tuple[float, float]:
    """(FW_AIRSPD_MIN, FW_AIRSPD_MAX) of a fixed-wing; (0, inf) for a multicopter."""
    if vehicle != VehicleKind.FIXED_WING:
        return 0.0, float("inf")
    p = _p(vehicle, params)
    return p["FW_AIRSPD_MIN"], p["FW_AIRSPD_MAX"]


def default_speed(vehicle: str, params: Mapping[str, float] | None = None
                  ) -> tuple[float, str]:
    """The speed flown before any DO_CHANGE_SPEED, and the parameter it comes from."""
    name = "FW_AIRSPD_TRIM" if vehicle == VehicleKind.FIXED_WING else "MPC_XY_CRUISE"
    return _p(vehicle, params)[name], name
