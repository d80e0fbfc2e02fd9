"""Upload, download and clear missions, fences and rally points on a vehicle, by MAVSDK 4
(``mission_raw``, the native binding) or by our pymavlink mission-protocol client, and the
download-and-compare that proves what the vehicle stored.

``open_link(url, client)`` gives a link with ``upload(mission_type, items)``,
``download(mission_type)``, ``clear(mission_type)`` and ``close()``; URLs are pymavlink's
(``udpout:127.0.0.1:14540``, ``udpin:0.0.0.0:14540``, ``tcp:host:port``,
``/dev/ttyUSB0,57600``) and are translated for MAVSDK. An empty list is sent as a clear (MAVSDK
refuses to upload an empty list). Every failure is a :class:`flight.errors.LinkError` (exit 1).

A ``udpout`` link's socket is bound to the address that reaches the vehicle (the loopback for
a vehicle on this machine), never to every address: :mod:`flight.udp`, and for MAVSDK
:mod:`flight.mavsdk_bridge`. An upload the vehicle is still checking is sent again until the
vehicle gives its verdict (:func:`until_checked`).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from flight.errors import LinkError, MissionRejected, VerifyError
from flight.mission import (
    FENCE,
    MISSION,
    MISSION_TYPE_NAMES,
    RALLY,
    Mission,
    MissionItem,
    mission_differences,
)

CLIENTS = ("mavsdk", "pymavlink")
TYPES = (MISSION, FENCE, RALLY)  # the order QGroundControl uploads them in
DEFAULT_URL = "udpout:127.0.0.1:14540"
CANCEL_TIMEOUT_S = 5.0  # for MAVSDK to drop a transfer that ran out of time
CHECK_WAIT_S = 120.0  # how long an upload waits for the vehicle's check of a large mission


def mavsdk_url(url: str) -> str:
    """A pymavlink connection string as a MAVSDK connection URL."""
    if "://" in url:
        return url
    kind, _, rest = url.partition(":")
    if kind in ("udpout", "udpin", "tcpin"):
        return f"{kind}://{rest}"
    if kind == "udp":
        return f"udpin://{rest}"
    if kind == "tcp":
        return f"tcpout://{rest}"
    if url.startswith("/") or url.upper().startswith("COM"):
        dev, _, baud = url.partition(",")
        return f"serial://{dev}:{baud or 57600}"
    raise LinkError(f"cannot use {url!r}: expected udpout:HOST:PORT, udpin:HOST:PORT, "
                    "tcp:HOST:PORT or a serial device")


def until_checked(upload: Callable[[], None]) -> None:
    """``upload()`` again while the vehicle answers that the same list is still being checked
    (a large mission's check can outlast the time a client waits for the final ACK; the
    vehicle keeps checking and answers the next upload of that list with its verdict), for up
    to CHECK_WAIT_S; then the refusal stands."""
    from flight.mission_server import check_pending

    deadline = time.monotonic() + CHECK_WAIT_S
    while True:
        try:
            upload()
            return
        except MissionRejected as e:
            if not check_pending(e.reason) or time.monotonic() > deadline:
                raise


# -- pymavlink ---------------------------------------------------------------------------------
class PymavlinkLink:
    """Our own mission-protocol client (:class:`flight.mission_protocol.MissionClient`)."""

    name = "pymavlink"

    def __init__(self, url: str, *, timeout_s: float = 10.0) -> None:
        from flight.mission_protocol import MissionClient, connect

        self.url = url
        self.conn, target = connect(url, timeout_s=timeout_s)
        self.client = MissionClient(self.conn, target)

    def upload(self, mission_type: int, items: tuple[MissionItem, ...]) -> None:
        if items:
            until_checked(lambda: self.client.upload(items, mission_type))
        else:
            self.client.clear(mission_type)

    def download(self, mission_type: int) -> tuple[MissionItem, ...]:
        return self.client.download(mission_type)

    def clear(self, mission_type: int) -> None:
        self.client.clear(mission_type)

    def close(self) -> None:
        self.conn.close()


# -- MAVSDK ------------------------------------------------------------------------------------
def to_raw(it: MissionItem):
    """A MAVSDK ``mission_raw.MissionItem`` (MISSION_ITEM_INT, field for field)."""
    from mavsdk.asyncio.plugins.mission_raw import MissionItem as RawItem

    return RawItem(seq=it.seq, frame=it.frame, command=it.command, current=it.current,
                   autocontinue=it.autocontinue, param1=it.param1, param2=it.param2,
                   param3=it.param3, param4=it.param4, x=it.x, y=it.y, z=it.z,
                   mission_type=it.mission_type)


def from_raw(r, mission_type: int | None = None) -> MissionItem:
    """Our item from a MAVSDK ``mission_raw.MissionItem``."""
    return MissionItem(int(r.seq), int(r.frame), int(r.command), int(r.current),
                       int(r.autocontinue), float(r.param1), float(r.param2), float(r.param3),
                       float(r.param4), int(r.x), int(r.y), float(r.z),
                       int(r.mission_type if mission_type is None else mission_type))


async def mavsdk_connect(url: str, timeout_s: float = 10.0):
    """``(Mavsdk, System, bridge)`` for the first autopilot on ``url`` (a pymavlink or MAVSDK
    URL). A ``udpout`` URL goes through a :class:`flight.mavsdk_bridge.RawUdpBridge` (MAVSDK's
    own socket would listen on every address), returned to be closed before MAVSDK; None
    otherwise."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk

    from flight.mavsdk_bridge import RawUdpBridge

    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    ids = (config.system_id, config.component_id)
    mav = Mavsdk(config)
    target, bridge = mavsdk_url(url), None
    try:
        if target.startswith("udpout://"):
            host, _, port = target[len("udpout://"):].rpartition(":")
            await mav.add_any_connection("raw://")
            bridge = RawUdpBridge(mav._mavsdk, host, _port(port), ids)  # (raw bytes: sync API)
        else:
            await mav.add_any_connection(target)
    except Exception as e:  # MavsdkConnectionError, OSError and friends
        mav.destroy()
        raise LinkError(f"MAVSDK cannot open {url}: {e}") from None
    system = await mav.first_autopilot(timeout_s=timeout_s)
    if system is None:
        if bridge is not None:
            bridge.close()
        mav.destroy()
        raise LinkError(f"no vehicle heartbeat on {url} within {timeout_s:g} s (MAVSDK)")
    return mav, system, bridge


def _port(text: str) -> int:
    if not text.isdigit():
        raise OSError(f"port {text!r} is not a number")
    return int(text)


class MavsdkLink:
    """MAVSDK 4's ``mission_raw`` plugin, driven from its own event loop."""

    name = "mavsdk"
    REJECTIONS = {"TOO_MANY_MISSION_ITEMS", "INVALID_ARGUMENT", "UNSUPPORTED", "DENIED",
                  "INVALID_SEQUENCE", "TRANSFER_CANCELLED", "ERROR", "CURRENT_INVALID",
                  "MISSION_TYPE_NOT_CONSISTENT"}

    def __init__(self, url: str, *, timeout_s: float = 10.0, op_timeout_s: float = 60.0) -> None:
        self.url = url
        self.op_timeout_s = op_timeout_s
        self.loop = asyncio.new_event_loop()
        self.texts: list[str] = []
        try:
            self.mav, self.system, self.bridge = self._run(mavsdk_connect(url, timeout_s),
                                                           timeout_s + 5)
        except BaseException:
            self._close_loop()
            raise
        self._run(self._start())

    def _run(self, coro, timeout: float | None = None, cancel=None):
        try:
            return self.loop.run_until_complete(
                asyncio.wait_for(coro, timeout or self.op_timeout_s))
        except TimeoutError:
            if cancel is not None:
                self._cancel(cancel)
            raise LinkError(f"MAVSDK did not finish within {timeout or self.op_timeout_s:g} s "
                            f"on {self.url}") from None

    def _cancel(self, cancel) -> None:
        """Make MAVSDK drop a transfer that ran out of time. Abandoning the await is not
        enough: MAVSDK's blocking call goes on in the loop's executor, every later transfer is
        BUSY, and closing the link waits for that call forever."""
        with contextlib.suppress(Exception):  # best effort: the timeout is what is reported
            self.loop.run_until_complete(asyncio.wait_for(cancel(), CANCEL_TIMEOUT_S))

    async def _start(self) -> None:
        from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
        from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

        self.raw = MissionRawAsync(self.system)
        self._telemetry = TelemetryAsync(self.system)
        self._texts_task = asyncio.ensure_future(self._collect_texts())

    async def _collect_texts(self) -> None:
        async for t in self._telemetry.subscribe_status_text():
            self.texts.append(t.text)

    async def _call(self, what: str, fn, *args):
        from mavsdk.asyncio.plugins.mission_raw import MissionRawError

        self.texts.clear()
        try:
            return await fn(*args)
        except MissionRawError as e:
            await asyncio.sleep(0.05)  # let a STATUSTEXT sent with the ACK arrive
            name = e.result.name
            reason = self.texts[-1] if self.texts else ""
            msg = f"{what} failed: MAVSDK {name}" + (f": {reason}" if reason else "")
            if name in self.REJECTIONS:
                raise MissionRejected(msg, int(e.result), reason) from None
            raise LinkError(msg) from None

    def upload(self, mission_type: int, items: tuple[MissionItem, ...]) -> None:
        if not items:
            self.clear(mission_type)
            return
        fn = {MISSION: self.raw.upload_mission, FENCE: self.raw.upload_geofence,
              RALLY: self.raw.upload_rally_points}[mission_type]
        raw = [to_raw(it) for it in items]
        until_checked(lambda: self._run(
            self._call(f"{MISSION_TYPE_NAMES[mission_type]} upload", fn, raw),
            cancel=self.raw.cancel_mission_upload))

    def download(self, mission_type: int) -> tuple[MissionItem, ...]:
        fn = {MISSION: self.raw.download_mission, FENCE: self.raw.download_geofence,
              RALLY: self.raw.download_rallypoints}[mission_type]
        got = self._run(self._call(f"{MISSION_TYPE_NAMES[mission_type]} download", fn),
                        cancel=self.raw.cancel_mission_download)
        return tuple(from_raw(r) for r in got)

    def clear(self, mission_type: int) -> None:
        label = f"{MISSION_TYPE_NAMES[mission_type]} clear"
        if mission_type == MISSION:
            self._run(self._call(label, self.raw.clear_mission))
        elif mission_type == FENCE:
            from mavsdk.asyncio.plugins.geofence import GeofenceAsync

            self._run(self._call(label, GeofenceAsync(self.system).clear_geofence))
        else:
            self._run(self._clear_direct(mission_type, label))

    async def _clear_direct(self, mission_type: int, label: str) -> None:
        # mission_raw has no rally clear: send MISSION_CLEAR_ALL and wait for its MISSION_ACK
        from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync, MavlinkMessage

        from flight.mission_protocol import ACCEPTED, HANDSHAKE_TIMEOUT_S, RETRIES, result_text

        direct = MavlinkDirectAsync(self.system)
        sysid = await self.system.get_system_id()
        acks: asyncio.Queue = asyncio.Queue()

        async def listen() -> None:
            async for m in direct.subscribe_message("MISSION_ACK"):
                f = json.loads(m.fields_json)
                if f.get("mission_type") == mission_type:
                    await acks.put(f["type"])

        task = asyncio.ensure_future(listen())
        await asyncio.sleep(0)
        try:
            fields = json.dumps({"target_system": sysid, "target_component": 1,
                                 "mission_type": mission_type})
            for _ in range(RETRIES + 1):
                await direct.send_message(MavlinkMessage("MISSION_CLEAR_ALL", 0, 0, sysid, 1,
                                                         fields))
                try:
                    result = await asyncio.wait_for(acks.get(), HANDSHAKE_TIMEOUT_S)
                except TimeoutError:
                    continue
                if result != ACCEPTED:
                    raise MissionRejected(f"{label} rejected by the vehicle: "
                                          f"{result_text(result)}", result)
                return
            raise LinkError(f"{label}: no acknowledgement after {RETRIES} retries")
        finally:
            task.cancel()

    def import_qgc(self, path: str, home: tuple[float, float, float] = (0.0, 0.0, 0.0)
                   ) -> Mission:
        """MAVSDK's own reading of a ``.plan`` file (``import_qgroundcontrol_mission``)."""
        got = self._run(self._call(f"MAVSDK import of {path}",
                                   self.raw.import_qgroundcontrol_mission, str(path)))
        return Mission(home=home,
                       items=tuple(from_raw(r) for r in got.mission_items),
                       fence=tuple(from_raw(r) for r in got.geofence_items),
                       rally=tuple(from_raw(r) for r in got.rally_items))

    def close(self) -> None:
        try:
            task = getattr(self, "_texts_task", None)
            if task is not None:
                task.cancel()
                self.loop.run_until_complete(asyncio.gather(task, return_exceptions=True))
            if self.bridge is not None:
                self.bridge.close()
            self.mav.destroy()
        finally:
            self._close_loop()

    def _close_loop(self) -> None:
        self.loop.run_until_complete(self.loop.shutdown_default_executor())
        self.loop.close()


def open_link(url: str = DEFAULT_URL, client: str = "mavsdk", *, timeout_s: float = 10.0):
    """Connect to the vehicle on ``url`` with ``client`` (``mavsdk`` or ``pymavlink``)."""
    if client == "mavsdk":
        return MavsdkLink(url, timeout_s=timeout_s)
    if client == "pymavlink":
        return PymavlinkLink(url, timeout_s=timeout_s)
    raise LinkError(f"unknown client {client!r} (expected one of: {', '.join(CLIENTS)})")


# -- whole missions ----------------------------------------------------------------------------
@dataclass
class Transfer:
    """What an upload-and-verify did: timings (seconds per list) and the differences found."""

    client: str
    url: str
    upload_s: dict[str, float] = field(default_factory=dict)
    download_s: dict[str, float] = field(default_factory=dict)
    differences: list[str] = field(default_factory=list)
    downloaded: Mission | None = None

    @property
    def ok(self) -> bool:
        return not self.differences

    def to_json(self) -> dict:
        return {"client": self.client, "url": self.url, "verified": self.ok,
                **self.timings_json(), "differences": list(self.differences)}

    def timings_json(self) -> dict:
        """The seconds per list each way, rounded to the microsecond."""
        return {"upload_s": {k: round(v, 6) for k, v in self.upload_s.items()},
                "download_s": {k: round(v, 6) for k, v in self.download_s.items()}}


def upload_mission(link, mission: Mission, types: tuple[int, ...] = TYPES) -> dict[str, float]:
    """Upload the mission, fence and rally lists (an empty list clears the vehicle's);
    returns seconds per list."""
    times = {}
    for mt in types:
        t0 = time.perf_counter()
        link.upload(mt, mission.of_type(mt))
        times[MISSION_TYPE_NAMES[mt]] = time.perf_counter() - t0
    return times


def download_mission(link, home: tuple[float, float, float], types: tuple[int, ...] = TYPES
                     ) -> tuple[Mission, dict[str, float]]:
    """Download the vehicle's lists into a :class:`Mission` at ``home``; and seconds per list."""
    times, lists = {}, {}
    for mt in types:
        t0 = time.perf_counter()
        lists[mt] = link.download(mt)
        times[MISSION_TYPE_NAMES[mt]] = time.perf_counter() - t0
    return Mission(home=home, items=lists.get(MISSION, ()), fence=lists.get(FENCE, ()),
                   rally=lists.get(RALLY, ())), times


def verify(expected: Mission, actual: Mission, types: tuple[int, ...] = TYPES) -> list[str]:
    """Wire-level differences between what was uploaded and what came back; ``current`` is
    the vehicle's to report and is not compared."""
    return mission_differences(expected, actual, home=False, mission_types=types,
                               compare_current=False)


def transfer(link, mission: Mission, record: Transfer, types: tuple[int, ...] = TYPES
             ) -> Transfer:
    """Upload ``mission`` on an open ``link``, download it back and compare, into ``record``
    (its timings, differences and the copy downloaded); returns ``record``."""
    record.upload_s = upload_mission(link, mission, types)
    got, record.download_s = download_mission(link, mission.home, types)
    record.differences = verify(mission, got, types)
    record.downloaded = got
    return record


def upload_and_verify(mission: Mission, url: str = DEFAULT_URL, client: str = "mavsdk", *,
                      timeout_s: float = 10.0, types: tuple[int, ...] = TYPES) -> Transfer:
    """Upload ``mission``, download it back and compare. Raises :class:`LinkError` when the
    link fails or the vehicle rejects; a mismatch is reported in ``Transfer.differences``."""
    link = open_link(url, client, timeout_s=timeout_s)
    try:
        return transfer(link, mission, Transfer(client, url), types)
    finally:
        link.close()


def require_verified(t: Transfer) -> Transfer:
    """``t`` if the download matched; otherwise a :class:`VerifyError` naming the first
    differences."""
    if t.ok:
        return t
    more = f" (and {len(t.differences) - 3} more)" if len(t.differences) > 3 else ""
    raise VerifyError(f"the vehicle's copy differs from the upload: "
                      f"{'; '.join(t.differences[:3])}{more}")


def quiet_mavsdk_logs() -> list[str]:
    """Keep MAVSDK's C++ log lines off stderr (for the command line); returns the list its
    warnings and errors are collected in. Process-wide, like MAVSDK's logger."""
    from mavsdk.logging import LogLevel, log_subscribe

    kept: list[str] = []

    def handler(level, message, file, line) -> bool:
        if level >= LogLevel.WARN:
            kept.append(message)
        return True

    log_subscribe(handler)
    return kept
