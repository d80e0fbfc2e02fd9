"""One entry point for every planner: ``plan(world, start, goal, algorithm=...)``.

Like ``scipy.optimize.minimize(method=...)``: algorithms register under a name and share the
lattice, the move rules, the metrics and the post-processing; each returns a :class:`Search`
that :func:`plan` turns into a :class:`PlanResult`.
"""

from __future__ import annotations

import dataclasses
import importlib
import numbers
import time
import typing
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy import ndimage

from planner import metrics
from planner.errors import BadOption, OptionError, PlanningError
from planner.lattice import Constraints, Lattice
from planner.postprocess import prune_line_of_sight
from planner.result import PlanResult, Search
from planner.world import World

ProgressCallback = Callable[[int, int], None]  # (done, total) as a planner advances
Algorithm = Callable[..., Search]

# name -> module that registers it (imported on first use)
ALGORITHM_MODULES: dict[str, str] = {
    "aco-apf": "planner.aco_variants",
    "aco": "planner.aco_variants",
    "mmas": "planner.aco_variants",
    "eaco": "planner.aco_variants",
    "aco-improved": "planner.aco_variants",
    "apf-aco": "planner.aco_variants",
    "apf": "planner.apf",
    "dijkstra": "planner.dijkstra",
    "dijkstra-flight": "planner.flight_cost",
    "astar": "planner.astar",
    "jps": "planner.jps",
    "theta": "planner.theta",
    "rrt": "planner.rrt",
    "rrt-star": "planner.rrt",
}
_REGISTRY: dict[str, tuple[Algorithm, type | None]] = {}


def register(name: str, params: type | None = None) -> Callable[[Algorithm], Algorithm]:
    """Decorator: make ``fn(lattice, start, goal, *, seed, progress, params)`` plannable.

    ``params`` is the algorithm's frozen parameter dataclass; ``plan()`` builds it from the
    keyword options (unknown names are an error) and passes it as ``params`` (None if none).
    """

    def deco(fn: Algorithm) -> Algorithm:
        _REGISTRY[name] = (fn, params)
        return fn

    return deco


def algorithms() -> list[str]:
    """Every algorithm name ``plan()`` accepts."""
    return list(ALGORITHM_MODULES)


def get_algorithm(name: str) -> tuple[Algorithm, type | None]:
    """The function and parameter class registered under ``name``."""
    if name not in ALGORITHM_MODULES:
        raise PlanningError(f"unknown algorithm {name!r} (expected one of: "
                            f"{', '.join(ALGORITHM_MODULES)})")
    if name not in _REGISTRY:
        importlib.import_module(ALGORITHM_MODULES[name])
    return _REGISTRY[name]


def option_names(name: str) -> set[str]:
    """The keyword options ``plan(..., algorithm=name)`` accepts."""
    cls = get_algorithm(name)[1]
    return {f.name for f in dataclasses.fields(cls)} if cls else set()


def make_params(cls: type | None, options: dict[str, Any], algorithm: str) -> Any:
    """Build an algorithm's frozen parameter dataclass from keyword options, checking their
    names, types and the class's limits; a bad one raises :class:`BadOption`."""
    if cls is None:
        if options:
            key = sorted(options)[0]
            raise BadOption(key, f"unknown option of {algorithm!r} (it takes none)",
                            f"{algorithm}: takes no options (got {key!r})")
        return None
    names = sorted(f.name for f in dataclasses.fields(cls))
    unknown = sorted(set(options) - set(names))
    if unknown:
        expected = f"(expected one of: {', '.join(names)})"
        raise BadOption(unknown[0], f"unknown option of {algorithm!r} {expected}",
                        f"{algorithm}: unknown option {unknown[0]!r} {expected}")
    kinds = option_kinds(cls)
    for key, value in options.items():
        what = _type_mismatch(kinds[key], value)
        if what:
            reason = f"must be {what} (got {value!r})"
            raise BadOption(key, reason, f"{algorithm}: {key} {reason}")
    try:
        return cls(**options)
    except OptionError as e:
        raise BadOption(e.key, e.reason, f"{algorithm}: {e}") from None
    except (TypeError, ValueError, ArithmeticError) as e:
        raise PlanningError(f"{algorithm}: {e}") from None


def option_kinds(cls: type) -> dict[str, tuple[type, ...]]:
    """Per option of a parameter dataclass, the types its annotation allows (bool, int, float,
    str; type(None) for an optional one)."""
    hints = typing.get_type_hints(cls)
    return {f.name: typing.get_args(hints[f.name]) or (hints[f.name],)
            for f in dataclasses.fields(cls)}


_KIND_NAMES = {bool: "a boolean", int: "an integer", float: "a number", str: "a string"}


def _type_mismatch(kinds: tuple[type, ...], value: Any) -> str:
    """'' when ``value`` fits one of ``kinds``, else what was expected. An integer is a
    number; a boolean is neither (but 0 and 1 are booleans); numpy scalars count."""
    if value is None and type(None) in kinds:
        return ""
    for kind in kinds:
        if kind is bool and (isinstance(value, bool) or value in (0, 1)
                             and isinstance(value, numbers.Integral)):
            return ""
        if kind is int and isinstance(value, numbers.Integral) and not isinstance(value, bool):
            return ""
        if kind is float and isinstance(value, numbers.Real) and not isinstance(value, bool):
            return ""
        if kind is str and isinstance(value, str):
            return ""
    names = [_KIND_NAMES.get(k, k.__name__) for k in kinds if k is not type(None)]
    return " or ".join(names) + (" or none" if type(None) in kinds else "")


def reachable(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...]) -> bool:
    """Whether any legal move chain joins start and goal.

    Every legal diagonal move crosses a cell whose nodes are all traversable, so it can be
    replaced by axis moves: face-connected components decide reachability exactly.
    """
    labels, _ = ndimage.label(lattice.traversable)
    return labels[start] != 0 and labels[start] == labels[goal]


def plan(world: World, start: tuple[int, ...], goal: tuple[int, ...],
         algorithm: str = "aco-apf", *, constraints: Constraints | None = None, seed: int = 1,
         progress: ProgressCallback | None = None, **options: Any) -> PlanResult:
    """Plan from node ``start`` to node ``goal`` on ``world`` under ``constraints``."""
    fn, cls = get_algorithm(algorithm)
    params = make_params(cls, options, algorithm)
    lattice = Lattice.of(world, constraints or Constraints())
    start, goal = _node(world, start, "start"), _node(world, goal, "goal")
    for name, node in (("start", start), ("goal", goal)):
        if not lattice.is_traversable(node):
            raise PlanningError(f"{name} node {node} is not traversable")
    t0 = time.perf_counter()
    if not reachable(lattice, start, goal):
        search = Search(message="no path: the goal is not reachable from the start")
    else:
        search = fn(lattice, start, goal, seed=seed, progress=progress, params=params)
    t_search = time.perf_counter() - t0
    result = finish(lattice, algorithm, seed, search)
    result.time_s = time.perf_counter() - t0
    result.cost = path_cost(lattice, start, goal, params, result)
    result.stats = {"search_s": t_search, **result.stats}
    return result


def finish(lattice: Lattice, algorithm: str, seed: int, search: Search) -> PlanResult:
    """Metrics, waypoints (line-of-sight pruned) and memory for a raw search outcome."""
    world = lattice.world
    rss = metrics.peak_rss_mb()
    ndim = world.ndim
    if search.path is None and search.points is None:
        return PlanResult(algorithm, seed, False, np.zeros((0, ndim), dtype=np.int64),
                          np.zeros((0, 3)), history=list(search.history),
                          converged_iteration=search.converged_iteration,
                          peak_rss_mb=rss, message=search.message or "no path found",
                          stats=dict(search.stats))
    if search.path is not None:
        grid = np.asarray(search.path, dtype=np.int64)
        pts = world.coords(grid)
        unsafe = metrics.unsafe_points(lattice, grid)
    else:
        pts = np.asarray(search.points, dtype=float)
        grid = np.rint(pts / world.resolution).astype(np.int64)
        unsafe = metrics.unsafe_points(lattice, pts)
    keep = prune_line_of_sight(lattice, pts)
    wp = pts[keep]
    if ndim == 2:
        wp = np.column_stack([wp, np.full(len(wp), world.altitude or 0.0)])
    return PlanResult(
        algorithm=algorithm, seed=seed, found=True, grid_path=grid, waypoints=wp,
        length_m=metrics.polyline_length(pts), waypoint_length_m=metrics.polyline_length(wp),
        cells=len(grid), turns=metrics.turns(pts), unsafe_points=unsafe,
        converged_iteration=search.converged_iteration, history=list(search.history),
        peak_rss_mb=rss, message=search.message, stats=dict(search.stats))


def path_cost(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...], params: Any,
              result: PlanResult) -> dict[str, Any]:
    """The plan JSON's ``cost``: the cost the algorithm minimised (its ``cost_weights()``, the
    length for the others) with its terms (:class:`planner.flight_cost.CostModel`)."""
    weights = params.cost_weights() if hasattr(params, "cost_weights") else None
    if not result.found or weights is None or not weights.flight:
        return {"kind": "length", "total_m": float(result.length_m)}
    from planner.flight_cost import CostModel

    field = params.field() if hasattr(params, "field") else None
    d_se = float(np.linalg.norm(np.subtract(goal, start)))
    return CostModel(lattice, goal, weights, field, d_se).report(result.grid_path)


def _node(world: World, node: Any, name: str) -> tuple[int, ...]:
    t = tuple(int(v) for v in np.asarray(node).ravel())
    if len(t) != world.ndim or not world.contains_node(t):
        raise PlanningError(f"{name} node {t} is outside the world {world.shape}")
    return t
