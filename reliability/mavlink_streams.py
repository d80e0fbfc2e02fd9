"""The MAVLink streams of the fuzzing campaign's ``mavlink`` targets, each a list of
datagrams: random bytes, valid frames of any message with random fields, frames of the
messages the endpoint handles with hostile fields, truncated and bit-flipped frames,
MAVLink 1 frames, commands that fly the vehicle with hostile parameters, and whole uploads
of mutated missions."""

from __future__ import annotations

import math
from dataclasses import replace

from hypothesis import strategies as st

from flight import mission as fm
from flight.mission_protocol import item_msg, mav
from reliability.mutations import INT32

_INT_RANGES = {"uint8_t": (0, 255), "int8_t": (-128, 127), "uint16_t": (0, 65535),
               "int16_t": (-32768, 32767), "uint32_t": (0, 2**32 - 1),
               "int32_t": (-INT32, INT32 - 1), "uint64_t": (0, 2**64 - 1),
               "int64_t": (-2**63, 2**63 - 1)}
HANDLED = ["MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_INT",
           "MISSION_REQUEST", "MISSION_REQUEST_LIST", "MISSION_CLEAR_ALL", "MISSION_ACK",
           "MISSION_SET_CURRENT", "COMMAND_LONG", "COMMAND_INT", "SET_MODE", "HEARTBEAT",
           "PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"]
COMMANDS = [400, 176, 22, 21, 20, 178, 192, 512, 511, 300, 224, 17, 16, 246, 520, 0, 65535]
FIELD_FLOATS = st.one_of(st.sampled_from([0.0, 1.0, -1.0, 4.0, 21196.0, math.nan, math.inf,
                                          -math.inf, 3.4e38, 1e-45, 47.397742, 8.545594]),
                         st.floats(width=32))


def _class(name: str):
    return getattr(mav, f"MAVLink_{name.lower()}_message")


def _field(draw, ftype: str, length: int, name: str):
    def one():
        if ftype == "char":
            return draw(st.binary(max_size=max(1, length)))
        if ftype in ("float", "double"):
            return draw(FIELD_FLOATS)
        lo, hi = _INT_RANGES[ftype]
        if name in ("target_system", "target_component"):
            return draw(st.sampled_from([1, 1, 1, 0, 2, 255]))
        if name == "command":
            return draw(st.one_of(st.sampled_from(COMMANDS), st.integers(lo, hi)))
        if name == "mission_type":
            return draw(st.sampled_from([0, 0, 1, 2, 3, 255]))
        if name in ("seq", "count"):
            return draw(st.one_of(st.integers(0, 12), st.integers(lo, hi)))
        return draw(st.one_of(st.integers(lo, hi), st.sampled_from([lo, hi, 0, 1])))
    if ftype == "char":
        return one()
    return [one() for _ in range(length)] if length else one()


@st.composite
def random_message(draw, names: list[str] | None = None):
    """A message of any type (or of ``names``) with random field values."""
    if names:
        cls = _class(draw(st.sampled_from(names)))
    else:
        cls = draw(st.sampled_from(sorted(mav.mavlink_map.values(), key=lambda c: c.id)))
    args = [_field(draw, t, n, f) for f, t, n in zip(cls.fieldnames, cls.fieldtypes,
                                                      cls.array_lengths, strict=True)]
    return cls(*args)


def _item_field(draw, it: fm.MissionItem) -> fm.MissionItem:
    name = draw(st.sampled_from(["frame", "command", "x", "y", "z", "param1", "param2",
                                 "param3", "param4", "current", "autocontinue", "seq"]))
    if name in ("x", "y"):
        v = draw(st.one_of(st.integers(-INT32, INT32 - 1), st.sampled_from(
            [0, 900_000_001, -900_000_001, getattr(it, name) + 1000, getattr(it, name) - 1])))
    elif name in ("z", "param1", "param2", "param3", "param4"):
        v = draw(FIELD_FLOATS)
    elif name == "frame":
        v = draw(st.sampled_from([0, 1, 2, 3, 4, 5, 6, 10, 11, 255]))
    elif name == "command":
        v = draw(st.sampled_from([16, 17, 20, 21, 22, 31, 178, 5001, 5003, 5100, 0, 65535]))
    elif name == "seq":
        v = draw(st.integers(0, 65535))
    else:
        v = draw(st.integers(0, 255))
    return replace(it, **{name: v})


@st.composite
def upload_session(draw, base: tuple[fm.MissionItem, ...]):
    """MISSION_COUNT then the items of a mutated copy of ``base``: what a ground station
    uploading a wrong mission sends (sometimes with the count or the order wrong too)."""
    items = list(base)
    for _ in range(draw(st.integers(0, 3))):
        k = draw(st.integers(0, len(items) - 1))
        items[k] = _item_field(draw, items[k])
    mt = draw(st.sampled_from([0, 0, 0, 1, 2]))
    items = [replace(it, mission_type=mt) for it in items]
    count = len(items)
    if draw(st.integers(0, 9)) == 0:
        count = draw(st.integers(0, 12))
    msgs = [mav.MAVLink_mission_count_message(1, 1, count, mt)]
    msgs += [item_msg(it, (1, 1)) for it in items]
    if draw(st.integers(0, 9)) == 0 and len(msgs) > 2:
        i, j = draw(st.integers(1, len(msgs) - 1)), draw(st.integers(1, len(msgs) - 1))
        msgs[i], msgs[j] = msgs[j], msgs[i]
    return msgs


# what a ground station sends to fly: (command, params) with the usual values
FLYING = [(400, (1.0,)), (400, (0.0,)), (400, (0.0, 21196.0)), (176, (1.0, 4.0, 4.0)),
          (176, (1.0, 4.0, 3.0)), (176, (1.0, 4.0, 5.0)), (176, (1.0, 4.0, 6.0)),
          (176, (1.0, 4.0, 2.0)), (22, (0.0, 0.0, 0.0, math.nan, math.nan, math.nan, 520.0)),
          (21, ()), (20, ()), (300, (0.0, 0.0)), (300, (3.0, 0.0)), (178, (1.0, 6.0, -1.0)),
          (224, (2.0,)), (192, (-1.0, 1.0, 0.0, math.nan, 47.3986, 8.5470, 510.0)),
          (192, (-1.0, 1.0, 0.0, math.nan, 47.5, 9.0, 510.0))]


@st.composite
def flying(draw):
    """A COMMAND_LONG that flies the vehicle (arm, modes, takeoff, land, RTL, reposition,
    speed, start, jump), with up to two parameters made hostile."""
    command, params = draw(st.sampled_from(FLYING))
    p = list(params) + [0.0] * (7 - len(params))
    for _ in range(draw(st.integers(0, 2))):
        p[draw(st.integers(0, 6))] = draw(FIELD_FLOATS)
    return mav.MAVLink_command_long_message(1, 1, command, 0, *p)


@st.composite
def stream(draw, base: tuple[fm.MissionItem, ...]):
    """A list of datagrams."""
    packers = [mav.MAVLink(None, s, c) for s, c in ((255, 190), (254, 190), (1, 1))]
    out: list[bytes] = []
    for _ in range(draw(st.integers(1, 8))):
        kind = draw(st.sampled_from(["garbage", "any", "handled", "handled", "handled",
                                     "upload", "upload", "fly", "fly", "truncated",
                                     "flipped", "v1"]))
        p = packers[draw(st.sampled_from([0, 0, 0, 1, 2]))]
        if kind == "garbage":
            junk = draw(st.binary(max_size=300))
            out.append(draw(st.sampled_from([b"", b"\xfd", b"\xfe"])) + junk)
            continue
        if kind == "upload":
            out += [m.pack(packers[0]) for m in draw(upload_session(base))]
            continue
        if kind == "fly":
            out.append(draw(flying()).pack(p))
            continue
        msg = draw(random_message(None if kind == "any" else HANDLED))
        try:
            frame = msg.pack(p, force_mavlink1=kind == "v1")
        except Exception:  # noqa: BLE001 (a value pymavlink cannot pack: the generator's fault)
            continue
        if kind == "truncated":
            frame = frame[:draw(st.integers(0, max(0, len(frame) - 1)))]
        elif kind == "flipped" and frame:
            b = bytearray(frame)
            i = draw(st.integers(0, len(b) - 1))
            b[i] ^= 1 << draw(st.integers(0, 7))
            frame = bytes(b)
        out.append(frame)
    return out
