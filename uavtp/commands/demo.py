"""The whole pipeline in one command, on the bundled scenario missions/paper_3d.toml.

Plans the paper's 3-D environment with ACO-APF, writes the mission as a QGroundControl .plan
and a QGC WPL 110 .waypoints file, checks it as PX4's feasibility checker would, starts the
mock PX4 endpoint in this process, uploads the mission with MAVSDK, flies it in JSBSim (the
F450 multirotor) while recording flight.tlog, replays the log offline against the scenario
and prints a short report with a PASS / FAIL verdict. Everything goes into --out (default
./uavtp-demo, created if missing): mission.plan, mission.waypoints, flight.tlog, plan.json,
feasibility.json, flight.json, replay.json, plan.png (path and convergence curve) and
flight.png (flown vs planned, altitude and speed). Exit status 0 on PASS, 1 on FAIL.
"""

from __future__ import annotations

import argparse
from pathlib import Path

SCENARIO = "paper_3d.toml"  # in the installed ``missions`` package
DEFAULT_OUT = "uavtp-demo"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="DIR", default=DEFAULT_OUT,
                   help=f"folder for every file the demo writes (default ./{DEFAULT_OUT})")
    p.add_argument("--seed", type=int, metavar="N", help="planner seed (default: the file's)")
    p.add_argument("--ants", type=int, metavar="N", help="ants per iteration (default: the "
                   "file's)")
    p.add_argument("--iterations", type=int, metavar="N",
                   help="ACO iterations (default: the file's)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def bundled_scenario():
    """The default scenario, read from the installed ``missions`` package (any directory,
    editable install or not)."""
    from importlib.resources import as_file, files

    from planner.scenario import load_scenario

    with as_file(files("missions").joinpath(SCENARIO)) as path:
        return load_scenario(path)


def out_dir(target: str) -> Path:
    from planner.errors import UserError

    d = Path(target)
    if d.exists() and not d.is_dir():
        raise UserError(f"--out {target}: exists and is not a folder")
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UserError(f"--out {target}: cannot create the folder: {e.strerror or e}") from None
    return d


def run(args: argparse.Namespace) -> int:
    import time

    from planner.errors import UserError

    for name in ("ants", "iterations"):
        v = getattr(args, name)
        if v is not None and v < 1:
            raise UserError(f"--{name} must be at least 1, got {v}")
    wall0 = time.perf_counter()
    out = out_dir(args.out)
    scenario = bundled_scenario()
    label = f"{SCENARIO} (bundled)"
    show = not args.quiet
    lines = [f"uavtp demo: {label}, {scenario.mission.vehicle}, files in {out}/"]
    pngs = [out / "plan.png"]
    result = _plan(args, scenario, out, pngs[0], show, lines)
    if not result.found:
        return _finish(lines, pngs, False, wall0)
    mission = _mission(result, scenario, out, lines)
    if mission is None:
        return _finish(lines, pngs, False, wall0)
    tlog = out / "flight.tlog"
    flown = _fly(mission, scenario, out, tlog, show, lines)
    pngs.append(out / "flight.png")
    rep = _replay(tlog, scenario, out, pngs[1], label, lines)
    return _finish(lines, pngs, flown.ok and rep.ok, wall0)


def _plan(args: argparse.Namespace, scenario, out: Path, png: Path, show: bool,
          lines: list[str]):
    """Plan with ACO-APF; plan.json and plan.png. The result (``found`` may be False)."""
    from planner import plan_scenario
    from uavtp.commands.plan import plot as plan_plot
    from uavtp.output import ProgressBar, write_json

    opts = {k: getattr(args, k) for k in ("ants", "iterations") if getattr(args, k)}
    with ProgressBar("planning", enabled=show) as bar:
        result = plan_scenario(scenario, "aco-apf", args.seed, progress=bar, **opts)
    write_json(result.to_json(), str(out / "plan.json"))
    plan_plot(str(png), result, scenario)
    if not result.found:
        lines.append(f"  plan      no path found ({result.message or 'no path'})")
        return result
    iters = len(result.history)
    lines.append(f"  plan      aco-apf seed {result.seed}: {result.length_m:.1f} m grid path, "
                 f"{len(result.waypoints)} waypoints, {result.waypoint_length_m:.1f} m to fly"
                 f"; best at iteration {result.converged_iteration} of {iters} "
                 f"({result.time_s:.1f} s)")
    return result


def _mission(result, scenario, out: Path, lines: list[str]):
    """The mission of the path as .plan and .waypoints, checked (feasibility.json); None
    when it is not feasible."""
    from flight.feasibility import check
    from flight.mission import from_plan
    from flight.plan_file import write_plan
    from flight.wpl import write_wpl
    from uavtp.output import write_json

    mission = from_plan(result, scenario, end="land")
    write_plan(mission, out / "mission.plan")
    write_wpl(mission, out / "mission.waypoints")
    feas = check(mission, scenario)
    write_json(feas.to_json(), str(out / "feasibility.json"))
    ne, nw = len(feas.errors), len(feas.warnings)
    lines.append(f"  mission   {len(mission.items)} items, {len(mission.fence)} fence items: "
                 f"{out / 'mission.plan'}, {out / 'mission.waypoints'}; "
                 f"{'feasible' if feas.feasible else 'NOT feasible'} ({ne} error"
                 f"{'s' * (ne != 1)}, {nw} warning{'s' * (nw != 1)})")
    if not feas.feasible:
        lines += [f"            {f.severity} {f.code}: {f.message}" for f in feas.errors[:5]]
        return None
    return mission


def _fly(mission, scenario, out: Path, tlog: Path, show: bool, lines: list[str]):
    """Upload with MAVSDK and fly through the endpoint, recording ``tlog``; flight.json. The
    endpoint's report."""
    from flight.link import quiet_mavsdk_logs
    from sim.px4.ground_station import fly_through_endpoint
    from uavtp.output import ProgressBar, write_json

    quiet_mavsdk_logs()
    with ProgressBar("flying", enabled=show) as bar:
        flown, run_ = fly_through_endpoint(mission, scenario, "mavsdk", tlog=str(tlog),
                                           progress=bar)
    write_json({**flown.to_json(), "ground_station": run_.to_json()},
               str(out / "flight.json"))
    up = sum(run_.upload_s.values())
    lines.append(f"  flight    MAVSDK via the mock PX4 endpoint (upload {up:.2f} s): items "
                 f"{flown.items_reached}/{flown.items_total}, {flown.sim_time_s:.1f} s flown "
                 f"in {flown.wall_time_s:.2f} s ({flown.speedup:.0f}x real time)"
                 + ("" if flown.ok else f": {_trouble(flown)}"))
    return flown


def _replay(tlog: Path, scenario, out: Path, png: Path, label: str, lines: list[str]):
    """Replay the log against the scenario; replay.json and flight.png. The replay."""
    from sim.replay import replay
    from uavtp.commands.replay import plot as replay_plot
    from uavtp.output import write_json

    rep = replay(tlog, scenario)
    write_json(rep.to_json(), str(out / "replay.json"))
    replay_plot(str(png), rep, scenario, title=f"{label}: flown (replayed from the tlog)")
    r, m = rep.report, scenario.mission
    clear = "-" if r.min_clearance_m is None else f"{r.min_clearance_m:.2f} m"
    lines.append(f"  replay    {tlog}: items {r.items_reached}/{r.items_total}, min clearance "
                 f"{clear} (d_min {m.d_min:g} m), altitude {r.min_altitude_m:.1f}.."
                 f"{r.max_altitude_m:.1f} m (band {m.h_min:g}..{m.h_max:g} m), max ground "
                 f"speed {r.max_ground_speed_mps:.2f} m/s (v_max {m.v_max:g} m/s), track rms "
                 f"{r.track_rms_m:.2f} m" + ("" if rep.ok else f": {_trouble(r)}"))
    return rep


def _trouble(r) -> str:
    if r.crashed:
        return f"crashed ({r.crash_reason})"
    if r.violations:
        v = r.violations[0]
        more = len(r.violations) - 1
        return f"{v['kind']}: {v['detail']}" + (f" (and {more} more)" if more else "")
    return f"not completed ({r.items_reached} of {r.items_total} items)"


def _finish(lines: list[str], pngs: list[Path], ok: bool, wall0: float) -> int:
    import time

    lines.append(f"  pictures  {', '.join(str(p) for p in pngs)}")
    lines.append(f"{'PASS' if ok else 'FAIL'} ({time.perf_counter() - wall0:.1f} s)")
    print("\n".join(lines))
    return 0 if ok else 1
