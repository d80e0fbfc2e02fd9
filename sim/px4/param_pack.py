"""The packed parameter file PX4 serves over MAVLink FTP as ``@PARAM/param.pck`` (ArduPilot's
``AP_Filesystem_Param`` format, which PX4's ``mavlink_ftp_param`` writes and reads), built and
parsed without I/O.

* Header: uint16 magic (:data:`MAGIC`, or :data:`MAGIC_DEFAULTS` when defaults are
  included), uint16 entries in the file, uint16 a download's total parameter count (an
  upload's byte length).
* Entry: a byte of type (low nibble: 1 int8, 2 int16, 3 int32, 4 float) and flags (bit 4: a
  default follows), a byte of common-prefix length (low nibble: bytes shared with the
  previous entry's name) and name length - 1 (high nibble), the rest of the name, the value
  (little-endian), and the default when flagged (only when it differs from the value).
* Zero bytes before an entry are padding, so that its value and default never straddle a
  read block of ``block`` bytes (an FTP read returns whole blocks).
* Download query: ``?start=N&count=N&withdefaults=0|1`` (PX4's; count 0: to the end).
* An upload has magic :data:`MAGIC` only; int8 and int16 entries are widened.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable
from dataclasses import dataclass

HEADER = struct.Struct("<HHH")
MAGIC, MAGIC_DEFAULTS = 0x671B, 0x671C
INT8, INT16, INT32, FLOAT = 1, 2, 3, 4
_SIZE = {INT8: 1, INT16: 2, INT32: 4, FLOAT: 4}
_CODE = {INT8: "<b", INT16: "<h", INT32: "<i", FLOAT: "<f"}
NAME_MAX = 16
PATH = "@PARAM/param.pck"


@dataclass(frozen=True)
class Entry:
    """One parameter of a packed file: name, type (:data:`INT32` or :data:`FLOAT`), value
    and default (None when not sent)."""

    name: str
    type: int
    value: float
    default: float | None = None


def is_param_path(path: str) -> bool:
    """``@PARAM/param.pck``, with or without a query."""
    return path == PATH or path.startswith(PATH + "?")


def query(path: str) -> tuple[int, int, bool] | None:
    """(start, count, with defaults) of a download path, None for a query PX4 refuses."""
    start = count = defaults = 0
    _, _, q = path.partition("?")
    for part in filter(None, q.split("&")):
        key, _, text = part.partition("=")
        if key not in ("start", "count", "withdefaults") or not text.isdigit():
            continue  # PX4 ignores what it does not know
        v = int(text)
        start, count, defaults = (v, count, defaults) if key == "start" else \
            (start, v, defaults) if key == "count" else (start, count, v)
    if count >= 0xFFFF or defaults > 1:
        return None
    return start, count, defaults == 1


def _value(type_: int, v: float) -> bytes:
    return struct.pack(_CODE[type_], int(v) if type_ != FLOAT else float(v))


def pack(entries: list[Entry], start: int, count: int, with_defaults: bool,
         block: int) -> bytes | None:
    """The file of ``entries[start:]`` (at most ``count`` of them, 0: all), None for an empty
    range (PX4 refuses the open)."""
    total = len(entries)
    if start >= total or block <= 0:
        return None
    chosen = entries[start:start + count] if count else entries[start:]
    out = bytearray(HEADER.pack(MAGIC_DEFAULTS if with_defaults else MAGIC, len(chosen), total))
    prev = ""
    for e in chosen:
        name = e.name[:NAME_MAX]
        common = 0
        while common < min(len(name), len(prev)) and name[common] == prev[common]:
            common += 1
        if common == len(name):  # the encoding cannot say "no new characters"
            common -= 1
        rest = name[common:].encode("ascii")
        data = _value(e.type, e.value)
        if with_defaults and e.default is not None and _value(e.type, e.default) != data:
            data += _value(e.type, e.default)
            flags = 0x10
        else:
            flags = 0
        body = bytes([e.type | flags, common | (len(rest) - 1) << 4]) + rest + data
        end = (len(out) + len(body)) % block
        if 0 < end < len(data):  # pad: the value (and default) inside one block
            out += bytes(len(data) - end)
        out += body
        prev = name
    return bytes(out)


def unpack(data: bytes | bytearray) -> list[Entry]:
    """The entries of an uploaded file; ValueError for one that is not well formed."""
    if len(data) < HEADER.size:
        raise ValueError("param.pck: shorter than its header")
    magic, num, length = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise ValueError(f"param.pck: magic 0x{magic:04X}, expected 0x{MAGIC:04X}")
    if length != len(data):
        raise ValueError(f"param.pck: header says {length} bytes, got {len(data)}")
    out: list[Entry] = []
    prev, i = "", HEADER.size
    while i < len(data):
        if data[i] == 0:  # padding
            i += 1
            continue
        if i + 2 > len(data):
            raise ValueError(f"param.pck: truncated entry at byte {i}")
        type_, flags = data[i] & 0x0F, data[i] >> 4
        common, n = data[i + 1] & 0x0F, (data[i + 1] >> 4) + 1
        size = _SIZE.get(type_)
        if size is None or flags or common > len(prev) or common + n > NAME_MAX \
                or i + 2 + n + size > len(data):
            raise ValueError(f"param.pck: malformed entry at byte {i}")
        try:
            name = prev[:common] + bytes(data[i + 2:i + 2 + n]).decode("ascii")
        except UnicodeDecodeError:
            raise ValueError(f"param.pck: a name that is not ASCII at byte {i}") from None
        (v,) = struct.unpack_from(_CODE[type_], data, i + 2 + n)
        out.append(Entry(name, FLOAT if type_ == FLOAT else INT32, float(v)))
        prev, i = name, i + 2 + n + size
    if len(out) != num:
        raise ValueError(f"param.pck: {len(out)} entries, header says {num}")
    return out


def entries(names: Iterable[str], types: dict[str, str], values: dict[str, float],
            defaults: dict[str, float]) -> list[Entry]:
    """The entries of a vehicle's parameters (types as :mod:`flight.px4_params` names them)."""
    return [Entry(n, INT32 if types[n] == "INT32" else FLOAT, values[n], defaults.get(n))
            for n in names]
