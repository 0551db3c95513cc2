"""The sockets of a MAVLink link: opened from a checked `Device`, read without blocking, every read named.

`receive()` returns one read, `(bytes, sender)`, or None when nothing waits. `sender` names the transport
peer: `"IP:PORT"` for UDP and TCP, `"unix:PATH"` for a Unix socket. A UDP read is one datagram; a stream
read is up to `READ_BYTES` of the byte stream.

`dropped` counts the datagrams the kernel dropped because they were left unread while the socket's receive
buffer was full (Linux: `SO_RXQ_OVFL`, the count each read datagram carries of the drops before it was
queued, so drops after the last datagram read are not known; 0 where the option is missing). A stream
drops nothing: what is left unread waits in the socket, and the peer's sends wait when it is full.

`send(bytes)` goes to the link's destination: the named peer (udpout, tcp, uds), the broadcast address
(udpbcast, until `set_destination`), the accepted connection (tcpin; once `set_destination` names the
trusted ground station, its connection alone), or nobody until `set_destination` names it (udpin, udp).
It never blocks: a stream keeps at most `STREAM_BACKLOG_BYTES` unsent and drops whole packets beyond
(counted by the caller from the return value).

Binding: UDP senders bind the local address that routes to their peer (127.0.0.1 for loopback);
listeners bind the address the device string names; no socket sets SO_REUSEADDR, so no other process
can share (and so read) the port. A lost TCP or Unix peer is not reconnected; a tcpin link accepts
the next connection.
"""

from __future__ import annotations

import socket
import sys

from cosim.errors import SimulationError
from cosim.sinks.mavlink_device import Device, sender_name as _name

READ_BYTES = 65535
SO_RXQ_OVFL = getattr(socket, "SO_RXQ_OVFL", 40)
"""The socket option (asm-generic/socket.h: 40; Python does not name it); refused where it does not exist."""
STREAM_BACKLOG_BYTES = 65536
CONNECT_TIMEOUT_S = 2.0
_DROPS_SPACE = socket.CMSG_SPACE(4) if hasattr(socket, "CMSG_SPACE") else 0


class DatagramTransport:
    """UDP: udpout, udpin/udp, udpbcast."""

    def __init__(self, device: Device):
        self._sock = sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            if device.scheme == "udpbcast":
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
            sock.bind(device.address if device.listening else (device.bind_ip, 0))
        except OSError as exc:
            sock.close()
            raise SimulationError(f"cannot open MAVLink link {device.text}: {exc.strerror or exc}") from None
        sock.setblocking(False)
        self._destination = None if device.listening else device.address
        self.local_address = _name(sock.getsockname())
        self.dropped = 0
        try:
            sock.setsockopt(socket.SOL_SOCKET, SO_RXQ_OVFL, 1)
            self._counts_drops = hasattr(sock, "recvmsg")
        except OSError:
            self._counts_drops = False

    def receive(self) -> tuple[bytes, str] | None:
        try:
            if not self._counts_drops:
                data, address = self._sock.recvfrom(READ_BYTES)
                return data, _name(address)
            data, ancillary, _, address = self._sock.recvmsg(READ_BYTES, _DROPS_SPACE)
        except OSError:  # nothing waiting (or an ICMP error from an earlier send)
            return None
        for level, kind, value in ancillary:
            if level == socket.SOL_SOCKET and kind == SO_RXQ_OVFL and len(value) >= 4:
                self.dropped = max(self.dropped, int.from_bytes(value[:4], sys.byteorder))
        return data, _name(address)

    def set_destination(self, sender: str) -> None:
        host, _, port = sender.rpartition(":")
        self._destination = (host, int(port))

    def send(self, data: bytes) -> bool:
        if self._destination is None:
            return False
        try:
            self._sock.sendto(data, self._destination)
        except OSError:
            return False
        return True

    def close(self) -> None:
        self._sock.close()


class StreamTransport:
    """TCP client (tcp), TCP server (tcpin, one connection at a time), Unix socket client (uds, unix)."""

    dropped = 0
    """A stream drops nothing (module docstring)."""

    def __init__(self, device: Device):
        self._listener = None
        self._conn = None
        self._peer = ""
        self._trusted: str | None = None
        self._backlog = b""
        try:
            if device.scheme == "tcpin":
                self._listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                self._listener.bind(device.address)
                self._listener.listen(1)
                self._listener.setblocking(False)
                self.local_address = _name(self._listener.getsockname())
            else:
                family = socket.AF_UNIX if device.path is not None else socket.AF_INET
                target = device.path if device.path is not None else device.address
                conn = socket.socket(family, socket.SOCK_STREAM)
                conn.settimeout(CONNECT_TIMEOUT_S)
                try:
                    conn.connect(target)
                except OSError:
                    conn.close()
                    raise
                self._adopt(conn, _name(target))
                self.local_address = _name(conn.getsockname()) if device.path is None else "unix"
        except OSError as exc:
            self.close()
            raise SimulationError(f"cannot open MAVLink link {device.text}: {exc.strerror or exc}") from None

    def _adopt(self, conn: socket.socket, peer: str) -> None:
        conn.setblocking(False)
        if conn.family == socket.AF_INET:
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._conn, self._peer, self._backlog = conn, peer, b""

    def receive(self) -> tuple[bytes, str] | None:
        if self._conn is None and self._listener is not None:
            try:
                conn, address = self._listener.accept()
            except OSError:
                return None
            self._adopt(conn, _name(address))
        if self._conn is None:
            return None
        try:
            data = self._conn.recv(READ_BYTES)
        except (BlockingIOError, InterruptedError):
            return None
        except OSError:
            data = b""
        if not data:  # closed by the peer
            self._conn.close()
            self._conn = None
            return None
        return data, self._peer

    def set_destination(self, sender: str) -> None:
        """The trusted ground station: a later connection (tcpin) is not sent to."""
        self._trusted = sender

    def send(self, data: bytes) -> bool:
        if self._conn is None or self._trusted not in (None, self._peer):
            return False
        if len(self._backlog) + len(data) > STREAM_BACKLOG_BYTES:
            self._flush()
            if len(self._backlog) + len(data) > STREAM_BACKLOG_BYTES:
                return False
        self._backlog += data
        self._flush()
        return True

    def _flush(self) -> None:
        if self._conn is None:
            return
        try:
            sent = self._conn.send(self._backlog)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            self._conn.close()
            self._conn = None
            return
        self._backlog = self._backlog[sent:]

    def close(self) -> None:
        for sock in (self._conn, self._listener):
            if sock is not None:
                sock.close()
        self._conn = self._listener = None


def open_transport(device: Device) -> DatagramTransport | StreamTransport:
    return DatagramTransport(device) if device.datagrams else StreamTransport(device)
