"""Pacing under a flood (`cosim.sinks.mavlink_sink`'s poll budget): a real-time JSBSim flight keeps real time
while its trusted ground station floods it with invalid datagrams (random bytes after a MAVLink magic, up to
1400 bytes: one Ethernet frame) and a second port with valid PARAM_SETs, at the rates of the issue that found
the slip (25,500 and 3,200 a second, from another process); what is shed is counted in `over_budget`, and
the tracking figures are the calm flight's.

The sender runs at a lower CPU priority (nice 10): a flood comes from another machine or process, and on a
machine shared with other work the sender's own CPU time (and the kernel's loopback delivery, done in its
sends) would otherwise be taken from the flight, which measures the machine rather than the sink. It floods
once the sink has answered its heartbeat, so that the flood comes from the trusted peer."""

from __future__ import annotations

import socket
import subprocess
import sys

import pytest

from cosim.analysis.metrics import summarize
from cosim.config import FlightConfig
from cosim.flight import fly
from cosim.sinks.mavlink_sink import MavlinkSink
from test_mavlink_hostile import comparable

DURATION_S = 4.0
FLOOD_PER_S = 25_500
REALTIME_TOLERANCE = 0.02
"""The issue's bound on the wall time of a real-time flight, relative. The loop sleeps to absolute deadlines,
so the sleeps' granularity (a wake-up comes late by the timer's slack and the scheduler's latency) does not
add up over the ticks: only the last tick's lateness and the start-up and end of the observers count."""

SENDER = r"""
import os, random, socket, sys, time
from pymavlink.dialects.v20 import common as mavlink2

port, seconds, rate = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
peer, rogue = (socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2))
for s in (peer, rogue):
    s.bind(("127.0.0.1", 0))
codec = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
heartbeat = codec.heartbeat_encode(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(codec)
valid = codec.param_set_encode(1, 1, b"K_1", 250.0, mavlink2.MAV_PARAM_TYPE_REAL32).pack(codec)
rng = random.Random(0)
garbage = [bytes([(0xFD, 0xFE, rng.randrange(256))[i % 3]]) + rng.randbytes(rng.randrange(1400))
           for i in range(1000)]
target = ("127.0.0.1", port)


def send(sock, data):
    try:
        sock.sendto(data, target)
    except OSError:  # the link is not open yet, or has closed
        pass


os.nice(10)
print("ready", flush=True)
peer.settimeout(0.05)
while True:  # heartbeats until the sink answers: this port is then its trusted ground station
    send(peer, heartbeat)
    try:
        peer.recv(65535)
        break
    except OSError:
        pass
start, sent = time.perf_counter(), 0
while time.perf_counter() - start < seconds:
    due = int((time.perf_counter() - start) * rate)
    while sent < due:
        if sent % 2000 == 0:  # the ground station's heartbeat, which makes this port the trusted peer
            send(peer, heartbeat)
        send(peer, garbage[sent % len(garbage)])
        if sent % 8 == 0:
            send(rogue, valid)
        sent += 1
    time.sleep(0.001)
"""


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.mark.slow
def test_a_real_time_flight_keeps_real_time_under_a_flood():
    config = FlightConfig(duration_s=DURATION_S, speed=1.0)  # JSBSim, as the issue flew
    calm = fly(FlightConfig(duration_s=DURATION_S))  # as fast as possible: the same figures
    port = _free_udp_port()
    sink = MavlinkSink(f"udpin:127.0.0.1:{port}")
    sender = subprocess.Popen([sys.executable, "-c", SENDER, str(port), str(DURATION_S + 3.0), str(FLOOD_PER_S)],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert sender.stdout.readline().strip() == "ready"
        flooded = fly(config, [sink])
    finally:
        sender.kill()
        sender.wait()
    stats = sink.stats
    print(f"flooded real-time flight: {flooded.wall_s:.3f} s of wall time for {DURATION_S} s; {stats}")
    assert sink.peer is not None  # the flooding port was the trusted ground station
    # a flood, beyond what the budget lets the sink read (the niced sender may fall behind its rate on a loaded
    # machine): more datagrams were shed, and counted, than read and found unparseable
    assert stats.over_budget > stats.unparseable > 0
    assert stats.received == stats.handled + stats.untrusted + stats.unsigned + stats.over_budget
    assert abs(flooded.wall_s / DURATION_S - 1.0) <= REALTIME_TOLERANCE
    assert comparable(summarize(flooded.recording, config, flooded.wall_s)) == \
        comparable(summarize(calm.recording, config, calm.wall_s))


def test_the_datagrams_the_kernel_drops_unread_are_counted():
    """A burst larger than the socket's receive buffer, left unread: what is read and what the kernel counts
    as dropped add up to what was sent (loopback UDP loses nothing on the way; Linux only)."""
    from cosim.sinks.mavlink_device import parse_device
    from cosim.sinks.mavlink_transport import DatagramTransport

    link = DatagramTransport(parse_device("udpin:127.0.0.1:0"))
    if not link._counts_drops:
        pytest.skip("no SO_RXQ_OVFL here: drops are not counted (mavlink_transport's stated limit)")
    host, port = link.local_address.rsplit(":", 1)
    sent = 20_000  # ~0.3 kB each in a ~0.2 MB buffer: most are dropped
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as peer:
        for i in range(sent):
            peer.sendto(bytes(300), (host, int(port)))
        read = 0
        while link.receive() is not None:
            read += 1
        peer.sendto(b"last", (host, int(port)))  # it carries the count of the drops before it
        assert link.receive() is not None
    link.close()
    assert link.dropped > 0 and read + 1 + link.dropped == sent + 1
