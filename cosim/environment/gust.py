"""The FAA 1-cos discrete gust on distance flown, as a NED wind vector.

Gust (14 CFR 25.341, the paper's Eq. 42): `w(s) = U_ds/2 * (1 - cos(pi s / H))` for `0 <= s <= 2H`, zero
outside, where `s` is the distance flown (m) since the gust started. Defaults are the paper's downdraft,
U_ds = 10.12 m/s, H = 15.24 m. The paper does not say when the gust starts; this project starts it at
t = 10 s (`GUST_START_S`), after the initial transient and two seconds before the steady-state window
of a 30 s run could begin, and keeps that fixed.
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
    """Integrates the distance flown since the gust started, one FDM step at a time; `speed_mps` is the
    gust's magnitude now (m/s, >= 0)."""

    def __init__(self, gust: CosineGust | None, fdm_dt_s: float):
        self.gust = gust
        self.fdm_dt_s = fdm_dt_s
        self.start_step = -1 if gust is None else int(round(gust.start_s / fdm_dt_s))
        self.distance_m = 0.0
        self.speed_mps = 0.0
        self.unit_ned = np.zeros(3) if gust is None else gust.unit_ned
        """The direction the air moves, NED unit vector (zeros without a gust): the gust now is
        `unit_ned * speed_mps` (m/s)."""
        self._calm = self.unit_ned * 0.0
        self._calm.flags.writeable = False

    @property
    def finished(self) -> bool:
        """The gust has passed (or there is none): from now on the wind is calm whatever is flown."""
        return self.gust is None or self.distance_m > 2.0 * self.gust.length_m

    def first_tick(self, ratio: int) -> int:
        """The first controller tick k (of `ratio` FDM steps each) whose steps reach the gust's start step
        ((k + 1) * ratio > start): before it the wind is calm and no distance is flown, so the tracker need
        not be asked. Without a gust: -1."""
        return -1 if self.gust is None else max(0, self.start_step // ratio)

    def wind_ned_mps(self, fdm_step: int, airspeed_mps: float) -> np.ndarray:
        """Wind to apply over FDM step `fdm_step` (integer), given the current airspeed. Outside the gust it
        is one and the same read-only zero array, so a caller may skip re-sending an unchanged wind."""
        if self.gust is None or fdm_step < self.start_step:
            return self._calm
        if fdm_step > self.start_step:
            self.distance_m += airspeed_mps * self.fdm_dt_s
        self.speed_mps = self.gust.speed_mps(self.distance_m)
        return self._calm if self.speed_mps == 0.0 else self.unit_ned * self.speed_mps
