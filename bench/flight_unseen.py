"""The flight cost on worlds no default was chosen on (issue 17: "on unseen worlds").

    python -m bench.flight_unseen [--mazes N] [--cities N] [--runs R] [--keep DIR]
                                  [--json FILE] [--plot FILE]

The same rows as ``uavtp bench flight`` (the exact reference, A* scored on the flight cost,
the colony with and without its field, the blind walks, the exact merge) on worlds drawn by
``missions.generate`` with seeds that no bundled world uses: N mazes of 100 x 100 nodes at
10 m (seeds 1001 ..; maze_100 is seed 100) and N cities of 200 x 200 x 50 nodes at
5 m (seeds 2001 ..; city_3d is seed 2026), seeds 1..R of each planner (at most 3 on a city).
The scenario files are written to a temporary directory, or to ``--keep``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from bench import flight
from planner.files import write_json, write_text

MAZE_N, MAZE_RES, MAZE_SEED, CITY_SEED = 100, 10.0, 1001, 2001


def write_worlds(out: Path, mazes: int, cities: int) -> tuple[list[str], list[str]]:
    """The scenario files of the unseen worlds in ``out``: (all paths, the cities')."""
    from missions.generate import city, maze, maze_toml
    from planner.movingai import write_map

    paths, slow = [], []
    for k in range(mazes):
        name = f"maze_{MAZE_N}_seed{MAZE_SEED + k}"
        write_map(out / f"{name}.map", maze(MAZE_N, MAZE_SEED + k))
        write_text(out / f"{name}.toml", maze_toml(name, MAZE_N, MAZE_RES))
        paths.append(str(out / f"{name}.toml"))
    for k in range(cities):
        name = f"city_seed{CITY_SEED + k}"
        write_text(out / f"{name}.toml", city(CITY_SEED + k))
        paths.append(str(out / f"{name}.toml"))
        slow.append(paths[-1])
    return paths, slow


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.flight_unseen", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mazes", type=int, default=5)
    ap.add_argument("--cities", type=int, default=2)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--keep", type=Path, help="write the scenario files here")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--plot", type=Path)
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        out = a.keep or Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        worlds, slow = write_worlds(out, a.mazes, a.cities)
        res = flight.measure(a.runs, quick=False, worlds=worlds, slow=slow)
    if a.json:
        write_json(res, str(a.json))
    if a.plot:
        flight.plot(res, a.plot)
    print(flight.render(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
