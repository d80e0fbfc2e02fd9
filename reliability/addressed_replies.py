"""The ``replies`` class of the hostile-peer campaign: while one ground station (the *actor*)
asks the vehicle things, another (the *bystander*, behind other ids or the same ones) only
watches; then the bystander downloads the mission. An answer meant for the actor that
reaches the bystander is *invalid* (noted ``misaddressed``): it is what made a download take
a stale OPERATION_CANCELLED of an abandoned upload for its answer. Broadcasts (heartbeats,
telemetry) must still reach both; a bystander that no longer hears them, or whose download
fails, is a *lock-out* (invalid, noted ``lock-outs``).

Actor's acts: commands (accepted, denied, unknown, for another component), SET_MODE, a
mission download, an upload abandoned half way (the vehicle gives up and says
OPERATION_CANCELLED, to the actor), an upload cancelled, an upload with an item out of
sequence, a clear, an upload of more items than the vehicle holds, a request for an item
that does not exist."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from flight import mission as fm
from flight.mission_protocol import OPERATION_CANCELLED, item_msg, mav
from reliability.endpoint_target import base_mission, endpoint_scenario
from reliability.outcomes import Tally
from reliability.raw_gcs import RawGcs, wait_until
from sim.px4.endpoint import Endpoint

# what only the one who asked may receive
ANSWERS = ("COMMAND_ACK", "MISSION_ACK", "MISSION_COUNT", "MISSION_REQUEST_INT",
           "MISSION_REQUEST", "MISSION_ITEM_INT", "MISSION_ITEM", "AUTOPILOT_VERSION",
           "STATUSTEXT")


def _cmd(command: int, *params: float, component: int = 1):
    p = list(params) + [0.0] * (7 - len(params))
    return mav.MAVLink_command_long_message(1, component, command, 0, *p)


ACTS = {
    "command accepted": lambda items: [_cmd(mav.MAV_CMD_REQUEST_MESSAGE, 148.0)],
    # (PX4 arms without a mission, so the denied command is a takeoff while disarmed)
    "command denied (takeoff while disarmed)": lambda items: [_cmd(mav.MAV_CMD_NAV_TAKEOFF)],
    "unknown command": lambda items: [_cmd(31999)],
    "command for all components": lambda items: [_cmd(mav.MAV_CMD_REQUEST_MESSAGE, 148.0,
                                                      component=0)],
    "set mode": lambda items: [mav.MAVLink_set_mode_message(1, 1, 0)],
    "download": lambda items: [mav.MAVLink_mission_request_list_message(1, 1, 0)],
    "upload abandoned": lambda items: [mav.MAVLink_mission_count_message(1, 1, len(items), 0),
                                       item_msg(items[0], (1, 1))],
    "upload cancelled": lambda items: [
        mav.MAVLink_mission_count_message(1, 1, len(items), 0),
        mav.MAVLink_mission_ack_message(1, 1, OPERATION_CANCELLED, 0)],
    "item out of sequence": lambda items: [
        mav.MAVLink_mission_count_message(1, 1, len(items), 0), item_msg(items[2], (1, 1))],
    "clear": lambda items: [mav.MAVLink_mission_clear_all_message(1, 1, 0)],
    "too many items": lambda items: [mav.MAVLink_mission_count_message(1, 1, 60_000, 0)],
    "item that does not exist": lambda items: [
        mav.MAVLink_mission_request_int_message(1, 1, 999, 0)],
    "whole upload": lambda items: [mav.MAVLink_mission_count_message(1, 1, len(items), 0)]
    + [item_msg(it, (1, 1)) for it in items],
}
WITHOUT_MISSION = {"command denied (takeoff while disarmed)"}


@dataclass(frozen=True)
class Case:
    act: str
    same_ids: bool

    @property
    def label(self) -> str:
        return f"{self.act}, bystander {'with the same' if self.same_ids else 'with other'} ids"


def cases() -> list[Case]:
    return [Case(a, same) for a in ACTS for same in (False, True)]


def download(gcs: RawGcs, timeout: float = 10.0) -> list | None:
    """The bystander's download of the mission, message by message; None if it fails (or
    takes another station's answer for its own)."""
    gcs.send(mav.MAVLink_mission_request_list_message(1, 1, 0))
    count = gcs.wait(lambda m: m.get_type() in ("MISSION_COUNT", "MISSION_ACK"), timeout)
    if count is None or count.get_type() != "MISSION_COUNT":
        return None
    items = []
    for seq in range(count.count):
        gcs.send(mav.MAVLink_mission_request_int_message(1, 1, seq, 0))
        m = gcs.wait(lambda m: m.get_type() in ("MISSION_ITEM_INT", "MISSION_ACK"), timeout)
        if m is None or m.get_type() != "MISSION_ITEM_INT" or m.seq != seq:
            return None
        items.append(m)
    gcs.send(mav.MAVLink_mission_ack_message(1, 1, 0, 0))
    return items


class AddressedReplyRunner:
    def __init__(self, tally: Tally, folder: Path) -> None:
        self.tally = tally
        self.scn = endpoint_scenario()
        self.mission = base_mission(self.scn)

    def __call__(self, case: Case) -> None:
        t0 = time.perf_counter()
        with Endpoint(self.scn) as ep:
            server = ep.autopilot.server
            if case.act not in WITHOUT_MISSION:  # (armed, it would fly and say so to all)
                server.stored[fm.MISSION] = self.mission.items
            actor = RawGcs(ep.port, 250, 190)
            bystander = RawGcs(ep.port, *((250, 190) if case.same_ids else (251, 190)))
            try:
                ok = bystander.ping() and actor.ping()
                n_before = len(bystander.got)
                actor.send(*ACTS[case.act](self.mission.items))
                ok = actor.ping() and ok  # FIFO: everything before the ACK has arrived
                # an abandoned transfer: the vehicle's re-requests, then its give-up
                ended = wait_until(lambda: server.upload is None, 15.0) and actor.ping()
                bystander.poll()  # (loopback delivers at once: all sent to it is there)
                got = bystander.got[n_before:]
                downloaded = download(bystander)
                heard = wait_until(lambda: any(
                    m.get_type() == "HEARTBEAT" for m in bystander.poll()), 5.0)
            finally:
                actor.close()
                bystander.close()
            alive = ep.alive and ep.error is None
        seconds = time.perf_counter() - t0
        stray = [m.get_type() for m in got if m.get_type() in ANSWERS]
        label = case.label.encode()
        if not alive:
            self.tally.add("crash", f"{case.label}: the endpoint died", label, seconds)
        elif not (ok and ended):
            self.tally.add("hang", f"{case.label}: the endpoint stopped answering", label,
                           seconds)
        elif stray:
            self.tally.notes["misaddressed"] += len(stray)
            self.tally.add("invalid", f"{case.label}: the bystander got {stray[:5]}", label,
                           seconds)
        elif downloaded is None or not heard:
            self.tally.notes["lock-outs"] += 1
            self.tally.add("invalid", f"{case.label}: lock-out: the bystander's "
                           f"{'download failed' if downloaded is None else 'heartbeats stopped'}",
                           label, seconds)
        else:
            self.tally.add("clean", "", label, seconds)
