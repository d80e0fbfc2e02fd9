"""Seeded random scenarios a planner has never seen, for the flight-truth trials and tests:
boxes and cylinders (and sometimes a hill) in 2-D and 3-D worlds at the multirotor's scale
(10 m nodes) or the fixed-wing's (100 m nodes), a start and a goal far apart that the planner
can join with its margin, and with or without a steady wind.
"""

from __future__ import annotations

import numpy as np

from planner.api import reachable
from planner.lattice import Lattice
from planner.scenario import Scenario, VehicleKind, parse_scenario

ORIGIN = {"lat": 47.397742, "lon": 8.545594, "alt": 488.0}
# per vehicle: node spacing, nodes per axis (x, y, z), d_min choices (one multirotor choice
# below the node spacing, where a shape can reach between nodes), cruise speeds, band, and
# where the start lies as a fraction of the extent (a fixed-wing's within PX4's MIS_DIST_1WP
# of home, the world's origin)
SCALE = {
    VehicleKind.MULTIROTOR: dict(res=10.0, size=(30, 30, 8), d_min=(6.0, 10.0, 12.0, 15.0),
                                 cruise=(4.0, 6.0, 8.0, 10.0, 12.0), v_max=12.0,
                                 band=(10.0, 70.0), z=20.0, corner=(0.05, 0.15)),
    VehicleKind.FIXED_WING: dict(res=100.0, size=(60, 60, 8), d_min=(100.0, 150.0),
                                 cruise=(34.0, 40.0), v_max=55.0, band=(150.0, 700.0),
                                 z=300.0, corner=(0.03, 0.10)),
}


def _obstacles(rng: np.random.Generator, extent: np.ndarray, height: float, ndim: int,
               keep_clear: list[np.ndarray], clear: float) -> list[dict]:
    """Boxes and cylinders that keep ``clear`` metres from each point of ``keep_clear``."""
    out: list[dict] = []
    for _ in range(int(rng.integers(3, 9))):
        for _try in range(20):
            c = rng.uniform(0.15, 0.85, 2) * extent[:2]
            half = rng.uniform(0.03, 0.12, 2) * extent[:2]
            if all(np.all(np.abs(p[:2] - c) > half + clear) for p in keep_clear):
                break
        else:
            continue
        top = float(rng.uniform(0.4, 1.0) * height)
        if rng.random() < 0.7:
            lo, hi = c - half, c + half
            out.append({"kind": "box", "min": [*map(float, lo), 0.0],
                        "max": [*map(float, hi), top]})
        else:
            out.append({"kind": "cylinder", "center": [*map(float, c)],
                        "radius": float(half.min()), "z": [0.0, top]})
    return out


def random_scenario(seed: int, vehicle: str = VehicleKind.MULTIROTOR, ndim: int = 3,
                    wind: bool = False, max_tries: int = 40) -> Scenario:
    """A solvable random scenario for ``vehicle`` (the planner can join start and goal while
    keeping d_min plus the vehicle's margin)."""
    rng = np.random.default_rng(seed)
    sc = SCALE[VehicleKind(vehicle)]
    res = sc["res"]
    size = sc["size"] if ndim == 3 else sc["size"][:2]
    extent = (np.array(size) - 1) * res
    z = sc["z"]
    h_min, h_max = sc["band"]
    for _ in range(max_tries):
        d_min = float(rng.choice(sc["d_min"]))
        cruise = float(rng.choice(sc["cruise"]))
        corner = rng.uniform(*sc["corner"], 2) * extent[:2]
        start = np.array([corner[0], corner[1], z])
        goal = np.array([extent[0] - corner[1], extent[1] - corner[0], z])
        start[:2] = np.round(start[:2] / res) * res
        goal[:2] = np.round(goal[:2] / res) * res
        obstacles = _obstacles(rng, np.append(extent[:2], 0.0), 0.8 * h_max, ndim,
                               [start, goal], 4 * d_min)
        mission = {"start": start[:ndim].tolist(), "goal": goal[:ndim].tolist(),
                   "h_min": h_min, "h_max": h_max, "v_max": sc["v_max"], "d_min": d_min,
                   "vehicle": str(vehicle), "cruise_speed": cruise}
        if ndim == 2:
            mission["altitude"] = z
        if wind:
            mission["wind"] = f"{float(rng.choice([3.0, 5.0])):g}@{int(rng.integers(0, 360))}"
        doc = {"world": {"origin": ORIGIN, "size": list(size), "resolution": res},
               "obstacle": obstacles, "mission": mission}
        try:
            scn = parse_scenario(doc, f"<random {vehicle} {ndim}-D #{seed}>")
        except ValueError:
            continue
        lat = Lattice(scn.world, scn.mission.flight_constraints)
        if lat.is_traversable(scn.start_node) and lat.is_traversable(scn.goal_node) and \
                reachable(lat, scn.start_node, scn.goal_node):
            return scn
    raise RuntimeError(f"no solvable random scenario for seed {seed} in {max_tries} tries")
