"""The `--mavlink` device string: which of pymavlink's device strings the simulator takes, checked at start.

Accepted, read as `pymavlink.mavutil.mavlink_connection` reads them (the simulator opens the sockets itself,
so it can bind them, name every sender and keep its trusted peer; pymavlink encodes, parses and signs):

| device string                       | link                                   | binds                             |
|-------------------------------------|----------------------------------------|-----------------------------------|
| `udpout:HOST:PORT`                  | UDP to the ground station at HOST:PORT | the local address routing to HOST |
| `udpin:HOST:PORT`, `udp:HOST:PORT`, | UDP, listening (pymavlink reads the    | HOST:PORT, as named               |
| `HOST:PORT`                         | last two as udpin too)                 |                                   |
| `udpbcast:BCAST:PORT`               | UDP broadcast until a ground station   | the local address routing to BCAST|
|                                     | speaks, then to it alone               |                                   |
| `tcp:HOST:PORT`                     | TCP client                             | the kernel's choice for the route |
| `tcpin:HOST:PORT`                   | TCP server, one connection at a time   | HOST:PORT, as named               |
| `uds:PATH`, `unix:PATH`             | Unix stream socket client              | -                                 |

HOST is an IPv4 address or a name that resolves to one (resolved once, here: pymavlink resolves a
udpout host on every send). PORT is 1..65535 (0 for a listening link: any free port).

Refused, with the reason in the one-line message (`REFUSED`):
- serial ports (`/dev/ttyUSB0`, `COM3`): pymavlink needs pyserial for them, which is not among this
  project's dependencies. Bridge a radio with MAVProxy: `--mavlink udpout:127.0.0.1:14551` and
  `mavproxy.py --master udpin:127.0.0.1:14551 --out /dev/ttyUSB0,57600`.
- `mcast:`: it joins a multicast group on every interface, against the rule that the simulator binds
  only the interface it needs.
- `ws:`, `wss:`, `wsserver:`: pymavlink needs the wsproto package for them (not a dependency).
- `csv:`, `*.tlog`, `*.bin`, `*.log`, `*.px4log`, other files and programs: pymavlink reads (or runs)
  them; they are recordings to replay, not a link to a ground station.
"""

from __future__ import annotations

import ipaddress
import os
import re
import socket
import stat
from dataclasses import dataclass

from cosim.errors import UsageError

DEFAULT_URL = "udpout:127.0.0.1:14550"

SCHEMES = ("udpout", "udpin", "udp", "udpbcast", "tcp", "tcpin", "uds", "unix")
LISTENING = ("udpin", "udp", "tcpin")
DATAGRAM = ("udpout", "udpin", "udp", "udpbcast")
REFUSED = {
    "serial": "serial ports need pyserial, which this project does not depend on; bridge the radio with "
              "MAVProxy (mavproxy.py --master udpin:127.0.0.1:14551 --out DEVICE,BAUD and --mavlink "
              "udpout:127.0.0.1:14551)",
    "mcast": "mcast: joins a multicast group on every interface; use udpout: or udpin: on one address",
    "websocket": "ws:, wss: and wsserver: need the wsproto package, which this project does not depend on",
    "file": "pymavlink reads or runs a file given here: it is a recording to replay, not a link",
}
_HOST_PORT = re.compile(r"^([^:\s]+):(\d{1,5})$")
_FILE_SUFFIXES = (".tlog", ".bin", ".log", ".px4log", ".mavlink", ".raw", ".elf")


@dataclass(frozen=True)
class Device:
    """A checked device string. `address` is `(ipv4, port)` for UDP/TCP, `path` the socket for uds/unix;
    `bind_ip` is the local address a UDP sender binds (None for TCP clients and Unix sockets)."""

    text: str
    scheme: str
    address: tuple[str, int] | None
    path: str | None
    bind_ip: str | None

    @property
    def listening(self) -> bool:
        """True when the simulator waits for the ground station (udpin, udp, tcpin)."""
        return self.scheme in LISTENING

    @property
    def waits(self) -> bool:
        """True when the ground station is whoever speaks first (listening links and udpbcast)."""
        return self.listening or self.scheme == "udpbcast"

    @property
    def datagrams(self) -> bool:
        return self.scheme in DATAGRAM

    @property
    def peer_name(self) -> str:
        """The named peer as the transport names senders."""
        return sender_name(self.path if self.path is not None else self.address)


def sender_name(address) -> str:
    """`"IP:PORT"` for an `(ip, port)` socket address, `"unix:PATH"` for a Unix socket path."""
    if isinstance(address, tuple):
        return f"{address[0]}:{address[1]}"
    return f"unix:{address}"


def _refuse(text: str, why: str) -> UsageError:
    return UsageError(f"--mavlink {text!r}: {why}")


def _usage(text: str) -> UsageError:
    return _refuse(text, f"must be off or one of {', '.join(s + ':' for s in SCHEMES)}, HOST:PORT "
                         f"(e.g. {DEFAULT_URL})")


def _refusal(value: str) -> str | None:
    """The reason `value` is one of the device strings pymavlink takes that the simulator refuses."""
    lower = value.lower()
    if lower.startswith("mcast:"):
        return REFUSED["mcast"]
    if lower.startswith(("ws:", "wss:", "wsserver:")):
        return REFUSED["websocket"]
    if lower.startswith("csv:") or lower.endswith(_FILE_SUFFIXES) or os.path.isfile(value):
        return REFUSED["file"]
    if value.startswith("/dev/") or re.fullmatch(r"(?i)com\d+", value):
        return REFUSED["serial"]
    return None


def _resolve(text: str, host: str, port: int) -> tuple[str, int]:
    try:
        infos = socket.getaddrinfo(host, port, socket.AF_INET, socket.SOCK_DGRAM)
    except (OSError, UnicodeError) as exc:
        raise _refuse(text, f"host {host!r} does not resolve to an IPv4 address ({exc})") from None
    return infos[0][4][0], port


def route_source_ip(ip: str) -> str:
    """The local address the kernel sends from to reach `ip` (127.0.0.1 for loopback)."""
    if ipaddress.ip_address(ip).is_loopback:
        return "127.0.0.1"
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
        probe.connect((ip, 9))  # a UDP connect sends nothing: it only picks the route
        return probe.getsockname()[0]
    finally:
        probe.close()


def parse_device(text: str) -> Device | None:
    """The `--mavlink` value: None for 'off', else a checked `Device`; a one-line `UsageError` otherwise."""
    value = text.strip()
    if value == "off":
        return None
    scheme, sep, rest = value.partition(":")
    if scheme not in SCHEMES or not sep:
        why = _refusal(value)
        if why is not None:
            raise _refuse(text, why)
        if _HOST_PORT.match(value) is None:
            raise _usage(text)
        scheme, rest = "udp", value
    if scheme in ("uds", "unix"):
        return _unix_device(text, value, scheme, rest)
    match = _HOST_PORT.match(rest)
    if match is None:
        raise _usage(text)
    host, port = match.group(1), int(match.group(2))
    lowest = 0 if scheme in LISTENING else 1
    if not lowest <= port <= 65535:
        raise _refuse(text, f"port {port} is outside {lowest}..65535")
    ip, port = _resolve(text, host, port)
    if scheme in LISTENING:
        bind_ip = ip
    elif scheme in ("udpout", "udpbcast"):
        try:
            bind_ip = route_source_ip(ip)
        except OSError as exc:
            raise _refuse(text, f"no interface reaches {ip} ({exc})") from None
    else:
        bind_ip = None
    return Device(text=value, scheme=scheme, address=(ip, port), path=None, bind_ip=bind_ip)


def _unix_device(text: str, value: str, scheme: str, path: str) -> Device:
    try:
        is_socket = stat.S_ISSOCK(os.stat(path).st_mode)
    except OSError as exc:
        raise _refuse(text, f"cannot reach the Unix socket {path!r} ({exc.strerror})") from None
    if not is_socket:
        raise _refuse(text, f"{path!r} is not a Unix socket")
    return Device(text=value, scheme=scheme, address=None, path=path, bind_ip=None)
