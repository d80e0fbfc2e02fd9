"""The ``uavtp`` command line (docs/formats.md §2): one sub-command per module in
:mod:`uavtp.commands`.

Exit status: 0 done, 1 the job ran and failed, 2 bad input. User errors print one line, no
traceback; so does an OSError on a file the user named (or one beside it, or in a folder
named) and a stdout that cannot be written (a full disk: exit 2; a reader that closed the
pipe: exit 1, silently). Any other exception is a programming error and keeps its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from pathlib import Path

from planner.errors import UserError
from planner.files import ClosedStdout, discard_stdout
from uavtp.output import GuardedStdout

COMMANDS = {
    "demo": "plan, write, check, upload and fly the bundled scenario; print the report",
    "world": "validate and summarise a scenario",
    "plan": "plan a path through a scenario",
    "check": "pre-upload feasibility report of a .plan mission",
    "serve": "run the mock PX4 endpoint for ground stations",
    "upload": "upload a .plan mission to a vehicle and verify it",
    "fly": "fly a .plan mission in JSBSim (directly or through the endpoint)",
    "replay": "re-check a recorded flight (.tlog) offline",
    "bench": "regenerate one of the paper's tables with our own measurements",
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2 (argparse prints usage too)
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="uavtp", description=__doc__.split("\n")[0])
    from uavtp import __version__

    parser.add_argument("--version", action="version", version=f"uavtp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, helptext in COMMANDS.items():
        mod = _module(name)
        if mod is None:
            continue
        p = sub.add_parser(name, help=helptext, description=(mod.__doc__ or helptext).strip())
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def _module(name: str):
    try:
        return importlib.import_module(f"uavtp.commands.{name}")
    except ModuleNotFoundError as e:
        if e.name == f"uavtp.commands.{name}":
            return None  # command not built in this version
        raise


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help(sys.stderr)
        return 2
    stdout, sys.stdout = sys.stdout, GuardedStdout(sys.stdout)
    try:
        rc = int(args._run(args) or 0)
        sys.stdout.flush()  # a full stdout fails here, inside the handlers, not at exit
        return rc
    except ClosedStdout:
        return 1
    except UserError as e:
        print(f"uavtp {args.command}: {e}", file=sys.stderr)
        return e.exit_status
    except KeyboardInterrupt:
        print(f"uavtp {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        discard_stdout()
        return 1
    except OSError as e:
        message = _os_error(e, args)
        if message is None:
            raise
        print(f"uavtp {args.command}: {message}", file=sys.stderr)
        return 2
    finally:
        sys.stdout = stdout


def _os_error(e: OSError, args: argparse.Namespace) -> str | None:
    """The one line for an OSError on one of the user's files (one the planner.files helpers
    did not already turn into a UserError); None for any other (a programming error, shown
    with its traceback)."""
    reason = e.strerror or str(e)
    for name in (e.filename, e.filename2):
        if name is not None and _users_file(os.fsdecode(name), args):
            return f"{os.fsdecode(name)}: {reason}"
    return None


def _users_file(name: str, args: argparse.Namespace) -> bool:
    """Whether ``name`` is a path the user gave, lies beside one (a temporary file, a map
    named by a scenario) or inside one (``demo --out``)."""
    given = [v for v in vars(args).values() if isinstance(v, str) and v and v != "-"]
    try:
        path = Path(os.path.abspath(name))
        for g in given:
            p = Path(os.path.abspath(g))
            if path == p or path.parent in (p, p.parent):
                return True
    except (OSError, ValueError):
        return False
    return False
