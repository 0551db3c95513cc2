"""Disturbances of the loop: the FAA 1-cos discrete gust on distance flown, and seeded sensor noise.

Gust (14 CFR 25.341, the paper's Eq. 42): `w(s) = U_ds/2 * (1 - cos(pi s / H))` for `0 <= s <= 2H`, zero
outside, where `s` is the distance flown (m) since the gust started. Defaults are the paper's downdraft,
U_ds = 10.12 m/s, H = 15.24 m. The paper does not say when the gust starts; this project starts it at
t = 10 s (`GUST_START_S`), after the initial transient and two seconds before the steady-state window
of a 30 s run could begin, and keeps that fixed.

Noise: additive white Gaussian noise on each measured output `[q, v, p, r]` at an SNR in dB. The signal
power is defined causally as the running mean square of the reference output of that channel up to the
current tick (the measured signal is what the aircraft is asked to track); the noise standard deviation at
tick k is `sqrt(P_k / 10**(snr_db / 10))`. An SNR of +inf switches a channel off. The paper's default is
20 dB on velocity only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim import paper_data

GUST_START_S = 10.0

DIRECTIONS_NED = {
    "down": (0.0, 0.0, 1.0),
    "up": (0.0, 0.0, -1.0),
    "north": (1.0, 0.0, 0.0),
    "south": (-1.0, 0.0, 0.0),
    "east": (0.0, 1.0, 0.0),
    "west": (0.0, -1.0, 0.0),
}
"""Gust directions as NED unit vectors: the direction the air moves (a downdraft is 'down')."""


@dataclass(frozen=True)
class CosineGust:
    """A 1-cos gust: peak `magnitude_mps`, gradient distance `length_m` (H), starting at `start_s`."""

    magnitude_mps: float = paper_data.GUST_U_DS_MPS
    length_m: float = paper_data.GUST_H_M
    start_s: float = GUST_START_S
    direction: str = "down"

    def speed_mps(self, distance_m: float) -> float:
        """Gust speed after `distance_m` metres flown into it (0 before and after)."""
        if distance_m < 0.0 or distance_m > 2.0 * self.length_m:
            return 0.0
        return 0.5 * self.magnitude_mps * (1.0 - math.cos(math.pi * distance_m / self.length_m))

    @property
    def unit_ned(self) -> np.ndarray:
        return np.array(DIRECTIONS_NED[self.direction])


class GustTracker:
    """Integrates the distance flown since the gust started, one FDM step at a time."""

    def __init__(self, gust: CosineGust | None, fdm_dt_s: float):
        self.gust = gust
        self.fdm_dt_s = fdm_dt_s
        self.start_step = -1 if gust is None else int(round(gust.start_s / fdm_dt_s))
        self.distance_m = 0.0
        self.speed_mps = 0.0
        self._unit = np.zeros(3) if gust is None else gust.unit_ned
        self._calm = self._unit * 0.0
        self._calm.flags.writeable = False

    @property
    def down_mps(self) -> float:
        """The down component of the gust now (m/s, + is a downdraft)."""
        return self.speed_mps * self._unit[2]

    def wind_ned_mps(self, fdm_step: int, airspeed_mps: float) -> np.ndarray:
        """Wind to apply over FDM step `fdm_step` (integer), given the current airspeed. Outside the gust it
        is one and the same read-only zero array, so a caller may skip re-sending an unchanged wind."""
        if self.gust is None or fdm_step < self.start_step:
            return self._calm
        if fdm_step > self.start_step:
            self.distance_m += airspeed_mps * self.fdm_dt_s
        self.speed_mps = self.gust.speed_mps(self.distance_m)
        return self._calm if self.speed_mps == 0.0 else self._unit * self.speed_mps


class SensorNoise:
    """Seeded AWGN on the outputs `[q, v, p, r]` at per-channel SNRs (dB), with causal signal power."""

    def __init__(self, snr_db: np.ndarray, n_ticks: int, seed: int):
        self.snr_db = np.asarray(snr_db, dtype=float)
        self._inv_snr = 10.0 ** (-self.snr_db / 10.0)  # 0 where snr is +inf
        self._draws = np.random.default_rng(seed).standard_normal((n_ticks, 4))
        self._power_sum = np.zeros(4)

    def sample(self, k: int, y_ref: np.ndarray) -> np.ndarray:
        """Noise for tick `k` (0-based, called once per tick in order), given the reference output."""
        self._power_sum += y_ref * y_ref
        sigma = np.sqrt(self._power_sum / (k + 1) * self._inv_snr)
        return sigma * self._draws[k]
