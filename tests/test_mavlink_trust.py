"""Who the sink trusts, with real MAVLink 2 packets (pymavlink's v20 codec) over real sockets on 127.0.0.1.

The oracle is the protocol rule the sink's docstring states (`cosim.sinks.mavlink_sink`, "Trusted peer"):
on a link that waits (udpin, udp, tcpin) the sender of the first HEARTBEAT of type MAV_TYPE_GCS becomes
the peer; any other first packet (a heartbeat of another MAV_TYPE, or any other message) picks nobody;
packets from anyone but the peer are counted in `untrusted` and dropped; a message addressed to another
system or component is not served; with a key, a signed packet whose (link, system, component) stream
has already carried its timestamp (a replay) is counted in `unsigned` and dropped (MAVLink 2 signing:
timestamps of a stream strictly increase). Each test counts what it sent and expects those counts.

The packets are MAVLink 2 (magic 0xFD) because they are packed by `pymavlink.dialects.v20` directly, not
by `mavutil`, which would send MAVLink 1 unless MAVLINK20 were set before its import.
"""

from __future__ import annotations

import socket
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from cosim.observer import Outcome, Tick
from cosim.sinks.mavlink_sink import MavlinkSink
from cosim.sinks.mavlink_signing import load_key
from test_mavlink_sink import GCS_COMPONENT, GCS_SYSTEM, FakeGains, run_info, signing_codec, synthetic_tick

DT_S = 0.01
LOOPBACK_WAIT_S = 0.02
"""How long a test lets the kernel carry a packet across loopback before the sink's tick reads it (it
takes microseconds; the margin is for a loaded machine). The sink never blocks: what has not arrived
when it ticks is read on a later tick, so the tests tick until the counters they wait for move."""
WAIT_TICKS = 50


class Peer:
    """A ground station or an intruder: one socket (UDP, or a TCP client) and a MAVLink 2 codec."""

    def __init__(self, kind: str, address: tuple[str, int], system: int = GCS_SYSTEM, key: bytes | None = None):
        self.address = address
        if kind == "udp":
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.sock.bind(("127.0.0.1", 0))
        else:
            self.sock = socket.create_connection(address, timeout=2.0)
        self.kind = kind
        self.codec = signing_codec(key, system, 1) if key is not None else mavlink2.MAVLink(
            None, srcSystem=system, srcComponent=GCS_COMPONENT)
        self.packets: list[bytes] = []

    @property
    def name(self) -> str:
        """The sender name the sink gives this peer (`IP:PORT`)."""
        host, port = self.sock.getsockname()
        return f"{host}:{port}"

    def send(self, message) -> bytes:
        data = message.pack(self.codec)
        self.codec.seq = (self.codec.seq + 1) % 256
        assert data[0] == 0xFD  # MAVLink 2
        self.send_bytes(data)
        self.packets.append(data)
        return data

    def send_bytes(self, data: bytes) -> None:
        if self.kind == "udp":
            self.sock.sendto(data, self.address)
        else:
            self.sock.sendall(data)

    def heartbeat(self, mav_type: int = mavlink2.MAV_TYPE_GCS) -> bytes:
        return self.send(self.codec.heartbeat_encode(mav_type, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0))

    def param_set(self, name: bytes = b"K_1", value: float = 250.0, target=(1, 1)) -> bytes:
        return self.send(self.codec.param_set_encode(*target, name, value, mavlink2.MAV_PARAM_TYPE_REAL32))

    def heard_anything(self, wait_s: float = 0.05) -> bool:
        self.sock.settimeout(wait_s)
        try:
            return len(self.sock.recv(65535)) > 0
        except (socket.timeout, BlockingIOError):
            return False

    def close(self) -> None:
        self.sock.close()


class Sink:
    """A started `MavlinkSink` on `url`, fed synthetic ticks; `address` is where its link listens."""

    def __init__(self, url: str, key: bytes | None = None):
        self.gains = FakeGains()
        self.sink = MavlinkSink(url, key=key)
        self.sink.on_start(run_info(self.gains, DT_S, 100_000))
        self.address = ("127.0.0.1", int(self.sink._link.local_address.rpartition(":")[2]))
        self.k = 0
        self._tick = Tick()

    def tick(self) -> None:
        time.sleep(LOOPBACK_WAIT_S)
        self.sink.on_tick(synthetic_tick(self._tick, self.k, DT_S))
        self.k += 1

    def tick_until(self, counted: int) -> None:
        """Tick until `received` reaches `counted` (at most WAIT_TICKS ticks), then once more."""
        for _ in range(WAIT_TICKS):
            if self.sink.stats.received >= counted:
                break
            self.tick()
        self.tick()
        assert self.sink.stats.received == counted, self.sink.stats

    @property
    def stats(self):
        return self.sink.stats

    def requested(self) -> list[tuple[str, float]]:
        return [(name, value) for name, value, _ in self.gains.requests]

    def close(self) -> None:
        self.sink.on_end(Outcome("completed", "", self.k))


@pytest.fixture
def closing():
    """Closes whatever the test opened (peers and sinks), last first."""
    opened = []
    yield opened.append
    for thing in reversed(opened):
        thing.close()


def open_pair(url: str, closing):
    sink = Sink(url)
    closing(sink)
    kind = "tcp" if url.startswith("tcp") else "udp"

    def peer():
        p = Peer(kind, sink.address)
        closing(p)
        return p
    return sink, peer


WAITING = ["udpin:127.0.0.1:0", "udp:127.0.0.1:0", "tcpin:127.0.0.1:0"]


@pytest.mark.parametrize("url", WAITING[:2])
def test_udp_first_gcs_heartbeat_wins_and_a_later_sender_is_counted_and_dropped(url, closing):
    sink, peer = open_pair(url, closing)
    first, later = peer(), peer()
    first.heartbeat()
    sink.tick_until(1)
    assert sink.sink.peer == first.name
    later.heartbeat()  # a GCS heartbeat too, but second
    later.param_set(b"K_1", 250.0)
    sink.tick_until(3)
    assert sink.sink.peer == first.name
    assert (sink.stats.untrusted, sink.requested()) == (2, [])
    first.param_set(b"K_2", 123.5)
    sink.tick_until(4)
    assert sink.requested() == [("K_2", 123.5)] and sink.stats.handled == 2
    # telemetry goes to the peer alone
    assert first.heard_anything() and not later.heard_anything()


def test_tcpin_first_gcs_heartbeat_wins_and_the_next_connection_is_counted_and_dropped(closing):
    sink, peer = open_pair("tcpin:127.0.0.1:0", closing)
    first = peer()
    first.heartbeat()
    sink.tick_until(1)
    assert sink.sink.peer == first.name
    first.param_set(b"K_2", 123.5)
    sink.tick_until(2)
    assert sink.requested() == [("K_2", 123.5)]
    later = peer()  # waits in the listener's backlog while the first is connected
    later.heartbeat()
    later.param_set(b"K_1", 250.0)
    first_name = first.name
    first.close()
    sink.tick_until(4)  # the first's close is seen, then the later connection accepted and read
    assert sink.sink.peer == first_name
    assert (sink.stats.untrusted, sink.requested()) == (2, [("K_2", 123.5)])
    sink.tick()
    assert not later.heard_anything()  # telemetry goes to the peer alone, not to the next connection


@pytest.mark.parametrize("url", WAITING)
def test_a_first_packet_that_is_not_a_gcs_heartbeat_picks_no_peer(url, closing):
    """A fixed-wing's heartbeat and a PARAM_SET come first, from one sender: both are counted and dropped
    and the link still waits; the first GCS heartbeat then picks its sender (on tcpin, the same connection,
    the only one the link has)."""
    sink, peer = open_pair(url, closing)
    impostor = peer()
    impostor.param_set(b"K_1", 250.0)
    impostor.heartbeat(mavlink2.MAV_TYPE_FIXED_WING)
    impostor.heartbeat(mavlink2.MAV_TYPE_QUADROTOR)
    sink.tick_until(3)
    assert sink.sink.peer is None
    assert (sink.stats.untrusted, sink.stats.handled, sink.requested()) == (3, 0, [])
    station = impostor if url.startswith("tcpin") else peer()
    station.heartbeat()
    station.param_set(b"K_3", 99.0)
    sink.tick_until(5)
    assert sink.sink.peer == station.name
    assert sink.requested() == [("K_3", 99.0)] and sink.stats.untrusted == 3


# --- targets ---------------------------------------------------------------------------------------------

def test_messages_for_another_system_or_component_are_not_served(closing):
    """The sink is system 1, component 1: a command or a PARAM_SET to (1, 42) or (42, 1) is handled as a
    message (it came from the peer) but not served: no request, no COMMAND_ACK. (0, 0), the broadcast, and
    (1, 1) are served."""
    sink, peer = open_pair("udpin:127.0.0.1:0", closing)
    station = peer()
    station.heartbeat()
    sink.tick_until(1)
    codec = station.codec
    for target in ((1, 42), (42, 1)):
        station.param_set(b"K_1", 250.0, target)
        station.send(codec.command_long_encode(*target, mavlink2.MAV_CMD_GET_HOME_POSITION, 0, 0, 0, 0, 0, 0, 0, 0))
    sink.tick_until(5)
    assert sink.stats.handled == 5 and sink.requested() == []
    acks = _acks(station)
    assert acks == []
    for target, value in (((0, 0), 10.0), ((1, 1), 11.0)):
        station.param_set(b"K_1", value, target)
        station.send(codec.command_long_encode(*target, mavlink2.MAV_CMD_GET_HOME_POSITION, 0, 0, 0, 0, 0, 0, 0, 0))
    sink.tick_until(9)
    assert sink.requested() == [("K_1", 10.0), ("K_1", 11.0)]
    assert [a.command for a in _acks(station)] == [mavlink2.MAV_CMD_GET_HOME_POSITION] * 2


def _acks(station: Peer) -> list:
    """The COMMAND_ACKs that have reached `station` so far."""
    parser = mavlink2.MAVLink(None)
    parser.robust_parsing = True
    got = []
    station.sock.setblocking(False)
    while True:
        try:
            data = station.sock.recv(65535)
        except BlockingIOError:
            break
        got += [m for m in parser.parse_buffer(data) or [] if m.get_type() == "COMMAND_ACK"]
    return got


# --- signing ---------------------------------------------------------------------------------------------

def test_a_replayed_signed_packet_is_dropped(tmp_path, closing):
    """With a key, a signed PARAM_SET is served once: the same bytes again (from the station or from another
    port, as a listener on the path would replay them), the same bytes with another link id (the signature
    covers it, so it no longer checks) and a packet signed with an older timestamp of the same stream are
    counted in `unsigned` and dropped; a new packet of the stream is served."""
    (tmp_path / "key").write_text("correct horse battery staple\n")
    key = load_key(tmp_path / "key")
    sink = Sink("udpin:127.0.0.1:0", key=key)
    closing(sink)
    station, listener = Peer("udp", sink.address, key=key), Peer("udp", sink.address)
    closing(station)
    closing(listener)
    station.heartbeat()
    captured = station.param_set(b"K_1", 200.0)
    sink.tick_until(2)
    assert sink.sink.peer == station.name and sink.requested() == [("K_1", 200.0)]
    assert captured[2] & mavlink2.MAVLINK_IFLAG_SIGNED  # a signed packet
    station.send_bytes(captured)
    listener.send_bytes(captured)
    relinked = bytearray(captured)
    relinked[-13] ^= 0x01  # the same packet on another link id: a new stream, but the signature covers it
    listener.send_bytes(bytes(relinked))
    sink.tick_until(5)
    assert sink.requested() == [("K_1", 200.0)] and sink.stats.unsigned == 3
    station.codec.signing.timestamp -= 1_000  # 10 ms back: older than the stream's last packet
    station.param_set(b"K_2", 201.0)
    sink.tick_until(6)
    assert sink.requested() == [("K_1", 200.0)] and sink.stats.unsigned == 4
    station.codec.signing.timestamp += 2_000  # ahead again: a new packet of the stream
    station.param_set(b"K_3", 202.0)
    sink.tick_until(7)
    assert sink.requested() == [("K_1", 200.0), ("K_3", 202.0)] and sink.stats.unsigned == 4
