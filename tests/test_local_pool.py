"""The local pool never leaves a caller waiting: whatever a call raises comes back to its future.

An exception that pickles but does not unpickle (its `__init__` takes other arguments than its `args`, the
classic pickle trap) once killed the pool's feeder thread in the parent, and the campaign waited forever.
Each check here has a timeout: a hang fails the test instead of the suite."""

import pickle

import pytest

from cosim.campaign.executors import LocalPool
from cosim.errors import SettingError

TIMEOUT_S = 60.0
"""Far above the call itself (milliseconds) and a spawned worker's start (about a second, numpy imported)."""


class _TwoArguments(Exception):
    def __init__(self, a, b):
        super().__init__(f"{a} and {b}")


def _raise_two_arguments():
    raise _TwoArguments("one", "two")


def _raise_setting_error():
    raise SettingError("gust.start_s", "must come before the flight's end")


def _add(a, b):
    return a + b


def test_a_setting_error_pickles_whole():
    back = pickle.loads(pickle.dumps(SettingError("control_rate_hz", "must be positive")))
    assert (type(back), back.setting, back.problem, str(back)) == (
        SettingError, "control_rate_hz", "must be positive", "control_rate_hz must be positive")


def test_an_exception_that_does_not_unpickle_comes_back_as_its_text_and_the_pool_goes_on():
    pool = LocalPool(1)
    try:
        with pytest.raises(RuntimeError, match="_TwoArguments: one and two"):
            pool.submit(_raise_two_arguments).result(timeout=TIMEOUT_S)
        with pytest.raises(SettingError, match="gust.start_s must come before"):
            pool.submit(_raise_setting_error).result(timeout=TIMEOUT_S)
        assert pool.submit(_add, 2, 3).result(timeout=TIMEOUT_S) == 5
    finally:
        pool.shutdown()


def test_a_call_that_does_not_pickle_fails_its_own_future():
    pool = LocalPool(1)
    try:
        with pytest.raises(Exception):
            pool.submit(_add, lambda: 0, 1).result(timeout=TIMEOUT_S)  # a lambda does not pickle
        assert pool.submit(_add, 1, 1).result(timeout=TIMEOUT_S) == 2
    finally:
        pool.shutdown()
