"""Projection of the parameter estimate onto a ball, the direct form of Eq. (13).

phi_hat = Proj(Gamma psi), psi = Y^T e - int dY^T/dt e + int Y^T Lambda e, so d psi/dt = Y^T r with
r = de/dt + Lambda e. Proj is the radial clip onto ||phi_hat|| <= radius: inside the ball it is the
identity; outside, phi_hat = radius * v / ||v||. It keeps phi_hat bounded by `radius` at every tick.
With Gamma = gamma I it is the nearest-point map onto a convex set holding the true phi (when radius >=
||phi||), so it never moves the estimate away from phi: the direct-form counterpart of the rate-form
property -phi_tilde^T Gamma^-1 d(phi_hat)/dt <= -phi_tilde^T Y^T r (Krstic et al. 1995).
"""

from __future__ import annotations

import numpy as np


def project_ball(v: np.ndarray, radius) -> np.ndarray:
    """v if ||v|| <= radius, else v scaled onto the sphere of that radius (Euclidean norm), over the last
    axis; leading axes are a batch, with `radius` a scalar or one radius per batch entry."""
    norm = np.sqrt(np.einsum("...i,...i->...", v, v))
    scale = np.where(norm <= radius, 1.0, radius / np.where(norm > 0.0, norm, 1.0))
    return v * scale[..., None]
