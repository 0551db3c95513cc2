"""`cosim.gains` as a table: its names, the float32 rounding of every bound, sigma_max(C B), and that an
accepted request changes the gains the loop gets (and only the named entry). The expected values are written
out from the module docstring (13 names, each bound the nearest float32 on the inside of its formula) or come
from numpy's SVD and float32 arithmetic, not from `cosim.gains` itself."""

from __future__ import annotations

import numpy as np
import pytest

from controller import RiseGains
from cosim.gains import (BETA_MIN, BETA_STEP_MAX, GAMMA_MIN, GAMMA_STEP_MAX, K_MIN_OVER_DT, LAMBDA_MIN,
                         LAMBDA_STEP_MAX, LOOP_GAIN_LIMIT, ControllerGains, gain_ranges, nominal_input_gain)

NAMES = ["K_1", "K_2", "K_3", "K_4", "BETA_1", "BETA_2", "BETA_3", "BETA_4",
         "LAMBDA_1", "LAMBDA_2", "LAMBDA_3", "LAMBDA_4", "GAMMA"]
"""The module docstring's names, one per output channel [q, v, p, r] and GAMMA, in that order."""

SIGMA = 2.43
"""sigma_max(C B) of the nominal model, as the module docstring states it."""


def test_names_are_the_thirteen_gains_in_order():
    assert ControllerGains(RiseGains.paper(), gain_ranges(1e-3, SIGMA)).names() == NAMES


@pytest.mark.parametrize("dt_s", [2.0 ** -10, 1e-3, 1.0 / 300.0, 1.0])
def test_every_name_has_a_range_and_each_bound_is_the_nearest_float32_inside_its_formula(dt_s):
    """The formulas of the module docstring's table; "nearest float32 inside": lo is a float32 >= the formula
    and the float32 below lo is < it (hi mirrored), compared in float64. dt = 2^-10 s makes K's lower bound
    (32.421875) and BETA's upper (768) exact float32 numbers, which must stay as they are; dt = 1 s puts the
    upper bounds of BETA, LAMBDA and GAMMA below 1, where rounding inwards means towards 0."""
    ranges = gain_ranges(dt_s, SIGMA)
    assert sorted(ranges) == sorted(NAMES)
    formula = {"K": (K_MIN_OVER_DT * dt_s, LOOP_GAIN_LIMIT / (SIGMA * dt_s)),
               "BETA": (BETA_MIN, BETA_STEP_MAX / dt_s),
               "LAMBDA": (LAMBDA_MIN, LAMBDA_STEP_MAX / dt_s),
               "GAMMA": (GAMMA_MIN, GAMMA_STEP_MAX / dt_s)}
    for name in NAMES:
        lo, hi = formula[name.rpartition("_")[0] or name]
        got = ranges[name]
        assert float(np.float32(got.lo)) == got.lo and float(np.float32(got.hi)) == got.hi, name
        assert got.lo >= lo and float(np.nextafter(np.float32(got.lo), np.float32(-np.inf))) < lo, name
        assert got.hi <= hi and float(np.nextafter(np.float32(got.hi), np.float32(np.inf))) > hi, name
    if dt_s == 2.0 ** -10:
        assert ranges["K_1"].lo == 32.421875 and ranges["BETA_1"].hi == 768.0 and ranges["BETA_1"].lo == 5.0


def test_sigma_is_the_largest_singular_value():
    """Of a given C B: numpy's SVD of a full matrix (its 2-norm differs from the Frobenius norm and the
    largest entry); of the nominal model: the docstring's 2.43 (stated to 3 digits, so to 0.005)."""
    cb = np.array([[1.0, 2.0, 0.0, 0.5], [0.0, -3.0, 1.0, 0.0], [4.0, 0.0, 0.25, 1.0], [0.0, 1.0, 0.0, -2.0]])
    assert nominal_input_gain(cb) == pytest.approx(np.linalg.svd(cb, compute_uv=False)[0], rel=1e-12)
    assert nominal_input_gain() == pytest.approx(SIGMA, abs=0.005)


def test_an_accepted_request_changes_only_its_entry_in_the_gains_the_loop_gets():
    paper = RiseGains.paper()
    gains = ControllerGains(paper, gain_ranges(1e-3, SIGMA))
    gains.request("K_2", 250.0)
    gains.request("GAMMA", 3.5)
    now = gains.apply(0)
    assert now.K.tolist() == [300.0, 250.0, 300.0, 300.1] and now.Gamma == 3.5
    assert now.beta.tolist() == paper.beta.tolist() and now.Lambda.tolist() == paper.Lambda.tolist()
    assert paper.K[1] == 300.03 and paper.Gamma == 2.0  # the starting gains are not changed in place
    assert (gains.get("K_2"), gains.get("GAMMA")) == (250.0, 3.5)
    assert [c.sender for c in gains.changes] == ["", ""]  # no sender given: an empty one


@pytest.mark.parametrize("name", ["K_0", "K_5", "BETA_9", "GAMMA_1", "Q_1", "K1"])
def test_an_unknown_name_is_a_key_error_naming_it(name):
    gains = ControllerGains(RiseGains.paper(), gain_ranges(1e-3, SIGMA))
    with pytest.raises(KeyError) as raised:
        gains.get(name)
    assert raised.value.args == (name,)
