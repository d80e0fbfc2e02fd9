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
                  progress: ProgressCallback | None = None, *, margin: bool = True,
                  **options) -> PlanResult:
    """Plan a loaded scenario with its ``[planner]`` defaults, overridden by the arguments.

    With ``margin`` (the default) the path keeps d_min plus the scenario's margin
    (:attr:`Mission.flight_constraints`), so that the mission made of it flies clean; without
    it, d_min alone (the paper's problem, as ``uavtp bench`` poses it).

    ``known = true`` moving obstacles are avoided where they will be when the vehicle passes
    (:func:`planner.spacetime.plan_in_time`); ``known = false`` ones are not the planner's
    to know (the vehicle sees them in flight).

    The file's options apply where the chosen algorithm has such an option (``ants`` means
    nothing to Dijkstra, so ``algorithm="dijkstra"`` drops it); options given here must all
    be valid for it.
    """
    d = scenario.planner
    algorithm = algorithm or d.algorithm
    accepted = option_names(algorithm)
    opts = {**{k: v for k, v in d.as_options().items() if k in accepted}, **options}
    if margin:
        _ends_keep_the_margin(scenario)
    constraints = scenario.mission.flight_constraints if margin else scenario.constraints
    seed = d.seed if seed is None else seed
    known = [m for m in scenario.moving if m.known]
    if known:  # avoided at the times the vehicle passes them (planner.spacetime)
        from planner.spacetime import plan_in_time, scenario_timing

        return plan_in_time(scenario.world, scenario.start_node, scenario.goal_node, algorithm,
                            known, scenario_timing(scenario), constraints=constraints,
                            seed=seed, progress=progress, **opts)
    return plan(scenario.world, scenario.start_node, scenario.goal_node,
                algorithm, constraints=constraints, seed=seed, progress=progress, **opts)


def _ends_keep_the_margin(scenario: Scenario) -> None:
    """A start or goal that keeps d_min but not d_min + margin: no mission from or to it can
    fly clean; say which and by how much."""
    m, w = scenario.mission, scenario.world
    need = m.flight_constraints.d_min
    for what, node in (("start", scenario.start_node), ("goal", scenario.goal_node)):
        d = float(w.clearance[node])
        if d < need:
            raise PlanningError(f"{scenario.source}: mission.{what}: {d:g} m from the nearest "
                                f"obstacle, but the flight needs d_min {m.d_min:g} m + margin "
                                f"{m.margin_m:g} m (the vehicle's tracking envelope); move it "
                                "or set [mission] margin")
