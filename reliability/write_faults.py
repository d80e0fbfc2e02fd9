"""The ``writes`` class of the fuzzing campaign: every kind of file uavtp writes, written over
an older version of itself while the write is made to fail or the writer is killed, in a
forked child (:mod:`reliability.forked`). Afterwards the file must be the old version or the
whole new one: anything else is a file lost.

Faults, per writer:

* ``kill@K``: the writer dies the moment a file it writes reaches K bytes (RLIMIT_FSIZE with
  SIGXFSZ's default action: no handler and no cleanup runs, as with kill -9), for K from 0
  to the whole file.
* ``efbig@K``: the write fails at K bytes (the file size limit, SIGXFSZ ignored): it must be
  a one-line error, and no temporary file may be left.
* ``kill-9@T``: a real SIGKILL from outside T milliseconds after the writer starts, and one
  the moment a new file appears in its folder.
* ``enospc@F``: the folder is a tmpfs with F bytes free (a full disk), when this process may
  mount one (root); a one-line error, no temporary file left.

A :class:`planner.files.Recording` (a log recorded as it goes) must in addition leave, after
a kill, ``TARGET.part`` holding the records written so far (a prefix of the whole log).
The writers of ``sim/`` (a flight's tlog and plot) are run as ``uavtp fly`` runs them, through
:func:`planner.files.write_to_path`."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from planner import files
from planner.files import write_bytes
from reliability.forked import run_forked
from reliability.outcomes import Tally, one_line

ROOT = Path(__file__).resolve().parents[1]
RECORD = 48  # bytes per record of the Recording writer (a MAVLink frame is 12-280)
KILL_DELAYS_MS = (0, 1, 2, 5, 10, 20, 50, 100)


@dataclass(frozen=True)
class Writer:
    """One way uavtp writes a file: ``write(path, version)`` writes version 0 (the old
    file) or 1 (the new one) of it."""

    name: str  # the function that writes, module.function
    suffix: str
    write: Callable[[Path, int], None]
    recording: bool = False


@cache
def _missions():
    from flight.plan_file import read_plan

    qgc = ROOT / "tests" / "data" / "qgc"
    return (read_plan(qgc / "simple_square.plan"), read_plan(qgc / "PX4SITL-PX4-MultiRotor.plan"))


@cache
def _world():
    from planner.scenario import load_scenario

    return load_scenario(ROOT / "missions" / "paper_grid_30.toml").world


@cache
def _flight():
    """A flight (report, world, mission) replayed from the test suite's log."""
    from planner.scenario import load_scenario
    from sim.replay import replay
    from sim.tlog_reader import read_tlog

    scn = load_scenario(ROOT / "missions" / "paper_3d.toml")
    log = read_tlog(ROOT / "tests" / "data" / "tlog" / "paper_3d_mavsdk.tlog")
    return replay(log, scn).report, scn.world, log.mission


def _plan(path: Path, v: int) -> None:
    from flight.plan_file import write_plan

    write_plan(_missions()[v], path)


def _wpl(path: Path, v: int) -> None:
    from flight.wpl import write_wpl

    write_wpl(_missions()[v], path)


def _json(path: Path, v: int) -> None:
    files.write_json({"version": v, "values": list(range(v, 30_000 + v))}, str(path))


def _png(path: Path, v: int) -> None:
    from planner.plot import world_figure

    world_figure(_world(), path, title=f"version {v}")


def _npy(path: Path, v: int) -> None:
    files.write_npy(path, np.arange(20_000 + v, dtype=np.int64))


def _map(path: Path, v: int) -> None:
    from planner.movingai import write_map

    write_map(path, _world().occupied ^ bool(v))


def _3dmap(path: Path, v: int) -> None:
    from planner.movingai import write_3dmap

    occ = np.zeros((12, 12, 6), dtype=bool)
    occ[::2, v::2, :] = True
    write_3dmap(path, occ)


def _records(v: int) -> list[bytes]:
    return [bytes([v]) * 8 + n.to_bytes(4, "big") * ((RECORD - 8) // 4) for n in range(4000)]


def _recording(path: Path, v: int) -> None:
    rec = files.Recording(path, flush_s=0.0005, flush_bytes=4096)
    for r in _records(v):
        rec.write(r)
    rec.close()


def _sim_tlog(path: Path, v: int) -> None:
    from sim.telemetry import write_tlog

    report, world, mission = _flight()
    files.write_to_path(path, lambda p: write_tlog(p, report, world, mission,
                                                   rate_hz=5.0 + 5 * v))


def _sim_png(path: Path, v: int) -> None:
    from sim.plot import flight_figure

    report, world, _ = _flight()
    files.write_to_path(path, lambda p: flight_figure(world, report.samples, report.planned, p,
                                                      title=f"version {v}"))


WRITERS = (
    Writer("flight.plan_file.write_plan", ".plan", _plan),
    Writer("flight.wpl.write_wpl", ".waypoints", _wpl),
    Writer("planner.files.write_json", ".json", _json),
    Writer("planner.plot.world_figure", ".png", _png),
    Writer("planner.files.write_npy", ".npy", _npy),
    Writer("planner.movingai.write_map", ".map", _map),
    Writer("planner.movingai.write_3dmap", ".3dmap", _3dmap),
    Writer("planner.files.Recording", ".tlog", _recording, recording=True),
    Writer("sim.telemetry.write_tlog", ".tlog", _sim_tlog),
    Writer("sim.plot.flight_figure", ".png", _sim_png),
)


@dataclass(frozen=True)
class Case:
    writer: str
    fault: str  # kill | efbig | kill-9 | enospc
    at: float  # bytes (kill, efbig), milliseconds (kill-9, -1: when the write starts), free
    # bytes (enospc)

    @property
    def label(self) -> str:
        at = "start" if self.at < 0 else f"{self.at:g}"
        return f"{self.writer} {self.fault}@{at}"


def sizes() -> dict[str, int]:
    """The size of the new version of each writer's file."""
    out = {}
    with tempfile.TemporaryDirectory(prefix="uavtp-writes-") as d:
        for w in WRITERS:
            p = Path(d) / f"f{w.suffix}"
            w.write(p, 1)
            out[w.name] = p.stat().st_size
    return out


def cases() -> list[Case]:
    """Every fault for every writer."""
    out = []
    for w in WRITERS:
        size = sizes_cached()[w.name]
        ks = sorted({0, 1, 512, size // 2, size - 1, size})
        out += [Case(w.name, "kill", k) for k in ks]
        out += [Case(w.name, "efbig", k) for k in ks]
        out += [Case(w.name, "kill-9", t) for t in (-1, *KILL_DELAYS_MS)]
        out += [Case(w.name, "enospc", f) for f in (0, 4096, size // 2)]
    return out


@cache
def sizes_cached() -> dict[str, int]:
    return sizes()


def tmpfs_possible() -> bool:
    """Whether this process can mount a small tmpfs (to fill a disk for real)."""
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    with tempfile.TemporaryDirectory(prefix="uavtp-tmpfs-") as d:
        ok = _mount(d, 64 * 1024)
        if ok:
            _umount(d)
    return ok


def _mount(folder: str, size: int) -> bool:
    p = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", folder],
                       capture_output=True, timeout=30)
    return p.returncode == 0


def _umount(folder: str) -> None:
    subprocess.run(["umount", folder], capture_output=True, timeout=30)


class WriteFaultRunner:
    """Runs each :class:`Case`: the old file in place, the fault, the verdict."""

    def __init__(self, tally: Tally, folder: Path) -> None:
        self.tally = tally
        self.folder = folder / "writes"
        self.folder.mkdir(exist_ok=True)
        self.by_name = {w.name: w for w in WRITERS}
        self.expected: dict[str, tuple[bytes, bytes]] = {}
        self.tmpfs = tmpfs_possible()

    def versions(self, w: Writer) -> tuple[bytes, bytes]:
        if w.name not in self.expected:
            with tempfile.TemporaryDirectory(dir=self.folder) as d:
                got = []
                for v in (0, 1):
                    p = Path(d) / f"v{v}{w.suffix}"
                    w.write(p, v)
                    got.append(p.read_bytes())
            self.expected[w.name] = (got[0], got[1])
        return self.expected[w.name]

    def __call__(self, case: Case) -> None:
        w = self.by_name[case.writer]
        old, new = self.versions(w)
        if case.fault == "enospc":
            if not self.tmpfs:
                self.tally.notes["enospc skipped: cannot mount a tmpfs (not root)"] += 1
                return
            with tempfile.TemporaryDirectory(dir=self.folder) as d:
                if not _mount(d, _page_up(len(old)) + _page_up(int(case.at)) + 64 * 1024):
                    self.tally.notes["enospc skipped: mount failed"] += 1
                    return
                try:
                    self._run(w, case, Path(d), old, new, fill=True)
                finally:
                    _umount(d)
            return
        with tempfile.TemporaryDirectory(dir=self.folder) as d:
            self._run(w, case, Path(d), old, new)

    def _run(self, w: Writer, case: Case, folder: Path, old: bytes, new: bytes,
             fill: bool = False) -> None:
        target = folder / f"out{w.suffix}"
        write_bytes(target, old)
        if fill:  # take all the free space but case.at bytes
            st = os.statvfs(folder)
            free = st.f_bavail * st.f_frsize
            with contextlib.suppress(OSError):
                _write_raw(folder / "filler", b"\0" * max(0, free - int(case.at)))
        before = set(os.listdir(folder))
        kw: dict = {"timeout": 60.0}
        if case.fault in ("kill", "efbig"):
            kw.update(fsize=int(case.at), kill_at_fsize=case.fault == "kill")
        elif case.fault == "kill-9":
            kw["on_start"] = lambda pid: _kill_later(pid, case.at, folder, before)
        t0 = time.perf_counter()
        child = run_forked(lambda: w.write(target, 1), **kw)
        seconds = time.perf_counter() - t0
        data = target.read_bytes() if target.exists() else None
        left = sorted(set(os.listdir(folder)) - before - {"filler"})
        verdict, detail = self._verdict(w, case, child, data, old, new, left, target)
        if verdict == "invalid" and "lost" in detail:
            self.tally.notes["files lost"] += 1
        if child.status == "signal":
            self.tally.notes["writers killed"] += 1
        self.tally.add(verdict, f"{case.label}: {detail}", json.dumps(case.__dict__).encode(),
                       seconds)

    def _verdict(self, w: Writer, case: Case, child, data: bytes | None, old: bytes,
                 new: bytes, left: list[str], target: Path) -> tuple[str, str]:
        if child.status == "timeout":
            return "hang", "the writer never finished"
        if child.status == "exception":
            return "crash", child.detail
        if child.status == "user_error" and not one_line(child.detail):
            return "crash", f"not a one-line message: {child.detail!r}"
        if data == new:
            if child.status == "user_error":
                return "invalid", f"new file written but an error reported: {child.detail}"
            return "accepted", ""
        if data != old:
            size = "missing" if data is None else f"{len(data)} bytes"
            return "invalid", f"file lost: neither the old nor the new version ({size})"
        if child.status == "returned":
            return "invalid", "the write reported success but the file is the old one"
        if w.recording and child.status == "signal":
            part = target.with_name(target.name + ".part")
            got = part.read_bytes() if part.exists() else b""
            if not new.startswith(got):
                return "invalid", f"{part.name} is not the log up to the kill"
            self.tally.notes["recordings killed: log kept up to the kill"] += 1
        elif child.status == "user_error":
            stray = [f for f in left if not (w.recording and f.endswith(".part"))]
            if stray:
                return "invalid", f"temporary files left after a failed write: {stray}"
        elif left:  # killed: a temporary file may stay, the old file is whole
            self.tally.notes["temporary files left by a kill"] += 1
        return "clean", ""


def _page_up(n: int) -> int:
    return -(-n // 4096) * 4096


def _write_raw(path: Path, data: bytes) -> None:
    """A file written the plain way (the campaign's own scratch files)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
    finally:
        os.close(fd)


def _kill_later(pid: int, ms: float, folder: Path, before: set[str]) -> None:
    """SIGKILL ``pid`` after ``ms`` milliseconds, or (``ms`` < 0) the moment a new file or a
    change shows in ``folder``."""
    if ms >= 0:
        time.sleep(ms / 1000)
    else:
        sizes0 = {f: (folder / f).stat().st_size for f in before}
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            now = set(os.listdir(folder))
            if now != before or any(_size(folder / f) != s for f, s in sizes0.items()):
                break
            time.sleep(0.0002)
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGKILL)


def _size(p: Path) -> int:
    try:
        return p.stat().st_size
    except OSError:
        return -1
