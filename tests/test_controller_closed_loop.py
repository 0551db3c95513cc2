"""Closed loop on a small known linear plant (the test's own, not the paper's): the error shrinks.

Plant: dx/dt = A x + B u + f(t), y = C x with the paper's C and state slots. A = A_m + 0.3 N(0, 1)
(seeded), B nonzero only on the output rows (so the zero dynamics are A's unobserved block, stable here),
CB a fixed mixed-sign matrix with D = diag(1, 1, -1, 1), and f a bounded sinusoid on the output rows.
The plant is integrated by RK4 with u held over each controller tick.
"""

import numpy as np
import pytest

from controller import RiseController, RiseGains, paper_reference_model, sdu_decompose
from cosim.paper_data import C as PAPER_C

OUTPUT_ROWS = [2, 0, 5, 6]
CB = np.array([
    [2.0, 0.3, 0.0, 0.1],
    [0.2, 1.5, 0.1, 0.0],
    [0.0, 0.1, -1.0, 0.2],
    [0.1, 0.0, 0.3, 1.2],
])
DT_S = 1e-3


def _gains(beta: float) -> RiseGains:
    # Gamma = 10 times the controller's signal normalisation; on this plant 30 already makes the discrete
    # adaptation loop diverge at 1 kHz, and 2 adapts too slowly to show the effect within 6 s.
    return RiseGains(K=(100.0,) * 4, beta=(beta,) * 4, Lambda=(2.0,) * 4, Gamma=10.0, phi_bound=1e4)


def _plant(seed: int):
    rng = np.random.default_rng(seed)
    ref = paper_reference_model(PAPER_C)
    A = ref.A_m + 0.3 * rng.normal(size=(8, 8))
    B = np.zeros((8, 4))
    B[OUTPUT_ROWS, :] = CB
    f_amp = np.zeros(8)
    f_amp[OUTPUT_ROWS] = [0.5, 0.3, -0.4, 0.2]
    x0 = 0.1 * rng.normal(size=8)
    return A, B, f_amp, x0


def _fly(adaptive: bool, beta: float, duration_s: float = 6.0, seed: int = 3):
    A, B, f_amp, x = _plant(seed)
    _, D, _ = sdu_decompose(PAPER_C @ B)
    ctrl = RiseController(PAPER_C, D, paper_reference_model(PAPER_C), DT_S, adaptive=adaptive)
    state = ctrl.initial_state(PAPER_C @ x, _gains(beta))

    def rhs(t, x, u):
        return A @ x + B @ u + f_amp * np.sin(2.0 * t)

    errors = []
    for k in range(int(round(duration_s / DT_S))):
        t = k * DT_S
        y = PAPER_C @ x
        errors.append(y - ctrl.reference_output(state))
        u, state = ctrl.step(state, y)
        k1 = rhs(t, x, u)
        k2 = rhs(t + DT_S / 2, x + DT_S / 2 * k1, u)
        k3 = rhs(t + DT_S / 2, x + DT_S / 2 * k2, u)
        k4 = rhs(t + DT_S, x + DT_S * k3, u)
        x = x + DT_S / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(errors), ctrl.telemetry(state).phi_norm


def test_sign_matrix_of_test_plant():
    _, D, _ = sdu_decompose(CB)
    np.testing.assert_array_equal(np.diag(D), [1.0, 1.0, -1.0, 1.0])


def _last_second_max(errors):
    return np.max(np.abs(errors[-1000:]), axis=0)


def test_adaptive_tracking_error_shrinks():
    errors, phi_norm = _fly(adaptive=True, beta=10.0)
    # Measured: max|e(0)| ~ 0.07; over the last second max|e| ~ 4e-4 in every channel.
    # Bound 2e-3: a 35-fold shrink, 5x margin over the measurement.
    assert np.max(np.abs(errors[0])) > 0.05
    last = _last_second_max(errors)
    assert np.all(last < 2e-3), last
    assert 0.0 < phi_norm <= 1e4


def test_robust_tracking_error_shrinks_with_larger_beta():
    errors, phi_norm = _fly(adaptive=False, beta=20.0)
    # Measured: over the last second max|e| ~ 2.9e-3 (q) and ~6e-4 (v, p, r). Bound 1e-2: 7-fold shrink.
    last = _last_second_max(errors)
    assert np.all(last < 1e-2), last
    assert phi_norm == 0.0


def test_adaptation_beats_robust_at_small_beta():
    """The point of the paper's Table 3: with the adaptive term a small beta suffices."""
    rms = {}
    for adaptive in (True, False):
        errors, _ = _fly(adaptive=adaptive, beta=10.0)
        rms[adaptive] = np.sqrt(np.mean(errors[1000:] ** 2))
    # Measured RMS after the first second: 8.6e-4 adaptive vs 1.5e-2 robust (ratio 0.06); assert < 0.25.
    assert rms[True] < 0.25 * rms[False], rms
