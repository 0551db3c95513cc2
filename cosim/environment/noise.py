"""Seeded sensor noise on the measured outputs.

Additive white Gaussian noise on each measured output `[q, v, p, r]` at an SNR in dB. The signal power is
defined causally as the running mean square of the reference output of that channel up to the current tick
(the measured signal is what the aircraft is asked to track); the noise standard deviation at tick k is
`sqrt(P_k / 10**(snr_db / 10))`. An SNR of +inf switches a channel off. The paper's default is 20 dB on
velocity only.
"""

from __future__ import annotations

import numpy as np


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
