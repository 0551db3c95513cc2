"""Records every tick into preallocated arrays; the source of the summary, the JSON and the plots.

`Recording` channels (one row per controller tick; vector slots as in `cosim.observer`):
`t_s`, `y`, `y_meas`, `y_ref`, `e`, `u_cmd`, `u_applied`, `saturated`, `K`, `beta`, `phi_norm`,
`gust_ned_mps` (NED), `gust_mps` (its magnitude), `wind_ned_mps`, `alpha_rad`, `airspeed_mps`, `altitude_m`, `position_ned_m`, `attitude_rad`
(`[roll, pitch, yaw]`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.observer import Outcome, RunInfo, Tick

CHANNELS = {
    "t_s": ("t_s", 0), "y": ("y", 4), "y_meas": ("y_meas", 4), "y_ref": ("y_ref", 4), "e": ("e", 4),
    "u_cmd": ("u_cmd", 4), "u_applied": ("u_applied", 4), "saturated": ("saturated", 4),
    "K": ("K", 4), "beta": ("beta", 4), "phi_norm": ("phi_norm", 0),
    "gust_ned_mps": ("gust_ned_mps", 3), "gust_mps": ("gust_mps", 0), "wind_ned_mps": ("wind_ned_mps", 3), "alpha_rad": ("alpha_rad", 0),
    "airspeed_mps": ("airspeed_mps", 0), "altitude_m": ("altitude_m", 0),
    "position_ned_m": ("position_ned_m", 3),
}
"""Channel name -> (Tick attribute, width; 0 for a scalar)."""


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
    """An observer that keeps the whole trace in memory (about 0.5 kB per tick)."""

    def __init__(self):
        self.recording: Recording | None = None

    def on_start(self, run: RunInfo) -> None:
        self._arrays = {name: np.zeros((run.n_ticks, width) if width else run.n_ticks,
                                       dtype=bool if name == "saturated" else float)
                        for name, (_, width) in CHANNELS.items()}
        self._attitude = self._arrays["attitude_rad"] = np.zeros((run.n_ticks, 3))
        self._slots = [(self._arrays[name], attr) for name, (attr, _) in CHANNELS.items()]
        self._run = run
        self._n = 0

    def on_tick(self, tick: Tick) -> None:
        k = self._n
        for array, attr in self._slots:
            array[k] = getattr(tick, attr)
        self._attitude[k] = (tick.roll_rad, tick.pitch_rad, tick.yaw_rad)
        self._n = k + 1

    def on_end(self, outcome: Outcome) -> None:
        self.recording = Recording({name: a[: self._n] for name, a in self._arrays.items()},
                                   outcome=outcome, run=self._run)
