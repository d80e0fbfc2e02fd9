"""The parameters over MAVLink FTP (``@PARAM/param.pck``), with MAVSDK 4's ``ftp`` and
``param`` plugins: the packed file downloaded and decoded here (by a decoder of its own,
from the format's description) matches the PARAM_VALUE list; an uploaded file sets what it
names."""

from __future__ import annotations

import asyncio
import struct
from pathlib import Path

import pytest

from flight import px4_params
from sim.px4.endpoint import Endpoint
from tests.sim.helpers import scenario
from tests.sim.helpers import with_mavsdk as _session


@pytest.fixture
def ep():
    with Endpoint(scenario()) as e:
        yield e


def _decode(data: bytes) -> tuple[int, int, int, dict[str, tuple[int, bytes, bytes | None]]]:
    """(magic, entries, total, {name: (type, value bytes, default bytes or None)})."""
    magic, num, total = struct.unpack_from("<HHH", data)
    out: dict[str, tuple[int, bytes, bytes | None]] = {}
    prev, i = "", 6
    while i < len(data):
        if data[i] == 0:
            i += 1
            continue
        kind, has_default = data[i] & 0x0F, bool(data[i] & 0x10)
        keep, n = data[i + 1] & 0x0F, (data[i + 1] >> 4) + 1
        name = prev[:keep] + data[i + 2:i + 2 + n].decode()
        i += 2 + n
        value, i = data[i:i + 4], i + 4
        default = None
        if has_default:
            default, i = data[i:i + 4], i + 4
        out[name] = (kind, value, default)
        prev = name
    assert len(out) == num
    return magic, num, total, out



def test_download_matches_the_parameter_list(ep, tmp_path: Path):
    from mavsdk.asyncio.plugins.ftp import FtpAsync
    from mavsdk.asyncio.plugins.param import ParamAsync

    async def body(system):
        p, f = ParamAsync(system), FtpAsync(system)
        await p.set_param_float("NAV_ACC_RAD", 3.5)  # differs from its default (2 m)
        await p.set_param_int("PWM_MAIN_FUNC6", 306)
        listed = await p.get_all_params()
        async for _ in f.download("@PARAM/param.pck?withdefaults=1", str(tmp_path), True):
            pass
        return listed, (tmp_path / "param.pck?withdefaults=1").read_bytes()

    listed, data = asyncio.run(_session(ep.url, body))
    magic, num, total, packed = _decode(data)
    names = px4_params.names()
    assert (magic, num, total) == (0x671C, len(names), len(names)) and len(names) > 100
    assert list(packed) == list(names)
    expected = {q.name: (3, struct.pack("<i", q.value)) for q in listed.int_params}
    expected.update({q.name: (4, struct.pack("<f", q.value)) for q in listed.float_params})
    assert {k: v[:2] for k, v in packed.items()} == expected
    # hand-checked: NAV_ACC_RAD 3.5 with its default 2.0; PWM_MAIN_FUNC6 306 after FUNC5
    assert packed["NAV_ACC_RAD"] == (4, struct.pack("<f", 3.5), struct.pack("<f", 2.0))
    assert packed["PWM_MAIN_FUNC6"] == (3, struct.pack("<i", 306), struct.pack("<i", 0))
    assert packed["RTL_RETURN_ALT"][2] is None  # at its default: none sent
    head = data[6:6 + 2 + len("NAV_ACC_RAD")]  # the first entry, nothing shared before it
    assert head == bytes([0x14, (11 - 1) << 4]) + b"NAV_ACC_RAD"
    # no value or default straddles a 239-byte FTP block
    assert len(data) > 2 * 239


def _upload_file(path: Path, entries: list[tuple[str, int, bytes]]) -> Path:
    body, prev = b"", ""
    for name, kind, raw in entries:
        keep = 0
        while keep < min(len(name), len(prev)) - 1 and name[keep] == prev[keep]:
            keep += 1
        rest = name[keep:].encode()
        body += bytes([kind, keep | (len(rest) - 1) << 4]) + rest + raw
        prev = name
    path.write_bytes(struct.pack("<HHH", 0x671B, len(entries), 6 + len(body)) + body)
    return path


def test_upload_sets_what_it_names(ep, tmp_path: Path):
    from mavsdk.asyncio.plugins.ftp import FtpAsync
    from mavsdk.asyncio.plugins.param import ParamAsync

    f = _upload_file(tmp_path / "param.pck", [
        ("MPC_XY_P", 4, struct.pack("<f", 1.95)),
        ("MPC_Z_P", 4, struct.pack("<f", 1.25)),  # shares "MPC_" with the one before
        ("MIS_TKO_LAND_REQ", 3, struct.pack("<i", 2)),
        ("NOT_A_PARAM", 4, struct.pack("<f", 1.0)),  # unknown: skipped
        ("NAV_ACC_RAD", 4, struct.pack("<f", -1.0)),  # refused (negative radius): skipped
    ])

    async def body(system):
        p, ftp = ParamAsync(system), FtpAsync(system)
        async for _ in ftp.upload(str(f), "@PARAM"):
            pass
        return (await p.get_param_float("MPC_XY_P"), await p.get_param_float("MPC_Z_P"),
                await p.get_param_int("MIS_TKO_LAND_REQ"),
                await p.get_param_float("NAV_ACC_RAD"))

    xy, z, req, acc = asyncio.run(_session(ep.url, body))
    assert xy == pytest.approx(1.95) and z == pytest.approx(1.25) and req == 2
    assert acc == 2.0 and ep.autopilot.params["MIS_TKO_LAND_REQ"] == 2


def test_a_malformed_upload_is_refused_and_changes_nothing(ep, tmp_path: Path):
    from mavsdk.asyncio.plugins.ftp import FtpAsync, FtpError

    f = _upload_file(tmp_path / "param.pck", [("MPC_XY_P", 4, struct.pack("<f", 1.5))])
    f.write_bytes(f.read_bytes()[:-2])  # two bytes short of what its header says

    async def body(system):
        with pytest.raises(FtpError):
            async for _ in FtpAsync(system).upload(str(f), "@PARAM"):
                pass

    asyncio.run(_session(ep.url, body))
    assert ep.params.values["MPC_XY_P"] == pytest.approx(0.95)
