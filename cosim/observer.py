"""What the loop shows its observers (recorder, rerun, MAVLink): one `Tick` per controller tick.

Observers never touch the physics or the control law. The bridge calls, in order:
`on_start(run)` once, `on_tick(tick)` after every controller tick, and `on_end(outcome)` once
(also after a divergence or Ctrl-C). The arrays in a `Tick` are reused by the bridge: an
observer copies what it keeps.

Vector slots:
- outputs `y`, `y_meas`, `y_ref`, `e`: `[q, v, p, r]` (pitch rate rad/s, airspeed minus trim m/s,
  roll rate rad/s, yaw rate rad/s), the paper's C order.
- inputs `u_cmd`, `u_applied`, `u_min`, `u_max`: `[elevator_deg, thrust_n, aileron_deg, rudder_deg]`,
  perturbations from trim in the paper's input units (see `cosim.units`).
- `K`, `beta`: the gains in use, one per output channel.
- `gust_ned_mps`: `[north, east, down]` m/s; `wind_ned_mps` likewise.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np


def _zeros(n: int, dtype=float):
    """A dataclass field defaulting to a fresh `np.zeros(n)`."""
    return field(default_factory=lambda: np.zeros(n, dtype=dtype))


@dataclass
class Tick:
    """The loop's state after controller tick `k` (time `t_s = k * dt_s`). Reused between calls."""

    k: int = 0
    t_s: float = 0.0
    y: np.ndarray = _zeros(4)
    y_meas: np.ndarray = _zeros(4)
    y_ref: np.ndarray = _zeros(4)
    e: np.ndarray = _zeros(4)
    u_cmd: np.ndarray = _zeros(4)
    u_applied: np.ndarray = _zeros(4)
    saturated: np.ndarray = _zeros(4, bool)
    K: np.ndarray = _zeros(4)
    beta: np.ndarray = _zeros(4)
    phi_norm: float = 0.0
    gust_ned_mps: np.ndarray = _zeros(3)
    """The 1-cos gust now (NED, m/s; a downdraft is +down)."""
    gust_mps: float = 0.0
    """Its magnitude (m/s, >= 0): what the gust metrics key on, whatever the direction."""
    wind_ned_mps: np.ndarray = _zeros(3)
    """The wind the plant applied over its last step (NED, m/s; JSBSim's own total wind)."""
    alpha_rad: float = 0.0
    beta_rad: float = 0.0
    airspeed_mps: float = 0.0
    groundspeed_mps: float = 0.0
    altitude_m: float = 0.0
    climb_rate_mps: float = 0.0
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rad: float = 0.0
    rates_body_rps: np.ndarray = _zeros(3)
    accel_body_mps2: np.ndarray = _zeros(3)
    position_ned_m: np.ndarray = _zeros(3)
    velocity_ned_mps: np.ndarray = _zeros(3)
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    throttle_frac: float = 0.0


GainOutcome = Literal["accepted", "refused"]


@dataclass(frozen=True)
class GainChange:
    """A request for gain `name` applied before tick `k`: the value `asked`, the gain `before` and `after`
    (equal when refused), the `outcome`, and the `sender` (the ground station, as the link names it)."""

    k: int
    name: str
    asked: float
    before: float
    after: float
    outcome: GainOutcome
    sender: str


class GainRangeLike(Protocol):
    lo: float
    hi: float


class GainTable(Protocol):
    """The controller's tunable gains, by MAVLink-style name (`K_1`..`K_4`, `BETA_1`.., `LAMBDA_1`.., `GAMMA`)."""

    def names(self) -> list[str]: ...

    def get(self, name: str) -> float: ...

    def range(self, name: str) -> GainRangeLike:
        """The values a request may set (`lo <= value <= hi`)."""

    def request(self, name: str, value: float, sender: str = "") -> float:
        """Queue a change for the next tick boundary; returns the value that will be in effect."""


@dataclass(frozen=True)
class RunInfo:
    """What an observer learns at start-up."""

    plant: str
    duration_s: float
    control_dt_s: float
    fdm_dt_s: float
    n_ticks: int
    u_min: np.ndarray
    u_max: np.ndarray
    gains: GainTable
    realtime: bool
    home_lat_deg: float
    home_lon_deg: float
    home_alt_m: float


Status = Literal["completed", "diverged", "interrupted"]


@dataclass(frozen=True)
class Outcome:
    """How the run ended, and the gain requests made during it (refused ones past the cap only counted)."""

    status: Status
    message: str
    ticks_done: int
    gain_changes: tuple[GainChange, ...] = ()
    refused_unrecorded: int = 0


class Observer(Protocol):
    def on_start(self, run: RunInfo) -> None: ...

    def on_tick(self, tick: Tick) -> None: ...

    def on_end(self, outcome: Outcome) -> None: ...
