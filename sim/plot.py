"""Pictures of a flight: planned vs flown path over the obstacles, altitude and speed profiles."""

from __future__ import annotations

from pathlib import Path

import numpy as np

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
                  title: str = "") -> Path:
    """Draw the world with the planned (dashed) and flown paths, and beside it the altitude
    and ground-speed profiles with the scenario's limits; violations are red marks."""
    plt = _pyplot()
    fig = plt.figure(figsize=(13, 6.5))
    grid = fig.add_gridspec(2, 2, width_ratios=(1.1, 1.0))
    ax = fig.add_subplot(grid[:, 0])
    if world.ndim == 2:
        draw_world(ax, world)
    else:
        _top_view(ax, world)
    s = np.asarray(samples, dtype=float)
    p = np.asarray(planned, dtype=float).reshape(-1, 3)
    draw_path(ax, p[:, :2], "planned", 2, linestyle="--", linewidth=1.6, color="tab:blue")
    if len(s):
        draw_path(ax, s[:, X:Y + 1], "flown", 2, linewidth=1.3, color="tab:orange")
        ax.scatter(s[0, X], s[0, Y], marker="o", s=50, color="tab:green", zorder=5,
                   label="start")
        ax.scatter(s[-1, X], s[-1, Y], marker="*", s=90, color="tab:red", zorder=5,
                   label="end")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title or "flight")
    alt = fig.add_subplot(grid[0, 1])
    spd = fig.add_subplot(grid[1, 1], sharex=alt)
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
    for viol in violations or []:
        for a in (alt, spd):
            a.axvline(viol["t"], color="red", alpha=0.5, linewidth=0.8)
    alt.set_ylabel("altitude above home (m)")
    spd.set_ylabel("ground speed (m/s)")
    spd.set_xlabel("time (s)")
    for a in (alt, spd):
        a.grid(alpha=0.3)
        a.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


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
