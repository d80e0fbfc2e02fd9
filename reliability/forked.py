"""One call run in a forked child, so that what it is put through (killed mid-write, a file
size limit, another user's permissions) cannot reach the campaign or the test that runs it.

The child inherits everything already imported: as another user it may be unable to import
more (the interpreter's own library can live in a folder only root may enter), so callers
import first. Its stdout and stderr are captured.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import resource
import select
import signal
import sys
import tempfile
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from planner.errors import UserError

NOBODY = 65534  # the unprivileged user and group of most Linux systems


@dataclass
class Child:
    """How the child ended: ``returned`` (``value`` is repr of what ``fn`` returned),
    ``user_error`` (``detail`` is the message), ``exception`` (``detail`` names it and where),
    ``signal`` (``signum`` killed it) or ``timeout`` (killed after the limit)."""

    status: str
    detail: str = ""
    value: Any = None
    signum: int | None = None
    stdout: str = ""
    stderr: str = ""
    seconds: float = 0.0


def can_switch_user() -> bool:
    """Whether this process may run a child as :data:`NOBODY` (only root may)."""
    return hasattr(os, "fork") and os.geteuid() == 0


def run_forked(fn: Callable[[], Any], *, timeout: float = 30.0, uid: int | None = None,
               fsize: int | None = None, kill_at_fsize: bool = False,
               on_start: Callable[[int], None] | None = None) -> Child:
    """Run ``fn()`` in a forked child and say how it ended.

    ``uid``: run as that user (and group) with no supplementary groups. ``fsize``: the most
    bytes any file it writes may reach (RLIMIT_FSIZE); a write beyond it fails with EFBIG,
    or with ``kill_at_fsize`` kills the child there and then (SIGXFSZ, as abrupt as kill -9:
    no handler, no cleanup runs). ``on_start(pid)`` is called in the parent once the child
    runs (to kill it from outside)."""
    out_f, err_f = tempfile.TemporaryFile(), tempfile.TemporaryFile()
    r, w = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    t0 = time.perf_counter()
    pid = os.fork()
    if pid == 0:  # the child: never returns
        code = 0
        try:
            os.close(r)
            os.dup2(out_f.fileno(), 1)
            os.dup2(err_f.fileno(), 2)
            # the streams too: a test runner may have put its own in their place
            sys.stdout = io.TextIOWrapper(io.FileIO(1, mode="w", closefd=False),
                                          line_buffering=True)
            sys.stderr = io.TextIOWrapper(io.FileIO(2, mode="w", closefd=False),
                                          line_buffering=True)
            signal.signal(signal.SIGALRM, signal.SIG_DFL)
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGXFSZ, signal.SIG_DFL if kill_at_fsize else signal.SIG_IGN)
            if fsize is not None:
                resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))
            if uid is not None:
                os.setgroups([])
                os.setgid(uid)
                os.setuid(uid)
            try:
                doc = {"status": "returned", "value": _plain(fn())}
            except UserError as e:
                doc = {"status": "user_error", "detail": str(e)}
            except SystemExit as e:
                doc = {"status": "returned", "value": _plain(e.code)}
            except BaseException as e:  # noqa: BLE001 (what is being looked for)
                tb = traceback.extract_tb(e.__traceback__)
                at = f" at {os.path.basename(tb[-1].filename)}:{tb[-1].lineno}" if tb else ""
                doc = {"status": "exception", "detail": f"{type(e).__name__}: {e}{at}"[:2000]}
            with contextlib.suppress(Exception):
                sys.stdout.flush()
                sys.stderr.flush()
            os.write(w, json.dumps(doc).encode())
        except BaseException:  # noqa: BLE001 (the child must not return into the caller)
            code = 70
        finally:
            os._exit(code)
    os.close(w)
    if on_start is not None:
        on_start(pid)
    data, timed_out = _read_all(r, t0 + timeout)
    if timed_out:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
    _, status = os.waitpid(pid, 0)
    seconds = time.perf_counter() - t0
    outs = []
    for f in (out_f, err_f):
        f.seek(0)
        outs.append(f.read().decode("utf-8", "replace"))
        f.close()
    if timed_out:
        return Child("timeout", f"over {timeout:g} s", None, None, *outs, seconds)
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        return Child("signal", signal.Signals(sig).name, None, sig, *outs, seconds)
    try:
        doc = json.loads(data)
    except ValueError:
        return Child("exception", f"the child died without a result (exit "
                     f"{os.waitstatus_to_exitcode(status)})", None, None, *outs, seconds)
    return Child(doc["status"], doc.get("detail", ""), doc.get("value"), None, *outs, seconds)


def _read_all(fd: int, deadline: float) -> tuple[bytes, bool]:
    chunks = []
    try:
        while True:
            left = deadline - time.perf_counter()
            if left <= 0:
                return b"".join(chunks), True
            ready, _, _ = select.select([fd], [], [], left)
            if not ready:
                continue
            chunk = os.read(fd, 65536)
            if not chunk:
                return b"".join(chunks), False
            chunks.append(chunk)
    finally:
        os.close(fd)


def _plain(v: Any) -> Any:
    """``v`` if JSON can carry it, else its repr."""
    try:
        json.dumps(v)
        return v
    except (TypeError, ValueError):
        return repr(v)[:2000]
