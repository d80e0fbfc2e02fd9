"""The planners the paper benchmarks compare, by key: algorithm name plus options.

ACO-APF is shown five ways in every colony table (``planner/aco_variants.py`` documents each
switch):

* ``aco-apf-paper`` ("ACO-APF as published"): the paper's description taken literally: Eq.
  (6) heuristic, Eq. (1)'s roulette, no pruning, no loop elimination, no shortcut pass;
* ``aco-apf`` ("ACO-APF colony"): the planner's defaults, an ant colony whose own walks give
  the answer (ACS's q0 rule and local update, loop elimination per ant, the shortcut pass,
  MMAS-style restarts: decisions D5);
* ``aco-apf-merge`` ("ACO-APF + exact merge"): the defaults plus ``merge="exact"``, each
  iteration's walks joined by an exact shortest-path search (Blum's construct-merge-solve);
* ``aco-apf-blind`` ("blind walks"): the defaults with alpha = beta = 0, no pheromone, no
  heuristic, no field: what the walks and their repairs do alone;
* ``aco-apf-blind-merge`` ("blind walks + exact merge"): the same with the merge, which shows
  the merge, not the colony, doing the work.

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


PAPER = {"heuristic": "paper", "merge": "none", "loops": False, "shortcut": False,
         "prune": math.inf, "q0": 0.0, "xi": 0.0, "restart": 0}
MERGE = {"merge": "exact"}
BLIND = {"alpha": 0.0, "beta": 0.0}

VARIANTS: dict[str, Variant] = {v.key: v for v in (
    Variant("aco", "aco", "ACO (ant system)"),
    Variant("mmas", "mmas", "MMAS"),
    Variant("eaco", "eaco", "EACO (elitist)"),
    Variant("apf-aco", "apf-aco", "APF-ACO"),
    Variant("aco-apf-paper", "aco-apf", "ACO-APF as published", PAPER),
    Variant("aco-apf", "aco-apf", "ACO-APF colony (default)"),
    Variant("aco-apf-merge", "aco-apf", "ACO-APF + exact merge (CMSA)", MERGE),
    Variant("aco-apf-blind", "aco-apf", "blind walks (alpha = beta = 0)", BLIND),
    Variant("aco-apf-blind-merge", "aco-apf", "blind walks + exact merge", {**BLIND, **MERGE}),
    Variant("aco-peer", "aco", "ours: aco with the peer's heuristic 1/d(j, goal)",
            {"heuristic": "goal", "alpha": 1.0, "beta": 5.0, "rho": 0.1}),
    Variant("rrt-star", "rrt-star", "RRT*"),
    Variant("dijkstra-flight", "dijkstra-flight", "Dijkstra over (node, move): flight optimum"),
    Variant("astar", "astar", "A*"),
    Variant("jps", "jps", "JPS"),
    Variant("rrt", "rrt", "RRT"),
    Variant("dijkstra", "dijkstra", "Dijkstra"),
)}

ACO_APF = ("aco-apf-paper", "aco-apf", "aco-apf-merge", "aco-apf-blind", "aco-apf-blind-merge")

LEGEND = ("ACO-APF as published = Eq. 6 heuristic and Eq. 1's roulette literally, no pruning, "
          "no loop elimination, no shortcut; colony (default) = the planner's defaults, the "
          "colony's own walks (ACS q0 rule and local update, loop elimination per ant, "
          "shortcut pass, restarts); + exact merge = merge=\"exact\", each iteration's walks "
          "joined by an exact shortest-path search (construct-merge-solve, not ACO); blind "
          "walks = alpha = beta = 0 (no pheromone, heuristic or field), alone and with the "
          "merge. Baselines run with the post-steps off.")


def get(key: str) -> Variant:
    return VARIANTS[key]


def paper_key(key: str) -> str:
    """The paper's row beside variant ``key``: its one ACO-APF stands beside each of our
    three readings."""
    return "aco-apf" if key in ACO_APF else key
