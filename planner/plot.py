"""Pictures of worlds and paths (matplotlib, PNG), in the manner of the paper's Figs. 8-10."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from planner.files import write_figure
from planner.world import World

MAX_VOXELS_PER_AXIS = 30


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _pool(occ: np.ndarray, f: int) -> np.ndarray:
    """Block-pool a 3-D boolean array by factor f (a voxel is drawn if half its nodes are)."""
    if f == 1:
        return occ
    pad = [(0, (-n) % f) for n in occ.shape]
    o = np.pad(occ, pad)
    s = o.shape
    return o.reshape(s[0] // f, f, s[1] // f, f, s[2] // f, f).mean(axis=(1, 3, 5)) >= 0.5


def draw_world(ax, world: World, traversable: np.ndarray | None = None) -> None:
    """Obstacles on ``ax``: a map image in 2-D, voxels (pooled when large) in 3-D."""
    r = world.resolution
    if world.ndim == 2:
        img = np.where(world.occupied, 0.0, 1.0)
        if traversable is not None:
            img = np.where(~world.occupied & ~traversable, 0.6, img)
        ext = (-r / 2, (world.shape[0] - 0.5) * r, -r / 2, (world.shape[1] - 0.5) * r)
        ax.imshow(img.T, origin="lower", cmap="gray", vmin=0, vmax=1, extent=ext,
                  interpolation="nearest")
        ax.set_xlabel("x east (m)")
        ax.set_ylabel("y north (m)")
        ax.set_aspect("equal")
        return
    f = max(1, int(np.ceil(max(world.shape) / MAX_VOXELS_PER_AXIS)))
    vox = _pool(world.occupied, f)
    edges = [np.arange(n + 1) * f * r - r / 2 for n in vox.shape]
    x, y, z = np.meshgrid(*edges, indexing="ij")
    import matplotlib

    # colour by height so that stacked voxels read as terrain and buildings
    layer = np.broadcast_to(np.arange(vox.shape[2]) / max(1, vox.shape[2] - 1), vox.shape)
    colors = matplotlib.colormaps["terrain"](0.15 + 0.6 * layer)
    colors[..., 3] = 0.3
    ax.voxels(x, y, z, vox, facecolors=colors, edgecolor=(0.2, 0.2, 0.2, 0.1), linewidth=0.2,
              zorder=1)
    # draw in zorder, not by depth, so that paths stay visible in front of the obstacles
    ax.computed_zorder = False
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_zlabel("z up (m)")
    ext = world.extent
    ax.set_xlim(0, ext[0])
    ax.set_ylim(0, ext[1])
    ax.set_zlim(0, max(ext[2], r))


def draw_path(ax, points: np.ndarray, label: str, ndim: int, **kw) -> None:
    p = np.asarray(points, dtype=float)
    if len(p) == 0:
        return
    kw.setdefault("zorder", 5)
    if ndim == 2:
        ax.plot(p[:, 0], p[:, 1], label=label, **kw)
    else:
        ax.plot(p[:, 0], p[:, 1], p[:, 2], label=label, **kw)


def world_figure(world: World, path: str | Path, start: Sequence[float] | None = None,
                 goal: Sequence[float] | None = None,
                 paths: dict[str, np.ndarray] | None = None,
                 traversable: np.ndarray | None = None, title: str = "",
                 history: dict[str, Sequence[float | None]] | None = None) -> Path:
    """Draw the world, optional start/goal and named paths (metres), and convergence curves."""
    plt = _pyplot()
    three = world.ndim == 3
    ncols = 2 if history else 1
    fig = plt.figure(figsize=(7 * ncols, 6.5))
    ax = fig.add_subplot(1, ncols, 1, projection="3d" if three else None)
    draw_world(ax, world, traversable)
    for name, pts in (paths or {}).items():
        draw_path(ax, pts, name, world.ndim, linewidth=2)
    for p, mark, lab in ((start, "o", "start"), (goal, "*", "goal")):
        if p is not None:
            q = np.asarray(p, dtype=float)
            if three:
                ax.scatter(*q[:3], marker=mark, s=80, label=lab, depthshade=False, zorder=6)
            else:
                ax.scatter(q[0], q[1], marker=mark, s=80, label=lab, zorder=5)
    if paths or start is not None:  # below the map, where it hides no obstacle
        n = len(paths or {}) + (start is not None) + (goal is not None)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1 if three else -0.08),
                  ncol=min(3, n), fontsize=8, frameon=False)
    ax.set_title(title or "world")
    if history:
        hx = fig.add_subplot(1, ncols, 2)
        for name, h in history.items():
            y = np.array([np.nan if v is None else v for v in h], dtype=float)
            hx.plot(np.arange(1, len(y) + 1), y, label=name)
        hx.set_xlabel("iteration")
        hx.set_ylabel("best path length (m)")
        hx.set_title("convergence")
        hx.grid(alpha=0.3)
        hx.legend()
    fig.tight_layout()
    out = Path(path)
    try:
        write_figure(fig, out, dpi=110)
    finally:
        plt.close(fig)
    return out
