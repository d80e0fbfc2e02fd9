"""Vehicle connection strings checked before anything is opened: pymavlink's
(``udpout:HOST:PORT``, ``udpin:HOST:PORT``, ``udp:``, ``tcp:``, ``tcpin:``, a serial device
``/dev/ttyUSB0[,BAUD]`` or ``COM3[,BAUD]``) and MAVSDK's (``udpin://HOST:PORT``, ...,
``serial:///dev/ttyUSB0[:BAUD]``). A bad one is a one-line :class:`UserError` (exit 2), not
an OverflowError from the socket layer or a connection that times out."""

from __future__ import annotations

from planner.errors import UserError

NET_KINDS = ("udpout", "udpin", "udp", "tcp", "tcpin", "tcpout")
MAX_BAUD = 10_000_000  # no serial link to a flight controller runs faster


def check_url(url: str, option: str = "--url") -> str:
    """``url`` when it is a connection string both clients can open; a UserError naming the
    option and the reason otherwise."""
    def bad(reason: str) -> UserError:
        shown = url if len(url) <= 60 else f"{url[:50]}...({len(url)} characters)"
        return UserError(f"{option} {shown!r}: {reason}")

    if "://" in url:  # MAVSDK's own form
        scheme, _, rest = url.partition("://")
        if scheme == "serial":
            dev, _, baud = rest.rpartition(":") if rest.count(":") else (rest, "", "")
            _baud(baud, bad)
            if not dev:
                raise bad("expected serial:///dev/DEVICE[:BAUD]")
            return url
        if scheme not in NET_KINDS:
            raise bad(f"unknown scheme {scheme!r} (expected one of: {', '.join(NET_KINDS)}, "
                      "serial)")
        _host_port(rest, scheme, bad)
        return url
    kind, sep, rest = url.partition(":")
    if sep and kind in NET_KINDS:
        _host_port(rest, kind, bad)
        return url
    if url.startswith("/") or url.upper().startswith("COM"):
        dev, _, baud = url.partition(",")
        _baud(baud, bad)
        if not dev:
            raise bad("expected a serial device, e.g. /dev/ttyUSB0,57600")
        return url
    raise bad("expected udpout:HOST:PORT, udpin:HOST:PORT, tcp:HOST:PORT or a serial device "
              "(e.g. udpout:127.0.0.1:14540)")


def _host_port(rest: str, kind: str, bad) -> None:
    host, sep, port = rest.rpartition(":")
    if not sep or not host:
        raise bad(f"expected {kind}:HOST:PORT")
    if not (port.isascii() and port.isdigit()) or len(port) > 5:
        raise bad(f"port {port[:12]!r} is not a number 1..65535")
    lowest = 0 if kind in ("udpin", "udp", "tcpin") else 1  # a listener may take any port
    if not lowest <= int(port) <= 65535:
        raise bad(f"port {int(port)} is not in {lowest}..65535")


def _baud(baud: str, bad) -> None:
    if not baud:
        return
    if not (baud.isascii() and baud.isdigit()) or len(baud) > 8 or not 1 <= int(baud) <= MAX_BAUD:
        raise bad(f"baud rate {baud[:12]!r} is not a number 1..{MAX_BAUD:,}")
