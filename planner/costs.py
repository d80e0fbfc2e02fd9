"""The cost a colony minimises, as options (no numba here: a scenario file's ``[planner]``
options are checked against it when the file is read). The cost itself and its exact optimum
are :mod:`planner.flight_cost`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.errors import check_option

COSTS = ("length", "flight")


@dataclass(frozen=True)
class CostWeights:
    """The cost's kind and weights (spacings of flight per unit: a 90 degree turn costs
    ``w_turn`` spacings, a spacing climbed ``w_climb``, descended ``w_descent``; exposure
    ``w_clear`` per unit of e per spacing flown)."""

    cost: str = "length"
    w_turn: float = 1.0
    w_climb: float = 1.0
    w_descent: float = 0.5
    w_clear: float = 5.0

    def __post_init__(self) -> None:
        check_option(self.cost in COSTS, "cost",
                     f"must be one of {', '.join(COSTS)} (got {self.cost!r})")
        for name in ("w_turn", "w_climb", "w_descent", "w_clear"):
            v = getattr(self, name)
            check_option(0 <= v < math.inf, name, f"must be >= 0 and finite (got {v})")

    @property
    def flight(self) -> bool:
        return self.cost == "flight"

    def packed(self) -> np.ndarray:
        """The weights the kernels read, in the order of :mod:`planner.flight_cost`'s
        ``W_*`` (all 0 for ``cost = "length"``)."""
        if not self.flight:
            return np.zeros(4)
        return np.array([self.w_turn, self.w_climb, self.w_descent, self.w_clear])


