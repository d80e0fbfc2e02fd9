"""Vehicle-aware shaping of a waypoint polyline: what a fixed-wing aircraft can fly."""

from __future__ import annotations

import math


def turn_radius(speed_mps: float, bank_deg: float, g: float = 9.80665) -> float:
    """Minimum level-turn radius R = v^2 / (g tan(bank)) in metres (coordinated turn)."""
    if not 0.0 < bank_deg < 90.0:
        raise ValueError(f"bank angle must be in (0, 90) degrees, got {bank_deg}")
    return speed_mps * speed_mps / (g * math.tan(math.radians(bank_deg)))
