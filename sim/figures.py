"""The summary figures of a flight's samples, in pieces that combine: what lets
:class:`sim.monitor.Monitor` fold the older samples of a long flight into numbers and drop
them (a served vehicle's memory stays bounded) while its summary still covers the whole
flight, the exact smallest clearance included."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.world import World


def exact_min_clearance(w: World, q: np.ndarray, c: np.ndarray, band: np.ndarray) -> float:
    """The exact smallest clearance of the path through the band samples ``q`` (clearances
    ``c``), flown straight between consecutive ones."""
    best = float(np.min(c[band]))
    both = np.flatnonzero(band[:-1] & band[1:])
    if not len(both) or not math.isfinite(best):
        return best
    seg = np.linalg.norm(q[both + 1] - q[both], axis=1)
    # clearance is 1-Lipschitz: only a segment whose ends allow a lower value is searched
    for i in both[(c[both] + c[both + 1] - seg) / 2.0 < best]:
        best = min(best, w.segment_clearance(q[i], q[i + 1])[0])
    return best


@dataclass
class Figures:
    """The summary's figures of a run of samples, combined with :meth:`add`."""

    points: int = 0
    band_any: bool = False
    clear_band: float = math.inf
    clear_all: float = math.inf
    z_band: tuple[float, float] = (math.inf, -math.inf)
    z_all: tuple[float, float] = (math.inf, -math.inf)
    gs_max: float = 0.0
    err_sq: float = 0.0
    err_n: int = 0
    err_max: float = 0.0

    def add(self, o: Figures) -> None:
        self.points += o.points
        self.band_any |= o.band_any
        self.clear_band = min(self.clear_band, o.clear_band)
        self.clear_all = min(self.clear_all, o.clear_all)
        self.z_band = (min(self.z_band[0], o.z_band[0]), max(self.z_band[1], o.z_band[1]))
        self.z_all = (min(self.z_all[0], o.z_all[0]), max(self.z_all[1], o.z_all[1]))
        self.gs_max = max(self.gs_max, o.gs_max)
        self.err_sq += o.err_sq
        self.err_n += o.err_n
        self.err_max = max(self.err_max, o.err_max)
