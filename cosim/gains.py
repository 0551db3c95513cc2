"""The controller's gains as named, validated, ground-station-settable parameters.

Names: `K_1..K_4`, `BETA_1..BETA_4`, `LAMBDA_1..LAMBDA_4` (one per output channel `[q, v, p, r]`) and
`GAMMA` (the adaptation gain). Under self-tuning, `K_i` and `BETA_i` set the constant parts `k_ci`, `beta_ci`
of Eqs. (37)-(38). A request is validated at once (finite and strictly positive) and applied by the loop
between two controller ticks; every request, accepted or not, is recorded as a `GainChange`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from controller import RiseGains
from cosim.observer import GainChange

_VECTOR_FIELDS = {"K": "K", "BETA": "beta", "LAMBDA": "Lambda"}


def _split(name: str) -> tuple[str, int | None]:
    if name == "GAMMA":
        return "Gamma", None
    prefix, _, index = name.rpartition("_")
    if prefix in _VECTOR_FIELDS and index in {"1", "2", "3", "4"}:
        return _VECTOR_FIELDS[prefix], int(index) - 1
    raise KeyError(name)


class ControllerGains:
    """A `GainTable` over a `RiseGains`: `request` queues, `apply` hands the loop the gains for the next tick."""

    def __init__(self, gains: RiseGains):
        self._gains = gains
        self._pending: list[GainChange] = []
        self.changes: list[GainChange] = []

    def names(self) -> list[str]:
        return [f"{p}_{i}" for p in _VECTOR_FIELDS for i in range(1, 5)] + ["GAMMA"]

    def get(self, name: str) -> float:
        field, index = _split(name)
        value = getattr(self._gains, field)
        return float(value if index is None else value[index])

    def request(self, name: str, value: float) -> float:
        """Queue `name = value`; returns the value that will be in effect (the old one if refused)."""
        old = self.get(name)
        accepted = math.isfinite(value) and value > 0.0
        new = float(value) if accepted else old
        self._pending.append(GainChange(k=-1, name=name, old=old, new=new, accepted=accepted))
        self._gains = self._with(self._gains, name, new)
        return new

    @property
    def pending(self) -> bool:
        return bool(self._pending)

    def apply(self, k: int) -> RiseGains:
        """Record the queued requests as changes before tick `k` and return the gains now in force."""
        self.changes.extend(dataclasses.replace(change, k=k) for change in self._pending)
        self._pending.clear()
        return self._gains

    @staticmethod
    def _with(gains: RiseGains, name: str, value: float) -> RiseGains:
        field, index = _split(name)
        if index is None:
            return dataclasses.replace(gains, **{field: value})
        vector = np.array(getattr(gains, field), dtype=float)
        vector[index] = value
        return dataclasses.replace(gains, **{field: vector})
