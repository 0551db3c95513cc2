"""`controller.reference` against formulas written out here: `expm` against e^0 = I and a rotation's closed
form; `ReferenceModel`'s refusals (Section 3); `SineExcitation` and `sine_rows` against their docstring's
formula: u_m(t) = w(t) (offset + amplitude sin(omega t)), du_m/dt = w amplitude omega cos(omega t) + dw/dt
(offset + amplitude sin(omega t)), with w = (1 - cos(pi t / T)) / 2 and dw/dt = pi / (2 T) sin(pi t / T)
for t < T, and w = 1, dw/dt = 0 exactly from t = T on; T = fade_in_s, 0 meaning no fade.

omega = 2.5 rad/s, not the paper's 1, so that a factor of omega cannot hide; T = 1 s among the fades, so that
a test of T against 0 cannot pass by T's value. Tolerance 1e-14 absolute: a few roundings of numbers below 4
(the formula here and the code group the same products differently); a wrong term is of order 0.1.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.reference import (ReferenceModel, ReferencePropagator, SineExcitation, expm, paper_reference_model,
                                  sine_rows)

OFFSET = (0.3, -0.1)
AMPLITUDE = (0.2, 0.5)
OMEGA_RPS = 2.5
FADES_S = (0.0, 1.0, 2.0)
TIMES_S = (0.0, 0.25, 0.5, 0.999, 1.0, 1.5, 2.0, 3.0)
ATOL = 1e-14


def _w(t_s: float, fade_s: float) -> tuple[float, float]:
    if fade_s > 0.0 and t_s < fade_s:
        a = math.pi / fade_s
        return (1.0 - math.cos(a * t_s)) / 2.0, a / 2.0 * math.sin(a * t_s)
    return 1.0, 0.0


def _formula(t_s: float, fade_s: float) -> tuple[np.ndarray, np.ndarray]:
    w, dw = _w(t_s, fade_s)
    base = [o + a * math.sin(OMEGA_RPS * t_s) for o, a in zip(OFFSET, AMPLITUDE)]
    rate = [w * a * OMEGA_RPS * math.cos(OMEGA_RPS * t_s) + dw * b for a, b in zip(AMPLITUDE, base)]
    return np.array([w * b for b in base]), np.array(rate)


def _excitation(fade_s: float) -> SineExcitation:
    return SineExcitation(OFFSET, AMPLITUDE, OMEGA_RPS, fade_s)


@pytest.mark.parametrize("fade_s", FADES_S)
def test_the_excitation_and_its_rate_are_the_formula(fade_s):
    excitation = _excitation(fade_s)
    for t_s in TIMES_S:
        u, du = _formula(t_s, fade_s)
        np.testing.assert_allclose(excitation.u(t_s), u, rtol=0, atol=ATOL, err_msg=f"t = {t_s}")
        np.testing.assert_allclose(excitation.u_rate(t_s), du, rtol=0, atol=ATOL, err_msg=f"t = {t_s}")


@pytest.mark.parametrize("fade_s", FADES_S)
def test_the_fade_is_the_raised_cosine_then_exactly_one(fade_s):
    excitation = _excitation(fade_s)
    for t_s in TIMES_S:
        if t_s >= fade_s:
            assert excitation.fade(t_s) == (1.0, 0.0), t_s  # held, not the cosine's rounding at t = T
        else:
            np.testing.assert_allclose(excitation.fade(t_s), _w(t_s, fade_s), rtol=0, atol=ATOL)


@pytest.mark.parametrize("fade_s", FADES_S)
def test_sine_rows_are_the_formula_at_each_tick(fade_s):
    """Ticks k0 = 3 .. 32 of dt = 0.125 s (exact in binary, so one tick falls on t = T = 1 s and 2 s)."""
    dt_s, k0, n = 0.125, 3, 30
    out = np.full((n + 1, 2, len(OFFSET)), np.nan)
    sine_rows(*_excitation(fade_s).rows_args(), k0, n, dt_s, out)
    for i in range(n):
        u, du = _formula((k0 + i) * dt_s, fade_s)
        np.testing.assert_allclose(out[i, 0], u, rtol=0, atol=ATOL, err_msg=f"row {i}")
        np.testing.assert_allclose(out[i, 1], du, rtol=0, atol=ATOL, err_msg=f"row {i}")
    assert np.isnan(out[n]).all()  # nothing written past n rows


def test_bad_excitations_are_refused_with_their_reason():
    with pytest.raises(ValueError, match="^offset and amplitude need one entry per reference input$"):
        SineExcitation((0.0,), (1.0, 2.0), 1.0)
    for fade_s in (-1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="^fade_in_s must be finite and >= 0, got"):
            SineExcitation(OFFSET, AMPLITUDE, OMEGA_RPS, fade_s)


def test_the_excitation_cannot_be_changed_through_its_arrays():
    """A frozen record: the arrays `rows_args` hands a compiled kernel are read-only."""
    offset, amplitude, _, _ = _excitation(1.0).rows_args()
    for array in (offset, amplitude):
        with pytest.raises(ValueError):
            array[0] = 1.0


def test_expm_of_zero_is_the_identity():
    """e^0 = I, exactly (no scaling: the norm is 0)."""
    assert np.array_equal(expm(np.zeros((3, 3))), np.eye(3))


def test_expm_of_a_large_rotation_generator_is_the_rotation():
    """A = [[0, theta], [-theta, 0]] with theta = 1000 rad: e^A = [[cos, sin], [-sin, cos]] of theta. The
    scaling brings the norm to <= 1/2 (11 squarings); tolerance 1e-12: each squaring doubles the rounding
    (~1e-16) of the series, 2^11 * 1e-16 = 2e-13 at most, with a margin; scaling to a norm near 2 instead
    leaves ~1e-11."""
    theta = 1000.0
    c, s = math.cos(theta), math.sin(theta)
    np.testing.assert_allclose(expm(np.array([[0.0, theta], [-theta, 0.0]])), [[c, s], [-s, c]], rtol=0,
                               atol=1e-12)


def test_the_propagator_matrix_is_read_only():
    propagator = ReferencePropagator(paper_reference_model(np.eye(4, 8)), 0.01)
    with pytest.raises(ValueError):
        propagator.matrix[0, 0] = 1.0


def _model(a, b=((1.0,),), c=((1.0,),)) -> ReferenceModel:
    return ReferenceModel(np.array(a, dtype=float), np.array(b, dtype=float), np.array(c, dtype=float),
                          lambda t_s: np.zeros(1), lambda t_s: np.zeros(1))


def test_a_reference_model_of_the_wrong_shapes_or_not_hurwitz_is_refused_with_its_reason():
    """Section 3: A_m Hurwitz (every eigenvalue's real part < 0, so 0 and 0.5 are refused), B_m (n, m),
    C (m, n)."""
    with pytest.raises(ValueError, match=r"^A_m must be square, got shape \(1, 2\)$"):
        _model([[-1.0, 0.0]])
    with pytest.raises(ValueError, match=r"^B_m must be \(1, m\), got shape \(2, 1\)$"):
        _model([[-1.0]], b=[[1.0], [1.0]])
    with pytest.raises(ValueError, match=r"^C must be \(1, 1\), got shape \(1, 2\)$"):
        _model([[-1.0]], c=[[1.0, 0.0]])
    for eigenvalue in (0.0, 0.5):
        with pytest.raises(ValueError, match=r"^A_m must be Hurwitz \(Section 3\)$"):
            _model([[eigenvalue]])
    assert _model([[-1e-3]]).n_states == 1  # just inside
