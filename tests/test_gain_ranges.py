"""Gain ranges: derived at the running controller rate, every bound accepted and the float32 just past it
refused, and the records of requests (value asked, before, after, outcome, sender; each kind capped)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller import RiseGains
from cosim.gains import (LOOP_GAIN_LIMIT, ControllerGains, gain_ranges,
                         nominal_input_gain)
from cosim.records import RECORDS_KEPT

NAMES = [f"{p}_{i}" for p in ("K", "BETA", "LAMBDA") for i in range(1, 5)] + ["GAMMA"]
SIGMA = nominal_input_gain()


def past(value: float, direction: float) -> float:
    """The float32 next to `value` towards `direction`: what a ground station sends as 'just past'."""
    return float(np.nextafter(np.float32(value), np.float32(direction)))


@pytest.mark.parametrize("rate_hz", [300.0, 1000.0])
def test_each_bound_is_accepted_and_just_past_it_refused(rate_hz):
    ranges = gain_ranges(1.0 / rate_hz, SIGMA)
    for name in NAMES:
        limits = ranges[name]
        for value, accepted in ((limits.lo, True), (limits.hi, True),
                                (past(limits.lo, 0.0), False), (past(limits.hi, math.inf), False)):
            gains = ControllerGains(RiseGains.paper(), ranges)
            before = gains.get(name)
            assert gains.request(name, value, "test") == (value if accepted else before), (name, value)
            gains.apply(0)
            (change,) = gains.changes
            assert change.outcome == ("accepted" if accepted else "refused"), (name, value)


def test_bounds_are_float32_numbers_and_follow_the_rate():
    for rate_hz in (300.0, 500.0, 1000.0):
        dt_s = 1.0 / rate_hz
        ranges = gain_ranges(dt_s, SIGMA)
        k = ranges["K_1"]
        # K's upper bound is the measured loop-gain limit, rounded down to a float32 (7 digits)
        assert k.hi * SIGMA * dt_s == pytest.approx(LOOP_GAIN_LIMIT, rel=1e-7) and k.hi * SIGMA * dt_s <= LOOP_GAIN_LIMIT
        for limits in ranges.values():
            assert float(np.float32(limits.lo)) == limits.lo and float(np.float32(limits.hi)) == limits.hi
            assert 0.0 < limits.lo < limits.hi
    # at the default 1 kHz the paper's gains are all inside their ranges
    paper, ranges = RiseGains.paper(), gain_ranges(1e-3, SIGMA)
    gains = ControllerGains(paper, ranges)
    assert all(gains.get(name) in ranges[name] for name in NAMES)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e-45, 0.0, -1.0, 3.4e38])
def test_non_numbers_denormals_and_huge_values_are_refused(bad):
    gains = ControllerGains(RiseGains.paper(), gain_ranges(1e-3, SIGMA))
    assert gains.request("LAMBDA_3", bad, "x") == 2.0
    gains.apply(0)
    assert gains.changes[0].outcome == "refused" and gains.get("LAMBDA_3") == 2.0


def test_records_hold_the_request_and_refused_ones_are_capped():
    gains = ControllerGains(RiseGains.paper(), gain_ranges(1e-3, SIGMA))
    gains.request("K_1", 250.0, "255/190@127.0.0.1:14550")
    for i in range(2 * RECORDS_KEPT + 5):
        gains.request("BETA_2", 1e30, "255/190@127.0.0.1:14550")
    gains.apply(7)
    accepted, *refused = gains.changes
    assert (accepted.k, accepted.name, accepted.asked, accepted.before, accepted.after, accepted.outcome,
            accepted.sender) == (7, "K_1", 250.0, 300.0, 250.0, "accepted", "255/190@127.0.0.1:14550")
    assert len(refused) == 2 * RECORDS_KEPT and gains.refused_unrecorded == 5
    assert all((c.asked, c.before, c.after, c.outcome) == (1e30, 81.0, 81.0, "refused") for c in refused)
