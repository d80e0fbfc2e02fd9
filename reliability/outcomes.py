"""What one fuzzed input came to: a clean error, accepted, a crash, a hang or an invalid
mission accepted, tallied per target with the worst time and the first failing examples."""

from __future__ import annotations

import contextlib
import signal
import threading
import time
import traceback
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from planner.errors import UserError

LOAD_LIMIT_S = 10.0  # one input through a loader (and the commands after it): more is a hang
OUTCOMES = ("clean", "accepted", "crash", "hang", "invalid")


@dataclass
class Tally:
    """Outcome counts of one target, the worst time, and the first examples of failures."""

    name: str
    counts: Counter = field(default_factory=Counter)
    max_s: float = 0.0
    examples: list[dict] = field(default_factory=list)
    notes: Counter = field(default_factory=Counter)  # extra counts (frames sent, refused, ...)

    def add(self, outcome: str, detail: str = "", data: bytes | None = None,
            seconds: float = 0.0) -> None:
        self.counts[outcome] += 1
        self.max_s = max(self.max_s, seconds)
        if outcome in ("crash", "hang", "invalid") and len(self.examples) < 20:
            self.examples.append({"outcome": outcome, "detail": detail[:2000],
                                  "data": data})

    @property
    def tried(self) -> int:
        return sum(self.counts[o] for o in OUTCOMES)

    @property
    def failures(self) -> int:
        return sum(self.counts[o] for o in ("crash", "hang", "invalid"))

    def to_json(self) -> dict:
        return {"inputs": self.tried, **{o: self.counts[o] for o in OUTCOMES},
                "max_s": round(self.max_s, 3), "notes": dict(self.notes),
                "examples": [{k: v for k, v in e.items() if k != "data"}
                             for e in self.examples]}


class Hang(BaseException):
    """Raised by the alarm when one input runs over its limit (not an Exception, so no
    ``except Exception`` in the code under test swallows it)."""


@contextlib.contextmanager
def time_limit(seconds: float):
    """Raise :class:`Hang` in this (main) thread after ``seconds``."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def alarm(signum, frame):
        raise Hang(f"over {seconds:g} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def describe(e: BaseException) -> str:
    """The exception, its message and the line that raised it."""
    tb = traceback.extract_tb(e.__traceback__)
    last = tb[-1] if tb else None
    at = f" at {Path(last.filename).name}:{last.lineno}" if last else ""
    return f"{type(e).__name__}: {e}{at}"


def one_line(message: str) -> bool:
    """A message the command line can print as the one line it promises."""
    return bool(message.strip()) and "\n" not in message


def judge(fn, tally: Tally, data: bytes, limit: float = LOAD_LIMIT_S) -> None:
    """Run ``fn()`` (returns a list of invariant violations) and file its outcome."""
    t0 = time.perf_counter()
    try:
        with time_limit(limit), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            violations = fn()
        if caught:  # noise on the user's terminal, not a failure: counted
            tally.notes["inputs with warnings"] += 1
            tally.notes[f"warning: {str(caught[0].message)[:60]}"] += 1
    except Hang as e:
        tally.add("hang", str(e), data, time.perf_counter() - t0)
        return
    except UserError as e:
        text = str(e)
        s = time.perf_counter() - t0
        if not one_line(text):
            tally.add("crash", f"not a one-line message: {text!r}", data, s)
        else:
            tally.add("clean", "", data, s)
        return
    except Exception as e:  # noqa: BLE001 (what the campaign is looking for)
        tally.add("crash", describe(e), data, time.perf_counter() - t0)
        return
    s = time.perf_counter() - t0
    if s > limit:  # ran over without the alarm (not the main thread)
        tally.add("hang", f"took {s:.1f} s", data, s)
    elif violations:
        tally.add("invalid", "; ".join(violations), data, s)
    else:
        tally.add("accepted", "", data, s)
