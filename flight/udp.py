"""UDP sockets that talk to one peer, bound to the one local address that reaches it
("loopback unless told"): a socket that sends before it binds is bound by the kernel to every
address (0.0.0.0), where anyone on the network can feed it forged vehicle or ground-station
messages. Connecting it to its peer first binds it to the address of the interface that
reaches the peer (127.0.0.1 for a vehicle on this machine) and makes the kernel drop
datagrams from anyone else.
"""

from __future__ import annotations

import socket


def peer_address(host: str, port: int) -> tuple[str, int]:
    """``host`` (a name or an IPv4 address) and ``port`` as the IPv4 address pair the socket
    module sends to; OSError when the name does not resolve or the port is out of range."""
    if not 0 < port <= 65535:
        raise OSError(f"port {port} is out of range (1-65535)")
    return socket.gethostbyname(host), port


def connect_to(sock: socket.socket, host: str, port: int) -> tuple[str, int]:
    """Connect the (not yet bound) UDP ``sock`` to its one peer (see the module docstring);
    returns the local address it was bound to. OSError when the peer cannot be reached."""
    sock.connect(peer_address(host, port))
    return sock.getsockname()


def udp_to(host: str, port: int) -> socket.socket:
    """A new non-blocking UDP socket connected to ``(host, port)``."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        connect_to(sock, host, port)
    except OSError:
        sock.close()
        raise
    sock.setblocking(False)
    return sock
