"""Pictures of a flight: planned vs flown path over the obstacles, altitude and speed profiles."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.files import write_figure
from planner.plot import draw_path, draw_world
from planner.world import World
from sim.monitor import BAND, VE, VN, T, X, Y, Z


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def flight_figure(world: World, samples: np.ndarray, planned: np.ndarray, path: str | Path, *,
                  h_min: float | None = None, h_max: float | None = None,
                  v_max: float | None = None, violations: list[dict] | None = None,
                  title: str = "", view: str = "top", moving: tuple = ()) -> Path:
    """Draw the world with the planned (dashed) and flown paths, and beside it the altitude
    and ground-speed profiles with the scenario's limits; violations are red marks.

    A 3-D world is seen from above (``view="top"``, obstacle tops coloured by height) or in
    perspective (``view="3d"``, obstacles as voxels, paths at their altitude). ``moving`` obstacles
    (:class:`planner.moving.MovingObstacle`) are drawn as their tracks over the flight's time
    (dotted, a dot where each was at the flight's end)."""
    plt = _pyplot()
    fig = plt.figure(figsize=(13, 6.5))
    grid = fig.add_gridspec(2, 2, width_ratios=(1.1, 1.0))
    s = np.asarray(samples, dtype=float)
    three = world.ndim == 3 and view == "3d"
    ax = fig.add_subplot(grid[:, 0], projection="3d" if three else None)
    _paths(ax, world, s, np.asarray(planned, dtype=float).reshape(-1, 3), three)
    if moving and len(s):
        _tracks(ax, moving, float(s[0, T]), float(s[-1, T]), 3 if three else 2)
        ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title or "flight")
    alt = fig.add_subplot(grid[0, 1])
    spd = fig.add_subplot(grid[1, 1], sharex=alt)
    _profiles(alt, spd, s, h_min, h_max, v_max, violations or [])
    fig.tight_layout()
    out = Path(path)
    write_figure(fig, out, dpi=110)  # atomically, as every output
    plt.close(fig)
    return out


def _tracks(ax, moving: tuple, t0: float, t1: float, nd: int) -> None:
    """Each moving obstacle's reference point from ``t0`` to ``t1`` (seconds since arming)."""
    t = np.linspace(t0, max(t1, t0 + 1e-3), 400)
    for k, ob in enumerate(moving, start=1):
        p = np.asarray(ob.position(t), dtype=float).reshape(-1, 3)
        label = ob.name or f"moving #{k}"
        ax.plot(*p[:, :nd].T, linestyle=":", linewidth=1.4, color="tab:purple", zorder=12,
                label=f"{label} (track)")
        ax.plot(*p[-1:, :nd].T, marker="o", color="tab:purple", zorder=13)


def _paths(ax, world: World, s: np.ndarray, p: np.ndarray, three: bool) -> None:
    """The world (from above or in perspective) with the planned and flown paths."""
    if world.ndim == 2:
        draw_world(ax, world)
    elif three:
        _columns_3d(ax, world)
    else:
        _top_view(ax, world)
    nd = 3 if three else 2
    draw_path(ax, p[:, :nd], "planned", nd, linestyle="--", linewidth=1.6, color="tab:blue",
              zorder=10)
    if len(s):
        draw_path(ax, s[:, X:X + nd], "flown", nd, linewidth=1.3, color="tab:orange",
                  zorder=11)
        for row, mark, size, color, label in ((s[0], "o", 50, "tab:green", "start"),
                                              (s[-1], "*", 90, "tab:red", "end")):
            if three:
                ax.scatter(row[X], row[Y], row[Z], marker=mark, s=size, color=color,
                           label=label, depthshade=False, zorder=12)
            else:
                ax.scatter(row[X], row[Y], marker=mark, s=size, color=color, zorder=12,
                           label=label)
    ax.legend(loc="upper left", fontsize=8)


def _profiles(alt, spd, s: np.ndarray, h_min: float | None, h_max: float | None,
              v_max: float | None, violations: list[dict]) -> None:
    """Altitude and ground speed against time, with the limits and the violations."""
    if len(s):
        t = s[:, T]
        alt.plot(t, s[:, Z], color="tab:orange", linewidth=1.2, label="altitude")
        band = s[:, BAND] > 0.5
        alt.fill_between(t, 0, 1, where=band, transform=alt.get_xaxis_transform(),
                         color="tab:green", alpha=0.08, label="mission (limits apply)")
        spd.plot(t, np.hypot(s[:, VE], s[:, VN]), color="tab:orange", linewidth=1.2,
                 label="ground speed")
    for v, lab in ((h_min, "h_min"), (h_max, "h_max")):
        if v is not None:
            alt.axhline(v, color="tab:red", linestyle=":", linewidth=1.0, label=lab)
    if v_max is not None:
        spd.axhline(v_max, color="tab:red", linestyle=":", linewidth=1.0, label="v_max")
    for viol in violations:
        for a in (alt, spd):
            a.axvline(viol["t"], color="red", alpha=0.5, linewidth=0.8)
    alt.set_ylabel("altitude above home (m)")
    spd.set_ylabel("ground speed (m/s)")
    spd.set_xlabel("time (s)")
    for a in (alt, spd):
        a.grid(alpha=0.3)
        a.legend(loc="upper right", fontsize=8)


def _top_view(ax, world: World) -> None:
    """A 3-D world seen from above: the height of its highest occupied node per column."""
    occ = world.occupied
    r = world.resolution
    top = np.where(occ.any(axis=2), (occ.shape[2] - 1 - np.argmax(occ[:, :, ::-1], axis=2)) * r,
                   np.nan)
    ext = (-r / 2, (occ.shape[0] - 0.5) * r, -r / 2, (occ.shape[1] - 0.5) * r)
    im = ax.imshow(top.T, origin="lower", cmap="terrain", extent=ext, interpolation="nearest",
                   vmin=0, vmax=max(float(world.extent[2]), r), alpha=0.85)
    ax.figure.colorbar(im, ax=ax, shrink=0.7, label="obstacle top (m)")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_aspect("equal")


def _columns_3d(ax, world: World) -> None:
    """A 3-D world in perspective: each column of nodes raised to its highest occupied node,
    as one stepped surface (quick to draw, unlike one voxel per node); the paths are drawn
    over it rather than hidden behind it."""
    occ = world.occupied
    r = world.resolution
    top = np.where(occ.any(axis=2), (occ.shape[2] - 1 - np.argmax(occ[:, :, ::-1], axis=2)) * r,
                   0.0)
    nx, ny = top.shape
    # every cell as a flat square: edge coordinates doubled, heights repeated
    ex = np.repeat(np.arange(nx + 1) * r - r / 2, 2)[1:-1]
    ey = np.repeat(np.arange(ny + 1) * r - r / 2, 2)[1:-1]
    zz = np.repeat(np.repeat(top, 2, axis=0), 2, axis=1)
    gx, gy = np.meshgrid(ex, ey, indexing="ij")
    ax.computed_zorder = False
    ax.plot_surface(gx, gy, zz, cmap="terrain", vmin=-0.2 * max(float(top.max()), r),
                    vmax=1.2 * max(float(top.max()), r), rstride=1, cstride=1, linewidth=0.1,
                    edgecolor=(0.2, 0.2, 0.2, 0.25), alpha=0.75, antialiased=False, zorder=1)
    ext = world.extent
    ax.set_xlim(0, ext[0])
    ax.set_ylim(0, ext[1])
    ax.set_zlim(0, max(ext[2], r))
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_zlabel("z up (m)")
