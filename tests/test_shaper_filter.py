"""`controller.shaper.ReferenceShaper`: its filter against the closed-form step response of F(s) = w^3 / (s + w)^3,
and what it refuses (module docstring).

The oracle: from rest, a held step c gives y_d(t) = c (1 - e^{-wt} (1 + wt + (wt)^2 / 2)), with
dy_d/dt = c w^3 t^2 e^{-wt} / 2 and d2y_d/dt2 = c w^3 t e^{-wt} (1 - wt / 2), the inverse Laplace transform
of c w^3 / (s (s + w)^3) and its derivatives.
"""

import math

import numpy as np
import pytest

from controller import ReferenceModel, paper_reference_model
from controller.shaper import ReferenceShaper
from cosim.paper_data import C as PAPER_C

DT_S = 1e-3
EXACT = 1e-10
"""Absolute, on outputs of order 1: the zero-order-hold step is exact for a held c; only the matrix
exponential's and 2000 steps' rounding remain."""


def _reference(a_m: np.ndarray, b_m: np.ndarray, c: np.ndarray) -> ReferenceModel:
    m = c.shape[0]
    return ReferenceModel(a_m, b_m, c, lambda t: np.zeros(m), lambda t: np.zeros(m))


@pytest.mark.parametrize("omega_f_rps", [1.5, 4.0])
def test_the_filter_is_the_closed_form_triple_pole_step_response(omega_f_rps):
    shaper = ReferenceShaper(paper_reference_model(PAPER_C), omega_f_rps, DT_S)
    c = np.array([0.1, 2.0, -0.05, 0.02])
    z = shaper.initial()
    m = 4
    for k in range(1, 2001):
        z = shaper.advance(z, c)
        t, w = k * DT_S, omega_f_rps
        decay = math.exp(-w * t)
        y = 1.0 - decay * (1.0 + w * t + (w * t) ** 2 / 2.0)
        dy = w ** 3 * t ** 2 * decay / 2.0
        d2y = w ** 3 * t * decay * (1.0 - w * t / 2.0)
        if k % 250 == 0:
            np.testing.assert_allclose(z[:m], c * y, rtol=0.0, atol=EXACT)
            np.testing.assert_allclose(z[m:2 * m], c * dy, rtol=0.0, atol=EXACT)
            np.testing.assert_allclose(z[2 * m:3 * m], c * d2y, rtol=0.0, atol=EXACT)


@pytest.mark.parametrize("omega_f_rps, dt_s", [(0.0, DT_S), (-1.0, DT_S), (math.inf, DT_S), (math.nan, DT_S),
                                                (2.0, 0.0), (2.0, -DT_S), (2.0, math.inf), (2.0, math.nan)])
def test_a_filter_or_period_that_is_not_finite_and_positive_is_refused(omega_f_rps, dt_s):
    with pytest.raises(ValueError, match="omega_f_rps and dt_s must be finite and > 0"):
        ReferenceShaper(paper_reference_model(PAPER_C), omega_f_rps, dt_s)


def test_a_slow_filter_is_taken():
    assert ReferenceShaper(paper_reference_model(PAPER_C), 0.5, DT_S).omega_f_rps == 0.5


def test_a_reference_without_an_invertible_c_b_m_is_refused():
    # C B_m = [[1, 1], [1, 1]]: singular, whatever the scale
    a_m, b_m, c = -np.eye(2), np.array([[1.0, 1.0], [0.0, 0.0]]), np.array([[1.0, 0.0], [1.0, 0.0]])
    with pytest.raises(ValueError, match=r"^the reference model needs an invertible C B_m \(relative degree one\)"):
        ReferenceShaper(_reference(a_m, b_m, c), 2.0, DT_S)
    small = 1e-3  # a small but invertible C B_m (det 1e-6) is taken: the test is relative to 1, not to its size
    ReferenceShaper(_reference(-np.eye(2), small * np.eye(2), np.eye(2)), 2.0, DT_S)


def test_a_reference_with_a_zero_in_the_right_half_plane_is_refused_naming_it():
    # dx/dt = diag(-1, -2) x + [1, 1]^T u, y = x_1 - 5/3 x_2: y/u = (1/3 - 2/3 s) / ((s + 1)(s + 2)), a zero at +0.5
    a_m = np.diag([-1.0, -2.0])
    b_m = np.array([[1.0], [1.0]])
    c = np.array([[1.0, -5.0 / 3.0]])
    with pytest.raises(ValueError, match=r"^the reference model is not minimum phase \(zeros \[0\.5"):
        ReferenceShaper(_reference(a_m, b_m, c), 2.0, DT_S)
    ReferenceShaper(_reference(a_m, b_m, np.array([[1.0, 1.0]])), 2.0, DT_S)  # y = x_1 + x_2: its zero is at -1.5
