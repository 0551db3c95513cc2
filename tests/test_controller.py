"""The RISE law: projection, isolation from the plant, hand-computed sums, self-tuning, determinism."""

import ast
import dataclasses
import inspect
import math
import pathlib

import numpy as np
import pytest

import controller
from controller import (
    ReferenceModel,
    RiseController,
    RiseGains,
    paper_reference_model,
    project_ball,
)
from cosim.paper_data import C as PAPER_C
from fresh_imports import loaded_modules

CONTROLLER_DIR = pathlib.Path(controller.__file__).parent


def _scalar_reference(x_decay_rate: float = 1.0) -> ReferenceModel:
    """n = m = 1: dx_m/dt = -a x_m, u_m = 0, so x_m,k = x_m0 exp(-a k dt) exactly."""
    return ReferenceModel(np.array([[-x_decay_rate]]), np.array([[1.0]]), np.array([[1.0]]),
                          lambda t: np.zeros(1), lambda t: np.zeros(1))


def _scalar_gains(self_tune: bool = False) -> RiseGains:
    return RiseGains(K=(2.0,), beta=(3.0,), Lambda=(0.5,), Gamma=1.5, phi_bound=1e6, self_tune=self_tune)


# --- projection ---------------------------------------------------------------------------------

def test_projection_bounds_large_vectors():
    rng = np.random.default_rng(0)
    for _ in range(100):
        v = rng.normal(size=54) * 10.0 ** rng.uniform(0, 8)
        radius = float(10.0 ** rng.uniform(-2, 3))
        out = project_ball(v, radius)
        # A radial clip is a single scaling: the norm is the radius to a few ulps.
        assert np.linalg.norm(out) <= radius * (1.0 + 1e-14)
        if np.linalg.norm(v) > radius:
            np.testing.assert_allclose(out / np.linalg.norm(out), v / np.linalg.norm(v), rtol=1e-14)


def test_projection_leaves_inside_unchanged():
    v = np.random.default_rng(1).normal(size=54)
    np.testing.assert_array_equal(project_ball(v, 2.0 * np.linalg.norm(v)), v)


# --- the controller cannot see the plant --------------------------------------------------------

def test_constructor_takes_only_what_the_paper_allows():
    params = list(inspect.signature(RiseController).parameters)
    assert params == ["C", "D", "reference", "dt_s", "adaptive", "u_min", "u_max", "anti_windup"]


def test_controller_imports_only_numpy_and_stdlib():
    """...and numba, in the compiled step's own module only."""
    base = {"numpy", "math", "numbers", "dataclasses", "typing", "__future__", "controller", "os", "warnings"}
    for path in CONTROLLER_DIR.glob("*.py"):
        allowed = base | {"numba"} if path.name == "kernel.py" else base
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            for name in names:
                assert name.split(".")[0] in allowed, f"{path.name} imports {name}"


def test_importing_controller_loads_no_plant_code():
    assert loaded_modules("controller", ("jsbsim", "cosim", "scipy")) == []


# --- validation ---------------------------------------------------------------------------------

@pytest.mark.parametrize("D, dt_s", [
    (np.diag([1.0, 1.0, 2.0, 1.0]), 1e-3),
    (np.eye(4) + np.diag([0.1, 0.0, 0.0], 1), 1e-3),
    (np.eye(3), 1e-3),
    (np.eye(4), 0.0),
    (np.eye(4), float("nan")),
])
def test_bad_constructor_arguments(D, dt_s):
    with pytest.raises(ValueError):
        RiseController(PAPER_C, D, paper_reference_model(PAPER_C), dt_s)


def test_bad_gains():
    with pytest.raises(ValueError):
        RiseGains(K=(1.0, -1.0), beta=(1.0, 1.0), Lambda=(1.0, 1.0), Gamma=1.0, phi_bound=1.0)
    with pytest.raises(ValueError):
        RiseGains(K=(1.0,), beta=(1.0, 1.0), Lambda=(1.0, 1.0), Gamma=1.0, phi_bound=1.0)
    with pytest.raises(ValueError):
        RiseGains(K=(1.0,), beta=(1.0,), Lambda=(1.0,), Gamma=0.0, phi_bound=1.0)
    with pytest.raises(ValueError):
        RiseGains(K=(1.0,), beta=(1.0,), Lambda=(1.0,), Gamma=True, phi_bound=1.0)
    assert RiseGains(K=(1.0,), beta=(1.0,), Lambda=(1.0,), Gamma=np.int64(2), phi_bound=1.0).Gamma == 2.0
    ctrl = RiseController(PAPER_C, np.eye(4), paper_reference_model(PAPER_C), 1e-3)
    with pytest.raises(ValueError):
        ctrl.initial_state(np.zeros(4), _scalar_gains())


def test_paper_gains():
    g = RiseGains.paper()
    np.testing.assert_array_equal(g.beta, [72.4, 81.0, 79.6, 80.8])
    np.testing.assert_array_equal(g.K, [300.0, 300.03, 300.0, 300.1])
    np.testing.assert_array_equal(g.Lambda, [2.0] * 4)
    assert g.Gamma == 2.0 and not g.self_tune


# --- hand-computed sums -------------------------------------------------------------------------

@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_robust_sums_by_hand(sign):
    """K = 2, beta = 3, Lambda = 0.5, dt = 0.1, y_m = 0, e = y = 0.5, -0.2, 0.1 (so e(0) = 0.5):
    u_0 = -2 (0.5 - 0.5) = 0
    u_1 = -2 (-0.2 - 0.5 + 0.5 * 0.05) - 3 * 0.1 = 1.05
    u_2 = -2 (0.1 - 0.5 + 0.5 * 0.03) - (0.3 - 0.3) = 0.77, all times -D = -sign."""
    ctrl = RiseController(np.array([[1.0]]), np.array([[sign]]), _scalar_reference(), 0.1, adaptive=False)
    state = ctrl.initial_state(np.array([0.5]), _scalar_gains(), x_m0=np.zeros(1))
    got = []
    for y in (0.5, -0.2, 0.1):
        u, state = ctrl.step(state, np.array([y]))
        got.append(u[0])
    # Three ticks of exact decimal arithmetic in binary: a few ulps.
    np.testing.assert_allclose(got, sign * np.array([0.0, 1.05, 0.77]), atol=1e-14)
    assert state.k == 3
    np.testing.assert_allclose(state.Pi, [3.0 * 0.1 * (1 - 1 + 1)], atol=1e-15)  # beta dt sum of Sgn(e)


def test_adaptive_sums_against_literal_equations():
    """n = m = 1, x_m0 = 1, u_m = 0: Y_k = [dx_m/dt, du_m/dt] = [-x_m,k, 0]; the law written out tick by tick."""
    dt, a = 0.05, 1.0
    ctrl = RiseController(np.array([[1.0]]), np.array([[1.0]]), _scalar_reference(a), dt, adaptive=True)
    g = _scalar_gains()
    ys = [1.3, 1.1, 0.8, 0.95, 0.7]
    state = ctrl.initial_state(np.array([ys[0]]), g, x_m0=np.ones(1))
    e0 = ys[0] - 1.0
    e_int = pi = yphi_int = 0.0
    rate_sum = np.zeros(2)
    lam_int = np.zeros(2)
    y_prev = None
    for k, y in enumerate(ys):
        x_m = math.exp(-a * k * dt)
        e = y - x_m
        Y = np.array([-a * x_m, 0.0])
        if y_prev is not None:
            rate_sum = rate_sum + (Y - y_prev) * e
        phi = g.Gamma * ctrl.gamma_scale * (Y * e - rate_sum + lam_int)
        u_expected = -(g.K[0] * (e - e0 + g.Lambda[0] * e_int) + pi + yphi_int)
        u, state = ctrl.step(state, np.array([y]))
        # The only difference is the rounding of exp(A_m dt) by the Taylor expm: ~1e-15 relative.
        np.testing.assert_allclose(u[0], u_expected, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(state.phi_hat, phi, rtol=1e-12, atol=1e-14)
        e_int += e * dt
        pi += g.beta[0] * np.sign(e) * dt
        yphi_int += float(Y @ phi) * dt
        lam_int = lam_int + Y * g.Lambda[0] * e * dt
        y_prev = Y


def test_robust_variant_keeps_phi_zero():
    ctrl = RiseController(np.array([[1.0]]), np.array([[1.0]]), _scalar_reference(), 0.05, adaptive=False)
    state = ctrl.initial_state(np.array([1.3]), _scalar_gains(), x_m0=np.ones(1))
    for y in (1.3, 1.1, 0.8):
        _, state = ctrl.step(state, np.array([y]))
    assert ctrl.telemetry(state).phi_norm == 0.0


# --- self-tuning, Eqs. (37)-(38) ---------------------------------------------------------------

def test_self_tuning_follows_eqs_37_38():
    dt = 0.1
    ctrl = RiseController(np.array([[1.0]]), np.array([[1.0]]), _scalar_reference(), dt, adaptive=False)
    g = _scalar_gains(self_tune=True)
    es = [0.4, -0.3, 0.2, 0.5]
    state = ctrl.initial_state(np.array([es[0]]), g, x_m0=np.zeros(1))
    abs_int = sq_int = e_int = pi = 0.0
    for e in es:
        beta = g.beta[0] + abs(e) - abs(es[0]) + g.Lambda[0] * abs_int
        K = g.K[0] + 0.5 * e ** 2 - 0.5 * es[0] ** 2 + g.Lambda[0] * sq_int
        u_expected = -(K * (e - es[0] + g.Lambda[0] * e_int) + pi)
        u, state = ctrl.step(state, np.array([e]))
        # A few additions of short decimals: ulps.
        np.testing.assert_allclose(state.beta, [beta], atol=1e-14)
        np.testing.assert_allclose(state.K, [K], atol=1e-14)
        np.testing.assert_allclose(u, [u_expected], atol=1e-13)
        abs_int += abs(e) * dt
        sq_int += e * e * dt
        e_int += e * dt
        pi += beta * np.sign(e) * dt


def test_gains_can_be_replaced_between_ticks():
    ctrl = RiseController(np.array([[1.0]]), np.array([[1.0]]), _scalar_reference(), 0.1, adaptive=False)
    state = ctrl.initial_state(np.array([0.5]), _scalar_gains())
    _, state = ctrl.step(state, np.array([0.5]))
    state = dataclasses.replace(state, gains=dataclasses.replace(state.gains, K=(10.0,)))
    u, state = ctrl.step(state, np.array([0.7]))
    # u_1 = -10 (0.7 - 0.5 + 0.5 * 0.05) - 3 * 0.1 = -2.55
    np.testing.assert_allclose(u, [-2.55], atol=1e-14)
    np.testing.assert_array_equal(state.K, [10.0])


# --- determinism --------------------------------------------------------------------------------

def _run_paper_reference(seed: int, n_ticks: int = 300):
    ctrl = RiseController(PAPER_C, np.diag([1.0, 1.0, -1.0, 1.0]), paper_reference_model(PAPER_C), 1e-3)
    rng = np.random.default_rng(seed)
    state = ctrl.initial_state(rng.normal(size=4) * 0.1, RiseGains.paper())
    us = []
    for _ in range(n_ticks):
        u, state = ctrl.step(state, rng.normal(size=4) * 0.1)
        us.append(u)
    return np.array(us), state


def test_same_inputs_same_outputs():
    u1, s1 = _run_paper_reference(seed=4)
    u2, s2 = _run_paper_reference(seed=4)
    np.testing.assert_array_equal(u1, u2)
    for f in dataclasses.fields(s1):
        a, b = getattr(s1, f.name), getattr(s2, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)
    assert np.all(np.isfinite(u1))


def test_signal_rms_scan_is_the_trajectory_stepped_tick_by_tick():
    """`signal_rms` sums the reference trajectory as a prefix scan; stepped one tick after the other by
    `ReferencePropagator`, it is the same to rounding: 1e-12 of each signal's RMS, or of the largest RMS for
    the signals that only rounding drives (the settled channels, ~1e-9, far under the normalisation's floor)."""
    from controller.reference import ReferencePropagator, paper_reference_model, signal_rms

    ref = paper_reference_model(PAPER_C)
    dt_s, n_settle, n_total = 0.01, 2000, 6000
    prop, x, power = ReferencePropagator(ref, dt_s), np.zeros(ref.n_states), 0.0
    for k in range(n_total):
        t0, t1 = k * dt_s, (k + 1) * dt_s
        u0, du0 = ref.u_m(t0), ref.u_m_rate(t0)
        if k >= n_settle:
            w = np.concatenate((ref.A_m @ x + ref.B_m @ u0, du0))
            power = power + w * w
        x = prop.advance(x, u0, du0, ref.u_m(t1), ref.u_m_rate(t1))
    stepped = np.sqrt(power / (n_total - n_settle))
    np.testing.assert_allclose(signal_rms(ref), stepped, rtol=1e-12, atol=1e-12 * stepped.max())


def test_gamma_normalisation_gives_unit_rms_signals():
    """Theta-slots scale by 1/rms(w_j)^2 of the paper's reference trajectory, floored at 1 % of the largest."""
    from controller.reference import paper_reference_model, signal_rms
    from controller.rise import GAMMA_SIGNAL_FLOOR, gamma_normalisation
    from controller.regressor import Regressor

    ref = paper_reference_model(PAPER_C)
    reg = Regressor(np.ones(4), 8)
    scale = gamma_normalisation(ref, reg)
    rms = signal_rms(ref)
    assert scale.shape == (54,)
    strong = rms >= GAMMA_SIGNAL_FLOOR * rms.max()
    for row in range(4):
        block = scale[row * 12:(row + 1) * 12]
        np.testing.assert_allclose(block[strong] * rms[strong] ** 2, 1.0, rtol=1e-12)  # unit RMS after scaling
        np.testing.assert_allclose(block[~strong], 1.0 / (GAMMA_SIGNAL_FLOOR * rms.max()) ** 2, rtol=1e-12)
    np.testing.assert_array_equal(scale[48:], 1.0)  # the U slots are not scaled
    # the paper's reference: d beta_m/dt has RMS ~ 8.4 and d theta_m/dt ~ 1.4e-3 (four orders apart)
    assert rms[4] == pytest.approx(8.46, rel=0.01) and rms[3] == pytest.approx(1.4e-3, rel=0.02)
