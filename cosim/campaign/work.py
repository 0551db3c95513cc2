"""The worker side: fly a chunk of a campaign's flights and return one row per flight.

`fly_rows(configs)` takes the flights of one chunk (one control law) and flies them as one fleet
(`cosim.fleet.fly_fleet`: in lockstep, figures computed online; a flight of a fleet is bit for bit the
flight flown alone). If the fleet cannot fly (a flight that cannot be trimmed, say), each flight is flown
as a fleet of its own, so that only the flights that cannot fly become `error` rows, with the exception as
their reason.

A row (`row_of`) holds `status` (completed | diverged | error), `reason` (why it diverged or failed, else
''), the metrics of `cosim.analysis.metrics.summarize` flattened to `group.name` columns
(`rms_error.velocity`, `saturation_pct.rudder_deg`, `mse`, ...) and `wall_s` (the flight's share of its
fleet's stepping time, which leaves out building the flights: the trims). Numbers become floats, flags stay booleans, a metric without a value (a settling
time when |e| never settled) is None, a null in the tables; a metric that is None as a whole (the gust
metrics of a flight without a gust, the envelope, which judges ground-station gain changes) gives no
columns, and tables nested deeper are constants and left out. A new metric of `summarize` becomes a column
by itself. A flight stopped by Ctrl-C is never a row: the chunk raises, so it is not written and a resume
flies it again.
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass
from typing import Sequence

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


def row_of(summary: dict) -> dict:
    """A flight's row from its `summarize` dict."""
    row = {"status": summary["status"], "reason": summary["message"]}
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
    """Fly the configs (one control law) as a fleet and return their rows (module docstring)."""
    from cosim.fleet import fly_fleet

    try:
        result = fly_fleet(configs)
    except KeyboardInterrupt:
        raise
    except Exception:
        if len(configs) == 1:
            raise
        return [row for config in configs for row in _alone(config)]
    share_s = result.wall_s / len(configs)  # the fleet steps its flights together: each its share
    return [row_of(dict(flight.summary, wall_s=share_s)) for flight in result.flights]


def _alone(config: FlightConfig) -> list[dict]:
    """The row of one flight flown as a fleet of its own, an `error` row if it cannot fly."""
    try:
        return fly_rows([config])
    except KeyboardInterrupt:
        raise
    except Exception as exc:  # a case that cannot fly is a result of the campaign, not a crash of it
        return [{"status": "error", "reason": traceback.format_exception_only(type(exc), exc)[-1].strip()}]


def run_chunk(chunk: Chunk) -> list[dict]:
    """The rows of a chunk: each flight's id, index, case, controller and inputs, then its `fly_rows` row."""
    rows = fly_rows([flight.config for flight in chunk.flights])
    return [{"id": f.id, "index": f.index, "case": f.case, "controller": f.controller, **f.inputs, **row}
            for f, row in zip(chunk.flights, rows)]
