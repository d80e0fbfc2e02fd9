"""The artificial potential field of the paper's Sec. 3.2 (Eqs. 8-14) and the ``apf`` planner.

The field is computed once per query for every node of the lattice with array operations:
one Euclidean distance transform with feature indices gives, for each node q, the distance
rho = d(q, q_0) to its nearest occupied node q_0 and the unit vector n from q_0 to q; the
distance and direction to the goal q_g come from broadcasting. Nothing loops over nodes or
obstacles.

Units: lattice spacings (metres / resolution), so the gains and ranges mean the same on every
world. Decisions where the paper is open or inconsistent (``docs/decisions.md``):

* Eq. (10) sums the repulsion of "n obstacles". On a lattice the obstacles are occupied nodes;
  summing over every occupied node within d_0 would make a wall push in proportion to its
  length, so each node is repelled by its nearest occupied node only (n = 1 per point).
* Eq. (11)'s condition ``d(q, q_g) <= d_0`` is a misprint for ``d(q, q_0) <= d_0``
  (decisions P3), as in Eqs. (9) and (12).
* Eq. (12), lambda = 2: F_rep1 points from the obstacle to the UAV (along n) and F_rep2 from
  the UAV toward the goal (decisions P5): the minus sign of Eq. (12) is that of -grad, whose
  d^lambda(q, q_g) part pulls toward the goal. Both vanish at the goal.
* Eq. (13): -grad U_add points *into* the obstacle, contradicting the text ("pointing in the
  direction of the target"); we keep the magnitude k_add / rho^3 and the text's direction,
  toward the goal (decisions P4), within d_a of an obstacle.
* F_att of Eq. (8) is the vector k_att (q_g - q): magnitude k_att d(q, q_g), toward the goal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.api import register
from planner.errors import check_option
from planner.lattice import Lattice
from planner.result import Search
from planner.world import nearest_occupied_indices

GAIN_MAX = 1e6  # a gain beyond it overflows the squared distances it multiplies


@dataclass(frozen=True)
class FieldParams:
    """Gains and ranges of Eqs. (8)-(13), distances in lattice spacings.

    ``k_att`` Eq. 8 gain; ``k_rep`` Eqs. 9/11 gain (small, because the improved repulsion is
    multiplied by d(q, q_g)^lambda, hundreds of spacings squared far from the goal); ``d0``
    range of the repulsion (two spacings: only nodes next to obstacles are pushed); ``lam``
    lambda of Eq. 11 (the paper sets 2); ``k_add`` and ``d_a`` Eq. 13's escape force gain and
    range (one and a half spacings).
    """

    k_att: float = 1.0
    k_rep: float = 0.01
    d0: float = 2.0
    lam: float = 2.0
    k_add: float = 1.0
    d_a: float = 1.5

    def __post_init__(self) -> None:
        # k_att also scales the field the colony normalises by (k_att d(s, e)): > 0
        check_option(0 < self.k_att <= GAIN_MAX, "k_att",
                     f"must be in (0, {GAIN_MAX:g}] (got {self.k_att})")
        for name in ("k_rep", "k_add"):
            v = getattr(self, name)
            check_option(0 <= v <= GAIN_MAX, name, f"must be in [0, {GAIN_MAX:g}] (got {v})")
        for name in ("d0", "d_a", "lam"):
            v = getattr(self, name)
            check_option(not v <= 0, name, f"must be > 0 (got {v})")


@dataclass(frozen=True)
class APFParams(FieldParams):
    """``apf``: the improved field alone; ``max_steps`` 0 means the number of traversable
    nodes (a descent never revisits a node, so it cannot take more)."""

    max_steps: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_option(not self.max_steps < 0, "max_steps", f"must be >= 0 (got {self.max_steps})")


# -- the equations, on arrays (rho, d_g: distances; n, u_g: unit vectors, last axis) ---------
def attraction(q: np.ndarray, goal: np.ndarray, k_att: float) -> np.ndarray:
    """Eq. (8): F_att = -grad(1/2 k_att d^2(q, q_g)) = k_att (q_g - q)."""
    return k_att * (np.asarray(goal, dtype=float) - np.asarray(q, dtype=float))


def repulsion_classic(rho: np.ndarray, k_rep: float, d0: float) -> np.ndarray:
    """Eq. (9): |F_rep| = k_rep (1/rho - 1/d0) / rho^2 for 0 < rho <= d0, else 0 (along n)."""
    rho = np.asarray(rho, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = k_rep * (1.0 / rho - 1.0 / d0) / rho ** 2
    return np.where((rho > 0) & (rho <= d0), f, 0.0)


def repulsion_improved(rho: np.ndarray, d_g: np.ndarray, k_rep: float, d0: float,
                       lam: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (12): magnitudes (F_rep1 along n, away from the obstacle; F_rep2 toward the goal).

    F_rep1 = k_rep (1/rho - 1/d0) d_g^lam / rho^2,
    F_rep2 = lam/2 k_rep (1/rho - 1/d0)^2 d_g^(lam-1), both 0 beyond d0.
    """
    rho, d_g = np.asarray(rho, dtype=float), np.asarray(d_g, dtype=float)
    inside = (rho > 0) & (rho <= d0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = 1.0 / rho - 1.0 / d0
        f1 = k_rep * t * d_g ** lam / rho ** 2
        f2 = 0.5 * lam * k_rep * t ** 2 * d_g ** (lam - 1.0)
    return np.where(inside, f1, 0.0), np.where(inside, f2, 0.0)


def escape(rho: np.ndarray, k_add: float, d_a: float) -> np.ndarray:
    """Eq. (13): |F_add| = k_add / rho^3 within d_a of an obstacle (toward the goal), else 0."""
    rho = np.asarray(rho, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = k_add / rho ** 3
    return np.where((rho > 0) & (rho <= d_a), f, 0.0)


# -- the field over the lattice -------------------------------------------------------------
def _axis(shape: tuple[int, ...], ax: int, dtype: type = float) -> np.ndarray:
    """Node index along axis ``ax``, broadcastable over ``shape``."""
    return np.arange(shape[ax], dtype=dtype).reshape([-1 if a == ax else 1
                                                      for a in range(len(shape))])


def goal_distance(shape: tuple[int, ...], goal: tuple[int, ...]) -> np.ndarray:
    """d(q, q_g) in spacings at every node."""
    d2 = sum((_axis(shape, ax) - goal[ax]) ** 2 for ax in range(len(shape)))
    return np.sqrt(np.broadcast_to(d2, shape))


def force_field(occupied: np.ndarray, goal: tuple[int, ...], p: FieldParams,
                improved: bool = True, nearest: np.ndarray | None = None) -> np.ndarray:
    """F_t at every node (shape + (ndim,), spacings): Eq. (14) when ``improved`` (attraction,
    improved repulsion of Eq. 12 and escape force of Eq. 13), else Eq. (10)'s classic field
    (attraction plus the repulsion of Eq. 9).

    Every force is a scalar times one of two unit vectors, n (from the nearest occupied node,
    found by a distance transform with feature indices) or u (toward the goal), so the field
    is assembled axis by axis from two coefficient arrays. ``nearest`` is that transform's
    indices when known (:attr:`planner.world.World.nearest_occupied_index`, kept per world).
    """
    shape, nd = occupied.shape, occupied.ndim
    d_g = goal_distance(shape, goal)
    along_u = p.k_att * d_g  # Eq. 8: k_att d(q, q_g) toward the goal
    near = idx = along_n = None
    if occupied.any():
        idx = nearest_occupied_indices(occupied) if nearest is None else nearest
        rho = _feature_distance(idx)
        reach = max(p.d0, p.d_a) if improved else p.d0
        near = np.nonzero((rho > 0) & (rho <= reach))  # the repulsion is 0 everywhere else
        r, dg = rho[near], d_g[near]
        del rho
        if improved:
            f1, f2 = repulsion_improved(r, dg, p.k_rep, p.d0, p.lam)
            along_u[near] += f2 + escape(r, p.k_add, p.d_a)
        else:
            f1 = repulsion_classic(r, p.k_rep, p.d0)
        along_n = f1 / r  # n = (q - q_0) / rho below
    with np.errstate(divide="ignore", invalid="ignore"):
        along_u /= d_g  # u = (q_g - q) / d_g below
    along_u[d_g == 0] = 0.0
    del d_g
    F = np.empty(shape + (nd,))
    for ax in range(nd):
        q = _axis(shape, ax)
        F[..., ax] = along_u * (goal[ax] - q)
        if near is not None:
            F[..., ax][near] += along_n * (np.broadcast_to(q, shape)[near] - idx[ax][near])
    return F


def _feature_distance(idx: np.ndarray) -> np.ndarray:
    """The distance from each node to the node ``idx`` names, as scipy's distance transform
    computes it from its feature transform: the squares are whole numbers, summed exactly,
    so the square root gives the same bits."""
    shape = idx.shape[1:]
    d2 = np.zeros(shape, dtype=np.int64)
    for ax in range(idx.shape[0]):
        d = idx[ax] - _axis(shape, ax, np.int64)
        d2 += d * d
    return np.sqrt(d2.astype(np.float64))


def normalised(F: np.ndarray, f_ref: float) -> np.ndarray:
    """F / f_ref with magnitudes capped at 1, so that c**(F cos phi) stays in [1/c, c].

    Note 2: F_att grows with the distance to the goal and the repulsion diverges at
    obstacles, so c**(F cos phi) of Eq. (15) would overflow; the scale f_ref (the attraction
    at the start) makes the exponent a pure number and the cap keeps it bounded.
    """
    G = F / f_ref
    mag = np.sqrt(np.einsum("...i,...i->...", G, G))
    over = np.nonzero(mag > 1.0)
    G[over] /= mag[over][..., None]
    return G


def unit_moves(offsets: np.ndarray) -> np.ndarray:
    """Unit direction of each move (M, ndim)."""
    o = np.asarray(offsets, dtype=float)
    return o / np.linalg.norm(o, axis=1, keepdims=True)


# -- the planner ----------------------------------------------------------------------------
_OUTCOME = {1: "no move descends the potential", 2: "the descent circles back on itself",
            3: "the step limit was reached"}


@register("apf", params=APFParams)
def apf(lattice: Lattice, start: tuple[int, ...], goal: tuple[int, ...], *, seed: int = 1,
        progress=None, params: APFParams | None = None) -> Search:
    """Descend the improved field (Eqs. 8-14) on the lattice: from each node take the legal
    move best aligned with F_t. Deterministic (``seed`` is unused). A local minimum is
    reported as such, naming the node, its position and the nearest obstacle."""
    from planner import ants

    p = params or APFParams()
    world = lattice.world
    F = force_field(world.occupied, goal, p, improved=True, nearest=world.nearest_occupied_index)
    nd = lattice.ndim
    field = np.ascontiguousarray(F.reshape(-1, nd))
    cap = p.max_steps or int(lattice.traversable.sum())
    path = np.empty(cap + 1, dtype=np.int64)
    n, outcome = ants.descend(lattice.flat(start), lattice.flat(goal), cap,
                              lattice.move_mask.ravel(), lattice.strides.astype(np.int64),
                              unit_moves(lattice.offsets), field, path)
    nodes = lattice.unflat(path[:n])
    if progress:
        progress(1, 1)
    stats = {"steps": int(n - 1), "outcome": ("at goal", *_OUTCOME.values())[outcome]}
    if outcome == ants.AT_GOAL:
        return Search(path=nodes, stats=stats)
    stuck = tuple(int(v) for v in nodes[-1])
    where = ", ".join(f"{v:g}" for v in world.coords(np.array([stuck]))[0])
    _, near = world.nearest_occupied(world.coords(np.array([stuck]))[0])
    by = f" next to {world.obstacle_at(near)}" if near is not None else ""
    return Search(message=f"no path: apf stuck in a local minimum at node {stuck} "
                          f"({where} m){by} after {n - 1} steps: {_OUTCOME[outcome]}",
                  stats=stats)
