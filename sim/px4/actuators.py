"""The vehicle's main PWM outputs as PX4's output stage drives them, and ACTUATOR_OUTPUT_STATUS.

* Each output n does what PWM_MAIN_FUNCn says (:mod:`flight.px4_params_extra`): 0 disabled
  (reported 0), 101-104 motor 1-4, 301-306 actuator set 1-6.
* Disarmed, every enabled output sits at PWM_MAIN_DISn.
* A motor armed runs between PWM_MAIN_MINn and PWM_MAIN_MAXn at the simulated airframe's
  throttle (JSBSim's collective: the model has one for all its motors).
* Actuator set k holds the last value (-1..1) a DO_SET_ACTUATOR gave it, as a command
  (COMMAND_LONG param1-6; COMMAND_INT params 1-4 and x / y scaled by 1e7, INT32_MAX unset)
  or as a mission item passed in flight (x / y scaled the same). NaN (or INT32_MAX) leaves an
  actuator as it was; param7 is the actuator set index (only set 0, "Offboard Actuator Set
  1-6", exists). An output of a set value runs, armed, at MIN + (v + 1) / 2 * (MAX - MIN); one
  never set sits at its disarmed value.

ACTUATOR_OUTPUT_STATUS carries the outputs in microseconds and, in ``active``, how many there
are (PX4 sends its output count there).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from pymavlink.dialects.v20 import common as mavlink

from flight.px4_params_extra import ACTUATOR_SET1, MOTOR1, OUTPUTS

SET_SIZE = 6  # actuators in an actuator set (DO_SET_ACTUATOR params 1-6)
INT_SCALE = 1e7  # DO_SET_ACTUATOR params 5 and 6 in an int32 field (COMMAND_INT, mission item)
INT32_MAX = 2**31 - 1


def decode(params: Sequence[float], x: int | None = None, y: int | None = None
           ) -> list[float]:
    """Actuators 1-6 of a DO_SET_ACTUATOR (NaN: leave as it is): ``params`` 1-4 (and 5-6 as
    floats for COMMAND_LONG), or ``x`` / ``y`` as int32 scaled by 1e7."""
    values = [float(v) for v in params[:4]]
    if x is None or y is None:
        values += [float(v) for v in params[4:6]]
    else:
        values += [math.nan if v == INT32_MAX else v / INT_SCALE for v in (x, y)]
    return values + [math.nan] * (SET_SIZE - len(values))


class Actuators:
    """The output stage of one vehicle (see the module docstring); ``params`` live."""

    def __init__(self, params: Mapping[str, float]) -> None:
        self.params = params
        self.set_values = [math.nan] * SET_SIZE  # actuator set 1 (index 0), -1..1

    def apply(self, values: Sequence[float], index: float = 0.0) -> str:
        """A DO_SET_ACTUATOR's values for actuator set ``index``: "" when applied, else why
        not."""
        if not (math.isnan(index) or index == 0.0):
            return f"actuator set {index:g} does not exist (only set 0)"
        bad = [v for v in values if not (math.isnan(v) or -1.0 <= v <= 1.0)]
        if bad:
            return f"actuator values must be -1..1 (or NaN: unchanged), got {bad[0]:g}"
        for k, v in enumerate(values[:SET_SIZE]):
            if not math.isnan(v):
                self.set_values[k] = float(v)
        return ""

    def passed(self, item) -> None:
        """A mission item the flight has just passed: a DO_SET_ACTUATOR applies its values
        (x / y scaled by 1e7, z the set index), as PX4's navigator issues it."""
        if item.command == mavlink.MAV_CMD_DO_SET_ACTUATOR:
            self.apply(decode(item.params, item.x, item.y), item.z)

    def outputs(self, armed: bool, throttle: float) -> list[float]:
        """Every main output now, microseconds."""
        return [self._output(n, armed, throttle) for n in range(1, OUTPUTS + 1)]

    def _output(self, n: int, armed: bool, throttle: float) -> float:
        p = self.params
        func = int(p[f"PWM_MAIN_FUNC{n}"])
        if func == 0:
            return 0.0
        dis, lo, hi = (float(p[f"PWM_MAIN_{k}{n}"]) for k in ("DIS", "MIN", "MAX"))
        if not armed:
            return dis
        if MOTOR1 <= func < MOTOR1 + 4:
            return lo + min(max(throttle, 0.0), 1.0) * (hi - lo)
        v = self.set_values[func - ACTUATOR_SET1]
        return dis if math.isnan(v) else lo + (v + 1.0) / 2.0 * (hi - lo)

    def status(self, us: int, armed: bool, throttle: float
               ) -> mavlink.MAVLink_actuator_output_status_message:
        out = self.outputs(armed, throttle)
        return mavlink.MAVLink_actuator_output_status_message(us, len(out),
                                                               out + [0.0] * (32 - len(out)))
