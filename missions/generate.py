"""Regenerate the generated scenarios of ``missions/`` (seeded, so the output never changes).

    python -m missions.generate

* ``maze_30``, ``maze_100``, ``maze_500``: the static obstacle mazes of the paper's Table 4, as
  Moving AI ``.map`` files: random axis-aligned walls and blocks (about 25 % blocked) with the
  start and goal in opposite corners, redrawn until the goal is reachable.
* ``city_3d``: 200 x 200 x 50 nodes at 5 m (1 km x 1 km x 250 m) of buildings and no-fly
  cylinders.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import ndimage

from planner.files import write_text
from planner.movingai import write_map

HERE = Path(__file__).parent

MAZES = {  # name: (size, resolution m, seed)
    "maze_30": (30, 10.0, 30),
    "maze_100": (100, 10.0, 100),
    "maze_500": (500, 4.0, 500),
}


def maze(n: int, seed: int, blocked: float = 0.25) -> np.ndarray:
    """Occupancy [x, y] of an n x n obstacle maze whose corners (0,0) and (n-1,n-1) connect."""
    rng = np.random.default_rng(seed)
    for _ in range(100):
        occ = np.zeros((n, n), dtype=bool)
        while occ.mean() < blocked:
            if rng.random() < 0.6:  # a wall: long and thin
                length = rng.integers(n // 10 + 2, n // 3 + 3)
                width = rng.integers(1, max(2, n // 60) + 1)
                w, h = (length, width) if rng.random() < 0.5 else (width, length)
            else:  # a block
                w, h = rng.integers(2, max(3, n // 12) + 1, size=2)
            x, y = rng.integers(0, n - 1, size=2)
            occ[x : x + w, y : y + h] = True
        # keep the corners open so start and goal are free
        k = max(2, n // 50)
        occ[:k, :k] = False
        occ[-k:, -k:] = False
        lab, _ = ndimage.label(~occ)
        if lab[0, 0] == lab[-1, -1] != 0:
            return occ
    raise RuntimeError("could not draw a connected maze")


def maze_toml(name: str, n: int, r: float) -> str:
    far = (n - 1) * r
    return f"""# {name}: static obstacle maze of the paper's Table 4 ({n} x {n} nodes), drawn by
# missions/generate.py (seeded). Corners to corners, 2-D, flown at 30 m.
[world]
origin = {{ lat = 47.397742, lon = 8.545594, alt = 488.0 }}
resolution = {r}
map = "{name}.map"

[mission]
start = [0.0, 0.0]
goal = [{far}, {far}]
altitude = 30.0
h_min = 10.0
h_max = 120.0
v_max = 12.0
d_min = {r / 2}
vehicle = "multirotor"
cruise_speed = 10.0

[planner]
algorithm = "aco-apf"
seed = 1
ants = 80
iterations = 400
alpha = 1.5
beta = 2.0
rho = 0.5
"""


def city(seed: int = 2026) -> str:
    rng = np.random.default_rng(seed)
    r, n, nz = 5.0, 200, 50
    size = (n - 1) * r
    lines = [
        "# city_3d: 200 x 200 x 50 nodes at 5 m (2 M nodes, 1 km x 1 km x 245 m) of buildings and",
        "# no-fly cylinders, for scale. Drawn by missions/generate.py (seeded).",
        "[world]",
        "origin = { lat = 47.397742, lon = 8.545594, alt = 488.0 }",
        f"size = [{n}, {n}, {nz}]",
        f"resolution = {r}",
        "",
    ]
    # city blocks on a street grid: 100 m blocks with 20 m streets, 1-4 buildings each
    for bx in range(0, 1000, 120):
        for by in range(0, 1000, 120):
            if (bx, by) in ((0, 0), (960, 960)) or bx + 100 > size or by + 100 > size:
                continue
            for _ in range(int(rng.integers(1, 5))):
                w, d = rng.integers(4, 11, size=2) * 10
                x0 = bx + 10 * int(rng.integers(0, (100 - w) // 10 + 1))
                y0 = by + 10 * int(rng.integers(0, (100 - d) // 10 + 1))
                h = float(10 * rng.integers(2, 16))
                lines += ["[[obstacle]]", 'kind = "box"', f"min = [{x0}, {y0}, 0]",
                          f"max = [{x0 + w}, {y0 + d}, {h}]", ""]
    for i in range(6):
        cx, cy = (rng.integers(2, 9, size=2) * 110 + 50).tolist()
        lines += ["[[obstacle]]", 'kind = "cylinder"', f'name = "no-fly zone {i + 1}"',
                  f"center = [{cx}, {cy}]", f"radius = {float(rng.integers(3, 7) * 10)}",
                  f"z = [0, {(nz - 1) * r}]", ""]
    lines += [
        "[mission]",
        "start = [0.0, 0.0, 20.0]",
        f"goal = [{size}, {size}, 20.0]",
        "h_min = 10.0",
        "h_max = 120.0",
        "v_max = 12.0",
        "d_min = 5.0",
        'vehicle = "multirotor"',
        "cruise_speed = 10.0",
        "",
        "[planner]",
        'algorithm = "aco-apf"',
        "seed = 1",
    ]
    return "\n".join(lines) + "\n"


def main() -> None:
    for name, (n, r, seed) in MAZES.items():
        write_map(HERE / f"{name}.map", maze(n, seed))
        write_text(HERE / f"{name}.toml", maze_toml(name, n, r))
    write_text(HERE / "city_3d.toml", city())


if __name__ == "__main__":
    main()
