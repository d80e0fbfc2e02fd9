"""The PX4 parameters the vehicle has besides those its flight reads (:mod:`flight.px4_params`
holds those): the main PWM outputs, which the simulated output stage reads
(:mod:`sim.px4.actuators`), and PX4 defaults that ground stations and PX4's own tests read,
set and compare (controller gains, sensor and estimator settings), which the vehicle stores,
lists and serves (PARAM_VALUE, MAVLink FTP's ``@PARAM/param.pck``) and the simulator's own
controllers do not read (their ``what`` says so).

Each entry is ``(type, default, lo, hi, what)`` with PX4's name, type and default
(``src/drivers/pwm_out/module.yaml``, ``mc_pos_control_params.c``, ``mc_att_control_params.c``,
``mc_rate_control_params.c``, ...): the SIH quadrotor's own values where its airframe file
sets them (motors 1 to 4 on PWM outputs 1 to 4).
"""

from __future__ import annotations

INT32, REAL32 = "INT32", "REAL32"
OUTPUTS = 8  # main PWM outputs
STORED = "stored, not read by the simulator"
# PWM_MAIN_FUNCn values the output stage simulates: disabled, motors 1-4, actuator set 1-6
MOTOR1, ACTUATOR_SET1 = 101, 301
FUNCTIONS = frozenset({0, *range(MOTOR1, MOTOR1 + 4), *range(ACTUATOR_SET1, ACTUATOR_SET1 + 6)})

Spec = tuple[str, float, float, float, str]


def _outputs() -> dict[str, Spec]:
    out: dict[str, Spec] = {}
    for n in range(1, OUTPUTS + 1):
        motor = MOTOR1 + n - 1 if n <= 4 else 0
        out[f"PWM_MAIN_FUNC{n}"] = (INT32, motor, 0, 2000, f"output function of main PWM {n} "
                                    "(0 disabled, 101-104 motor 1-4, 301-306 actuator set 1-6)")
        out[f"PWM_MAIN_DIS{n}"] = (INT32, 900, 0, 2200, f"us: main PWM {n} when disarmed")
        out[f"PWM_MAIN_MIN{n}"] = (INT32, 1000, 800, 1400, f"us: main PWM {n} at -1 / idle")
        out[f"PWM_MAIN_MAX{n}"] = (INT32, 2000, 1600, 2200, f"us: main PWM {n} at +1 / full")
    return out


def _r(default: float, lo: float, hi: float, what: str) -> Spec:
    return (REAL32, default, lo, hi, f"{what} ({STORED})")


def _i(default: int, lo: int, hi: int, what: str) -> Spec:
    return (INT32, default, lo, hi, f"{what} ({STORED})")


_STORED: dict[str, Spec] = {
    "MPC_XY_P": _r(0.95, 0.0, 2.0, "horizontal position gain"),
    "MPC_Z_P": _r(1.0, 0.0, 1.5, "vertical position gain"),
    "MPC_XY_VEL_P_ACC": _r(1.8, 1.2, 5.0, "horizontal velocity P gain"),
    "MPC_XY_VEL_I_ACC": _r(0.4, 0.0, 60.0, "horizontal velocity I gain"),
    "MPC_XY_VEL_D_ACC": _r(0.2, 0.1, 2.0, "horizontal velocity D gain"),
    "MPC_Z_VEL_P_ACC": _r(4.0, 2.0, 15.0, "vertical velocity P gain"),
    "MPC_Z_VEL_I_ACC": _r(2.0, 0.2, 3.0, "vertical velocity I gain"),
    "MPC_Z_VEL_D_ACC": _r(0.0, 0.0, 2.0, "vertical velocity D gain"),
    "MPC_XY_TRAJ_P": _r(0.5, 0.1, 1.0, "trajectory tracking gain"),
    "MPC_THR_HOVER": _r(0.5, 0.1, 0.8, "hover thrust"),
    "MPC_THR_MIN": _r(0.12, 0.05, 1.0, "minimum collective thrust"),
    "MPC_THR_MAX": _r(1.0, 0.0, 1.0, "maximum collective thrust"),
    "MPC_TILTMAX_AIR": _r(45.0, 20.0, 89.0, "deg: maximum tilt in the air"),
    "MPC_TILTMAX_LND": _r(12.0, 0.0, 89.0, "deg: maximum tilt while landing"),
    "MPC_MAN_TILT_MAX": _r(35.0, 0.0, 90.0, "deg: maximum tilt, manual"),
    "MPC_MAN_Y_MAX": _r(150.0, 0.0, 400.0, "deg/s: maximum yaw rate, manual"),
    "MPC_JERK_AUTO": _r(4.0, 1.0, 80.0, "m/s^3: jerk limit, auto"),
    "MPC_JERK_MAX": _r(8.0, 0.5, 500.0, "m/s^3: jerk limit"),
    "MPC_ACC_UP_MAX": _r(4.0, 1.0, 15.0, "m/s^2: upward acceleration limit"),
    "MPC_ACC_DOWN_MAX": _r(3.0, 1.0, 15.0, "m/s^2: downward acceleration limit"),
    "MPC_LAND_ALT1": _r(10.0, 0.0, 122.0, "m: altitude where the landing slows down"),
    "MPC_LAND_ALT2": _r(5.0, 0.0, 122.0, "m: altitude of the landing speed"),
    "MPC_TKO_RAMP_T": _r(3.0, 0.0, 5.0, "s: takeoff ramp"),
    "MPC_YAWRAUTO_MAX": _r(45.0, 0.0, 360.0, "deg/s: yaw rate, auto"),
    "MPC_HOLD_MAX_XY": _r(0.8, 0.0, 3.0, "m/s: horizontal speed of a position lock"),
    "MPC_HOLD_MAX_Z": _r(0.6, 0.0, 3.0, "m/s: vertical speed of an altitude lock"),
    "MPC_VEL_MANUAL": _r(10.0, 3.0, 20.0, "m/s: horizontal speed, position mode"),
    "MC_ROLL_P": _r(6.5, 0.0, 12.0, "roll angle gain"),
    "MC_PITCH_P": _r(6.5, 0.0, 12.0, "pitch angle gain"),
    "MC_YAW_P": _r(2.8, 0.0, 5.0, "yaw angle gain"),
    "MC_ROLLRATE_P": _r(0.15, 0.01, 0.5, "roll rate P gain"),
    "MC_ROLLRATE_I": _r(0.2, 0.0, 10.0, "roll rate I gain"),
    "MC_ROLLRATE_D": _r(0.003, 0.0, 0.01, "roll rate D gain"),
    "MC_PITCHRATE_P": _r(0.15, 0.01, 0.6, "pitch rate P gain"),
    "MC_PITCHRATE_I": _r(0.2, 0.0, 10.0, "pitch rate I gain"),
    "MC_PITCHRATE_D": _r(0.003, 0.0, 0.01, "pitch rate D gain"),
    "MC_YAWRATE_P": _r(0.2, 0.0, 0.6, "yaw rate P gain"),
    "MC_YAWRATE_I": _r(0.1, 0.0, 10.0, "yaw rate I gain"),
    "MC_YAWRATE_D": _r(0.0, 0.0, 10.0, "yaw rate D gain"),
    "MC_ROLLRATE_MAX": _r(220.0, 0.0, 1800.0, "deg/s: maximum roll rate"),
    "MC_PITCHRATE_MAX": _r(220.0, 0.0, 1800.0, "deg/s: maximum pitch rate"),
    "MC_YAWRATE_MAX": _r(200.0, 0.0, 1800.0, "deg/s: maximum yaw rate"),
    "MC_AIRMODE": _i(0, 0, 2, "air mode"),
    "MC_AT_EN": _i(0, 0, 1, "auto-tuning"),
    "IMU_GYRO_CUTOFF": _r(40.0, 0.0, 1000.0, "Hz: gyro low-pass"),
    "IMU_DGYRO_CUTOFF": _r(30.0, 0.0, 1000.0, "Hz: gyro derivative low-pass"),
    "IMU_ACCEL_CUTOFF": _r(30.0, 0.0, 1000.0, "Hz: accelerometer low-pass"),
    "IMU_GYRO_RATEMAX": _i(400, 100, 2000, "Hz: gyro control rate"),
    "SENS_BAR_AUTOCAL": _i(1, 0, 1, "baro auto-calibration against GNSS"),
    "SENS_BOARD_ROT": _i(0, 0, 40, "board rotation"),
    "EKF2_HGT_REF": _i(1, 0, 3, "estimator height reference (1: GNSS)"),
    "EKF2_GPS_CTRL": _i(7, 0, 15, "estimator GNSS fusion (bitmask)"),
    "EKF2_EV_CTRL": _i(0, 0, 15, "estimator vision fusion (bitmask)"),
    "COM_DISARM_PRFLT": _r(10.0, -1.0, 20.0, "s: disarm when armed and not taken off"),
    "NAV_DLL_ACT": _i(0, 0, 6, "data link loss action"),
    "NAV_RCL_ACT": _i(2, 0, 6, "RC loss action"),
    "MIS_YAWMODE": _i(1, 0, 3, "heading in missions"),
    "SYS_AUTOSTART": _i(10040, 0, 9999999, "airframe (10040: SIH quadrotor X)"),
    "SDLOG_MODE": _i(0, -1, 4, "logging start"),
    "SDLOG_PROFILE": _i(1, 0, 4095, "logged topics (bitmask)"),
    "CBRK_SUPPLY_CHK": _i(894281, 0, 894281, "power check circuit breaker"),
    "CBRK_USB_CHK": _i(197848, 0, 197848, "USB check circuit breaker"),
    "CBRK_IO_SAFETY": _i(22027, 0, 22027, "IO safety circuit breaker"),
}


def table(have: set[str]) -> dict[str, Spec]:
    """These parameters, those named in ``have`` left out (the main table has them)."""
    return {k: v for k, v in {**_outputs(), **_STORED}.items() if k not in have}
