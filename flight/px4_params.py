"""The PX4 parameters that decide how a vehicle flies a mission, with their default values.

One table for the mission writer, the feasibility check and the simulator, so that what is
checked is what is flown. Values are PX4's defaults (``src/modules/*/..._params.c``), with the
airframe's own values where an airframe file would set them, as PX4's airframe files do:
every multicopter sets NAV_ACC_RAD to 2 m (``rc.mc_defaults``); the simulated c172x flies
between 28 m/s (its stall is ~24 m/s) and 55 m/s, trims at 40 m/s and climbs and sinks at
4 m/s, so its FW_AIRSPD_* and FW_T_CLMB_MAX / FW_T_SINK_MAX say so.
"""

from __future__ import annotations

from types import MappingProxyType

from planner.scenario import VehicleKind

_COMMON = {
    "NAV_ACC_RAD": 10.0,  # m: horizontal acceptance radius of a waypoint
    "NAV_MC_ALT_RAD": 0.8,  # m: altitude acceptance, multicopter
    "NAV_FW_ALT_RAD": 10.0,  # m: altitude acceptance, fixed-wing
    "NAV_LOITER_RAD": 80.0,  # m: loiter radius when an item gives none
    "MIS_DIST_1WP": 900.0,  # m: home -> first waypoint
    "MIS_DIST_WPS": 900.0,  # m: between consecutive waypoints
    "MIS_TAKEOFF_ALT": 2.5,  # m: takeoff altitude when none is given
    "RTL_RETURN_ALT": 60.0,  # m above home: the return altitude
    "RTL_DESCEND_ALT": 30.0,  # m above home: where the return descends to before landing
    "MPC_XY_CRUISE": 5.0,  # m/s: multicopter mission speed when none is set
    "MPC_Z_VEL_MAX_UP": 3.0,  # m/s: multicopter climb
    "MPC_Z_VEL_MAX_DN": 1.5,  # m/s: multicopter descent
    "MPC_ACC_HOR": 3.0,  # m/s^2: multicopter horizontal acceleration in auto modes
    "FW_AIRSPD_TRIM": 15.0,  # m/s: fixed-wing cruise airspeed
    "FW_AIRSPD_MIN": 10.0,  # m/s
    "FW_AIRSPD_MAX": 20.0,  # m/s
    "FW_T_CLMB_MAX": 5.0,  # m/s
    "FW_T_SINK_MAX": 5.0,  # m/s
    "FW_LND_ANG": 5.0,  # deg: landing glide slope
}
_VEHICLE = {
    VehicleKind.MULTIROTOR: {"NAV_ACC_RAD": 2.0},
    VehicleKind.FIXED_WING: {"FW_AIRSPD_MIN": 28.0, "FW_AIRSPD_TRIM": 40.0, "FW_AIRSPD_MAX": 55.0,
                             "FW_T_CLMB_MAX": 4.0, "FW_T_SINK_MAX": 4.0},
}


def defaults(vehicle: str) -> MappingProxyType:
    """PX4's defaults for ``vehicle`` ("multirotor" or "fixed-wing"), read-only."""
    return MappingProxyType({**_COMMON, **_VEHICLE[vehicle]})


def acceptance_radius(vehicle: str) -> float:
    """NAV_ACC_RAD for ``vehicle``: the radius a waypoint without its own (param2 0) gets."""
    return defaults(vehicle)["NAV_ACC_RAD"]


def altitude_acceptance(vehicle: str) -> float:
    """NAV_MC_ALT_RAD or NAV_FW_ALT_RAD: how close in altitude an item counts as reached."""
    p = defaults(vehicle)
    return p["NAV_FW_ALT_RAD"] if vehicle == VehicleKind.FIXED_WING else p["NAV_MC_ALT_RAD"]


def climb_rates(vehicle: str) -> tuple[float, float]:
    """(climb, sink) rates in m/s: MPC_Z_VEL_MAX_UP / _DN, or FW_T_CLMB_MAX / FW_T_SINK_MAX."""
    p = defaults(vehicle)
    if vehicle == VehicleKind.FIXED_WING:
        return p["FW_T_CLMB_MAX"], p["FW_T_SINK_MAX"]
    return p["MPC_Z_VEL_MAX_UP"], p["MPC_Z_VEL_MAX_DN"]


def airspeeds(vehicle: str) -> tuple[float, float]:
    """(FW_AIRSPD_MIN, FW_AIRSPD_MAX) of a fixed-wing; (0, inf) for a multicopter."""
    if vehicle != VehicleKind.FIXED_WING:
        return 0.0, float("inf")
    p = defaults(vehicle)
    return p["FW_AIRSPD_MIN"], p["FW_AIRSPD_MAX"]


def default_speed(vehicle: str) -> tuple[float, str]:
    """The speed flown before any DO_CHANGE_SPEED, and the parameter it comes from."""
    name = "FW_AIRSPD_TRIM" if vehicle == VehicleKind.FIXED_WING else "MPC_XY_CRUISE"
    return defaults(vehicle)[name], name
