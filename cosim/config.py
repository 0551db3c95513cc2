"""Flight settings: one frozen dataclass, validated once at the edge (the CLI) with one-line errors.

Defaults (the embedded default of `cosim fly --gust`): the JSBSim stand-in trimmed at 25 m/s and 60 m,
30 s of the paper's reference manoeuvre, the paper's gains (Eq. 44) with the RISE-adaptive law, the
controller at `DEFAULT_CONTROL_RATE_HZ` and JSBSim at `DEFAULT_FDM_RATE_HZ`, 20 dB noise on the
velocity measurement, seed 0. The steady-state window is the last `steady_window_s` seconds; by
default the last third of the run, at most 10 s (20-30 s of the default flight).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from controller import RiseGains
from cosim.bridge import rate_ratio
from cosim.disturbances import DIRECTIONS_NED, CosineGust
from cosim.errors import UsageError
from cosim.fdm import KNOWN_AIRCRAFT

DEFAULT_CONTROL_RATE_HZ = 1000.0
DEFAULT_FDM_RATE_HZ = 2000.0
PLANTS = ("jsbsim", "paper")
CONTROLLERS = ("rise-adaptive", "rise")
TURBULENCE_LEVELS = ("light", "moderate", "severe")
OUTPUT_NAMES = ("pitch_rate", "velocity", "roll_rate", "yaw_rate")
"""Names of the outputs `y = [q, v, p, r]`, in that order."""
INPUT_NAMES = ("elevator_deg", "thrust_n", "aileron_deg", "rudder_deg")
PAPER_SNR_DB = (math.inf, 20.0, math.inf, math.inf)
"""20 dB on velocity, no noise on the rates (Section 5)."""


@dataclass(frozen=True)
class FlightConfig:
    plant: str = "jsbsim"
    aircraft: str = "osprey"
    duration_s: float = 30.0
    control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ
    fdm_rate_hz: float = DEFAULT_FDM_RATE_HZ
    controller: str = "rise-adaptive"
    gains: RiseGains = field(default_factory=RiseGains.paper)
    gust: CosineGust | None = None
    turbulence: str | None = None
    snr_db: tuple[float, float, float, float] = PAPER_SNR_DB
    seed: int = 0
    speed: float = 0.0
    x0: tuple[float, ...] = (0.0,) * 8
    """Initial state perturbation `[v, alpha, q, theta, beta, p, r, phi]` (paper plant only)."""
    steady_window_s: float | None = None

    @property
    def window_s(self) -> float:
        """Length of the steady-state window (s)."""
        return min(10.0, self.duration_s / 3.0) if self.steady_window_s is None else self.steady_window_s

    @property
    def control_dt_s(self) -> float:
        return 1.0 / self.control_rate_hz

    @property
    def n_ticks(self) -> int:
        return int(round(self.duration_s * self.control_rate_hz))

    def validate(self) -> "FlightConfig":
        """Raise `UsageError` naming the first bad value and what is allowed; returns self."""
        _choice("--plant", self.plant, PLANTS)
        _choice("--aircraft", self.aircraft, KNOWN_AIRCRAFT)
        _choice("--controller", self.controller, CONTROLLERS)
        if self.turbulence is not None:
            _choice("--turbulence", self.turbulence, TURBULENCE_LEVELS)
            if self.plant == "paper":
                raise UsageError("--turbulence needs --plant jsbsim (the paper's plant has only the 1-cos gust)")
        _positive("--duration", self.duration_s)
        rate_ratio(self.control_rate_hz, self.fdm_rate_hz)
        if self.n_ticks < 1:
            raise UsageError(f"--duration {self.duration_s} s is shorter than one controller tick")
        if not (math.isfinite(self.speed) and self.speed >= 0):
            raise UsageError(f"--speed must be 0 (as fast as possible) or a positive factor, got {self.speed}")
        for snr in self.snr_db:
            if math.isnan(snr):
                raise UsageError("an SNR must be a number of dB or 'inf' (no noise), got NaN")
        if len(self.x0) != 8 or not all(math.isfinite(v) for v in self.x0):
            raise UsageError("the initial state needs 8 finite numbers [v, alpha, q, theta, beta, p, r, phi]")
        if not (math.isfinite(self.window_s) and 0 < self.window_s <= self.duration_s):
            raise UsageError(f"the steady-state window must lie in (0, duration], got {self.window_s} s")
        if self.gust is not None:
            self._validate_gust(self.gust)
        return self

    def _validate_gust(self, gust: CosineGust) -> None:
        _positive("--gust-magnitude-mps", gust.magnitude_mps)
        _positive("--gust-length-m", gust.length_m)
        if not (math.isfinite(gust.start_s) and gust.start_s >= 0):
            raise UsageError(f"--gust-start-s must be >= 0, got {gust.start_s}")
        _choice("--gust-direction", gust.direction, tuple(DIRECTIONS_NED))
        if self.plant == "paper" and gust.direction not in ("down", "up"):
            raise UsageError("the paper's plant takes only a vertical gust: --gust-direction down|up")

    @property
    def adaptive(self) -> bool:
        return self.controller == "rise-adaptive"

    def snr_array(self) -> np.ndarray:
        return np.array(self.snr_db, dtype=float)


def _choice(option: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise UsageError(f"{option} must be one of {', '.join(allowed)}; got {value!r}")


def _positive(option: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise UsageError(f"{option} must be a positive finite number, got {value}")
