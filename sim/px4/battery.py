"""The vehicle's battery: a pack that discharges with the power the flight demands.

Each airframe has a :class:`Pack`:

* ``multirotor`` (the F450): a 4S LiPo of 5 000 mAh (14.8 V nominal, 16.8 V full), the pack
  an F450 of ~1.6 kg flies ~15-18 minutes on; it hovers on ~190 W (~13 A).
* ``fixed-wing`` (the c172x): flown as an electric conversion of the Cessna 172, as the
  electric trainers of its class are built (a ~400 V pack of Li-ion cells, 108 in series,
  150 Ah or 60 kWh; ~45 kW in level cruise at 40 m/s, ~110 A), good for a little over an hour. (A
  pack this size cannot be told in SYS_STATUS, whose voltage is a uint16 in mV: it says
  "unknown" there, and BATTERY_STATUS carries the voltage split over its cells as MAVLink
  specifies for a battery above 65.534 V.)

The power demand is a rough model of the flight: standing disarmed the avionics draw a few
watts; armed, a multirotor needs its hover power, somewhat more with horizontal speed, plus
the climb's potential energy over the drive's efficiency; a fixed-wing its cruise power
scaled with the cube of the airspeed over its cruise speed, plus the climb, less when it
descends. The voltage is the open-circuit voltage of the state of charge (a LiPo / Li-ion
discharge curve per cell) less the sag of the current through the pack's resistance;
``remaining`` is the state of charge in percent, rounded up as PX4 does.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from sim.vehicle import State

G = 9.80665
CELL_MAX_MV = 0xFFFF - 1  # the most one BATTERY_STATUS voltage field holds (mV)

# open-circuit voltage per cell against the state of charge (typical LiPo / Li-ion, resting)
_SOC = (0.0, 0.05, 0.10, 0.20, 0.30, 0.40, 0.50, 0.60, 0.70, 0.80, 0.90, 1.0)
_OCV = (3.27, 3.50, 3.68, 3.74, 3.77, 3.79, 3.82, 3.87, 3.92, 3.98, 4.08, 4.20)


@dataclass(frozen=True)
class Pack:
    """A battery pack and the airframe's power needs."""

    cells: int  # in series
    capacity_ah: float
    resistance_ohm: float  # the whole pack's internal resistance
    chemistry: int  # MAV_BATTERY_TYPE
    mass_kg: float  # the aircraft's, for the climb's power
    base_w: float  # armed, at rest (multirotor: hover; fixed-wing: cruise)
    cruise_mps: float  # the speed base_w is for (fixed-wing)
    min_w: float  # the least a flight draws (descending)
    idle_w: float  # armed on the ground
    max_w: float  # what the drive can deliver
    avionics_w: float  # disarmed
    efficiency: float  # electrical to climb power


PACKS = {
    "multirotor": Pack(cells=4, capacity_ah=5.0, resistance_ohm=0.025,
                       chemistry=mavlink.MAV_BATTERY_TYPE_LIPO, mass_kg=1.6, base_w=190.0,
                       cruise_mps=0.0, min_w=120.0, idle_w=40.0, max_w=900.0, avionics_w=2.5,
                       efficiency=0.55),
    "fixed-wing": Pack(cells=108, capacity_ah=150.0, resistance_ohm=0.08,
                       chemistry=mavlink.MAV_BATTERY_TYPE_LION, mass_kg=1050.0,
                       base_w=45_000.0, cruise_mps=40.0, min_w=8_000.0, idle_w=3_000.0,
                       max_w=120_000.0,
                       avionics_w=300.0, efficiency=0.75),
}
CRITICAL_PCT = 7  # PX4's BAT_CRIT_THR (0.07): below it the vehicle may not arm


def cell_ocv(soc: float) -> float:
    """The resting voltage of one cell at state of charge ``soc`` (0..1)."""
    soc = min(max(soc, 0.0), 1.0)
    i = min(bisect_right(_SOC, soc), len(_SOC) - 1)
    s0, s1, v0, v1 = _SOC[i - 1], _SOC[i], _OCV[i - 1], _OCV[i]
    return v0 + (v1 - v0) * (soc - s0) / (s1 - s0)


class Battery:
    """One pack's charge, drawn by :meth:`draw` as simulated time passes."""

    def __init__(self, kind: str) -> None:
        self.pack = PACKS.get(kind, PACKS["multirotor"])
        self.soc = 1.0  # state of charge, 0..1
        self.current_a = 0.0
        self.consumed_mah = 0.0
        self.energy_j = 0.0

    def power(self, s: State, armed: bool) -> float:
        """What the flight at state ``s`` draws from the pack (watts)."""
        p = self.pack
        if not armed:
            return p.avionics_w
        if s.on_ground:
            return p.idle_w
        if p.cruise_mps <= 0:  # rotorcraft: hover power, more with speed
            w = p.base_w * (1.0 + 0.004 * s.ground_speed ** 2)
        else:
            w = p.base_w * (max(s.airspeed, 1.0) / p.cruise_mps) ** 3
        w += p.mass_kg * G * s.vu / p.efficiency  # the climb (less power descending)
        return min(max(w, p.min_w), p.max_w)

    def draw(self, dt: float, s: State, armed: bool) -> None:
        """``dt`` seconds of the flight at state ``s``."""
        if not dt > 0:
            return
        v = max(self.voltage_open(), 1e-3)
        self.current_a = self.power(s, armed) / v
        ah = self.current_a * dt / 3600.0
        self.soc = max(0.0, self.soc - ah / self.pack.capacity_ah)
        self.consumed_mah += ah * 1000.0
        self.energy_j += self.current_a * v * dt

    def voltage_open(self) -> float:
        return self.pack.cells * cell_ocv(self.soc)

    @property
    def voltage(self) -> float:
        """The pack's voltage under the present load."""
        return max(0.0, self.voltage_open() - self.current_a * self.pack.resistance_ohm)

    @property
    def remaining_pct(self) -> int:
        """State of charge in percent, rounded up (PX4: ceil of remaining * 100)."""
        return int(min(100, math.ceil(self.soc * 100.0 - 1e-9)))

    @property
    def critical(self) -> bool:
        return self.remaining_pct < CRITICAL_PCT

    def sys_status_fields(self) -> tuple[int, int, int]:
        """SYS_STATUS (voltage_battery mV, current_battery cA, battery_remaining %):
        UINT16_MAX for a voltage the uint16 cannot hold."""
        mv = int(round(self.voltage * 1000.0))
        return (mv if mv < 0xFFFF else 0xFFFF, _ca(self.current_a), self.remaining_pct)

    def battery_status(self) -> mavlink.MAVLink_battery_status_message:
        """BATTERY_STATUS: the cells' voltages (each the pack's share; a pack of more than
        ten cells as its total, split over the fields in 65.534 V parts as MAVLink
        specifies), current, charge consumed, energy and what is left."""
        cells = [0xFFFF] * 10
        ext = [0, 0, 0, 0]
        total_mv = int(round(self.voltage * 1000.0))
        if self.pack.cells <= 10:
            per = int(round(total_mv / self.pack.cells))
            cells[:self.pack.cells] = [per] * self.pack.cells
        else:
            left, i = total_mv, 0
            while left > 0 and i < 10:
                cells[i] = min(left, CELL_MAX_MV)
                left -= cells[i]
                i += 1
        time_left = int(self.soc * self.pack.capacity_ah * 3600.0 / self.current_a) \
            if self.current_a > 0 else 0
        return mavlink.MAVLink_battery_status_message(
            0, mavlink.MAV_BATTERY_FUNCTION_ALL, self.pack.chemistry, 0x7FFF, cells,
            _ca(self.current_a), int(round(self.consumed_mah)),
            int(round(self.energy_j / 100.0)), self.remaining_pct, time_remaining=time_left,
            charge_state=self.charge_state(), voltages_ext=ext)

    def charge_state(self) -> int:
        """MAV_BATTERY_CHARGE_STATE by PX4's thresholds (BAT_LOW_THR 15 %, BAT_CRIT_THR 7 %,
        BAT_EMERGEN_THR 5 %)."""
        pct = self.soc * 100.0
        if pct < 5:
            return mavlink.MAV_BATTERY_CHARGE_STATE_EMERGENCY
        if pct < CRITICAL_PCT:
            return mavlink.MAV_BATTERY_CHARGE_STATE_CRITICAL
        if pct < 15:
            return mavlink.MAV_BATTERY_CHARGE_STATE_LOW
        return mavlink.MAV_BATTERY_CHARGE_STATE_OK


def _ca(amps: float) -> int:
    """Amperes as MAVLink's int16 centiamperes (saturated)."""
    return int(max(-32768, min(32767, round(amps * 100.0))))
