"""MAVLink FTP (FILE_TRANSFER_PROTOCOL) answered at once: the vehicle offers no files.

QGroundControl, MAVProxy and MAVSDK ask a PX4 for files over MAVLink FTP (component
metadata, parameter packs, logs); PX4's ``mavlink_ftp.cpp`` answers every request with an
ACK or a NAK carrying an error code. This vehicle has no file system to offer, so every
request is answered within the round it arrives, as PX4 answers for files it does not have:

* open, list, CRC, remove, rename, truncate, create: NAK FileNotFound;
* read, burst read, write on a session: NAK InvalidSession (none is ever opened);
* terminate session, reset sessions: ACK (nothing to close);
* an opcode MAVLink FTP does not define: NAK UnknownCommand.

The payload is MAVLink FTP's: seq_number (uint16), session, opcode, size, req_opcode,
burst_complete, padding, offset (uint32), then the data; the answer's seq_number is the
request's plus one.
"""

from __future__ import annotations

import struct

from pymavlink.dialects.v20 import common as mavlink

HEADER = struct.Struct("<HBBBBBBI")  # seq, session, opcode, size, req_opcode, burst, pad, offset
PAYLOAD = 251  # bytes of FILE_TRANSFER_PROTOCOL.payload

_NOT_FOUND = {mavlink.MAV_FTP_OPCODE_OPENFILERO, mavlink.MAV_FTP_OPCODE_OPENFILEWO,
              mavlink.MAV_FTP_OPCODE_LISTDIRECTORY, mavlink.MAV_FTP_OPCODE_CALCFILECRC,
              mavlink.MAV_FTP_OPCODE_REMOVEFILE, mavlink.MAV_FTP_OPCODE_REMOVEDIRECTORY,
              mavlink.MAV_FTP_OPCODE_RENAME, mavlink.MAV_FTP_OPCODE_TRUNCATEFILE,
              mavlink.MAV_FTP_OPCODE_CREATEFILE, mavlink.MAV_FTP_OPCODE_CREATEDIRECTORY}
_NO_SESSION = {mavlink.MAV_FTP_OPCODE_READFILE, mavlink.MAV_FTP_OPCODE_BURSTREADFILE,
               mavlink.MAV_FTP_OPCODE_WRITEFILE}
_ACKED = {mavlink.MAV_FTP_OPCODE_TERMINATESESSION, mavlink.MAV_FTP_OPCODE_RESETSESSION}


def answer(msg, system: int) -> list:
    """The FILE_TRANSFER_PROTOCOL answer to one request addressed to ``system`` (or to
    every system); nothing for one meant for another vehicle or too short to be one."""
    if msg.target_system not in (0, system) or msg.target_network != 0:
        return []
    payload = bytes(msg.payload)
    if len(payload) < HEADER.size:
        return []
    seq, session, opcode, _, _, _, _, offset = HEADER.unpack_from(payload)
    if opcode in _ACKED:
        reply, data = mavlink.MAV_FTP_OPCODE_ACK, b""
    elif opcode in _NOT_FOUND:
        reply, data = mavlink.MAV_FTP_OPCODE_NAK, bytes([mavlink.MAV_FTP_ERR_FILENOTFOUND])
    elif opcode in _NO_SESSION:
        reply, data = mavlink.MAV_FTP_OPCODE_NAK, bytes([mavlink.MAV_FTP_ERR_INVALIDSESSION])
    else:
        reply, data = mavlink.MAV_FTP_OPCODE_NAK, bytes([mavlink.MAV_FTP_ERR_UNKNOWNCOMMAND])
    out = HEADER.pack((seq + 1) & 0xFFFF, session, reply, len(data), opcode, 0, 0, offset)
    out = (out + data).ljust(PAYLOAD, b"\0")
    return [mavlink.MAVLink_file_transfer_protocol_message(
        0, msg.get_srcSystem(), msg.get_srcComponent(), list(out))]
