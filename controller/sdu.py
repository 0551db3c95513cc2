"""SDU factorisation of the input gain matrix (Costa, Hsu, Imai, Kokotovic 2003): CB = S D U.

S symmetric positive definite, D diagonal with entries +-1, U unit upper triangular. Built from the LDU
factorisation without pivoting, CB = L Dd U0: S = L |Dd| L^T, D = sign(Dd), U = D^-1 L^-T D U0.
It exists exactly when every leading principal minor of CB is nonzero.
"""

from __future__ import annotations

import numpy as np

MINOR_RTOL = 1e-12
"""A pivot (ratio of consecutive leading principal minors) below MINOR_RTOL * max|CB| counts as singular."""


class SDUError(ValueError):
    """CB has a singular or near-singular leading principal minor, so it has no SDU factorisation."""


def ldu_decompose(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """a = L diag(d) U0 with L unit lower, U0 unit upper, no pivoting. Returns (L, d, U0)."""
    a = np.asarray(a, dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"expected a square matrix, got shape {a.shape}")
    m = a.shape[0]
    scale = float(np.max(np.abs(a))) if a.size else 0.0
    work = a.copy()
    lower = np.eye(m)
    d = np.zeros(m)
    for k in range(m):
        pivot = work[k, k]
        if not abs(pivot) > MINOR_RTOL * scale:
            raise SDUError(
                f"leading principal minor {k + 1} ({k + 1}x{k + 1}) is singular or near-singular: "
                f"pivot {pivot:.3g} vs scale {scale:.3g}")
        d[k] = pivot
        lower[k + 1:, k] = work[k + 1:, k] / pivot
        work[k + 1:, k:] -= np.outer(lower[k + 1:, k], work[k, k:])
    upper = np.triu(work) / d[:, None]
    return lower, d, upper


def sdu_decompose(cb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CB = S D U; returns (S, D, U) as matrices. Raises SDUError naming a singular leading minor."""
    lower, d, upper0 = ldu_decompose(cb)
    signs = np.sign(d)
    s = lower @ np.diag(np.abs(d)) @ lower.T
    s = 0.5 * (s + s.T)
    lower_inv_t = np.linalg.inv(lower).T
    u = np.triu((signs[:, None] * lower_inv_t * signs[None, :]) @ upper0)  # upper by construction
    np.fill_diagonal(u, 1.0)
    return s, np.diag(signs), u
