"""`controller.state`: the slot offsets, the named views of a packed state and the packed gains, against the
layout of the module docstring written out here by hand (n = 8 states, m = 4 outputs, p = 54 parameters)."""

import numpy as np
import pytest

from controller.rise import RiseGains
from controller.state import GAIN_SLOTS, STATE_SLOTS, RiseState, pack_gains, slot_offsets

N, M, P = 8, 4, 54
WIDTHS = {"x_m": N, "y_m": M, "u_m": M, "u_m_rate": M, "e0": M, "e_int": M, "Pi": M, "y_phi_int": M,
          "y_prev_columns": P, "y_rate_e_sum": P, "y_lambda_e_int": P, "phi_hat": P, "phi_norm": 1,
          "abs_e_int": M, "sq_e_int": M, "K": M, "beta": M, "u_last": M}
"""The docstring's slots and sizes, in its order."""


def test_the_offsets_are_the_running_sum_of_the_docstrings_slot_sizes():
    assert [name for name, _ in STATE_SLOTS] == list(WIDTHS)
    starts, at = [], 0
    for width in WIDTHS.values():
        starts.append(at)
        at += width
    offsets = slot_offsets(N, M, P)
    assert offsets.dtype == np.int64
    assert offsets.tolist() == starts + [at]
    assert at == N + 12 * M + 4 * P + 1


def _state(batch: int | None) -> RiseState:
    offsets = tuple(int(o) for o in slot_offsets(N, M, P))
    rows = 1 if batch is None else batch
    data = np.arange(rows * offsets[-1], dtype=float).reshape(rows, offsets[-1])
    return RiseState(0, data, None, offsets, batch is not None)


@pytest.mark.parametrize("batch", [None, 3])
def test_each_named_slot_is_its_own_columns_of_the_data(batch):
    state = _state(batch)
    width = state.offsets[-1]
    start = 0
    for name, size in WIDTHS.items():
        columns = np.arange(start, start + size)
        rows = np.arange(1 if batch is None else batch)[:, None] * width + columns  # data is arange
        got = getattr(state, name)
        if name == "phi_norm":  # a float for one aircraft, (N,) for a batch
            np.testing.assert_array_equal(got, rows[0, 0] if batch is None else rows[:, 0])
            assert isinstance(got, float) == (batch is None)
        else:
            np.testing.assert_array_equal(got, rows[0] if batch is None else rows)
        start += size
    assert state.batch_size == batch


def test_the_packed_gains_are_one_read_only_row_per_aircraft_in_gain_slot_order():
    assert GAIN_SLOTS == ("K", "beta", "Lambda", "Gamma", "phi_bound", "self_tune")
    a = RiseGains(np.array([1.0, 2, 3, 4]), np.array([5.0, 6, 7, 8]), np.array([9.0, 10, 11, 12]), 13.0, 14.0)
    b = RiseGains(np.full(4, 2.0), np.full(4, 3.0), np.full(4, 4.0), 5.0, 6.0, self_tune=True)
    packed = pack_gains([a, b], M)
    assert packed.dtype == np.float64 and packed.shape == (2, 3 * M + 3)
    np.testing.assert_array_equal(packed[0], np.arange(1.0, 15.0).tolist() + [0.0])
    np.testing.assert_array_equal(packed[1], [2.0] * 4 + [3.0] * 4 + [4.0] * 4 + [5.0, 6.0, 1.0])
    assert not packed.flags.writeable
