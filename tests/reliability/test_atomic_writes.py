"""Issue 15, point 9: a write never destroys the old file. ``uavtp plan --plan OUT`` killed
mid-write (kill -9, or dead at the file size limit) leaves OUT as it was; a write that fails
mid-way (file size limit, a full disk) is one line and leaves OUT as it was, with no
temporary file behind; a log being recorded is readable up to a kill. And no product code
writes a file but through :mod:`planner.files`."""

from __future__ import annotations

import json
import os
import re
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from planner import files
from planner.errors import UserError
from reliability.forked import run_forked
from reliability.write_faults import tmpfs_possible
from uavtp.cli import main

ROOT = Path(__file__).resolve().parents[2]
SCN = str(ROOT / "missions" / "paper_grid_30.toml")
OLD = b"the previous file, 7 kB of plan in the report\n" * 150
OUTPUTS = {"--plan": ".plan", "--wpl": ".waypoints", "--json": ".json", "--plot": ".png"}


def plan_args(option: str, out: Path) -> list[str]:
    return ["plan", SCN, "-a", "astar", "-q", option, str(out)]


@pytest.fixture(scope="module")
def new(tmp_path_factory) -> dict[str, bytes]:
    """What each output of the plan is when it is written whole (and every module the
    command needs, imported before the children fork)."""
    d = tmp_path_factory.mktemp("whole")
    out = {}
    for option, suffix in OUTPUTS.items():
        assert main(plan_args(option, d / f"p{suffix}")) == 0
        out[option] = (d / f"p{suffix}").read_bytes()
    return out


def others(folder: Path, keep: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p != keep)


@pytest.mark.parametrize("option", list(OUTPUTS))
@pytest.mark.parametrize("where", ["first byte", "second byte", "half way", "near the end"])
def test_a_writer_killed_mid_write_leaves_the_old_file(tmp_path, new, option, where):
    # was: the file opened with truncation and written in place: killed at byte K, OUT held
    # K bytes of the new file and nothing of the old
    size = len(new[option])  # the JSON's timings make it a few bytes longer or shorter
    at = {"first byte": 0, "second byte": 1, "half way": size // 2,
          "near the end": size - 200}
    out = tmp_path / f"out{OUTPUTS[option]}"
    out.write_bytes(OLD)
    child = run_forked(lambda: main(plan_args(option, out)), fsize=at[where],
                       kill_at_fsize=True, timeout=120)
    assert (child.status, child.signum) == ("signal", signal.SIGXFSZ), child
    assert out.read_bytes() == OLD


@pytest.mark.parametrize("option", ["--plan", "--json"])
def test_kill_9_while_plan_writes_leaves_the_old_file(tmp_path, option):
    # the real thing: a separate `uavtp plan` killed with SIGKILL the moment anything in
    # the output's folder changes (the temporary file appearing, or OUT itself). A poller
    # descheduled on a loaded machine can first see the change after the write is whole:
    # then OUT is the whole new file (never a part of it) and the kill is tried again.
    caught = 0
    for attempt in range(8):
        out = tmp_path / f"out{attempt}{OUTPUTS[option]}"
        out.write_bytes(OLD)
        before = (set(os.listdir(tmp_path)), out.stat().st_mtime_ns, out.stat().st_size)
        p = subprocess.Popen([sys.executable, "-m", "uavtp", *plan_args(option, out)],
                             cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 120
        try:
            while p.poll() is None and time.monotonic() < deadline:
                st = out.stat()
                if (set(os.listdir(tmp_path)), st.st_mtime_ns, st.st_size) != before:
                    p.kill()
                    break
                time.sleep(0.0002)
        finally:
            p.kill()
            p.wait(timeout=30)
        assert p.returncode in (-signal.SIGKILL, 0)  # killed, or finished before the kill
        got = out.read_bytes()
        if got == OLD and p.returncode == -signal.SIGKILL:
            caught += 1
            break
        json.loads(got)  # the whole new file (a .plan is JSON too): never a part of it
    assert caught == 1  # at least one kill landed while the file was being written


@pytest.mark.parametrize("option", list(OUTPUTS))
def test_a_write_that_fails_half_way_is_one_line_and_keeps_the_old_file(tmp_path, new, option):
    # was: half a JSON (plan, WPL, PNG) file in place of the old one
    out = tmp_path / f"out{OUTPUTS[option]}"
    out.write_bytes(OLD)
    child = run_forked(lambda: main(plan_args(option, out)), fsize=len(new[option]) // 2,
                       timeout=120)
    assert child.status == "returned" and child.value == 2, child
    assert child.stderr == f"uavtp plan: {out}: cannot write: File too large\n"
    assert out.read_bytes() == OLD
    assert others(tmp_path, out) == []  # the temporary file went with the failure


@pytest.mark.skipif(not tmpfs_possible(), reason="filling a disk needs a tmpfs of our own: "
                    "only root can mount one")
def test_a_full_disk_is_one_line_and_keeps_the_old_file(tmp_path, new):
    disk = tmp_path / "disk"
    disk.mkdir()
    assert subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(disk)]
                          ).returncode == 0
    try:
        out = disk / "out.json"
        out.write_bytes(OLD)
        free = os.statvfs(disk).f_bavail * os.statvfs(disk).f_frsize
        (disk / "filler").write_bytes(b"\0" * free)  # not a byte left
        rc = run_forked(lambda: main(plan_args("--json", out)), timeout=120)
        assert rc.status == "returned" and rc.value == 2, rc
        assert rc.stderr == f"uavtp plan: {out}: cannot write: No space left on device\n"
        assert out.read_bytes() == OLD and others(disk, out) == ["filler"]
    finally:
        subprocess.run(["umount", str(disk)])


def test_a_recording_killed_mid_way_is_readable_up_to_the_kill(tmp_path):
    out = tmp_path / "flight.tlog"
    out.write_bytes(OLD)
    records = [n.to_bytes(4, "big") * 8 for n in range(20_000)]

    def record() -> None:
        rec = files.Recording(out, flush_s=0.0, flush_bytes=1024)
        for n, r in enumerate(records):
            rec.write(r)
            if n == 15_000:
                os.kill(os.getpid(), signal.SIGKILL)
        rec.close()

    child = run_forked(record)
    assert child.signum == signal.SIGKILL
    assert out.read_bytes() == OLD  # the previous log is untouched
    part = (tmp_path / "flight.tlog.part").read_bytes()
    assert len(part) % 32 == 0 and len(part) >= 32 * 14_000  # whole records, flushed as it went
    assert part == b"".join(records)[:len(part)]


def test_a_recording_appears_whole_when_closed(tmp_path):
    out = tmp_path / "flight.tlog"
    with files.Recording(out) as rec:
        for n in range(1000):
            rec.write(bytes([n % 256]) * 40)
        assert not out.exists()
    assert out.stat().st_size == 40_000 and others(tmp_path, out) == []


def test_a_recording_on_a_full_disk_keeps_whole_records_and_says_so(tmp_path):
    out = tmp_path / "flight.tlog"

    def record() -> None:
        rec = files.Recording(out, flush_bytes=100)
        for _ in range(1000):
            rec.write(b"r" * 30)
        rec.close()

    child = run_forked(record, fsize=2000)
    assert child.status == "user_error"
    assert child.detail == (f"{out}: cannot write: File too large; the log up to then is in "
                            f"{out}.part")
    assert not out.exists() and (tmp_path / "flight.tlog.part").stat().st_size % 30 == 0


def test_special_files_are_written_through_and_links_followed(tmp_path, capsys):
    plan = str(ROOT / "tests" / "data" / "qgc" / "simple_square.plan")
    assert main(["check", plan, "--json", "/dev/null"]) == 0
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)  # not replaced by a regular file
    real = tmp_path / "real.json"
    real.write_text("old")
    real.chmod(0o600)
    link = tmp_path / "link.json"
    link.symlink_to(real)
    assert main(["check", plan, "--json", str(link)]) == 0
    assert link.is_symlink() and real.read_text().startswith("{")
    assert stat.S_IMODE(real.stat().st_mode) == 0o600  # the file keeps its permissions


def test_output_path_refuses_before_the_work(tmp_path):
    (tmp_path / "afile").write_text("x")
    for target, why in ((tmp_path, "is a directory"),
                        (tmp_path / "no" / "x.json", "does not exist"),
                        (tmp_path / "afile" / "x.json", "is not a folder")):
        with pytest.raises(UserError, match=why):
            files.output_path(target)


# product code writes files only through planner.files: these two writers of sim/ (being
# rewritten on another branch) are called only through files.write_to_path (uavtp fly), which
# gives them a temporary file beside the target to write
RAW_WRITE = re.compile(r"""open\([^)]*['"](w|wb|a)['"]|\.write_text\(|\.write_bytes\(|"""
                       r"""np\.save\(|savefig\(""")


def test_product_code_writes_only_through_planner_files():
    bad = []
    for path in sorted(ROOT.glob("*/**/*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel.split("/")[0] in ("tests", "bench", ".venv", ".ci-venv") or \
                rel == "planner/files.py":
            continue
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if RAW_WRITE.search(line):
                bad.append(f"{rel}:{n}: {line.strip()}")
    assert bad == []


def _records(data: bytes) -> list[int]:
    """The message ids of a tlog's records (8-byte stamp + MAVLink 2 frame); the data must end
    on a record boundary."""
    ids, off = [], 0
    while off < len(data):
        assert data[off + 8] == 0xFD, f"not a MAVLink 2 frame at byte {off + 8}"
        length = 12 + data[off + 9] + (13 if data[off + 10] & 1 else 0)
        ids.append(int.from_bytes(data[off + 15:off + 18], "little"))
        off += 8 + length
    assert off == len(data), "the log ends inside a record"
    return ids


def test_a_served_vehicle_killed_mid_flight_leaves_its_log_up_to_the_kill(tmp_path):
    # was: the tlog opened in place (the previous one gone at once) and written through an
    # 8 kB buffer: after kill -9 it held what the buffer had let out, cut mid-record
    from flight.mission_protocol import connect, mav

    out = tmp_path / "serve.tlog"
    out.write_bytes(OLD)
    part = tmp_path / "serve.tlog.part"
    proc = subprocess.Popen([sys.executable, "-m", "uavtp", "serve", SCN, "--listen",
                             "udpin:127.0.0.1:0", "--tlog", str(out)], stderr=subprocess.PIPE,
                            stdout=subprocess.DEVNULL, text=True, cwd=ROOT)
    try:
        banner = proc.stderr.readline()
        url = banner.split("connect with ")[1].split(" (MAVSDK: ")[0]
        conn, _ = connect(url, timeout_s=30)
        try:
            conn.mav.command_long_send(1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, 148.0,
                                       *[0.0] * 6)
            assert conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=30) is not None
        finally:
            conn.close()
        deadline = time.monotonic() + 60  # a hang guard: the log is flushed every 0.2 s
        while time.monotonic() < deadline:
            data = part.read_bytes() if part.exists() else b""
            if len(data) > 2000 and mav.MAVLINK_MSG_ID_COMMAND_LONG in _records(data):
                break
            time.sleep(0.05)
        proc.kill()
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert out.read_bytes() == OLD  # the previous log is untouched
    ids = _records(part.read_bytes())  # whole records only
    assert mav.MAVLINK_MSG_ID_COMMAND_LONG in ids and mav.MAVLINK_MSG_ID_HEARTBEAT in ids
