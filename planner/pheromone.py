"""The colony's node pheromone, stored so that evaporation costs one multiplication.

Pheromone lives on nodes (``docs/decisions.md`` P8, see :mod:`planner.aco`): tau_ij of Eq. (1)
is the pheromone of the node j entered.
"""

from __future__ import annotations

import math

import numpy as np

from planner import ants
from planner.aco import clamp
from planner.errors import PlanningError


class Pheromone:
    """Node pheromone stored as x = tau^alpha / scale with a lower bound tau_min.

    Evaporation multiplies ``scale`` by (1 - rho)^alpha instead of touching every node; a
    stored value below tau_min^alpha reads as the bound, which is exactly Eq. (4)'s clamp at
    every evaporation as long as the bound never decreases. Deposits read, add, clamp, store.
    """

    def __init__(self, tau: np.ndarray, alpha: float, tau_min: float, tau_max: float) -> None:
        _representable(tau_min, tau_max, alpha)
        self.alpha, self.tau_min, self.tau_max = alpha, tau_min, tau_max
        self.x = clamp(tau, tau_min, tau_max) ** alpha
        self.scale = 1.0
        self.inert = alpha == 0  # tau^0 = 1: pheromone cannot change any choice
        self.initial: np.ndarray | None = None  # kept by keep_initial() for restarts
        self.visits: np.ndarray | None = None  # the local update's scratch counts

    @property
    def floor(self) -> float:
        return self.tau_min ** self.alpha

    def evaporate(self, rho: float) -> None:
        if self.inert:
            return
        self.scale *= (1.0 - rho) ** self.alpha
        if self.scale < 1e-150:  # fold the scale in before it underflows
            self.x *= self.scale
            self.scale = 1.0

    def values(self) -> np.ndarray:
        """tau at every node (with alpha = 0: the stored tau^0 = 1)."""
        if self.inert:
            return self.x.copy()
        return np.maximum(self.x * self.scale, self.floor) ** (1.0 / self.alpha)

    def rebound(self, tau_min: float, tau_max: float) -> None:
        """New bounds (MMAS after a new best): every node clamped to them."""
        if self.inert:
            return
        _representable(tau_min, tau_max, self.alpha)
        self.tau_min, self.tau_max = tau_min, tau_max
        self.x = clamp(self.values(), tau_min, tau_max) ** self.alpha
        self.scale = 1.0

    def deposit(self, nodes: np.ndarray, amount: float) -> None:
        if self.inert:
            return
        ants.deposit(self.x, self.scale, self.floor, self.alpha, self.tau_min, self.tau_max,
                     nodes, float(amount))

    def keep_initial(self) -> None:
        """Remember the initial trails, for :meth:`reset`."""
        self.initial = self.values()

    def reset(self) -> None:
        """The initial trails again, within the current bounds (MMAS's restart)."""
        if self.inert or self.initial is None:
            return
        self.x = clamp(self.initial, self.tau_min, self.tau_max) ** self.alpha
        self.scale = 1.0

    def local_update(self, paths: np.ndarray, plen: np.ndarray, xi: float,
                     tau0: float) -> None:
        """ACS's local update toward ``tau0`` on the walks' nodes (decisions D5)."""
        if self.inert:
            return
        if self.visits is None:
            self.visits = np.zeros(len(self.x), dtype=np.int32)
        ants.local_update(self.x, self.scale, self.floor, self.alpha, self.tau_min,
                          self.tau_max, paths, plen, float(xi), float(tau0), self.visits)

    def deposit_all(self, paths: np.ndarray, plen: np.ndarray, amounts: np.ndarray) -> None:
        if self.inert:
            return
        ants.deposit_all(self.x, self.scale, self.floor, self.alpha, self.tau_min,
                         self.tau_max, paths, plen, amounts)


def _representable(tau_min: float, tau_max: float, alpha: float) -> None:
    """Refuse bounds whose alpha-th power a float cannot hold (tau is stored as tau^alpha):
    options such as ``tau_max = 1e300``, or MMAS's Q / (rho L) with a huge ``Q`` or a tiny
    ``rho``, would overflow there and in every deposit. (``tau_max = inf`` is no bound: the
    ant system's.)"""
    for name, tau in (("tau_min", tau_min), ("tau_max", tau_max)):
        if name == "tau_max" and tau == math.inf:
            continue
        try:
            ok = math.isfinite(tau) and math.isfinite(tau ** alpha)
        except OverflowError:
            ok = False
        if not ok:
            raise PlanningError(f"the pheromone bound {name} = {tau:.3g} to the power alpha = "
                                f"{alpha:g} is beyond a float; lower tau_max, tau0 or Q, or "
                                "raise rho")
