"""The records of ground requests stay bounded under any stream (`cosim.records`): 100,000 gain requests and
100,000 repositions, accepted and refused mixed, leave the first and the last `RECORDS_KEPT` of each kind,
the right ones, and counts that add up to what was sent; the memory they hold does not grow with the stream."""

from __future__ import annotations

import tracemalloc

import pytest

from controller import RiseGains
from controller.outer_loop import Task
from cosim.gains import ControllerGains, gain_ranges, nominal_input_gain
from cosim.records import RECORDS_KEPT, CappedLog
from cosim.tasks import TaskRequests

N_REQUESTS = 100_000
N = RECORDS_KEPT


def test_a_capped_log_keeps_the_first_and_last_n_and_counts_the_rest():
    log = CappedLog(3)
    for i in range(10):
        log.add(i)
    assert log.items() == [0, 1, 2, 7, 8, 9] and log.count == 10 and log.unrecorded == 4
    short = CappedLog(3)
    for i in range(5):
        short.add(i)
    assert short.items() == [0, 1, 2, 3, 4] and short.unrecorded == 0  # nothing dropped below 2 n


def _gain_stream(gains: ControllerGains, start: int, stop: int) -> None:
    """Request i: K_1 = 100 + i % 500 (inside K's range at 1 kHz, 33.2 to 987) when i % 3, else 1e30
    (refused); applied in threes, before tick i // 3."""
    for i in range(start, stop):
        gains.request("K_1", 100.0 + i % 500 if i % 3 else 1e30, f"gcs{i}")
        if i % 3 == 2:
            gains.apply(i // 3)


@pytest.mark.slow
def test_100000_gain_requests_keep_the_first_and_last_of_each_kind():
    gains = ControllerGains(RiseGains.paper(), gain_ranges(1e-3, nominal_input_gain()))
    _gain_stream(gains, 0, N_REQUESTS)
    gains.apply(N_REQUESTS // 3 + 1)
    records = gains.changes
    accepted = [c for c in records if c.outcome == "accepted"]
    refused = [c for c in records if c.outcome == "refused"]
    assert len(accepted) == len(refused) == 2 * N  # at the cap, whatever the stream's length
    n_refused = len(range(0, N_REQUESTS, 3))
    assert gains.refused_unrecorded == n_refused - 2 * N
    assert gains.accepted_unrecorded == (N_REQUESTS - n_refused) - 2 * N
    # the right ones: the sender names the request's index, which is independent of the records' code
    accepted_i = [i for i in range(N_REQUESTS) if i % 3]
    refused_i = list(range(0, N_REQUESTS, 3))
    assert [c.sender for c in accepted] == [f"gcs{i}" for i in accepted_i[:N] + accepted_i[-N:]]
    assert [c.sender for c in refused] == [f"gcs{i}" for i in refused_i[:N] + refused_i[-N:]]
    assert [int(c.sender[3:]) for c in records] == sorted(int(c.sender[3:]) for c in records)  # as made
    last = accepted[-1]
    assert last.after == 100.0 + accepted_i[-1] % 500 and gains.get("K_1") == last.after  # in force at the end


@pytest.mark.slow
def test_100000_repositions_keep_the_first_and_last_of_each_kind():
    tasks = TaskRequests(Task(), 45.0, 7.0, 0.0)
    _reposition_stream(tasks, 0, N_REQUESTS)
    records = tasks.changes
    accepted = [r for r in records if r.accepted]
    refused = [r for r in records if not r.accepted]
    assert len(accepted) == len(refused) == 2 * N
    assert tasks.accepted_unrecorded == tasks.refused_unrecorded == N_REQUESTS // 2 - 2 * N
    odd, even = list(range(1, N_REQUESTS, 2)), list(range(0, N_REQUESTS, 2))
    assert [r.k for r in accepted] == odd[:N] + odd[-N:]  # applied before tick i: k names the request
    assert [r.k for r in refused] == even[:N] + even[-N:]
    assert tasks.task.centre_north_m == pytest.approx(accepted[-1].north_m)


def _reposition_stream(tasks: TaskRequests, start: int, stop: int) -> None:
    """Request i: a point 0 to 900 m north of home at 60 m (accepted) when i is odd, else at 20 m above home
    (refused: the band is 30-300 m); applied before tick i."""
    for i in range(start, stop):
        tasks.reposition(45.0 + (i % 10) * 1e-3, 7.0, 60.0 if i % 2 else 20.0)
        tasks.apply(i)


@pytest.mark.slow
def test_memory_held_by_the_records_stays_flat():
    """The memory traced after 1,000 requests and after 21,000 differs by less than 4 kB: flat. (Each record
    kept costs ~0.2 kB, so the 20,000 more requests kept would be ~4 MB; 4 kB leaves room for the allocator's
    and tracemalloc's own bookkeeping.)"""
    tasks = TaskRequests(Task(), 45.0, 7.0, 0.0)
    tracemalloc.start()
    try:
        _reposition_stream(tasks, 0, 1_000)
        early, _ = tracemalloc.get_traced_memory()
        _reposition_stream(tasks, 1_000, 21_000)
        late, _ = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert abs(late - early) < 4096, (early, late)
    assert len(tasks.changes) == 4 * N


def test_the_summary_lines_count_the_unrecorded_requests():
    from cosim.analysis.holds import outer_lines
    from cosim.analysis.metrics import _gain_request_lines

    kept = [{"outcome": "accepted"}] * 40 + [{"outcome": "refused"}] * 3
    summary = {"gain_changes": kept, "accepted_gain_changes_unrecorded": 960, "refused_gain_changes_unrecorded": 0,
               "hold": None, "loiter": None, "repositions": [{"accepted": True}] * 40 + [{"accepted": False}] * 40,
               "accepted_repositions_unrecorded": 2418, "refused_repositions_unrecorded": 7}
    assert _gain_request_lines(summary) == ["gain requests: 1000 accepted, 3 refused (960 counted, not recorded)"]
    assert outer_lines(summary) == ["repositions: 2458 flown, 47 refused (2425 counted, not recorded)"]
