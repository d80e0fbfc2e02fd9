"""What the campaign tests share: the tiny campaign written into a test's folder, running
the command in this process or as a child, and comparing rows."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(__file__).resolve().parent / "data"
TINY = DATA / "tiny.toml"


def write_campaign(folder: Path, **keys) -> Path:
    """A campaign file in ``folder`` over the tiny scenario (keys override the defaults:
    2 algorithms x 2 seeds x 2 winds, every stage, link none)."""
    values = {"name": '"tiny"', "scenarios": f'["{TINY}"]',
              "algorithms": '["aco-apf", "astar"]', "seeds": "2",
              "winds": '["0", "4@270:light"]', "link": '"none"',
              "stages": '["plan", "check", "fly", "replay"]', **keys}
    path = folder / "campaign.toml"
    path.write_text("[campaign]\n" + "".join(f"{k} = {v}\n" for k, v in values.items()))
    return path


def stored(out: Path) -> list[Path]:
    """The cell files in DIR (not the hidden temporary files being written, whose names
    also end in .json)."""
    return sorted(p for p in (out / "cells").glob("*.json") if not p.name.startswith("."))


def cell_rows(out: Path) -> dict[str, dict]:
    """The stored rows by cell id."""
    return {p.stem: json.loads(p.read_text()) for p in stored(out)}


def results(rows: dict[str, dict]) -> dict[str, dict]:
    """The rows without what says where or how fast a cell ran."""
    from uavtp.campaign.stages import circumstantial

    return {k: {c: v for c, v in r.items() if not circumstantial(c)} for k, r in rows.items()}


def child(*args: str, **kw) -> subprocess.Popen:
    """``uavtp ARGS`` as a child process of its own group (so that it can be signalled)."""
    return subprocess.Popen([sys.executable, "-m", "uavtp", *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, **kw)


def wait_for(cond, timeout: float, what: str, proc: subprocess.Popen | None = None) -> None:
    """Poll ``cond()`` until it holds; fail naming ``what`` after ``timeout`` seconds (or
    when ``proc`` ended first)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return
        if proc is not None and proc.poll() is not None:
            out, err = proc.communicate()
            raise AssertionError(f"{what}: the process ended first ({proc.returncode}): "
                                 f"{out[-2000:]} {err[-2000:]}")
        time.sleep(0.1)
    raise AssertionError(f"{what}: not within {timeout:.0f} s")


def env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT)}
