"""The regressor Y of Eq. (9), from reference-model signals alone.

Parametrisation (p = m (n + m) + m (m - 1) / 2 parameters; 54 for n = 8, m = 4):

- N_LP = M C A dx_m/dt - M C A_m dx_m/dt - M C B_m du_m/dt = Theta w, with the known signals
  `w = [dx_m/dt (n); du_m/dt (m)]` and the unknown `Theta = M C [A - A_m, -B_m]` (m x (n + m)).
- One unknown per strictly-upper entry U_ij (i < j) of U.

Parameter slots of `phi`: `[Theta row 0, Theta row 1, ..., Theta row m-1, U_ij for i < j in row-major
order]` (for m = 4: 4 x 12 Theta entries, then U_01, U_02, U_03, U_12, U_13, U_23).

Row i of Eq. (9): (Y phi)_i = Theta_i . w - sum_{j > i} D_i U_ij D_j (Y phi_hat)_j, so row i of Y holds w
in Theta_i's slots and -D_i D_j (Y phi_hat)_j in U_ij's slot. Y phi_hat depends on the lower rows of Y,
so z = Y phi_hat is found "from the last row upward": z solves (I + D N D) z = Theta_hat w with N the
strictly-upper part built from phi_hat's U slots. D N D is nilpotent, so the solve is the exact Horner
series z = v - P (v - P (v - ...)), P = D N D, with m - 1 matrix-vector products and no row loop.
Y itself is one product of a precomputed 0/+-1 scatter matrix with [w; z]. Each column of Y has exactly
one nonzero, in row `column_rows[q]` (Theta_i's slots and U_ij's slot belong to row i), so Y is also
given by its p nonzeros (`columns`, `expand`).

Every method takes optional leading batch axes (N aircraft: w (N, n + m), phi_hat (N, p) -> Y (N, m, p)).
"""

from __future__ import annotations

import numpy as np


def regressor_size(n: int, m: int) -> int:
    """Number of parameters p for n states and m outputs."""
    return m * (n + m) + m * (m - 1) // 2


def pack_parameters(theta: np.ndarray, u: np.ndarray) -> np.ndarray:
    """phi from Theta (m x (n + m)) and the unit upper triangular U (m x m), in the module's slot order."""
    rows, cols = np.triu_indices(u.shape[0], k=1)
    return np.concatenate((np.asarray(theta, dtype=float).ravel(), np.asarray(u, dtype=float)[rows, cols]))


class Regressor:
    """Builds Y (m x p) for a known sign matrix D, given as its diagonal `d` (entries +-1)."""

    def __init__(self, d: np.ndarray, n: int) -> None:
        d = np.asarray(d, dtype=float)
        m = d.shape[0]
        self.n, self.m = n, m
        self.n_signals = n + m
        self.n_theta = m * (n + m)
        self.p = regressor_size(n, m)
        rows, cols = np.triu_indices(m, k=1)
        n_u = rows.size
        u_signs = d[rows] * d[cols]  # D_i D_j per U slot
        # P = D (U_hat - I) D, flattened, is p_from_u @ phi_hat[n_theta:].
        self._p_from_u = np.zeros((m * m, n_u))
        self._p_from_u[rows * m + cols, np.arange(n_u)] = u_signs
        # Y flattened row-major is y_from_wz @ [w; z]: w in every row's Theta slots, -D_i D_j z_j in U_ij's.
        self._y_from_wz = np.zeros((m * self.p, self.n_signals + m))
        for i in range(m):
            theta_slots = i * self.p + i * self.n_signals + np.arange(self.n_signals)
            self._y_from_wz[theta_slots, np.arange(self.n_signals)] = 1.0
        self._y_from_wz[rows * self.p + self.n_theta + np.arange(n_u), self.n_signals + cols] = -u_signs
        self.column_rows = np.concatenate((np.repeat(np.arange(m), self.n_signals), rows)).astype(np.int64)
        """Row of Y holding the one nonzero of column q (p,)."""
        for a in (self._p_from_u, self._y_from_wz, self.column_rows):
            a.flags.writeable = False

    def estimate_output(self, w: np.ndarray, phi_hat: np.ndarray) -> np.ndarray:
        """z = Y phi_hat where Y's U-columns themselves use this z (the triangular solve of Eq. 9)."""
        m, batch = self.m, phi_hat.shape[:-1]
        v = batch_matvec(phi_hat[..., :self.n_theta].reshape(*batch, m, self.n_signals), w)
        p = (phi_hat[..., self.n_theta:] @ self._p_from_u.T).reshape(*batch, m, m)
        z = v
        for _ in range(m - 1):
            z = v - batch_matvec(p, z)
        return z

    def matrix(self, w: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Y (m x p): w in each row's Theta slots, -D_i D_j z_j in U_ij's slot."""
        return (np.concatenate((w, z), axis=-1) @ self._y_from_wz.T).reshape(*w.shape[:-1], self.m, self.p)

    def columns(self, y: np.ndarray) -> np.ndarray:
        """The p nonzeros of Y (..., m, p), column by column."""
        return y[..., self.column_rows, np.arange(self.p)]

    def expand(self, columns: np.ndarray) -> np.ndarray:
        """Y (..., m, p) from its nonzeros (..., p)."""
        y = np.zeros((*columns.shape[:-1], self.m, self.p))
        y[..., self.column_rows, np.arange(self.p)] = columns
        return y


def batch_matvec(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """a @ x over matching leading batch axes: (..., r, c) with (..., c) -> (..., r)."""
    return (a @ x[..., None])[..., 0]
