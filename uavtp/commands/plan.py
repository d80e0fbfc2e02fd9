"""Plan a path through a scenario with one of the planners (default: the file's [planner]).

The scenario's [planner] table gives the defaults; --algorithm, --seed, --ants, --iterations
and --option KEY=VALUE (any parameter of the algorithm, e.g. --option heuristic=paper)
override them (the file's options that another --algorithm lacks are left out). Prints a
summary, or with --json the object of docs/formats.md §3. --plan / --wpl write the mission
(QGroundControl .plan, QGC WPL 110); --plot draws the world, the path and the convergence
curve. Exit status 1 when no path is found, or when --timeout SECONDS (reading
the scenario and planning) runs out; then nothing is written.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import signal
import threading
import time
from typing import TYPE_CHECKING

from planner.errors import UserError

if TYPE_CHECKING:  # the command line imports the heavy modules only when it runs
    from planner.result import PlanResult
    from planner.scenario import Scenario
    from planner.shaping import Shaped


class NoPath(UserError):
    """The planner ran and found no path."""

    exit_status = 1


class NotFlyable(UserError):
    """A fixed-wing path whose climbs or turns the aircraft cannot fly."""

    exit_status = 1


class PlanTimeout(UserError):
    """--timeout ran out before the planner finished."""

    exit_status = 1


class Deadline:
    """``--timeout``: a progress callback that stops the planner at its next report once the
    time is up, and (in the main thread) an alarm for the stretches between reports
    (reading the scenario, building the lattice, pruning); both raise :class:`PlanTimeout`."""

    def __init__(self, seconds: float | None, label: str, progress=None) -> None:
        self.seconds, self.label, self.inner = seconds, label, progress
        self.end = math.inf if seconds is None else time.monotonic() + seconds
        self.done: tuple[int, int] | None = None

    def __call__(self, done: int, total: int) -> None:
        self.done = (done, total)
        if self.inner is not None:
            self.inner(done, total)
        if time.monotonic() > self.end:
            self.expire()

    def expire(self, *_signal) -> None:
        at = f"; it had done {self.done[0]} of {self.done[1]} steps" if self.done else ""
        raise PlanTimeout(f"{self.label}: no plan within --timeout {self.seconds:g} s{at}")

    @contextlib.contextmanager
    def armed(self):
        alarm = self.seconds is not None and hasattr(signal, "setitimer") and \
            threading.current_thread() is threading.main_thread()
        if not alarm:
            yield self
            return
        old = signal.signal(signal.SIGALRM, self.expire)
        signal.setitimer(signal.ITIMER_REAL, max(1e-3, self.end - time.monotonic()))
        try:
            yield self
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file (TOML)")
    p.add_argument("--algorithm", "-a", metavar="A",
                   help="planner (default: the scenario's [planner] algorithm)")
    p.add_argument("--seed", type=int, metavar="N", help="random seed")
    p.add_argument("--ants", type=int, metavar="N", help="ants per iteration (ant colonies)")
    p.add_argument("--iterations", type=int, metavar="N", help="iterations (ant colonies)")
    p.add_argument("--option", "-o", action="append", default=[], metavar="KEY=VALUE",
                   help="any other parameter of the algorithm (repeatable)")
    p.add_argument("--json", metavar="FILE", help="write the result as JSON ('-' for stdout)")
    p.add_argument("--plan", metavar="FILE", help="write the mission as a QGroundControl .plan")
    p.add_argument("--wpl", metavar="FILE", help="write the mission as a QGC WPL 110 file")
    p.add_argument("--plot", metavar="FILE.png", help="draw the world, path and convergence")
    p.add_argument("--timeout", type=float, metavar="SECONDS",
                   help="give up (exit 1, nothing written) when reading the scenario and "
                        "planning take longer")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")


def parse_option(text: str) -> tuple[str, object]:
    """``KEY=VALUE`` -> (key, value): int, float, true/false, none, else the string."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise UserError(f"--option {text!r}: expected KEY=VALUE")
    raw = raw.strip()
    low = raw.lower()
    if low in ("true", "false"):
        return key, low == "true"
    if low in ("none", "null"):
        return key, None
    if len(raw) <= 30:  # int() of a longer number is refused below anyway (32 bits)
        try:
            return key, int(raw)
        except ValueError:
            pass
    try:
        return key, float(raw)  # no digit limit: a huge number is inf
    except ValueError:
        pass
    return key, raw


def options(args: argparse.Namespace) -> dict[str, object]:
    """The algorithm options given on the command line (their values bounded as a scenario
    file's are: finite, integers within 32 bits)."""
    from planner.scenario import option_value_problem

    opts: dict[str, object] = {}
    for text in args.option:
        k, v = parse_option(text)
        opts[k] = v
    for name in ("ants", "iterations"):
        if getattr(args, name) is not None:
            opts[name] = getattr(args, name)
    for k, v in opts.items():
        why = option_value_problem(v)
        if why:
            raise UserError(f"{_flag(k, _short(str(v)))}: {why}")
    return opts


def _short(text: str) -> str:
    return text if len(text) <= 24 else f"{text[:20]}...({len(text)} characters)"


def summary(result, scenario) -> list[str]:
    """The human summary of a plan."""
    r = result
    head = f"{scenario.source}: {r.algorithm} (seed {r.seed})"
    if not r.found:
        return [f"{head}: {r.message or 'no path found'}"]
    lines = [f"{head}: path of {r.length_m:.1f} m through {r.cells} nodes, {r.turns} turns, "
             f"{r.unsafe_points} unsafe points",
             f"  {len(r.waypoints)} waypoints after line-of-sight pruning, "
             f"{r.waypoint_length_m:.1f} m"]
    c = r.cost
    if c.get("kind") == "flight":
        lines.append(f"  flight cost {c['total_m']:.1f} m: length {c['length_m']:.1f}, turns "
                     f"{c['turn_m']:.1f}, climb {c['climb_m']:.1f}, clearance "
                     f"{c['clearance_m']:.1f}")
    if r.history:
        first = next((i for i, h in enumerate(r.history, 1) if math.isfinite(h)), None)
        lines.append(f"  {len(r.history)} iterations: first path at iteration {first}, best "
                     f"from iteration {r.converged_iteration}")
    lines.append(f"  {r.time_s:.2f} s, peak RSS {r.peak_rss_mb:.0f} MB")
    return lines


def shaping_json(shaped: Shaped) -> dict:
    return {"radius_m": round(shaped.radius, 3), "feasible": shaped.feasible,
            "fillets": sum(t.kind == "fillet" for t in shaped.turns),
            "dubins_legs": len({t.leg for t in shaped.turns if t.kind == "dubins"}),
            "findings": [{"severity": f.severity, "code": f.code, "message": f.message,
                          "leg": f.leg, "corner": f.corner} for f in shaped.findings]}


def shaping_lines(shaped: Shaped) -> list[str]:
    d = shaping_json(shaped)
    lines = [f"  fixed-wing: turn radius {shaped.radius:.1f} m, {d['fillets']} fillets, "
             f"{d['dubins_legs']} Dubins legs, {'flyable' if shaped.feasible else 'NOT flyable'}"]
    lines += [f"    {f.severity}: {f.message}" for f in shaped.findings]
    return lines


def plot(target: str, result: PlanResult, scenario: Scenario, shaped: Shaped | None = None
         ) -> None:
    import numpy as np

    from planner.plot import world_figure

    w, m = scenario.world, scenario.mission
    paths = {}
    if result.found:
        paths[f"{result.algorithm} grid path"] = w.coords(result.grid_path)
        paths["waypoints"] = np.asarray(result.waypoints)[:, :w.ndim]
    if shaped is not None:
        paths[f"fixed-wing track (R {shaped.radius:.0f} m)"] = shaped.points[:, :w.ndim]
    history = None
    if result.history:
        history = {result.algorithm: [h if math.isfinite(h) else None for h in result.history]}
    world_figure(w, target, start=m.start, goal=m.goal, paths=paths, history=history,
                 title=f"{scenario.source}: {result.algorithm}")


MAX_SEED = 2**32 - 1  # as a scenario's planner.seed


def check_arguments(args: argparse.Namespace) -> None:
    """The command line's own values, before any file is read: a one-line error naming the
    option."""
    from planner.api import ALGORITHM_MODULES

    if args.algorithm is not None and args.algorithm not in ALGORITHM_MODULES:
        raise UserError(f"--algorithm {args.algorithm[:40]!r}: unknown algorithm (expected one "
                        f"of: {', '.join(ALGORITHM_MODULES)})")
    if args.seed is not None and not 0 <= args.seed <= MAX_SEED:
        raise UserError(f"--seed must be in [0, {MAX_SEED}], got "
                        f"{args.seed if args.seed.bit_length() <= 64 else 'a larger number'}")
    if args.timeout is not None and not (args.timeout > 0 and math.isfinite(args.timeout)):
        raise UserError(f"--timeout must be a number of seconds > 0, got {args.timeout:g}")


def _flag(key: str, value: object) -> str:
    """How the command line gave option ``key``."""
    return f"--{key} {value}" if key in ("ants", "iterations") else f"--option {key}={value}"


def no_path_message(result: PlanResult, scenario: Scenario) -> str:
    """Why there is no mission: with a margin that closes every route, say so, and whether
    d_min alone would leave one (a mission on it would fly inside d_min)."""
    from planner.api import reachable
    from planner.lattice import Lattice

    why = result.message or "no path found"
    margin = scenario.mission.margin_m
    if margin <= 0 or reachable(Lattice.of(scenario.world, scenario.mission.flight_constraints),
                                scenario.start_node, scenario.goal_node):
        return why
    if not reachable(Lattice.of(scenario.world, scenario.constraints), scenario.start_node,
                     scenario.goal_node):
        return why
    return (f"{scenario.source}: no path with margin {margin:g} m (the vehicle's tracking "
            f"envelope beyond d_min {scenario.mission.d_min:g} m); without it the goal is "
            "reachable, but the vehicle would fly inside d_min there (set [mission] margin to "
            "plan anyway)")


def _flies_clean(mission, scenario: Scenario, source: str) -> None:
    """What `uavtp plan` writes passes `uavtp check`: a mission the flight-true check
    refuses (e.g. a grid coarser than d_min lets the path pass an obstacle's shape between
    its nodes) is not written."""
    from flight.feasibility import check

    report = check(mission, scenario)
    if not report.feasible:
        raise NotFlyable(f"{source}: the planned mission would not fly clean: "
                         f"{report.errors[0].message}; no mission written")


def run(args: argparse.Namespace) -> int:
    from planner import plan_scenario
    from planner.errors import BadOption
    from planner.scenario import load_scenario
    from uavtp.output import ProgressBar, output_path, write_json

    for target in (args.json, args.plan, args.wpl, args.plot):
        if target and target != "-":
            output_path(target)
    check_arguments(args)
    opts = options(args)
    with ProgressBar(args.algorithm or "plan", enabled=not args.quiet) as bar, \
            Deadline(args.timeout, args.scenario, bar).armed() as deadline:
        scenario = load_scenario(args.scenario)
        deadline.label = f"{args.scenario}: {args.algorithm or scenario.planner.algorithm}"
        bar.label = args.algorithm or scenario.planner.algorithm
        try:
            result = plan_scenario(scenario, args.algorithm, args.seed, progress=deadline,
                                   **opts)
        except BadOption as e:
            if e.key not in opts:  # not one of ours: the message says whose it is
                raise
            raise UserError(f"{_flag(e.key, opts[e.key])}: {e}") from None
        if time.monotonic() > deadline.end:  # ran out after the last report
            deadline.expire()
    from flight.aircraft import shape

    shaped = shape(result, scenario)
    if args.json:
        out = {**result.to_json(), "margin_m": scenario.mission.margin_m}
        if shaped is not None:
            out["shaping"] = shaping_json(shaped)
        write_json(out, args.json)
    if args.plot:
        plot(args.plot, result, scenario, shaped)
    if not result.found:
        raise NoPath(no_path_message(result, scenario))
    if shaped is not None and not shaped.feasible:
        raise NotFlyable(f"{args.scenario}: fixed-wing: {shaped.reason}; no mission written")
    if args.plan or args.wpl:
        from flight.mission import from_plan

        mission = from_plan(result, scenario)
        _flies_clean(mission, scenario, args.scenario)
        if args.plan:
            from flight.plan_file import write_plan

            write_plan(mission, args.plan)
        if args.wpl:
            from flight.wpl import write_wpl

            write_wpl(mission, args.wpl)
    if args.json != "-":
        print("\n".join(summary(result, scenario) + (shaping_lines(shaped) if shaped else [])))
    return 0
