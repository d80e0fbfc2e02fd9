"""PX4's externally steered multicopter modes on the simulated vehicle: MANUAL, STABILIZED,
ALTCTL, POSCTL (MANUAL_CONTROL sticks), OFFBOARD (position, velocity or attitude setpoints) and
AUTO.FOLLOW_TARGET (FOLLOW_TARGET reports), when they may be entered and what the vehicle does
when what steers it goes silent (PX4's commander and failsafe rules, as far as simulated).

* Entering (DO_SET_MODE, SET_MODE): a fixed-wing is refused (these modes are flown for the
  multirotor only); the stick modes need sticks heard within COM_RC_LOSS_T, OFFBOARD a setpoint
  within COM_OF_LOSS_T (PX4's offboard signal), AUTO.FOLLOW_TARGET a vehicle in the air. The
  position estimate they need is always there. Disarmed, the mode is only selected; arming in it
  starts the flight (the vehicle stays on the ground until a climb is asked for).
* In the air, armed, once per loss (in simulated time):
  - offboard setpoints silent for COM_OF_LOSS_T in OFFBOARD: COM_OBL_RC_ACT, with PX4's
    fallbacks: 0 POSCTL, 1 ALTCTL, 2 STABILIZED while sticks are fresh (a mode PX4 cannot fly
    without them falls back to the next, the last to AUTO.RTL), 3 AUTO.RTL, 4 AUTO.LAND,
    5 AUTO.LOITER; 6 (terminate) and 7 (disarm in the air) are not simulated: AUTO.LAND.
  - sticks silent for COM_RC_LOSS_T, once heard since boot, outside the modes COM_RCL_EXCEPT
    excepts (bit 0 AUTO.MISSION, bit 1 AUTO.LOITER and AUTO.TAKEOFF, bit 2 OFFBOARD) and the
    landing and returning modes: NAV_RCL_ACT (1 AUTO.LOITER, 2 AUTO.RTL, 3 AUTO.LAND; 0 none;
    5 and 6 are not simulated: AUTO.LAND).
  A return the in-flight check refuses (it would break a constraint) lands instead.
  On the ground nothing fails over: the vehicle idles until steered again.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from flight.mission_protocol import mavutil
from planner.scenario import VehicleKind
from sim.px4.follow import FollowTarget
from sim.px4.pilot import Pilot
from sim.steered import SteeredGuidance

# PX4 main modes (px4_custom_mode.h, by pymavlink's names) of the steered modes
MAIN = {"MANUAL": mavutil.PX4_CUSTOM_MAIN_MODE_MANUAL,
        "STABILIZED": mavutil.PX4_CUSTOM_MAIN_MODE_STABILIZED,
        "ALTCTL": mavutil.PX4_CUSTOM_MAIN_MODE_ALTCTL,
        "POSCTL": mavutil.PX4_CUSTOM_MAIN_MODE_POSCTL,
        "OFFBOARD": mavutil.PX4_CUSTOM_MAIN_MODE_OFFBOARD}
FOLLOW = "AUTO.FOLLOW_TARGET"
STEERED = (*MAIN, FOLLOW)
STICK_MODES = ("MANUAL", "STABILIZED", "ALTCTL", "POSCTL")
NOT_FAILED_OVER = ("AUTO.LAND", "AUTO.RTL")  # RC loss is not acted on while landing, returning
RCL_EXCEPT = {"AUTO.MISSION": 1, "AUTO.LOITER": 2, "AUTO.TAKEOFF": 2, "OFFBOARD": 4}
OBL_ACTION = {0: "POSCTL", 1: "ALTCTL", 2: "STABILIZED", 3: "AUTO.RTL", 4: "AUTO.LAND",
              5: "AUTO.LOITER"}
RCL_ACTION = {1: "AUTO.LOITER", 2: "AUTO.RTL", 3: "AUTO.LAND"}
STICK_FALLBACK = {"POSCTL": "ALTCTL", "ALTCTL": "STABILIZED", "STABILIZED": "AUTO.RTL"}
OK = mavlink.MAV_RESULT_ACCEPTED
# cycles of a steered flight (the multirotor's own loops keep their rates): the clock and the
# telemetry stamps advance in steps finer than the 50 Hz clients pace their inputs on
STEER_HZ = 120.0


class Steering:
    """The steered modes of an :class:`sim.px4.autopilot.Autopilot` (see the module
    docstring): :meth:`enter` a mode, :meth:`start` its flight, :meth:`watch` each cycle."""

    def __init__(self, autopilot) -> None:
        self.ap = autopilot
        self._lost: set[str] = set()  # the losses acted on (until the input is back)

    def fresh(self, what: str) -> bool:
        ap = self.ap
        limit = ap.params["COM_OF_LOSS_T" if what == "offboard" else "COM_RC_LOSS_T"]
        return ap.inputs.age(what, ap.t) <= limit

    def enter(self, name: str) -> tuple[int, str]:
        ap = self.ap
        if ap.kind != VehicleKind.MULTIROTOR:
            return (mavlink.MAV_RESULT_DENIED,
                    f"mode {name} denied: the simulator flies it for the multirotor only")
        if name in STICK_MODES and not self.fresh("sticks"):
            return mavlink.MAV_RESULT_DENIED, f"mode {name} denied: no manual control (RC)"
        if name == "OFFBOARD" and not self.fresh("offboard"):
            return mavlink.MAV_RESULT_DENIED, "mode OFFBOARD denied: no offboard setpoints"
        if name == FOLLOW and (not ap.armed or ap.on_ground):
            return mavlink.MAV_RESULT_DENIED, f"mode {name} denied: not in the air"
        if ap.mode == name and ap.activity == "steered":
            return OK, ""
        ap.mode = name
        if ap.armed:
            self.start()
        return OK, ""

    def start(self) -> tuple[int, str]:
        """Fly the present (steered) mode from where the vehicle is."""
        ap = self.ap
        s = ap.state
        p = ap.params
        if ap.mode == FOLLOW:
            law = FollowTarget(ap.inputs, p, ap.home[2] - ap.geo.origin.alt, s)
        else:
            law = Pilot(ap.mode, ap.inputs, p, s)
        ap.fly_steered(SteeredGuidance(law, ap.scenario.mission.h_min))
        return OK, ""

    def watch(self) -> bool:
        """After a control cycle: act on a lost input (see the module docstring); True when
        the vehicle failed over to another mode."""
        ap = self.ap
        for what in ("sticks", "offboard"):
            if what in self._lost and self.fresh(what):
                self._lost.discard(what)
        if not ap.armed or ap.state.on_ground or ap.vehicle.landed:  # touching down counts
            return False
        if ap.mode == "OFFBOARD" and not self.fresh("offboard") and "offboard" not in self._lost:
            self._lost.add("offboard")
            self._fail_over("offboard setpoints lost",
                            OBL_ACTION.get(int(ap.params["COM_OBL_RC_ACT"]), "AUTO.LAND"))
            return True
        if ap.inputs.sticks is None or self.fresh("sticks") or "sticks" in self._lost or \
                ap.mode in NOT_FAILED_OVER or \
                int(ap.params["COM_RCL_EXCEPT"]) & RCL_EXCEPT.get(ap.mode, 0):
            return False
        self._lost.add("sticks")
        act = int(ap.params["NAV_RCL_ACT"])
        if act:
            self._fail_over("manual control lost", RCL_ACTION.get(act, "AUTO.LAND"))
        return bool(act)

    def _fail_over(self, why: str, mode: str) -> None:
        ap = self.ap
        while mode in STICK_MODES and not self.fresh("sticks"):
            mode = STICK_FALLBACK.get(mode, "AUTO.RTL")
        ap._text(f"Failsafe: {why}, {mode}", mavlink.MAV_SEVERITY_WARNING)
        result, reason = ap.set_mode(mode)
        if result != OK and mode != "AUTO.LAND":
            ap._text(f"{reason}: landing", mavlink.MAV_SEVERITY_WARNING)
            ap.set_mode("AUTO.LAND")
