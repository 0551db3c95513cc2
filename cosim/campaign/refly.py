"""One flight of a campaign's output folder, alone: its settings, and a check of the refly against its row.

The folder's `campaign.toml` and `campaign.json` rebuild the campaign, and with it the flight's settings,
seeds included, exactly as the campaign flew it; the loop is deterministic, so the refly is bit-identical.
`row_check` compares the refly's metrics with the campaign's row (every column but the wall times).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cosim.campaign import cases
from cosim.campaign.store import WALL_COLUMNS, Store
from cosim.campaign.work import row_of
from cosim.config import FlightConfig
from cosim.errors import SettingError, UsageError


def case_config(out_dir: Path, flight_id: str) -> FlightConfig:
    """The settings of flight `flight_id` (CASE:LABEL) of the campaign in `out_dir`."""
    campaign = Store(out_dir).campaign()
    try:
        return cases.find(campaign, flight_id).config
    except SettingError as exc:
        raise UsageError(f"--from-case {out_dir} {exc}")


def row_check(out_dir: Path, flight_id: str, summary: dict, recording) -> str:
    """One line: whether the refly's metrics equal the campaign's row for the flight, bit for bit."""
    table = Store(out_dir).table()
    campaign = Store(out_dir).campaign()
    wanted = cases.find(campaign, flight_id).id
    if table is None or wanted not in table.column("id").to_pylist():
        return f"flight {wanted} has no row in {out_dir} yet (the campaign did not reach it)"
    stored = table.filter(np.array(table.column("id").to_pylist()) == wanted).to_pylist()[0]
    metrics = {key: value for key, value in summary.items() if key != "settings"}  # `cosim fly` adds its settings
    mine = row_of(metrics, float(np.mean(recording["e"] ** 2)))
    differ = [name for name, value in mine.items() if name not in WALL_COLUMNS and not _same(value, stored.get(name))]
    if not differ:
        return f"identical to the campaign's row for {wanted} ({len(mine) - len(WALL_COLUMNS)} values, bit for bit)"
    name = differ[0]
    return (f"differs from the campaign's row for {wanted} in {len(differ)} value(s), e.g. {name}: "
            f"{mine[name]!r} here, {stored.get(name)!r} in the campaign")


def _same(a, b) -> bool:
    """Equal, a NaN (a diverged flight's non-finite error) counting as equal to a NaN."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b
