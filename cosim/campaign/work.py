"""The worker side: fly a chunk of a campaign's flights and return one row per flight.

`fly_rows(configs)` is the fleet-shaped interface, a list of settings in and a list of rows out. Today it
flies them one at a time; the batched fleet loop slots in here without changing anything else.

A row (`row_of`) holds `status` (completed | diverged | error), `reason` (why it diverged or failed, else
''), the metrics of `cosim.analysis.metrics.summarize` flattened to `group.name` columns
(`rms_error.velocity`, `saturation_pct.rudder_deg`, `envelope.first_exit_s`, ...), `mse` (the mean of e^2
over every output and tick: Table 3) and `wall_s`. Numbers become floats, flags (`envelope.degraded`) stay
booleans, a metric without a value (a settling time when |e| never settled) is None, a null in the tables;
a metric that is None as a whole (the gust metrics of a flight without a gust) gives no columns, and tables
nested deeper (the envelope's bounds) are constants and left out. A new metric of `summarize` becomes a
column by itself. A flight that raises is an `error` row with the exception as its reason. A flight
stopped by Ctrl-C is never a row: the chunk raises, so it is not written and a resume flies it again.
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from cosim.campaign.cases import Flight
from cosim.config import FlightConfig

NOT_METRICS = ("status", "message", "steady_window_s", "settle_bounds", "gain_changes", "realtime_factor",
               "refused_gain_changes_unrecorded")
"""Summary entries that are settings, constants or ground-station records, not results of the flight."""


@dataclass(frozen=True)
class Chunk:
    """The unit of work: chunk `number` of a campaign, its `flights` (consecutive indices)."""

    number: int
    flights: tuple[Flight, ...]


def row_of(summary: dict, mse: float) -> dict:
    """A flight's row from its `summarize` dict."""
    row = {"status": summary["status"], "reason": summary["message"], "mse": mse}
    for key, value in summary.items():
        if key in NOT_METRICS or value is None:
            continue
        for name, v in (value.items() if isinstance(value, dict) else [(None, value)]):
            column = key if name is None else f"{key}.{name}"
            if v is None or isinstance(v, bool):
                row[column] = v
            elif isinstance(v, (int, float)):
                row[column] = float(v)
    return row


def fly_rows(configs: Sequence[FlightConfig]) -> list[dict]:
    """Fly every config to its end (or divergence) and return its row; KeyboardInterrupt if interrupted."""
    from cosim.analysis.metrics import summarize
    from cosim.flight import fly

    rows = []
    for config in configs:
        try:
            result = fly(config)
        except Exception as exc:  # a case that cannot fly is a result of the campaign, not a crash of it
            line = traceback.format_exception_only(type(exc), exc)[-1].strip()
            rows.append({"status": "error", "reason": line})
            continue
        if result.outcome.status == "interrupted":
            raise KeyboardInterrupt(result.outcome.message)
        rec = result.recording
        rows.append(row_of(summarize(rec, config, result.wall_s), float(np.mean(rec["e"] ** 2))))
    return rows


def run_chunk(chunk: Chunk) -> list[dict]:
    """The rows of a chunk: each flight's id, index, case, controller and inputs, then its `fly_rows` row."""
    rows = fly_rows([flight.config for flight in chunk.flights])
    return [{"id": f.id, "index": f.index, "case": f.case, "controller": f.controller, **f.inputs, **row}
            for f, row in zip(chunk.flights, rows)]
