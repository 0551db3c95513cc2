"""How the sink counts and recovers from bytes that do not parse, and keeps its reading budget, with real
MAVLink 2 packets over real sockets on 127.0.0.1.

The oracle is the rule of the sink's docstring (`cosim.sinks.mavlink_sink`): every packet that does not
parse (a bad CRC, a parser that gives up) counts once in `unparseable` and the run goes on; a UDP datagram
is parsed on its own, so bytes left over from one (here one stray magic byte, 0xFD, which starts a header
that never completes) are counted once and dropped and never swallow the next datagram; a stream link
(tcpin) keeps a packet that arrives in two reads; a paced run reads its traffic within its time allowance,
tick after tick; the datagrams the kernel drops are counted once; the message cap is per tick a call
covers; a read past its allowance is a debt that the next polls repay by not reading.
Each test counts what it sent and expects those counts.
"""

from __future__ import annotations

import dataclasses
import time

import pytest

from cosim.observer import Tick
from cosim.sinks.mavlink_signing import SigningCodec
from cosim.sinks.mavlink_sink import MAX_MESSAGES_PER_TICK, MavlinkSink
from test_mavlink_sink import FakeGains, run_info
from test_mavlink_trust import (DT_S, LOOPBACK_WAIT_S, WAIT_TICKS, Peer, Sink,  # noqa: F401 - closing: a fixture
                                closing, open_pair)


def _bad_crc(packet: bytes) -> bytes:
    """`packet` with its CRC's last byte flipped: a packet that must not parse."""
    return packet[:-1] + bytes([packet[-1] ^ 0xFF])


def _station(url: str, closing):
    sink, peer = open_pair(url, closing)
    station = peer()
    station.heartbeat()
    sink.tick_until(1)
    assert sink.sink.peer == station.name
    return sink, station


def test_each_packet_that_fails_its_crc_counts_once_in_unparseable(closing):
    """A datagram of a good PARAM_SET then a bad copy: the first is served, the copy counts 1; a datagram of
    one bad packet counts 1 more."""
    sink, station = _station("udpin:127.0.0.1:0", closing)
    good = station.codec.param_set_encode(1, 1, b"K_1", 250.0, 9).pack(station.codec)
    station.send_bytes(good + _bad_crc(good))
    sink.tick_until(2)
    assert (sink.stats.unparseable, sink.requested()) == (1, [("K_1", 250.0)])
    station.send_bytes(_bad_crc(good))
    station.heartbeat()  # a datagram after it, so that the test knows the bad one was read
    sink.tick_until(3)
    assert sink.stats.unparseable == 2 and sink.stats.handled == 3


def test_a_byte_left_over_in_a_datagram_is_counted_and_never_swallows_the_next(closing):
    """A PARAM_SET followed by one 0xFD (a header begun): served, the byte counts 1 and is dropped; the next
    datagram, a PARAM_SET, is served."""
    sink, station = _station("udpin:127.0.0.1:0", closing)
    codec = station.codec
    station.send_bytes(codec.param_set_encode(1, 1, b"K_1", 250.0, 9).pack(codec) + b"\xfd")
    sink.tick_until(2)
    assert (sink.stats.unparseable, sink.requested()) == (1, [("K_1", 250.0)])
    station.param_set(b"K_2", 123.5)
    sink.tick_until(3)
    assert sink.requested() == [("K_1", 250.0), ("K_2", 123.5)] and sink.stats.unparseable == 1


def test_a_stream_link_keeps_a_packet_that_arrives_in_two_reads(closing):
    """On tcpin a PARAM_SET sent as its first 7 bytes, read on a tick of its own, then the rest, is served
    and nothing counts as unparseable."""
    sink, station = _station("tcpin:127.0.0.1:0", closing)
    packet = station.codec.param_set_encode(1, 1, b"K_3", 99.0, 9).pack(station.codec)
    station.send_bytes(packet[:7])
    for _ in range(3):
        sink.tick()
    assert sink.stats.received == 1  # the half packet is no message yet
    station.send_bytes(packet[7:])
    sink.tick_until(2)
    assert sink.requested() == [("K_3", 99.0)] and sink.stats.unparseable == 0


def test_a_parser_that_raises_counts_once_and_the_link_goes_on(closing, monkeypatch):
    """pymavlink's parser raising on a datagram (stood in for by a parser that raises on b"boom") counts 1
    in `unparseable`, on top of a bad-CRC packet's 1, and the next packet is served."""
    parse_buffer = SigningCodec.parse_buffer

    def raising(codec, data):
        if data == b"boom":
            raise ValueError("a parser that gives up")
        return parse_buffer(codec, data)

    monkeypatch.setattr(SigningCodec, "parse_buffer", raising)
    sink, station = _station("udpin:127.0.0.1:0", closing)
    good = station.codec.param_set_encode(1, 1, b"K_1", 250.0, 9).pack(station.codec)
    station.send_bytes(_bad_crc(good))
    station.send_bytes(b"boom")
    station.param_set(b"K_2", 123.5)
    sink.tick_until(2)
    assert (sink.stats.unparseable, sink.requested()) == (2, [("K_2", 123.5)])


class PacedSink(Sink):
    """`Sink` on a run paced at real time (speed 1), whose polls have a finite allowance."""

    def __init__(self, url: str):
        self.gains = FakeGains()
        self.sink = MavlinkSink(url)
        self.sink.on_start(dataclasses.replace(run_info(self.gains, DT_S, 100_000), speed=1.0))
        self.address = ("127.0.0.1", int(self.sink._link.local_address.rpartition(":")[2]))
        self.k = 0
        self._tick = Tick()


def test_a_paced_run_reads_within_its_allowance(closing):
    """At real time (speed 1) a GCS heartbeat and a PARAM_SET are read within the allowance of the ticks
    (`poll_allowance_s`: POLL_SHARE of a 10 ms tick, far above a loopback read) and served."""
    sink = PacedSink("udpin:127.0.0.1:0")
    closing(sink)
    station = Peer("udp", sink.address)
    closing(station)
    station.heartbeat()
    station.param_set(b"K_2", 123.5)
    sink.tick_until(2)
    assert sink.sink.peer == station.name and sink.requested() == [("K_2", 123.5)]
    for _ in range(5):
        sink.tick()
    station.param_set(b"K_3", 99.0)  # later ticks have their allowance too: no debt is left behind
    sink.tick_until(3)
    assert sink.requested() == [("K_2", 123.5), ("K_3", 99.0)]


def test_the_datagrams_the_kernel_drops_count_once_in_received_and_over_budget(closing):
    """A burst larger than the socket's receive buffer, sent before the sink reads: the kernel's count of
    the dropped datagrams (`mavlink_transport`'s `dropped`) goes into `received` and `over_budget` once,
    however many ticks follow, so `received = handled + untrusted + unsigned + over_budget` holds (the
    docstring's rule). The datagrams are 3000 zero bytes: unparseable, no message; the kernel's count rides
    on the first datagram queued after the drops, the heartbeat, so the test ticks until it is handled."""
    sink, station = _station("udpin:127.0.0.1:0", closing)
    if not sink.sink._link._counts_drops:
        pytest.skip("no SO_RXQ_OVFL here: drops are not counted (mavlink_transport's stated limit)")
    for _ in range(2_000):  # 3 kB each in a ~0.2 MB buffer: most are dropped
        station.send_bytes(bytes(3000))
    station.heartbeat()
    for _ in range(WAIT_TICKS):
        sink.tick()
        if sink.stats.handled == 2:
            break
    for _ in range(3):
        sink.tick()
    stats = sink.stats
    dropped = sink.sink._link.dropped
    assert dropped > 0 and stats.over_budget == dropped
    assert stats.received == stats.handled + stats.untrusted + stats.unsigned + stats.over_budget


def test_a_call_covering_two_ticks_handles_twice_the_messages_of_one(closing):
    """The budget is per tick covered (docstring: `MAX_MESSAGES_PER_TICK` trusted messages a tick): one
    datagram of 2 * MAX_MESSAGES_PER_TICK + 6 GCS heartbeats, read by a call covering two ticks (a block's
    read), has 2 * MAX_MESSAGES_PER_TICK handled and 6 counted over budget."""
    sink, station = _station("udpin:127.0.0.1:0", closing)
    codec = station.codec
    n = 2 * MAX_MESSAGES_PER_TICK + 6
    station.send_bytes(b"".join(codec.heartbeat_encode(6, 8, 0, 0, 0).pack(codec) for _ in range(n)))
    time.sleep(LOOPBACK_WAIT_S)
    before = sink.stats.handled
    sink.sink._poll(2)
    assert (sink.stats.handled - before, sink.stats.over_budget) == (2 * MAX_MESSAGES_PER_TICK, 6)


def test_a_read_past_its_allowance_is_a_debt_the_next_polls_repay(closing, monkeypatch):
    """The docstring's debt rule, on a clock the test sets: at real time a tick's allowance is POLL_SHARE *
    10 ms = 1 ms. The first poll's read takes 8.5 ms (the clock jumps), 7.5 ms beyond its allowance: the next
    7 polls (1 ms each repays, -6.5 .. -0.5 ms left) read nothing, the 9th reads (0.5 ms left), the 10th
    too."""
    from cosim.sinks import mavlink_sink

    sink = PacedSink("udpin:127.0.0.1:0")
    closing(sink)
    now = [0.0, 0.0]  # the first poll's start and its first deadline check; then the clock reads 8.5 ms

    def perf_counter() -> float:
        return now.pop(0) if now else 0.0085

    reads = []
    monkeypatch.setattr(mavlink_sink, "time", type("Clock", (), {"perf_counter": staticmethod(perf_counter)}))
    monkeypatch.setattr(sink.sink._link, "receive", lambda: reads.append(poll) or None)
    for poll in range(1, 11):
        sink.sink._poll(1)
    assert reads == [1, 9, 10]
