"""MAVLink FTP (FILE_TRANSFER_PROTOCOL) as PX4's ``mavlink_ftp.cpp`` answers it, for the one
file this vehicle offers: its parameters, ``@PARAM/param.pck`` (:mod:`sim.px4.param_pack`).

* Download: OpenFileRO of ``@PARAM/param.pck[?start=&count=&withdefaults=]`` packs a snapshot
  of the parameters (a PARAM_SET during the download cannot change it) and ACKs its size
  (uint32); ReadFile returns the bytes at an offset; BurstReadFile streams up to
  :data:`BURST` packets from an offset, the last marked burst_complete (the client asks for
  the next burst: a reply is bounded, whatever the file's size); a read past the end is
  NAK EOF.
* Upload: CreateFile / OpenFileWO of ``@PARAM/param.pck`` opens it for writing; WriteFile
  takes the bytes in order (a repeat of bytes already taken is ACKed again, a hole is NAK
  Fail); TerminateSession parses the file and sets its parameters as a PARAM_SET would
  (unknown names and values the vehicle refuses are skipped, as PX4 skips unknown and
  read-only ones) and ACKs a well-formed file, NAKs another (Fail).
* One session (id 0), as PX4 has: a new open replaces one left open (a client that went
  away must not lock the file); TerminateSession and ResetSessions close it.
* Every other path or operation is answered at once, as PX4 answers for files it does not
  have: open, list, CRC, remove, rename, truncate, create: NAK FileNotFound; read or write
  without that session: NAK InvalidSession; an opcode MAVLink FTP does not define: NAK
  UnknownCommand.

The payload is MAVLink FTP's: seq_number (uint16), session, opcode, size, req_opcode,
burst_complete, padding, offset (uint32), then the data; an answer's seq_number is the
request's plus one (a burst's packets count on from there).
"""

from __future__ import annotations

import struct

from pymavlink.dialects.v20 import common as mavlink

from sim.px4 import param_pack
from sim.px4.params import Parameters

HEADER = struct.Struct("<HBBBBBBI")  # seq, session, opcode, size, req_opcode, burst, pad, offset
PAYLOAD = 251  # bytes of FILE_TRANSFER_PROTOCOL.payload
DATA = PAYLOAD - HEADER.size  # 239: data bytes in one packet
BURST = 8  # packets in one burst reply
MAX_UPLOAD = 1 << 16  # bytes an upload may have (its header counts 16 bits)
F = mavlink

_NOT_FOUND = {F.MAV_FTP_OPCODE_OPENFILERO, F.MAV_FTP_OPCODE_OPENFILEWO,
              F.MAV_FTP_OPCODE_LISTDIRECTORY, F.MAV_FTP_OPCODE_CALCFILECRC,
              F.MAV_FTP_OPCODE_REMOVEFILE, F.MAV_FTP_OPCODE_REMOVEDIRECTORY,
              F.MAV_FTP_OPCODE_RENAME, F.MAV_FTP_OPCODE_TRUNCATEFILE,
              F.MAV_FTP_OPCODE_CREATEFILE, F.MAV_FTP_OPCODE_CREATEDIRECTORY}
_OPEN_WRITE = {F.MAV_FTP_OPCODE_CREATEFILE, F.MAV_FTP_OPCODE_OPENFILEWO}
_CLOSE = {F.MAV_FTP_OPCODE_TERMINATESESSION, F.MAV_FTP_OPCODE_RESETSESSION}


class FtpServer:
    """The vehicle's MAVLink FTP server (see the module docstring), over ``params``."""

    def __init__(self, system: int, params: Parameters) -> None:
        self.system = system
        self.params = params
        self._read: bytes | None = None  # the open download's snapshot
        self._write: bytearray | None = None  # the open upload's bytes so far

    def answer(self, msg) -> list:
        """The FILE_TRANSFER_PROTOCOL answers to one request addressed to this vehicle (or to
        every system); nothing for one meant for another vehicle or too short to be one."""
        if msg.target_system not in (0, self.system) or msg.target_network != 0:
            return []
        payload = bytes(msg.payload)
        if len(payload) < HEADER.size:
            return []
        seq, session, opcode, size, _, _, _, offset = HEADER.unpack_from(payload)
        data = payload[HEADER.size:HEADER.size + min(size, DATA)]
        req = _Request(msg, seq, session, opcode, offset)
        if opcode == F.MAV_FTP_OPCODE_OPENFILERO:
            return self._open_read(req, _path(data))
        if opcode in _OPEN_WRITE and param_pack.is_param_path(_path(data)):
            self._read, self._write = None, bytearray()
            req.session = 0  # the one session
            return [req.ack()]
        if opcode == F.MAV_FTP_OPCODE_READFILE:
            return self._read_file(req, min(size, DATA))
        if opcode == F.MAV_FTP_OPCODE_BURSTREADFILE:
            return self._burst(req)
        if opcode == F.MAV_FTP_OPCODE_WRITEFILE:
            return self._write_file(req, data)
        if opcode in _CLOSE:
            return [self._close(req, opcode)]
        if opcode in _NOT_FOUND:
            return [req.nak(F.MAV_FTP_ERR_FILENOTFOUND)]
        return [req.nak(F.MAV_FTP_ERR_UNKNOWNCOMMAND)]

    # -- download -------------------------------------------------------------------------
    def _open_read(self, req: _Request, path: str) -> list:
        q = param_pack.query(path) if param_pack.is_param_path(path) else None
        if q is None:
            return [req.nak(F.MAV_FTP_ERR_FILENOTFOUND)]
        p = self.params
        types = {n: p.type_of(n) for n in p.names}
        body = param_pack.pack(param_pack.entries(p.names, types, p.values, p.defaults),
                               *q, DATA)
        if body is None:
            return [req.nak(F.MAV_FTP_ERR_FAIL)]
        self._read, self._write = body, None
        req.session = 0  # the one session
        return [req.ack(struct.pack("<I", len(body)))]

    def _read_file(self, req: _Request, size: int) -> list:
        body = self._read
        if body is None:
            return [req.nak(F.MAV_FTP_ERR_INVALIDSESSION)]
        if req.offset >= len(body):
            return [req.nak(F.MAV_FTP_ERR_EOF)]
        return [req.ack(body[req.offset:req.offset + size])]

    def _burst(self, req: _Request) -> list:
        body = self._read
        if body is None:
            return [req.nak(F.MAV_FTP_ERR_INVALIDSESSION)]
        if req.offset >= len(body):
            return [req.nak(F.MAV_FTP_ERR_EOF)]
        out = []
        at = req.offset
        for k in range(BURST):
            chunk = body[at:at + DATA]
            last = k == BURST - 1 or at + len(chunk) >= len(body)
            out.append(req.ack(chunk, offset=at, burst_complete=last, n=k))
            at += len(chunk)
            if last:
                break
        return out

    # -- upload ---------------------------------------------------------------------------
    def _write_file(self, req: _Request, data: bytes) -> list:
        buf = self._write
        if buf is None:
            return [req.nak(F.MAV_FTP_ERR_INVALIDSESSION)]
        end = req.offset + len(data)
        if req.offset == len(buf) and end <= MAX_UPLOAD:
            buf += data
        elif not (end <= len(buf) and buf[req.offset:end] == data):  # not a repeat: a hole
            return [req.nak(F.MAV_FTP_ERR_FAIL)]
        return [req.ack()]

    def _close(self, req: _Request, opcode: int):
        buf, self._read, self._write = self._write, None, None
        if opcode == F.MAV_FTP_OPCODE_TERMINATESESSION and buf is not None:
            try:
                entries = param_pack.unpack(buf)
            except ValueError:
                return req.nak(F.MAV_FTP_ERR_FAIL)
            for e in entries:
                self.params.store(e.name, e.value)
        return req.ack()


class _Request:
    """One request and how to answer it."""

    def __init__(self, msg, seq: int, session: int, opcode: int, offset: int) -> None:
        self.to = (msg.get_srcSystem(), msg.get_srcComponent())
        self.seq, self.session, self.opcode, self.offset = seq, session, opcode, offset

    def _reply(self, kind: int, data: bytes, offset: int, burst: bool, n: int):
        head = HEADER.pack((self.seq + 1 + n) & 0xFFFF, self.session, kind, len(data),
                           self.opcode, int(burst), 0, offset)
        return mavlink.MAVLink_file_transfer_protocol_message(
            0, *self.to, list((head + data).ljust(PAYLOAD, b"\0")))

    def ack(self, data: bytes = b"", offset: int | None = None, burst_complete: bool = False,
            n: int = 0):
        return self._reply(F.MAV_FTP_OPCODE_ACK, data,
                           self.offset if offset is None else offset, burst_complete, n)

    def nak(self, error: int):
        return self._reply(F.MAV_FTP_OPCODE_NAK, bytes([error]), self.offset, False, 0)


def _path(data: bytes) -> str:
    return data.split(b"\0", 1)[0].decode("ascii", "replace")
