"""Records every tick into preallocated arrays; the source of the summary, the JSON and the plots.

`Recording` channels (one row per controller tick; vector slots as in `cosim.observer`):
`t_s`, `y`, `y_meas`, `y_ref`, `e`, `u_cmd`, `u_applied`, `saturated`, `K`, `beta`, `phi_norm`,
`gust_ned_mps` (NED), `gust_mps` (its magnitude), `wind_ned_mps`, `alpha_rad`, `beta_rad` (sideslip),
`airspeed_mps`, `altitude_m`, `position_ned_m`, `attitude_rad` (`[roll, pitch, yaw]`), `guidance` (the outer loop's, slots `cosim.observer.GUIDANCE_SLOTS`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.observer import TICK_FIELDS, TICK_SLICES, TICK_WIDTH, Outcome, RunInfo, Tick

CHANNELS = (
    "t_s", "y", "y_meas", "y_ref", "e", "u_cmd", "u_applied", "saturated", "K", "beta", "phi_norm",
    "gust_ned_mps", "gust_mps", "wind_ned_mps", "alpha_rad", "beta_rad", "airspeed_mps", "altitude_m", "position_ned_m",
    "attitude_rad", "guidance",
)
"""The channels of a `Recording`: `Tick` fields, and `attitude_rad` = `[roll, pitch, yaw]`."""
_WIDTH = dict(TICK_FIELDS)
_ATTITUDE = [TICK_SLICES[name].start for name in ("roll_rad", "pitch_rad", "yaw_rad")]


@dataclass
class Recording:
    """The recorded trace, cut to the ticks actually flown."""

    channels: dict[str, np.ndarray]
    outcome: Outcome | None = None
    run: RunInfo | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.channels[name]

    def __len__(self) -> int:
        return len(self.channels["t_s"])


class Recorder:
    """An observer that keeps the whole trace in memory: each tick is one row copy of `Tick.data` into a
    preallocated array (0.5 kB per tick), plus its saturation flags. The channels are views of that array.

    The flight's recorder is the store of its rows (`cosim.deliveries`): the fused blocks write them through
    `arrays`, the tick-by-tick loop through `on_tick`, every tick, and the other observers are handed views of
    them; it is handed no blocks itself."""

    def __init__(self):
        self.recording: Recording | None = None

    def on_start(self, run: RunInfo) -> None:
        self._rows = np.zeros((run.n_ticks, TICK_WIDTH))
        self._saturated = np.zeros((run.n_ticks, 4), dtype=bool)
        self._run = run
        self._n = 0

    def on_tick(self, tick: Tick) -> None:
        k = self._n
        self._rows[k] = tick.data
        self._saturated[k] = tick.saturated
        self._n = k + 1

    def arrays(self) -> tuple[np.ndarray, np.ndarray, int]:
        """For a writer that fills rows itself (`cosim.blocks`): the rows (n_ticks, `TICK_WIDTH`), the
        saturation flags (n_ticks, 4) and the first free row; `wrote(n)` then counts what it filled."""
        return self._rows, self._saturated, self._n

    def wrote(self, n_rows: int) -> None:
        """`n_rows` more rows were filled through `arrays`."""
        self._n += n_rows

    def on_end(self, outcome: Outcome) -> None:
        rows = self._rows[: self._n]
        channels = {"saturated": self._saturated[: self._n], "attitude_rad": rows[:, _ATTITUDE]}
        for name in CHANNELS:
            if name not in channels:
                sl = TICK_SLICES[name]
                channels[name] = rows[:, sl] if _WIDTH[name] else rows[:, sl.start]
        self.recording = Recording(channels, outcome=outcome, run=self._run)
