"""One cell: its stages in order, through the functions ``uavtp plan``, ``check``, ``fly``
and ``replay`` run, stopping at the first that fails, and one flat row with every figure of
the stages' JSON (docs/formats.md §3), prefixed with the stage's name.

A stage fails as its command would exit 1: plan when no path is found or a fixed-wing path
cannot be flown; check when the mission is not feasible; fly and replay when the flight
crashed, did not finish or violated a constraint. Bad input met on the way (a one-line
:class:`UserError`, e.g. a link that failed) fails the stage with that line. Any other
exception is recorded as the cell's ``error`` with its last line, never lost.

The result depends only on the cell (its seed seeds the planner and the turbulence; the
flight's clock starts at :data:`START_TIME`), never on the worker that ran it.
"""

from __future__ import annotations

import math
import os
import socket
import tempfile
import time
import traceback
from pathlib import Path
from typing import Any

from planner.errors import UserError
from uavtp.campaign import kernels
from uavtp.campaign.grid import Cell, cell_scenario

START_TIME = 1_767_225_600.0  # 2026-01-01T00:00:00Z: every flight's clock, for equal tlogs
# figures that say where and how fast a cell ran, not what it found: a serial run and a
# distributed one agree on every other column
CIRCUMSTANTIAL = ("host", "worker", "pid", "cell_time_s", "cell_cpu_s", "cell_numba_loads",
                  "cell_numba_compiles", "peak_rss_mb", "plan_time_s",
                  "plan_peak_rss_mb", "optimum_time_s", "fly_wall_time_s", "fly_speedup",
                  "replay_wall_time_s", "replay_speedup", "finished_at", "plan_stats_threads",
                  # the colony walks an iteration in parallel when that measured faster
                  # (planner.cores): how many did depends on the machine's load, not the path
                  "plan_stats_parallel_iterations")


def circumstantial(column: str) -> bool:
    """Whether ``column`` says where or how fast the cell ran (the planner's own timers,
    ``plan_stats_*_s``, and numba's thread count too) rather than what it found."""
    return column in CIRCUMSTANTIAL or (column.startswith("plan_stats_") and
                                        column.endswith("_s"))
LEAD = ("cell", "scenario", "algorithm", "seed", "wind", "vehicle", "link", "status",
        "failed_stage", "reason")
BULKY = {"grid_path", "waypoints", "history", "legs", "samples", "replans"}


class StageFailed(Exception):
    """The stage ran and failed (its command's exit 1): the reason is the message."""


def optimum(scenario, vehicle: str, wind: str) -> dict[str, Any]:
    """The lattice optimum of the cell's scenario (Dijkstra under the same constraints and
    margin as the cell's plan): ``length / optimum`` is then >= 1 for every planner."""
    from planner import plan_scenario

    s = cell_scenario(scenario, vehicle, wind, 1)
    t0 = time.perf_counter()
    try:
        r = plan_scenario(s, "dijkstra")
    except UserError:  # e.g. a start inside the margin: each cell's plan stage says so
        r = None
    return {"optimum_m": _num(r.length_m) if r is not None and r.found else None,
            "optimum_time_s": round(time.perf_counter() - t0, 6)}


def run_cell(cell: Cell, scenario, best: dict[str, Any] | None = None) -> dict[str, Any]:
    """The row of ``cell`` run against its loaded ``scenario`` (``best``: its
    :func:`optimum`, computed here when not given)."""
    t0, c0, k0 = time.perf_counter(), time.process_time(), kernels.counts()
    row: dict[str, Any] = {"cell": cell.id, "scenario": cell.scenario_name,
                           "algorithm": cell.algorithm, "seed": cell.seed, "wind": cell.wind,
                           "vehicle": None, "link": cell.link, "status": "passed",
                           "failed_stage": None, "reason": None}
    try:
        s = cell_scenario(scenario, cell.vehicle, cell.wind, cell.seed)
        row["vehicle"] = str(s.mission.vehicle)
        row.update(best if best is not None else optimum(scenario, cell.vehicle, cell.wind))
        with tempfile.TemporaryDirectory(prefix="uavtp-cell-") as tmp:
            _stages(cell, s, row, Path(tmp))
    except (StageFailed, UserError) as e:
        row.update(status="failed", reason=_short(str(e)))
    except Exception as e:  # a programming error: recorded with where it happened
        where = traceback.extract_tb(e.__traceback__)[-1]
        row.update(status="error", reason=f"{type(e).__name__}: {e} "
                   f"({Path(where.filename).name}:{where.lineno})")
    from planner.metrics import peak_rss_mb

    # the CPU its process spent meanwhile (numba's threads too): beside the wall time, what
    # tells a loaded machine (CPU < wall) from a cell that used more than one core
    row.update(_where(), cell_time_s=round(time.perf_counter() - t0, 6),
               cell_cpu_s=round(time.process_time() - c0, 6), **kernels.since(k0),
               peak_rss_mb=round(peak_rss_mb(), 3), finished_at=round(time.time(), 3))
    return row


def _short(text: str, n: int = 600) -> str:
    """A reason fit for a table cell (the stage's own columns keep every finding)."""
    return text if len(text) <= n else f"{text[:n - 40]}... ({len(text)} characters)"


def _where() -> dict[str, Any]:
    try:
        from distributed import get_worker

        worker = get_worker().address
    except (ImportError, ValueError):
        worker = None  # run in the command's own process
    return {"host": socket.gethostname(), "worker": worker, "pid": os.getpid()}


def _stages(cell: Cell, s, row: dict[str, Any], tmp: Path) -> None:
    mission = None
    report = None
    for stage in cell.stages:
        row["failed_stage"] = stage  # cleared below when every stage passed
        if stage == "plan":
            mission = _plan(cell, s, row)
        elif stage == "check":
            _check(mission, s, row)
        elif stage == "fly":
            report = _fly(cell, mission, s, row, tmp / "flight.tlog")
        elif stage == "replay":
            _replay(tmp / "flight.tlog", report, mission, s, row)
    row["failed_stage"] = None


def _plan(cell: Cell, s, row: dict[str, Any]):
    from flight.aircraft import shape
    from flight.mission import from_plan
    from planner import plan_scenario
    from uavtp.commands.plan import no_path_message, shaping_json

    result = plan_scenario(s, cell.algorithm, cell.seed)
    shaped = shape(result, s)
    out = {**result.to_json(), "margin_m": s.mission.margin_m}
    if shaped is not None:
        out["shaping"] = shaping_json(shaped)
    row.update(flatten("plan", out))
    opt = row.get("optimum_m")
    row["length_ratio"] = (round(result.length_m / opt, 6) if result.found and opt
                           else None)
    if not result.found:
        raise StageFailed(no_path_message(result, s))
    if shaped is not None and not shaped.feasible:
        raise StageFailed(f"fixed-wing: {shaped.reason}")
    return from_plan(result, s)


def _check(mission, s, row: dict[str, Any]) -> None:
    from flight.feasibility import check

    report = check(mission, s)
    row.update(flatten("check", report.to_json()))
    if not report.feasible:
        raise StageFailed(f"not feasible: {row['check_reasons']}")


def _fly(cell: Cell, mission, s, row: dict[str, Any], tlog: Path):
    if cell.link == "none":
        from sim.flight import fly
        from sim.telemetry import write_tlog

        report = fly(mission, s, link="none")
        if "replay" in cell.stages:
            write_tlog(tlog, report, s.world, mission, start_time=START_TIME)
    else:
        from sim.px4.ground_station import fly_through_endpoint

        if cell.link == "mavsdk":
            from flight.link import quiet_mavsdk_logs

            quiet_mavsdk_logs()
        record = str(tlog) if "replay" in cell.stages else None
        report, _ = fly_through_endpoint(mission, s, cell.link, tlog=record,
                                         start_time=START_TIME)
    row.update(flatten("fly", report.to_json()))
    if not report.ok:
        raise StageFailed(f"flight: {_flight_verdict(report)}")
    return report


def _replay(tlog: Path, report, mission, s, row: dict[str, Any]) -> None:
    from sim.replay import replay

    result = replay(tlog, s, mission)
    out = result.to_json()
    row.update(flatten("replay", out))
    row["replay_legs"] = len(out.get("legs") or [])
    if not result.ok:
        raise StageFailed(f"replay: {_flight_verdict(result.report)}")


def _flight_verdict(r) -> str:
    if r.crashed:
        return f"crashed: {r.crash_reason or ''}".rstrip(": ")
    if r.violations:
        v = r.violations[0]
        more = f" (+{len(r.violations) - 1} more)" if len(r.violations) > 1 else ""
        return f"{v['kind']} at t={v['t']:.1f} s: {v['detail']}{more}"
    return f"not completed ({r.items_reached}/{r.items_total} items)"


def flatten(stage: str, out: dict[str, Any]) -> dict[str, Any]:
    """A stage's JSON as flat columns ``STAGE_KEY``: numbers, booleans and strings as they
    are; ``violations`` and ``findings`` as counts, kinds and reasons; tables one level
    deep (``plan_stats_KEY``); the long lists (the path, the history, the legs) left out."""
    row: dict[str, Any] = {}
    for k, v in out.items():
        if k in BULKY:
            continue
        if k == "violations":
            row[f"{stage}_violations"] = len(v)
            row[f"{stage}_violation_kinds"] = " ".join(sorted({x["kind"] for x in v})) or None
        elif k == "findings":
            errors = [f for f in v if f["severity"] == "error"]
            row[f"{stage}_errors"] = len(errors)
            row[f"{stage}_warnings"] = len(v) - len(errors)
            row[f"{stage}_reasons"] = "; ".join(
                f"item {f['item']}: {f['code']}: {f['message']}" for f in errors) or None
        elif isinstance(v, dict):
            for k2, v2 in v.items():
                if _scalar(v2):
                    row[f"{stage}_{k}_{k2}"] = _num(v2)
        elif _scalar(v):
            row[f"{stage}_{k}"] = _num(v)
    return row


def _scalar(v: Any) -> bool:
    return v is None or isinstance(v, bool | int | float | str)


def _num(v: Any) -> Any:
    """Non-finite floats as None (JSON has no inf, CSV readers disagree on it)."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v
