"""The campaign's summary: per controller and metric the mean, median, p95 and max; the failure rate with its
95 % Wilson interval; the worst flights, each with the command that reflies it alone.

- p95 is the 95th percentile interpolated linearly between order statistics: numpy's default
  (`method="linear"`), Hyndman and Fan's type 7, x_(h) with h = 1 + (n - 1) 0.95 counted from 1.
- Statistics are over the completed flights (a diverged flight's metrics cover only the seconds it flew);
  NaN values (a settling time that never came) are left out and counted as `n_missing`.
- A failure is a flight that did not complete: diverged, or error (it could not fly, or its worker was lost).
- Worst flights: failures first (errors, then divergences, earliest first), then the completed flights by
  their worst steady-state error relative to the settling bounds of `cosim.analysis.metrics` (the largest
  of max|e_i| / bound_i over the outputs).
"""

from __future__ import annotations

import math
import shlex

import numpy as np

from cosim.analysis.metrics import SETTLE_BOUNDS
from cosim.campaign.store import WALL_COLUMNS
from cosim.slots import OUTPUT_NAMES

WILSON_Z = 1.959963984540054  # the standard normal's 97.5 % quantile: a two-sided 95 % interval
WORST = 5
NOT_METRICS = ("id", "index", "case", "controller", "status", "reason", "seed", "sim_time_s", *WALL_COLUMNS)


def wilson_interval(failures: int, n: int, z: float = WILSON_Z) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion `failures / n` (0, 1 when n = 0)."""
    if n == 0:
        return 0.0, 1.0
    p = failures / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def metric_columns(columns: dict, inputs: list[str]) -> list[str]:
    """The numeric result columns (not ids, inputs, status or wall times)."""
    return [name for name, values in columns.items()
            if name not in NOT_METRICS and name not in inputs and values.dtype.kind == "f"]


def _stats(values: np.ndarray) -> dict:
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return {"n": 0, "n_missing": int(values.size), "mean": None, "median": None, "p95": None, "max": None}
    return {"n": int(finite.size), "n_missing": int(values.size - finite.size), "mean": float(np.mean(finite)),
            "median": float(np.median(finite)), "p95": float(np.percentile(finite, 95)), "max": float(np.max(finite))}


def severity(columns: dict, i: int) -> tuple:
    """Sort key of flight `i`, worst first: errors, divergences (earliest first), then the completed ones by
    their largest steady-state error over its bound."""
    status = columns["status"][i]
    if status == "error":
        return (0, 0.0)
    if status == "diverged":
        return (1, float(columns["sim_time_s"][i]))
    ratios = [columns[f"max_steady_state_error.{name}"][i] / bound
              for name, bound in zip(OUTPUT_NAMES, SETTLE_BOUNDS) if f"max_steady_state_error.{name}" in columns]
    finite = [r for r in ratios if np.isfinite(r)]
    return (2, -max(finite) if finite else 0.0)


def summarize_campaign(columns: dict, inputs: list[str], controllers: list[str], out_dir: str) -> dict:
    """`columns` (name -> numpy array, one entry per flight) -> the JSON-ready summary."""
    metrics = metric_columns(columns, inputs)
    status = columns["status"]
    per_controller = {}
    for label in controllers:
        mine = columns["controller"] == label
        ok = mine & (status == "completed")
        n, failed = int(mine.sum()), int((mine & (status != "completed")).sum())
        low, high = wilson_interval(failed, n)
        per_controller[label] = {
            "flights": n, "completed": int(ok.sum()), "diverged": int((mine & (status == "diverged")).sum()),
            "error": int((mine & (status == "error")).sum()),
            "failure_rate": failed / n if n else None, "failure_rate_wilson95": [low, high],
            "metrics": {name: _stats(columns[name][ok]) for name in metrics},
        }
    order = sorted(range(len(status)), key=lambda i: severity(columns, i))[:WORST]
    worst = [{"id": str(columns["id"][i]), "status": str(status[i]), "reason": str(columns["reason"][i]),
              "refly": f"cosim fly --from-case {shlex.quote(out_dir)} {columns['id'][i]}",
              "inputs": {key: _plain(columns[key][i]) for key in inputs}} for i in order]
    return {"flights": int(len(status)), "controllers": per_controller, "worst": worst, "inputs": inputs}


def _plain(value):
    return value.item() if hasattr(value, "item") else value


def format_campaign(summary: dict) -> str:
    """The printed summary: per controller its failure rate and a table of the metrics; the worst flights."""
    lines = []
    for label, block in summary["controllers"].items():
        low, high = block["failure_rate_wilson95"]
        rate = "-" if block["failure_rate"] is None else f"{100 * block['failure_rate']:.1f} %"
        lines.append(f"controller {label}: {block['flights']} flights, {block['completed']} completed, "
                     f"{block['diverged']} diverged, {block['error']} error; failure rate "
                     f"{rate} (95 % Wilson {100 * low:.1f}-{100 * high:.1f} %)")
        lines.append(f"  {'metric':<46}{'mean':>11}{'median':>11}{'p95':>11}{'max':>11}")
        for name, s in block["metrics"].items():
            cells = "".join(f"{'-' if s[k] is None else f'{s[k]:.3e}':>11}" for k in ("mean", "median", "p95", "max"))
            missing = f"  ({s['n_missing']} without a value)" if s["n_missing"] else ""
            lines.append(f"  {name:<46}{cells}{missing}")
    lines.append(f"worst {len(summary['worst'])}:")
    for w in summary["worst"]:
        lines.append(f"  {w['id']:<18}{w['status']:<10}{w['reason'][:60]:<62}{w['refly']}")
    return "\n".join(lines)
