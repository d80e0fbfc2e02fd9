"""The ``permissions`` class of the fuzzing campaign: every writer and reader of user files,
run as an unprivileged user (:data:`reliability.forked.NOBODY`, in a forked child: root
passes every permission check) against files and folders it may not use.

Outputs (each checked as the commands check them, :func:`planner.files.output_path`, then
written): into a folder the user cannot enter, below one, into a read-only folder, over a
read-only file, below a file, into a missing folder. Inputs: a file the user may not read,
a file in a folder it cannot enter, a scenario whose map the user may not read.

Each must be a one-line error; nothing may be created, and a file that was there must be
unchanged. Without root (nobody to switch to) the class is skipped and says so."""

from __future__ import annotations

import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from planner import files
from planner.files import write_bytes
from reliability.forked import NOBODY, can_switch_user, run_forked
from reliability.outcomes import Tally, one_line
from reliability.special_inputs import READERS as INPUT_READERS
from reliability.write_faults import WRITERS

ROOT = Path(__file__).resolve().parents[1]
OUTPUTS = ("folder not enterable", "below a folder not enterable", "read-only folder",
           "read-only file", "below a file", "missing folder")
INPUTS = ("unreadable file", "in a folder not enterable")
# a valid file of each input kind, to read
SAMPLES = {
    "scenario": ROOT / "missions" / "paper_grid_30.toml",
    "read_mission": ROOT / "tests" / "data" / "qgc" / "simple_square.plan",
    "read_plan": ROOT / "tests" / "data" / "qgc" / "simple_square.plan",
    "read_wpl": ROOT / "tests" / "data" / "qgc" / "MissionPlanner.waypoints",
    "read_map": ROOT / "missions" / "maze_30.map",
    "read_tlog": ROOT / "tests" / "data" / "tlog" / "paper_3d_mavsdk.tlog",
}


@dataclass(frozen=True)
class Case:
    what: str  # a writer's or a reader's name
    situation: str

    @property
    def label(self) -> str:
        return f"{self.what} <- {self.situation}"


def cases() -> list[Case]:
    out = [Case(w.name, s) for w in WRITERS for s in OUTPUTS]
    out += [Case(r, s) for r in SAMPLES for s in INPUTS]
    out.append(Case("scenario", "map unreadable"))
    return out


class PermissionRunner:
    """Lays out the forbidden files and folders (owned by root) and runs each case as
    nobody."""

    def __init__(self, tally: Tally, folder: Path) -> None:
        self.tally = tally
        # in the system's temporary folder, not the campaign's (closed to others)
        self.base = Path(tempfile.mkdtemp(prefix="uavtp-perm-"))
        os.chmod(self.base, 0o755)
        self.ok = can_switch_user() and _others_can_reach(self.base)
        self.writers = {w.name: w for w in WRITERS}
        self.warm: set[str] = set()

    def close(self) -> None:
        shutil.rmtree(self.base, ignore_errors=True)

    def __call__(self, case: Case) -> None:
        if not self.ok:
            self.tally.notes["skipped: not root, or the scratch folder is closed to others"] += 1
            return
        d = Path(tempfile.mkdtemp(dir=self.base))
        os.chmod(d, 0o777)  # nobody may create files here, and only here
        try:
            if case.situation in OUTPUTS:
                self._output(case, d)
            else:
                self._input(case, d)
        finally:
            for p in d.rglob("*"):
                if p.is_dir() and not p.is_symlink():
                    os.chmod(p, 0o755)
            shutil.rmtree(d, ignore_errors=True)

    def _output(self, case: Case, d: Path) -> None:
        w = self.writers[case.what]
        if w.name not in self.warm:  # import everything it needs while still root
            w.write(self.base / f"warm{w.suffix}", 1)
            self.warm.add(w.name)
        locked, ro = d / "locked", d / "ro"
        locked.mkdir(mode=0o700)
        ro.mkdir()
        kept = None
        s = case.situation
        if s == "folder not enterable":
            target = locked / f"out{w.suffix}"
        elif s == "below a folder not enterable":
            target = locked / "sub" / f"out{w.suffix}"
        elif s == "read-only folder":
            target = ro / f"out{w.suffix}"
        elif s == "read-only file":
            target = d / f"out{w.suffix}"
            write_bytes(target, b"the old file")
            os.chmod(target, 0o444)
            kept = target
        elif s == "below a file":
            write_bytes(d / "afile", b"x")
            target = d / "afile" / f"out{w.suffix}"
        else:
            target = d / "missing" / f"out{w.suffix}"
        os.chmod(ro, 0o555)
        before = _listing(d)

        def attempt() -> None:
            files.output_path(target)
            w.write(target, 1)

        child = run_forked(attempt, uid=NOBODY, timeout=60.0)
        after = _listing(d)
        verdict, detail = _judge(child)
        if verdict == "accepted":
            verdict, detail = "invalid", "written although the user may not write there"
        if after != before:
            verdict, detail = "invalid", f"files changed: {sorted(after ^ before)[:3]}"
        if kept is not None and kept.read_bytes() != b"the old file":
            verdict, detail = "invalid", "the read-only file was replaced"
        self.tally.add(verdict, f"{case.label}: {detail}", case.label.encode(), child.seconds)

    def _input(self, case: Case, d: Path) -> None:
        read = INPUT_READERS[case.what][0] if case.what in INPUT_READERS else None
        if case.situation == "map unreadable":
            from planner.scenario import load_scenario

            for name in ("maze_30.toml", "maze_30.map"):
                shutil.copy(ROOT / "missions" / name, d / name)
            os.chmod(d / "maze_30.map", 0o600)
            if "map" not in self.warm:
                load_scenario(ROOT / "missions" / "maze_30.toml")
                self.warm.add("map")
            child = run_forked(lambda: load_scenario(d / "maze_30.toml"), uid=NOBODY)
        else:
            sample = SAMPLES[case.what]
            if case.what not in self.warm:
                read(sample)
                self.warm.add(case.what)
            if case.situation == "unreadable file":
                path = d / sample.name
                shutil.copy(sample, path)
                os.chmod(path, 0o600)
            else:
                (d / "locked").mkdir(mode=0o700)
                path = d / "locked" / sample.name
                shutil.copy(sample, path)
            child = run_forked(lambda: read(path), uid=NOBODY)
        verdict, detail = _judge(child)
        if verdict == "accepted":
            verdict, detail = "invalid", "read although the user may not read it"
        self.tally.add(verdict, f"{case.label}: {detail}", case.label.encode(), child.seconds)


def _judge(child) -> tuple[str, str]:
    if child.status == "timeout":
        return "hang", child.detail
    if child.status in ("exception", "signal"):
        return "crash", child.detail
    if child.status == "user_error":
        if not one_line(child.detail):
            return "crash", f"not a one-line message: {child.detail!r}"
        return "clean", ""
    return "accepted", ""


def _others_can_reach(p: Path) -> bool:
    """Whether a user other than the owner may enter ``p`` (every folder on the way)."""
    return all(q.stat().st_mode & 0o001 for q in (p, *p.parents))


def _listing(d: Path) -> set[tuple[str, int]]:
    """Every path below ``d`` with its size (as root sees it)."""
    out = set()
    for dirpath, dirnames, filenames in os.walk(d):
        for n in dirnames + filenames:
            p = Path(dirpath) / n
            out.add((str(p.relative_to(d)), p.lstat().st_size if p.is_file() else -1))
    return out
