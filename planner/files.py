"""The user's files, read and written so that no input can exhaust memory or block, and no
failure or kill destroys an output.

Reading: only regular files (a device, FIFO or socket is refused before it is opened, and it
is opened non-blocking in case it was swapped in between), each kind of file within its own
size limit (:data:`SCENARIO`, :data:`MAP`, :data:`PLAN`, :data:`WPL`, :data:`TLOG`; the
error names the limit).

Writing: every file goes to a temporary file beside it (same folder, so the rename is
atomic), is fsync'd and then renamed over the target (``os.replace``). A write that fails
(disk full, file size limit, permission) removes the temporary file and keeps the old one; a
process killed mid-write leaves the old file whole (and a hidden ``.NAME-<random>.tmp...``
beside it). A target that exists and is not a regular file (``/dev/null``, a FIFO, a
terminal) is written straight through: there is no old content to keep. ``-`` is stdout.

:class:`Recording` writes a log while it is recorded (a flight's tlog) to ``TARGET.part``,
flushing whole records as it goes, and renames it to ``TARGET`` when it is closed: a flight
killed mid-way leaves ``TARGET.part`` readable up to the kill (it ends on a record boundary)
and the previous ``TARGET`` untouched.

Every error is a one-line :class:`UserError` naming the file.

(One module of ~500 lines on purpose: every read and every write of a user's file goes
through it, which ``tests/reliability/test_atomic_writes.py`` checks by looking for writes
anywhere else.)
"""

from __future__ import annotations

import contextlib
import errno
import io
import json
import os
import secrets
import stat
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

from planner.errors import UserError

MiB = 1 << 20


@dataclass(frozen=True)
class FileKind:
    """A kind of input file: what the messages call it and the most bytes it may have."""

    what: str
    limit: int


# The limits are far above any real file of the kind and far below what exhausts memory.
# city_3d.toml is 12.6 kB for 171 obstacles: 8 MiB is ~100 000 obstacles (tomllib reads ~1 MB
# a second, and the world is limited to planner.scenario.MAX_NODES nodes anyway).
SCENARIO = FileKind("a scenario file", 8 * MiB)
# a .3dmap of the largest world a scenario accepts (20 million nodes, every one listed as
# "x y z", ~12 bytes a line) is ~240 MB; a .map of it ~20 MB
MAP = FileKind("a Moving AI file", 256 * MiB)
# 65 535 mission items (MAVLink's most) as QGroundControl writes them are ~22 MB; as many
# fence and rally items again still fit
PLAN = FileKind("a .plan file", 64 * MiB)
# a WPL row is ~60-120 bytes: 65 535 items are under 8 MB
WPL = FileKind("a waypoint file", 16 * MiB)
# QGroundControl logs about 1 MB a minute at full rate: 1 GiB is over 16 hours of flight
TLOG = FileKind("a telemetry log", 1024 * MiB)

ErrorFactory = Callable[[str, str, str], UserError]


def _plain(source: str, key: str, reason: str) -> UserError:
    return UserError(f"{source}: {key}: {reason}" if key else f"{source}: {reason}")


# -- reading -----------------------------------------------------------------------------------
def _size_text(n: int) -> str:
    return f"{n / MiB:,.1f} MiB" if n >= MiB else f"{n:,} bytes"


def _file_type(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def _open_error(src: str, e: OSError, kind: FileKind, error: ErrorFactory) -> UserError:
    if isinstance(e, FileNotFoundError):
        return error(src, "", "no such file")
    if isinstance(e, NotADirectoryError):
        return error(src, "", "no such file (a part of the path is not a folder)")
    if isinstance(e, PermissionError):
        return error(src, "", "cannot read: permission denied")
    if isinstance(e, IsADirectoryError):
        return error(src, "", f"is a directory, not {kind.what}")
    return error(src, "", f"cannot read: {e.strerror or e}")


def _open_regular(path: str | Path, kind: FileKind, error: ErrorFactory,
                  limit: bool = True) -> tuple[int, int]:
    """An open descriptor of the regular file at ``path`` and its size; anything else (no
    such file, a device, a FIFO, too large for ``kind``) raises ``error(path, "", reason)``."""
    src = str(path)
    try:
        st = os.stat(path)  # before open: opening a FIFO or a device can block or act
    except OSError as e:
        raise _open_error(src, e, kind, error) from None
    except ValueError:  # a NUL byte in the name
        raise error(src, "", "no such file") from None
    if not stat.S_ISREG(st.st_mode):
        raise error(src, "", f"is {_file_type(st.st_mode)}, not {kind.what}")
    if limit and st.st_size > kind.limit:
        raise error(src, "", f"{_size_text(st.st_size)} is more than {kind.what} may have "
                    f"({_size_text(kind.limit)})")
    try:  # non-blocking and no controlling tty, in case a FIFO or tty took its place
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)
    except OSError as e:
        raise _open_error(src, e, kind, error) from None
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        raise error(src, "", f"is {_file_type(st.st_mode)}, not {kind.what}")
    return fd, st.st_size


def check_input(path: str | Path, kind: FileKind, error: ErrorFactory = _plain) -> int:
    """The size of the regular file at ``path``, checked as :func:`read_user_bytes` checks
    it, for a reader that opens the file itself (pymavlink's tlog reader)."""
    fd, size = _open_regular(path, kind, error)
    os.close(fd)
    return size


def read_user_bytes(path: str | Path, kind: FileKind, error: ErrorFactory = _plain) -> bytes:
    """The bytes of a file the user named: a regular file of at most ``kind.limit`` bytes;
    anything else raises ``error(path, "", reason)``, one line."""
    fd, _ = _open_regular(path, kind, error)
    try:
        with os.fdopen(fd, "rb") as f:
            data = f.read(kind.limit + 1)  # it may have grown since the stat
    except OSError as e:
        raise error(str(path), "", f"cannot read: {e.strerror or e}") from None
    if len(data) > kind.limit:
        raise error(str(path), "", f"more than {kind.what} may have "
                    f"({_size_text(kind.limit)})")
    return data


def read_head(path: str | Path, n: int, kind: FileKind, error: ErrorFactory = _plain) -> bytes:
    """The first ``n`` bytes of the regular file at ``path`` (to tell formats apart)."""
    fd, _ = _open_regular(path, kind, error, limit=False)
    try:
        with os.fdopen(fd, "rb") as f:
            return f.read(n)
    except OSError as e:
        raise error(str(path), "", f"cannot read: {e.strerror or e}") from None


BOM = b"\xef\xbb\xbf"


def read_user_text(path: str | Path, kind: FileKind, error: ErrorFactory = _plain,
                   encoding: str = "utf-8") -> str:
    """The text of a file the user named (see :func:`read_user_bytes`), without the UTF-8
    byte-order mark editors on Windows put first."""
    data = read_user_bytes(path, kind, error)
    if data.startswith(BOM):
        data = data[len(BOM):]
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as e:
        raise error(str(path), "", f"not {encoding.upper()} text (byte {e.start})") from None


# -- writing -----------------------------------------------------------------------------------
def _write_error(target: str | Path, e: OSError) -> UserError:
    why = "permission denied" if isinstance(e, PermissionError) else e.strerror or e
    return UserError(f"{target}: cannot write: {why}")


def _real(target: str | Path) -> Path:
    """The file a write to ``target`` lands in (through symbolic links, as ``open`` would)."""
    return Path(os.path.realpath(target))


def _special(path: str | Path) -> bool:
    """Whether ``path`` exists and is not a regular file or a folder (a device, FIFO,
    terminal, ``/dev/stdout``)."""
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


def _temp_beside(real: Path) -> tuple[Path, int]:
    """A new, empty, hidden file in ``real``'s folder (same suffix, so that writers that pick
    a format by the name pick the right one), open for writing; with the mode of the file it
    replaces, if there is one."""
    stem = real.stem[:120]
    try:
        mode = stat.S_IMODE(os.stat(real).st_mode)
    except OSError:
        mode = None
    for _ in range(100):
        tmp = real.with_name(f".{stem}-{secrets.token_hex(4)}.tmp{real.suffix[:20]}")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o666)
        except FileExistsError:
            continue
        if mode is not None:
            with contextlib.suppress(OSError):
                os.fchmod(fd, mode)
        return tmp, fd
    raise FileExistsError(errno.EEXIST, "no free temporary name", str(real.parent))


def _sync_folder(folder: Path) -> None:
    with contextlib.suppress(OSError):  # not every file system can sync a folder
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def replacing(target: str | Path) -> Iterator[Path]:
    """A temporary path beside ``target`` to write the new file to (for writers that take a
    path); when the block ends it is fsync'd and renamed over ``target``. If the block
    raises, the temporary file is removed, ``target`` is left as it was, and an OSError
    becomes a one-line :class:`UserError`."""
    if _special(target):
        yield Path(target)  # /dev/null, a FIFO: nothing to keep, nothing to rename
        return
    real = _real(target)
    try:
        tmp, fd = _temp_beside(real)
        os.close(fd)
    except OSError as e:
        raise _write_error(target, e) from None
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY | os.O_CLOEXEC)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, real)
    except BaseException as e:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(e, OSError):
            raise _write_error(target, e) from None
        raise
    _sync_folder(real.parent)


def write_to_path(target: str | Path, write: Callable[[Path], object]) -> None:
    """``write(path)``, for a writer that opens the path itself (another package's, a
    library's), into a temporary file beside ``target`` that is renamed into place as
    :func:`replacing` does; a one-line error of the writer that names the temporary file
    names ``target`` instead."""
    with replacing(target) as tmp:
        try:
            write(tmp)
        except UserError as e:
            raise type(e)(str(e).replace(str(tmp), str(target))) from None


def write_via(target: str | Path, writer: Callable[[BinaryIO], object]) -> None:
    """Write ``target`` with ``writer(file)`` (a binary file object), atomically as
    :func:`write_bytes`. The writer writes to memory first: not every library reports a
    short write (numpy's ``tofile`` does not), this module's own loop does."""
    buf = io.BytesIO()
    writer(buf)
    write_bytes(target, buf.getvalue())


def write_bytes(target: str | Path, data: bytes) -> None:
    """Write ``data`` to ``target`` atomically (see the module)."""
    with replacing(target) as tmp:
        fd = os.open(tmp, os.O_WRONLY | os.O_TRUNC | os.O_CLOEXEC)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
        finally:
            os.close(fd)


def write_text(target: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``target`` atomically (see the module)."""
    write_bytes(target, text.encode("utf-8"))


def write_npy(target: str | Path, array: Any) -> None:
    """Save a numpy array to ``target`` (the .npy format, under exactly that name)."""
    import numpy as np

    write_via(target, lambda f: np.save(f, array))


def write_figure(fig: Any, target: str | Path, **savefig: Any) -> None:
    """Save a matplotlib figure to ``target`` (format from its suffix, PNG without one)."""
    fmt = savefig.pop("format", None) or (Path(target).suffix.lstrip(".").lower() or "png")
    write_via(target, lambda f: fig.savefig(f, format=fmt, **savefig))


def write_json(obj: Any, target: str) -> None:
    """Write one JSON object to ``target`` (``-``: stdout, nothing else goes there)."""
    text = json.dumps(obj, indent=2, allow_nan=False, default=_default) + "\n"
    if target == "-":
        write_stdout(text)
        return
    write_text(target, text)


def write_stdout(text: str) -> None:
    """``text`` on stdout, flushed; a stdout that cannot take it (a full disk, a closed
    pipe) is a one-line :class:`UserError` (exit 1 for a closed pipe: the reader left)."""
    try:
        sys.stdout.write(text)
        sys.stdout.flush()
    except BrokenPipeError:
        discard_stdout()
        raise ClosedStdout("stdout: the reader closed the pipe") from None
    except OSError as e:
        discard_stdout()
        raise UserError(f"stdout: cannot write: {e.strerror or e}") from None


class ClosedStdout(UserError):
    """Whoever read stdout went away (``| head``): the job ran, its output was not taken."""

    exit_status = 1


def discard_stdout() -> None:
    """Point stdout at /dev/null, so that what is still buffered for it (and the flush at
    exit) goes nowhere instead of failing again with a traceback."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


class Recording:
    """A log written while it is recorded: whole records go to ``TARGET.part`` (flushed to
    the operating system at least every ``flush_s`` seconds and every ``flush_bytes``
    bytes, so a killed process leaves a readable log up to about then, ending on a record
    boundary), and :meth:`close` renames it to ``TARGET``. A write that fails (disk full)
    keeps ``TARGET.part`` up to the last whole record, drops the rest of the recording and
    makes :meth:`close` raise a one-line :class:`UserError`; ``TARGET`` is never touched
    until the recording is complete. (A ``TARGET.part`` left by an earlier killed recording
    is overwritten.)"""

    def __init__(self, target: str | Path, flush_s: float = 0.2,
                 flush_bytes: int = 64 * 1024) -> None:
        self.target = str(target)
        real = Path(target) if _special(target) else _real(target)
        self._final = real
        self.part = real if _special(real) else real.with_name(real.name + ".part")
        self.flush_s, self.flush_bytes = flush_s, flush_bytes
        self._buf = bytearray()
        self._written = 0  # bytes on disk, all whole records
        self._last = time.monotonic()
        self.error: UserError | None = None
        try:
            self._fd: int | None = os.open(
                self.part, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_CLOEXEC, 0o666)
        except OSError as e:
            raise _write_error(target, e) from None

    def write(self, record: bytes) -> None:
        """Append one whole record (it is flushed whole or not at all)."""
        if self._fd is None or self.error is not None:
            return
        self._buf += record
        if len(self._buf) >= self.flush_bytes or time.monotonic() - self._last >= self.flush_s:
            self.flush()

    def flush(self) -> None:
        """Hand what is buffered to the operating system."""
        self._last = time.monotonic()
        if self._fd is None or not self._buf or self.error is not None:
            return
        view = memoryview(self._buf)
        done = 0
        try:
            while done < len(view):
                done += os.write(self._fd, view[done:])
        except OSError as e:
            with contextlib.suppress(OSError):  # cut a half-written record off
                os.ftruncate(self._fd, self._written)
            self.error = UserError(f"{self.target}: cannot write: {e.strerror or e}; the log "
                                   f"up to then is in {self.part}")
        else:
            self._written += done
        finally:
            view.release()
            self._buf.clear()

    def close(self) -> Path:
        """Flush, sync and rename the recording into place; the final path."""
        if self._fd is None:
            if self.error is not None:
                raise self.error
            return self._final
        self.flush()
        fd, self._fd = self._fd, None
        try:
            if self.error is None and self.part != self._final:
                os.fsync(fd)
        except OSError as e:
            self.error = _write_error(self.target, e)
        finally:
            os.close(fd)
        if self.error is not None:
            raise self.error
        if self.part != self._final:
            try:
                os.replace(self.part, self._final)
            except OSError as e:
                raise _write_error(self.target, e) from None
            _sync_folder(self._final.parent)
        return self._final

    def __enter__(self) -> Recording:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# -- output paths --------------------------------------------------------------------------
def output_path(target: str | Path) -> Path:
    """Check, before the long work starts, that an output file can be written: its folder
    exists and this user may create files in it, and it is not a directory; a one-line
    :class:`UserError` otherwise."""
    path = Path(target)
    real = _real(target)
    try:
        st = os.stat(target)  # through links: /dev/stdout is whatever stdout is
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise _folder_error(target, real.parent, e) from None
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise UserError(f"{target}: is a directory")
        if not stat.S_ISREG(st.st_mode):  # /dev/null, a FIFO: written straight through
            if not _may_write(path):
                raise UserError(f"{target}: cannot write: permission denied")
            return path
        if not _may_write(real):  # replacing it would defeat its protection
            raise UserError(f"{target}: cannot write: the file is read-only")
    folder = real.parent
    try:
        fst = os.stat(folder)
    except OSError as e:
        raise _folder_error(target, folder, e) from None
    if not stat.S_ISDIR(fst.st_mode):
        raise UserError(f"{target}: {str(folder)!r} is not a folder")
    try:  # what counts is whether a file can be made there (permissions, read-only mounts)
        tmp, fd = _temp_beside(real)
    except OSError as e:
        why = "permission denied" if isinstance(e, PermissionError) else e.strerror or e
        raise UserError(f"{target}: cannot create files in folder {str(folder)!r}: {why}") \
            from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(tmp)
    return path


def _may_write(path: Path) -> bool:
    """Whether this process (its effective user, as the kernel checks) may write ``path``."""
    return os.access(path, os.W_OK, effective_ids=os.access in os.supports_effective_ids)


def _folder_error(target: str | Path, folder: Path, e: OSError) -> UserError:
    if isinstance(e, FileNotFoundError):
        return UserError(f"{target}: folder {str(folder)!r} does not exist")
    if isinstance(e, NotADirectoryError):
        return UserError(f"{target}: a part of {str(folder)!r} is not a folder")
    if isinstance(e, PermissionError):
        return UserError(f"{target}: cannot enter folder {str(folder)!r}: permission denied")
    return UserError(f"{target}: {e.strerror or e}")


def _default(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
