"""OMPL's sampling planners on our worlds, beside our ``rrt`` / ``rrt-star`` (the ``ompl``
extra: ``pip install -e '.[ompl]'``, OMPL 2.0.1's nanobind wheel).

The same problem as ours (:mod:`planner.rrt`): states in the world box cut to the altitude
band, valid when at least d_min from every occupied node (``World.clearance_at``'s exact
answer, decided from the node clearances wherever they suffice: the same states accepted,
first solutions 6-11x sooner), motions checked by OMPL's discrete validator every quarter of a
lattice spacing, the planners' range our ``step_m`` (4 spacings). Every path OMPL returns is
checked again exactly (:func:`planner.metrics.unsafe_points`, the rule of
``Lattice.segment_ok``), so a segment that the discrete check let through counts as unsafe
instead of passing silently.

OMPL's random seed is process-global and can be set once (``ompl.util.RNG.setSeed``), so
each (planner, seed) runs in a fresh interpreter: a seed gives one answer. Its time budget
is the wall time our ``rrt-star`` took for the same seed (RRT and RRTConnect stop at their
first solution within it).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from typing import Any

from bench import measure as bm

PLANNERS = {"ompl-rrt": "RRT", "ompl-rrtconnect": "RRTConnect", "ompl-rrtstar": "RRTstar",
            "ompl-informed": "InformedRRTstar", "ompl-bitstar": "BITstar"}
LABELS = {"ompl-rrt": "OMPL RRT", "ompl-rrtconnect": "OMPL RRTConnect",
          "ompl-rrtstar": "OMPL RRT*", "ompl-informed": "OMPL Informed RRT*",
          "ompl-bitstar": "OMPL BIT*"}
MIN_BUDGET_S = 0.05


def available() -> str | None:
    """None if OMPL imports, else why not."""
    try:
        from ompl import base, geometric, util  # noqa: F401
    except Exception as e:  # noqa: BLE001 (any import failure means: not usable)
        return f"{type(e).__name__}: {e}"
    return None


def solve(scenario: str, planner: str, seed: int, budget_s: float) -> dict[str, Any]:
    """One OMPL run in this interpreter (call it in a fresh one: the seed is global)."""
    import numpy as np
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    from planner.lattice import Lattice
    from planner.metrics import polyline_length, turns, unsafe_points
    from planner.rrt import _box

    ou.RNG.setSeed(int(seed))
    ou.setLogLevel(ou.LOG_NONE)
    scn = bm.load(scenario)
    lat = Lattice(scn.world, scn.constraints)
    w, nd, d_min = scn.world, scn.world.ndim, scn.constraints.d_min
    lo, span = _box(lat)
    space = ob.RealVectorStateSpace(nd)
    bounds = ob.RealVectorBounds(nd)
    for i in range(nd):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(lo[i] + span[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    w.clearance_at(np.zeros((1, nd)))  # build the KD-tree before the clock starts
    valid = _validity(w, d_min)

    ss.setStateValidityChecker(valid)
    start, goal = space.allocState(), space.allocState()
    for i in range(nd):
        start[i], goal[i] = float(scn.mission.start[i]), float(scn.mission.goal[i])
    ss.setStartAndGoalStates(start, goal)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(0.25 * w.resolution / float(space.getMaximumExtent()))
    pl = getattr(og, PLANNERS[planner])(si)
    if hasattr(pl, "setRange"):
        pl.setRange(4.0 * w.resolution)  # our step_m
    ss.setPlanner(pl)
    t0 = time.perf_counter()
    ss.solve(float(budget_s))
    wall = time.perf_counter() - t0
    out: dict[str, Any] = {"seed": seed, "found": bool(ss.haveExactSolutionPath()),
                           "time_s": wall, "budget_s": budget_s}
    if out["found"]:
        path = ss.getSolutionPath()
        pts = np.array([[path.getState(k)[i] for i in range(nd)]
                        for k in range(path.getStateCount())])
        out.update(length_m=polyline_length(pts), turns=turns(pts),
                   unsafe_points=unsafe_points(lat, pts), points=pts.tolist())
    return out


def _validity(world, d_min: float):
    """OMPL's state validity: at least d_min (and more than 0) from every occupied node, the
    exact rule of ``World.clearance_at``. The distance to the nearest occupied node changes by
    at most |p - m| between a state p and its nearest lattice node m, so the node clearances
    decide most states in a few float operations; only those within |p - m| of d_min get the
    exact KD-tree query (a call from C++ into Python per state is OMPL's hot loop here)."""
    import math

    import numpy as np

    clr, res, nd = world.clearance, world.resolution, world.ndim
    top = [n - 1 for n in world.shape]
    lo_bound = max(d_min, 0.0)

    def valid(s) -> bool:
        p = [s[i] for i in range(nd)]
        m = [min(max(int(round(p[i] / res)), 0), top[i]) for i in range(nd)]
        gap = math.sqrt(sum((p[i] - m[i] * res) ** 2 for i in range(nd)))
        c = float(clr[tuple(m)])
        if c - gap >= lo_bound and c - gap > 0:
            return True
        if c + gap < d_min:
            return False
        e = float(world.clearance_at(np.array(p)[None])[0])
        return e >= d_min and e > 0

    return valid


def run(scenario: str, planner: str, seed: int, budget_s: float) -> dict[str, Any]:
    """:func:`solve` in a fresh interpreter."""
    code = (f"import json; from bench.ompl_peer import solve; "
            f"print(json.dumps(solve({scenario!r}, {planner!r}, {seed}, "
            f"{max(MIN_BUDGET_S, budget_s)!r})))")
    p = subprocess.run([sys.executable, "-c", code], cwd=bm.ROOT, capture_output=True,
                       text=True)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    if p.returncode != 0 or not lines:
        tail = (p.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"OMPL {planner} seed {seed} on {scenario} failed: {tail}")
    return json.loads(lines[-1])
