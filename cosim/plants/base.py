"""The interface every plant gives the bridge (the paper's linear Osprey and the JSBSim stand-in).

Both take the controller's input as a perturbation from trim in the paper's units
`u_paper = [elevator_deg, thrust_n, aileron_deg, rudder_deg]` and give the outputs
`y = [q, v, p, r]` (rad/s, m/s of airspeed above trim, rad/s, rad/s). `u_min` / `u_max` are the
actuator limits as perturbations from trim, in the same units. `sample(tick)` writes the plant's block of
`tick.data` (`cosim.observer.PLANT_FIELDS`: the outputs y and the telemetry, SI) in one go; `outputs()` is y
now, for the controller's initial state.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from cosim.observer import Tick


class Plant(Protocol):
    name: str
    dt_s: float
    u_min: np.ndarray
    u_max: np.ndarray
    home_lat_deg: float
    home_lon_deg: float
    home_alt_m: float
    """Home: the ground point below the start (deg, deg, m above sea level)."""

    def set_input(self, u_paper: np.ndarray) -> None: ...

    def set_wind_ned_mps(self, wind_ned_mps: np.ndarray) -> None: ...

    def step(self) -> None: ...

    def outputs(self) -> np.ndarray: ...

    def sample(self, tick: Tick) -> None: ...
