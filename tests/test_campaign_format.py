"""The campaign summary's printed form and its JSON-ready fields (`cosim.campaign.report`), on summaries and
tables written out here. The expected text is the layout of `format_campaign` written out by hand: a line per
controller (counts, the failure rate and its Wilson interval in percent to 0.1), a header, a row per metric
(name in 46 characters, four cells of 11 with `-` for no value, `.3e` otherwise, then the missing count), and
the worst flights (id in 18, status in 10, the reason cut at 60 in 62, the refly command)."""

from __future__ import annotations

import json
import math

import numpy as np

from cosim.campaign.report import format_campaign, summarize_campaign, wilson_interval
from cosim.slots import OUTPUT_NAMES


def _stats(mean, median, p95, maximum, n_missing):
    return {"n": 3, "n_missing": n_missing, "mean": mean, "median": median, "p95": p95, "max": maximum}


SUMMARY = {
    "controllers": {
        "adaptive": {"flights": 4, "completed": 2, "diverged": 1, "error": 1, "failure_rate": 0.5,
                     "failure_rate_wilson95": [0.25, 0.75],
                     "metrics": {"rms_error.pitch_rate": _stats(1.5e-3, 1.25e-3, 2e-3, 2.5e-3, 0),
                                 "gust_settling_s": _stats(None, None, None, None, 2)}},
        "robust": {"flights": 0, "completed": 0, "diverged": 0, "error": 0, "failure_rate": None,
                   "failure_rate_wilson95": [0.0, 1.0], "metrics": {}},
    },
    "worst": [{"id": "3:adaptive", "status": "diverged", "reason": "r" * 59 + "XYZ",
               "refly": "cosim fly --from-case out 3:adaptive"}],
}

EXPECTED = "\n".join([
    "controller adaptive: 4 flights, 2 completed, 1 diverged, 1 error; failure rate 50.0 % (95 % Wilson 25.0-75.0 %)",
    "  metric" + " " * 40 + "       mean     median        p95        max",
    "  rms_error.pitch_rate" + " " * 26 + "  1.500e-03  1.250e-03  2.000e-03  2.500e-03",
    "  gust_settling_s" + " " * 31 + "          -          -          -          -  (2 without a value)",
    "controller robust: 0 flights, 0 completed, 0 diverged, 0 error; failure rate - (95 % Wilson 0.0-100.0 %)",
    "  metric" + " " * 40 + "       mean     median        p95        max",
    "worst 1:",
    "  3:adaptive        diverged  " + "r" * 59 + "X" + "  " + "cosim fly --from-case out 3:adaptive",
])


def test_the_printed_summary_is_the_documented_layout():
    assert format_campaign(SUMMARY) == EXPECTED


def _columns(statuses, steady_state=True):
    """A table as the store gives it (numpy arrays; strings as object arrays, pyarrow's `to_numpy`), with an
    integer and a string input; the steady-state error columns left out when `steady_state` is False."""
    n = len(statuses)
    columns = {"id": np.array([f"{i}:a" for i in range(n)], dtype=object), "index": np.arange(n),
               "case": np.arange(n), "controller": np.array(["a"] * n, dtype=object),
               "status": np.array(statuses, dtype=object),
               "reason": np.array([f"why {i}" for i in range(n)], dtype=object),
               "seed": np.arange(n), "sim_time_s": np.full(n, 2.0),
               "turns": np.arange(10, 10 + n), "airframe": np.array([f"frame{i}" for i in range(n)], dtype=object),
               "rms_error.pitch_rate": np.linspace(1e-3, 2e-3, n)}
    if steady_state:
        for j, name in enumerate(OUTPUT_NAMES):
            columns[f"max_steady_state_error.{name}"] = np.full(n, 1e-3 * (j + 1))
    return columns


def test_the_summary_names_its_flights_inputs_and_each_worst_flights_reason_and_inputs():
    columns = _columns(["completed", "error", "completed"])
    summary = summarize_campaign(columns, ["turns", "airframe"], ["a"], "out")
    assert summary["flights"] == 3 and summary["inputs"] == ["turns", "airframe"]
    first = summary["worst"][0]
    assert (first["id"], first["status"], first["reason"]) == ("1:a", "error", "why 1")
    assert first["inputs"] == {"turns": 11, "airframe": "frame1"} and type(first["inputs"]["turns"]) is int
    json.dumps(summary)  # JSON-ready: numpy scalars made Python ones


def test_a_controller_with_no_flight_has_no_rate_and_the_whole_unit_interval():
    summary = summarize_campaign(_columns(["completed"]), [], ["a", "b"], "out")
    block = summary["controllers"]["b"]
    assert (block["flights"], block["failure_rate"], block["failure_rate_wilson95"]) == (0, None, [0.0, 1.0])


def test_completed_flights_without_a_steady_state_error_rank_after_the_failures():
    """No steady-state column (or none finite): the completed flights rank as error 0, after the error and the
    divergence, in table order; an error ranks before a divergence whatever its time (here a divergence at
    t = 0 listed first)."""
    columns = _columns(["completed", "diverged", "completed", "error"], steady_state=False)
    columns["sim_time_s"][1] = 0.0
    worst = summarize_campaign(columns, [], ["a"], "out")["worst"]
    assert [w["id"] for w in worst] == ["3:a", "1:a", "0:a", "2:a"]


def test_the_wilson_interval_stays_inside_the_unit_interval_at_the_extremes():
    """At k = 0 and k = n the exact bounds are 0 and 1; the formula's rounding can pass them (at k = n = 16
    the upper end is 1 + 2e-16 before the clip), so the interval is clipped to [0, 1]."""
    for n in range(1, 200):
        for k in (0, n):
            low, high = wilson_interval(k, n)
            assert 0.0 <= low <= high <= 1.0, (k, n)
            assert math.isclose(low if k == 0 else 1.0 - high, 0.0, abs_tol=1e-15), (k, n)
