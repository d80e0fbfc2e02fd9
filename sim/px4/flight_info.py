"""FLIGHT_INFORMATION as PX4 fills it: when the vehicle armed and took off, in microseconds of
its boot clock (the fields are named UTC; PX4 and MAVSDK's ``info`` plugin use boot time),
and the flight's number (PX4's COM_FLIGHT_UUID, counting armings since boot here)."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink


class FlightInfo:
    """Watches an :class:`sim.px4.autopilot.Autopilot` for arming and takeoff."""

    def __init__(self, ap) -> None:
        self.ap = ap
        self.uuid = 0
        self.armed_t: float | None = None  # simulated seconds
        self.takeoff_t: float | None = None
        self._armed = False

    def watch(self) -> None:
        """Note an arming, a takeoff or a disarm since the last look."""
        ap = self.ap
        if ap.armed and not self._armed:
            self.uuid += 1
            self.armed_t, self.takeoff_t = ap.t, None
        elif not ap.armed:
            self.armed_t = self.takeoff_t = None
        if ap.armed and self.takeoff_t is None and \
                ap.landed_state != mavlink.MAV_LANDED_STATE_ON_GROUND:
            self.takeoff_t = ap.t
        self._armed = ap.armed

    def message(self) -> mavlink.MAVLink_flight_information_message:
        self.watch()
        t = self.ap.t

        def us(v: float | None) -> int:
            return int(v * 1e6) if v is not None else 0
        return mavlink.MAVLink_flight_information_message(
            int(t * 1000) & 0xFFFFFFFF, us(self.armed_t), us(self.takeoff_t), self.uuid)
