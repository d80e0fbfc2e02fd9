"""Run a campaign: every scenario x algorithm x seed x wind of a campaign file, each cell
running its stages (plan, check, fly, replay, as those commands do) in order and stopping
at the first that fails.

Serially in this process, or as Dask tasks with --workers N (a LocalCluster on 127.0.0.1,
one process and thread per worker) or --scheduler tcp://HOST:PORT (an existing cluster; its
workers need uavtp installed, not the files: the scenarios travel with the tasks). Each
finished cell is stored at once in --out DIR (DIR/cells/CELL.json); the same command again
runs only the cells not stored. A worker that dies has its cells run elsewhere; a cell that
kills every worker it runs on is recorded as lost, with the reason. Ctrl-C (or SIGTERM)
stops, keeping every finished cell (exit 130). Writes the table DIR/cells.csv (pandas.read_csv), the
summary DIR/summary.json and .txt (also printed) and the figure DIR/campaign.png; --json
FILE one object with cells, done, failed, rows and summary. Exit status 1 when a cell
failed, 2 for bad input.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
import time


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("campaign", metavar="FILE", help="campaign file (TOML, a [campaign] table)")
    p.add_argument("--out", metavar="DIR", required=True,
                   help="folder of the results; a rerun with the same DIR resumes")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, metavar="N",
                   help="run the cells on a Dask LocalCluster of N worker processes")
    g.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run the cells on the Dask cluster whose scheduler is there")
    p.add_argument("--json", metavar="FILE", help="write the result as JSON ('-' for stdout)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar, no summary")


def run(args: argparse.Namespace) -> int:
    from planner.scenario import load_scenario
    from uavtp.campaign import engine as eng
    from uavtp.campaign import summary as sm
    from uavtp.campaign.grid import cell_scenario, cells
    from uavtp.campaign.spec import load_campaign
    from uavtp.campaign.store import Store
    from uavtp.output import ProgressBar, output_path, write_json, write_text

    engine = eng.Engine(args.workers, args.scheduler)
    eng.check_engine(engine)
    if args.json and args.json != "-":
        output_path(args.json)
    campaign = load_campaign(args.campaign)
    scenarios = [load_scenario(p) for p in campaign.scenarios]
    check_winds(campaign, scenarios, cell_scenario)
    grid = cells(campaign)
    store = Store(args.out)
    store.open({**campaign.to_json(), "cells": len(grid)})
    rows = store.finished(grid)
    todo = [c for c in grid if c.index not in rows]
    ran = 0

    def on_row(cell, row) -> None:
        nonlocal ran
        if asked.is_set():
            # a stop whose KeyboardInterrupt something swallowed: stop now, and do not keep
            # the row, which the interrupt may have made (raised inside JSBSim's logger
            # callback it came back as a SystemError, and the cell was stored as an error)
            raise KeyboardInterrupt
        store.put(cell, row)  # at once: a kill from here on keeps it
        rows[cell.index] = row
        ran += 1
        bar(len(rows), len(grid))

    t0 = time.perf_counter()
    interrupted = False
    asked = threading.Event()
    with ProgressBar(f"campaign {campaign.name}", enabled=not args.quiet) as bar, \
            _terminate_as_interrupt(asked):
        bar(len(rows), len(grid))
        try:
            if todo:
                eng.run(todo, scenarios, engine, on_row)
        except KeyboardInterrupt:
            interrupted = True
    wall = time.perf_counter() - t0
    ordered = [rows[c.index] for c in grid if c.index in rows]
    store.write_table(ordered)
    summary = sm.summarize(grid, rows, ran=ran, wall_s=wall, engine=engine.name)
    shown = sm.text(campaign.name, summary, args.out)
    write_json(summary, str(store.folder / "summary.json"))
    write_text(store.folder / "summary.txt", shown + "\n")
    sm.figure(grid, rows, summary, store.folder / "campaign.png", f"campaign {campaign.name}")
    if args.json:
        write_json({"name": campaign.name, "cells": len(grid), "done": summary["done"],
                    "failed": summary["failed"], "rows": ordered, "summary": summary},
                   args.json)
    if not args.quiet and args.json != "-":
        print(shown)
    if interrupted:
        print(f"uavtp campaign: interrupted: {summary['done']} of {len(grid)} cells stored in "
              f"{args.out}; run the same command again to run the rest", file=sys.stderr)
        return 130
    return 0 if summary["failed"] == 0 else 1


@contextlib.contextmanager
def _terminate_as_interrupt(asked: threading.Event):
    """SIGTERM (a batch system's stop, ``kill``) stops the campaign as Ctrl-C does: the
    cells in flight are cancelled, the workers stopped, the table and summary written.
    Either signal also sets ``asked``: a KeyboardInterrupt raised where it cannot propagate
    (Python only prints an exception raised in a finaliser or a callback from native code)
    still stops the campaign at the next stored cell."""
    def stop(*_: object) -> None:
        asked.set()
        raise KeyboardInterrupt

    main = threading.current_thread() is threading.main_thread()
    old = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)} \
        if main else {}
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def check_winds(campaign, scenarios, cell_scenario) -> None:
    """Each wind with each scenario (and the campaign's vehicle) must leave the planner a
    margin, as a scenario's own ``[mission] wind`` must: a one-line error naming both."""
    from planner.errors import UserError

    for s in scenarios:
        for i, w in enumerate(campaign.winds):
            try:
                _ = cell_scenario(s, campaign.vehicle, w, 1).mission.margin_m
            except ValueError as e:
                raise UserError(f"{campaign.source}: campaign.winds[{i}]: {w!r} with "
                                f"{s.source}: {e}") from None
