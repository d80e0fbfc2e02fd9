"""The ``devices`` class of the fuzzing campaign: what is not a regular file, or is one too
large, given to every reader of user files: character devices (``/dev/zero``,
``/dev/urandom``, ``/dev/null``, ``/dev/full``), a FIFO nobody writes to, a directory, a
Unix socket, symbolic links to a device, in a loop and to nothing, a name too long, a name
with a NUL byte, an empty file, ``/proc/self/status`` (a regular file that says it is empty
and is not), and for each kind of file a sparse file one byte over its limit.

Each must end, within the time limit and without exhausting memory (the data segment may
grow by :data:`MEMORY_HEADROOM` while one input is read), as a one-line error. Readers:
scenario TOML, a scenario whose ``world.map`` is the input, .plan, WPL, either through
:func:`flight.plan_file.read_mission`, the Moving AI readers, and the tlog reader."""

from __future__ import annotations

import contextlib
import os
import resource
import socket
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from planner import files
from planner.errors import UserError
from planner.files import write_bytes
from reliability.outcomes import Tally, judge

MEMORY_HEADROOM = 2 << 30
LIMIT_S = 5.0  # reading any of these must fail at once; more is a hang


def _scenario(path: Path) -> object:
    from planner.scenario import load_scenario

    return load_scenario(path)


def _scenario_map(path: Path) -> object:
    """A scenario whose ``world.map`` names ``path`` (through a link of the right suffix)."""
    from planner.scenario import parse_scenario

    link = path.with_name("world-map.map")
    with contextlib.suppress(OSError):
        link.unlink()
    try:
        os.symlink(path, link)
    except (OSError, ValueError) as e:
        raise UserError(f"{path}: cannot be linked ({e})") from None
    doc = {"world": {"map": link.name, "resolution": 1.0},
           "mission": {"start": [0, 0], "goal": [1, 1]}}
    return parse_scenario(doc, "x.toml", link.parent)


def _mission(path: Path) -> object:
    from flight.plan_file import read_mission

    return read_mission(path)


def _plan(path: Path) -> object:
    from flight.plan_file import read_plan

    return read_plan(path)


def _wpl(path: Path) -> object:
    from flight.wpl import read_wpl

    return read_wpl(path)


def _map(path: Path) -> object:
    from planner.movingai import read_map

    return read_map(path)


def _3dmap(path: Path) -> object:
    from planner.movingai import read_3dmap

    return read_3dmap(path)


def _scen(path: Path) -> object:
    from planner.movingai import read_scen

    return read_scen(path)


def _tlog(path: Path) -> object:
    from sim.tlog_reader import read_tlog

    return read_tlog(path)


# reader name -> (read, the kind of file it reads)
READERS: dict[str, tuple[Callable[[Path], object], files.FileKind]] = {
    "scenario": (_scenario, files.SCENARIO),
    "scenario world.map": (_scenario_map, files.MAP),
    "read_mission": (_mission, files.PLAN),
    "read_plan": (_plan, files.PLAN),
    "read_wpl": (_wpl, files.WPL),
    "read_map": (_map, files.MAP),
    "read_3dmap": (_3dmap, files.MAP),
    "read_scen": (_scen, files.MAP),
    "read_tlog": (_tlog, files.TLOG),
}

INPUTS = ("/dev/zero", "/dev/urandom", "/dev/null", "/dev/full", "fifo", "directory",
          "socket", "link to /dev/zero", "link loop", "dangling link", "name too long",
          "NUL in the name", "empty file", "/proc/self/status", "over the limit")


@dataclass(frozen=True)
class Case:
    reader: str
    input: str

    @property
    def label(self) -> str:
        return f"{self.reader} <- {self.input}"


def cases() -> list[Case]:
    return [Case(r, i) for r in READERS for i in INPUTS]


class SpecialInputRunner:
    """Makes each hostile input in a scratch folder and reads it."""

    def __init__(self, tally: Tally, folder: Path) -> None:
        self.tally = tally
        self.folder = Path(tempfile.mkdtemp(prefix="special-", dir=folder))
        self._socket: socket.socket | None = None

    def path(self, case: Case) -> Path:
        d = self.folder
        kind = READERS[case.reader][1]
        name = case.input
        if name.startswith("/"):
            return Path(name)
        p = d / name.replace(" ", "-").replace("/", "_")
        if p.exists() or p.is_symlink():
            return p
        if name == "fifo":
            os.mkfifo(p)
        elif name == "directory":
            p.mkdir()
        elif name == "socket":
            s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            s.bind(str(p))
            self._socket = s
        elif name == "link to /dev/zero":
            os.symlink("/dev/zero", p)
        elif name == "link loop":
            os.symlink(p.name + "-2", p)
            os.symlink(p.name, d / (p.name + "-2"))
        elif name == "dangling link":
            os.symlink(d / "nothing-here", p)
        elif name == "name too long":
            return d / ("x" * 300)
        elif name == "NUL in the name":
            return d / "a\0b"
        elif name == "empty file":
            write_bytes(p, b"")
        elif name == "over the limit":  # sparse: one byte over, no disk space taken
            p = d / f"big-{kind.limit}"
            if not p.exists():
                write_bytes(p, b"")
                os.truncate(p, kind.limit + 1)
        return p

    def __call__(self, case: Case) -> None:
        read = READERS[case.reader][0]
        path = self.path(case)
        with memory_headroom(MEMORY_HEADROOM):
            judge(lambda: _accepted(read(path)), self.tally, case.label.encode(), LIMIT_S)

    def close(self) -> None:
        if self._socket is not None:
            self._socket.close()


def _accepted(_: object) -> list[str]:
    """None of these inputs is a file to accept; /proc/self/status is read and refused by
    the parser, an empty .scen is an empty list."""
    return []


@contextlib.contextmanager
def memory_headroom(extra: int):
    """Let the data segment grow by at most ``extra`` bytes in the block: an unbounded read
    becomes a MemoryError (a crash the campaign counts) instead of exhausting the machine."""
    soft, hard = resource.getrlimit(resource.RLIMIT_DATA)
    limit = _data_size() + extra
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    resource.setrlimit(resource.RLIMIT_DATA, (limit, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_DATA, (soft, hard))


def _data_size() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmData:"):
                return int(line.split()[1]) * 1024
    return 0
