"""The RISE law's state as one packed float array per aircraft, and the gains packed the same way.

The state of N aircraft is one `(N, width)` array `RiseState.data` (N = 1 for an unbatched state). Row
slots, in order (n states, m outputs, p parameters; sums are over ticks j < k unless noted):

- `x_m` (n): reference state at tick k; `y_m` (m): C x_m; `u_m`, `u_m_rate` (m): u_m(t_k), du_m/dt(t_k).
- `e0` (m): e(0). `e_int` (m): sum e_j dt. `Pi` (m): the filter of Eq. (11).
- `y_phi_int` (m): sum Y_j phi_hat_j dt. `y_prev_columns` (p): Y_{k-1} by its one nonzero per column
  (`controller.regressor`; zeros before the first tick).
- `y_rate_e_sum` (p): sum_{1<=j<k} (Y_j - Y_{j-1})^T e_j. `y_lambda_e_int` (p): sum Y_j^T Lambda e_j dt.
- `phi_hat` (p): the latest estimate, phi_hat_{k-1} (zeros before the first tick); `phi_norm` (1): its norm.
- `abs_e_int`, `sq_e_int` (m): sum |e_j| dt, sum e_j^2 dt (Eqs. 37-38).
- `K`, `beta` (m): the gains in effect at the last tick (self-tuned or constant).
- `u_last` (m): the command u_{k-1} that the last tick returned (zeros before the first tick).

One array instead of a dozen keeps the compiled step to one allocation and one hand-over per tick. The
named fields of `RiseState` are views into it.

Packed gains, one row per aircraft (or one row shared by the batch), `GAIN_SLOTS`:
`[K (m), beta (m), Lambda (m), Gamma, phi_bound, self_tune (1.0 or 0.0)]`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

STATE_SLOTS = (
    ("x_m", "n"), ("y_m", "m"), ("u_m", "m"), ("u_m_rate", "m"), ("e0", "m"), ("e_int", "m"), ("Pi", "m"),
    ("y_phi_int", "m"), ("y_prev_columns", "p"), ("y_rate_e_sum", "p"), ("y_lambda_e_int", "p"), ("phi_hat", "p"),
    ("phi_norm", "1"), ("abs_e_int", "m"), ("sq_e_int", "m"), ("K", "m"), ("beta", "m"), ("u_last", "m"),
)
"""(name, size) of each row slot, in storage order; sizes in n, m, p."""

SLOT_INDEX = {name: i for i, name in enumerate(name for name, _ in STATE_SLOTS)}
"""Position of each slot in `STATE_SLOTS` (and in the offsets array the compiled step receives)."""


def slot_offsets(n: int, m: int, p: int) -> np.ndarray:
    """Start of every slot in `STATE_SLOTS` order, then the row width: int64, len(STATE_SLOTS) + 1."""
    size = {"n": n, "m": m, "p": p, "1": 1}
    return np.cumsum([0] + [size[s] for _, s in STATE_SLOTS]).astype(np.int64)


def _view(name: str):
    i = SLOT_INDEX[name]

    def get(self: RiseState) -> np.ndarray:
        off = self.offsets
        return self.data[:, off[i]:off[i + 1]] if self.batched else self.data[0, off[i]:off[i + 1]]

    get.__name__ = name
    return property(get)


@dataclass(frozen=True, eq=False, slots=True)
class RiseState:
    """Everything the law remembers, at the start of tick `k` (module docstring for the slots).

    - `data`: (N, width); every named slot is a view of it, (N, size) for a batch and (size,) for one
      aircraft (`batched` False, N = 1); `phi_norm` is (N,) or a float. The arrays are never written
      after the state is made.
    - `gains`: the gains in use, one `RiseGains` for every aircraft or a tuple of one per aircraft;
      replace between ticks with `dataclasses.replace(state, gains=...)`.
    - `offsets`: the slot offsets of `data` (`slot_offsets`), shared by every state of one controller.
    """

    k: int
    data: np.ndarray
    gains: object
    offsets: tuple[int, ...]
    batched: bool

    x_m = _view("x_m")
    y_m = _view("y_m")
    u_m = _view("u_m")
    u_m_rate = _view("u_m_rate")
    e0 = _view("e0")
    e_int = _view("e_int")
    Pi = _view("Pi")
    y_phi_int = _view("y_phi_int")
    y_rate_e_sum = _view("y_rate_e_sum")
    y_lambda_e_int = _view("y_lambda_e_int")
    phi_hat = _view("phi_hat")
    abs_e_int = _view("abs_e_int")
    sq_e_int = _view("sq_e_int")
    K = _view("K")
    beta = _view("beta")
    u_last = _view("u_last")
    y_prev_columns = _view("y_prev_columns")

    @property
    def phi_norm(self):
        i = self.offsets[SLOT_INDEX["phi_norm"]]
        return self.data[:, i] if self.batched else float(self.data[0, i])

    @property
    def batch_size(self) -> int | None:
        """N for a batched state, None for one aircraft."""
        return self.data.shape[0] if self.batched else None


GAIN_SLOTS = ("K", "beta", "Lambda", "Gamma", "phi_bound", "self_tune")


def pack_gains(gains: Sequence, m: int) -> np.ndarray:
    """(len(gains), 3 m + 3): one row `[K, beta, Lambda, Gamma, phi_bound, self_tune]` per `RiseGains`."""
    rows = [np.concatenate((g.K, g.beta, g.Lambda, (g.Gamma, g.phi_bound, 1.0 if g.self_tune else 0.0)))
            for g in gains]
    packed = np.array(rows, dtype=float).reshape(len(rows), 3 * m + 3)
    packed.flags.writeable = False
    return packed
