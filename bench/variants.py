"""The planners the paper benchmarks compare, by key: algorithm name plus options.

ACO-APF is shown three ways in every table (``planner/aco.py`` documents each switch):

* ``aco-apf-paper`` ("ACO-APF as published"): the paper's description taken literally, Eq. (6)
  heuristic 1/(a d_je + b s) (``heuristic="paper"``), no pruning of hopeless ants, no path
  recombination (``erase``), no shortcut pass;
* ``aco-apf-raw`` ("ACO-APF raw colony"): the colony without the two post-steps on each
  iteration's best path (``erase=False, shortcut=False``) but with our detour heuristic
  (docs/decisions.md P12) and the pruning of ants that can no longer come near the best;
* ``aco-apf`` ("ACO-APF + ours"): the planner's defaults, i.e. the raw colony plus path
  recombination and the shortcut pass.

The baselines (``aco``, ``mmas``, ``eaco``, ``apf-aco``) run with their defaults (the post-steps
off) and every colony uses the scenario's [planner] values: 80 ants, 400 iterations,
alpha 1.5, beta 2.0, rho 0.5 (Table 1's choice).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Variant:
    key: str
    algorithm: str
    label: str
    options: dict[str, Any] = field(default_factory=dict)

    def json_options(self) -> dict[str, Any]:
        """The options with infinities spelled as strings (JSON has no inf)."""
        return {k: (str(v) if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in self.options.items()}


PAPER = {"heuristic": "paper", "erase": False, "shortcut": False, "prune": math.inf}
RAW = {"erase": False, "shortcut": False}

VARIANTS: dict[str, Variant] = {v.key: v for v in (
    Variant("aco", "aco", "ACO (ant system)"),
    Variant("mmas", "mmas", "MMAS"),
    Variant("eaco", "eaco", "EACO (elitist)"),
    Variant("apf-aco", "apf-aco", "APF-ACO"),
    Variant("aco-apf-paper", "aco-apf", "ACO-APF as published", PAPER),
    Variant("aco-apf-raw", "aco-apf", "ACO-APF raw colony", RAW),
    Variant("aco-apf", "aco-apf", "ACO-APF + ours"),
    Variant("astar", "astar", "A*"),
    Variant("jps", "jps", "JPS"),
    Variant("rrt", "rrt", "RRT"),
    Variant("dijkstra", "dijkstra", "Dijkstra"),
)}

ACO_APF = ("aco-apf-paper", "aco-apf-raw", "aco-apf")

LEGEND = ("ACO-APF as published = Eq. 6 heuristic literally, no pruning, no recombination, "
          "no shortcut; raw colony = our detour heuristic and pruning, no recombination or "
          "shortcut; + ours = the planner's defaults (raw colony + path recombination + "
          "shortcut pass). Baselines run with the post-steps off.")


def get(key: str) -> Variant:
    return VARIANTS[key]


def paper_key(key: str) -> str:
    """The paper's row beside variant ``key``: its one ACO-APF stands beside each of our
    three readings."""
    return "aco-apf" if key in ACO_APF else key
