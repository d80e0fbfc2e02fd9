"""World model, planning algorithms and path metrics. Imports nothing else of uavtp."""

from planner.api import ProgressCallback, algorithms, option_names, plan, register
from planner.errors import PlanningError, ScenarioError, UserError
from planner.lattice import Constraints, Lattice
from planner.result import PlanResult, Search
from planner.scenario import Mission, Scenario, load_scenario
from planner.world import Origin, World

__all__ = [
    "Constraints", "Lattice", "Mission", "Origin", "PlanResult", "PlanningError",
    "ProgressCallback", "Scenario", "ScenarioError", "Search", "UserError", "World",
    "algorithms", "load_scenario", "plan", "plan_scenario", "register",
]


def plan_scenario(scenario: Scenario, algorithm: str | None = None, seed: int | None = None,
                  progress: ProgressCallback | None = None, **options) -> PlanResult:
    """Plan a loaded scenario with its ``[planner]`` defaults, overridden by the arguments.

    The file's options apply where the chosen algorithm has such an option (``ants`` means
    nothing to Dijkstra, so ``algorithm="dijkstra"`` drops it); options given here must all
    be valid for it.
    """
    d = scenario.planner
    algorithm = algorithm or d.algorithm
    accepted = option_names(algorithm)
    opts = {**{k: v for k, v in d.as_options().items() if k in accepted}, **options}
    return plan(scenario.world, scenario.start_node, scenario.goal_node,
                algorithm, constraints=scenario.constraints,
                seed=d.seed if seed is None else seed, progress=progress, **opts)
