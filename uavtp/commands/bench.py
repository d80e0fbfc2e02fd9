"""Regenerate one of the paper's tables with our own measurements (the scripts in bench/).

NAME: functions (Table 3, Fig. 7), sensitivity (Table 1), scales (Table 4), simple (Table 5,
Figs. 8-9), complex (Fig. 10), classic (Fig. 11, the ROS test), perf (planner speed, and the
ACO of python-motion-planning on the same maps), flight (the flight cost against its exact
reference), dynamic (moving obstacles: re-planning in flight). Each prints a Markdown table
of our mean and standard deviation over --runs fixed seeds (run r uses seed r) with the
paper's value beside it, writes the measurements with --json, and draws its figure (--plot,
default bench-NAME.png). --quick shrinks budgets and maps (for the test suite; not the paper's
sizes). The report names the command, the seeds, the machine and the wall time.

--workers N (a Dask LocalCluster of N processes on 127.0.0.1) or --scheduler tcp://HOST:PORT
(an existing Dask cluster, uavtp installed on its workers) runs the seeds on the campaign's
engine: the same numbers as a serial run with the same seeds, the times excepted.
"""

from __future__ import annotations

import argparse
import sys


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", metavar="NAME", help="benchmark (see above)")
    p.add_argument("--runs", type=int, default=20, metavar="N",
                   help="seeds 1..N per cell (default 20; slow cells cap theirs, see n)")
    p.add_argument("--json", metavar="FILE", help="write the result as JSON ('-' for stdout)")
    p.add_argument("--plot", metavar="FILE.png", help="figure (default bench-NAME.png)")
    p.add_argument("--quick", action="store_true", help="reduced sizes (for tests)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, metavar="N",
                   help="run the seeds on a Dask LocalCluster of N worker processes")
    g.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run the seeds on the Dask cluster whose scheduler is there")


def run(args: argparse.Namespace) -> int:
    import contextlib

    from bench import runner
    from planner.errors import UserError
    from planner.files import replacing
    from uavtp.campaign.engine import Engine, check_engine
    from uavtp.output import ProgressBar, output_path, write_json

    if args.name not in runner.BENCHES:
        raise UserError(f"unknown benchmark {args.name!r} (expected one of: "
                        f"{', '.join(runner.BENCHES)})")
    if args.runs < 1:
        raise UserError(f"--runs must be >= 1 (got {args.runs})")
    if args.json and args.json != "-":
        output_path(args.json)
    plot_path = output_path(args.plot or f"bench-{args.name}.png")
    if plot_path.suffix.lower() != ".png":
        raise UserError(f"--plot {args.plot}: must be a .png file")
    engine = Engine(getattr(args, "workers", None), getattr(args, "scheduler", None))
    check_engine(engine)
    with contextlib.ExitStack() as stack:
        mapper = None
        if engine.workers is not None or engine.scheduler is not None:
            from uavtp.campaign.seedmap import dask_mapper

            mapper = stack.enter_context(dask_mapper(engine))
        progress = stack.enter_context(ProgressBar(f"bench {args.name}",
                                                   enabled=not args.quiet))
        res = runner.run(args.name, runs=args.runs, quick=args.quick, progress=progress,
                         mapper=mapper)
    with replacing(plot_path) as tmp:  # the figure appears whole or not at all
        runner.plot(res, tmp)
    res["plot"] = str(plot_path)
    out = sys.stderr if args.json == "-" else sys.stdout
    print(runner.text(res), file=out)
    print(f"figure: {plot_path}", file=out)
    if args.json:
        write_json(res, args.json)
    return 0
