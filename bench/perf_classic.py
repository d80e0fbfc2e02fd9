"""Speed and memory of the classic planners on maze_500, paper_3d and city_3d, each next to
Dijkstra (and to the sparse-matrix Dijkstra it replaced) measured in the same run.

    python -m bench.perf_classic [--runs N] [--json FILE] [--scenarios A B ...]

Every (scenario, planner) pair runs in its own process, so that peak memory is its own: the
process loads the scenario and builds the lattice, runs the planner once on a tiny world of
the same dimension (numba kernels loaded), then measures ``runs`` searches (best time).
``search_mb`` is the growth of the peak RSS during the measured searches. ``csgraph`` is the
previous reference: ``scipy.sparse.csgraph.dijkstra`` on the legal-move graph as a matrix.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numpy as np

from planner.metrics import peak_rss_mb

SCENARIOS = ("maze_500", "paper_3d", "city_3d")
PLANNERS = ("csgraph", "dijkstra", "astar", "jps", "theta", "rrt", "rrt-star")


def csgraph_dijkstra(lattice, start, goal):
    """The reference this project had before: the legal-move graph as a CSR matrix."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    from planner.result import Search

    mask = lattice.move_mask.ravel()
    n = mask.size
    rows, cols, w = [], [], []
    for m, (stride, length) in enumerate(zip(lattice.strides, lattice.step_lengths,
                                             strict=True)):
        src = np.flatnonzero(mask & np.uint32(1 << m))
        rows.append(src)
        cols.append(src + stride)
        w.append(np.full(len(src), length))
    g = csr_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))),
                   shape=(n, n))
    s, t = lattice.flat(start), lattice.flat(goal)
    dist, pred = dijkstra(g, indices=s, return_predecessors=True)
    chain = [t]
    while chain[-1] != s:
        chain.append(int(pred[chain[-1]]))
    return Search(path=lattice.unflat(np.array(chain[::-1])),
                  stats={"expanded": int(np.isfinite(dist).sum())})


def _function(name: str):
    if name == "csgraph":
        return csgraph_dijkstra
    from planner.api import get_algorithm
    return get_algorithm(name)[0]


def child(scenario: str, name: str, runs: int) -> dict:
    """One measurement, in this process."""
    from planner import load_scenario
    from planner.lattice import Constraints, Lattice
    from planner.metrics import polyline_length
    from planner.world import World

    scn = load_scenario(f"missions/{scenario}.toml")
    lat = Lattice(scn.world, scn.constraints)
    lat.move_mask, scn.world.clearance, scn.world._surface  # noqa: B018 (build them now)
    fn = _function(name)
    nd = scn.world.ndim
    tiny = World(np.zeros((5,) * nd, dtype=bool), 1.0, altitude=0.0 if nd == 2 else None)
    fn(Lattice(tiny, Constraints()), (0,) * nd, (4,) * nd, seed=1, progress=None, params=None) \
        if name != "csgraph" else fn(Lattice(tiny, Constraints()), (0,) * nd, (4,) * nd)
    before = peak_rss_mb()
    best = float("inf")
    for _ in range(runs):
        t0 = time.perf_counter()
        if name == "csgraph":
            s = fn(lat, scn.start_node, scn.goal_node)
        else:
            s = fn(lat, scn.start_node, scn.goal_node, seed=1, progress=None, params=None)
        best = min(best, time.perf_counter() - t0)
    pts = (s.points if s.points is not None else
           scn.world.coords(s.path) if s.path is not None else None)
    return {"scenario": scenario, "planner": name, "time_s": best,
            "peak_rss_mb": peak_rss_mb(), "search_mb": peak_rss_mb() - before,
            "found": pts is not None, "length_m": polyline_length(pts) if pts is not None else None,
            "expanded": s.stats.get("expanded")}


def measure(scenario: str, name: str, runs: int) -> dict:
    out = subprocess.run([sys.executable, "-m", "bench.perf_classic", "--child", scenario, name,
                          "--runs", str(runs)], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--json", default=None)
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    ap.add_argument("--planners", nargs="+", default=list(PLANNERS))
    ap.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        print(json.dumps(child(a.child[0], a.child[1], a.runs)))
        return 0
    rows = []
    print(f"{'scenario':10} {'planner':9} {'time s':>8} {'x dijk':>7} {'peak MB':>8} "
          f"{'search MB':>9} {'length m':>9} {'x opt':>6} {'expanded':>9}")
    for scn in a.scenarios:
        res = {p: measure(scn, p, a.runs) for p in a.planners}
        ref = res.get("dijkstra")
        for p, r in res.items():
            r["time_vs_dijkstra"] = r["time_s"] / ref["time_s"] if ref else None
            r["length_vs_optimum"] = (r["length_m"] / ref["length_m"]
                                      if ref and r["length_m"] else None)
            rows.append(r)
            print(f"{scn:10} {p:9} {r['time_s']:8.3f} "
                  f"{_f(r['time_vs_dijkstra'], 7, 2)} {r['peak_rss_mb']:8.0f} "
                  f"{r['search_mb']:9.1f} {_f(r['length_m'], 9, 1)} "
                  f"{_f(r['length_vs_optimum'], 6, 3)} {r['expanded'] or '':>9}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


def _f(v: float | None, width: int, prec: int) -> str:
    return f"{v:{width}.{prec}f}" if v is not None else " " * (width - 1) + "-"


if __name__ == "__main__":
    sys.exit(main())
