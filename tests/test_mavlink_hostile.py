"""A hostile peer on 127.0.0.1 during a flight: the summary stays the same-seed baseline's, the link's
counters add up, and memory stays bounded.

Every loop is bounded (one burst per tick of a 1 s flight of the paper plant at full speed). From the
trusted ground station: random bytes, PARAM_SETs outside their range (NaN, +-inf, a denormal, huge, just
past a bound), and floods of COMMAND_LONG, COMMAND_INT and PARAM_REQUEST_LIST packed many to a datagram.
From a second, untrusted port: PARAM_SETs inside the range, which would change the flight if taken.
"""

from __future__ import annotations

import math
import socket
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

from cosim.analysis.metrics import summarize
from cosim.config import FlightConfig
from cosim.flight import fly
from cosim.records import RECORDS_KEPT
from cosim.sinks.mavlink_sink import MAX_MESSAGES_PER_TICK, MavlinkSink
from test_mavlink_sink import GroundStation, PeerAction, garbage_datagrams

pytestmark = pytest.mark.slow
"""The test flies a baseline and a flight under attack, paced in real time."""

BAD_VALUES = (math.nan, math.inf, -math.inf, 1e-40, 3e38, -1.0, 0.0, 1e30, 988.0)
"""988 is past every gain's upper bound at 1 kHz (K 823.2, BETA 750, LAMBDA 850, GAMMA 176)."""
FLOOD = 40
"""Messages packed into one flood datagram: more than the sink takes in a tick (MAX_MESSAGES_PER_TICK)."""
WALL_FIELDS = ("wall_s", "realtime_factor")


class Attack:
    """At every tick from 1 on: one burst, 3 datagrams from the station and 1 from the intruder (the sink
    reads up to 8 a tick, so every datagram is read); counts what it sent."""

    def __init__(self, seed: int):
        self.rng = np.random.default_rng(seed)
        self.garbage = iter(garbage_datagrams(seed, 10_000))
        self.intruder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.intruder.bind(("127.0.0.1", 0))
        self.sets = self.floods = self.untrusted = 0

    def __call__(self, station: GroundStation) -> None:
        codec, k = station.codec, self.sets + self.floods
        station.port.sendto(next(self.garbage), station.sink_address)
        name = (b"K_1", b"BETA_2", b"LAMBDA_3", b"GAMMA")[k % 4]
        value = BAD_VALUES[k % len(BAD_VALUES)]
        station.send(codec.param_set_encode(1, 1, name, value, mavlink2.MAV_PARAM_TYPE_REAL32))
        self.sets += 1
        kind = k % 3
        flood = b"".join(self._pack(codec, kind) for _ in range(FLOOD))
        station.port.sendto(flood, station.sink_address)
        self.floods += 1
        good = codec.param_set_encode(1, 1, b"K_1", 250.0, mavlink2.MAV_PARAM_TYPE_REAL32).pack(codec)
        self.intruder.sendto(good, station.sink_address)
        self.untrusted += 1

    @staticmethod
    def _pack(codec, kind: int) -> bytes:
        if kind == 0:
            message = codec.command_long_encode(1, 1, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        elif kind == 1:
            message = codec.command_int_encode(1, 1, 0, mavlink2.MAV_CMD_DO_REPOSITION, 0, 0, 0, 0, 0, 0, 0, 0, 0)
        else:
            message = codec.param_request_list_encode(1, 1)
        data = message.pack(codec)
        codec.seq = (codec.seq + 1) % 256
        return data


class PerTickSink(MavlinkSink):
    """The sink called after every tick (a cadence of 1): it reads the link once per tick, as the attack's
    one burst per tick assumes (the loop hands the plain sink a call per stream period, 20 ticks)."""

    def on_start(self, run) -> None:
        super().on_start(run)
        self.cadence_ticks = 1


def resident_bytes() -> int:
    """This process's resident set now (Linux /proc; 0 elsewhere, which makes the memory check vacuous)."""
    status = Path("/proc/self/status")
    if not status.exists():
        return 0
    line = next(line for line in status.read_text().splitlines() if line.startswith("VmRSS:"))
    return int(line.split()[1]) * 1024


def comparable(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in WALL_FIELDS + (
        "gain_changes", "refused_gain_changes_unrecorded", "repositions", "refused_repositions_unrecorded",
        "accepted_gain_changes_unrecorded", "accepted_repositions_unrecorded")}


def test_a_hostile_peer_changes_nothing_and_is_counted():
    config = FlightConfig(plant="paper", duration_s=1.0, steady_window_s=0.5, speed=0.0)
    station = GroundStation()
    try:
        baseline = fly(config, [MavlinkSink(station.url)])
        attack = Attack(seed=3)
        sink = PerTickSink(station.url)
        before = peak = resident_bytes()

        def attack_and_measure(peer: GroundStation) -> None:
            nonlocal peak
            peer.received.clear()  # the test's station keeps what it hears; not the sink's memory
            attack(peer)
            if attack.floods % 100 == 0:
                peak = max(peak, resident_bytes())

        hostile = fly(config, [PeerAction(station, 1, attack_and_measure, every_tick=True), sink])
        peak = max(peak, resident_bytes())
    finally:
        station.close()
        attack.intruder.close()
    clean = summarize(baseline.recording, config, baseline.wall_s)
    attacked = summarize(hostile.recording, config, hostile.wall_s)
    assert comparable(attacked) == comparable(clean)  # same seed: the same flight, figure for figure
    assert all(c["outcome"] == "refused" for c in attacked["gain_changes"])
    stats = sink.stats
    print(f"hostile flight: {attack.sets} bad sets, {attack.floods} floods, {attack.untrusted} untrusted; "
          f"counters {stats}; resident memory growth {(peak - before) / 1e6:.1f} MB")
    # counters add up: every parsed message was handled or dropped for one stated reason
    assert stats.received == stats.handled + stats.untrusted + stats.unsigned + stats.over_budget
    assert stats.untrusted == attack.untrusted and stats.unsigned == 0
    # each flood datagram carries FLOOD messages of which the tick takes MAX_MESSAGES_PER_TICK minus the
    # station's other message of that tick (the bad PARAM_SET is read first)
    assert stats.over_budget == attack.floods * (FLOOD + 1 - MAX_MESSAGES_PER_TICK)
    commands = sum(1 for i in range(attack.floods) if i % 3 != 2) * (MAX_MESSAGES_PER_TICK - 1)
    # refused: every bad PARAM_SET, and every command taken (none is ACCEPTED); the random datagrams parse
    # into nothing handled (a valid CRC by chance is ~1e-5 per datagram, and it would also need our target)
    assert stats.refused == attack.sets + commands
    recorded = len(attacked["gain_changes"]) + attacked["refused_gain_changes_unrecorded"]
    assert recorded == attack.sets and len(attacked["gain_changes"]) == 2 * RECORDS_KEPT  # the first and last
    # the DO_REPOSITIONs (lat, lon 0, 0: 9000 km from home) are refused, and their records bounded likewise
    assert not any(r["accepted"] for r in attacked["repositions"])
    assert len(attacked["repositions"]) == 2 * RECORDS_KEPT
    assert peak - before < 20e6  # the bound on memory growth under the flood
