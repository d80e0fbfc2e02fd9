"""The wind a mission is flown in: a steady wind plus seeded turbulence.

Written ``SPEED[@FROM_DEG][:TURBULENCE]`` (e.g. ``6@270:moderate``: 6 m/s from the west, with
moderate turbulence), in a scenario's ``[mission] wind`` and by ``uavtp fly --wind``. The
steady speed is what the feasibility check and the planner's margin take the vehicle's
tracking envelope at (:mod:`planner.tracking`); the simulator flies the whole of it.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

# MIL-F-8785C severity index of each level (JSBSim's Milspec Dryden turbulence)
TURBULENCE = {"none": 0, "light": 3, "moderate": 4, "severe": 6}
MAX_SPEED = 30.0  # m/s: the strongest wind the simulator is asked to fly in


@dataclass(frozen=True)
class Wind:
    """Steady wind (``speed`` m/s blowing from ``from_deg`` true) plus seeded Dryden
    turbulence of a MIL-F-8785C severity."""

    speed: float = 0.0
    from_deg: float = 0.0
    turbulence: str = "none"
    seed: int = 1

    @property
    def east(self) -> float:
        return -self.speed * math.sin(math.radians(self.from_deg))

    @property
    def north(self) -> float:
        return -self.speed * math.cos(math.radians(self.from_deg))

    @property
    def calm(self) -> bool:
        return self.speed == 0 and self.turbulence == "none"

    def text(self) -> str:
        """The ``SPEED[@FROM_DEG][:TURBULENCE]`` form of this wind."""
        out = f"{self.speed:g}" + (f"@{self.from_deg:g}" if self.from_deg else "")
        return out + (f":{self.turbulence}" if self.turbulence != "none" else "")

    @classmethod
    def parse(cls, text: str, seed: int = 1) -> Wind:
        """``SPEED[@FROM_DEG][:TURBULENCE]``; ValueError with a one-line reason."""
        m = re.fullmatch(r"\s*([0-9.]+)(?:@([0-9.]+))?(?::([a-z]+))?\s*", str(text))
        if not m:
            raise ValueError("expected SPEED[@FROM_DEG][:TURBULENCE], e.g. 6@270:moderate")
        try:
            speed = float(m.group(1))
            frm = float(m.group(2) or 0.0)
        except ValueError:
            raise ValueError("speed and direction must be numbers") from None
        turb = m.group(3) or "none"
        if turb not in TURBULENCE:
            raise ValueError(f"turbulence must be one of {', '.join(TURBULENCE)}")
        if not (math.isfinite(speed) and math.isfinite(frm)):
            raise ValueError("speed and direction must be finite")
        if speed > MAX_SPEED:
            raise ValueError(f"{speed:g} m/s is more than the {MAX_SPEED:g} m/s simulated")
        return cls(speed, frm % 360.0, turb, seed)


CALM = Wind()
