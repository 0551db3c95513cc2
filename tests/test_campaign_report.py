"""The campaign's statistics (`cosim.campaign.report`, read from the table `cosim.campaign.store` assembles,
lost rows included) on synthetic tables made here, against numpy, scipy and the definitions written out.

Oracles: the mean, median and max of the completed flights' finite values are numpy's; the p95 is
numpy's `percentile(method="linear")` and the Hyndman-Fan type 7 formula written out; the 95 % Wilson
interval is scipy's `binomtest(k, n).proportion_ci(method="wilson")`; the worst flights' order is built
here from the report's docstring (errors, divergences earliest first, then the completed by their largest
max|e_i| / bound_i); the information gain of `cosim.campaign.plots` is checked against the binary
entropy in two cases with known answers. Equalities are to 1e-12 relative: the same sums in other orders.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.stats import binomtest

from cosim.analysis.metrics import SETTLE_BOUNDS
from cosim.campaign.plots import information_gain
from cosim.campaign.report import WORST, format_campaign, metric_columns, summarize_campaign, wilson_interval
from cosim.campaign.runner import lost_rows
from cosim.campaign.store import Store
from cosim.slots import OUTPUT_NAMES

INPUT = "gust.magnitude_mps"
SS = [f"max_steady_state_error.{name}" for name in OUTPUT_NAMES]
METRICS = ["rms_error.pitch_rate", "gust_settling_s", *SS]


def flight_row(i: int, controller: str, status: str, rng: np.random.Generator, n_controllers: int = 2) -> dict:
    """A flown flight's row, as `cosim.campaign.work.row_of` makes them: ids, the input, status, metrics."""
    row = {"id": f"{i // n_controllers}:{controller}", "index": i, "case": i // n_controllers,
           "controller": controller, INPUT: float(rng.uniform(2.0, 15.0)), "status": status,
           "reason": "" if status == "completed" else f"diverged at t = {i} s", "seed": i,
           "sim_time_s": float(rng.uniform(0.5, 5.0)), "wall_s": 1.0,
           "rms_error.pitch_rate": float(rng.lognormal(-6.0, 1.0)),
           "gust_settling_s": float(rng.uniform(0.5, 3.0)) if rng.random() < 0.7 else math.nan}
    row.update({name: float(rng.lognormal(-5.0, 1.0)) * bound for name, bound in zip(SS, SETTLE_BOUNDS)})
    return row


def lost(indices: list[int], controller: str) -> list[dict]:
    """`cosim.campaign.runner.lost_rows` of a chunk of these flights (no metrics: the worker died)."""
    flights = [SimpleNamespace(id=f"{i // 2}:{controller}", index=i, case=i // 2, controller=controller,
                               inputs={INPUT: 7.0}) for i in indices]
    return lost_rows(SimpleNamespace(flights=flights), "worker lost 2 time(s): killed")


def columns_of(tmp_path, chunks: list[list[dict]]) -> dict:
    """Write `chunks` with the store and read the assembled table as `cosim campaign` reads it."""
    store = Store(tmp_path)
    store.chunks.mkdir(parents=True)
    for number, rows in enumerate(chunks):
        store.write_chunk(number, rows)
    table = store.table()
    return {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}


def p95_type7(values: np.ndarray) -> float:
    """Hyndman & Fan's type 7: h = (n - 1) 0.95, x_(floor h) + (h - floor h)(x_(floor h + 1) - x_(floor h))."""
    x = np.sort(values)
    h = (len(x) - 1) * 0.95
    lo = int(math.floor(h))
    return float(x[lo] + (h - lo) * (x[min(lo + 1, len(x) - 1)] - x[lo]))


def wilson_scipy(k: int, n: int) -> tuple[float, float]:
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    return ci.low, ci.high


@pytest.fixture
def table(tmp_path):
    """40 flights, 20 cases x controllers 'a' and 'b': of 'a', 3 diverged and 2 lost to a dead worker (their
    rows carry no metrics); 'b' completes every flight. About 30 % of the settling times are NaN."""
    rng = np.random.default_rng(27)
    status = {i: "completed" for i in range(40)}
    status.update({4: "diverged", 10: "diverged", 22: "diverged"})
    rows = [flight_row(i, "ab"[i % 2], status[i], rng) for i in range(40) if i not in (30, 36)]
    # chunked as `cosim.campaign.runner.make_chunks` does: one controller per chunk, so a chunk's indices
    # step by 2 and the assembled table must sort them
    chunks = [[r for r in rows if r["controller"] == label] for label in "ab"] + [lost([30, 36], "a")]
    columns = columns_of(tmp_path, chunks)
    assert list(columns["index"]) == list(range(40))  # by flight index, whatever the chunks
    return columns, rows


def test_the_statistics_are_numpys_over_the_completed_flights_finite_values(table):
    columns, rows = table
    summary = summarize_campaign(columns, [INPUT], ["a", "b"], "out")
    assert metric_columns(columns, [INPUT]) == METRICS  # not ids, seed, inputs, status, sim or wall time
    for label in "ab":
        completed = [r for r in rows if r["controller"] == label and r["status"] == "completed"]
        for name in METRICS:
            values = np.array([r[name] for r in completed])
            finite = values[np.isfinite(values)]
            s = summary["controllers"][label]["metrics"][name]
            assert (s["n"], s["n_missing"]) == (finite.size, values.size - finite.size)
            assert s["mean"] == pytest.approx(np.mean(finite), rel=1e-12)
            assert s["median"] == pytest.approx(np.median(finite), rel=1e-12)
            assert s["p95"] == pytest.approx(np.percentile(finite, 95, method="linear"), rel=1e-12)
            assert s["p95"] == pytest.approx(p95_type7(finite), rel=1e-12)
            assert s["max"] == np.max(finite)
    assert summary["controllers"]["a"]["metrics"]["gust_settling_s"]["n_missing"] > 0  # NaNs were there


def test_failures_lost_rows_and_wilson_intervals(table):
    """'a': 20 flights, 3 diverged and 2 lost (status error, counted as failures, in no statistic); 'b': none
    failed. Both intervals are scipy's Wilson intervals."""
    columns, _ = table
    summary = summarize_campaign(columns, [INPUT], ["a", "b"], "out")
    a, b = summary["controllers"]["a"], summary["controllers"]["b"]
    assert (a["flights"], a["completed"], a["diverged"], a["error"], a["failure_rate"]) == (20, 15, 3, 2, 0.25)
    assert (b["flights"], b["completed"], b["diverged"], b["error"], b["failure_rate"]) == (20, 20, 0, 0, 0.0)
    for block, k in ((a, 5), (b, 0)):
        assert block["failure_rate_wilson95"] == pytest.approx(wilson_scipy(k, 20), rel=1e-12, abs=1e-15)
    assert all(np.isnan(columns["rms_error.pitch_rate"][columns["status"] == "error"]))  # lost: no value
    assert a["metrics"]["rms_error.pitch_rate"]["n"] == 15 and "controller a: 20 flights" in format_campaign(summary)


@pytest.mark.parametrize("k, n", [(0, 1), (1, 1), (0, 12), (12, 12), (1, 3), (7, 40), (500, 1000), (1, 10_000)])
def test_the_wilson_interval_is_scipys(k, n):
    assert wilson_interval(k, n) == pytest.approx(wilson_scipy(k, n), rel=1e-12, abs=1e-15)


def test_no_flight_means_the_whole_unit_interval():
    """n = 0: nothing is known of the rate (scipy refuses n = 0; the report's docstring says [0, 1])."""
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_the_worst_flights_come_in_the_documented_order(tmp_path):
    """One lost flight, two divergences (the later-diverging one first in the table), and completed flights:
    the lost one, the earlier divergence, the later, then the completed by the largest max|e_i| / bound_i,
    largest first, cut at WORST."""
    rng = np.random.default_rng(5)
    rows = [flight_row(i, "a", "completed", rng, n_controllers=1) for i in range(12) if i != 3]
    for r, t in ((rows[1], 4.0), (rows[6], 1.5)):
        r.update(status="diverged", sim_time_s=t)
    lost_row = lost([3], "a")
    lost_row[0].update(id="3:a", case=3)
    columns = columns_of(tmp_path, [rows, lost_row])
    worst = summarize_campaign(columns, [INPUT], ["a"], "out")["worst"]
    completed = [r for r in rows if r["status"] == "completed"]
    by_ratio = sorted(completed, key=lambda r: -max(r[name] / bound for name, bound in zip(SS, SETTLE_BOUNDS)))
    expected = ["3:a", rows[6]["id"], rows[1]["id"]] + [r["id"] for r in by_ratio]
    assert [w["id"] for w in worst] == expected[:WORST]
    assert [w["status"] for w in worst] == ["error", "diverged", "diverged", "completed", "completed"]
    assert worst[0]["refly"] == "cosim fly --from-case out 3:a"


def test_all_failed_one_row_and_all_nan_edge_cases(tmp_path):
    """Every flight of a controller diverged: a failure rate of 1, scipy's interval, no statistic (n = 0, all
    None); one completed row: each statistic is its value (the p95 of one value is that value); a metric that
    is NaN in every completed row: n = 0 and every row counted missing."""
    rng = np.random.default_rng(9)
    rows = [flight_row(i, "x", "diverged", rng, n_controllers=1) for i in range(4)]
    columns = columns_of(tmp_path / "failed", [rows])
    block = summarize_campaign(columns, [INPUT], ["x"], "out")["controllers"]["x"]
    assert (block["failure_rate"], block["completed"]) == (1.0, 0)
    assert block["failure_rate_wilson95"] == pytest.approx(wilson_scipy(4, 4), rel=1e-12)
    assert all(s["n"] == 0 and s["mean"] is None and s["p95"] is None for s in block["metrics"].values())

    one = [flight_row(0, "x", "completed", rng, n_controllers=1)]
    one[0]["gust_settling_s"] = math.nan
    columns = columns_of(tmp_path / "one", [one])
    block = summarize_campaign(columns, [INPUT], ["x"], "out")["controllers"]["x"]
    value = one[0]["rms_error.pitch_rate"]
    s = block["metrics"]["rms_error.pitch_rate"]
    assert (s["n"], s["mean"], s["median"], s["p95"], s["max"]) == (1, value, value, value, value)
    assert block["metrics"]["gust_settling_s"] == {"n": 0, "n_missing": 1, "mean": None, "median": None,
                                                   "p95": None, "max": None}
    assert block["failure_rate_wilson95"] == pytest.approx(wilson_scipy(0, 1), rel=1e-12, abs=1e-15)


def test_the_information_gain_is_the_entropy_it_removes():
    """An input whose upper half fails, exactly: the gain is all of the failure's entropy, H(1/2) = 1 bit. An
    input whose every value has the same failure rate as the whole: nothing, 0 bits (to rounding)."""
    values = np.linspace(0.0, 1.0, 60)
    assert information_gain(values, values > 0.5) == pytest.approx(1.0, abs=1e-9)
    names = np.array(["u", "v", "w"] * 18)
    failed = np.tile([True, False, False, False, True, False, False, False, True], 6)  # each name: 1 in 3
    assert information_gain(names, failed) == pytest.approx(0.0, abs=1e-12)
