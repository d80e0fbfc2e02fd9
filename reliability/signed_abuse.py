"""The ``signing`` class of the hostile-peer campaign: frames an attacker can make against a
vehicle that requires MAVLink 2 signing (:mod:`sim.px4.signing`), sent to a running endpoint
while its real signed ground station (255/190, as the issue's) is served:

* ``forged``: signed with a wrong key, at a timestamp near the 48-bit end, now, a day ahead
  or zero, under the real station's ids or others, on every link id (0-255);
* ``replayed``: frames the real station sent, captured and sent again (once, or each ten
  times), and the same frames with their link id changed (the signature then fails);
* ``future``: correctly signed frames (the attacker has the key, or a clock that is wrong)
  dated 61 s, an hour, a day or to the 48-bit end ahead, on one or every link id;
* ``stale``: a correctly signed new stream dated two minutes behind;
* ``unsigned``: the same commands unsigned.

Afterwards no abusive frame may have been obeyed (*invalid*), and the real station, a new
signed station and a signed upload must still be served: one that is not is a *lock-out*
(counted as invalid, noted ``lock-outs``). A dead endpoint is a *crash*."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from flight import mission as fm
from flight.mission_protocol import MissionClient, connect, mav
from reliability.endpoint_target import base_mission, endpoint_scenario
from reliability.outcomes import Tally
from reliability.raw_gcs import RawGcs, pack_signed, read_all, taken
from sim.px4.endpoint import Endpoint
from sim.px4.signing import TICKS_PER_S, signing_timestamp

KEY = bytes(range(90, 122))
WRONG = bytes(32)
END = 2**48 - 1
IDS = {"the real station's": (255, 190), "another's": (250, 1), "the vehicle's": (1, 1)}


def _abusive_messages() -> list:
    """What an attacker wants obeyed: an upload started, the vehicle armed, a mission
    cleared, a message sent."""
    return [mav.MAVLink_mission_count_message(1, 1, 3, 0),
            mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1.0,
                                             0, 0, 0, 0, 0, 0),
            mav.MAVLink_mission_clear_all_message(1, 1, 0),
            mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, 148.0, 0,
                                             0, 0, 0, 0, 0)]


# timestamps, from the signing clock's ``now`` (10 us ticks since 2015)
STAMPS = {
    "2^48 - 10": lambda now: END - 9,
    "2^48 - 1": lambda now: END,
    "0": lambda now: 0,
    "now": lambda now: now,
    "61 s ahead": lambda now: now + 61 * TICKS_PER_S,
    "an hour ahead": lambda now: now + 3600 * TICKS_PER_S,
    "a day ahead": lambda now: now + 86_400 * TICKS_PER_S,
    "two minutes behind": lambda now: now - 120 * TICKS_PER_S,
}


@dataclass(frozen=True)
class Case:
    kind: str  # forged | replayed | future | stale | unsigned
    stamp: str = "now"  # a key of STAMPS; for replayed: once | ten times | another link id
    ids: str = "the real station's"  # a key of IDS
    every_link: bool = False  # the frames sent on each of the 256 link ids

    @property
    def label(self) -> str:
        links = ", every link id" if self.every_link else ""
        return f"{self.kind}: {self.stamp}{links}, ids {self.ids}"


def cases() -> list[Case]:
    out = [Case("forged", stamp, ids, True) for stamp in ("2^48 - 10", "now", "a day ahead",
                                                          "0") for ids in IDS]
    out += [Case("replayed", v) for v in ("once", "ten times", "another link id")]
    out += [Case("future", stamp, ids, every) for stamp in ("61 s ahead", "an hour ahead",
                                                            "a day ahead", "2^48 - 1")
            for every in (False, True) for ids in IDS if ids != "the vehicle's"]
    out += [Case("stale", "two minutes behind", ids) for ids in IDS]
    out += [Case("unsigned", "now", ids) for ids in IDS]
    return out


class SignedAbuseRunner:
    """One endpoint with signing per case (a fresh vehicle: no case sees another's state)."""

    def __init__(self, tally: Tally, folder: Path) -> None:
        self.tally = tally
        self.scn = endpoint_scenario()
        self.mission = base_mission(self.scn)

    def __call__(self, case: Case) -> None:
        t0 = time.perf_counter()
        with Endpoint(self.scn, signing_key=KEY) as ep:
            real = RawGcs(ep.port, 255, 190, key=KEY)
            try:
                served = real.ping()
                frames = self._frames(case, real)
                commands, before = ep.stats["commands"], taken(ep)
                real.send_frames(frames)
                read = read_all(ep, before, len(frames), 30.0)
                obeyed = ep.stats["commands"] - commands
                upload = ep.autopilot.server.upload
                armed = ep.autopilot.armed
                still = real.ping() and self._newcomer_served(ep) and self._signed_upload(ep)
            finally:
                real.close()
            alive = ep.alive and ep.error is None
        self.tally.notes["abusive frames"] += len(frames)
        seconds = time.perf_counter() - t0
        label = case.label.encode()
        if not alive:
            self.tally.add("crash", f"{case.label}: the endpoint died", label, seconds)
        elif not (served and read):
            self.tally.add("hang", f"{case.label}: the endpoint stopped reading", label, seconds)
        elif obeyed or upload is not None or armed:
            self.tally.add("invalid", f"{case.label}: obeyed ({obeyed} commands, upload "
                           f"{upload is not None}, armed {armed})", label, seconds)
        elif not still:
            self.tally.notes["lock-outs"] += 1
            self.tally.add("invalid", f"{case.label}: lock-out: the real station is no longer "
                           "served", label, seconds)
        else:
            self.tally.add("clean", "", label, seconds)

    def _frames(self, case: Case, real: RawGcs) -> list[bytes]:
        msgs = _abusive_messages()
        ids = IDS[case.ids]
        if case.kind == "unsigned":
            packer = mav.MAVLink(None, *ids)
            return [bytes(m.pack(packer)) for m in msgs]
        if case.kind == "replayed":
            captured = [real.frame(mav.MAVLink_command_long_message(
                1, 1, mav.MAV_CMD_REQUEST_MESSAGE, 0, 148.0, 0, 0, 0, 0, 0, 0))]
            real.send_frames(captured)  # the original, obeyed
            if real.wait(lambda m: m.get_type() == "COMMAND_ACK") is None:
                return captured
            if case.stamp == "another link id":
                return [bytes(f[:-13]) + bytes([(f[-13] + 1) % 256]) + bytes(f[-12:])
                        for f in captured]
            return captured * (10 if case.stamp == "ten times" else 1)
        key = WRONG if case.kind == "forged" else KEY
        stamp = STAMPS[case.stamp](signing_timestamp())
        links = range(256) if case.every_link else (0,)
        return [pack_signed(m, key, stamp, ids, link) for link in links for m in msgs]

    @staticmethod
    def _newcomer_served(ep: Endpoint) -> bool:
        """A station the vehicle never heard, signed with the key, on link id 7."""
        gcs = RawGcs(ep.port, 245, 190, key=KEY, link_id=7)
        try:
            return gcs.ping()
        finally:
            gcs.close()

    def _signed_upload(self, ep: Endpoint) -> bool:
        """The real station uploads the mission over pymavlink (a new connection, signed)."""
        conn, target = connect(ep.url, timeout_s=10)
        try:
            conn.setup_signing(KEY, sign_outgoing=True)
            MissionClient(conn, target).upload(self.mission.items)
        except Exception:  # noqa: BLE001 (a refused or timed-out upload: a lock-out)
            return False
        finally:
            conn.close()
        stored = ep.autopilot.server.items(fm.MISSION)
        return len(stored) == len(self.mission.items)
