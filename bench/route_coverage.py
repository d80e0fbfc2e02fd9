"""Where the colony's walks go: how much of the exact flight optimum's route they come near.

    python -m bench.route_coverage [--worlds W,...] [--rows R,...] [--runs N] [--radius R]
                                   [--json FILE]

Issue 17's two open cells of ``uavtp bench flight`` (maze_500 and city_3d above 1.02 x the
exact flight optimum). The repairs (shortcut, segment shifts) are local: they straighten a
walk, they do not move it to another route. So the colony can only reach the optimum if some
walk came near it. Per world, per row of ``bench.flight`` (default: the colony, the colony
without its field, the blind walks), seeds 1..N: the row's flight cost x the exact optimum,
and ``near`` = the share of the optimum's nodes that lie within ``radius`` nodes (x-y, in plan:
buildings make routes differ sideways) of a node that some arrived walk of the run visited.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from bench import flight
from bench import measure as bm
from bench.report import Column, machine, machine_text, markdown, row
from planner.errors import UserError
from planner.files import write_json

WORLDS = ("maze_500", "city_3d")
ROWS = ("field", "no-field", "blind")
RADIUS = 2
COLUMNS = (Column("x_ref", "x ref", ".4f", paper=False),
           Column("near", "optimum's nodes near a walk", ".3f", paper=False))


def near_share(visited: np.ndarray, route: np.ndarray, radius: int) -> float:
    """The share of ``route``'s nodes (n, ndim) within ``radius`` nodes (Chebyshev, in the
    first two axes) of a True node of ``visited`` (the lattice's shape)."""
    plan = visited.any(axis=tuple(range(2, visited.ndim))) if visited.ndim > 2 else visited
    if radius > 0:
        plan = ndimage.binary_dilation(plan, np.ones((3, 3), bool), iterations=radius)
    route = np.asarray(route)
    return float(plan[route[:, 0], route[:, 1]].mean())


@contextlib.contextmanager
def recorded_walks(shape: Sequence[int]) -> Iterator[np.ndarray]:
    """While open, every colony run marks the nodes of its arrived walks in the yielded
    array (after each iteration's walk, before the repairs). A diagnostic: it wraps
    ``planner.colony.Colony.walk`` and puts it back on exit."""
    from planner import colony

    seen = np.zeros(int(np.prod(shape)), dtype=bool)
    walk = colony.Colony.walk

    def recording(self: colony.Colony, it: int) -> None:
        walk(self, it)
        for k in np.flatnonzero(np.isfinite(self.lengths)):
            seen[self.paths[k, :self.plen[k]]] = True

    colony.Colony.walk = recording
    try:
        yield seen.reshape(tuple(shape))
    finally:
        colony.Colony.walk = walk


def measure(worlds: Sequence[str], rows: Sequence[str], runs: int,
            radius: int = RADIUS) -> dict[str, Any]:
    out = []
    for name in worlds:
        scn = bm.load(name)
        ref = flight.plan_unmargined(scn, "dijkstra-flight")
        if not ref.found:
            raise UserError(f"{name}: no exact reference ({ref.message})")
        ref_m, route = ref.cost["total_m"], np.asarray(ref.grid_path)
        for key in rows:
            algorithm, label, options = flight.ROWS[key]
            bm.warm_algorithm(name, algorithm, options)
            per_seed = []
            for seed in range(1, runs + 1):
                with recorded_walks(scn.world.shape) as seen:
                    r = flight.plan_unmargined(scn, algorithm, seed=seed, **options)
                cost = r.cost.get("total_m") if r.found else None
                per_seed.append({"seed": seed, "x_ref": cost / ref_m if cost else None,
                                 "near": near_share(seen, route, radius)})
            out.append(row(key, label, per_seed, COLUMNS, group=name))
    return {"bench": "route_coverage", "radius": radius, "runs": runs, "rows": out,
            "machine": machine()}


def render(res: dict[str, Any]) -> str:
    return "\n".join([
        f"Seeds 1..{res['runs']}; near = within {res['radius']} nodes in plan of a node some "
        f"arrived walk visited. {machine_text(res['machine'])}.", "",
        markdown(res["rows"], COLUMNS, first="row", group="world", paper=False)])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.route_coverage", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--worlds", default=",".join(WORLDS))
    ap.add_argument("--rows", default=",".join(ROWS), help=f"of {', '.join(flight.ROWS)}")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--radius", type=int, default=RADIUS)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    rows = a.rows.split(",")
    unknown = [r for r in rows if r not in flight.ROWS]
    if unknown or a.runs < 1 or a.radius < 0:
        ap.error(f"unknown row {unknown[0]!r}" if unknown else "--runs >= 1, --radius >= 0")
    try:
        res = measure(a.worlds.split(","), rows, a.runs, a.radius)
    except UserError as e:
        print(f"route_coverage: {e}", file=sys.stderr)
        return 2
    if a.json:
        write_json(res, str(a.json))
    print(render(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
